//! How a demonstration is laid out in an MCAP file: its metadata record, its topics, and
//! their messages (foxglove protobuf schemas where one exists, JSON schema otherwise).
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/scene/camera` | `foxglove.CameraCalibration` | 1 |
//! | `/scene/camera_pose` | `foxglove.FrameTransform` (`world` -> `camera`) | 1 |
//! | `/scene/image` | `foxglove.RawImage` (`rgb8`) | 1 |
//! | `/scene/depth` | `foxglove.RawImage` (`32FC1`, metres) | 1 |
//! | `/scene/cloud` | `foxglove.PointCloud` (`x y z` f32, `red green blue` u8, `u v` u16, `prob_k` f32) | 1 |
//! | `/<arm>/tool` | `foxglove.PoseInFrame` (`world_from_tool`) | one per sample |
//! | `/<arm>/state` | `lfd.ArmState` (JSON: `gripper_m`, `joints`) | one per sample |
//! | `/marks` | `lfd.Mark` (JSON: `label`) | one per mark, when there are marks |
//!
//! The metadata record `lfd.demo` holds `format_version`, `id`, `task`, `step`,
//! `created_unix_ns`, `source`, `notes` and, for generated scenes, `origin`; `/<arm>/state`
//! channels name their joints in the channel metadata (`joint_names`, comma-separated).
//! Message log times are `created_unix_ns` plus the sample's time.

use std::collections::BTreeMap;

use foxglove::bytes::Bytes;
use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{
    CameraCalibration, FrameTransform, PackedElementField, PointCloud, Pose as FoxPose, PoseInFrame, Quaternion,
    RawImage, Timestamp, Vector3,
};
use foxglove::{Decode, Encode};
use serde::{Deserialize, Serialize};

use crate::model::{ArmSample, Camera, Cloud, DemoInfo, FORMAT_VERSION, Pose, Scene, Source};

/// Name of the metadata record that says what the demonstration is.
pub const METADATA_NAME: &str = "lfd.demo";
/// The scene's topics.
pub const CAMERA: &str = "/scene/camera";
/// The camera's pose.
pub const CAMERA_POSE: &str = "/scene/camera_pose";
/// The RGB image.
pub const IMAGE: &str = "/scene/image";
/// The depth image.
pub const DEPTH: &str = "/scene/depth";
/// The cloud.
pub const CLOUD: &str = "/scene/cloud";
/// Segment marks.
pub const MARKS: &str = "/marks";
/// The world frame's name.
pub const WORLD: &str = "world";
/// The camera's frame name.
pub const CAMERA_FRAME: &str = "camera";

/// The tool-pose topic of an arm.
#[must_use]
pub fn tool_topic(arm: &str) -> String {
    format!("/{arm}/tool")
}

/// The gripper-and-joints topic of an arm.
#[must_use]
pub fn state_topic(arm: &str) -> String {
    format!("/{arm}/state")
}

/// The JSON message of `/<arm>/state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmState {
    /// Gap between the pads, metres.
    pub gripper_m: f64,
    /// Joint positions, radians.
    pub joints: Vec<f64>,
}

/// The JSON schema of [`ArmState`].
pub const ARM_STATE_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "lfd.ArmState",
  "description": "Gripper opening and arm joint positions of one arm at one instant",
  "type": "object",
  "properties": {
    "gripper_m": { "type": "number", "minimum": 0, "description": "gap between the gripper pads, metres" },
    "joints": { "type": "array", "items": { "type": "number" }, "description": "joint positions in the order of the channel's joint_names, radians" }
  },
  "required": ["gripper_m", "joints"],
  "additionalProperties": false
}"#;

/// The JSON message of `/marks`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkMessage {
    /// What the segment that starts here is.
    pub label: String,
}

/// The JSON schema of [`MarkMessage`].
pub const MARK_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "lfd.Mark",
  "description": "The demonstrator marked the start of a segment at this message's time",
  "type": "object",
  "properties": { "label": { "type": "string", "description": "what the segment is; may be empty" } },
  "required": ["label"],
  "additionalProperties": false
}"#;

/// A message ready to be written: schema (name, encoding, data), message encoding, bytes.
pub(crate) struct Encoded {
    /// Schema name.
    pub schema_name: String,
    /// Schema encoding (`protobuf`, `jsonschema`).
    pub schema_encoding: String,
    /// Schema data.
    pub schema: Vec<u8>,
    /// Message encoding (`protobuf`, `json`).
    pub encoding: String,
    /// The message.
    pub data: Vec<u8>,
}

fn protobuf<M: Encode>(message: &M) -> Encoded {
    let schema = M::get_schema().map(|s| (s.name, s.encoding, s.data.into_owned())).unwrap_or_default();
    let mut data = Vec::new();
    // Encoding into a Vec cannot run out of room, the only way prost's encode fails.
    let _ = message.encode(&mut data);
    Encoded {
        schema_name: schema.0,
        schema_encoding: schema.1,
        schema: schema.2,
        encoding: M::get_message_encoding(),
        data,
    }
}

/// The metadata record's map.
#[must_use]
pub(crate) fn info_metadata(info: &DemoInfo) -> BTreeMap<String, String> {
    let mut map = BTreeMap::from([
        ("format_version".into(), FORMAT_VERSION.to_string()),
        ("id".into(), info.id.clone()),
        ("task".into(), info.task.clone()),
        ("step".into(), info.step.clone()),
        ("created_unix_ns".into(), info.created_unix_ns.to_string()),
        ("source".into(), info.source.name().into()),
        ("notes".into(), info.notes.clone()),
    ]);
    if let Some(origin) = &info.origin {
        map.insert("origin".into(), origin.clone());
    }
    map
}

/// What is wrong with a metadata map, if anything: `Err((field, message))`; a version
/// other than ours is `Err(("format_version", found))`.
pub(crate) fn info_from_metadata(map: &BTreeMap<String, String>) -> Result<DemoInfo, (String, String)> {
    let get = |k: &str| map.get(k).cloned().ok_or_else(|| (k.to_owned(), "missing".to_owned()));
    let version = get("format_version")?;
    if version != FORMAT_VERSION.to_string() {
        return Err(("format_version".into(), version));
    }
    let created = get("created_unix_ns")?;
    let info = DemoInfo {
        id: get("id")?,
        task: get("task")?,
        step: get("step")?,
        created_unix_ns: created
            .parse()
            .map_err(|_| ("created_unix_ns".to_owned(), format!("`{created}` is not a time in nanoseconds")))?,
        source: Source::parse(&get("source")?).map_err(|e| ("source".to_owned(), e.to_string()))?,
        notes: get("notes")?,
        origin: map.get("origin").cloned(),
    };
    info.validate().map_err(|e| ("info".to_owned(), e.to_string()))?;
    Ok(info)
}

fn timestamp(unix_ns: u64) -> Timestamp {
    let sec = u32::try_from(unix_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (unix_ns % 1_000_000_000) as u32)
}

fn fox_pose(p: &Pose) -> FoxPose {
    let [x, y, z] = p.translation;
    let [qx, qy, qz, qw] = p.rotation_xyzw;
    FoxPose { position: Some(Vector3 { x, y, z }), orientation: Some(Quaternion { x: qx, y: qy, z: qz, w: qw }) }
}

fn our_pose(p: Option<&FoxPose>) -> Option<Pose> {
    let p = p?;
    let (t, q) = (p.position.as_ref()?, p.orientation.as_ref()?);
    Some(Pose { translation: [t.x, t.y, t.z], rotation_xyzw: [q.x, q.y, q.z, q.w] })
}

/// The scene's five messages, in topic order [`CAMERA`], [`CAMERA_POSE`], [`IMAGE`],
/// [`DEPTH`], [`CLOUD`].
#[must_use]
pub(crate) fn scene_messages(scene: &Scene, unix_ns: u64) -> Vec<(&'static str, Encoded)> {
    let c = &scene.camera;
    let stamp = Some(timestamp(unix_ns));
    let calibration = CameraCalibration {
        timestamp: stamp,
        frame_id: CAMERA_FRAME.into(),
        width: c.width,
        height: c.height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: vec![c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![c.fx, 0.0, c.cx, 0.0, 0.0, c.fy, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    };
    let pose = fox_pose(&c.world_from_camera);
    let transform = FrameTransform {
        timestamp: stamp,
        parent_frame_id: WORLD.into(),
        child_frame_id: CAMERA_FRAME.into(),
        translation: pose.position,
        rotation: pose.orientation,
    };
    let image = RawImage {
        timestamp: stamp,
        frame_id: CAMERA_FRAME.into(),
        width: c.width,
        height: c.height,
        encoding: "rgb8".into(),
        step: 3 * c.width,
        data: Bytes::from(scene.rgb.clone()),
    };
    let depth = RawImage {
        timestamp: stamp,
        frame_id: CAMERA_FRAME.into(),
        width: c.width,
        height: c.height,
        encoding: "32FC1".into(),
        step: 4 * c.width,
        data: Bytes::from(scene.depth_m.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<u8>>()),
    };
    vec![
        (CAMERA, protobuf(&calibration)),
        (CAMERA_POSE, protobuf(&transform)),
        (IMAGE, protobuf(&image)),
        (DEPTH, protobuf(&depth)),
        (CLOUD, protobuf(&point_cloud(&scene.cloud, stamp))),
    ]
}

/// The largest record (or decompressed chunk) a reader accepts, bytes: far above any
/// demo's, and a damaged length field cannot make the reader allocate more.
pub(crate) const RECORD_LIMIT: usize = 1 << 29;

/// The bytes of a scene's image (RGB), depth (f32) and cloud of `points` points with
/// `classes` class probabilities: what its messages carry, in the one chunk they share.
pub(crate) fn scene_bytes(pixels: usize, points: usize, classes: usize) -> usize {
    let stride = cloud_layout(classes).0 as usize;
    pixels.saturating_mul(3 + 4).saturating_add(points.saturating_mul(stride))
}

/// Bytes per point: x y z (f32), r g b (u8), u v (u16), then K probabilities (f32).
fn cloud_layout(classes: usize) -> (u32, Vec<PackedElementField>) {
    let field = |name: String, offset: u32, ty: NumericType| PackedElementField { name, offset, r#type: ty as i32 };
    let mut fields = vec![
        field("x".into(), 0, NumericType::Float32),
        field("y".into(), 4, NumericType::Float32),
        field("z".into(), 8, NumericType::Float32),
        field("red".into(), 12, NumericType::Uint8),
        field("green".into(), 13, NumericType::Uint8),
        field("blue".into(), 14, NumericType::Uint8),
        field("u".into(), 16, NumericType::Uint16),
        field("v".into(), 18, NumericType::Uint16),
    ];
    for k in 0..classes {
        fields.push(field(format!("prob_{k}"), 20 + 4 * k as u32, NumericType::Float32));
    }
    (20 + 4 * classes as u32, fields)
}

fn point_cloud(cloud: &Cloud, stamp: Option<Timestamp>) -> PointCloud {
    let classes = cloud.probabilities.as_ref().map_or(0, |(k, _)| *k);
    let (stride, fields) = cloud_layout(classes);
    let mut data = Vec::with_capacity(stride as usize * cloud.points.len());
    for (i, p) in cloud.points.iter().enumerate() {
        for c in p {
            data.extend_from_slice(&c.to_le_bytes());
        }
        data.extend_from_slice(&cloud.rgb[i]);
        data.push(0);
        data.extend_from_slice(&cloud.pixels[i][0].to_le_bytes());
        data.extend_from_slice(&cloud.pixels[i][1].to_le_bytes());
        if let Some((k, values)) = &cloud.probabilities {
            for v in &values[i * k..(i + 1) * k] {
                data.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    PointCloud {
        timestamp: stamp,
        frame_id: WORLD.into(),
        pose: Some(fox_pose(&Pose::IDENTITY)),
        point_stride: stride,
        fields,
        data: Bytes::from(data),
    }
}

/// The two messages of one arm sample: tool pose, then state.
#[must_use]
pub(crate) fn sample_messages(sample: &ArmSample, unix_ns: u64) -> [Encoded; 2] {
    let pose = PoseInFrame {
        timestamp: Some(timestamp(unix_ns)),
        frame_id: WORLD.into(),
        pose: Some(fox_pose(&sample.world_from_tool)),
    };
    let state = ArmState { gripper_m: sample.gripper_m, joints: sample.joints.clone() };
    let json = Encoded {
        schema_name: "lfd.ArmState".into(),
        schema_encoding: "jsonschema".into(),
        schema: ARM_STATE_SCHEMA.as_bytes().to_vec(),
        encoding: "json".into(),
        // Serialising plain numbers cannot fail (NaN was refused before).
        data: serde_json::to_vec(&state).unwrap_or_default(),
    };
    [protobuf(&pose), json]
}

/// The message of a mark.
#[must_use]
pub(crate) fn mark_message(label: &str) -> Encoded {
    Encoded {
        schema_name: "lfd.Mark".into(),
        schema_encoding: "jsonschema".into(),
        schema: MARK_SCHEMA.as_bytes().to_vec(),
        encoding: "json".into(),
        // A struct of one string always serialises.
        data: serde_json::to_vec(&MarkMessage { label: label.to_owned() }).unwrap_or_default(),
    }
}

/// A mark's label from `/marks`.
pub(crate) fn decode_mark(data: &[u8]) -> DecodeResult<String> {
    serde_json::from_slice::<MarkMessage>(data)
        .map(|m| m.label)
        .map_err(|e| format!("{MARKS}: not an lfd.Mark JSON message ({e})"))
}

/// Decoding failures, as "what is wrong" text.
pub(crate) type DecodeResult<T> = Result<T, String>;

fn decode<M: Decode>(data: &[u8], what: &str) -> DecodeResult<M> {
    M::decode(data).map_err(|e| format!("{what}: not a valid message of its schema ({e})"))
}

/// The camera from `/scene/camera` and `/scene/camera_pose`.
pub(crate) fn decode_camera(calibration: &[u8], transform: &[u8]) -> DecodeResult<Camera> {
    let c: CameraCalibration = decode(calibration, CAMERA)?;
    let t: FrameTransform = decode(transform, CAMERA_POSE)?;
    if c.k.len() != 9 {
        return Err(format!("{CAMERA}: field k has {} values, 9 expected", c.k.len()));
    }
    let world_from_camera = our_pose(Some(&FoxPose { position: t.translation, orientation: t.rotation }))
        .ok_or_else(|| format!("{CAMERA_POSE}: translation and rotation expected"))?;
    Ok(Camera { width: c.width, height: c.height, fx: c.k[0], fy: c.k[4], cx: c.k[2], cy: c.k[5], world_from_camera })
}

/// An image of the expected size and encoding from `/scene/image` or `/scene/depth`.
pub(crate) fn decode_image(data: &[u8], topic: &str, encoding: &str, camera: &Camera) -> DecodeResult<Vec<u8>> {
    let image: RawImage = decode(data, topic)?;
    let bytes_per_pixel: u64 = if encoding == "rgb8" { 3 } else { 4 };
    if image.encoding != encoding
        || image.width != camera.width
        || image.height != camera.height
        || u64::from(image.step) != bytes_per_pixel * u64::from(image.width)
    {
        return Err(format!(
            "{topic}: a {}x{} {encoding} image expected, found {}x{} {} with step {}",
            camera.width, camera.height, image.width, image.height, image.encoding, image.step
        ));
    }
    let expected = bytes_per_pixel * u64::from(image.width) * u64::from(image.height);
    if image.data.len() as u64 != expected {
        return Err(format!("{topic}: field data has {} bytes, {expected} expected", image.data.len()));
    }
    Ok(image.data.to_vec())
}

/// The cloud from `/scene/cloud` (written by [`point_cloud`]).
pub(crate) fn decode_cloud(data: &[u8]) -> DecodeResult<Cloud> {
    let cloud: PointCloud = decode(data, CLOUD)?;
    let classes = cloud.fields.iter().filter(|f| f.name.starts_with("prob_")).count();
    let (stride, fields) = cloud_layout(classes);
    if cloud.fields != fields || cloud.point_stride != stride {
        return Err(format!("{CLOUD}: fields x y z red green blue u v prob_0.. in lfd's layout expected"));
    }
    let stride = stride as usize;
    if !cloud.data.len().is_multiple_of(stride) {
        return Err(format!(
            "{CLOUD}: field data has {} bytes, not a multiple of the stride {stride}",
            cloud.data.len()
        ));
    }
    let f32_at = |b: &[u8], o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let mut out = Cloud { probabilities: (classes > 0).then(|| (classes, Vec::new())), ..Cloud::default() };
    for b in cloud.data.chunks_exact(stride) {
        out.points.push([f32_at(b, 0), f32_at(b, 4), f32_at(b, 8)]);
        out.rgb.push([b[12], b[13], b[14]]);
        out.pixels.push([u16::from_le_bytes([b[16], b[17]]), u16::from_le_bytes([b[18], b[19]])]);
        if let Some((_, values)) = &mut out.probabilities {
            values.extend((0..classes).map(|k| f32_at(b, 20 + 4 * k)));
        }
    }
    Ok(out)
}

/// A tool pose from `/<arm>/tool`.
pub(crate) fn decode_tool(data: &[u8], topic: &str) -> DecodeResult<Pose> {
    let pose: PoseInFrame = decode(data, topic)?;
    our_pose(pose.pose.as_ref()).ok_or_else(|| format!("{topic}: field pose with position and orientation expected"))
}

/// An arm state from `/<arm>/state`.
pub(crate) fn decode_state(data: &[u8], topic: &str) -> DecodeResult<ArmState> {
    serde_json::from_slice(data).map_err(|e| format!("{topic}: not an lfd.ArmState JSON message ({e})"))
}
