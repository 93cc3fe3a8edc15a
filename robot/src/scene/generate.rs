//! A scene from a seed: objects laid out and settled in simulation, the head camera's
//! frame, the cloud with each point's ground truth, and what the scene is.

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::rope::{RopeStep, RopeTruth, layout};
use super::towel::{TowelState, TowelTruth, make_towel};
use crate::camera::{CameraFrame, PixelCloud};
use crate::error::RobotError;
use crate::sim::{ObjectIds, RopeSpec, Simulator, Table, TowelSpec};

/// What a scene holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    /// A rope, for tying an overhand knot.
    Rope,
    /// A towel, for folding.
    Towel,
}

impl Task {
    /// The task named `name`.
    ///
    /// # Errors
    /// [`RobotError::Scene`] for anything but `rope` or `towel`.
    pub fn parse(name: &str) -> Result<Self, RobotError> {
        match name {
            "rope" => Ok(Task::Rope),
            "towel" => Ok(Task::Towel),
            other => Err(RobotError::Scene(format!("task `{other}`: rope or towel expected"))),
        }
    }
}

/// Which object a cloud point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[repr(u8)]
pub enum Surface {
    /// Floor or anything unknown.
    Background = 0,
    /// The table.
    Table = 1,
    /// The rope.
    Rope = 2,
    /// The towel.
    Towel = 3,
    /// The robot.
    Robot = 4,
}

/// A scene's cloud with per-point ground truth.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LabelledCloud {
    /// Points, colours and pixels.
    pub cloud: PixelCloud,
    /// The surface under each point.
    pub surface: Vec<Surface>,
    /// Rope points: arc length from the rope's first end, metres (`-1` elsewhere).
    pub rope_s_m: Vec<f64>,
    /// Towel points: grid coordinates (row, column) of the nearest node (`-1` elsewhere).
    pub towel_grid: Vec<[i32; 2]>,
}

/// What the scene is, beyond its pixels.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "task", rename_all = "lowercase")]
pub enum Truth {
    /// A rope scene.
    Rope(RopeTruth),
    /// A towel scene.
    Towel(TowelTruth),
}

/// A generated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The task.
    pub task: Task,
    /// The step (rope 1-3; towel 1 flat, 2 folded, 3 crumpled).
    pub step: u32,
    /// The seed it was generated from.
    pub seed: u64,
    /// Layouts tried before one settled into the asked configuration.
    pub attempts: usize,
    /// The camera frame.
    pub frame: CameraFrame,
    /// The cloud with ground truth.
    pub cloud: LabelledCloud,
    /// Ground truth.
    pub truth: Truth,
    /// The rope used (rope scenes).
    pub rope: RopeSpec,
    /// The towel used (towel scenes).
    pub towel: TowelSpec,
    /// The table.
    pub table: Table,
}

/// The configuration a scene is asked for.
#[derive(Clone, Copy)]
enum Asked {
    Rope(RopeStep),
    Towel(TowelState),
}

/// How hard the generator tries.
pub const MAX_ATTEMPTS: usize = 12;

/// Seconds a dropped rope is left to settle.
const ROPE_SETTLE_SECS: f64 = 1.5;

/// Generates the scene of `task`, `step`, `seed` in `sim` (whose objects are replaced).
///
/// Rope layouts that do not settle into the configuration their step asks for are
/// dropped and redrawn (up to [`MAX_ATTEMPTS`]); the generator never returns a scene
/// whose ground truth differs from what was asked.
///
/// # Errors
/// [`RobotError::Scene`] for an unknown step or when no attempt gave the asked scene, or
/// a simulator error.
pub fn generate(
    sim: &mut impl Simulator,
    task: Task,
    step: &str,
    seed: u64,
    table: &Table,
) -> Result<Scene, RobotError> {
    let (rope, towel) = (RopeSpec::default(), TowelSpec::default());
    let asked = match task {
        Task::Rope => Asked::Rope(RopeStep::parse(step)?),
        Task::Towel => Asked::Towel(TowelState::parse(step)?),
    };
    let mut last = String::new();
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(attempt as u64);
        sim.clear_objects()?;
        let (step_number, truth) = match asked {
            Asked::Rope(rope_step) => {
                let Some(line) = layout(rope_step, &rope, table, &mut rng) else {
                    last = "no layout fitted the workspace".into();
                    continue;
                };
                sim.add_rope(&rope, &line)?;
                sim.step((ROPE_SETTLE_SECS / sim.time_step_secs()) as usize)?;
                let settled =
                    sim.rope_centre_line()?.ok_or_else(|| RobotError::Simulator("the rope vanished".into()))?;
                let truth = RopeTruth::of(rope_step, &settled);
                if !truth.is_as_asked(rope_step) || truth.knot_determinant != 1 {
                    last = format!("settled as `{}` (knot determinant {})", truth.pattern, truth.knot_determinant);
                    continue;
                }
                (rope_step.number(), Truth::Rope(truth))
            }
            Asked::Towel(state) => match make_towel(sim, state, &towel, table, &mut rng) {
                Ok(truth) => (state as u32 + 1, Truth::Towel(truth)),
                Err(RobotError::Scene(why)) => {
                    last = why;
                    continue;
                }
                Err(e) => return Err(e),
            },
        };
        let frame = sim.capture()?;
        let cloud = label(&frame, &sim.object_ids(), &truth, &rope);
        return Ok(Scene {
            task,
            step: step_number,
            seed,
            attempts: attempt + 1,
            frame,
            cloud,
            truth,
            rope,
            towel,
            table: *table,
        });
    }
    Err(RobotError::Scene(format!(
        "{task:?} step {step} seed {seed}: no scene as asked after {MAX_ATTEMPTS} attempts (last: {last})"
    )))
}

/// The cloud of `frame` with each point's surface and its place on the object.
#[must_use]
pub fn label(frame: &CameraFrame, ids: &ObjectIds, truth: &Truth, rope: &RopeSpec) -> LabelledCloud {
    let cloud = frame.cloud();
    let width = frame.intrinsics.width;
    let mut out = LabelledCloud { cloud, ..LabelledCloud::default() };
    let rope_line: Vec<Point3<f64>> = match truth {
        Truth::Rope(t) => t.centre_line.iter().map(|p| Point3::from(*p)).collect(),
        Truth::Towel(_) => Vec::new(),
    };
    for (p, px) in out.cloud.points.iter().zip(&out.cloud.pixels) {
        let hit = frame.segmentation[(px[1] * width + px[0]) as usize].map(|(body, _)| body);
        let mut surface = Surface::Background;
        let (mut s, mut grid) = (-1.0, [-1, -1]);
        if let Some(body) = hit {
            if Some(body) == ids.table {
                surface = Surface::Table;
            } else if Some(body) == ids.robot {
                surface = Surface::Robot;
            } else if let Some(k) = ids.rope_links.iter().position(|&b| b == body) {
                surface = Surface::Rope;
                if k + 1 < rope_line.len() {
                    let (a, b) = (rope_line[k], rope_line[k + 1]);
                    let along = (p - a).dot(&(b - a).normalize()).clamp(0.0, rope.link_length_m);
                    s = k as f64 * rope.link_length_m + along;
                }
            } else if Some(body) == ids.towel {
                surface = Surface::Towel;
                if let Truth::Towel(t) = truth {
                    let nearest = t
                        .nodes
                        .iter()
                        .enumerate()
                        .map(|(k, n)| (k, (Point3::from(*n) - p).norm_squared()))
                        .min_by(|x, y| x.1.total_cmp(&y.1))
                        .map_or(0, |(k, _)| k);
                    let (i, j) = t.grid(nearest);
                    grid = [i32::try_from(i).unwrap_or(-1), i32::try_from(j).unwrap_or(-1)];
                }
            }
        }
        out.surface.push(surface);
        out.rope_s_m.push(s);
        out.towel_grid.push(grid);
    }
    out
}
