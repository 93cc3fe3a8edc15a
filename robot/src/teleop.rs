//! Teleoperation primitives: each one call that solves IK and moves the arm smoothly
//! (jog the gripper in its own or the world frame, open, close, home), on any
//! [`Simulator`].

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::RobotError;
use crate::kinematics::{IkParams, solve_ik, wrap_angle};
use crate::pr2::{Arm, max_opening_m};
use crate::sim::{Held, Simulator};

/// The frame a jog is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JogFrame {
    /// Axes of the world (the robot's base): x forward, y left, z up.
    World,
    /// Axes of the gripper's tool frame: x along the fingers.
    Tool,
}

/// One jog of the gripper: a translation and a rotation (axis × angle, radians), both in
/// `frame`; the rotation turns about the tool frame's origin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Jog {
    /// Translation, metres.
    pub translation_m: [f64; 3],
    /// Rotation vector, radians.
    pub rotation_rad: [f64; 3],
    /// The frame both are in.
    pub frame: JogFrame,
}

/// How fast motions go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionParams {
    /// Fraction of each joint's velocity limit used at the peak of a motion.
    pub speed_fraction: f64,
    /// Shortest duration of a motion, seconds.
    pub min_duration_secs: f64,
    /// Extra time allowed for the joints to settle on the target, seconds.
    pub settle_secs: f64,
    /// Joint error counted as arrived, radians.
    pub arrived_rad: f64,
    /// IK settings.
    pub ik: IkParams,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            speed_fraction: 0.5,
            min_duration_secs: 0.2,
            settle_secs: 0.5,
            arrived_rad: 2e-3,
            ik: IkParams::default(),
        }
    }
}

/// `world_from_tool` of an arm as the kinematic model puts it at the simulator's joints.
///
/// # Errors
/// When the simulator fails.
pub fn tool_pose(sim: &impl Simulator, arm: Arm) -> Result<Isometry3<f64>, RobotError> {
    let q = sim.arm_joints(arm)?;
    Ok(sim.pr2().tool_pose(arm, sim.torso_m(), &q))
}

/// Moves the arm to joint positions `target` along a straight line in joint space with
/// a smooth (cosine) speed profile, timed so no joint exceeds its share of its velocity
/// limit, then waits for the joints to settle. Returns the simulated seconds taken.
///
/// # Errors
/// [`RobotError::JointOutOfLimit`] for a target outside the limits, or a simulator error.
pub fn move_arm(sim: &mut impl Simulator, arm: Arm, target: &[f64], params: &MotionParams) -> Result<f64, RobotError> {
    let chain = sim.pr2().arm(arm).clone();
    chain.check("arm target", target, 1e-9)?;
    let start = sim.arm_joints(arm)?;
    let dt = sim.time_step_secs();
    // Peak speed of a cosine profile is π/2 times its mean.
    let duration = chain
        .joints
        .iter()
        .zip(start.iter().zip(target))
        .map(|(j, (a, b))| (b - a).abs() * std::f64::consts::FRAC_PI_2 / (j.velocity_limit * params.speed_fraction))
        .fold(params.min_duration_secs, f64::max);
    let steps = (duration / dt).ceil() as usize;
    let t0 = sim.time_secs();
    for k in 1..=steps {
        let s = smooth_fraction(k, steps);
        let q: Vec<f64> = start.iter().zip(target).map(|(a, b)| a + s * (b - a)).collect();
        sim.command_arm(arm, &q)?;
        sim.step(1)?;
    }
    let settle_steps = (params.settle_secs / dt).ceil() as usize;
    for _ in 0..settle_steps {
        let q = sim.arm_joints(arm)?;
        if q.iter().zip(target).all(|(a, b)| (a - b).abs() < params.arrived_rad) {
            break;
        }
        sim.step(1)?;
    }
    Ok(sim.time_secs() - t0)
}

/// How far along a smooth (cosine) motion of `steps` steps the `k`-th step is: 0 at the
/// start, 1 at the end, with zero speed at both.
#[must_use]
pub fn smooth_fraction(k: usize, steps: usize) -> f64 {
    0.5 - 0.5 * (std::f64::consts::PI * k as f64 / steps.max(1) as f64).cos()
}

/// Solves IK for `world_from_tool` seeded from the arm's current joints and moves there.
///
/// # Errors
/// The IK errors ([`RobotError::Unreachable`], [`RobotError::NotConverged`]) before
/// anything moves, or a simulator error.
pub fn move_tool(
    sim: &mut impl Simulator,
    arm: Arm,
    world_from_tool: &Isometry3<f64>,
    params: &MotionParams,
) -> Result<f64, RobotError> {
    let seed = sim.arm_joints(arm)?;
    let q = solve_tool_ik(sim, arm, world_from_tool, &seed, &params.ik)?;
    move_arm(sim, arm, &q, params)
}

/// IK of a world tool pose for the simulator's PR2 at its torso height.
///
/// # Errors
/// As [`solve_ik`].
pub fn solve_tool_ik(
    sim: &impl Simulator,
    arm: Arm,
    world_from_tool: &Isometry3<f64>,
    seed: &[f64],
    params: &IkParams,
) -> Result<Vec<f64>, RobotError> {
    let pr2 = sim.pr2();
    let original = seed;
    let seed: Vec<f64> = seed
        .iter()
        .zip(&pr2.arm(arm).joints)
        .map(|(&v, j)| if j.limits.is_none() { wrap_angle(v) } else { j.clamp(v) })
        .collect();
    let torso_from_tool = pr2.base_from_torso(sim.torso_m()).inverse() * world_from_tool;
    let solution = solve_ik(pr2.arm(arm), &torso_from_tool, &seed, params)?.joints;
    // Continuous joints were solved near the wrapped seed: put them back near the caller's.
    Ok(solution
        .iter()
        .zip(&pr2.arm(arm).joints)
        .zip(seed.iter().zip(original))
        .map(|((q, j), (w, o))| if j.limits.is_none() { q - w + o } else { *q })
        .collect())
}

/// The tool pose one jog away from `world_from_tool`.
#[must_use]
pub fn jogged(world_from_tool: &Isometry3<f64>, jog: &Jog) -> Isometry3<f64> {
    let t = Vector3::from(jog.translation_m);
    let r = UnitQuaternion::from_scaled_axis(Vector3::from(jog.rotation_rad));
    match jog.frame {
        JogFrame::World => Isometry3::from_parts(
            Translation3::from(world_from_tool.translation.vector + t),
            r * world_from_tool.rotation,
        ),
        JogFrame::Tool => world_from_tool * Isometry3::from_parts(Translation3::from(t), r),
    }
}

/// Jogs the gripper: IK to the jogged pose from the current joints, then a smooth move.
///
/// # Errors
/// The IK errors when the jog leaves the reachable space (nothing moves then), or a
/// simulator error.
pub fn jog(sim: &mut impl Simulator, arm: Arm, jog: &Jog, params: &MotionParams) -> Result<f64, RobotError> {
    let target = jogged(&tool_pose(sim, arm)?, jog);
    move_tool(sim, arm, &target, params)
}

/// Opens the gripper fully (releasing what it holds) and waits for the fingers.
///
/// # Errors
/// A simulator error.
pub fn open_gripper(sim: &mut impl Simulator, arm: Arm) -> Result<(), RobotError> {
    sim.command_gripper(arm, max_opening_m())?;
    sim.step((0.5 / sim.time_step_secs()) as usize)
}

/// Closes the gripper, grasping what lies between the pads, and waits for the fingers.
///
/// # Errors
/// A simulator error.
pub fn close_gripper(sim: &mut impl Simulator, arm: Arm) -> Result<Option<Held>, RobotError> {
    let held = sim.close_gripper(arm)?;
    sim.step((0.5 / sim.time_step_secs()) as usize)?;
    Ok(held)
}

/// Moves the arm to its home configuration ([`crate::pr2::Pr2::home_near`]: continuous
/// joints the short way round).
///
/// # Errors
/// As [`move_arm`], or when the description cannot reach its home.
pub fn home(sim: &mut impl Simulator, arm: Arm, params: &MotionParams) -> Result<f64, RobotError> {
    let q = sim.pr2().home_near(arm, sim.torso_m(), &sim.arm_joints(arm)?)?;
    move_arm(sim, arm, &q, params)
}
