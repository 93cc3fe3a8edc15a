//! Scripted demonstrations recorded into the library: a scene is generated, seen and
//! labelled as a demonstrator would see it, the scripted carry of its step is performed
//! while the recorder samples the arms, and the demo is kept only when the rope ends in
//! the configuration the step should produce.

use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::{DemoInfo, Library, Source};
use lfd_robot::camera::CameraFrame;
use lfd_robot::motion::LineParams;
use lfd_robot::scene::knot::crossing_configuration;
use lfd_robot::scene::rope::{Outcome, RopeStep};
use lfd_robot::scene::{Task, generate};
use lfd_robot::script::{CarryHeights, perform, plan, reachable_yaw};
use lfd_robot::sim::{Simulator, Table};

use super::observe::Observed;
use super::perceive::{demo_scene, label_frame};
use super::recorder::{Recorder, SAMPLE_HZ, arm_specs};

/// The task name of rope demonstrations in the library.
pub const ROPE_TASK: &str = "rope-overhand";

/// Seconds the rope is left to settle after the carry, before the outcome is judged.
pub const SETTLE_SECS: f64 = 1.0;

/// What became of one scene.
#[derive(Debug)]
pub enum Attempt {
    /// Kept: the demo's file.
    Kept(PathBuf, Outcome),
    /// Kept by an earlier run: the demo's file (nothing was performed).
    Present(PathBuf),
    /// Performed but the rope did not end as the step should: discarded.
    WrongOutcome(Outcome),
    /// Not performed: why (no scene, no plan, a missed grasp, an unreachable waypoint).
    Skipped(String),
}

impl Attempt {
    /// Whether the scene's demo is in the library: kept now or by an earlier run.
    #[must_use]
    pub fn is_kept(&self) -> bool {
        matches!(self, Attempt::Kept(..) | Attempt::Present(_))
    }
}

/// Generates the scene of `step` from `seed`, performs its scripted carry while
/// recording, and keeps the demo in `library` when the outcome is right. A demo of that
/// scene kept by an earlier run is [`Attempt::Present`], so that a synthesis cut short
/// goes on where it stopped.
///
/// # Errors
/// Simulator, model and library errors. Scenes that cannot be demonstrated are not
/// errors but [`Attempt::Skipped`].
pub fn demonstrate(
    sim: &mut impl Simulator,
    library: &Library,
    model: &PatchNet,
    step: RopeStep,
    seed: u64,
    table: &Table,
) -> Result<Attempt> {
    let id = format!("rope-step{}-seed{seed}", step.number());
    if let Some(path) = library.finished(&id) {
        return Ok(Attempt::Present(path));
    }
    sim.reset()?;
    let scene = match generate(sim, Task::Rope, &step.number().to_string(), seed, table) {
        Ok(scene) => scene,
        Err(lfd_robot::RobotError::Scene(why)) => return Ok(Attempt::Skipped(why)),
        Err(e) => return Err(e.into()),
    };
    let origin = SceneOrigin::generated(id, step, seed);
    demonstrate_here(sim, library, model, step, &scene.frame, table, &origin)
}

/// Demonstrates the three steps one after the other on the straight rope of `seed`, each
/// from the rope the carry before it left, as a teleoperator records a whole knot split
/// into steps. The chain ends at the first step that is not kept; the attempts of the
/// steps tried come back in order. A rope whose chain an earlier run performed comes
/// back as the [`Attempt::Present`] demos it kept; a chain cut short is not continued.
///
/// # Errors
/// As [`demonstrate`].
pub fn demonstrate_chain(
    sim: &mut impl Simulator,
    library: &Library,
    model: &PatchNet,
    seed: u64,
    table: &Table,
) -> Result<Vec<(RopeStep, Attempt)>> {
    let id = |step: RopeStep| format!("rope-step{}-chain{seed}", step.number());
    // A chain an earlier run performed is not performed again: what it kept stands, and
    // a step it left unfinished, never judged, goes (its rope cannot be laid out again).
    let present: Vec<(RopeStep, Attempt)> = RopeStep::ALL
        .into_iter()
        .filter_map(|step| library.finished(&id(step)).map(|path| (step, Attempt::Present(path))))
        .collect();
    if !present.is_empty() {
        for step in RopeStep::ALL {
            library.discard_unfinished_scripted(ROPE_TASK, &step.number().to_string(), &id(step))?;
        }
        return Ok(present);
    }
    sim.reset()?;
    let first = RopeStep::NoCrossing;
    let mut frame = match generate(sim, Task::Rope, &first.number().to_string(), seed, table) {
        Ok(scene) => scene.frame,
        Err(lfd_robot::RobotError::Scene(why)) => return Ok(vec![(first, Attempt::Skipped(why))]),
        Err(e) => return Err(e.into()),
    };
    let mut attempts = Vec::new();
    for step in RopeStep::ALL {
        let id = id(step);
        let origin = if step == first {
            SceneOrigin::generated(id, step, seed)
        } else {
            // The rope is what the scripted steps before made of a generated one: no
            // generator lays it out again.
            SceneOrigin {
                id,
                origin: None,
                about: format!("the rope that the scripted steps before it made of scene seed {seed}"),
            }
        };
        let attempt = demonstrate_here(sim, library, model, step, &frame, table, &origin)?;
        let kept = attempt.is_kept();
        attempts.push((step, attempt));
        if !kept {
            break;
        }
        frame = sim.capture()?;
    }
    Ok(attempts)
}

/// What a demo says of the scene it was recorded in.
struct SceneOrigin {
    id: String,
    origin: Option<String>,
    about: String,
}

impl SceneOrigin {
    /// The generated scene of `step` from `seed`, for the demo `id`.
    fn generated(id: String, step: RopeStep, seed: u64) -> Self {
        Self { id, origin: Some(format!("rope:{}:{seed}", step.number())), about: format!("scene seed {seed}") }
    }
}

/// Plans the scripted carry of `step` on the rope in `sim` now, seen in `frame`, and
/// performs it while recording; the demo is kept when the outcome is right.
fn demonstrate_here(
    sim: &mut impl Simulator,
    library: &Library,
    model: &PatchNet,
    step: RopeStep,
    frame: &CameraFrame,
    table: &Table,
    origin: &SceneOrigin,
) -> Result<Attempt> {
    let line = sim.rope_centre_line()?.context("the scene has no rope")?;
    let heights = CarryHeights::of(step);
    let line_params = LineParams::default();
    let planned = plan(step, &line);
    if planned.is_empty() {
        let pattern = crossing_configuration(&line).pattern();
        return Ok(Attempt::Skipped(format!("the planner finds no carry for this rope (`{pattern}`)")));
    }
    let Some(carry) = planned.into_iter().find(|c| reachable_yaw(sim, c, table, &heights, &line_params.ik).is_some())
    else {
        return Ok(Attempt::Skipped("no carry of this rope is in reach".into()));
    };
    let labelled = label_frame(frame, table, model)?;
    let created_unix_ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let info = DemoInfo {
        id: origin.id.clone(),
        task: ROPE_TASK.into(),
        step: step.number().to_string(),
        created_unix_ns,
        source: Source::Scripted,
        notes: format!("scripted carry with the {} arm on {}", carry.arm.name(), origin.about),
        origin: origin.origin.clone(),
    };
    // What a run cut short left of this very recording is performed again.
    library.discard_unfinished_scripted(&info.task, &info.step, &info.id)?;
    let writer = library.record(info, demo_scene(frame, &labelled), &arm_specs(sim.pr2()))?;
    let mut recorded = Observed::new(sim, SAMPLE_HZ, Recorder::new(writer));
    let performed = perform(&mut recorded, &carry, table, &heights, &line_params)
        .and_then(|_| recorded.step((SETTLE_SECS / recorded.time_step_secs()) as usize));
    let writer = recorded.into_observer().into_writer()?;
    if let Err(e) = performed {
        writer.discard()?;
        return match e {
            lfd_robot::RobotError::Python { .. } | lfd_robot::RobotError::PythonEnvironment { .. } => Err(e.into()),
            other => Ok(Attempt::Skipped(other.to_string())),
        };
    }
    // An unjudged recording is never left for `lfd demos recover` to keep.
    let line = match sim.rope_centre_line().map_err(anyhow::Error::from).and_then(|l| l.context("the rope vanished")) {
        Ok(line) => line,
        Err(e) => {
            writer.discard()?;
            return Err(e);
        }
    };
    let outcome = step.outcome(&line);
    if outcome.success {
        Ok(Attempt::Kept(writer.finish()?, outcome))
    } else {
        writer.discard()?;
        Ok(Attempt::WrongOutcome(outcome))
    }
}
