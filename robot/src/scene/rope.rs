//! Rope scenes: the starting states of the three steps of tying an overhand knot, laid
//! out at random, dropped and settled in simulation, with their ground truth.
//!
//! The knotted shapes come from the standard trefoil `(sin t + 2 sin 2t, cos t − 2 cos 2t)`
//! with heights `−sin 3t`, cut open and extended by straight tails: taken over
//! `t ∈ [π, π + 2π)` it is an overhand knot (passes `OUOUOU`); with the last end pulled
//! back past one crossing it is the state before the final pull (`OUUO`); pulled back
//! past two more, a single loop (`OU`). Step 1 starts from a rope with no crossing.

use nalgebra::{Point3, Rotation2, Vector2};
use rand::Rng;
use serde::Serialize;

use super::knot::{
    CrossingConfiguration, OVERHAND_DETERMINANT, Pass, arc_lengths, crossing_configuration, knot_determinant, knot_name,
};
use crate::error::RobotError;
use crate::sim::{RopeSpec, Table};

/// The start of one step of tying an overhand knot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum RopeStep {
    /// Step 1 starts from a rope with no crossing.
    NoCrossing,
    /// Step 2 starts from one loop.
    Loop,
    /// Step 3 starts from two crossings, one pull away from an overhand knot.
    ReadyToPull,
}

impl RopeStep {
    /// The three steps in order.
    pub const ALL: [RopeStep; 3] = [RopeStep::NoCrossing, RopeStep::Loop, RopeStep::ReadyToPull];

    /// The following step, the last followed by the first (for cycling through them).
    #[must_use]
    pub fn next(self) -> Self {
        Self::ALL[(self as usize + 1) % Self::ALL.len()]
    }

    /// The step's number, 1 to 3.
    #[must_use]
    pub fn number(self) -> u32 {
        self as u32 + 1
    }

    /// The step with this number.
    ///
    /// # Errors
    /// [`RobotError::Scene`] for a number other than 1, 2 or 3.
    pub fn from_number(n: u32) -> Result<Self, RobotError> {
        Self::ALL.get((n as usize).wrapping_sub(1)).copied().ok_or_else(|| {
            RobotError::Scene(format!("rope step {n}: 1 (no crossing), 2 (one loop) or 3 (ready to pull) expected"))
        })
    }

    /// The step numbered by `text` (`1`, `2` or `3`).
    ///
    /// # Errors
    /// [`RobotError::Scene`] for anything else.
    pub fn parse(text: &str) -> Result<Self, RobotError> {
        text.trim().parse::<u32>().ok().and_then(|n| Self::from_number(n).ok()).ok_or_else(|| {
            RobotError::Scene(format!(
                "rope step `{text}`: 1 (no crossing), 2 (one loop) or 3 (ready to pull) expected"
            ))
        })
    }

    /// The crossing configuration the step starts from.
    #[must_use]
    pub fn configuration(self) -> CrossingConfiguration {
        let passes = match self {
            RopeStep::NoCrossing => vec![],
            RopeStep::Loop => vec![Pass::Over(0), Pass::Under(0)],
            RopeStep::ReadyToPull => vec![Pass::Over(0), Pass::Under(1), Pass::Under(0), Pass::Over(1)],
        };
        CrossingConfiguration { crossings: Vec::new(), passes }
    }

    /// The trefoil parameter range of the knotted part, or `None` for a plain curve.
    fn trefoil_range(self, rng: &mut impl Rng) -> Option<(f64, f64)> {
        // Crossings of the open trefoil from t = π: 3.91, 4.46, 6.01, 6.55, 8.10, 8.64.
        let start = std::f64::consts::PI + rng.random_range(-0.15..0.15);
        match self {
            RopeStep::NoCrossing => None,
            RopeStep::Loop => Some((start, rng.random_range(7.0..7.8))),
            // The free end 0.28-0.4 past the crossing at 8.10: a tail of 4-7 cm beyond it
            // inside the last lobe, room for the lobe's strand to be laid across, and the end
            // at least 2 cm from the strand it is to pass under. The scripted carry on seeds
            // 1-50 was planned on 26 and right on 15; with the end at 8.3-8.45 (tails of
            // 3-6 cm) on 17 and 8, at 8.42-8.54 on 24 and 9.
            RopeStep::ReadyToPull => Some((start, rng.random_range(8.38..8.5))),
        }
    }
}

/// The crossing configuration of an overhand knot laid flat: `OUOUOU`.
#[must_use]
pub fn overhand() -> CrossingConfiguration {
    CrossingConfiguration {
        crossings: Vec::new(),
        passes: vec![Pass::Over(0), Pass::Under(1), Pass::Over(2), Pass::Under(0), Pass::Over(1), Pass::Under(2)],
    }
}

/// How a step ended: the rope's configuration and knot, and whether they are what the
/// step should produce.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Outcome {
    /// The step performed.
    pub step: u32,
    /// Passes from the rope's first end, e.g. `OUUO`.
    pub pattern: String,
    /// The pattern the step should produce.
    pub goal: String,
    /// Knot determinant (1 unknotted, 3 overhand).
    pub knot_determinant: u64,
    /// Whether the rope is in the goal configuration (and knotted as it should be).
    pub success: bool,
}

impl RopeStep {
    /// The crossing configuration the step should produce: the start of the next step,
    /// or an overhand knot after step 3.
    #[must_use]
    pub fn goal(self) -> CrossingConfiguration {
        match self {
            RopeStep::NoCrossing => RopeStep::Loop.configuration(),
            RopeStep::Loop => RopeStep::ReadyToPull.configuration(),
            RopeStep::ReadyToPull => overhand(),
        }
    }

    /// Judges the rope `centre_line` after this step.
    #[must_use]
    pub fn outcome(self, centre_line: &[Point3<f64>]) -> Outcome {
        let configuration = crossing_configuration(centre_line);
        let knot_determinant = knot_determinant(centre_line);
        let expected_determinant = if self == RopeStep::ReadyToPull { OVERHAND_DETERMINANT } else { 1 };
        let success = configuration.matches(&self.goal()) && knot_determinant == expected_determinant;
        Outcome {
            step: self.number(),
            pattern: configuration.pattern(),
            goal: self.goal().pattern(),
            knot_determinant,
            success,
        }
    }
}

/// The rope's shape when it forms an overhand knot (for tests and for checking the
/// outcome of step 3).
#[must_use]
pub fn overhand_knot(spec: &RopeSpec, table: &Table, rng: &mut impl Rng) -> Option<Vec<Point3<f64>>> {
    let start = std::f64::consts::PI + rng.random_range(-0.15..0.15);
    let range = (start, rng.random_range(9.0..9.6));
    (0..200).find_map(|_| knotted_layout(spec, table, range, false, &overhand(), rng))
}

/// Where ropes are laid out (x, y in metres). With the torso at 0.2 m the arms reach a
/// gripper pointing down 10 cm above the table up to x ≈ 0.72 m; ropes by the far edge
/// can need grasps beyond that, which transfer then refuses.
pub const WORKSPACE_M: [[f64; 2]; 2] = [[0.42, 0.82], [-0.45, 0.45]];

/// A rope centre line (links + 1 points, resting on the table) in the configuration
/// `step` starts from, drawn at random; `None` if no draw fitted the workspace.
#[must_use]
pub fn layout(step: RopeStep, spec: &RopeSpec, table: &Table, rng: &mut impl Rng) -> Option<Vec<Point3<f64>>> {
    (0..200).find_map(|_| match step.trefoil_range(rng) {
        None => plain_layout(spec, table, rng),
        Some(range) => knotted_layout(spec, table, range, step == RopeStep::ReadyToPull, &step.configuration(), rng),
    })
}

/// A smooth curve without crossings: the heading wanders by a few random sinusoids.
fn plain_layout(spec: &RopeSpec, table: &Table, rng: &mut impl Rng) -> Option<Vec<Point3<f64>>> {
    let n = 400;
    let length = spec.length_m();
    let base = std::f64::consts::FRAC_PI_2 + rng.random_range(-0.5..0.5);
    let waves: Vec<(f64, f64)> = (1..=3)
        .map(|k| (rng.random_range(-1.2..1.2) / f64::from(k), rng.random_range(0.0..std::f64::consts::TAU)))
        .collect();
    let mut p = Vector2::zeros();
    let mut dense = vec![p];
    for i in 0..n {
        let s = (f64::from(i) + 0.5) / f64::from(n);
        let heading = base
            + waves
                .iter()
                .enumerate()
                .map(|(k, (a, phi))| a * (std::f64::consts::TAU * (k + 1) as f64 * s + phi).sin())
                .sum::<f64>();
        p += Vector2::new(heading.cos(), heading.sin()) * (length / f64::from(n));
        dense.push(p);
    }
    let flat: Vec<(Vector2<f64>, f64)> = dense.into_iter().map(|p| (p, 0.0)).collect();
    place(spec, table, &flat, rng)
}

/// The trefoil over `range`, scaled, with straight tails out of both ends.
/// Tails leave the ends turned by a random angle, and a draw whose tails cross the knot
/// is refused: the laid-out rope has exactly the configuration `expected`.
fn knotted_layout(
    spec: &RopeSpec,
    table: &Table,
    range: (f64, f64),
    ends_inside: bool,
    expected: &CrossingConfiguration,
    rng: &mut impl Rng,
) -> Option<Vec<Point3<f64>>> {
    let scale = rng.random_range(0.03..0.036);
    let trefoil = |t: f64| -> (Vector2<f64>, f64) {
        (Vector2::new(t.sin() + 2.0 * (2.0 * t).sin(), t.cos() - 2.0 * (2.0 * t).cos()) * scale, -(3.0 * t).sin())
    };
    let n = 1200;
    let knot: Vec<(Vector2<f64>, f64)> =
        (0..=n).map(|i| trefoil(range.0 + (range.1 - range.0) * f64::from(i) / f64::from(n))).collect();
    let knot_length: f64 = knot.windows(2).map(|w| (w[1].0 - w[0].0).norm()).sum();
    let tails = spec.length_m() - knot_length;
    if tails < 0.05 {
        return None;
    }
    // Before the final pull the free end lies inside the knot's last lobe, where any tail
    // would cross a strand: all the spare length goes to the other end then.
    let first_tail = if ends_inside {
        tails - rng.random_range(0.0..0.01_f64.min(tails))
    } else {
        tails * rng.random_range(0.3..0.7)
    };
    let tail = |from: Vector2<f64>, towards: Vector2<f64>, length: f64, bend: f64| -> Vec<(Vector2<f64>, f64)> {
        let direction = Rotation2::new(bend) * (from - towards).normalize();
        (1..=100).map(|i| (from + direction * (length * f64::from(i) / 100.0), 0.0)).collect()
    };
    let bends = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
    let mut dense: Vec<(Vector2<f64>, f64)> =
        tail(knot[0].0, knot[1].0, first_tail, bends[0]).into_iter().rev().collect();
    dense.extend_from_slice(&knot);
    dense.extend(tail(knot[n as usize].0, knot[n as usize - 1].0, tails - first_tail, bends[1]));
    place(spec, table, &dense, rng).filter(|line| crossing_configuration(line).matches(expected))
}

/// Turns and moves a dense planar curve (with heights that only say which strand is on
/// top) into the workspace, resamples it at the rope's joints, and lifts every over-strand
/// clear of the strand beneath; `None` when it does not fit.
fn place(
    spec: &RopeSpec,
    table: &Table,
    dense: &[(Vector2<f64>, f64)],
    rng: &mut impl Rng,
) -> Option<Vec<Point3<f64>>> {
    let turn = Rotation2::new(rng.random_range(0.0..std::f64::consts::TAU));
    let turned: Vec<(Vector2<f64>, f64)> = dense.iter().map(|(p, z)| (turn * p, *z)).collect();
    let (lo, hi) =
        turned.iter().fold((Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY)), |(lo, hi), (p, _)| {
            (lo.inf(p), hi.sup(p))
        });
    let [[x0, x1], [y0, y1]] = WORKSPACE_M;
    let room = Vector2::new(x1 - x0, y1 - y0) - (hi - lo);
    if room.x < 0.0 || room.y < 0.0 {
        return None;
    }
    let shift = Vector2::new(x0 + rng.random_range(0.0..=room.x), y0 + rng.random_range(0.0..=room.y)) - lo;
    // Template heights only order the strands: shrink them so that they do not lengthen
    // the chords the resampling measures.
    let curve: Vec<Point3<f64>> =
        turned.iter().map(|(p, z)| Point3::new(p.x + shift.x, p.y + shift.y, z * 1e-6)).collect();
    let joints = resample(&curve, spec.links, spec.link_length_m);
    // Which strand is over comes from the template heights; then the rope is laid flat
    // and each over-strand raised in a smooth bump.
    let crossings = crossing_configuration(&joints).crossings;
    let rest_z = table.top_z_m + spec.radius_m + 0.001;
    let s = arc_lengths(&joints);
    let half_width = 0.06;
    let lift = 2.6 * spec.radius_m;
    let laid: Vec<Point3<f64>> = joints
        .iter()
        .zip(&s)
        .map(|(p, &si)| {
            let bump = crossings
                .iter()
                .map(|c| {
                    let d = (si - c.over_s_m).abs() / half_width;
                    if d < 1.0 { lift * (0.5 + 0.5 * (std::f64::consts::PI * d).cos()) } else { 0.0 }
                })
                .fold(0.0, f64::max);
            Point3::new(p.x, p.y, rest_z + bump)
        })
        .collect();
    Some(laid)
}

/// `links + 1` points along `curve` with consecutive points `link_m` apart (chords), the
/// first at the curve's start.
fn resample(curve: &[Point3<f64>], links: usize, link_m: f64) -> Vec<Point3<f64>> {
    let mut out = vec![curve[0]];
    let mut i = 0;
    while out.len() <= links {
        let from = out[out.len() - 1];
        // Walk along the curve to the first point a chord of link_m away.
        while i + 1 < curve.len() && (curve[i + 1] - from).norm() < link_m {
            i += 1;
        }
        if i + 1 >= curve.len() {
            let last = curve[curve.len() - 1];
            let direction = (last - from).try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::x);
            out.push(from + direction * link_m);
            continue;
        }
        // Solve |a + t (b - a) - from| = link_m on the segment that crosses the sphere.
        let (a, b) = (curve[i], curve[i + 1]);
        let (d, f) = (b - a, a - from);
        let (qa, qb, qc) = (d.norm_squared(), 2.0 * f.dot(&d), f.norm_squared() - link_m * link_m);
        let t = ((-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa)).clamp(0.0, 1.0);
        out.push(a + d * t);
    }
    out
}

/// What is known about a rope scene: the rope's centre line and what it forms.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RopeTruth {
    /// The step whose starting state this is.
    pub step: u32,
    /// Centre line, links + 1 points from one end to the other (world frame, metres).
    pub centre_line: Vec<[f64; 3]>,
    /// Arc length at each centre-line point, metres.
    pub arc_length_m: Vec<f64>,
    /// The two ends.
    pub endpoints: [[f64; 3]; 2],
    /// Crossings seen from above, with over and under strands.
    pub configuration: CrossingConfiguration,
    /// The passes as `O`/`U` from the first end, e.g. `OUUO`.
    pub pattern: String,
    /// Knot determinant of the rope closed above the table: 1 unknotted, 3 overhand.
    pub knot_determinant: u64,
    /// `unknot`, `overhand`, ...
    pub knot: String,
}

impl RopeTruth {
    /// The ground truth of a rope with this centre line.
    #[must_use]
    pub fn of(step: RopeStep, centre_line: &[Point3<f64>]) -> Self {
        let configuration = crossing_configuration(centre_line);
        let determinant = knot_determinant(centre_line);
        let first = centre_line.first().map_or([0.0; 3], |p| [p.x, p.y, p.z]);
        let last = centre_line.last().map_or([0.0; 3], |p| [p.x, p.y, p.z]);
        Self {
            step: step.number(),
            centre_line: centre_line.iter().map(|p| [p.x, p.y, p.z]).collect(),
            arc_length_m: arc_lengths(centre_line),
            endpoints: [first, last],
            pattern: configuration.pattern(),
            configuration,
            knot_determinant: determinant,
            knot: knot_name(determinant).to_owned(),
        }
    }

    /// Whether the rope is in the configuration its step starts from.
    #[must_use]
    pub fn is_as_asked(&self, step: RopeStep) -> bool {
        self.configuration.matches(&step.configuration())
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn layouts_have_the_configuration_of_their_step_and_the_rope_length() {
        let (spec, table) = (RopeSpec::default(), Table::default());
        for step in RopeStep::ALL {
            for seed in 0..20 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let line = layout(step, &spec, &table, &mut rng).unwrap();
                assert_eq!(line.len(), spec.links + 1);
                for w in line.windows(2) {
                    let chord = (w[1] - w[0]).norm();
                    assert!((chord - spec.link_length_m).abs() < 0.003, "{step:?} seed {seed}: link of {chord}");
                }
                let truth = RopeTruth::of(step, &line);
                assert!(truth.is_as_asked(step), "{step:?} seed {seed}: {}", truth.pattern);
                assert_eq!(truth.knot_determinant, 1, "{step:?} seed {seed}");
                let [[x0, x1], [y0, y1]] = WORKSPACE_M;
                assert!(
                    line.iter()
                        .all(|p| (x0 - 0.03..=x1 + 0.03).contains(&p.x) && (y0 - 0.03..=y1 + 0.03).contains(&p.y))
                );
            }
        }
    }

    #[test]
    fn knot_check_tells_an_overhand_knot_from_unknotted_ropes_even_with_noise() {
        let (spec, table) = (RopeSpec::default(), Table::default());
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let knot = overhand_knot(&spec, &table, &mut rng).unwrap();
            let noisy = |line: &[Point3<f64>], rng: &mut ChaCha8Rng| -> Vec<Point3<f64>> {
                line.iter().map(|p| p + nalgebra::Vector3::from_fn(|_, _| rng.random_range(-0.001..0.001))).collect()
            };
            assert_eq!(knot_determinant(&knot), 3, "seed {seed}: {}", crossing_configuration(&knot).pattern());
            assert_eq!(knot_determinant(&noisy(&knot, &mut rng)), 3, "seed {seed} with noise");
            for step in RopeStep::ALL {
                let line = layout(step, &spec, &table, &mut rng).unwrap();
                assert_eq!(knot_determinant(&noisy(&line, &mut rng)), 1, "{step:?} seed {seed}");
            }
        }
        // A straight rope and an S-curve.
        let straight: Vec<Point3<f64>> =
            (0..=40).map(|i| Point3::new(0.5, -0.5 + 0.025 * f64::from(i), 0.71)).collect();
        assert_eq!(knot_determinant(&straight), 1);
        let s_curve: Vec<Point3<f64>> = (0..=40)
            .map(|i| f64::from(i) / 40.0)
            .map(|t| Point3::new(0.6 + 0.1 * (t * 6.0).sin(), -0.4 + 0.8 * t, 0.71))
            .collect();
        assert_eq!(knot_determinant(&s_curve), 1);
        assert!(crossing_configuration(&s_curve).crossings.is_empty());
    }

    #[test]
    fn steps_parse_from_their_numbers_only() {
        assert_eq!(RopeStep::from_number(2).unwrap(), RopeStep::Loop);
        for bad in [0, 4, 99] {
            assert!(RopeStep::from_number(bad).unwrap_err().to_string().contains(&bad.to_string()));
        }
    }
}
