//! Patch datasets on disk: `patches.bin` (the patches' RGB bytes, one after another) and
//! `dataset.json` (classes, and each patch's scene seed, step, class and pixel).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::patch::PATCH;

/// The manifest's format name.
pub const FORMAT: &str = "lfd-patches";

/// One patch's record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sample {
    /// Seed of the scene it came from (the unit of the train/validation split).
    pub seed: u64,
    /// The scene's step.
    pub step: u32,
    /// Class index.
    pub class: usize,
    /// Pixel of the point it is centred on.
    pub pixel: [u32; 2],
}

/// `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always [`FORMAT`].
    pub format: String,
    /// Layout version, 1.
    pub version: u32,
    /// The task (`rope`).
    pub task: String,
    /// Patch side, pixels.
    pub patch: usize,
    /// Class names by index.
    pub classes: Vec<String>,
    /// Patches per class.
    pub class_counts: Vec<usize>,
    /// One record per patch, in `patches.bin` order.
    pub samples: Vec<Sample>,
}

/// A dataset in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchSet {
    /// The manifest.
    pub manifest: Manifest,
    /// All patches' bytes.
    pub patches: Vec<u8>,
}

/// What is wrong with a dataset directory.
#[derive(Debug, thiserror::Error)]
#[error("dataset {path}: {message}")]
pub struct DatasetError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    pub message: String,
}

impl PatchSet {
    /// Reads `dir/dataset.json` and `dir/patches.bin`, checking that they agree.
    ///
    /// # Errors
    /// [`DatasetError`] naming the file and what is wrong.
    pub fn load(dir: &Path) -> Result<Self, DatasetError> {
        let manifest_path = dir.join("dataset.json");
        let bad = |path: &Path, message: String| DatasetError { path: path.to_path_buf(), message };
        let text = std::fs::read(&manifest_path).map_err(|e| bad(&manifest_path, format!("cannot read: {e}")))?;
        let manifest: Manifest = serde_json::from_slice(&text).map_err(|e| bad(&manifest_path, e.to_string()))?;
        if manifest.format != FORMAT || manifest.version != 1 || manifest.patch != PATCH {
            return Err(bad(&manifest_path, format!("format {FORMAT} version 1 with {PATCH}-pixel patches expected")));
        }
        if let Some((i, s)) = manifest.samples.iter().enumerate().find(|(_, s)| s.class >= manifest.classes.len()) {
            return Err(bad(
                &manifest_path,
                format!("samples[{i}].class {} for {} classes", s.class, manifest.classes.len()),
            ));
        }
        let patches_path = dir.join("patches.bin");
        let patches = std::fs::read(&patches_path).map_err(|e| bad(&patches_path, format!("cannot read: {e}")))?;
        let expected = manifest.samples.len() * PATCH * PATCH * 3;
        if patches.len() != expected {
            return Err(bad(
                &patches_path,
                format!(
                    "{} bytes for {} patches of {} bytes",
                    patches.len(),
                    manifest.samples.len(),
                    PATCH * PATCH * 3
                ),
            ));
        }
        Ok(Self { manifest, patches })
    }

    /// The patches and labels of the samples `keep` accepts.
    #[must_use]
    pub fn select(&self, keep: impl Fn(&Sample) -> bool) -> (Vec<u8>, Vec<i64>) {
        let per = PATCH * PATCH * 3;
        let (mut bytes, mut labels) = (Vec::new(), Vec::new());
        for (i, s) in self.manifest.samples.iter().enumerate().filter(|(_, s)| keep(s)) {
            bytes.extend_from_slice(&self.patches[i * per..(i + 1) * per]);
            labels.push(i64::try_from(s.class).unwrap_or(i64::MAX));
        }
        (bytes, labels)
    }
}

/// Whether a scene is held out for validation: every fifth seed, so that no scene gives
/// patches to both sides.
#[must_use]
pub fn is_validation(seed: u64) -> bool {
    seed % 5 == 4
}
