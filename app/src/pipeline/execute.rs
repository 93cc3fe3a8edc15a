//! Trajectory transfer: the chosen demo's gripper poses warped into the test scene by
//! the registration's `f` (positions by `f`, orientations by its Jacobian projected onto
//! SO(3)), segment by segment between gripper events, turned into joint trajectories by
//! IK under the joint limits, timed, and played on the simulator with the demo's
//! gripper events.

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

/// Plans the transfer of `demo` by the warp `f` for the robot as it stands in `sim`, over
/// a table whose top is at `table_top_m`: each moving arm's manipulation (its samples
/// near the table, with the gripper events among them) is warped and solved by IK, with a
/// lead-in from the arm's joints now. A demo that moves one arm is performed by the other
/// when the warped poses are out of the demo arm's reach, and when neither reaches them
/// as warped, with the gripper turned half way round, or with either tilted for reach
/// ([`tilted_for_reach`]), the demo is refused.
///
/// # Errors
/// A warped pose the arm cannot reach (named by segment, time and position) or that
/// would make a joint jump; nothing is executed then.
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
    let mut arms = Vec::new();
    let mut trajectories = Vec::new();
    for &(arm, trajectory) in &moving {
        // The manipulation: from the first to the last sample near the table. The moves
        // from and back to the arm's rest are free-space motions, planned, not warped.
        let near =
            |s: &lfd_demos::ArmSample| s.world_from_tool.translation[2] < table_top_m + config.manipulation_height_m;
        let (Some(first), Some(last)) =
            (trajectory.samples.iter().position(near), trajectory.samples.iter().rposition(near))
        else {
            continue;
        };
        let samples = &trajectory.samples[first..=last];
        let demo_poses: Vec<Isometry3<f64>> = samples.iter().map(|s| isometry(&s.world_from_tool)).collect();
        let warped = demo_poses
            .iter()
            .enumerate()
            .map(|(i, pose)| {
                Ok(isometry_of_matrix(&warp_pose_on_plane(f, &pose.to_homogeneous(), i, &Vector3::z_axis())?))
            })
            .collect::<Result<Vec<_>>>()?;
        // A one-arm demo may be performed by either arm: the warp can carry its poses to
        // the side of the table the other arm reaches.
        // And the fingers are alike: the gripper may close turned half way round.
        let arms_to_try = if moving.len() == 1 { vec![arm, arm.other()] } else { vec![arm] };
        let turned: Vec<Isometry3<f64>> = warped.iter().map(turned_gripper).collect();
        // Last, the same poses tilted where they lie far from the arm's shoulder.
        let tilted: Vec<(Arm, Vec<Isometry3<f64>>)> = arms_to_try
            .iter()
            .flat_map(|&a| {
                let shoulder = sim.pr2().shoulder(a, sim.torso_m());
                [&warped, &turned].map(|poses| (a, poses.iter().map(|p| tilted_for_reach(p, &shoulder)).collect()))
            })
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
        let Some((by, start, joints, warped)) = solved else { bail!("{}", refusals.join("; and with the ")) };
        let limits = sim.pr2().arm(by).velocity_limits();
        let lead_in = smooth_times(&start, &joints[..1], &limits, config.max_speed_fraction, config.lead_in_secs)[0];
        let (t0, t_end) = (samples[0].time_ns, samples[samples.len() - 1].time_ns);
        let demo_times: Vec<f64> = samples.iter().map(|s| (s.time_ns - t0) as f64 * 1e-9).collect();
        let mut times_secs = vec![0.0];
        times_secs.extend(demo_times.iter().map(|t| lead_in + t));
        let mut all = vec![start];
        all.extend(joints);
        // Gripper events of the manipulation; any at the rest are not part of it.
        let events = gripper_events(trajectory)
            .into_iter()
            .filter(|(t, _)| (t0..=t_end).contains(t))
            .map(|(t, e)| (lead_in + (t - t0) as f64 * 1e-9, e))
            .collect();
        trajectories.push(JointTrajectory { arm: by, times_secs, joints: all, events });
        arms.push(WarpedArm { arm: by, demo: demo_poses, warped });
    }
    if trajectories.is_empty() {
        bail!("demo `{}`: no arm moves", demo.info.id);
    }
    let slowdown = slow_down(sim, &mut trajectories, config.max_speed_fraction);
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

/// Stretches every trajectory's time after its lead-in by one factor so that no joint
/// exceeds `max_fraction` of its velocity limit; returns the factor (at least 1).
fn slow_down(sim: &impl Simulator, trajectories: &mut [JointTrajectory], max_fraction: f64) -> f64 {
    let peak =
        trajectories.iter().map(|t| t.peak_speed_fraction(&sim.pr2().arm(t.arm).velocity_limits())).fold(0.0, f64::max);
    let factor = (peak / max_fraction).max(1.0);
    if factor > 1.0 {
        for t in trajectories {
            let lead_in = t.times_secs.get(1).copied().unwrap_or(0.0);
            let stretch = |s: f64| if s <= lead_in { s } else { lead_in + (s - lead_in) * factor };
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
