//! Scripted demonstrations of the three steps of tying an overhand knot, planned from a
//! rope scene's ground truth (its centre line and crossings). Each step is one carry:
//! one arm grasps a point of the rope, lifts it, carries it along a few waypoints and
//! lays it across another strand, so that the carried strand passes over it.
//!
//! - Step 1 (no crossing to a loop): an end is carried out to one side, back along the
//!   rope and across it about 0.45 m from the end.
//! - Step 2 (a loop to `OUUO`): the end whose strand passes under at the loop's crossing
//!   is laid across the loop's arc from outside.
//! - Step 3 (`OUUO` to an overhand knot) needs an end passed under a strand, which no
//!   single carry does: there is no scripted demonstration of it.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::error::RobotError;
use crate::kinematics::IkParams;
use crate::motion::{LineParams, move_tool_line};
use crate::pr2::{Arm, pointing_down};
use crate::scene::knot::{arc_lengths, crossing_configuration};
use crate::scene::rope::{RopeStep, WORKSPACE_M};
use crate::sim::{Held, Simulator, Table};
use crate::teleop::{MotionParams, close_gripper, home, move_tool, open_gripper, solve_tool_ik};

/// One carry of a rope point.
#[derive(Debug, Clone, PartialEq)]
pub struct Carry {
    /// The arm that carries.
    pub arm: Arm,
    /// The centre-line point grasped.
    pub grasp_index: usize,
    /// Where it is grasped (world frame).
    pub grasp: Point3<f64>,
    /// Gripper yaw about the world z axis, radians: the fingers close across the rope.
    pub yaw_rad: f64,
    /// Waypoints (x, y) the lifted point passes, the last one where it is laid down.
    pub path: Vec<Vector2<f64>>,
}

/// Heights of a carry above the table top, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct CarryHeights {
    /// The tool above the rope's centre line when it closes.
    pub grasp_above_rope_m: f64,
    /// Approach height above the grasped point.
    pub approach_m: f64,
    /// The carried point's height above the table.
    pub lift_m: f64,
    /// Where the gripper opens, above the table.
    pub release_m: f64,
}

impl Default for CarryHeights {
    fn default() -> Self {
        Self { grasp_above_rope_m: 0.013, approach_m: 0.08, lift_m: 0.09, release_m: 0.035 }
    }
}

/// Lateral distance of the detour past the crossed strand, metres.
const OUTSIDE_M: f64 = 0.09;
/// How far beyond the crossed strand the carried point is laid down, metres. Step 2 on
/// the scenes of seeds 5000-5019 and 6000-6019: 29 of 31 performed carries right at
/// 5 cm, 17 of 31 at 7 cm, none of 15 at 11 cm (seeds 5000-5019 only); step 1 is alike
/// at 5 and 7 cm (13 of 15 and 12 of 14, seeds 5000-5019).
const BEYOND_M: f64 = 0.05;
/// Step 1: arc length from the carried end to where it crosses the rope, metres.
const LOOP_LENGTH_M: f64 = 0.45;
/// Points closer than this (arc length) to a crossing are not aimed at, metres.
const CLEAR_OF_CROSSING_M: f64 = 0.08;

/// The carries that perform `step` on a rope with `centre_line`, best first, each with
/// either arm (the nearer first); none when the rope is not in the configuration the
/// step starts from or no carry stays in the workspace.
#[must_use]
pub fn plan(step: RopeStep, centre_line: &[Point3<f64>]) -> Vec<Carry> {
    if centre_line.len() < 3 || !crossing_configuration(centre_line).matches(&step.configuration()) {
        return Vec::new();
    }
    let candidates = match step {
        RopeStep::NoCrossing => loop_carries(centre_line),
        RopeStep::Loop => over_loop_carries(centre_line),
        // The final pull passes an end under a strand, which a carry (always laying the
        // carried strand on top) cannot do; a strand's middle laid across a tail crosses
        // it twice.
        RopeStep::ReadyToPull => Vec::new(),
    };
    candidates
        .into_iter()
        .filter(|c| c.path.iter().all(in_workspace))
        .flat_map(|c| {
            let other = Carry { arm: c.arm.other(), ..c.clone() };
            [c, other]
        })
        .collect()
}

/// The yaw (of the two that close across the rope) with which every pose of `carry` is
/// reachable by its arm from the arm's joints now, following the carry's order; `None`
/// when neither is.
#[must_use]
pub fn reachable_yaw(
    sim: &impl Simulator,
    carry: &Carry,
    table: &Table,
    heights: &CarryHeights,
    ik: &IkParams,
) -> Option<f64> {
    let start = sim.arm_joints(carry.arm).ok()?;
    [carry.yaw_rad, carry.yaw_rad + std::f64::consts::PI].into_iter().find(|&yaw| {
        let mut seed = start.clone();
        key_poses(carry, yaw, table, heights).iter().all(|pose| match solve_tool_ik(sim, carry.arm, pose, &seed, ik) {
            Ok(q) => {
                seed = q;
                true
            }
            Err(_) => false,
        })
    })
}

/// Approach, grasp, lift, the path at lift height, release and retreat.
fn key_poses(carry: &Carry, yaw: f64, table: &Table, heights: &CarryHeights) -> Vec<Isometry3<f64>> {
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * pointing_down();
    let at = |x: f64, y: f64, z: f64| Isometry3::from_parts(Translation3::new(x, y, z), rotation);
    let g = carry.grasp;
    let grasp_z = g.z + heights.grasp_above_rope_m;
    let lift_z = table.top_z_m + heights.lift_m;
    let place = carry.path.last().map_or(Vector2::new(g.x, g.y), |p| *p);
    let mut poses = vec![at(g.x, g.y, grasp_z + heights.approach_m), at(g.x, g.y, grasp_z), at(g.x, g.y, lift_z)];
    poses.extend(carry.path.iter().map(|p| at(p.x, p.y, lift_z)));
    poses.push(at(place.x, place.y, table.top_z_m + heights.release_m));
    poses.push(at(place.x, place.y, lift_z + RETREAT_M));
    poses
}

/// How far above the lift height the gripper retreats after letting go, metres.
const RETREAT_M: f64 = 0.05;

/// Both ends, both sides: out, back along the rope and across it.
fn loop_carries(line: &[Point3<f64>]) -> Vec<Carry> {
    let arc = arc_lengths(line);
    let last = line.len() - 1;
    let mut out = Vec::new();
    for end in [last, 0] {
        let target_s = if end == 0 { LOOP_LENGTH_M } else { arc[last] - LOOP_LENGTH_M };
        let a = nearest_arc_index(&arc, target_s);
        let normal = perpendicular(tangent(line, a));
        for side in [1.0, -1.0] {
            let n = normal * side;
            let (e, at) = (xy(&line[end]), xy(&line[a]));
            let path = vec![e + n * OUTSIDE_M, at + n * OUTSIDE_M, at - n * BEYOND_M];
            out.push(carry_of(line, end, path));
        }
    }
    out
}

/// The end whose strand is under at the loop's crossing, across the loop's arc from
/// outside at the arc point nearest that end.
fn over_loop_carries(line: &[Point3<f64>]) -> Vec<Carry> {
    let arc = arc_lengths(line);
    let config = crossing_configuration(line);
    let Some(crossing) = config.crossings.first() else { return Vec::new() };
    let last = line.len() - 1;
    let end = if crossing.under_s_m > crossing.over_s_m { last } else { 0 };
    let (lo, hi) = (crossing.over_s_m.min(crossing.under_s_m), crossing.over_s_m.max(crossing.under_s_m));
    let loop_points: Vec<usize> = (0..line.len()).filter(|&i| arc[i] > lo && arc[i] < hi).collect();
    if loop_points.is_empty() {
        return Vec::new();
    }
    let centroid = loop_points.iter().map(|&i| xy(&line[i])).sum::<Vector2<f64>>() / loop_points.len() as f64;
    let e = xy(&line[end]);
    let Some(&a) = loop_points
        .iter()
        .filter(|&&i| arc[i] > lo + CLEAR_OF_CROSSING_M && arc[i] < hi - CLEAR_OF_CROSSING_M)
        .min_by(|&&i, &&j| (xy(&line[i]) - e).norm().total_cmp(&(xy(&line[j]) - e).norm()))
    else {
        return Vec::new();
    };
    let at = xy(&line[a]);
    let outward = (at - centroid).try_normalize(1e-9).unwrap_or_else(|| perpendicular(tangent(line, a)));
    vec![carry_of(line, end, vec![at + outward * OUTSIDE_M, at - outward * BEYOND_M])]
}

fn carry_of(line: &[Point3<f64>], grasp_index: usize, path: Vec<Vector2<f64>>) -> Carry {
    let grasp = line[grasp_index];
    let t = tangent(line, grasp_index);
    // Fingers open along the tool's y; turning by the tangent's heading puts the opening
    // across the rope. Headings are taken modulo π so the wrist turns at most a quarter.
    let mut yaw = t.y.atan2(t.x);
    if yaw > std::f64::consts::FRAC_PI_2 {
        yaw -= std::f64::consts::PI;
    } else if yaw <= -std::f64::consts::FRAC_PI_2 {
        yaw += std::f64::consts::PI;
    }
    let arm = if grasp.y >= 0.0 { Arm::Left } else { Arm::Right };
    Carry { arm, grasp_index, grasp, yaw_rad: yaw, path }
}

fn in_workspace(p: &Vector2<f64>) -> bool {
    let margin = 0.05;
    let [x, y] = WORKSPACE_M;
    p.x >= x[0] - margin && p.x <= x[1] + margin && p.y >= y[0] - margin && p.y <= y[1] + margin
}

fn xy(p: &Point3<f64>) -> Vector2<f64> {
    Vector2::new(p.x, p.y)
}

fn tangent(line: &[Point3<f64>], i: usize) -> Vector2<f64> {
    let (a, b) = (i.saturating_sub(1), (i + 1).min(line.len() - 1));
    (xy(&line[b]) - xy(&line[a])).try_normalize(1e-12).unwrap_or_else(Vector2::x)
}

fn perpendicular(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

fn nearest_arc_index(arc: &[f64], s: f64) -> usize {
    (0..arc.len()).min_by(|&i, &j| (arc[i] - s).abs().total_cmp(&(arc[j] - s).abs())).unwrap_or(0)
}

/// Performs `carry` in `sim` on the table `table`: open, approach, grasp, lift, carry
/// along the path, lower, release, retreat and go home.
///
/// # Errors
/// [`RobotError::Scene`] when the gripper closes on nothing, the IK and path errors of
/// a waypoint out of reach, or a simulator error.
pub fn perform(
    sim: &mut impl Simulator,
    carry: &Carry,
    table: &Table,
    heights: &CarryHeights,
    line: &LineParams,
) -> Result<Held, RobotError> {
    let arm = carry.arm;
    let yaw = reachable_yaw(sim, carry, table, heights, &line.ik)
        .ok_or_else(|| RobotError::Scene(format!("the {} arm cannot reach every pose of the carry", arm.name())))?;
    let poses = key_poses(carry, yaw, table, heights);
    let (approach, rest) = poses.split_first().ok_or_else(|| RobotError::Scene("an empty carry".into()))?;
    open_gripper(sim, arm)?;
    move_tool(sim, arm, approach, &MotionParams::default())?;
    move_tool_line(sim, arm, &rest[0], line)?;
    let held = close_gripper(sim, arm)?.ok_or_else(|| {
        RobotError::Scene(format!("the {} gripper closed on nothing at rope point {}", arm.name(), carry.grasp_index))
    })?;
    // Lift, carry along the path, lower: everything up to the release.
    let (retreat, carried) = rest[1..].split_last().ok_or_else(|| RobotError::Scene("an empty carry".into()))?;
    for pose in carried {
        move_tool_line(sim, arm, pose, line)?;
    }
    open_gripper(sim, arm)?;
    move_tool_line(sim, arm, retreat, line)?;
    home(sim, arm, &MotionParams::default())?;
    Ok(held)
}
