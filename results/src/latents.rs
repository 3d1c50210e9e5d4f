//! A policy's internal features at each of its planning calls (`--record latents`): one
//! safetensors file per episode, `episodes/<episode>.latents.safetensors`, listed in
//! episodes.csv's `latents` column.
//!
//! Layout (format `harness-latents/1`): a tensor `step` (U32, `[calls]`), the action index each
//! planning call was made at (0-based: the call at step 0 planned the episode's first action),
//! and one tensor per recorded feature with the calls as its first dimension, `[calls, ...]`.
//! MinD writes `z_t` (F32 `[calls, tokens, hidden]`, the DiffMatcher tokens HiDiff read),
//! `lodiff_latent` (F32 `[calls, C, T, h, w]`, the single-step LoDiff latent they were matched
//! from; absent in an action-only model), `latent_step` (U32 `[calls]`, the step that latent was
//! made at), `state` (F32 `[calls, 15]`, the robot state features HiDiff's condition read) and,
//! with `--record latents,frames`, `frames` (U8 `[calls, T, H, W, 3]`, the single-step latent
//! decoded to RGB). The header's `__metadata__` holds the episode's task, variation, seed and
//! policy. Python: `safetensors.numpy.load_file(path)`.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

pub const FORMAT: &str = "harness-latents/1";

#[derive(Debug, Clone, PartialEq)]
pub enum FeatureValues {
    F32(Vec<f32>),
    U32(Vec<u32>),
    U8(Vec<u8>),
}

impl FeatureValues {
    fn len(&self) -> usize {
        match self {
            FeatureValues::F32(v) => v.len(),
            FeatureValues::U32(v) => v.len(),
            FeatureValues::U8(v) => v.len(),
        }
    }
}

/// One feature over the calls: `shape` is one call's shape, `values` every call's, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureArray {
    pub name: String,
    pub shape: Vec<usize>,
    pub values: FeatureValues,
}

impl FeatureArray {
    /// One call's number of values.
    pub fn width(&self) -> usize {
        self.shape.iter().product()
    }

    /// Call `i`'s values as f32 (U32 and U8 converted).
    pub fn row(&self, i: usize) -> Vec<f32> {
        let w = self.width();
        match &self.values {
            FeatureValues::F32(v) => v[i * w..(i + 1) * w].to_vec(),
            FeatureValues::U32(v) => v[i * w..(i + 1) * w].iter().map(|&x| x as f32).collect(),
            FeatureValues::U8(v) => v[i * w..(i + 1) * w].iter().map(|&x| x as f32).collect(),
        }
    }
}

/// The features of one episode's planning calls, built call by call.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeatureLog {
    pub steps: Vec<u32>,
    pub arrays: Vec<FeatureArray>,
}

impl FeatureLog {
    /// Starts a planning call made before action `step`; the `push_*` calls that follow add its
    /// features.
    pub fn begin_call(&mut self, step: usize) {
        self.steps.push(step as u32);
    }

    pub fn calls(&self) -> usize {
        self.steps.len()
    }

    fn array(&mut self, name: &str, shape: &[usize], empty: FeatureValues) -> &mut FeatureArray {
        match self.arrays.iter().position(|a| a.name == name) {
            Some(i) => &mut self.arrays[i],
            None => {
                self.arrays.push(FeatureArray {
                    name: name.to_string(),
                    shape: shape.to_vec(),
                    values: empty,
                });
                self.arrays.last_mut().expect("just pushed")
            }
        }
    }

    pub fn push_f32(&mut self, name: &str, shape: &[usize], values: &[f32]) {
        if let FeatureValues::F32(v) = &mut self
            .array(name, shape, FeatureValues::F32(Vec::new()))
            .values
        {
            v.extend_from_slice(values);
        }
    }

    pub fn push_u32(&mut self, name: &str, shape: &[usize], values: &[u32]) {
        if let FeatureValues::U32(v) = &mut self
            .array(name, shape, FeatureValues::U32(Vec::new()))
            .values
        {
            v.extend_from_slice(values);
        }
    }

    pub fn push_u8(&mut self, name: &str, shape: &[usize], values: &[u8]) {
        if let FeatureValues::U8(v) = &mut self
            .array(name, shape, FeatureValues::U8(Vec::new()))
            .values
        {
            v.extend_from_slice(values);
        }
    }

    pub fn get(&self, name: &str) -> Option<&FeatureArray> {
        self.arrays.iter().find(|a| a.name == name)
    }

    /// Every array holds one row per call (a policy that skipped a feature in some call would
    /// misalign the rows).
    fn check(&self) -> Result<(), String> {
        for a in &self.arrays {
            if a.values.len() != self.calls() * a.width() {
                return Err(format!(
                    "feature {}: {} values for {} calls of shape {:?}",
                    a.name,
                    a.values.len(),
                    self.calls(),
                    a.shape
                ));
            }
        }
        Ok(())
    }
}

fn bytes_of(values: &FeatureValues) -> (Dtype, Vec<u8>) {
    match values {
        FeatureValues::F32(v) => (Dtype::F32, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        FeatureValues::U32(v) => (Dtype::U32, v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        FeatureValues::U8(v) => (Dtype::U8, v.clone()),
    }
}

/// Writes `log` with `metadata` (the format's name is added) to `path`.
pub fn write(
    path: &Path,
    log: &FeatureLog,
    metadata: &BTreeMap<String, String>,
) -> Result<(), String> {
    log.check()?;
    let calls = log.calls();
    let mut buffers: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = vec![(
        "step".to_string(),
        Dtype::U32,
        vec![calls],
        log.steps.iter().flat_map(|x| x.to_le_bytes()).collect(),
    )];
    for a in &log.arrays {
        let (dtype, bytes) = bytes_of(&a.values);
        let mut shape = vec![calls];
        shape.extend(&a.shape);
        buffers.push((a.name.clone(), dtype, shape, bytes));
    }
    let views = buffers
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            TensorView::new(*dtype, shape.clone(), bytes).map(|v| (name.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let mut info: HashMap<String, String> = metadata.clone().into_iter().collect();
    info.insert("format".into(), FORMAT.into());
    let bytes = safetensors::serialize(views, Some(info)).map_err(|e| e.to_string())?;
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads a file [`write`] wrote: the log and the metadata.
pub fn read(path: &Path) -> Result<(FeatureLog, BTreeMap<String, String>), String> {
    let what = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let bytes = std::fs::read(path).map_err(|e| what(&e))?;
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| what(&e))?;
    let metadata: BTreeMap<String, String> = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
    if metadata.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(what(&format!(
            "not a {FORMAT} file (format {:?})",
            metadata.get("format")
        )));
    }
    let tensors = SafeTensors::deserialize(&bytes).map_err(|e| what(&e))?;
    let mut log = FeatureLog::default();
    let mut names: Vec<String> = tensors.names().into_iter().map(String::from).collect();
    names.sort();
    for name in names {
        let view = tensors.tensor(&name).map_err(|e| what(&e))?;
        let shape = view.shape().to_vec();
        let data = view.data();
        let values = match view.dtype() {
            Dtype::F32 => FeatureValues::F32(
                data.chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            Dtype::U32 => FeatureValues::U32(
                data.chunks_exact(4)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            Dtype::U8 => FeatureValues::U8(data.to_vec()),
            other => return Err(what(&format!("tensor {name}: unexpected dtype {other:?}"))),
        };
        if name == "step" {
            match values {
                FeatureValues::U32(steps) => log.steps = steps,
                _ => return Err(what(&"tensor step is not U32")),
            }
            continue;
        }
        log.arrays.push(FeatureArray {
            name,
            shape: shape.get(1..).unwrap_or_default().to_vec(),
            values,
        });
    }
    log.check().map_err(|e| what(&e))?;
    Ok((log, metadata))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_reads_back_as_written() {
        let mut log = FeatureLog::default();
        for step in [0usize, 4, 8] {
            log.begin_call(step);
            log.push_f32("z_t", &[2, 3], &[step as f32; 6]);
            log.push_u32("latent_step", &[], &[step as u32]);
            log.push_u8("frames", &[1, 2, 2, 3], &[step as u8; 12]);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("e.latents.safetensors");
        let meta = BTreeMap::from([("task".to_string(), "close_box".to_string())]);
        write(&path, &log, &meta).unwrap();
        let (back, meta_back) = read(&path).unwrap();
        assert_eq!(back.steps, vec![0, 4, 8]);
        assert_eq!(meta_back["task"], "close_box");
        assert_eq!(back.get("z_t").unwrap().row(1), vec![4.0; 6]);
        assert_eq!(back.get("z_t").unwrap().shape, vec![2, 3]);
        assert_eq!(back.get("frames").unwrap().row(2), vec![8.0; 12]);
        assert_eq!(back.get("latent_step").unwrap().row(2), vec![8.0]);
    }

    #[test]
    fn a_misaligned_log_is_refused() {
        let mut log = FeatureLog::default();
        log.begin_call(0);
        log.begin_call(1);
        log.push_f32("z_t", &[2], &[1.0, 2.0]);
        let dir = tempfile::tempdir().unwrap();
        let err = write(&dir.path().join("x"), &log, &BTreeMap::new()).unwrap_err();
        assert!(err.contains("z_t"), "{err}");
    }
}
