//! Patch datasets on disk: `patches.bin` (the patches' RGB bytes, one after another) and
//! `dataset.json` (classes, and each patch's scene seed, step, class and pixel).

use std::collections::HashSet;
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
    /// The task (`rope` or `towel`).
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

    /// Reads the datasets in `dirs` as one: they must be of the same task and classes,
    /// and no scene seed may appear in two of them (the train/validation split is by
    /// seed).
    ///
    /// # Errors
    /// [`DatasetError`] naming the file and what is wrong.
    pub fn load_all(dirs: &[PathBuf]) -> Result<Self, DatasetError> {
        let Some((first, rest)) = dirs.split_first() else {
            return Err(DatasetError { path: PathBuf::new(), message: "no dataset given".into() });
        };
        let mut all = Self::load(first)?;
        let mut seeds: HashSet<u64> = all.manifest.samples.iter().map(|s| s.seed).collect();
        for dir in rest {
            let more = Self::load(dir)?;
            let path = dir.join("dataset.json");
            let (m, a) = (&more.manifest, &all.manifest);
            if m.task != a.task || m.classes != a.classes {
                return Err(DatasetError {
                    path,
                    message: format!(
                        "task {} with classes {:?}; {} has task {} with {:?}",
                        m.task,
                        m.classes,
                        first.display(),
                        a.task,
                        a.classes
                    ),
                });
            }
            let theirs: HashSet<u64> = m.samples.iter().map(|s| s.seed).collect();
            if let Some(seed) = theirs.intersection(&seeds).min() {
                return Err(DatasetError {
                    path,
                    message: format!(
                        "scene seed {seed} is also in an earlier dataset; give datasets of distinct seeds"
                    ),
                });
            }
            seeds.extend(theirs);
            for (total, n) in all.manifest.class_counts.iter_mut().zip(&m.class_counts) {
                *total += n;
            }
            all.manifest.samples.extend_from_slice(&m.samples);
            all.patches.extend_from_slice(&more.patches);
        }
        Ok(all)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes a dataset of one patch per seed, filled with the seed's byte.
    fn write(dir: &Path, task: &str, seeds: &[u64]) {
        std::fs::create_dir_all(dir).unwrap();
        let samples: Vec<Sample> =
            seeds.iter().map(|&seed| Sample { seed, step: 1, class: 1, pixel: [0, 0] }).collect();
        let manifest = Manifest {
            format: FORMAT.into(),
            version: 1,
            task: task.into(),
            patch: PATCH,
            classes: vec!["a".into(), "b".into()],
            class_counts: vec![0, seeds.len()],
            samples,
        };
        std::fs::write(dir.join("dataset.json"), serde_json::to_vec(&manifest).unwrap()).unwrap();
        let bytes: Vec<u8> = seeds.iter().flat_map(|&s| vec![s as u8; PATCH * PATCH * 3]).collect();
        std::fs::write(dir.join("patches.bin"), bytes).unwrap();
    }

    #[test]
    fn datasets_of_distinct_scenes_are_read_as_one() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c, d) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("c"), dir.path().join("d"));
        write(&a, "towel", &[1, 2]);
        write(&b, "towel", &[3]);
        write(&c, "towel", &[2, 5]);
        write(&d, "rope", &[7]);
        let all = PatchSet::load_all(&[a.clone(), b.clone()]).unwrap();
        assert_eq!(all.manifest.samples.iter().map(|s| s.seed).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(all.manifest.class_counts, [0, 3]);
        let per = PATCH * PATCH * 3;
        assert_eq!(all.patches.len(), 3 * per);
        assert_eq!([all.patches[0], all.patches[per], all.patches[2 * per]], [1, 2, 3]);
        let (x, y) = all.select(|s| s.seed != 2);
        assert_eq!((x.len(), y), (2 * per, vec![1, 1]));
        let err = PatchSet::load_all(&[a.clone(), c]).unwrap_err();
        assert!(err.to_string().contains("c/dataset.json") && err.to_string().contains("seed 2"), "{err}");
        let err = PatchSet::load_all(&[a, d]).unwrap_err();
        assert!(err.to_string().contains("task rope"), "{err}");
        assert!(PatchSet::load_all(&[]).is_err());
    }
}
