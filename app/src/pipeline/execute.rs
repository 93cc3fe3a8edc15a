//! Trajectory transfer: the chosen demo's gripper poses over its manipulation (its
//! samples near the table) warped into the test scene by the registration's `f`
//! (positions by `f`, orientations by its Jacobian projected onto SO(3)), turned into
//! joint trajectories by IK under the joint limits, timed, and played on the simulator
//! with the demo's gripper events. Refusals name the segment (between gripper events
//! and marks) of the pose that cannot be followed.

use anyhow::{Result, bail};
use lfd_demos::model::CLOSED_BELOW_M;
use lfd_demos::{ArmTrajectory, Demo};
use lfd_registration::Tps;
use lfd_registration::warp::warp_pose_on_plane;
use lfd_robot::RobotError;
use lfd_robot::motion::{GripperEvent, JointTrajectory, follow_poses, smooth_times};
use lfd_robot::pr2::{Arm, tilted_for_reach, turned_gripper};
use lfd_robot::sim::Simulator;
use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion, Vector3};

use super::config::ExecutionConfig;
use super::pose::isometry;

/// An arm's demo and warped tool poses.
#[derive(Debug, Clone)]
pub struct WarpedArm {
    /// The arm.
    pub arm: Arm,
    /// The demo's tool poses.
    pub demo: Vec<Isometry3<f64>>,
    /// The same warped into the test scene.
    pub warped: Vec<Isometry3<f64>>,
}

/// A transfer ready to execute.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The arms that move, with their poses.
    pub arms: Vec<WarpedArm>,
    /// Their joint trajectories, timed from the start of execution.
    pub trajectories: Vec<JointTrajectory>,
    /// How much slower than the demo it runs (1: as demonstrated).
    pub slowdown: f64,
}

/// An arm counts as still when no joint strays farther than this from its first sample
/// and its gripper neither opens nor closes, radians.
const STILL_RAD: f64 = 0.01;

/// Demos refused before anything of them was executed: their warped trajectories cannot
/// be followed (a pose out of reach, a joint that would jump, nothing near the table to
/// manipulate). The reasons, one per demo, best-ranked first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub Vec<String>);

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.join("\n"))
    }
}

impl std::error::Error for Refused {}

/// Whether `error` is a [`Refused`] transfer, as opposed to a failure of the library,
/// model, registration or simulator.
#[must_use]
pub fn is_refusal(error: &anyhow::Error) -> bool {
    error.downcast_ref::<Refused>().is_some()
}

/// Plans the transfer of `demo` by the warp `f` for the robot as it stands in `sim`, over
/// a table whose top is at `table_top_m`: each moving arm's manipulation (its samples
/// near the table, with the gripper events among them) is warped and solved by IK, with a
/// lead-in from the arm's joints now, and timed on one clock with the other arm's (as far
/// apart as in the demo). A demo that moves one arm is performed by the other
/// when the warped poses are out of the demo arm's reach, and when neither reaches them
/// as warped, with the gripper turned half way round, or with either tilted for reach
/// ([`tilted_for_reach`]), the demo is refused.
///
/// # Errors
/// [`Refused`] for a warped pose the arm cannot reach (named by segment, time and
/// position) or that would make a joint jump, a warp that cannot carry a pose, and a demo
/// with nothing near the table; nothing is executed then. A demo arm that is neither
/// `left` nor `right`, and simulator errors.
pub fn plan(sim: &impl Simulator, demo: &Demo, f: &Tps, table_top_m: f64, config: &ExecutionConfig) -> Result<Plan> {
    let ik = &config.ik();
    let segments = demo.segments();
    let segment_at = |t_ns: u64| {
        segments
            .iter()
            .position(|s| t_ns >= s.start_ns && t_ns <= s.end_ns)
            .map_or_else(String::new, |k| format!("segment {} ({})", k + 1, segments[k].starts_with))
    };
    let mut moving = Vec::new();
    for trajectory in &demo.arms {
        let Some(arm) = Arm::named(&trajectory.arm) else {
            bail!("demo `{}`: arm `{}`: left or right expected", demo.info.id, trajectory.arm);
        };
        if !is_still(trajectory) {
            moving.push((arm, trajectory));
        }
    }
    // Each arm's manipulation: from its first to its last sample near the table. The
    // moves from and back to the arm's rest are not warped: a joint-space move to the
    // first warped pose (the lead-in), and home after the last.
    let near = |s: &lfd_demos::ArmSample| s.world_from_tool.translation[2] < table_top_m + config.manipulation_height_m;
    let manipulations: Vec<(Arm, &ArmTrajectory, &[lfd_demos::ArmSample])> = moving
        .iter()
        .filter_map(|&(arm, trajectory)| {
            let first = trajectory.samples.iter().position(near)?;
            let last = trajectory.samples.iter().rposition(near)?;
            Some((arm, trajectory, &trajectory.samples[first..=last]))
        })
        .collect();
    // One clock for all the arms, from the first arm's manipulation: arms that work
    // together in the demo keep pace in the transfer.
    let t0 = manipulations.iter().map(|(_, _, samples)| samples[0].time_ns).min().unwrap_or(0);
    let mut arms = Vec::new();
    let mut solved_arms = Vec::new();
    for &(arm, trajectory, samples) in &manipulations {
        let demo_poses: Vec<Isometry3<f64>> = samples.iter().map(|s| isometry(&s.world_from_tool)).collect();
        let warped = demo_poses
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                warp_pose_on_plane(f, &pose.to_homogeneous(), i, &Vector3::z_axis())
                    .map(|m| isometry_of_matrix(&m))
                    .map_err(|e| Refused(vec![format!("{} arm: {e}", arm.name())]))
            })
            .collect::<Result<Vec<_>, Refused>>()?;
        // A one-arm demo may be performed by either arm: the warp can carry its poses to
        // the side of the table the other arm reaches.
        // And the fingers are alike: the gripper may close turned half way round.
        let arms_to_try = if moving.len() == 1 { vec![arm, arm.other()] } else { vec![arm] };
        let turned: Vec<Isometry3<f64>> = warped.iter().map(turned_gripper).collect();
        // Last, the same poses tilted where they lie far from the arm's shoulder (where
        // none does, the tilted poses are the ones tried already).
        let tilted: Vec<(Arm, Vec<Isometry3<f64>>)> = arms_to_try
            .iter()
            .flat_map(|&a| {
                let shoulder = sim.pr2().shoulder(a, sim.torso_m());
                [&warped, &turned].map(|poses| {
                    let leaning: Vec<Isometry3<f64>> = poses.iter().map(|p| tilted_for_reach(p, &shoulder)).collect();
                    (a, (leaning != *poses).then_some(leaning))
                })
            })
            .filter_map(|(a, leaning)| leaning.map(|l| (a, l)))
            .collect();
        let variants = arms_to_try
            .iter()
            .flat_map(|&a| [(a, &warped, ""), (a, &turned, "")])
            .chain(tilted.iter().map(|(a, poses)| (*a, poses, " (tilted for reach)")));
        let mut solved = None;
        let mut refusals = Vec::new();
        for (by, poses, how) in variants {
            let start = sim.arm_joints(by)?;
            match follow_poses(sim, by, &start, poses, false, ik) {
                Ok(joints) => {
                    solved = Some((by, start, joints, poses.clone()));
                    break;
                }
                Err((i, e)) => {
                    let (sample, target) = (&samples[i], warped[i].translation);
                    let what = if matches!(e, RobotError::Discontinuous { .. }) {
                        "would make a joint jump"
                    } else {
                        "is unreachable"
                    };
                    refusals.push(format!(
                        "{} arm{how}, {}, t = {:.2} s: warped tool pose at ({:.3}, {:.3}, {:.3}) m {what}: {e}",
                        by.name(),
                        segment_at(sample.time_ns),
                        sample.time_ns as f64 * 1e-9,
                        target.x,
                        target.y,
                        target.z
                    ));
                }
            }
        }
        let Some((by, start, joints, warped)) = solved else {
            return Err(Refused(vec![refusals.join("; and with the ")]).into());
        };
        solved_arms.push((by, trajectory, samples, start, joints));
        arms.push(WarpedArm { arm: by, demo: demo_poses, warped });
    }
    if solved_arms.is_empty() && moving.is_empty() {
        return Err(Refused(vec![format!("demo `{}`: no arm moves", demo.info.id)]).into());
    }
    if solved_arms.is_empty() {
        let why = format!(
            "demo `{}`: no arm comes within {} m of the table (`execution.manipulation_height_m`), so nothing \
             of it is manipulation",
            demo.info.id, config.manipulation_height_m
        );
        return Err(Refused(vec![why]).into());
    }
    // The lead-in gives every arm time to reach its first pose; the demo's clock runs
    // from its end.
    let lead_in = solved_arms
        .iter()
        .map(|(by, _, samples, start, joints)| {
            let limits = sim.pr2().arm(*by).velocity_limits();
            let own = smooth_times(start, &joints[..1], &limits, config.max_speed_fraction, config.lead_in_secs)[0];
            own - (samples[0].time_ns - t0) as f64 * 1e-9
        })
        .fold(config.lead_in_secs, f64::max);
    let seconds = |ns: u64| lead_in + (ns - t0) as f64 * 1e-9;
    let mut trajectories: Vec<JointTrajectory> = solved_arms
        .into_iter()
        .map(|(by, trajectory, samples, start, joints)| {
            let mut times_secs = vec![0.0];
            times_secs.extend(samples.iter().map(|s| seconds(s.time_ns)));
            let mut all = vec![start];
            all.extend(joints);
            // Gripper events of the manipulation; any at the rest are not part of it.
            let span = samples[0].time_ns..=samples[samples.len() - 1].time_ns;
            let events = gripper_events(trajectory)
                .into_iter()
                .filter(|(t, _)| span.contains(t))
                .map(|(t, e)| (seconds(t), e))
                .collect();
            JointTrajectory { arm: by, times_secs, joints: all, events }
        })
        .collect();
    let slowdown = slow_down(sim, &mut trajectories, config.max_speed_fraction, lead_in);
    Ok(Plan { arms, trajectories, slowdown })
}

/// The demo's arm motions as they were recorded (joints and gripper events, timed from
/// the demo's start), for replaying it unwarped.
///
/// # Errors
/// An arm that is neither `left` nor `right`.
pub fn recorded(demo: &Demo) -> Result<Vec<JointTrajectory>> {
    demo.arms
        .iter()
        .filter(|t| !t.samples.is_empty())
        .map(|t| {
            let Some(arm) = Arm::named(&t.arm) else {
                bail!("demo `{}`: arm `{}`: left or right expected", demo.info.id, t.arm);
            };
            let seconds = |ns: u64| ns as f64 * 1e-9;
            Ok(JointTrajectory {
                arm,
                times_secs: t.samples.iter().map(|s| seconds(s.time_ns)).collect(),
                joints: t.samples.iter().map(|s| s.joints.clone()).collect(),
                events: gripper_events(t).into_iter().map(|(ns, e)| (seconds(ns), e)).collect(),
            })
        })
        .collect()
}

/// Stretches every trajectory's time after the lead-in (`lead_in_secs`) by one factor so
/// that no joint exceeds `max_fraction` of its velocity limit; returns the factor (at
/// least 1).
fn slow_down(sim: &impl Simulator, trajectories: &mut [JointTrajectory], max_fraction: f64, lead_in_secs: f64) -> f64 {
    let peak =
        trajectories.iter().map(|t| t.peak_speed_fraction(&sim.pr2().arm(t.arm).velocity_limits())).fold(0.0, f64::max);
    let factor = (peak / max_fraction).max(1.0);
    if factor > 1.0 {
        let stretch = |s: f64| if s <= lead_in_secs { s } else { lead_in_secs + (s - lead_in_secs) * factor };
        for t in trajectories {
            for s in &mut t.times_secs {
                *s = stretch(*s);
            }
            for e in &mut t.events {
                e.0 = stretch(e.0);
            }
        }
    }
    factor
}

fn is_still(trajectory: &ArmTrajectory) -> bool {
    let Some(first) = trajectory.samples.first() else { return true };
    gripper_events(trajectory).is_empty()
        && trajectory.samples.iter().all(|s| s.joints.iter().zip(&first.joints).all(|(a, b)| (a - b).abs() < STILL_RAD))
}

/// The gripper events of a demo arm: where its opening crosses the closed threshold,
/// timed at the sample before the crossing (nanoseconds of the demo's clock).
fn gripper_events(trajectory: &ArmTrajectory) -> Vec<(u64, GripperEvent)> {
    trajectory
        .samples
        .windows(2)
        .filter_map(|w| {
            let (was, is) = (w[0].gripper_m < CLOSED_BELOW_M, w[1].gripper_m < CLOSED_BELOW_M);
            match (was, is) {
                (false, true) => Some((w[0].time_ns, GripperEvent::Close)),
                (true, false) => Some((w[0].time_ns, GripperEvent::Open)),
                _ => None,
            }
        })
        .collect()
}

fn isometry_of_matrix(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r = nalgebra::Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned());
    Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), UnitQuaternion::from_rotation_matrix(&r))
}

#[cfg(test)]
mod tests {
    use lfd_demos::ArmSample;
    use lfd_robot::kinematics::IkParams;
    use lfd_robot::pr2::{Pr2, pointing_down};
    use lfd_robot::sim::WorldConfig;
    use lfd_robot::sim::pybullet::PyBullet;
    use lfd_robot::teleop::solve_tool_ik;

    use super::super::fixtures;
    use super::super::pose::pose_of;
    use super::*;

    /// Samples of `arm` at 20 Hz for 2 s: high above the table until `descends_at_secs`,
    /// then over it at `y`, drifting forward; the gripper closes at 1 s.
    fn arm_samples(sim: &PyBullet, arm: Arm, y: f64, descends_at_secs: f64) -> ArmTrajectory {
        let mut seed = sim.arm_joints(arm).unwrap();
        let samples = (0..40)
            .map(|k| {
                let t = f64::from(k) * 0.05;
                let z = if t < descends_at_secs { 0.95 } else { 0.76 };
                let pose = Isometry3::from_parts(Translation3::new(0.6 + 0.025 * t, y, z), pointing_down());
                seed = solve_tool_ik(sim, arm, &pose, &seed, &IkParams::default()).unwrap();
                let gripper_m = if t < 1.0 { 0.08 } else { 0.0 };
                ArmSample {
                    time_ns: (t * 1e9).round() as u64,
                    world_from_tool: pose_of(&pose),
                    gripper_m,
                    joints: seed.clone(),
                }
            })
            .collect();
        let joint_names = sim.pr2().arm(arm).joints.iter().map(|j| j.name.clone()).collect();
        ArmTrajectory { arm: arm.name().into(), joint_names, samples }
    }

    #[test]
    fn arms_that_work_together_keep_the_demo_s_pace() {
        let sim = PyBullet::new(Pr2::builtin().unwrap(), WorldConfig::default()).unwrap();
        // The right arm comes down half a second after the left; both close at 1 s.
        let arms = vec![arm_samples(&sim, Arm::Left, 0.15, 0.0), arm_samples(&sim, Arm::Right, -0.15, 0.5)];
        let demo = fixtures::demo("two-arms", "3", vec![[0.6, 0.0, 0.71]], arms);
        let plan = plan(&sim, &demo, &Tps::identity(), 0.7, &ExecutionConfig::default()).unwrap();
        let [left, right] = &plan.trajectories[..] else { panic!("{} trajectories", plan.trajectories.len()) };
        assert_eq!((left.arm, right.arm), (Arm::Left, Arm::Right));
        // Each starts its manipulation at the demo's time of it, on one clock.
        let gap = right.times_secs[1] - left.times_secs[1];
        assert!((gap - 0.5 * plan.slowdown).abs() < 1e-6, "the right arm comes {gap} s after the left");
        let closes = |t: &JointTrajectory| t.events.iter().find(|e| e.1 == GripperEvent::Close).map(|e| e.0).unwrap();
        assert!((closes(left) - closes(right)).abs() < 1e-6, "closes at {} and {} s", closes(left), closes(right));
        // The lead-in, before the first arm's manipulation, is no shorter than configured.
        assert!(left.times_secs[1] >= ExecutionConfig::default().lead_in_secs - 1e-9);
    }
}
