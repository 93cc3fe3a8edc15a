//! The one error type of the robot crate.

use std::path::PathBuf;

use thiserror::Error;

use crate::pr2::Arm;

/// What can go wrong with the robot model, its kinematics, the simulator or a scene.
///
/// Every variant carries the numbers a user needs to see what was wrong.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A robot description could not be read or parsed.
    #[error("robot description {path}: {message}")]
    Urdf {
        /// The file (or `<built-in>`).
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A link the robot needs is not in the description.
    #[error("robot description {path}: no link named `{link}`")]
    MissingLink {
        /// The file.
        path: PathBuf,
        /// The link asked for.
        link: String,
    },
    /// Two links are not connected by a chain of joints from base to tip.
    #[error("robot description {path}: `{tip}` is not below `{base}` in the kinematic tree")]
    NotAChain {
        /// The file.
        path: PathBuf,
        /// The chain's base link.
        base: String,
        /// The chain's tip link.
        tip: String,
    },
    /// A joint on a kinematic chain has a type kinematics cannot handle.
    #[error(
        "robot description {path}: joint `{joint}` on the chain to `{tip}` is of type {kind}; revolute, continuous, prismatic or fixed expected"
    )]
    UnsupportedJoint {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The chain's tip.
        tip: String,
        /// Its type.
        kind: String,
    },
    /// A joint field holds a value that cannot be right (zero axis, lower > upper, NaN).
    #[error("robot description {path}: joint `{joint}`: {field} {message}")]
    BadJoint {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// The field (`axis`, `limit`, `origin`).
        field: &'static str,
        /// What was expected.
        message: String,
    },
    /// A joint vector has the wrong length.
    #[error("{what}: expected {expected} joint values, got {got}")]
    JointCount {
        /// Which vector.
        what: &'static str,
        /// Joints in the chain.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A joint value is NaN or infinite.
    #[error("joint `{joint}`: position {position} is not finite")]
    NotFinite {
        /// The joint.
        joint: String,
        /// The value.
        position: f64,
    },
    /// A joint position lies outside its limits.
    #[error("joint `{joint}`: position {position:.4} outside its limits [{lower:.4}, {upper:.4}]")]
    JointOutOfLimit {
        /// The joint.
        joint: String,
        /// The position.
        position: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// A target pose is farther from the chain's first joint than the arm can reach.
    #[error("target is {distance_m:.3} m from `{from}`, beyond the arm's reach of {reach_m:.3} m")]
    Unreachable {
        /// The chain's first joint.
        from: String,
        /// Distance to the target.
        distance_m: f64,
        /// The chain's reach (sum of its link lengths).
        reach_m: f64,
    },
    /// Inverse kinematics did not reach the target within tolerance.
    #[error(
        "inverse kinematics did not converge after {iterations} iterations and {restarts} restarts: \
         best position error {position_error_m:.2e} m, rotation error {rotation_error_rad:.2e} rad"
    )]
    NotConverged {
        /// Iterations over all attempts.
        iterations: usize,
        /// Restarts from random configurations.
        restarts: usize,
        /// Best position error reached.
        position_error_m: f64,
        /// Rotation error at that configuration.
        rotation_error_rad: f64,
    },
    /// A waypoint of a tool path cannot be reached.
    #[error("tool waypoint at ({:.3}, {:.3}, {:.3}) m: {reason}", position[0], position[1], position[2])]
    Waypoint {
        /// The waypoint's position, world frame.
        position: [f64; 3],
        /// Why IK failed there.
        reason: String,
    },
    /// Consecutive waypoints of a path need a joint to jump (an IK branch change).
    #[error(
        "tool waypoint at ({:.3}, {:.3}, {:.3}) m: a joint would jump {jump_rad:.2} rad from the previous waypoint",
        position[0], position[1], position[2]
    )]
    Discontinuous {
        /// The waypoint's position, world frame.
        position: [f64; 3],
        /// The largest joint change.
        jump_rad: f64,
    },
    /// A waypoint of an arm's joint trajectory cannot be played: out of the arm's limits,
    /// not finite, or not one value per joint.
    #[error(
        "the {arm} arm's trajectory, waypoint {index}{}: {reason}",
        time_secs.map_or_else(String::new, |t| format!(" at {t:.3} s"))
    )]
    TrajectoryWaypoint {
        /// The arm.
        arm: Arm,
        /// The waypoint's index in the trajectory.
        index: usize,
        /// The waypoint's time, seconds from the start (`None` when the trajectory has
        /// no time for it).
        time_secs: Option<f64>,
        /// What is wrong with it.
        reason: String,
    },
    /// A playback longer than the simulator will run, or of no length.
    #[error("a playback of {secs} simulated seconds: a finite length of at most {most} s expected")]
    PlaybackLength {
        /// The trajectories' length and the settling, seconds.
        secs: f64,
        /// The longest playback played, seconds.
        most: f64,
    },
    /// The Python environment the simulator needs is missing or broken.
    #[error("{message}")]
    PythonEnvironment {
        /// What is missing and what to do (`make setup`).
        message: String,
    },
    /// A call into PyBullet raised a Python exception.
    #[error("pybullet: {call}: {message}")]
    Python {
        /// The call that failed.
        call: String,
        /// The Python exception, as Python prints it.
        message: String,
    },
    /// The simulator was asked for something it does not have (unknown body, no rope).
    #[error("simulator: {0}")]
    Simulator(String),
    /// A scene could not be generated or checked.
    #[error("scene: {0}")]
    Scene(String),
}
