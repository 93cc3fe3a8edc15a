//! Reading demo files back into the model, checking them, and recovering recordings cut
//! short.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::DemoError;
use crate::format::{self, METADATA_NAME, RECORD_LIMIT};
use crate::model::{ArmSample, ArmTrajectory, Demo, DemoInfo, FORMAT_VERSION, Mark, Scene};
use crate::write::{ArmSpec, DemoWriter};

/// What one channel is.
#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    schema: String,
    encoding: String,
    metadata: BTreeMap<String, String>,
}

/// The records of a file, as far as they could be read.
#[derive(Debug, Default)]
struct Scan {
    info: Option<Result<DemoInfo, (String, String)>>,
    channels: BTreeMap<u16, ChannelInfo>,
    messages: Vec<(u16, u64, Vec<u8>)>,
    /// Why reading stopped before the end, if it did.
    stopped: Option<String>,
    /// Whether the file ends with a summary, footer and magic.
    complete: bool,
}

/// Schema names each fixed topic must have.
const SCENE_SCHEMAS: [(&str, &str); 5] = [
    (format::CAMERA, "foxglove.CameraCalibration"),
    (format::CAMERA_POSE, "foxglove.FrameTransform"),
    (format::IMAGE, "foxglove.RawImage"),
    (format::DEPTH, "foxglove.RawImage"),
    (format::CLOUD, "foxglove.PointCloud"),
];

/// Reads the records of `bytes` in order; `lenient` accepts a file without an end (a
/// recording cut short). Chunks are checked against their CRC before any of their records
/// is used, so a damaged chunk contributes nothing.
fn scan(bytes: &[u8], lenient: bool) -> Scan {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut out = Scan::default();
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(lenient)
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(!lenient)
            .with_validate_summary_section_crc(!lenient)
            .with_record_length_limit(RECORD_LIMIT),
    );
    let mut cursor = 0;
    while let Some(event) = reader.next_event() {
        let record = match event {
            Ok(LinearReadEvent::ReadRequest(want)) => {
                let take = want.min(bytes.len() - cursor);
                reader.insert(take).copy_from_slice(&bytes[cursor..cursor + take]);
                reader.notify_read(take);
                cursor += take;
                continue;
            }
            // Only the records a demo needs are parsed, and only once their length fields
            // fit the record: the parser reserves what a length field claims before reading.
            Ok(LinearReadEvent::Record { opcode, .. }) if !needed(opcode) => continue,
            Ok(LinearReadEvent::Record { data, opcode }) if !lengths_fit(opcode, data) => {
                Err(mcap::McapError::RecordTooLarge { opcode, len: data.len() as u64 })
            }
            Ok(LinearReadEvent::Record { data, opcode }) => mcap::parse_record(opcode, data),
            Err(e) => Err(e),
        };
        match record {
            Err(e) => {
                out.stopped = Some(describe(&e));
                break;
            }
            Ok(mcap::records::Record::Metadata(m)) if m.name == METADATA_NAME => {
                out.info = Some(format::info_from_metadata(&m.metadata));
            }
            Ok(mcap::records::Record::Schema { header, .. }) => {
                schemas.insert(header.id, (header.name, header.encoding));
            }
            Ok(mcap::records::Record::Channel(c)) => {
                let (schema, _) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                out.channels.insert(
                    c.id,
                    ChannelInfo { topic: c.topic, schema, encoding: c.message_encoding, metadata: c.metadata },
                );
            }
            Ok(mcap::records::Record::Message { header, data }) => {
                out.messages.push((header.channel_id, header.log_time, data.into_owned()));
            }
            Ok(mcap::records::Record::Footer(_)) => out.complete = true,
            Ok(_) => {}
        }
    }
    out
}

fn needed(opcode: u8) -> bool {
    use mcap::records::op;
    matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA | op::FOOTER)
}

/// Whether every length-prefixed field of a schema, channel or metadata record (and the
/// fixed part of a message or footer) lies within the record's `body`.
fn lengths_fit(opcode: u8, body: &[u8]) -> bool {
    use mcap::records::op;
    let mut at = 0usize;
    let u32_at = |at: usize| body.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    // A u32 length and that many bytes.
    let mut field = |at: &mut usize| match u32_at(*at) {
        Some(n) if n <= body.len() - *at - 4 => {
            *at += 4 + n;
            true
        }
        _ => false,
    };
    let map = |at: &mut usize, field: &mut dyn FnMut(&mut usize) -> bool| {
        let Some(n) = u32_at(*at) else { return false };
        let end = *at + 4 + n;
        if end > body.len() {
            return false;
        }
        *at += 4;
        while *at < end {
            if !(field(at) && field(at)) {
                return false;
            }
        }
        *at == end
    };
    match opcode {
        op::SCHEMA => {
            at = 2;
            body.len() >= 2 && field(&mut at) && field(&mut at) && field(&mut at)
        }
        op::CHANNEL => {
            at = 4;
            body.len() >= 4 && field(&mut at) && field(&mut at) && map(&mut at, &mut field)
        }
        op::METADATA => field(&mut at) && map(&mut at, &mut field),
        op::MESSAGE => body.len() >= 22,
        op::FOOTER => body.len() >= 20,
        _ => true,
    }
}

/// A reader error in words a user can act on.
fn describe(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::BadChunkCrc { saved, calculated } => {
            format!("chunk CRC mismatch (stored {saved:08x}, computed {calculated:08x}): the data is damaged")
        }
        mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc => {
            "truncated: a record (chunk) is cut off".into()
        }
        mcap::McapError::BadMagic => "not an MCAP file (bad magic bytes): truncated or not a demo".into(),
        other => format!("bad MCAP structure: {other}"),
    }
}

/// Reads a finished demo file, checking its structure, chunk CRCs, schemas and values.
///
/// # Errors
/// [`DemoError::Io`] when it cannot be read, [`DemoError::Version`] for another format
/// version, [`DemoError::Corrupt`] naming what is wrong otherwise.
pub fn read_demo(path: &Path) -> Result<Demo, DemoError> {
    let bytes = std::fs::read(path).map_err(DemoError::io(path, "reading the demo"))?;
    read_demo_bytes(&bytes, path)
}

/// [`read_demo`] on bytes already in memory; `path` names them in errors.
///
/// # Errors
/// As [`read_demo`].
pub fn read_demo_bytes(bytes: &[u8], path: &Path) -> Result<Demo, DemoError> {
    let scan = scan(bytes, false);
    if let Some(why) = &scan.stopped {
        return Err(DemoError::corrupt(path, why.clone()));
    }
    if !scan.complete {
        return Err(DemoError::corrupt(
            path,
            "no footer: the file is not finished (a recording cut short? try `lfd demos recover`)",
        ));
    }
    let summary =
        mcap::Summary::read(bytes).map_err(|e| DemoError::corrupt(path, format!("summary: {}", describe(&e))))?;
    let demo = assemble(&scan, path, false)?;
    if let Some(stats) = summary.and_then(|s| s.stats)
        && stats.message_count != scan.messages.len() as u64
    {
        return Err(DemoError::corrupt(
            path,
            format!("summary counts {} messages, the data holds {}", stats.message_count, scan.messages.len()),
        ));
    }
    Ok(demo)
}

/// What is wrong with the metadata of the demo file `path`, as
/// [`format::info_from_metadata`] names it: [`DemoError::Version`] for another format
/// version, [`DemoError::Corrupt`] naming the field otherwise.
pub(crate) fn metadata_error(path: &Path, field: &str, message: &str) -> DemoError {
    if field == "format_version" {
        DemoError::Version { path: path.to_path_buf(), found: message.to_owned(), supported: FORMAT_VERSION }
    } else {
        DemoError::corrupt(path, format!("metadata `{field}`: {message}"))
    }
}

/// The demo's model from scanned records. `partial` accepts arms whose last sample lost
/// one of its two messages (cut between them), dropping that sample.
fn assemble(scan: &Scan, path: &Path, partial: bool) -> Result<Demo, DemoError> {
    let info = match &scan.info {
        None => return Err(DemoError::corrupt(path, format!("no `{METADATA_NAME}` metadata record: not an lfd demo"))),
        Some(Err((field, message))) => return Err(metadata_error(path, field, message)),
        Some(Ok(info)) => info.clone(),
    };
    let by_topic = |topic: &str| scan.channels.iter().find(|(_, c)| c.topic == topic).map(|(id, c)| (*id, c));
    let single = |topic: &str, schema: &str| -> Result<&[u8], DemoError> {
        let (id, channel) = by_topic(topic).ok_or_else(|| DemoError::corrupt(path, format!("no channel `{topic}`")))?;
        if channel.schema != schema || channel.encoding != "protobuf" {
            return Err(DemoError::corrupt(
                path,
                format!(
                    "channel `{topic}`: schema {schema} (protobuf) expected, found {} ({})",
                    channel.schema, channel.encoding
                ),
            ));
        }
        let mut found = scan.messages.iter().filter(|m| m.0 == id);
        match (found.next(), found.next()) {
            (Some(m), None) => Ok(&m.2),
            (None, _) => Err(DemoError::corrupt(path, format!("channel `{topic}` has no message"))),
            (Some(_), Some(_)) => Err(DemoError::corrupt(path, format!("channel `{topic}` has more than one message"))),
        }
    };
    let bad = |what: String| DemoError::corrupt(path, what);
    let [camera, pose, image, depth, cloud] = SCENE_SCHEMAS.map(|(topic, schema)| single(topic, schema));
    let camera = format::decode_camera(camera?, pose?).map_err(bad)?;
    let rgb = format::decode_image(image?, format::IMAGE, "rgb8", &camera).map_err(bad)?;
    let depth_bytes = format::decode_image(depth?, format::DEPTH, "32FC1", &camera).map_err(bad)?;
    let depth_m = depth_bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let cloud = format::decode_cloud(cloud?).map_err(bad)?;
    let scene = Scene { camera, rgb, depth_m, cloud };

    let mut arms = Vec::new();
    for (id, channel) in &scan.channels {
        let Some(arm) = channel.topic.strip_prefix('/').and_then(|t| t.strip_suffix("/tool")) else { continue };
        let state_topic = format::state_topic(arm);
        let (state_id, state) = by_topic(&state_topic)
            .ok_or_else(|| DemoError::corrupt(path, format!("channel `{}` without `{state_topic}`", channel.topic)))?;
        if channel.schema != "foxglove.PoseInFrame" || state.schema != "lfd.ArmState" || state.encoding != "json" {
            return Err(DemoError::corrupt(
                path,
                format!("channels of arm `{arm}`: foxglove.PoseInFrame and lfd.ArmState (json) expected"),
            ));
        }
        let joint_names: Vec<String> = state
            .metadata
            .get("joint_names")
            .map(|n| n.split(',').filter(|s| !s.is_empty()).map(str::to_owned).collect())
            .ok_or_else(|| {
                DemoError::corrupt(path, format!("channel `{state_topic}`: metadata `joint_names` missing"))
            })?;
        let poses: Vec<(u64, &[u8])> =
            scan.messages.iter().filter(|m| m.0 == *id).map(|m| (m.1, m.2.as_slice())).collect();
        let states: Vec<(u64, &[u8])> =
            scan.messages.iter().filter(|m| m.0 == state_id).map(|m| (m.1, m.2.as_slice())).collect();
        let paired = if partial { poses.len().min(states.len()) } else { poses.len() };
        if states.len() != poses.len() && !(partial && poses.len().abs_diff(states.len()) <= 1) {
            return Err(DemoError::corrupt(
                path,
                format!("arm `{arm}`: {} poses but {} states", poses.len(), states.len()),
            ));
        }
        let mut samples = Vec::with_capacity(paired);
        for (k, ((t, pose), (ts, state))) in poses.iter().zip(&states).take(paired).enumerate() {
            if t != ts || *t < info.created_unix_ns {
                return Err(DemoError::corrupt(
                    path,
                    format!("arm `{arm}` sample {k}: pose and state times differ or precede the start"),
                ));
            }
            let world_from_tool = format::decode_tool(pose, &channel.topic).map_err(bad)?;
            let state = format::decode_state(state, &state_topic).map_err(bad)?;
            samples.push(ArmSample {
                time_ns: t - info.created_unix_ns,
                world_from_tool,
                gripper_m: state.gripper_m,
                joints: state.joints,
            });
        }
        arms.push(ArmTrajectory { arm: arm.to_owned(), joint_names, samples });
    }
    let mut marks = Vec::new();
    if let Some((id, channel)) = by_topic(format::MARKS) {
        if channel.schema != "lfd.Mark" || channel.encoding != "json" {
            return Err(DemoError::corrupt(path, format!("channel `{}`: lfd.Mark (json) expected", format::MARKS)));
        }
        for (_, t, data) in scan.messages.iter().filter(|m| m.0 == id) {
            let label = format::decode_mark(data).map_err(bad)?;
            marks.push(Mark { time_ns: t.saturating_sub(info.created_unix_ns), label });
        }
        marks.sort_by_key(|m| m.time_ns);
    }
    let demo = Demo { info, scene, arms, marks };
    demo.validate().map_err(|e| DemoError::corrupt(path, format!("values: {e}")))?;
    Ok(demo)
}

/// Whether the bytes of a recording cut short are those of a scripted demo (its last
/// metadata record says so, however little else survived) or hold no metadata record at
/// all, and so nothing to recover; metadata of another format version, or unreadable, is
/// neither.
pub(crate) fn scripted_or_nothing(bytes: &[u8]) -> bool {
    match scan(bytes, true).info {
        None => true,
        Some(Ok(info)) => info.source == crate::model::Source::Scripted,
        Some(Err(_)) => false,
    }
}

/// The demo a recording cut short holds, from every complete chunk (what [`recover`]
/// writes out); `path` names the bytes in errors.
///
/// # Errors
/// [`DemoError::Version`], or [`DemoError::Corrupt`] when not even the scene survived.
pub fn read_partial_bytes(bytes: &[u8], path: &Path) -> Result<Demo, DemoError> {
    let scan = scan(bytes, true);
    assemble(&scan, path, true).map_err(|e| match e {
        DemoError::Corrupt { path, what } => DemoError::Corrupt {
            path,
            what: format!(
                "cannot recover: {what}{}",
                scan.stopped.as_ref().map(|s| format!(" (reading stopped: {s})")).unwrap_or_default()
            ),
        },
        other => other,
    })
}

/// What [`recover`] made of a partial file.
#[derive(Debug)]
pub struct Recovered {
    /// The finished demo.
    pub path: PathBuf,
    /// Samples kept, over all arms.
    pub samples: usize,
}

/// Turns a partial recording (`<id>.mcap.partial`) into the demo `<id>.mcap` (the id its
/// metadata gives) from every complete chunk, then removes the partial file. A finished
/// demo is never touched, and a recording whose writer is still alive (its lock held) is
/// left alone. A recording whose demo is there already, written by a recovery of it that
/// stopped before it removed the partial file (the demo it writes, to the last sample and
/// mark), is only removed. [`crate::Library::recover_all`] leaves scripted recordings alone; this
/// recovers any.
///
/// # Errors
/// [`DemoError::Busy`] for a live recording, [`DemoError::Exists`] when another demo of
/// that id is there already, [`DemoError::Corrupt`] when not even the scene survived.
pub fn recover(partial: &Path) -> Result<Recovered, DemoError> {
    recover_as(partial, true)
}

/// [`recover`], refusing a scripted recording ([`DemoError::Unjudged`]) unless
/// `scripted_too`; the partial file is left as it is then.
pub(crate) fn recover_as(partial: &Path, scripted_too: bool) -> Result<Recovered, DemoError> {
    let file = std::fs::File::options()
        .read(true)
        .write(true)
        .open(partial)
        .map_err(DemoError::io(partial, "opening the recording"))?;
    crate::write::lock_recording(&file, partial)?;
    // A writer that stopped between linking the finished demo and removing the partial
    // name left two names for one file: the demo is whole, only the name goes.
    let finished = finished_path(partial);
    if same_file(partial, &finished) {
        let demo = read_demo(&finished)?;
        drop(file);
        std::fs::remove_file(partial).map_err(DemoError::io(partial, "removing the partial name"))?;
        return Ok(Recovered { path: finished, samples: demo.arms.iter().map(|a| a.samples.len()).sum() });
    }
    let bytes = std::fs::read(partial).map_err(DemoError::io(partial, "reading the recording"))?;
    let demo = read_partial_bytes(&bytes, partial)?;
    if !scripted_too && demo.info.source == crate::model::Source::Scripted {
        return Err(DemoError::Unjudged { path: partial.to_path_buf() });
    }
    // The demo is named by its own id, beside the recording.
    let path = partial.with_file_name(format!("{}.mcap", demo.info.id));
    let samples = demo.arms.iter().map(|a| a.samples.len()).sum();
    let mut info = demo.info.clone();
    let note = format!("recovered from an unfinished recording ({samples} samples)");
    info.notes = if info.notes.is_empty() { note } else { format!("{}; {note}", info.notes) };
    // The rewrite goes through the ordinary writer, recording to a scratch name that
    // `recover` never picks up; a stale one from an interrupted recovery is replaced.
    let mut scratch = path.clone().into_os_string();
    scratch.push(".recovering");
    let scratch = PathBuf::from(scratch);
    if path.exists() {
        if !is_recovered(&path, &info, &demo) {
            return Err(DemoError::Exists { path });
        }
        // Recovered already by a recovery stopped before the recording went: it goes now,
        // and so does the scratch name when that recovery left it too.
        drop(file);
        if same_file(&scratch, &path) {
            let _ = std::fs::remove_file(&scratch);
        }
        std::fs::remove_file(partial).map_err(DemoError::io(partial, "removing the recovered recording"))?;
        crate::write::sync_dir(partial)?;
        return Ok(Recovered { path, samples });
    }
    let specs: Vec<ArmSpec> =
        demo.arms.iter().map(|a| ArmSpec { arm: a.arm.clone(), joint_names: a.joint_names.clone() }).collect();
    let _ = std::fs::remove_file(&scratch);
    let mut writer = DemoWriter::create_with(&path, scratch, info, demo.scene.clone(), &specs)?;
    for arm in &demo.arms {
        for s in &arm.samples {
            writer.push(&arm.arm, s.clone())?;
        }
    }
    for m in &demo.marks {
        writer.mark(m.time_ns, &m.label)?;
    }
    let rewritten = writer.finish()?;
    drop(file);
    std::fs::remove_file(partial).map_err(DemoError::io(partial, "removing the recovered recording"))?;
    crate::write::sync_dir(&path)?;
    Ok(Recovered { path: rewritten, samples })
}

/// Whether the demo file `path` is what recovering the recording of `demo` writes: its
/// `info` (the recording's, noted as recovered) and every sample and mark of `demo`, so
/// that the recording holds nothing more.
fn is_recovered(path: &Path, info: &DemoInfo, demo: &Demo) -> bool {
    read_demo(path).is_ok_and(|d| d.info == *info && d.arms == demo.arms && d.marks == demo.marks)
}

/// The finished demo's path of the recording `partial` (`<id>.mcap.partial` ->
/// `<id>.mcap`), byte for byte, whatever the encoding of the names.
fn finished_path(partial: &Path) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    let bytes = partial.as_os_str().as_bytes();
    let stem = bytes.strip_suffix(crate::write::PARTIAL_SUFFIX.as_bytes()).unwrap_or(bytes);
    PathBuf::from(std::ffi::OsStr::from_bytes(stem))
}

/// Whether two paths name the same file (one inode: a hard link).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}
