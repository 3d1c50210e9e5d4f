//! AdamW's state across a `--resume`. burn keys an optimizer's saved state by parameter ids, and
//! every process draws its modules' ids at random, so the state one process saves matches no
//! parameter of the next: loaded as it is, it is silently ignored and AdamW starts afresh. The
//! saved state also names each parameter's path in the module (`dit.blocks.0.attention.query.
//! weight`); this rewrites it onto the ids of the module that resumes, matching by path.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{ModuleOptimizer, OptimizerRecord};
use burn::tensor::Tensor;

/// How a saved optimizer state matched the module that resumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Restored {
    /// The module's float parameters whose moments were restored.
    pub matched: usize,
    /// The module's float parameters.
    pub parameters: usize,
    /// Saved entries dropped: another entry of the same path had trained longer (a resume made
    /// before this matching carried the earlier process's entries along unused), or the module
    /// has no parameter of that path.
    pub dropped: usize,
}

/// Each float parameter's path, as burn's optimizer records it, and its id in this process.
#[derive(Default)]
struct ParameterIds {
    path: Vec<String>,
    ids: HashMap<String, u64>,
}

impl ModuleVisitor for ParameterIds {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.ids.insert(self.path.join("."), param.id.val());
    }
}

/// Loads the AdamW state in `file` into `optimizer` for `module`'s parameters.
pub fn load(
    optimizer: ModuleOptimizer,
    file: &Path,
    module: &impl Module,
) -> Result<(ModuleOptimizer, Restored), String> {
    let reader = burn_pack::Reader::from_file(file).map_err(|e| format!("{e:?}"))?;
    let mut current = ParameterIds::default();
    module.visit(&mut current);
    let saved_paths = reader.metadata().clone();
    let scalars = reader.scalars().clone();
    // AdamW's step count per entry: where a path has several entries, the one trained longest.
    let trained = |id: &str| {
        scalars
            .get(&format!("{id}.momentum.time"))
            .and_then(|s| usize::try_from(*s).ok())
            .unwrap_or(0)
    };
    let mut best: BTreeMap<&str, (&str, usize)> = BTreeMap::new();
    for (id, path) in &saved_paths {
        if !current.ids.contains_key(path) {
            continue;
        }
        let steps = trained(id);
        match best.get(path.as_str()) {
            Some(&(_, longest)) if longest >= steps => {}
            _ => {
                best.insert(path, (id, steps));
            }
        }
    }
    let renamed: HashMap<&str, u64> = best
        .iter()
        .map(|(path, (id, _))| (*id, current.ids[*path]))
        .collect();
    // Keys are `{id}.{field}`: the state's tensors, its scalars and its paths.
    let rename = |key: &str| -> Option<(String, u64)> {
        let (id, field) = key.split_once('.')?;
        let new = *renamed.get(id)?;
        Some((format!("{new}.{field}"), new))
    };
    let mut tensors = Vec::new();
    for tensor in reader.into_tensors().map_err(|e| format!("{e:?}"))? {
        let (name, dtype, shape, _, bytes) = tensor.into_parts().map_err(|e| format!("{e:?}"))?;
        if let Some((name, id)) = rename(&name) {
            tensors.push(burn_pack::Tensor::new(name, dtype, shape, Some(id), bytes));
        }
    }
    let mut writer = burn_pack::Writer::new(tensors);
    for (key, value) in &scalars {
        if let Some((key, _)) = rename(key) {
            writer = writer.with_scalar(&key, *value);
        }
    }
    for (id, path) in &saved_paths {
        if let Some(new) = renamed.get(id.as_str()) {
            writer = writer.with_metadata(&new.to_string(), path);
        }
    }
    let bytes = writer.into_bytes().map_err(|e| format!("{e:?}"))?;
    let record = OptimizerRecord::from_bytes(bytes).map_err(|e| format!("{e:?}"))?;
    let restored = Restored {
        matched: renamed.len(),
        parameters: current.ids.len(),
        dropped: saved_paths.len() - renamed.len(),
    };
    Ok((optimizer.load_record(record), restored))
}
