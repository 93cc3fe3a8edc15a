//! The PR2: which chains of its description lfd moves, and the gripper's geometry.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::RobotError;
use crate::kinematics::{IkParams, solve_ik};
use crate::model::{Chain, RobotModel};

/// lfd's own PR2 description: the PR2's kinematics with primitive shapes.
pub const BUILTIN_URDF: &str = include_str!("../assets/pr2.urdf");

/// The name [`Pr2::builtin`] gives its description in messages.
pub const BUILTIN_PATH: &str = "<built-in pr2.urdf>";

/// One of the PR2's two arms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Arm {
    /// The left arm (`l_*` joints, +y).
    Left,
    /// The right arm (`r_*` joints, -y).
    Right,
}

impl Arm {
    /// Both arms, left first.
    pub const BOTH: [Arm; 2] = [Arm::Left, Arm::Right];

    /// The one table of the arm's names: its name (`left`, `right`) and its short name,
    /// the joint-name prefix (`l`, `r`).
    fn names(self) -> (&'static str, &'static str) {
        match self {
            Arm::Left => ("left", "l"),
            Arm::Right => ("right", "r"),
        }
    }

    /// The joint-name prefix, `l` or `r`.
    #[must_use]
    pub fn prefix(self) -> &'static str {
        self.names().1
    }

    /// Its name in files and on the command line: `left` or `right`.
    #[must_use]
    pub fn name(self) -> &'static str {
        self.names().0
    }

    /// The arm called `name` exactly (`left` or `right`), as files name it; parsing
    /// ([`str::parse`]) also takes the short names `l` and `r`.
    #[must_use]
    pub fn named(name: &str) -> Option<Arm> {
        Self::BOTH.into_iter().find(|a| a.name() == name)
    }

    /// The other arm: teleoperation's "switch arm".
    #[must_use]
    pub fn other(self) -> Arm {
        match self {
            Arm::Left => Arm::Right,
            Arm::Right => Arm::Left,
        }
    }

    /// Index into per-arm arrays (left 0, right 1).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The tool frame's link name.
    #[must_use]
    pub fn tool_frame(self) -> String {
        format!("{}_gripper_tool_frame", self.prefix())
    }

    /// The palm link, which grasps attach to.
    #[must_use]
    pub fn palm_link(self) -> String {
        format!("{}_gripper_palm_link", self.prefix())
    }

    /// The four finger joints, commanded together (simulators ignore `<mimic>`).
    #[must_use]
    pub fn finger_joints(self) -> [String; 4] {
        let p = self.prefix();
        ["l_finger_joint", "r_finger_joint", "l_finger_tip_joint", "r_finger_tip_joint"]
            .map(|j| format!("{p}_gripper_{j}"))
    }
}

impl std::fmt::Display for Arm {
    /// Its name, `left` or `right`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Arm {
    type Err = String;
    /// The arm of this name or short name: `left` or `l`, `right` or `r`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Arm::BOTH
            .into_iter()
            .find(|a| a.name() == s || a.prefix() == s)
            .ok_or_else(|| format!("arm `{s}`: `left` (`l`) or `right` (`r`) expected"))
    }
}

/// Head camera frames tried in order: the Kinect of lfd's description, then the PR2's
/// high-definition camera (in every `pr2_description`).
const CAMERA_FRAMES: [&str; 2] = ["head_mount_kinect_rgb_optical_frame", "high_def_optical_frame"];

/// The finger pads' pivot radius and angular offset, and their half thickness: with all
/// four finger joints at angle `a` the pads stay parallel and their inner faces are
/// `2 (R sin(a + a0) - t)` apart.
const PAD_RADIUS_M: f64 = 0.091_504;
const PAD_ANGLE_OFFSET_RAD: f64 = 0.054_122;
const PAD_HALF_THICKNESS_M: f64 = 0.0045;
/// The finger joints' upper limit, radians.
pub const MAX_FINGER_ANGLE_RAD: f64 = 0.548;

/// The gripper opening (gap between the finger pads) at finger joint angle `angle`; no
/// gap where the pads meet, which the simulated joints, squeezed shut, overshoot by a
/// few milliradians.
#[must_use]
pub fn opening_for_finger_angle(angle: f64) -> f64 {
    (2.0 * (PAD_RADIUS_M * (angle + PAD_ANGLE_OFFSET_RAD).sin() - PAD_HALF_THICKNESS_M)).max(0.0)
}

/// The finger joint angle for a gripper opening, clamped to the joints' range; inverse of
/// [`opening_for_finger_angle`].
#[must_use]
pub fn finger_angle_for_opening(opening_m: f64) -> f64 {
    let s = ((opening_m / 2.0 + PAD_HALF_THICKNESS_M) / PAD_RADIUS_M).clamp(-1.0, 1.0);
    (s.asin() - PAD_ANGLE_OFFSET_RAD).clamp(0.0, MAX_FINGER_ANGLE_RAD)
}

/// The widest opening, metres.
#[must_use]
pub fn max_opening_m() -> f64 {
    opening_for_finger_angle(MAX_FINGER_ANGLE_RAD)
}

/// Where the left tool frame rests at home, in `base_footprint` (metres): above the
/// table's near half, clear of anything lying on it.
pub const HOME_POSITION_M: [f64; 3] = [0.35, 0.5, 1.0];

/// The tool orientation that points the gripper straight down (tool x along world -z),
/// fingers opening along world y.
#[must_use]
pub fn pointing_down() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2)
}

/// The same grasp with the gripper turned half way about its approach axis (tool x): the
/// PR2's two fingers are alike, so both close on the same thing.
#[must_use]
pub fn turned_gripper(world_from_tool: &Isometry3<f64>) -> Isometry3<f64> {
    world_from_tool * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// `world_from_tool` tilted by `angle` about the horizontal axis across the line from
/// `shoulder` to the tool, the fingertips away from the shoulder and the tool point where
/// it was: the wrist comes back towards the shoulder (by `0.18 sin(angle)` m on the PR2),
/// so a gripper that points down reaches farther across the table. A tool straight
/// above or below the shoulder is returned as it is.
#[must_use]
pub fn tilted_gripper(world_from_tool: &Isometry3<f64>, shoulder: &Point3<f64>, angle: f64) -> Isometry3<f64> {
    let out = world_from_tool.translation.vector - shoulder.coords;
    let Some(across) = Unit::try_new(Vector3::z().cross(&Vector3::new(out.x, out.y, 0.0)), 1e-9) else {
        return *world_from_tool;
    };
    Isometry3::from_parts(
        world_from_tool.translation,
        UnitQuaternion::from_axis_angle(&across, -angle) * world_from_tool.rotation,
    )
}

/// Tool poses at least this far from the shoulder, horizontally, are tilted for reach,
/// metres: pointing down, the tool reaches 0.79-0.81 m from the shoulder pan.
pub const TILT_FROM_M: f64 = 0.70;
/// ... by an angle that grows linearly to [`TILT_MAX_RAD`] at this distance, metres.
pub const TILT_FULL_M: f64 = 0.90;
/// The largest tilt: 45° draws the wrist 13 cm back.
pub const TILT_MAX_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// `pose` tilted ([`tilted_gripper`]) by an angle that depends only on how far it lies
/// from `shoulder`, so that along a path the tilt varies as smoothly as the path.
#[must_use]
pub fn tilted_for_reach(pose: &Isometry3<f64>, shoulder: &Point3<f64>) -> Isometry3<f64> {
    let reach = (pose.translation.vector - shoulder.coords).xy().norm();
    let angle = TILT_MAX_RAD * ((reach - TILT_FROM_M) / (TILT_FULL_M - TILT_FROM_M)).clamp(0.0, 1.0);
    tilted_gripper(pose, shoulder, angle)
}

/// Movable joints of a PR2 arm, shoulder pan to wrist roll.
pub const ARM_JOINTS: usize = 7;

/// The PR2 model lfd uses: the description and the chains cut from it.
#[derive(Debug, Clone)]
pub struct Pr2 {
    /// The description.
    pub model: RobotModel,
    /// `base_footprint` to `torso_lift_link` (the torso lift, prismatic).
    pub torso: Chain,
    /// `torso_lift_link` to each tool frame (7 joints), indexed by [`Arm::index`].
    pub arms: [Chain; 2],
    /// `torso_lift_link` to the head camera's optical frame (pan, tilt).
    pub head: Chain,
}

impl Pr2 {
    /// lfd's own description.
    ///
    /// # Errors
    /// Only if the built-in description were broken (a test guards that).
    pub fn builtin() -> Result<Self, RobotError> {
        Self::from_model(RobotModel::from_str(BUILTIN_URDF, Path::new(BUILTIN_PATH))?)
    }

    /// Any PR2 description (for instance a full-mesh `pr2_description`).
    ///
    /// # Errors
    /// [`RobotError::Urdf`] for an unreadable file, [`RobotError::MissingLink`] when it
    /// lacks a link lfd needs.
    pub fn from_file(path: &Path) -> Result<Self, RobotError> {
        Self::from_model(RobotModel::from_file(path)?)
    }

    /// [`Pr2::builtin`] or [`Pr2::from_file`].
    ///
    /// # Errors
    /// As [`Pr2::from_file`].
    pub fn load(path: Option<&Path>) -> Result<Self, RobotError> {
        path.map_or_else(Self::builtin, Self::from_file)
    }

    fn from_model(model: RobotModel) -> Result<Self, RobotError> {
        let torso = model.chain("base_footprint", "torso_lift_link")?;
        let arms = [
            model.chain("torso_lift_link", &Arm::Left.tool_frame())?,
            model.chain("torso_lift_link", &Arm::Right.tool_frame())?,
        ];
        let camera = CAMERA_FRAMES.iter().find(|f| model.has_link(f)).copied().unwrap_or(CAMERA_FRAMES[0]);
        let head = model.chain("torso_lift_link", camera)?;
        for (arm, chain) in Arm::BOTH.iter().zip(&arms) {
            if chain.dof() != ARM_JOINTS {
                return Err(RobotError::Urdf {
                    path: model.path.clone(),
                    message: format!(
                        "the {arm} arm has {} movable joints to its tool frame; a PR2 arm has {ARM_JOINTS}",
                        chain.dof()
                    ),
                });
            }
        }
        if torso.dof() != 1 || head.dof() != 2 {
            return Err(RobotError::Urdf {
                path: model.path.clone(),
                message: format!("{} torso and {} head joints; a PR2 has 1 and 2 (pan, tilt)", torso.dof(), head.dof()),
            });
        }
        Ok(Self { model, torso, arms, head })
    }

    /// Whether this is the built-in description (simulators then write it to a file).
    #[must_use]
    pub fn is_builtin(&self) -> bool {
        self.model.path == Path::new(BUILTIN_PATH)
    }

    /// The description's file for a simulator to load: the built-in one written under
    /// `cache_dir` when needed; a description file as it is, unless it has joints of
    /// types urdf-rs does not know (`screw`, which PyBullet does not load either), when it
    /// is a copy with them fixed ([`RobotModel::rewritten`]), written beside the file so
    /// that the paths in it resolve alike, and removed when the [`UrdfFile`] is dropped.
    ///
    /// # Errors
    /// [`RobotError::Urdf`] when the built-in description or the copy cannot be written.
    pub fn urdf_file(&self, cache_dir: &Path) -> Result<UrdfFile, RobotError> {
        if !self.is_builtin() {
            return match self.model.rewritten() {
                Some(text) => self.write_copy(text),
                None => Ok(UrdfFile { path: self.model.path.clone(), copy: false }),
            };
        }
        let path = cache_dir.join(format!("lfd-pr2-{:016x}.urdf", fnv1a(BUILTIN_URDF.as_bytes())));
        if std::fs::read_to_string(&path).is_ok_and(|t| t == BUILTIN_URDF) {
            return Ok(UrdfFile { path, copy: false });
        }
        let err = |e: std::io::Error| RobotError::Urdf { path: path.clone(), message: format!("cannot write: {e}") };
        std::fs::create_dir_all(cache_dir).map_err(err)?;
        let partial = path.with_extension(format!("urdf.{}.partial", std::process::id()));
        std::fs::write(&partial, BUILTIN_URDF).map_err(err)?;
        std::fs::rename(&partial, &path).map_err(err)?;
        Ok(UrdfFile { path, copy: false })
    }

    /// `text` written to a new hidden file beside the description's, named for this
    /// process and call, so that no file is replaced.
    fn write_copy(&self, text: &str) -> Result<UrdfFile, RobotError> {
        static COPIES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let original = &self.model.path;
        let name = original.file_name().map_or_else(|| "pr2.urdf".into(), |n| n.to_string_lossy());
        let n = COPIES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = original.with_file_name(format!(".{name}.lfd-{}-{n}.urdf", std::process::id()));
        let err = |e: std::io::Error| {
            let joints: Vec<String> =
                self.model.unsupported_joints().iter().map(|(joint, kind)| format!("`{joint}` ({kind})")).collect();
            RobotError::Urdf {
                path: original.clone(),
                message: format!(
                    "PyBullet does not load the joints {}: lfd loads a copy with them fixed, but cannot write it as {}: {e}",
                    joints.join(", "),
                    path.display()
                ),
            }
        };
        let mut file = std::fs::File::options().write(true).create_new(true).open(&path).map_err(err)?;
        let copy = UrdfFile { path: path.clone(), copy: true };
        // Dropped on failure: the half-written copy goes.
        std::io::Write::write_all(&mut file, text.as_bytes()).map_err(err)?;
        Ok(copy)
    }

    /// The arm's chain from `torso_lift_link` to its tool frame.
    #[must_use]
    pub fn arm(&self, arm: Arm) -> &Chain {
        &self.arms[arm.index()]
    }

    /// `base_footprint_from_torso_lift_link` at a torso height.
    #[must_use]
    pub fn base_from_torso(&self, torso_m: f64) -> Isometry3<f64> {
        self.torso.forward(&[torso_m])
    }

    /// Where the arm's first joint (the shoulder pan) is in the base frame, at a torso
    /// height.
    #[must_use]
    pub fn shoulder(&self, arm: Arm, torso_m: f64) -> Point3<f64> {
        let first = self.arm(arm).joints.first().map_or_else(Isometry3::identity, |j| j.previous_from_joint);
        self.base_from_torso(torso_m) * Point3::from(first.translation.vector)
    }

    /// `base_footprint_from_tool` of an arm at a torso height and arm joint positions.
    #[must_use]
    pub fn tool_pose(&self, arm: Arm, torso_m: f64, q: &[f64]) -> Isometry3<f64> {
        self.base_from_torso(torso_m) * self.arm(arm).forward(q)
    }

    /// The arm's home: the tool frame pointing straight down at [`HOME_POSITION_M`] (y
    /// mirrored for the right arm), solved on this description from the PR2's usual
    /// "arms at the side" posture, so every description gets its own exact home.
    ///
    /// # Errors
    /// [`RobotError::NotConverged`] or [`RobotError::Unreachable`] when this description
    /// cannot reach the home pose at this torso height.
    pub fn home_configuration(&self, arm: Arm, torso_m: f64) -> Result<Vec<f64>, RobotError> {
        let [x, y, z] = HOME_POSITION_M;
        let y = if arm == Arm::Left { y } else { -y };
        let base_from_tool = Isometry3::from_parts(Translation3::new(x, y, z), pointing_down());
        let side = match arm {
            Arm::Left => [1.832, -0.332, 1.011, -1.437, 1.1, -2.106, 3.074],
            Arm::Right => [-1.832, -0.332, -1.011, -1.437, -1.1, -2.106, -3.074],
        };
        let target = self.base_from_torso(torso_m).inverse() * base_from_tool;
        Ok(solve_ik(self.arm(arm), &target, &side, &IkParams::default())?.joints)
    }

    /// [`Pr2::home_configuration`] for an arm whose joints are `now`: each continuous
    /// joint (forearm and wrist roll) at the turn of its home angle nearest where it is,
    /// so that going home never unwinds the turns a motion wound up.
    ///
    /// # Errors
    /// As [`Pr2::home_configuration`].
    pub fn home_near(&self, arm: Arm, torso_m: f64, now: &[f64]) -> Result<Vec<f64>, RobotError> {
        let mut q = self.home_configuration(arm, torso_m)?;
        for ((home, &at), joint) in q.iter_mut().zip(now).zip(&self.arm(arm).joints) {
            if joint.limits.is_none() {
                *home += std::f64::consts::TAU * ((at - *home) / std::f64::consts::TAU).round();
            }
        }
        Ok(q)
    }

    /// `base_footprint_from_camera` (optical frame: z forward, x right, y down).
    #[must_use]
    pub fn camera_pose(&self, torso_m: f64, pan: f64, tilt: f64) -> Isometry3<f64> {
        self.base_from_torso(torso_m) * self.head.forward(&[pan, tilt])
    }
}

/// A robot description file for a simulator to load ([`Pr2::urdf_file`]); a copy made
/// for the loading is removed when this is dropped.
#[derive(Debug)]
pub struct UrdfFile {
    path: PathBuf,
    copy: bool,
}

impl UrdfFile {
    /// Where it is.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for UrdfFile {
    fn drop(&mut self) {
        if self.copy {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// A stable 64-bit hash for naming cache files (FNV-1a).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_description_with_screw_joints_is_loaded_from_a_copy_with_them_fixed_beside_it() {
        let dir = std::env::temp_dir().join(format!("lfd-pr2-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let screw = r#"<link name="lead_screw_link"/>
          <joint name="lead_screw_joint" type="screw"><parent link="torso_lift_link"/><child link="lead_screw_link"/></joint>
        </robot>"#;
        let with_screw = BUILTIN_URDF.replacen("</robot>", screw, 1);
        let original = dir.join("pr2.urdf");
        std::fs::write(&original, &with_screw).unwrap();
        let pr2 = Pr2::from_file(&original).unwrap();
        let copy = pr2.urdf_file(&dir.join("cache")).unwrap();
        assert_ne!(copy.path(), original);
        assert_eq!(copy.path().parent(), original.parent(), "beside the original, for its relative paths");
        let text = std::fs::read_to_string(copy.path()).unwrap();
        assert!(text.contains(r#"<joint name="lead_screw_joint" type="fixed">"#) && !text.contains("\"screw\""));
        let path = copy.path().to_path_buf();
        drop(copy);
        assert!(!path.exists(), "the copy goes once loaded");
        assert_eq!(std::fs::read_to_string(&original).unwrap(), with_screw);
        // A description without such joints is loaded as it is, and stays.
        std::fs::write(&original, BUILTIN_URDF).unwrap();
        let plain = Pr2::from_file(&original).unwrap().urdf_file(&dir.join("cache")).unwrap();
        assert_eq!(plain.path(), original);
        drop(plain);
        assert!(original.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn every_way_of_naming_an_arm_agrees() {
        for arm in Arm::BOTH {
            assert_eq!(arm.to_string(), arm.name());
            assert_eq!(Arm::named(arm.name()), Some(arm));
            assert_eq!(arm.name().parse(), Ok(arm));
            assert_eq!(arm.prefix().parse(), Ok(arm));
            // Files name arms in full.
            assert_eq!(Arm::named(arm.prefix()), None);
        }
        let err = "both".parse::<Arm>().unwrap_err();
        assert!(err.contains("`both`") && err.contains("`left`") && err.contains("`r`"), "{err}");
    }

    #[test]
    fn the_opening_and_the_finger_angle_are_inverse_and_never_negative() {
        for opening in [0.001, 0.015, 0.05, max_opening_m()] {
            assert!((opening_for_finger_angle(finger_angle_for_opening(opening)) - opening).abs() < 1e-9);
        }
        // Squeezed shut, the joints overshoot their lower limit: the pads meet, no less.
        let shut = opening_for_finger_angle(-0.01);
        assert!(shut.abs() < 1e-12, "an opening of {shut} m");
        assert!(opening_for_finger_angle(0.0) > 0.0);
    }
}
