//! Loading PLY clouds into the registration's types, with errors that name the file.

use std::path::Path;

use anyhow::{Context, Result};
use lfd_registration::{ClassProbabilities, Cloud};

use crate::ply::{self, PointCloud};

/// A cloud as read from disk and as prepared for registration.
pub struct Loaded {
    /// What the file holds.
    pub file: PointCloud,
    /// The prepared cloud (with class probabilities when the file has them and
    /// `use_labels` was asked).
    pub cloud: Cloud,
}

/// Reads a PLY file.
pub fn read_ply(path: &Path, what: &str) -> Result<PointCloud> {
    ply::read(path).with_context(|| format!("reading {what} {}", path.display()))
}

/// The class probabilities of a PLY cloud, checked.
pub fn labels(file: &PointCloud, path: &Path, what: &'static str) -> Result<Option<ClassProbabilities>> {
    file.probabilities
        .as_ref()
        .map(|(k, values)| ClassProbabilities::new(*k, values.clone(), what))
        .transpose()
        .with_context(|| format!("{what} {}", path.display()))
}

/// Reads and prepares a cloud for registration.
pub fn load(path: &Path, what: &'static str, use_labels: bool) -> Result<Loaded> {
    let file = read_ply(path, what)?;
    let labels = if use_labels { labels(&file, path, what)? } else { None };
    let cloud = Cloud::new(&file.points, labels, what).with_context(|| format!("{what} {}", path.display()))?;
    Ok(Loaded { file, cloud })
}
