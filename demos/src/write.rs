//! The streaming writer: a recorder hands it the scene once and then one sample per arm
//! per frame; a thread of its own encodes, compresses and writes.
//!
//! Crash safety: everything goes to `<id>.mcap.partial`, locked while the writer lives,
//! and the MCAP chunk in progress is closed and handed to the OS at least every
//! [`FLUSH_EVERY`], so a killed recorder leaves a file whose every complete chunk can be
//! recovered. [`DemoWriter::finish`] writes the summary, syncs the file, links it to
//! `<id>.mcap` (which fails rather than overwrite an existing demo), removes the partial
//! name and syncs the directory.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::DemoError;
use crate::format::{self, Encoded};
use crate::model::{ArmSample, ArmTrajectory, Demo, DemoInfo, Scene};

/// The longest a written sample waits in memory before it reaches the OS.
pub const FLUSH_EVERY: Duration = Duration::from_millis(250);

/// The suffix of a demo being recorded.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// An arm the recorder will send samples of: its name and joint names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ArmSpec {
    /// `left` or `right`.
    pub arm: String,
    /// Joint names, in the order samples give positions.
    pub joint_names: Vec<String>,
}

enum Command {
    Sample(usize, ArmSample),
    Mark(u64, String),
    Amend(DemoInfo),
    Flush(mpsc::Sender<()>),
    Finish,
}

/// A demonstration being recorded.
pub struct DemoWriter {
    sender: Option<mpsc::Sender<Command>>,
    worker: Option<JoinHandle<Result<Option<File>, DemoError>>>,
    partial: PathBuf,
    path: PathBuf,
    info: DemoInfo,
    arms: Vec<ArmState>,
}

/// What the writer knows of an arm's samples so far.
struct ArmState {
    spec: ArmSpec,
    last_ns: Option<u64>,
    samples: usize,
}

impl DemoWriter {
    /// Starts recording the demo `info` that begins in `scene` with samples of `arms`, to
    /// be finished as `path` (which must not exist). Returns at once: the scene is written
    /// by the writer's thread.
    ///
    /// # Errors
    /// [`DemoError::Field`] for a bad id, scene or arm list; [`DemoError::Exists`] when a
    /// demo (or a recording) of that name is there; [`DemoError::Io`] when the partial file
    /// cannot be made.
    pub fn create(path: &Path, info: DemoInfo, scene: Scene, arms: &[ArmSpec]) -> Result<Self, DemoError> {
        Self::create_with(path, partial_path(path), info, scene, arms)
    }

    /// [`DemoWriter::create`] recording to `partial` instead of `<path>.partial`.
    pub(crate) fn create_with(
        path: &Path,
        partial: PathBuf,
        info: DemoInfo,
        scene: Scene,
        arms: &[ArmSpec],
    ) -> Result<Self, DemoError> {
        let probe = Demo {
            info,
            scene,
            arms: arms
                .iter()
                .map(|a| ArmTrajectory { arm: a.arm.clone(), joint_names: a.joint_names.clone(), samples: Vec::new() })
                .collect(),
            marks: Vec::new(),
        };
        probe.validate()?;
        for a in arms {
            if let Some(bad) = a.joint_names.iter().find(|n| n.is_empty() || n.contains(',')) {
                return Err(DemoError::field(
                    &format!("arms.{}.joint_names", a.arm),
                    format!("`{bad}`: a non-empty name without commas expected"),
                ));
            }
        }
        if path.exists() {
            return Err(DemoError::Exists { path: path.to_path_buf() });
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(DemoError::io(dir, "creating the demo directory"))?;
        }
        let file = File::options().write(true).read(true).create_new(true).open(&partial).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                DemoError::Exists { path: partial.clone() }
            } else {
                DemoError::Io { path: partial.clone(), action: "creating the recording", source: e }
            }
        })?;
        if let Err(e) = lock_recording(&file, &partial) {
            // Made just now and never written: it goes, so nothing is left to recover.
            drop(file);
            let _ = std::fs::remove_file(&partial);
            return Err(e);
        }
        let (sender, receiver) = mpsc::channel();
        let specs = arms.to_vec();
        let worker_path = partial.clone();
        let info = probe.info.clone();
        let worker = std::thread::Builder::new()
            .name(format!("demo writer {}", probe.info.id))
            .spawn(move || work(file, &worker_path, &probe.info, &probe.scene, &specs, &receiver))
            .map_err(DemoError::io(&partial, "starting the writer thread"))?;
        Ok(Self {
            sender: Some(sender),
            worker: Some(worker),
            partial,
            path: path.to_path_buf(),
            info,
            arms: arms.iter().map(|a| ArmState { spec: a.clone(), last_ns: None, samples: 0 }).collect(),
        })
    }

    /// What the demo is, as it will be finished.
    #[must_use]
    pub fn info(&self) -> &DemoInfo {
        &self.info
    }

    /// Marks the start of a segment at `time_ns` (the samples' clock).
    ///
    /// # Errors
    /// [`DemoError::Io`] when the writer's thread has failed.
    pub fn mark(&mut self, time_ns: u64, label: &str) -> Result<(), DemoError> {
        self.send(Command::Mark(time_ns, label.to_owned()))
    }

    /// Says anew what the demo is, to be finished as `path`: a second metadata record
    /// supersedes the first (readers take the last), so nothing recorded is rewritten.
    /// The recording moves beside `path` (its lock goes with it), so that a crash leaves
    /// it where `recover` puts the demo its metadata names.
    ///
    /// # Errors
    /// [`DemoError::Exists`] when a recording of that name is there already;
    /// [`DemoError::Io`].
    pub(crate) fn amend(&mut self, info: DemoInfo, path: PathBuf) -> Result<(), DemoError> {
        let partial = partial_path(&path);
        if partial == self.partial {
            self.send(Command::Amend(info.clone()))?;
        } else {
            // Linked under the new name, amended on disk, then unlinked from the old: until
            // the last step the old name still holds the recording as it was.
            link_new(&self.partial, &partial, "moving the recording")?;
            let moved = sync_dir(&partial)
                .and_then(|()| self.send(Command::Amend(info.clone())))
                .and_then(|()| self.flush())
                .and_then(|()| {
                    std::fs::remove_file(&self.partial).map_err(DemoError::io(&self.partial, "moving the recording"))
                });
            if let Err(e) = moved {
                // Back as it was: one name, and what the recording says it is.
                let _ = std::fs::remove_file(&partial);
                let _ = self.send(Command::Amend(self.info.clone())).and_then(|()| self.flush());
                return Err(e);
            }
            let old = std::mem::replace(&mut self.partial, partial);
            (self.info, self.path) = (info, path);
            return sync_dir(&old);
        }
        self.info = info;
        self.path = path;
        Ok(())
    }

    /// Where it is while being recorded.
    #[must_use]
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// Records one sample of `arm`. Never blocks on the disk: the sample is checked here
    /// and queued for the writer's thread.
    ///
    /// # Errors
    /// [`DemoError::Field`] for an unknown arm, a time not after the arm's previous
    /// sample, a non-finite or non-unit pose, or a joint count that differs from the
    /// arm's; [`DemoError::Io`] when the writer's thread has failed.
    pub fn push(&mut self, arm: &str, sample: ArmSample) -> Result<(), DemoError> {
        let index =
            self.arms.iter().position(|a| a.spec.arm == arm).ok_or_else(|| {
                DemoError::field("arm", format!("`{arm}` was not declared when the recording started"))
            })?;
        let a = &mut self.arms[index];
        sample.validate(&format!("arms.{arm}.samples[{}]", a.samples), a.last_ns, a.spec.joint_names.len())?;
        (a.last_ns, a.samples) = (Some(sample.time_ns), a.samples + 1);
        self.send(Command::Sample(index, sample))
    }

    /// Waits until every sample pushed so far is in a complete chunk handed to the OS.
    ///
    /// # Errors
    /// [`DemoError::Io`] when the writer's thread has failed.
    pub fn flush(&mut self) -> Result<(), DemoError> {
        let (done, wait) = mpsc::channel();
        self.send(Command::Flush(done))?;
        wait.recv().map_err(|_| self.worker_failed())
    }

    fn send(&mut self, command: Command) -> Result<(), DemoError> {
        let sent = self.sender.as_ref().is_some_and(|s| s.send(command).is_ok());
        if sent { Ok(()) } else { Err(self.worker_failed()) }
    }

    /// The worker's own error when it stopped early.
    fn worker_failed(&mut self) -> DemoError {
        self.sender = None;
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => e,
            _ => DemoError::Io {
                path: self.partial.clone(),
                action: "writing the recording",
                source: std::io::Error::other("the writer thread stopped"),
            },
        }
    }

    /// Finishes the demo: summary, sync, and the partial file becomes `<id>.mcap`.
    ///
    /// # Errors
    /// [`DemoError::Io`] for a failed write; [`DemoError::Exists`] when a demo of that name
    /// appeared meanwhile (the recording stays as the partial file then).
    pub fn finish(mut self) -> Result<PathBuf, DemoError> {
        self.send(Command::Finish)?;
        self.sender = None;
        let file = match self.worker.take().map(JoinHandle::join) {
            Some(Ok(Ok(Some(file)))) => file,
            Some(Ok(Err(e))) => return Err(e),
            _ => {
                return Err(DemoError::Io {
                    path: self.partial.clone(),
                    action: "finishing the recording",
                    source: std::io::Error::other("the writer thread stopped"),
                });
            }
        };
        link_new(&self.partial, &self.path, "linking the finished demo")?;
        std::fs::remove_file(&self.partial).map_err(DemoError::io(&self.partial, "removing the partial name"))?;
        drop(file);
        sync_dir(&self.path)?;
        Ok(self.path.clone())
    }
}

impl DemoWriter {
    /// Abandons the recording: the writer stops and the partial file is removed, so that
    /// nothing of it is left in the library.
    ///
    /// # Errors
    /// [`DemoError::Io`] when the partial file cannot be removed.
    pub fn discard(mut self) -> Result<(), DemoError> {
        self.sender = None;
        if let Some(worker) = self.worker.take() {
            // The worker's own outcome does not matter: its file is going.
            let _ = worker.join();
        }
        std::fs::remove_file(&self.partial)
            .map_err(DemoError::io(&self.partial, "removing the discarded recording"))?;
        sync_dir(&self.partial)
    }
}

impl Drop for DemoWriter {
    /// A writer dropped without [`DemoWriter::finish`] flushes what it has and leaves the
    /// partial file, exactly as a crash would, for `recover`.
    fn drop(&mut self) {
        self.sender = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

/// Takes the lock that says a recording's writer is alive.
///
/// # Errors
/// [`DemoError::Busy`] when another holds it, [`DemoError::Io`] when the file system
/// cannot lock.
pub(crate) fn lock_recording(file: &File, path: &Path) -> Result<(), DemoError> {
    file.try_lock().map_err(|e| match e {
        std::fs::TryLockError::WouldBlock => DemoError::Busy { path: path.to_path_buf() },
        std::fs::TryLockError::Error(source) => {
            DemoError::Io { path: path.to_path_buf(), action: "locking the recording", source }
        }
    })
}

/// Links `from` as `to`, which must not exist (a link never replaces a file).
///
/// # Errors
/// [`DemoError::Exists`] when `to` exists, [`DemoError::Io`] naming `to` and `action`
/// otherwise.
fn link_new(from: &Path, to: &Path, action: &'static str) -> Result<(), DemoError> {
    std::fs::hard_link(from, to).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            DemoError::Exists { path: to.to_path_buf() }
        } else {
            DemoError::Io { path: to.to_path_buf(), action, source: e }
        }
    })
}

/// `<id>.mcap.partial` beside `<id>.mcap`.
#[must_use]
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
    name.push(PARTIAL_SUFFIX);
    path.with_file_name(name)
}

/// Syncs the directory holding `path`, so that a rename or link in it is durable.
pub(crate) fn sync_dir(path: &Path) -> Result<(), DemoError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    File::open(dir).and_then(|d| d.sync_all()).map_err(DemoError::io(dir, "syncing the directory"))
}

type Mcap = mcap::Writer<BufWriter<File>>;

/// Schema and channel ids by topic.
struct Channels {
    ids: BTreeMap<String, u16>,
    schemas: BTreeMap<String, u16>,
    sequences: BTreeMap<u16, u32>,
}

impl Channels {
    fn channel(
        &mut self,
        w: &mut Mcap,
        topic: &str,
        message: &Encoded,
        metadata: &BTreeMap<String, String>,
    ) -> mcap::McapResult<u16> {
        if let Some(&id) = self.ids.get(topic) {
            return Ok(id);
        }
        let schema = if let Some(&id) = self.schemas.get(&message.schema_name) {
            id
        } else {
            let id = w.add_schema(&message.schema_name, &message.schema_encoding, &message.schema)?;
            self.schemas.insert(message.schema_name.clone(), id);
            id
        };
        let id = w.add_channel(schema, topic, &message.encoding, metadata)?;
        self.ids.insert(topic.to_owned(), id);
        Ok(id)
    }

    fn write(&mut self, w: &mut Mcap, channel_id: u16, log_time: u64, data: &[u8]) -> mcap::McapResult<()> {
        let sequence = self.sequences.entry(channel_id).or_insert(0);
        *sequence += 1;
        w.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id, sequence: *sequence, log_time, publish_time: log_time },
            data,
        )
    }
}

/// The writer's thread: scene first, then samples as they come, flushing as it goes.
/// Returns the file (still locked) when finished, `None` when abandoned.
fn work(
    file: File,
    path: &Path,
    info: &DemoInfo,
    scene: &Scene,
    arms: &[ArmSpec],
    commands: &mpsc::Receiver<Command>,
) -> Result<Option<File>, DemoError> {
    let failed = |e: mcap::McapError| DemoError::Io {
        path: path.to_path_buf(),
        action: "writing the recording",
        source: std::io::Error::other(e.to_string()),
    };
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .profile("lfd")
        .library(concat!("lfd ", env!("CARGO_PKG_VERSION")))
        .chunk_size(None)
        .create(BufWriter::with_capacity(1 << 20, file))
        .map_err(failed)?;
    w.write_metadata(&mcap::records::Metadata {
        name: format::METADATA_NAME.into(),
        metadata: format::info_metadata(info),
    })
    .map_err(failed)?;
    let mut channels = Channels { ids: BTreeMap::new(), schemas: BTreeMap::new(), sequences: BTreeMap::new() };
    let t0 = info.created_unix_ns;
    for (topic, message) in format::scene_messages(scene, t0) {
        let id = channels.channel(&mut w, topic, &message, &BTreeMap::new()).map_err(failed)?;
        channels.write(&mut w, id, t0, &message.data).map_err(failed)?;
    }
    // Every arm's channels up front, so that an arm without samples is still there.
    let mut arm_channels = Vec::with_capacity(arms.len());
    for spec in arms {
        let metadata = BTreeMap::from([
            ("arm".to_owned(), spec.arm.clone()),
            ("joint_names".to_owned(), spec.joint_names.join(",")),
        ]);
        let probe =
            ArmSample { time_ns: 0, world_from_tool: crate::model::Pose::IDENTITY, gripper_m: 0.0, joints: Vec::new() };
        let [pose, state] = format::sample_messages(&probe, t0);
        let tool = channels.channel(&mut w, &format::tool_topic(&spec.arm), &pose, &metadata).map_err(failed)?;
        let state = channels.channel(&mut w, &format::state_topic(&spec.arm), &state, &metadata).map_err(failed)?;
        arm_channels.push([tool, state]);
    }
    w.flush().map_err(failed)?;
    let mut last_flush = Instant::now();
    let mut dirty = false;
    loop {
        // Wake when the oldest unflushed sample is due, not a full period later.
        let wait = if dirty { FLUSH_EVERY.saturating_sub(last_flush.elapsed()) } else { FLUSH_EVERY };
        let command = match commands.recv_timeout(wait) {
            Ok(c) => Some(c),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                // Abandoned: keep what was recorded, as a crash would.
                w.flush().map_err(failed)?;
                return Ok(None);
            }
        };
        match command {
            Some(Command::Sample(arm, sample)) => {
                let log_time = t0 + sample.time_ns;
                for (id, message) in arm_channels[arm].into_iter().zip(format::sample_messages(&sample, log_time)) {
                    channels.write(&mut w, id, log_time, &message.data).map_err(failed)?;
                }
                dirty = true;
            }
            Some(Command::Mark(time_ns, label)) => {
                let message = format::mark_message(&label);
                let id = channels.channel(&mut w, format::MARKS, &message, &BTreeMap::new()).map_err(failed)?;
                channels.write(&mut w, id, t0 + time_ns, &message.data).map_err(failed)?;
                dirty = true;
            }
            Some(Command::Amend(info)) => {
                w.write_metadata(&mcap::records::Metadata {
                    name: format::METADATA_NAME.into(),
                    metadata: format::info_metadata(&info),
                })
                .map_err(failed)?;
                dirty = true;
            }
            Some(Command::Flush(done)) => {
                w.flush().map_err(failed)?;
                (dirty, last_flush) = (false, Instant::now());
                let _ = done.send(());
            }
            Some(Command::Finish) => {
                w.finish().map_err(failed)?;
                let file = w.into_inner().into_inner().map_err(|e| DemoError::Io {
                    path: path.to_path_buf(),
                    action: "writing the recording",
                    source: e.into_error(),
                })?;
                file.sync_all().map_err(DemoError::io(path, "syncing the recording"))?;
                return Ok(Some(file));
            }
            None => {}
        }
        if dirty && last_flush.elapsed() >= FLUSH_EVERY {
            w.flush().map_err(failed)?;
            (dirty, last_flush) = (false, Instant::now());
        }
    }
}
