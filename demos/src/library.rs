//! The library: `<root>/<task>/<step>/<id>.mcap`, an index of what is there that is
//! rebuilt when stale, a trash folder, and recovery of recordings cut short.
//!
//! The index (`index.json`) caches each demo's metadata keyed by its file's path, size and
//! modification time; whatever no longer matches is read again. It is rewritten under an
//! exclusive lock on `.index.lock` and replaced by rename, so concurrent writers and
//! readers never see half an index, and a lost or damaged index is simply rebuilt.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use serde::{Deserialize, Serialize};

use crate::error::DemoError;
use crate::format::{self, METADATA_NAME};
use crate::model::{DemoInfo, Scene, check_name};
use crate::read::{Recovered, metadata_error, recover_as, scripted_or_nothing};
use crate::write::{ArmSpec, DemoWriter, PARTIAL_SUFFIX};

/// The index file's name.
pub const INDEX: &str = "index.json";
/// The trash folder's name.
pub const TRASH: &str = ".trash";
const INDEX_VERSION: u32 = 1;

/// One demo as the index knows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// What it is.
    pub info: DemoInfo,
    /// Last message time minus the start, nanoseconds.
    pub duration_ns: u64,
    /// Messages in the file.
    pub messages: u64,
    /// Path relative to the library root.
    pub path: PathBuf,
    /// File size, bytes.
    pub size: u64,
    /// Modification time, nanoseconds since the epoch.
    pub mtime_ns: u128,
}

impl Entry {
    /// The order demos are listed in: by task, step, date, then id.
    #[must_use]
    pub fn listing_order(a: &Entry, b: &Entry) -> std::cmp::Ordering {
        fn key(e: &Entry) -> (&str, &str, u64, &str) {
            (&e.info.task, &e.info.step, e.info.created_unix_ns, &e.info.id)
        }
        key(a).cmp(&key(b))
    }
}

#[derive(Debug, Default, Serialize, Deserialize)]
struct Index {
    version: u32,
    entries: Vec<Entry>,
}

/// A file that is in the library tree but is not a readable demo.
#[derive(Debug)]
pub struct Unreadable {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub error: DemoError,
}

/// A demo library rooted at a directory.
#[derive(Debug, Clone)]
pub struct Library {
    root: PathBuf,
}

impl Library {
    /// The library at `root` (created when a demo is first written).
    #[must_use]
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// Its root directory.
    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where the demo `info` lives.
    #[must_use]
    pub fn path_for(&self, info: &DemoInfo) -> PathBuf {
        self.demo_path(&info.task, &info.step, &info.id)
    }

    fn demo_path(&self, task: &str, step: &str, id: &str) -> PathBuf {
        self.root.join(task).join(step).join(format!("{id}.mcap"))
    }

    /// Starts recording a demo into the library.
    ///
    /// # Errors
    /// [`DemoError::Exists`] when any demo of the library has this id; otherwise as
    /// [`DemoWriter::create`].
    pub fn record(&self, info: DemoInfo, scene: Scene, arms: &[ArmSpec]) -> Result<DemoWriter, DemoError> {
        info.validate()?;
        if let Some(existing) = self.finished(&info.id) {
            return Err(DemoError::Exists { path: existing });
        }
        DemoWriter::create(&self.path_for(&info), info, scene, arms)
    }

    /// The finished demo file of this id, wherever in the tree it is.
    #[must_use]
    pub fn finished(&self, id: &str) -> Option<PathBuf> {
        self.demo_files().into_iter().find(|p| file_id(p).as_deref() == Some(id))
    }

    /// Removes what a scripted recording of demo `id` of `task` and `step` cut short left
    /// where it would be recorded (its `<id>.mcap.partial`, its writer gone), so that it
    /// can be performed again: a scripted demo whose outcome was never judged is not one
    /// to recover. A recording of another source is left for [`Library::recover_all`],
    /// and so is one whose metadata is of another format or unreadable; one that kept no
    /// metadata at all holds nothing to recover and goes too. Returns whether a file was
    /// removed.
    ///
    /// # Errors
    /// [`DemoError::Busy`] while its writer is alive; [`DemoError::Io`].
    pub fn discard_unfinished_scripted(&self, task: &str, step: &str, id: &str) -> Result<bool, DemoError> {
        let partial = crate::write::partial_path(&self.demo_path(task, step, id));
        let mut file = match File::options().read(true).write(true).open(&partial) {
            Ok(file) => file,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(DemoError::Io { path: partial, action: "opening the recording", source: e }),
        };
        crate::write::lock_recording(&file, &partial)?;
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut file, &mut bytes).map_err(DemoError::io(&partial, "reading the recording"))?;
        let discard = scripted_or_nothing(&bytes);
        if discard {
            // Removed under its lock, so that no `recover` takes it up meanwhile.
            std::fs::remove_file(&partial).map_err(DemoError::io(&partial, "removing the unfinished recording"))?;
            crate::write::sync_dir(&partial)?;
        }
        drop(file);
        Ok(discard)
    }

    /// Changes the task, step and notes of the demo `writer` is recording, before it is
    /// finished (it will be finished under the new task and step).
    ///
    /// # Errors
    /// [`DemoError::Field`] for a task or step a file could not be named after;
    /// [`DemoError::Exists`] when the new place already holds a demo of this id;
    /// [`DemoError::Io`] when the writer has failed.
    pub fn amend(&self, writer: &mut DemoWriter, task: &str, step: &str, notes: &str) -> Result<(), DemoError> {
        let info =
            DemoInfo { task: task.to_owned(), step: step.to_owned(), notes: notes.to_owned(), ..writer.info().clone() };
        info.validate()?;
        let path = self.path_for(&info);
        if path.exists() {
            return Err(DemoError::Exists { path });
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(DemoError::io(dir, "creating the demo directory"))?;
        }
        writer.amend(info, path)
    }

    /// Every finished demo file in the tree (not the trash), sorted.
    fn demo_files(&self) -> Vec<PathBuf> {
        // lfd writes the extension in lower case; other files are not its demos.
        self.files(|name| std::path::Path::new(name).extension().is_some_and(|e| e == "mcap"))
    }

    /// Every recording cut short (`*.mcap.partial`), sorted.
    #[must_use]
    pub fn partial_files(&self) -> Vec<PathBuf> {
        self.files(|name| name.ends_with(&format!(".mcap{PARTIAL_SUFFIX}")))
    }

    fn files(&self, keep: impl Fn(&str) -> bool) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for task in read_dirs(&self.root) {
            for step in read_dirs(&task) {
                let Ok(entries) = std::fs::read_dir(&step) else { continue };
                for e in entries.flatten() {
                    let path = e.path();
                    if path.file_name().and_then(|n| n.to_str()).is_some_and(&keep) && path.is_file() {
                        out.push(path);
                    }
                }
            }
        }
        out.sort();
        out
    }

    /// Every demo, from the index where it is fresh, reading the files that changed, and
    /// the files that could not be read. Rewrites the index when anything changed and it
    /// can be written (the index is a cache: a read-only library is read all the same).
    #[must_use]
    pub fn entries(&self) -> (Vec<Entry>, Vec<Unreadable>) {
        let index_path = self.root.join(INDEX);
        let old: Index = std::fs::read(&index_path)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .filter(|i: &Index| i.version == INDEX_VERSION)
            .unwrap_or_default();
        let cached: BTreeMap<PathBuf, Entry> = old.entries.iter().map(|e| (e.path.clone(), e.clone())).collect();
        let (mut entries, mut unreadable, mut changed) = (Vec::new(), Vec::new(), false);
        let files = self.demo_files();
        for path in &files {
            let relative = path.strip_prefix(&self.root).unwrap_or(path).to_path_buf();
            let Ok((size, mtime_ns)) = stat(path) else { continue };
            match cached.get(&relative) {
                Some(e) if e.size == size && e.mtime_ns == mtime_ns => entries.push(e.clone()),
                // An unreadable file is not indexed: only a cached entry it replaces (which
                // the count below notices) changes the index.
                _ => match read_entry(path) {
                    Ok((info, duration_ns, messages)) => {
                        changed = true;
                        entries.push(Entry { info, duration_ns, messages, path: relative, size, mtime_ns });
                    }
                    Err(error) => unreadable.push(Unreadable { path: path.clone(), error }),
                },
            }
        }
        changed |= entries.len() != old.entries.len();
        if changed && self.root.is_dir() {
            // The index is a cache: a library it cannot be written to (read-only, full) is
            // still read, from the files.
            let _ = self.write_index(&Index { version: INDEX_VERSION, entries: entries.clone() });
        }
        (entries, unreadable)
    }

    /// Brings the index up to date with the files, as [`Library::entries`] does on the
    /// way, so that later readers of a library just written find it fresh.
    pub fn reindex(&self) {
        let _ = self.entries();
    }

    fn write_index(&self, index: &Index) -> Result<(), DemoError> {
        let lock_path = self.root.join(".index.lock");
        let lock = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(DemoError::io(&lock_path, "opening the index lock"))?;
        lock.lock().map_err(DemoError::io(&lock_path, "locking the index"))?;
        let path = self.root.join(INDEX);
        let tmp = self.root.join(format!(".{INDEX}.{}", std::process::id()));
        let bytes = serde_json::to_vec(index).map_err(|e| DemoError::Io {
            path: path.clone(),
            action: "encoding the index",
            source: e.into(),
        })?;
        std::fs::write(&tmp, bytes).map_err(DemoError::io(&tmp, "writing the index"))?;
        std::fs::rename(&tmp, &path).map_err(DemoError::io(&path, "replacing the index"))
    }

    /// The demo with this id.
    ///
    /// # Errors
    /// [`DemoError::NotFound`], or why the file of that id cannot be read.
    pub fn find(&self, id: &str) -> Result<Entry, DemoError> {
        let (entries, unreadable) = self.entries();
        if let Some(entry) = entries.into_iter().find(|e| e.info.id == id) {
            return Ok(entry);
        }
        // A file of that name that cannot be read says why, rather than "no such demo".
        match unreadable.into_iter().find(|u| file_id(&u.path).as_deref() == Some(id)) {
            Some(u) => Err(u.error),
            None => Err(DemoError::NotFound { id: id.to_owned(), library: self.root.clone() }),
        }
    }

    /// The absolute path of an entry.
    #[must_use]
    pub fn absolute(&self, entry: &Entry) -> PathBuf {
        self.root.join(&entry.path)
    }

    /// Moves the demo to the trash (`<root>/.trash/<task>/<step>/`, as `<id>.mcap`, or
    /// `<id>.N.mcap` beside an earlier one of that id), from where moving it back as
    /// `<id>.mcap` restores it. A trashed file is never replaced. Returns where it went.
    ///
    /// # Errors
    /// [`DemoError::NotFound`] or [`DemoError::Io`].
    pub fn remove(&self, id: &str) -> Result<PathBuf, DemoError> {
        check_name("id", id)?;
        let entry = self.find(id)?;
        let from = self.absolute(&entry);
        let dir = self.root.join(TRASH).join(&entry.info.task).join(&entry.info.step);
        std::fs::create_dir_all(&dir).map_err(DemoError::io(&dir, "creating the trash folder"))?;
        // Linked under a free name (a link never replaces a file), then unlinked here.
        let mut n = 0;
        let to = loop {
            let to = dir.join(if n == 0 { format!("{id}.mcap") } else { format!("{id}.{n}.mcap") });
            match std::fs::hard_link(&from, &to) {
                Ok(()) => break to,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => n += 1,
                Err(e) => return Err(DemoError::Io { path: from, action: "moving the demo to the trash", source: e }),
            }
        };
        crate::write::sync_dir(&to)?;
        std::fs::remove_file(&from).map_err(DemoError::io(&from, "moving the demo to the trash"))?;
        crate::write::sync_dir(&from)?;
        self.reindex();
        Ok(to)
    }

    /// Recovers every recording cut short ([`crate::read::recover`]), or says why it
    /// cannot; finished demos are not touched. A scripted recording is not one to recover
    /// (its outcome was never judged): it is left as it is, for the scripted run to
    /// perform again ([`Library::discard_unfinished_scripted`]), and reported as
    /// [`DemoError::Unjudged`].
    #[must_use]
    pub fn recover_all(&self) -> Vec<(PathBuf, Result<Recovered, DemoError>)> {
        self.partial_files()
            .into_iter()
            .map(|p| {
                let r = recover_as(&p, false);
                (p, r)
            })
            .collect()
    }
}

fn read_dirs(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut out: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir() && !p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.')))
        .collect();
    out.sort();
    out
}

fn file_id(path: &Path) -> Option<String> {
    path.file_name()?.to_str()?.strip_suffix(".mcap").map(str::to_owned)
}

fn stat(path: &Path) -> std::io::Result<(u64, u128)> {
    let m = std::fs::metadata(path)?;
    let mtime = m.modified()?.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    Ok((m.len(), mtime))
}

/// A demo's metadata, duration and message count from its summary alone (no scene
/// decoding), so that indexing is fast.
fn read_entry(path: &Path) -> Result<(DemoInfo, u64, u64), DemoError> {
    let bytes = std::fs::read(path).map_err(DemoError::io(path, "reading the demo"))?;
    let Some(summary_start) = intact_summary_start(&bytes) else {
        return Err(DemoError::corrupt(
            path,
            "the summary section is missing or fails its CRC: the file is damaged or unfinished",
        ));
    };
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| DemoError::corrupt(path, format!("summary: {e}")))?
        .ok_or_else(|| DemoError::corrupt(path, "no summary: the file is not finished"))?;
    // The last record says what the demo is: an amended recording has two.
    let index = summary
        .metadata_indexes
        .iter()
        .rfind(|m| m.name == METADATA_NAME)
        .ok_or_else(|| DemoError::corrupt(path, format!("no `{METADATA_NAME}` metadata: not an lfd demo")))?;
    // The reader slices where the index points without checking it: the record must lie
    // in the data section, after the magic and before the summary.
    let inside = index.offset >= MAGIC_LEN
        && index.offset.checked_add(index.length).is_some_and(|end| end <= summary_start as u64);
    if !inside {
        return Err(DemoError::corrupt(
            path,
            format!(
                "the `{METADATA_NAME}` metadata index points at {} bytes from offset {}, outside the data section \
                 (bytes {MAGIC_LEN} to {summary_start})",
                index.length, index.offset
            ),
        ));
    }
    let metadata =
        mcap::read::metadata(&bytes, index).map_err(|e| DemoError::corrupt(path, format!("metadata: {e}")))?;
    let info = format::info_from_metadata(&metadata.metadata)
        .map_err(|(field, message)| metadata_error(path, &field, &message))?;
    if file_id(path).as_deref() != Some(info.id.as_str()) {
        return Err(DemoError::corrupt(path, format!("the file's name does not match its id `{}`", info.id)));
    }
    let stats = summary.stats.unwrap_or_default();
    let duration_ns = stats.message_end_time.saturating_sub(info.created_unix_ns);
    Ok((info, duration_ns, stats.message_count))
}

/// The length of the MCAP magic that opens and closes a file.
const MAGIC_LEN: u64 = 8;

/// Where the summary starts, when the file ends with a footer whose summary CRC matches
/// the summary bytes; the summary is parsed only then, since its parser trusts the length
/// fields it reads.
fn intact_summary_start(bytes: &[u8]) -> Option<usize> {
    // ... summary | footer: opcode, length (20), summary_start, summary_offset_start, crc | magic
    const MAGIC: usize = MAGIC_LEN as usize;
    const FOOTER: usize = 1 + 8 + 20;
    let footer_at = bytes.len().checked_sub(MAGIC + FOOTER)?;
    let footer = &bytes[footer_at..bytes.len() - MAGIC];
    let u64_at = |o: usize| u64::from_le_bytes(footer[o..o + 8].try_into().unwrap_or_default());
    let crc_at = FOOTER - 4;
    let stored = u32::from_le_bytes(footer[crc_at..crc_at + 4].try_into().unwrap_or_default());
    let start = usize::try_from(u64_at(9)).ok()?;
    (footer[0] == mcap::records::op::FOOTER
        && start > 0
        && start <= footer_at
        && stored == crc32fast::hash(&bytes[start..footer_at + crc_at]))
    .then_some(start)
}
