//! The frozen autoencoder's latents on disk, under `--out/resume/`, so that `--resume` reads them
//! instead of encoding every frame again: on a large dataset, encoding is a long part of every
//! restart (the seven RLBench tasks' 100 demonstrations each with their intermediate moments are
//! about 40,000 frames per latent variant, over 20 minutes on 2 cores).
//!
//! A file is only used when its key matches: a SHA-256 of the autoencoder's weights, the seed,
//! the augmentation, and every frame's path, size and modification time. Anything else encodes
//! again and rewrites it, so a stale file costs time, never correctness.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use burn::module::{Module, ModuleVisitor, Param};
use burn::tensor::Tensor;
use sha2::{Digest, Sha256};

use crate::dataset::{Moment, Sampler};
use crate::model::Mind;
use crate::training::TrainError;

/// The file's first line.
const MAGIC: &[u8] = b"harness-latents/1\n";

/// Every key of the cache, in the order the file stores them: variant by variant, each over every
/// sample.
pub(crate) fn cache_keys(samples: &[Moment], variants: usize) -> Vec<(Moment, usize)> {
    (0..variants.max(1))
        .flat_map(|v| samples.iter().map(move |m| (*m, v)))
        .collect()
}

struct HashWeights(Sha256);

impl ModuleVisitor for HashWeights {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let value = param.val();
        self.0.update(format!("{:?}", value.dims()).as_bytes());
        for v in crate::layers::to_vec(value) {
            self.0.update(v.to_le_bytes());
        }
    }
}

impl Sampler<'_> {
    /// What the latents are a function of (hex SHA-256).
    pub fn latent_key(&self, mind: &Mind, seed: u64) -> Result<String, TrainError> {
        let mut weights = HashWeights(Sha256::new());
        mind.net.autoencoder.visit(&mut weights);
        let mut hasher = weights.0;
        hasher.update(seed.to_le_bytes());
        for n in [self.latent_variants.max(1), self.shift, self.side] {
            hasher.update((n as u64).to_le_bytes());
        }
        for moment in &self.samples {
            let path = self.frame_path(*moment);
            let meta = std::fs::metadata(&path)
                .map_err(|e| TrainError::Input(format!("{}: {e}", path.display())))?;
            let modified = meta
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos());
            hasher.update(path.to_string_lossy().as_bytes());
            hasher.update(meta.len().to_le_bytes());
            hasher.update(modified.to_le_bytes());
        }
        Ok(hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect())
    }

    /// Writes the cache (to a temporary file, then renamed: a killed run leaves no half file).
    pub fn save_latents(&self, path: &Path, key: &str) -> Result<(), TrainError> {
        let error = |e: std::io::Error| TrainError::Io(format!("{}: {e}", path.display()));
        let partial = path.with_extension("partial");
        let mut out = BufWriter::new(File::create(&partial).map_err(error)?);
        out.write_all(MAGIC).map_err(error)?;
        out.write_all(format!("{key}\n").as_bytes())
            .map_err(error)?;
        let keys = cache_keys(&self.samples, self.latent_variants);
        for n in self.latent_shape.iter().chain(&[keys.len()]) {
            out.write_all(&(*n as u64).to_le_bytes()).map_err(error)?;
        }
        for key in &keys {
            let values = &self.latents[key];
            for v in values {
                out.write_all(&v.to_le_bytes()).map_err(error)?;
            }
        }
        out.into_inner()
            .map_err(|e| error(e.into_error()))?
            .sync_all()
            .map_err(error)?;
        std::fs::rename(&partial, path).map_err(error)
    }

    /// Reads the cache if `path` holds one for `key` and this sampler's samples; `false` (and the
    /// sampler untouched) if there is none, it is for something else, or it cannot be read.
    pub fn load_latents(&mut self, path: &Path, key: &str) -> bool {
        let Ok(file) = File::open(path) else {
            return false;
        };
        let keys = cache_keys(&self.samples, self.latent_variants);
        match read(BufReader::new(file), key, &keys) {
            Ok(Some((shape, latents))) => {
                self.latents = keys.into_iter().zip(latents).collect();
                self.latent_shape = shape;
                true
            }
            Ok(None) => false,
            Err(e) => {
                tracing::info!(
                    "warning: {}: {e}; encoding the frames again",
                    path.display()
                );
                false
            }
        }
    }
}

type Latents = ([usize; 3], Vec<Vec<f32>>);

/// The file's latents in the order of `keys`, `None` if it is for another key or sample count.
fn read(
    mut input: impl Read,
    key: &str,
    keys: &[(Moment, usize)],
) -> std::io::Result<Option<Latents>> {
    let mut head = vec![0u8; MAGIC.len() + key.len() + 1];
    input.read_exact(&mut head)?;
    if head != [MAGIC, key.as_bytes(), b"\n"].concat() {
        return Ok(None);
    }
    let mut numbers = [0u64; 4];
    for n in &mut numbers {
        let mut bytes = [0u8; 8];
        input.read_exact(&mut bytes)?;
        *n = u64::from_le_bytes(bytes);
    }
    if numbers[3] as usize != keys.len() {
        return Ok(None);
    }
    let shape = [numbers[0], numbers[1], numbers[2]].map(|n| n as usize);
    let mut bytes = vec![0u8; shape.iter().product::<usize>() * 4];
    let mut latents = Vec::with_capacity(keys.len());
    for _ in keys {
        input.read_exact(&mut bytes)?;
        latents.push(
            bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        );
    }
    Ok(Some((shape, latents)))
}
