//! A demonstration: what it is, the scene it started from, and the gripper trajectories.

use serde::{Deserialize, Serialize};

use crate::error::DemoError;

/// The version of the file layout this crate writes (stored in every file's metadata).
pub const FORMAT_VERSION: u32 = 1;

/// How a demonstration was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// A person drove the robot.
    Teleop,
    /// A program drove the robot from the scene's ground truth.
    Scripted,
    /// Converted from another format.
    Imported,
}

impl Source {
    /// Its name in files and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Source::Teleop => "teleop",
            Source::Scripted => "scripted",
            Source::Imported => "imported",
        }
    }

    /// The source named `name`.
    ///
    /// # Errors
    /// [`DemoError::Field`] for another name.
    pub fn parse(name: &str) -> Result<Self, DemoError> {
        match name {
            "teleop" => Ok(Source::Teleop),
            "scripted" => Ok(Source::Scripted),
            "imported" => Ok(Source::Imported),
            other => Err(DemoError::field("source", format!("`{other}`: teleop, scripted or imported expected"))),
        }
    }
}

/// What a demonstration is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DemoInfo {
    /// Unique id (letters, digits, `-`, `_`, `.`), also the file's name.
    pub id: String,
    /// The task, e.g. `rope-overhand`.
    pub task: String,
    /// The step of the task, e.g. `1`.
    pub step: String,
    /// When recording started, nanoseconds since the Unix epoch.
    pub created_unix_ns: u64,
    /// How it was made.
    pub source: Source,
    /// Free text.
    pub notes: String,
    /// The simulated scene it started from, when it was generated: `TASK:STEP:SEED`
    /// (`lfd scene generate`), so that a playback can rebuild it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<String>,
}

/// A rigid transform: translation (metres) and unit quaternion (x, y, z, w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Translation.
    pub translation: [f64; 3],
    /// Rotation as a unit quaternion, x y z w.
    pub rotation_xyzw: [f64; 4],
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Pose = Pose { translation: [0.0; 3], rotation_xyzw: [0.0, 0.0, 0.0, 1.0] };

    fn check(&self, field: &str) -> Result<(), DemoError> {
        if self.translation.iter().chain(&self.rotation_xyzw).any(|v| !v.is_finite()) {
            return Err(DemoError::field(field, format!("{self:?}: finite values expected")));
        }
        let norm = self.rotation_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(DemoError::field(field, format!("rotation has norm {norm}: a unit quaternion expected")));
        }
        Ok(())
    }
}

/// Pinhole camera: intrinsics in pixels and its optical frame in the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x (pixel centres at integers).
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
    /// Pose of the optical frame (z forward, x right, y down) in the world.
    pub world_from_camera: Pose,
}

/// The scene's cloud: coloured points in the world frame with the pixel each came from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Cloud {
    /// Points, world frame, metres.
    pub points: Vec<[f32; 3]>,
    /// Colours.
    pub rgb: Vec<[u8; 3]>,
    /// Pixel (u right, v down) of each point.
    pub pixels: Vec<[u16; 2]>,
    /// Per-point class probabilities: (classes K, row-major N×K), when labelled.
    pub probabilities: Option<(usize, Vec<f32>)>,
}

/// What the robot saw when the demonstration started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// RGB image, row-major from the top-left, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis, metres, row-major; NaN where nothing was seen.
    pub depth_m: Vec<f32>,
    /// The cloud.
    pub cloud: Cloud,
}

/// One sample of an arm's trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmSample {
    /// Time since the demonstration started, nanoseconds.
    pub time_ns: u64,
    /// `world_from_tool`: the gripper's tool frame in the world.
    pub world_from_tool: Pose,
    /// Gap between the gripper's pads, metres.
    pub gripper_m: f64,
    /// Arm joint positions, shoulder to wrist, radians.
    pub joints: Vec<f64>,
}

/// The trajectory of one arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmTrajectory {
    /// `left` or `right`.
    pub arm: String,
    /// Joint names, in the order of [`ArmSample::joints`].
    pub joint_names: Vec<String>,
    /// Samples in time order.
    pub samples: Vec<ArmSample>,
}

/// A stretch of the demonstration between gripper events (open or close of any arm) and
/// marks.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    /// Start, nanoseconds since the demonstration started.
    pub start_ns: u64,
    /// End (the next event, or the last sample).
    pub end_ns: u64,
    /// What happened at the start: `start`, `<arm> open` / `<arm> close`, or `mark` /
    /// `mark <label>` (several, comma-separated, when they came at the same instant).
    pub starts_with: String,
}

/// A whole demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demo {
    /// What it is.
    pub info: DemoInfo,
    /// The scene.
    pub scene: Scene,
    /// One trajectory per arm that was recorded.
    pub arms: Vec<ArmTrajectory>,
    /// Where the demonstrator marked a new segment, in time order.
    #[serde(default)]
    pub marks: Vec<Mark>,
}

/// A point where the demonstrator marked the start of a segment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Mark {
    /// Time since the demonstration started, nanoseconds.
    pub time_ns: u64,
    /// What the segment is (may be empty).
    pub label: String,
}

/// A gripper counts as closed below this opening, metres: between an empty closed
/// gripper (about 1 mm) and one holding a rope or towel fold (about 15 mm) on one side
/// and an open one (80-95 mm) on the other.
pub const CLOSED_BELOW_M: f64 = 0.04;

impl Demo {
    /// The segments, split wherever any arm's gripper opens or closes and at every mark.
    #[must_use]
    pub fn segments(&self) -> Vec<Segment> {
        segments(&self.arms, &self.marks)
    }

    /// The time of the last sample, nanoseconds.
    #[must_use]
    pub fn duration_ns(&self) -> u64 {
        self.arms.iter().filter_map(|a| a.samples.last()).map(|s| s.time_ns).max().unwrap_or(0)
    }

    /// Checks every field: ids, sizes, finite values, sorted times.
    ///
    /// # Errors
    /// [`DemoError::Field`] naming the first field that is wrong and what was expected.
    pub fn validate(&self) -> Result<(), DemoError> {
        self.info.validate()?;
        self.scene.validate()?;
        let mut seen = Vec::new();
        for (a, arm) in self.arms.iter().enumerate() {
            arm.validate(&format!("arms.{}", arm.arm))?;
            if seen.contains(&arm.arm) {
                return Err(DemoError::field(&format!("arms[{a}].arm"), format!("`{}` appears twice", arm.arm)));
            }
            seen.push(arm.arm.clone());
        }
        if let Some(k) = self.marks.windows(2).position(|w| w[1].time_ns < w[0].time_ns) {
            return Err(DemoError::field(&format!("marks[{}].time_ns", k + 1), "marks in time order expected"));
        }
        Ok(())
    }
}

impl DemoInfo {
    /// Checks the id, task and step (they name files).
    ///
    /// # Errors
    /// [`DemoError::Field`] for a name a file could not carry.
    pub fn validate(&self) -> Result<(), DemoError> {
        for (field, value) in [("id", &self.id), ("task", &self.task), ("step", &self.step)] {
            check_name(field, value)?;
        }
        Ok(())
    }
}

/// Letters, digits, `-`, `_` and `.` (not first), 1 to 128 of them.
pub(crate) fn check_name(field: &str, value: &str) -> Result<(), DemoError> {
    let ok = !value.is_empty()
        && value.len() <= 128
        && !value.starts_with('.')
        && value.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b));
    if ok {
        Ok(())
    } else {
        Err(DemoError::field(field, format!("`{value}`: 1-128 letters, digits, '-', '_' or '.' (not first) expected")))
    }
}

impl Scene {
    fn validate(&self) -> Result<(), DemoError> {
        let c = &self.camera;
        if c.width == 0 || c.height == 0 || c.width > 16_384 || c.height > 16_384 {
            return Err(DemoError::field(
                "scene.camera.width",
                format!("{}x{}: 1 to 16384 pixels each way expected", c.width, c.height),
            ));
        }
        for (field, v) in [("fx", c.fx), ("fy", c.fy), ("cx", c.cx), ("cy", c.cy)] {
            if !v.is_finite() || (field.starts_with('f') && v <= 0.0) {
                return Err(DemoError::field(
                    &format!("scene.camera.{field}"),
                    format!("{v}: a finite (positive focal) value expected"),
                ));
            }
        }
        c.world_from_camera.check("scene.camera.world_from_camera")?;
        let pixels = c.width as usize * c.height as usize;
        // The scene's messages share one chunk, which a reader takes only up to its limit
        // (a margin left for the encoding around the data).
        let classes = self.cloud.probabilities.as_ref().map_or(0, |(k, _)| *k);
        let bytes = crate::format::scene_bytes(pixels, self.cloud.points.len(), classes);
        let most = crate::format::RECORD_LIMIT - (16 << 20);
        if bytes > most {
            return Err(DemoError::field(
                "scene",
                format!(
                    "{bytes} bytes of image, depth and cloud ({}x{} pixels, {} points): at most {most} expected, \
                     as much as a reader takes",
                    c.width,
                    c.height,
                    self.cloud.points.len()
                ),
            ));
        }
        if self.rgb.len() != 3 * pixels {
            return Err(DemoError::field(
                "scene.rgb",
                format!("{} bytes for a {}x{} RGB image of {} bytes", self.rgb.len(), c.width, c.height, 3 * pixels),
            ));
        }
        if self.depth_m.len() != pixels {
            return Err(DemoError::field(
                "scene.depth_m",
                format!("{} values for {pixels} pixels", self.depth_m.len()),
            ));
        }
        if let Some(i) = self.depth_m.iter().position(|d| d.is_infinite() || *d < 0.0) {
            return Err(DemoError::field(
                &format!("scene.depth_m[{i}]"),
                format!("{}: a non-negative depth or NaN expected", self.depth_m[i]),
            ));
        }
        self.cloud.validate(c)
    }
}

impl Cloud {
    fn validate(&self, camera: &Camera) -> Result<(), DemoError> {
        let n = self.points.len();
        for (field, len) in [("rgb", self.rgb.len()), ("pixels", self.pixels.len())] {
            if len != n {
                return Err(DemoError::field(&format!("scene.cloud.{field}"), format!("{len} entries for {n} points")));
            }
        }
        if let Some(i) = self.points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(DemoError::field(
                &format!("scene.cloud.points[{i}]"),
                format!("{:?}: finite coordinates expected", self.points[i]),
            ));
        }
        if let Some(i) =
            self.pixels.iter().position(|p| u32::from(p[0]) >= camera.width || u32::from(p[1]) >= camera.height)
        {
            return Err(DemoError::field(
                &format!("scene.cloud.pixels[{i}]"),
                format!("{:?}: inside the {}x{} image expected", self.pixels[i], camera.width, camera.height),
            ));
        }
        if let Some((k, values)) = &self.probabilities {
            if *k == 0 || *k > 1024 || values.len() != n * k {
                return Err(DemoError::field(
                    "scene.cloud.probabilities",
                    format!("{} values for {n} points of {k} classes (1-1024)", values.len()),
                ));
            }
            if let Some(i) = values.iter().position(|p| !p.is_finite() || *p < 0.0) {
                return Err(DemoError::field(
                    &format!("scene.cloud.probabilities[{i}]"),
                    format!("{}: a finite non-negative value expected", values[i]),
                ));
            }
        }
        Ok(())
    }
}

impl ArmTrajectory {
    pub(crate) fn validate(&self, field: &str) -> Result<(), DemoError> {
        check_name(&format!("{field}.arm"), &self.arm)?;
        let mut last = None;
        for (i, s) in self.samples.iter().enumerate() {
            s.validate(&format!("{field}.samples[{i}]"), last, self.joint_names.len())?;
            last = Some(s.time_ns);
        }
        Ok(())
    }
}

impl ArmSample {
    /// Checks one sample (`field` names it in errors): after `previous_ns`, a finite unit
    /// pose, a finite non-negative opening, `joints` finite joint values.
    pub(crate) fn validate(&self, field: &str, previous_ns: Option<u64>, joints: usize) -> Result<(), DemoError> {
        if let Some(t) = previous_ns.filter(|&t| self.time_ns <= t) {
            return Err(DemoError::field(
                &format!("{field}.time_ns"),
                format!("{}: after the previous sample ({t}) expected", self.time_ns),
            ));
        }
        self.world_from_tool.check(&format!("{field}.world_from_tool"))?;
        if !self.gripper_m.is_finite() || self.gripper_m < 0.0 {
            return Err(DemoError::field(
                &format!("{field}.gripper_m"),
                format!("{}: a finite non-negative opening expected", self.gripper_m),
            ));
        }
        if self.joints.len() != joints {
            return Err(DemoError::field(
                &format!("{field}.joints"),
                format!("{} values for {joints} joint names", self.joints.len()),
            ));
        }
        if let Some(j) = self.joints.iter().position(|v| !v.is_finite()) {
            return Err(DemoError::field(
                &format!("{field}.joints[{j}]"),
                format!("{}: finite expected", self.joints[j]),
            ));
        }
        Ok(())
    }
}

/// Segments of trajectories split at every gripper event of any arm and at every mark.
#[must_use]
pub fn segments(arms: &[ArmTrajectory], marks: &[Mark]) -> Vec<Segment> {
    let mut events: Vec<(u64, String)> = marks
        .iter()
        .map(|m| (m.time_ns, if m.label.is_empty() { "mark".to_owned() } else { format!("mark {}", m.label) }))
        .collect();
    for arm in arms {
        for w in arm.samples.windows(2) {
            let (was, is) = (w[0].gripper_m < CLOSED_BELOW_M, w[1].gripper_m < CLOSED_BELOW_M);
            if was != is {
                events.push((w[1].time_ns, format!("{} {}", arm.arm, if is { "close" } else { "open" })));
            }
        }
    }
    events.sort();
    let end = arms.iter().filter_map(|a| a.samples.last()).map(|s| s.time_ns).max().unwrap_or(0);
    let start = arms.iter().filter_map(|a| a.samples.first()).map(|s| s.time_ns).min().unwrap_or(0);
    let mut out = Vec::new();
    let mut from = (start, "start".to_owned());
    for (t, what) in events {
        if t > from.0 {
            out.push(Segment { start_ns: from.0, end_ns: t, starts_with: std::mem::take(&mut from.1) });
            from = (t, what);
        } else if from.1 == "start" {
            from.1 = what;
        } else {
            // Events of both arms at one instant start one segment.
            from.1 = format!("{}, {what}", from.1);
        }
    }
    if end >= from.0 && !arms.iter().all(|a| a.samples.is_empty()) {
        out.push(Segment { start_ns: from.0, end_ns: end, starts_with: from.1 });
    }
    out
}
