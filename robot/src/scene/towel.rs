//! Towel scenes: flat, folded and crumpled, made by moving the cloth in simulation, with
//! every node's grid coordinates as ground truth.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::Serialize;

use crate::error::RobotError;
use crate::sim::{Simulator, Table, TowelSpec};

/// The state a towel scene starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TowelState {
    /// Spread flat.
    Flat,
    /// Folded: one edge lifted and laid down two thirds to three quarters of the way
    /// across.
    Folded,
    /// Lifted by one point, swung and dropped.
    Crumpled,
}

impl TowelState {
    /// The three states in order (steps 1, 2, 3).
    pub const ALL: [TowelState; 3] = [TowelState::Flat, TowelState::Folded, TowelState::Crumpled];

    /// The state named `name` (`flat`, `folded`, `crumpled`) or numbered 1 to 3.
    ///
    /// # Errors
    /// [`RobotError::Scene`] for anything else.
    pub fn parse(name: &str) -> Result<Self, RobotError> {
        match name {
            "flat" | "1" => Ok(TowelState::Flat),
            "folded" | "2" => Ok(TowelState::Folded),
            "crumpled" | "3" => Ok(TowelState::Crumpled),
            other => {
                Err(RobotError::Scene(format!("towel step `{other}`: flat (1), folded (2) or crumpled (3) expected")))
            }
        }
    }

    /// Its name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            TowelState::Flat => "flat",
            TowelState::Folded => "folded",
            TowelState::Crumpled => "crumpled",
        }
    }
}

/// What is known about a towel scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TowelTruth {
    /// The state.
    pub state: TowelState,
    /// Nodes per side; node `k` has grid coordinates `(k / n, k % n)`.
    pub nodes_per_side: usize,
    /// Side length of the flat towel, metres.
    pub size_m: f64,
    /// Node positions, world frame, row-major by grid coordinates.
    pub nodes: Vec<[f64; 3]>,
    /// The four corner nodes' indices: (0,0), (0,n-1), (n-1,n-1), (n-1,0).
    pub corners: [usize; 4],
    /// The four edge midpoints' node indices (odd `n` has a node there).
    pub edge_midpoints: [usize; 4],
}

impl TowelTruth {
    fn of(state: TowelState, spec: &TowelSpec, nodes: &[Point3<f64>]) -> Self {
        let n = spec.nodes_per_side;
        let (last, mid) = (n - 1, n / 2);
        let at = |i: usize, j: usize| i * n + j;
        Self {
            state,
            nodes_per_side: n,
            size_m: spec.size_m,
            nodes: nodes.iter().map(|p| [p.x, p.y, p.z]).collect(),
            corners: [at(0, 0), at(0, last), at(last, last), at(last, 0)],
            edge_midpoints: [at(0, mid), at(mid, last), at(last, mid), at(mid, 0)],
        }
    }

    /// Grid coordinates (row, column) of node `k`.
    #[must_use]
    pub fn grid(&self, k: usize) -> (usize, usize) {
        (k / self.nodes_per_side, k % self.nodes_per_side)
    }

    /// The eight symmetries of the square grid (the quarter turns, each with and without
    /// a mirror), the identity first: `s[k]` is the node that node `k` becomes. The
    /// towel's four sides and two faces look alike, so each names the same cloth, and a
    /// node of one towel corresponds to a node of another under any of them.
    #[must_use]
    pub fn symmetries(&self) -> Vec<Vec<usize>> {
        let n = self.nodes_per_side;
        let last = n.saturating_sub(1);
        let turn = |(i, j): (usize, usize)| (j, last - i);
        [false, true]
            .into_iter()
            .flat_map(|mirror| {
                (0..4).map(move |turns| {
                    (0..n * n)
                        .map(|k| {
                            let (i, j) = (k / n, k % n);
                            let (i, j) = (0..turns).fold(if mirror { (j, i) } else { (i, j) }, |g, _| turn(g));
                            i * n + j
                        })
                        .collect()
                })
            })
            .collect()
    }
}

/// Lays a towel on the table at a random place and turn, then brings it into `state`.
///
/// # Errors
/// A simulator error, or [`RobotError::Scene`] when the settled towel left the table.
pub fn make_towel(
    sim: &mut impl Simulator,
    state: TowelState,
    spec: &TowelSpec,
    table: &Table,
    rng: &mut impl Rng,
) -> Result<TowelTruth, RobotError> {
    let half = spec.size_m / 2.0;
    let centre = Vector3::new(rng.random_range(0.55..0.7), rng.random_range(-0.15..0.15), table.top_z_m + 0.01);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.6..0.6));
    let corner = centre - turn * Vector3::new(half, half, 0.0);
    sim.add_towel(spec, &Isometry3::from_parts(Translation3::from(corner), turn))?;
    settle(sim, 1.0)?;
    let n = spec.nodes_per_side;
    match state {
        TowelState::Flat => {}
        TowelState::Folded => {
            // Lift one edge, carry it most of the way across, lay it down, let go.
            let edge: Vec<usize> = match rng.random_range(0..4) {
                0 => (0..n).collect(),
                1 => (0..n).map(|i| i * n + n - 1).collect(),
                2 => (0..n).map(|j| (n - 1) * n + j).collect(),
                _ => (0..n).map(|i| i * n).collect(),
            };
            let nodes = nodes(sim)?;
            let from = mean(&edge.iter().map(|&k| nodes[k]).collect::<Vec<_>>());
            let to = nalgebra::center(&from, &Point3::from(centre))
                + (Point3::from(centre) - from) * rng.random_range(0.85..1.0);
            carry(sim, &edge, from, to, 0.12)?;
        }
        TowelState::Crumpled => {
            // Lift by one node, swing, and lower it while dragging it sideways so the
            // cloth piles up on itself before letting go.
            let k = rng.random_range(0..n * n);
            let start = nodes(sim)?[k];
            let up = start + Vector3::new(0.0, 0.0, 0.3);
            let drag = Vector3::new(rng.random_range(-0.12..0.12), rng.random_range(-0.12..0.12), 0.0);
            let down = Point3::new(centre.x, centre.y, table.top_z_m + 0.04) + drag;
            sim.hold_towel_nodes(&[k], &start)?;
            glide(sim, start, up, 0.7)?;
            glide(sim, up, down, 0.9)?;
            sim.hold_towel_nodes(&[], &down)?;
        }
    }
    settle(sim, 1.5)?;
    let nodes = nodes(sim)?;
    let [x0, x1] = table.x_m;
    let [y0, y1] = table.y_m;
    if let Some(p) =
        nodes.iter().find(|p| !(x0..=x1).contains(&p.x) || !(y0..=y1).contains(&p.y) || p.z < table.top_z_m - 0.02)
    {
        return Err(RobotError::Scene(format!(
            "the towel slid off the table (a node settled at {:.3}, {:.3}, {:.3})",
            p.x, p.y, p.z
        )));
    }
    Ok(TowelTruth::of(state, spec, &nodes))
}

fn nodes(sim: &impl Simulator) -> Result<Vec<Point3<f64>>, RobotError> {
    sim.towel_nodes()?.ok_or_else(|| RobotError::Simulator("the towel vanished".into()))
}

fn mean(points: &[Point3<f64>]) -> Point3<f64> {
    Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / points.len() as f64)
}

fn settle(sim: &mut impl Simulator, secs: f64) -> Result<(), RobotError> {
    sim.step((secs / sim.time_step_secs()) as usize)
}

/// Moves the held nodes' handle in a straight line over `secs`.
fn glide(sim: &mut impl Simulator, from: Point3<f64>, to: Point3<f64>, secs: f64) -> Result<(), RobotError> {
    let steps = (secs / sim.time_step_secs()).ceil() as usize;
    for k in 1..=steps {
        let s = crate::teleop::smooth_fraction(k, steps);
        sim.move_towel_handle(&(from + (to - from) * s))?;
        sim.step(1)?;
    }
    Ok(())
}

/// Picks up `nodes` at `from`, carries them in an arc `height_m` high to `to`, lets go.
fn carry(
    sim: &mut impl Simulator,
    nodes: &[usize],
    from: Point3<f64>,
    to: Point3<f64>,
    height_m: f64,
) -> Result<(), RobotError> {
    let lift = Vector3::new(0.0, 0.0, height_m);
    sim.hold_towel_nodes(nodes, &from)?;
    glide(sim, from, from + lift, 0.5)?;
    glide(sim, from + lift, to + lift, 0.8)?;
    glide(sim, to + lift, to + Vector3::new(0.0, 0.0, 0.01), 0.5)?;
    sim.hold_towel_nodes(&[], &to)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(n: usize) -> TowelTruth {
        let spec = TowelSpec { nodes_per_side: n, ..TowelSpec::default() };
        let nodes: Vec<Point3<f64>> = (0..n * n).map(|k| Point3::new((k / n) as f64, (k % n) as f64, 0.0)).collect();
        TowelTruth::of(TowelState::Flat, &spec, &nodes)
    }

    #[test]
    fn the_grid_symmetries_are_eight_distinct_permutations_keeping_corners_and_midpoints() {
        let towel = flat(5);
        let symmetries = towel.symmetries();
        assert_eq!(symmetries.len(), 8);
        assert_eq!(symmetries[0], (0..25).collect::<Vec<_>>());
        for (a, s) in symmetries.iter().enumerate() {
            let mut sorted = s.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..25).collect::<Vec<_>>(), "symmetry {a} is no permutation");
            assert!(symmetries[..a].iter().all(|t| t != s), "symmetry {a} repeats");
            for set in [towel.corners, towel.edge_midpoints] {
                let mut mapped: Vec<usize> = set.iter().map(|&k| s[k]).collect();
                let mut want = set.to_vec();
                mapped.sort_unstable();
                want.sort_unstable();
                assert_eq!(mapped, want, "symmetry {a}");
            }
            // Neighbours on the grid stay neighbours: distances between nodes are kept.
            let d = |p: usize, q: usize| {
                (towel.nodes[p][0] - towel.nodes[q][0]).hypot(towel.nodes[p][1] - towel.nodes[q][1])
            };
            for (p, q) in [(0, 1), (0, 6), (7, 13), (3, 24)] {
                assert!((d(p, q) - d(s[p], s[q])).abs() < 1e-12, "symmetry {a}: {p}-{q}");
            }
        }
        // Half of them mirror: they reverse the order of the corners around the towel.
        let turning = |s: &Vec<usize>| {
            let c = towel.corners.map(|k| towel.nodes[s[k]]);
            (c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0])
        };
        assert_eq!(symmetries.iter().filter(|s| turning(s) > 0.0).count(), 4);
    }
}
