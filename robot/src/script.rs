//! Scripted demonstrations of the three steps of tying an overhand knot, planned from a
//! rope scene's ground truth (its centre line and crossings). Each step is one carry:
//! one arm grasps a point of the rope, lifts it, carries it along a few waypoints and
//! lays it across another strand, so that the carried strand passes over it.
//!
//! - Step 1 (no crossing to a loop): an end is carried out to one side, back along the
//!   rope and across it about 0.45 m from the end.
//! - Step 2 (a loop to `OUUO`): the end whose strand passes under at the loop's crossing
//!   is laid across the loop's arc from outside.
//! - Step 3 (`OUUO` to an overhand knot) needs the free end, which lies inside the
//!   knot's last lobe, passed under the lobe's strand. A carry cannot pass anything
//!   under, but it can lay that strand over the end, which comes to the same crossing:
//!   a point of the strand is lifted (4.5 cm only) and laid down just beyond the end, so
//!   that one leg of the V the strand then forms crosses the end's tail and the other
//!   passes around its tip. Where the V comes to lie is predicted from the centre line (a
//!   taut string dragged at one point), and only carries whose predicted rope is an
//!   overhand knot, with the new crossing clear of the others, are planned.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::error::RobotError;
use crate::kinematics::IkParams;
use crate::motion::{LineParams, move_tool_line};
use crate::pr2::{Arm, pointing_down};
use crate::scene::knot::{
    Crossing, CrossingConfiguration, OVERHAND_DETERMINANT, arc_lengths, crossing_configuration, knot_determinant,
};
use crate::scene::rope::{RopeStep, WORKSPACE_M, overhand};
use crate::sim::{Held, Simulator, Table};
use crate::teleop::{MotionParams, close_gripper, home, move_tool, open_gripper, solve_tool_ik};

/// Revision of the scripted demonstrator, raised with every change that makes it record
/// other demos (its carries, or the scenes of its steps), so that caches of its demos are
/// made anew.
pub const REVISION: u32 = 2;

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

impl CarryHeights {
    /// The heights of the carries of `step`. Step 3 lifts its strand only 4.5 cm: lifted
    /// 9 cm, a point of the knot's last lobe takes most of the lobe off the table and the
    /// knot collapses (seeds 100000-100039: 1 of 15 performed carries right at 9 cm, 7 of
    /// 15 at 4.5 cm).
    #[must_use]
    pub fn of(step: RopeStep) -> Self {
        match step {
            RopeStep::NoCrossing | RopeStep::Loop => Self::default(),
            RopeStep::ReadyToPull => Self { lift_m: 0.045, ..Self::default() },
        }
    }
}

/// Lateral distance of the detour past the crossed strand, metres.
const OUTSIDE_M: f64 = 0.09;
/// Step 2: how far beyond the crossed strand the carried end is laid down, metres. On
/// the scenes of seeds 5000-5019 and 6000-6019: 29 of 31 performed carries right at
/// 5 cm, 17 of 31 at 7 cm, none of 15 at 11 cm (seeds 5000-5019 only).
const BEYOND_M: f64 = 0.05;
/// Step 1: arc length from the carried end to where it crosses the rope, metres.
const LOOP_LENGTH_M: f64 = 0.45;
/// Step 1: how far beyond the crossed strand the end is laid down, metres. The scripted
/// carry is alike at 5 and 7 cm (13 of 15 and 12 of 14 right, seeds 5000-5019), but a
/// warped one lays the end a few centimetres off, and the end laid short of the strand
/// makes no loop: transferred onto seeds 1-50 from a library of 10, 39 came out right
/// with demos laid 5 cm beyond, 44 with demos laid 8 cm beyond.
const LOOP_BEYOND_M: f64 = 0.08;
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
        RopeStep::ReadyToPull => cover_carries(centre_line),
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
            let path = vec![e + n * OUTSIDE_M, at + n * OUTSIDE_M, at - n * LOOP_BEYOND_M];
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

/// Step 3: grasp points clear of the crossings and of the ends, and every pass of the
/// predicted knot this far from the others and from the ends (where a strand lands is
/// known to a few centimetres), metres.
const COVER_CLEAR_M: f64 = 0.015;
/// Step 3: drop points are tried on a grid of this spacing around the grasp...
const COVER_GRID_M: f64 = 0.015;
/// ... out to this distance from it, metres.
const COVER_REACH_M: f64 = 0.15;
/// Step 3: the rope this far along on either side of the grasp must end up farther from
/// the carried point than it was (the strand is pulled taut, not pushed into a heap),
/// metres of arc.
const COVER_TAUT_M: [f64; 2] = [0.04, 0.08];
/// Step 3: at most this many carries are planned (the steadiest first).
const COVER_CARRIES: usize = 4;
/// Step 3: the carried point is laid down this far beyond the drop point of the
/// prediction, along the carry: the strand's legs sag rather than lie straight, and land
/// short of where the taut string would. Seeds 100000-100039: 7 of 15 performed carries
/// right at 1.5 cm, 5 of 13 at 0.
const COVER_BEYOND_M: f64 = 0.015;

/// Step 3: the carries whose predicted rope ([`laid_over`]) is an overhand knot with its
/// passes clear of each other, the strand pulled taut; those whose drop point has the
/// most grid neighbours that predict the same first (they stand the most error in where
/// the strand lands), then the shortest.
fn cover_carries(line: &[Point3<f64>]) -> Vec<Carry> {
    let arc = arc_lengths(line);
    let total = arc[line.len() - 1];
    let clear = |s: &[f64], at: f64| {
        at > COVER_CLEAR_M && at < total - COVER_CLEAR_M && s.iter().all(|p| (p - at).abs() > COVER_CLEAR_M)
    };
    let passes = |config: &CrossingConfiguration| -> Vec<f64> {
        config.crossings.iter().flat_map(|c| [c.over_s_m, c.under_s_m]).collect()
    };
    let original = crossing_configuration(line);
    let before = passes(&original);
    // A crossing of the predicted rope that was there before (its strands shift by
    // millimetres where the dragged part ends).
    let is_original = |c: &Crossing| {
        original
            .crossings
            .iter()
            .any(|o| (o.over_s_m - c.over_s_m).abs() < 0.01 && (o.under_s_m - c.under_s_m).abs() < 0.01)
    };
    let knotted = |grasp: usize, drop: Vector2<f64>| {
        let laid = laid_over(line, &arc, grasp, drop);
        let config = crossing_configuration(&laid);
        let after = passes(&config);
        // The passes of the crossings the carry makes, each clear of every other pass and
        // of the ends.
        let made = config.crossings.iter().filter(|c| !is_original(c)).flat_map(|c| [c.over_s_m, c.under_s_m]);
        config.matches(&overhand())
            && knot_determinant(&laid) == OVERHAND_DETERMINANT
            && made.into_iter().all(|at| {
                let others: Vec<f64> = after.iter().copied().filter(|s| (s - at).abs() > 1e-9).collect();
                clear(&others, at)
            })
    };
    let taut = |grasp: usize, drop: Vector2<f64>| {
        let g = xy(&line[grasp]);
        (0..line.len())
            .filter(|&i| (COVER_TAUT_M[0]..=COVER_TAUT_M[1]).contains(&(arc[i] - arc[grasp]).abs()))
            .all(|i| (xy(&line[i]) - drop).norm() > (xy(&line[i]) - g).norm())
    };
    let steps = (COVER_REACH_M / COVER_GRID_M).round() as i32;
    let mut scored = Vec::new();
    for grasp in (0..line.len()).filter(|&i| clear(&before, arc[i])) {
        let g = xy(&line[grasp]);
        let at = |u: i32, v: i32| g + Vector2::new(f64::from(u), f64::from(v)) * COVER_GRID_M;
        // Each grid point is predicted once, whether as a drop point or a neighbour.
        let mut predicted = std::collections::HashMap::new();
        let mut knot_at = |u: i32, v: i32| *predicted.entry((u, v)).or_insert_with(|| knotted(grasp, at(u, v)));
        for (u, v) in (-steps..=steps).flat_map(|u| (-steps..=steps).map(move |v| (u, v))) {
            let drop = at(u, v);
            if (drop - g).norm() > COVER_REACH_M || !in_workspace(&drop) || !taut(grasp, drop) || !knot_at(u, v) {
                continue;
            }
            let steady = (-2..=2)
                .flat_map(|du| (-2..=2).map(move |dv| (du, dv)))
                .filter(|&(du, dv)| (du, dv) != (0, 0) && knot_at(u + du, v + dv))
                .count();
            scored.push((steady, (drop - g).norm(), grasp, drop));
        }
    }
    scored.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)));
    scored
        .into_iter()
        .take(COVER_CARRIES)
        .map(|(_, _, grasp, drop)| {
            let along = (drop - xy(&line[grasp])).try_normalize(1e-12).unwrap_or_else(Vector2::x);
            carry_of(line, grasp, vec![drop + along * COVER_BEYOND_M])
        })
        .collect()
}

/// The rope `line` after its point `grasp` is lifted, carried to `drop` and laid down,
/// as a taut string dragged at one point: on each side the rope follows the carried point
/// up to the first point whose arc length from the grasp covers its distance from
/// `drop` (the rope beyond it stays), lying straight from `drop` to there and on top of
/// everything it crosses. A side with no such point is dragged whole, straight behind.
fn laid_over(line: &[Point3<f64>], arc: &[f64], grasp: usize, drop: Vector2<f64>) -> Vec<Point3<f64>> {
    let top = line.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + 0.02;
    let mut laid = line.to_vec();
    let last = line.len() - 1;
    let sides: [Vec<usize>; 2] = [(0..grasp).rev().collect(), (grasp + 1..=last).collect()];
    laid[grasp] = Point3::new(drop.x, drop.y, top);
    for side in sides {
        let reach = |i: usize| (arc[i] - arc[grasp]).abs();
        let Some(&end) = side.last() else { continue };
        // The dragged points, the point they lie towards, the arc they span, and the
        // length they are laid along.
        let (dragged, towards, span, length) = match side.iter().position(|&i| reach(i) >= (xy(&line[i]) - drop).norm())
        {
            Some(k) => (&side[..k], xy(&line[side[k]]), reach(side[k]), (xy(&line[side[k]]) - drop).norm()),
            None => (&side[..], xy(&line[end]), reach(end), reach(end)),
        };
        let direction = (towards - drop).try_normalize(1e-12).unwrap_or_else(Vector2::x);
        for &i in dragged {
            let p = drop + direction * (length * reach(i) / span.max(1e-9));
            laid[i] = Point3::new(p.x, p.y, top);
        }
    }
    laid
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
/// along the path, lower, release, retreat and go home. The approach and the line moves
/// solve IK with `line.ik`, the settings the reach is checked with ([`reachable_yaw`]).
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
    // The IK settings the reach was checked with, for the approach as for the line moves.
    let motion = MotionParams { ik: line.ik.clone(), ..MotionParams::default() };
    open_gripper(sim, arm)?;
    move_tool(sim, arm, approach, &motion)?;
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
    home(sim, arm, &motion)?;
    Ok(held)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::scene::rope::{layout, overhand_knot};
    use crate::sim::RopeSpec;

    fn straight() -> Vec<Point3<f64>> {
        (0..=40).map(|i| Point3::new(0.5 + 0.025 * f64::from(i), 0.0, 0.7)).collect()
    }

    #[test]
    fn a_rope_pulled_sideways_at_its_middle_is_dragged_whole_into_a_v() {
        let line = straight();
        let arc = arc_lengths(&line);
        let drop = Vector2::new(1.0, 0.1);
        let laid = laid_over(&line, &arc, 20, drop);
        assert!((xy(&laid[20]) - drop).norm() < 1e-12);
        // Each side lies straight from the carried point towards its old end, at its arc
        // length: the rope keeps its length, and both ends are pulled in.
        for w in laid.windows(2) {
            assert!(((w[1] - w[0]).norm() - 0.025).abs() < 1e-9, "a link of {}", (w[1] - w[0]).norm());
        }
        for end in [0, 40] {
            let towards = (xy(&line[end]) - drop).normalize();
            assert!((xy(&laid[end]) - (drop + towards * 0.5)).norm() < 1e-9, "end {end}: {:?}", laid[end]);
        }
        assert!(laid.iter().all(|p| p.z > 0.7 + 0.019));
    }

    #[test]
    fn a_rope_pulled_along_itself_stays_where_it_is_slack() {
        let line = straight();
        let arc = arc_lengths(&line);
        // Pulled 4 cm towards its last end: the rope ahead is slack and stays, the rope
        // behind follows by 4 cm.
        let laid = laid_over(&line, &arc, 20, Vector2::new(1.04, 0.0));
        for i in 21..=40 {
            assert!((laid[i] - line[i]).norm() < 1e-12, "point {i} moved");
        }
        for i in 0..20 {
            assert!((laid[i].x - (line[i].x + 0.04)).abs() < 1e-9, "point {i}: {}", laid[i].x);
        }
    }

    #[test]
    fn step_three_carries_lay_the_lobe_over_the_free_end_and_knot_the_rope() {
        let (spec, table) = (RopeSpec::default(), Table::default());
        let mut planned = 0;
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let line = layout(RopeStep::ReadyToPull, &spec, &table, &mut rng).unwrap();
            let carries = plan(RopeStep::ReadyToPull, &line);
            planned += usize::from(!carries.is_empty());
            let arc = arc_lengths(&line);
            let before = crossing_configuration(&line);
            for c in &carries {
                let [place] = c.path[..] else { panic!("seed {seed}: a path of {} points", c.path.len()) };
                // Grasped clear of every crossing, carried no farther than the grid reaches.
                let at = arc[c.grasp_index];
                assert!(
                    before
                        .crossings
                        .iter()
                        .all(|x| (x.over_s_m - at).abs() > COVER_CLEAR_M && (x.under_s_m - at).abs() > COVER_CLEAR_M)
                );
                let carried = (place - xy(&c.grasp)).norm();
                assert!(
                    carried > COVER_BEYOND_M && carried <= COVER_REACH_M + COVER_BEYOND_M,
                    "seed {seed}: {carried}"
                );
                // Laid as predicted, the rope is an overhand knot.
                let along = (place - xy(&c.grasp)).normalize();
                let laid = laid_over(&line, &arc, c.grasp_index, place - along * COVER_BEYOND_M);
                assert!(crossing_configuration(&laid).matches(&overhand()), "seed {seed}");
                assert_eq!(knot_determinant(&laid), 3, "seed {seed}");
            }
        }
        // The others have no carry whose new crossing lies clear of the end and of the
        // crossing next to it: 11 of these 20 have one.
        assert!(planned >= 10, "only {planned} of 20 ropes have a step-3 carry");
        // Nothing to do on a rope that is already knotted, or on the start of another step.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        assert!(plan(RopeStep::ReadyToPull, &overhand_knot(&spec, &table, &mut rng).unwrap()).is_empty());
        assert!(plan(RopeStep::ReadyToPull, &layout(RopeStep::Loop, &spec, &table, &mut rng).unwrap()).is_empty());
    }

    #[test]
    fn step_three_lifts_lower_than_the_other_steps() {
        assert!(CarryHeights::of(RopeStep::ReadyToPull).lift_m < CarryHeights::of(RopeStep::Loop).lift_m);
        assert_eq!(CarryHeights::of(RopeStep::NoCrossing), CarryHeights::default());
    }
}
