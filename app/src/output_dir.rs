//! Output directories written whole (scenes, datasets): either absent or complete.

use std::fs;
use std::path::Path;

use anyhow::{Context, Result};

use crate::output::write_atomic;

/// Creates the directory `dir` holding `files` (name, bytes) so that it is either absent
/// or complete: everything is written into a hidden sibling, which is then renamed.
/// `dir` must not exist; on any failure nothing is left behind.
pub fn write_dir_atomic(dir: &Path, files: &[(&str, Vec<u8>)]) -> Result<()> {
    let name = dir.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    let partial = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let result = (|| -> Result<()> {
        fs::create_dir(&partial).with_context(|| format!("creating {}", partial.display()))?;
        for (file, bytes) in files {
            write_atomic(&partial.join(file), bytes).with_context(|| format!("writing {file}"))?;
        }
        if dir.exists() {
            anyhow::bail!("{} appeared while it was being written; it is left as it was", dir.display());
        }
        fs::rename(&partial, dir).with_context(|| format!("moving the output into {}", dir.display()))
    })();
    if result.is_err() {
        let _ = fs::remove_dir_all(&partial);
    }
    result
}
