//! `lfd demos`: list, show, check, remove, export and recover the demonstrations of a
//! library.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lfd_demos::library::Unreadable;
use lfd_demos::{Demo, Entry, Library, read_demo};
use serde_json::json;

use crate::cli_error::UsageError;
use crate::ply::{self, PointCloud};

/// Arguments of `lfd demos`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The library directory. Default: $LFD_LIBRARY, else $XDG_DATA_HOME/lfd/demos
    /// (~/.local/share/lfd/demos).
    #[arg(long, global = true)]
    pub library: Option<PathBuf>,
    #[command(subcommand)]
    pub command: DemosCommand,
}

/// What to do with the library.
#[derive(Debug, clap::Subcommand)]
pub enum DemosCommand {
    /// List the demos (from the index, rebuilt where stale).
    List {
        /// Only this task.
        #[arg(long)]
        task: Option<String>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Show one demo: what it is, its scene, arms and segments.
    Show {
        /// The demo's id.
        id: String,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Check every demo file: MCAP structure, CRCs, schemas and values.
    Check,
    /// Move a demo to the library's trash folder (move it back to restore it).
    Rm {
        /// The demo's id.
        id: String,
    },
    /// Export a demo's scene and trajectories: DIR/<id>.ply, DIR/<id>.png, DIR/<id>.json.
    Export {
        /// The demo's id.
        id: String,
        /// Output directory (created if missing; existing files are not overwritten).
        #[arg(long)]
        ply: PathBuf,
    },
    /// Turn recordings cut short (*.mcap.partial) into demos from every complete chunk.
    Recover,
    /// Record scripted demonstrations: scenes generated from seeds, performed by a
    /// program that knows their ground truth, kept when the outcome is right.
    Synthesize(super::synthesize::Args),
}

/// The library's directory: `--library`, then `LFD_LIBRARY`, then the user's data dir.
///
/// # Errors
/// A [`UsageError`] when what it names is there but is not a directory.
pub fn library_root(flag: Option<&Path>) -> Result<PathBuf, UsageError> {
    let (root, named_by) = if let Some(p) = flag {
        (p.to_path_buf(), "--library")
    } else if let Some(p) = std::env::var_os("LFD_LIBRARY").filter(|p| !p.is_empty()) {
        (PathBuf::from(p), "LFD_LIBRARY")
    } else {
        let data = std::env::var_os("XDG_DATA_HOME")
            .filter(|p| !p.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
            .unwrap_or_else(|| PathBuf::from("."));
        (data.join("lfd/demos"), "the default library")
    };
    library_directory(root, named_by)
}

/// `root`, when it is a directory or not there yet (a library is made on its first
/// demo).
///
/// # Errors
/// A [`UsageError`] naming `named_by` when `root` is something else, such as a file.
pub fn library_directory(root: PathBuf, named_by: &str) -> Result<PathBuf, UsageError> {
    match std::fs::metadata(&root) {
        Ok(m) if !m.is_dir() => Err(UsageError(format!(
            "{named_by} {}: a demo library is a directory, and this is not one",
            root.display()
        ))),
        _ => Ok(root),
    }
}

/// Runs `lfd demos`.
///
/// # Errors
/// Data errors naming the file and what is wrong with it.
pub fn run(args: &Args) -> Result<()> {
    let library = Library::new(library_root(args.library.as_deref())?);
    match &args.command {
        DemosCommand::List { task, json } => {
            list(&library, task.as_deref(), *json);
            Ok(())
        }
        DemosCommand::Show { id, json } => show(&library, id, *json),
        DemosCommand::Check => check(&library),
        DemosCommand::Rm { id } => {
            let to = library.remove(id)?;
            println!("moved {id} to {}", to.display());
            Ok(())
        }
        DemosCommand::Export { id, ply } => export(&library, id, ply),
        DemosCommand::Recover => recover(&library),
        DemosCommand::Synthesize(synth) => super::synthesize::run(&library, synth).map(|_| ()),
    }
}

fn warn_unreadable(unreadable: &[Unreadable]) {
    for u in unreadable {
        eprintln!("warning: skipped {}", u.error);
    }
}

fn list(library: &Library, task: Option<&str>, json: bool) {
    let (mut entries, unreadable) = library.entries();
    entries.retain(|e| task.is_none_or(|t| e.info.task == t));
    entries.sort_by(Entry::listing_order);
    warn_unreadable(&unreadable);
    if json {
        let demos: Vec<_> = entries.iter().map(entry_json).collect();
        println!("{}", json!({ "library": library.root(), "demos": demos, "unreadable": unreadable.len() }));
        return;
    }
    if entries.is_empty() {
        println!("no demos in {}", library.root().display());
        return;
    }
    println!("{:<32} {:<16} {:<6} {:<20} {:>9} {:<9}", "id", "task", "step", "created (UTC)", "duration", "source");
    for e in &entries {
        println!(
            "{:<32} {:<16} {:<6} {:<20} {:>8.1}s {:<9}",
            e.info.id,
            e.info.task,
            e.info.step,
            utc(e.info.created_unix_ns),
            e.duration_ns as f64 / 1e9,
            e.info.source.name()
        );
    }
}

fn entry_json(e: &Entry) -> serde_json::Value {
    json!({
        "id": e.info.id, "task": e.info.task, "step": e.info.step, "created": utc(e.info.created_unix_ns),
        "created_unix_ns": e.info.created_unix_ns, "source": e.info.source, "notes": e.info.notes,
        "origin": e.info.origin,
        "duration_s": e.duration_ns as f64 / 1e9, "messages": e.messages, "path": e.path, "bytes": e.size,
    })
}

fn show(library: &Library, id: &str, json: bool) -> Result<()> {
    let entry = library.find(id)?;
    let demo = read_demo(&library.absolute(&entry))?;
    let segments = demo.segments();
    let c = &demo.scene.camera;
    if json {
        let arms: Vec<_> = demo
            .arms
            .iter()
            .map(|a| json!({ "arm": a.arm, "joint_names": a.joint_names, "samples": a.samples.len() }))
            .collect();
        println!(
            "{}",
            json!({ "entry": entry_json(&entry), "camera": c, "cloud_points": demo.scene.cloud.points.len(),
                    "classes": demo.scene.cloud.probabilities.as_ref().map_or(0, |(k, _)| *k), "arms": arms, "segments": segments })
        );
        return Ok(());
    }
    println!(
        "{} ({} step {}, {}, created {})",
        demo.info.id,
        demo.info.task,
        demo.info.step,
        demo.info.source.name(),
        utc(demo.info.created_unix_ns)
    );
    if !demo.info.notes.is_empty() {
        println!("notes: {}", demo.info.notes);
    }
    if let Some(origin) = &demo.info.origin {
        println!("scene: {origin} (generated; playback rebuilds it)");
    }
    println!("file: {} ({} bytes)", library.absolute(&entry).display(), entry.size);
    let classes = demo
        .scene
        .cloud
        .probabilities
        .as_ref()
        .map_or_else(|| "unlabelled".to_owned(), |(k, _)| format!("{k} classes"));
    println!(
        "scene: {}x{} camera (fx {:.1}), cloud of {} points, {classes}",
        c.width,
        c.height,
        c.fx,
        demo.scene.cloud.points.len()
    );
    for a in &demo.arms {
        println!("arm {}: {} samples of {} joints", a.arm, a.samples.len(), a.joint_names.len());
    }
    println!("segments:");
    for s in &segments {
        println!("  {:>7.2}s - {:>7.2}s  {}", s.start_ns as f64 / 1e9, s.end_ns as f64 / 1e9, s.starts_with);
    }
    Ok(())
}

fn check(library: &Library) -> Result<()> {
    let (entries, unreadable) = library.entries();
    let mut bad = unreadable.len();
    for u in &unreadable {
        println!("BAD  {}", u.error);
    }
    for e in &entries {
        let path = library.absolute(e);
        match read_demo(&path) {
            Ok(d) => {
                println!("ok   {} ({} samples)", path.display(), d.arms.iter().map(|a| a.samples.len()).sum::<usize>());
            }
            Err(err) => {
                bad += 1;
                println!("BAD  {err}");
            }
        }
    }
    for p in library.partial_files() {
        println!(
            "note {}: an unfinished recording (`lfd demos recover` turns it into a demo, or says why it does not)",
            p.display()
        );
    }
    if bad > 0 {
        bail!("{bad} of {} demo files are damaged", entries.len() + unreadable.len());
    }
    println!("{} demos checked, all good", entries.len());
    Ok(())
}

fn export(library: &Library, id: &str, dir: &Path) -> Result<()> {
    let entry = library.find(id)?;
    let demo = read_demo(&library.absolute(&entry))?;
    let paths = [dir.join(format!("{id}.ply")), dir.join(format!("{id}.png")), dir.join(format!("{id}.json"))];
    for path in &paths {
        match std::fs::symlink_metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(UsageError(format!("{}: a directory; a file to write expected", path.display())).into());
            }
            Ok(_) => bail!("{} exists; exports never overwrite", path.display()),
            Err(_) => {}
        }
    }
    let files = [
        (paths[0].as_path(), ply::encode(&scene_cloud(&demo)).context("encoding the cloud")?),
        (
            paths[1].as_path(),
            crate::cmd::scene::rgb_png_bytes(demo.scene.camera.width, demo.scene.camera.height, &demo.scene.rgb)?,
        ),
        (
            paths[2].as_path(),
            serde_json::to_vec_pretty(
                &json!({ "info": demo.info, "camera": demo.scene.camera, "arms": demo.arms, "segments": demo.segments() }),
            )?,
        ),
    ];
    let made = !dir.exists();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    if let Err(e) = crate::output::write_all_atomic(&files) {
        if made {
            // Empty again: the files are written whole or not at all.
            let _ = std::fs::remove_dir(dir);
        }
        return Err(e);
    }
    for p in &paths {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn scene_cloud(demo: &Demo) -> PointCloud {
    let c = &demo.scene.cloud;
    PointCloud {
        points: c.points.iter().map(|p| p.map(f64::from)).collect(),
        colors: Some(c.rgb.clone()),
        probabilities: c.probabilities.as_ref().map(|(k, v)| (*k, v.iter().map(|&p| f64::from(p)).collect())),
        extra: vec![
            ("u".into(), c.pixels.iter().map(|p| f64::from(p[0])).collect()),
            ("v".into(), c.pixels.iter().map(|p| f64::from(p[1])).collect()),
        ],
    }
}

fn recover(library: &Library) -> Result<()> {
    let results = library.recover_all();
    if results.is_empty() {
        println!("no unfinished recordings in {}", library.root().display());
        return Ok(());
    }
    let mut failed = 0;
    for (partial, result) in &results {
        match result {
            Ok(r) => println!("recovered {} -> {} ({} samples)", partial.display(), r.path.display(), r.samples),
            Err(e) => {
                failed += 1;
                println!("cannot recover {}: {e}", partial.display());
            }
        }
    }
    library.reindex();
    if failed > 0 {
        bail!("{failed} of {} recordings could not be recovered (left as they were)", results.len());
    }
    Ok(())
}

/// `YYYY-MM-DD HH:MM:SS` in UTC from nanoseconds since the epoch.
pub fn utc(unix_ns: u64) -> String {
    let secs = unix_ns / 1_000_000_000;
    let (days, rest) = (i64::try_from(secs / 86_400).unwrap_or(i64::MAX), secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02}", rest / 3600, rest % 3600 / 60, rest % 60)
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_dates() {
        assert_eq!(super::utc(0), "1970-01-01 00:00:00");
        assert_eq!(super::utc(951_782_400_000_000_000), "2000-02-29 00:00:00");
        assert_eq!(super::utc(1_765_700_000_123_000_000), "2025-12-14 08:13:20");
    }
}
