//! Crossings of a rope seen from above, its crossing configuration, and the knot
//! determinant that tells an overhand knot from an unknotted rope.
//!
//! The rope is projected onto the table plane and closed by an arc that passes above
//! everything (so every crossing of the closing arc is an over-crossing, which cannot
//! knot what was unknotted). The knot determinant is |det| of any (n-1)×(n-1) minor of
//! the Fox colouring matrix of the resulting diagram: 1 for the unknot, 3 for the
//! trefoil (an overhand knot), 5 for a figure-eight; it does not change under
//! Reidemeister moves, so kinks and loops do not fool it.

use nalgebra::{DMatrix, Point3};
use serde::Serialize;

/// One crossing of the rope with itself, seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    /// Arc length of the strand on top, metres from the rope's first end.
    pub over_s_m: f64,
    /// Arc length of the strand below.
    pub under_s_m: f64,
    /// Where the strands cross (x, y on the table, z of the upper strand).
    pub position: [f64; 3],
}

/// What the rope passes at one crossing, in order along the rope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Pass {
    /// The rope passes over crossing `id`.
    Over(usize),
    /// The rope passes under crossing `id`.
    Under(usize),
}

/// The crossings of a rope, numbered in the order the rope first meets them, and the
/// sequence of passes along the rope: the rope's crossing configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossingConfiguration {
    /// Crossings by id.
    pub crossings: Vec<Crossing>,
    /// Passes from the rope's first end to its last (two per crossing).
    pub passes: Vec<Pass>,
}

impl CrossingConfiguration {
    /// The passes as a string of `O` and `U`, e.g. `OUUO`.
    #[must_use]
    pub fn pattern(&self) -> String {
        self.passes.iter().map(|p| if matches!(p, Pass::Over(_)) { 'O' } else { 'U' }).collect()
    }

    /// Whether this is the configuration `pattern` read from either end, with crossings
    /// visited in the same order (ids compared up to renumbering).
    #[must_use]
    pub fn matches(&self, pattern: &CrossingConfiguration) -> bool {
        let mut back = self.passes.clone();
        back.reverse();
        let theirs = canonical(&pattern.passes);
        canonical(&self.passes) == theirs || canonical(&back) == theirs
    }
}

/// `passes` as (over, crossing) with the crossings renumbered in the order they are
/// first met: equal for two readings of one configuration whatever their numbering.
pub(super) fn canonical(passes: &[Pass]) -> Vec<(bool, usize)> {
    let mut seen = Vec::new();
    passes
        .iter()
        .map(|p| {
            let (over, id) = match *p {
                Pass::Over(i) => (true, i),
                Pass::Under(i) => (false, i),
            };
            let k = seen.iter().position(|&s| s == id).unwrap_or_else(|| {
                seen.push(id);
                seen.len() - 1
            });
            (over, k)
        })
        .collect()
}

/// The crossings of the polyline `points` (in order along the rope) projected onto the
/// xy plane, with over/under decided by z; segments that touch end to end do not count.
#[must_use]
pub fn crossing_configuration(points: &[Point3<f64>]) -> CrossingConfiguration {
    let arc = arc_lengths(points);
    let mut found = Vec::new();
    let segments = points.len().saturating_sub(1);
    for a in 0..segments {
        for b in a + 2..segments {
            if let Some((t, u)) = intersect(points[a], points[a + 1], points[b], points[b + 1]) {
                let za = points[a].z + t * (points[a + 1].z - points[a].z);
                let zb = points[b].z + u * (points[b + 1].z - points[b].z);
                let sa = arc[a] + t * (arc[a + 1] - arc[a]);
                let sb = arc[b] + u * (arc[b + 1] - arc[b]);
                let xy = points[a].coords + t * (points[a + 1].coords - points[a].coords);
                let (over_s_m, under_s_m) = if za >= zb { (sa, sb) } else { (sb, sa) };
                found.push(Crossing { over_s_m, under_s_m, position: [xy.x, xy.y, za.max(zb)] });
            }
        }
    }
    found.sort_by(|p, q| p.over_s_m.min(p.under_s_m).total_cmp(&q.over_s_m.min(q.under_s_m)));
    let mut passes: Vec<(f64, Pass)> = found
        .iter()
        .enumerate()
        .flat_map(|(i, c)| [(c.over_s_m, Pass::Over(i)), (c.under_s_m, Pass::Under(i))])
        .collect();
    passes.sort_by(|p, q| p.0.total_cmp(&q.0));
    CrossingConfiguration { crossings: found, passes: passes.into_iter().map(|(_, p)| p).collect() }
}

/// The knot determinant of an overhand knot (a trefoil); an unknotted rope's is 1.
pub const OVERHAND_DETERMINANT: u64 = 3;

/// The knot determinant of the rope closed above everything: 1 unknotted,
/// [`OVERHAND_DETERMINANT`] overhand.
#[must_use]
pub fn knot_determinant(points: &[Point3<f64>]) -> u64 {
    if points.len() < 2 {
        return 1;
    }
    let top = points.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + 1.0;
    // The closing arc: up from the last end, across above everything, down to the first.
    let (first, last) = (points[0], points[points.len() - 1]);
    let mut closed = points.to_vec();
    closed.push(Point3::new(last.x, last.y, top));
    closed.push(Point3::new(first.x, first.y, top));
    closed.push(first);
    let config = crossing_configuration(&closed);
    let n = config.crossings.len();
    if n < 2 {
        return 1;
    }
    // Arcs run from one under-pass to the next around the closed curve; arc k ends at
    // the k-th under-pass in order along the curve.
    let mut unders: Vec<(f64, usize)> = config.crossings.iter().enumerate().map(|(i, c)| (c.under_s_m, i)).collect();
    unders.sort_by(|p, q| p.0.total_cmp(&q.0));
    let arc_of = |s: f64| unders.iter().position(|&(u, _)| s < u).unwrap_or(0);
    let mut fox = DMatrix::<f64>::zeros(n, n);
    for (k, &(_, crossing)) in unders.iter().enumerate() {
        let incoming = k;
        let outgoing = (k + 1) % n;
        let over = arc_of(config.crossings[crossing].over_s_m);
        fox[(k, over)] += 2.0;
        fox[(k, incoming)] -= 1.0;
        fox[(k, outgoing)] -= 1.0;
    }
    let minor = fox.view((0, 0), (n - 1, n - 1)).into_owned();
    minor.determinant().abs().round() as u64
}

/// What [`knot_determinant`] says a rope is.
#[must_use]
pub fn knot_name(determinant: u64) -> &'static str {
    match determinant {
        1 => "unknot",
        OVERHAND_DETERMINANT => "overhand",
        5 => "figure-eight",
        _ => "other knot",
    }
}

/// Cumulative arc length at each point.
#[must_use]
pub fn arc_lengths(points: &[Point3<f64>]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut total = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            total += (p - points[i - 1]).norm();
        }
        s.push(total);
    }
    s
}

/// Parameters (t, u) in [0, 1) where segments p0p1 and q0q1 cross in the xy plane.
fn intersect(p0: Point3<f64>, p1: Point3<f64>, q0: Point3<f64>, q1: Point3<f64>) -> Option<(f64, f64)> {
    let (r, s) = (p1 - p0, q1 - q0);
    let denominator = r.x * s.y - r.y * s.x;
    if denominator.abs() < 1e-15 {
        return None;
    }
    let d = q0 - p0;
    let t = (d.x * s.y - d.y * s.x) / denominator;
    let u = (d.x * r.y - d.y * r.x) / denominator;
    ((0.0..1.0).contains(&t) && (0.0..1.0).contains(&u)).then_some((t, u))
}
