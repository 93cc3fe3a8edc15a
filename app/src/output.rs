//! Writing result files so that a failure never leaves a partial file behind.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use nalgebra::Matrix4;

use crate::cli_error::UsageError;

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced,
/// then renamed over `path`. On error the temporary file is removed and `path` is left
/// as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = write_temporary(path, bytes)?;
    commit(&tmp, path)
}

/// Writes several files so that a failure leaves every one of them as it was: the paths
/// are checked first (a directory, or one file named twice, is a usage error), all go
/// to temporary siblings, and the renames happen only once every file is written. Only a
/// rename failing after another succeeded (the disk failing between the two) can leave
/// some new and some as they were; the temporaries go either way.
pub fn write_all_atomic(files: &[(&Path, Vec<u8>)]) -> Result<()> {
    let mut seen: Vec<PathBuf> = Vec::with_capacity(files.len());
    for (path, _) in files {
        if path.is_dir() {
            return Err(UsageError(format!("{}: a directory; a file to write expected", path.display())).into());
        }
        let key = identity(path);
        if seen.contains(&key) {
            return Err(UsageError(format!("{}: named twice among the outputs", path.display())).into());
        }
        seen.push(key);
    }
    let mut written: Vec<PathBuf> = Vec::with_capacity(files.len());
    for (path, bytes) in files {
        match write_temporary(path, bytes) {
            Ok(tmp) => written.push(tmp),
            Err(e) => {
                for tmp in &written {
                    let _ = fs::remove_file(tmp);
                }
                return Err(e).with_context(|| format!("writing {}", path.display()));
            }
        }
    }
    for (k, (tmp, (path, _))) in written.iter().zip(files).enumerate() {
        if let Err(e) = commit(tmp, path) {
            for later in &written[k + 1..] {
                let _ = fs::remove_file(later);
            }
            return Err(e).with_context(|| format!("writing {}", path.display()));
        }
    }
    Ok(())
}

/// The file `path` names, however it is spelled (`x`, `./x`): its directory resolved.
fn identity(path: &Path) -> PathBuf {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf()).join(path.file_name().unwrap_or_default())
}

/// Poses as the JSON list of 4x4 row-major matrices that `lfd warp --poses` reads.
pub fn poses_json(poses: &[Matrix4<f64>]) -> Result<Vec<u8>> {
    let rows: Vec<[[f64; 4]; 4]> =
        poses.iter().map(|m| std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))).collect();
    Ok(serde_json::to_string_pretty(&rows)?.into_bytes())
}

fn temporary_path(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    dir.join(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes and syncs the temporary sibling of `path`; removes it again on error.
fn write_temporary(path: &Path, bytes: &[u8]) -> std::io::Result<PathBuf> {
    let tmp = temporary_path(path);
    let result = (|| {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            // The original failure is what the caller needs; a failed clean-up (the
            // temporary file may never have been created) adds nothing to it.
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Renames the temporary file over `path` and syncs the directory.
fn commit(tmp: &Path, path: &Path) -> std::io::Result<()> {
    if let Err(e) = fs::rename(tmp, path) {
        let _ = fs::remove_file(tmp);
        return Err(e);
    }
    // Makes the rename itself durable where directories can be synced; where they
    // cannot, the data is already safe and the rename merely atomic.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = fs::File::open(dir)
    {
        let _ = d.sync_all();
    }
    Ok(())
}
