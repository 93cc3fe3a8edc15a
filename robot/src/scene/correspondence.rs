//! Ground-truth point correspondences between two ropes of one crossing configuration
//! (paper section VI-A(i)): each rope is cut at its ends and at every pass of a
//! crossing, and the two ropes' segments, taken in order, are resampled to the same
//! number of points, so that point i of one lies where point i of the other does.
//! One configuration means the same passes in the same order, and crossings of the
//! same handedness: a loop and its mirror image pass over and under alike, but no
//! warp that keeps the table's side up maps one onto the other.

use nalgebra::Point3;

use super::knot::{Pass, arc_lengths, canonical, crossing_configuration};

/// Corresponding points of two ropes: `source[i]` corresponds to `target[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Correspondence {
    /// Points along the source rope's centre line, from its first end.
    pub source: Vec<Point3<f64>>,
    /// The corresponding points along the target rope's centre line.
    pub target: Vec<Point3<f64>>,
    /// Whether the target is read from its last end.
    pub reversed: bool,
}

/// The correspondences of every reading of the target rope (from its first end, then
/// from its last) in which it has the crossing configuration of the source rope: none
/// when the ropes differ in configuration, two for ropes without crossings, which
/// either reading fits. Both ropes are centre lines, points in order along the rope.
/// Corresponding segments get points at most `spacing_m` apart along the longer of the
/// two; every cut is a point of both. A "rope" of fewer than two points has none.
#[must_use]
pub fn correspondences(source: &[Point3<f64>], target: &[Point3<f64>], spacing_m: f64) -> Vec<Correspondence> {
    if source.len() < 2 || target.len() < 2 {
        return Vec::new();
    }
    let of_source = reading(source);
    let backwards: Vec<Point3<f64>> = target.iter().rev().copied().collect();
    [(target, false), (backwards.as_slice(), true)]
        .into_iter()
        .filter_map(|(line, reversed)| {
            let of_target = reading(line);
            (of_target.passes == of_source.passes).then(|| {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for (s, t) in of_source.cuts.windows(2).zip(of_target.cuts.windows(2)) {
                    let longer = (s[1] - s[0]).max(t[1] - t[0]);
                    let n = ((longer / spacing_m).ceil() as usize).max(1);
                    for k in 0..n {
                        let u = k as f64 / n as f64;
                        a.push(at_arc(source, &of_source.arc, s[0] + u * (s[1] - s[0])));
                        b.push(at_arc(line, &of_target.arc, t[0] + u * (t[1] - t[0])));
                    }
                }
                a.push(source[source.len() - 1]);
                b.push(line[line.len() - 1]);
                Correspondence { source: a, target: b, reversed }
            })
        })
        .collect()
}

/// A rope read from its first end.
struct Reading {
    /// Its passes in order, each as (over, crossing renumbered in the order first met,
    /// whether the strand below runs to the left of the one on top). Handedness does not
    /// change with the reading: both strands turn round.
    passes: Vec<(bool, usize, bool)>,
    /// The arc lengths where it is cut: its two ends and every pass.
    cuts: Vec<f64>,
    /// The arc length at each of its points.
    arc: Vec<f64>,
}

/// `line` read from its first end.
fn reading(line: &[Point3<f64>]) -> Reading {
    let configuration = crossing_configuration(line);
    let arc = arc_lengths(line);
    let left: Vec<bool> = configuration
        .crossings
        .iter()
        .map(|c| {
            let (over, under) = (direction(line, &arc, c.over_s_m), direction(line, &arc, c.under_s_m));
            over.x * under.y - over.y * under.x > 0.0
        })
        .collect();
    let passes = canonical(&configuration.passes)
        .into_iter()
        .zip(&configuration.passes)
        .map(|((over, k), &Pass::Over(id) | &Pass::Under(id))| (over, k, left[id]))
        .collect();
    let mut cuts: Vec<f64> = configuration.crossings.iter().flat_map(|c| [c.over_s_m, c.under_s_m]).collect();
    cuts.sort_by(f64::total_cmp);
    cuts.insert(0, 0.0);
    cuts.push(arc.last().copied().unwrap_or(0.0));
    Reading { passes, cuts, arc }
}

/// The direction of the segment of `line` that holds the point `s` metres along it;
/// `arc` holds the arc length at each of its points.
fn direction(line: &[Point3<f64>], arc: &[f64], s: f64) -> nalgebra::Vector3<f64> {
    let i = arc.partition_point(|&a| a <= s).clamp(1, line.len() - 1);
    line[i] - line[i - 1]
}

/// The point `s` metres along `line` from its first point; `arc` holds the arc length
/// at each of its points.
fn at_arc(line: &[Point3<f64>], arc: &[f64], s: f64) -> Point3<f64> {
    let i = arc.partition_point(|&a| a <= s).clamp(1, line.len() - 1);
    let length = arc[i] - arc[i - 1];
    let t = if length > 0.0 { ((s - arc[i - 1]) / length).clamp(0.0, 1.0) } else { 0.0 };
    line[i - 1] + (line[i] - line[i - 1]) * t
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Vector3};

    use super::*;

    /// The curve (t² - 1, t³ - t), which crosses itself at t = ±1, scaled by `scale`,
    /// for t from `from` to `to`; the strand at t = 1 passes over.
    fn loop_rope(from: f64, to: f64, scale: f64) -> Vec<Point3<f64>> {
        (0..=400)
            .map(|i| from + (to - from) * f64::from(i) / 400.0)
            .map(|t| {
                let lift = 0.14 * (-(t - 1.0) * (t - 1.0) / 0.05).exp();
                Point3::new(t * t - 1.0, t * t * t - t, 0.07 + lift) * scale
            })
            .collect()
    }

    #[test]
    fn ropes_without_crossings_correspond_end_to_end_either_way_round() {
        let source: Vec<Point3<f64>> = (0..=10).map(|i| Point3::new(0.1 * f64::from(i), 0.0, 0.7)).collect();
        let target: Vec<Point3<f64>> = (0..=20).map(|i| Point3::new(0.5, 0.04 * f64::from(i), 0.7)).collect();
        let found = correspondences(&source, &target, 0.01);
        assert_eq!(found.iter().map(|c| c.reversed).collect::<Vec<_>>(), [false, true]);
        for c in &found {
            // Every 1 cm or closer along the longer rope, the 1 m source: 100 intervals.
            assert_eq!((c.source.len(), c.target.len()), (101, 101));
            let (first, last) = if c.reversed { (target[20], target[0]) } else { (target[0], target[20]) };
            assert!((c.source[0] - source[0]).norm() < 1e-12 && (c.source[100] - source[10]).norm() < 1e-12);
            assert!((c.target[0] - first).norm() < 1e-12 && (c.target[100] - last).norm() < 1e-12);
            // Point i lies the same fraction along both ropes.
            assert!((c.source[50].x - 0.5).abs() < 1e-9);
            let middle = if c.reversed { 0.8 - c.target[50].y } else { c.target[50].y };
            assert!((middle - 0.4).abs() < 1e-9, "{middle}");
        }
    }

    #[test]
    fn loops_correspond_crossing_to_crossing_read_the_one_way_that_fits() {
        let source = loop_rope(-1.6, 1.5, 0.1);
        // Another loop: longer tails, turned and moved across the table.
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), 2.0);
        let target: Vec<Point3<f64>> =
            loop_rope(-1.4, 1.8, 0.12).iter().map(|p| turn * p + Vector3::new(0.6, 0.1, 0.0)).collect();
        let found = correspondences(&source, &target, 0.005);
        assert_eq!(found.len(), 1, "a loop read from its other end passes under first");
        let c = &found[0];
        assert!(!c.reversed);
        assert_eq!(c.source.len(), c.target.len());
        // The two passes of the crossing are points of both: where t = -1 and t = 1
        // meet, over the same spot of the table.
        let (crossing_s, crossing_t) = (Point3::origin(), Point3::new(0.6, 0.1, 0.0));
        let near = |points: &[Point3<f64>], p: &Point3<f64>| {
            points
                .iter()
                .enumerate()
                .filter(|(_, q)| (q.xy() - p.xy()).norm() < 5e-4)
                .map(|(i, _)| i)
                .collect::<Vec<_>>()
        };
        let (at_s, at_t) = (near(&c.source, &crossing_s), near(&c.target, &crossing_t));
        assert_eq!(at_s.len(), 2, "{at_s:?}");
        assert_eq!(at_s, at_t);
        // The passes keep their strands: the upper one of the source is the upper one of
        // the target.
        let upper = |points: &[Point3<f64>], i: &[usize]| usize::from(points[i[1]].z > points[i[0]].z);
        assert_eq!(upper(&c.source, &at_s), upper(&c.target, &at_t));
        // Its mirror image passes over and under alike, with crossings of the other hand.
        let mirrored: Vec<Point3<f64>> = target.iter().map(|p| Point3::new(p.x, -p.y, p.z)).collect();
        assert!(correspondences(&source, &mirrored, 0.005).is_empty());
        assert_eq!(correspondences(&mirrored, &mirrored, 0.005).len(), 1);
        assert!(correspondences(&source, &target[..1], 0.005).is_empty());
        // A straight rope has another configuration.
        let straight: Vec<Point3<f64>> = (0..=10).map(|i| Point3::new(0.1 * f64::from(i), 0.0, 0.7)).collect();
        assert!(correspondences(&straight, &target, 0.01).is_empty());
        assert!(correspondences(&source, &straight, 0.01).is_empty());
    }
}
