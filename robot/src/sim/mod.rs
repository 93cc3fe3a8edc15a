//! What lfd needs of a simulator, and the world it simulates: the PR2 at the origin in
//! front of a table, a rope or a towel on it, and the head camera looking down at it.
//!
//! [`Simulator`] is the seam between the pure logic (teleop, scene generation, replay)
//! and PyBullet ([`pybullet::PyBullet`]); tests of the logic use a kinematic stand-in.

pub mod pybullet;
pub mod python;

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::camera::{CameraFrame, Intrinsics};
use crate::error::RobotError;
use crate::pr2::{Arm, Pr2};

/// The table: a box whose top face is the working surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Top face, x extent (metres, world frame): from the robot's front outwards.
    pub x_m: [f64; 2],
    /// Top face, y extent.
    pub y_m: [f64; 2],
    /// Height of the top face.
    pub top_z_m: f64,
    /// RGB colour, 0..1.
    pub rgb: [f64; 3],
}

impl Default for Table {
    fn default() -> Self {
        Self { x_m: [0.38, 1.1], y_m: [-0.6, 0.6], top_z_m: 0.7, rgb: [0.20, 0.42, 0.28] }
    }
}

/// A rope: a chain of capsules joined end to end by point-to-point constraints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RopeSpec {
    /// Number of capsules.
    pub links: usize,
    /// Length of one capsule's axis, metres (rope length = links × this).
    pub link_length_m: f64,
    /// Capsule radius.
    pub radius_m: f64,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Coulomb friction with the table and itself.
    pub friction: f64,
    /// RGB colour, 0..1.
    pub rgb: [f64; 3],
}

impl Default for RopeSpec {
    fn default() -> Self {
        Self { links: 40, link_length_m: 0.025, radius_m: 0.007, mass_kg: 0.2, friction: 0.8, rgb: [0.93, 0.82, 0.55] }
    }
}

impl RopeSpec {
    /// The rope's length, metres.
    #[must_use]
    pub fn length_m(&self) -> f64 {
        self.links as f64 * self.link_length_m
    }
}

/// A towel: a square mass-spring cloth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TowelSpec {
    /// Nodes along each side.
    pub nodes_per_side: usize,
    /// Side length, metres.
    pub size_m: f64,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// RGB colour, 0..1.
    pub rgb: [f64; 3],
}

impl Default for TowelSpec {
    fn default() -> Self {
        Self { nodes_per_side: 13, size_m: 0.32, mass_kg: 0.1, rgb: [0.85, 0.88, 0.95] }
    }
}

/// The head camera's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraSpec {
    /// Intrinsics (size and focal lengths).
    pub intrinsics: Intrinsics,
    /// Near clip plane, metres.
    pub near_m: f64,
    /// Far clip plane, metres.
    pub far_m: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self { intrinsics: Intrinsics::kinect(320, 240), near_m: 0.1, far_m: 4.0 }
    }
}

/// The world a simulator builds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Physics time step, seconds.
    pub time_step_secs: f64,
    /// Torso lift, metres (0..0.33).
    pub torso_m: f64,
    /// Head pan and tilt, radians: the camera's view of the table.
    pub head_pan_tilt_rad: [f64; 2],
    /// The table.
    pub table: Table,
    /// The camera.
    pub camera: CameraSpec,
    /// Open a GUI window instead of running headless.
    pub gui: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            time_step_secs: 1.0 / 240.0,
            torso_m: 0.2,
            head_pan_tilt_rad: [0.0, 1.0],
            table: Table::default(),
            camera: CameraSpec::default(),
            gui: false,
        }
    }
}

/// What a closed gripper holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Held {
    /// A rope capsule, by index from the rope's first end.
    RopeLink(usize),
    /// Towel nodes (this many) anchored to the palm.
    TowelNodes(usize),
}

/// What lfd needs of a simulator. Positions are in the world frame (the PR2's
/// `base_footprint` at the origin), metres and radians.
pub trait Simulator {
    /// The physics time step, seconds.
    fn time_step_secs(&self) -> f64;
    /// Simulated time since the world was built, seconds.
    fn time_secs(&self) -> f64;
    /// Rebuilds the world as it was made: no objects, arms at home, grippers open, time 0.
    ///
    /// # Errors
    /// When the simulator fails.
    fn reset(&mut self) -> Result<(), RobotError>;
    /// Advances the physics by `steps` time steps.
    ///
    /// # Errors
    /// When the simulator fails.
    fn step(&mut self, steps: usize) -> Result<(), RobotError>;
    /// The PR2's kinematic model in this world (its `base_footprint` is the world origin).
    fn pr2(&self) -> &Pr2;
    /// The torso lift, metres.
    fn torso_m(&self) -> f64;
    /// The arm's joint positions now (7, shoulder to wrist).
    ///
    /// # Errors
    /// When the simulator fails.
    fn arm_joints(&self, arm: Arm) -> Result<Vec<f64>, RobotError>;
    /// Puts the arm at `q` at once, holding it there (for setting up a scene).
    ///
    /// # Errors
    /// When `q` is not 7 values or the simulator fails.
    fn reset_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError>;
    /// Sets the arm's joint position targets; the joints move towards them under their
    /// velocity limits as the simulation steps.
    ///
    /// # Errors
    /// When `q` is not 7 values or the simulator fails.
    fn command_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError>;
    /// Sets the gripper's opening target (metres between the pads); opening releases
    /// whatever the gripper holds.
    ///
    /// # Errors
    /// When the simulator fails.
    fn command_gripper(&mut self, arm: Arm, opening_m: f64) -> Result<(), RobotError>;
    /// The gripper's opening now, metres.
    ///
    /// # Errors
    /// When the simulator fails.
    fn gripper_opening(&self, arm: Arm) -> Result<f64, RobotError>;
    /// Closes the gripper and grasps what lies between its pads: a rope capsule is held by
    /// a fixed constraint to the palm, towel nodes by soft-body anchors.
    ///
    /// # Errors
    /// When the simulator fails.
    fn close_gripper(&mut self, arm: Arm) -> Result<Option<Held>, RobotError>;
    /// What the gripper holds.
    fn held(&self, arm: Arm) -> Option<Held>;
    /// Lays a rope along `centre_line` (links + 1 points: the capsules' end points).
    ///
    /// # Errors
    /// When the line has the wrong number of points or the simulator fails.
    fn add_rope(&mut self, spec: &RopeSpec, centre_line: &[Point3<f64>]) -> Result<(), RobotError>;
    /// The rope's centre line now (links + 1 points), `None` without a rope.
    ///
    /// # Errors
    /// When the simulator fails.
    fn rope_centre_line(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError>;
    /// Lays a flat towel with its node (0, 0) corner at `world_from_towel` (nodes along
    /// the frame's x and y axes).
    ///
    /// # Errors
    /// When the simulator fails.
    fn add_towel(&mut self, spec: &TowelSpec, world_from_towel: &Isometry3<f64>) -> Result<(), RobotError>;
    /// The towel's nodes now, row-major by grid coordinate, `None` without a towel.
    ///
    /// # Errors
    /// When the simulator fails.
    fn towel_nodes(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError>;
    /// Holds towel nodes by an invisible handle at `world_from_handle` (replacing any
    /// earlier hold); an empty list lets go. Scene generators fold and crumple with it.
    ///
    /// # Errors
    /// When the simulator fails or a node index is out of range.
    fn hold_towel_nodes(&mut self, nodes: &[usize], handle: &Point3<f64>) -> Result<(), RobotError>;
    /// Moves the handle of [`Simulator::hold_towel_nodes`].
    ///
    /// # Errors
    /// When the simulator fails.
    fn move_towel_handle(&mut self, handle: &Point3<f64>) -> Result<(), RobotError>;
    /// Removes the rope and towel.
    ///
    /// # Errors
    /// When the simulator fails.
    fn clear_objects(&mut self) -> Result<(), RobotError>;
    /// Renders the head camera.
    ///
    /// # Errors
    /// When the simulator fails.
    fn capture(&mut self) -> Result<CameraFrame, RobotError>;
    /// The simulator's id of the rope's capsule `link` in segmentation images, and of the
    /// towel, so that a camera frame's pixels can be traced to ground truth.
    fn object_ids(&self) -> ObjectIds;
}

/// Simulator body ids of the objects, as in [`CameraFrame::segmentation`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ObjectIds {
    /// The table's body id.
    pub table: Option<i32>,
    /// The robot's body id.
    pub robot: Option<i32>,
    /// Rope capsule body ids, from the rope's first end.
    pub rope_links: Vec<i32>,
    /// The towel's body id.
    pub towel: Option<i32>,
}
