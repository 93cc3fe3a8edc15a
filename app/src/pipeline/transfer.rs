//! One transfer, end to end: lay out the test scene, see and label it, select the demo,
//! warp and plan its trajectory, execute it on the PR2 and judge the outcome, streaming
//! each stage to Rerun.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::motion::{GripperEvent, play};
use lfd_robot::scene::rope::{Outcome, RopeStep};
use lfd_robot::scene::{Task, generate};
use lfd_robot::sim::{RopeSpec, Simulator, Table};
use lfd_robot::teleop::{MotionParams, home};
use nalgebra::Point3;
use serde::Serialize;

use super::config::TransferConfig;
use super::execute::plan;
use super::observe::Observed;
use super::perceive::label_frame;
use super::select::{Ranked, candidates, select};
use super::synthesize::{ROPE_TASK, SETTLE_SECS};
use super::viz::{Viz, WORLD_HZ};

/// The test scene of a transfer.
#[derive(Debug, Clone, PartialEq)]
pub enum TestScene {
    /// Generated: rope step and seed.
    Generate {
        /// The step the scene starts.
        step: RopeStep,
        /// Its seed.
        seed: u64,
    },
    /// A rope laid along a stored scene's centre line (a `lfd scene generate` directory).
    Laid {
        /// The step the scene starts.
        step: RopeStep,
        /// The rope's centre line.
        centre_line: Vec<Point3<f64>>,
    },
}

/// What a transfer did.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The step performed.
    pub step: u32,
    /// The ranking, best first.
    pub ranking: Vec<Ranked>,
    /// The chosen demo.
    pub chosen: String,
    /// Better-ranked demos whose warped trajectory could not be followed, and why.
    pub refused: Vec<String>,
    /// Seconds spent selecting: reading every candidate demo, registering and ranking.
    pub selection_seconds: f64,
    /// How much slower than demonstrated the warped trajectory ran.
    pub slowdown: f64,
    /// Simulated seconds of execution.
    pub execution_sim_seconds: f64,
    /// Gripper closes that found nothing between the pads.
    pub empty_grasps: usize,
    /// The rope after the transfer.
    pub outcome: Outcome,
    /// Wall-clock seconds of the whole transfer.
    pub seconds: f64,
}

/// Performs one transfer in `sim` with the demos of `library`.
///
/// # Errors
/// No candidate demos, demos of another task, a warped pose the robot cannot reach
/// (nothing is executed then), and simulator, model or registration errors.
pub fn transfer(
    sim: &mut impl Simulator,
    scene: &TestScene,
    library: &Library,
    model: &PatchNet,
    config: &TransferConfig,
    no_prior: bool,
    viz: &Viz,
) -> Result<Report> {
    let start = Instant::now();
    let table = Table::default();
    sim.reset()?;
    let step = match scene {
        TestScene::Generate { step, seed } => {
            generate(sim, Task::Rope, &step.number().to_string(), *seed, &table)?;
            *step
        }
        TestScene::Laid { step, centre_line } => {
            sim.add_rope(&RopeSpec::default(), centre_line)?;
            sim.step((SETTLE_SECS / sim.time_step_secs()) as usize)?;
            *step
        }
    };
    let frame = sim.capture()?;
    let labelled = label_frame(&frame, &table, model)?;
    if labelled.points.is_empty() {
        bail!("the camera sees nothing on the table");
    }
    viz.scene(&labelled);
    let selecting = Instant::now();
    let demos = candidates(library, ROPE_TASK, Some(&step.number().to_string()))?;
    let selection = select(&labelled, demos, config, no_prior)?;
    let selection_seconds = selecting.elapsed().as_secs_f64();
    viz.ranking(&selection.ranking);
    // The best-ranked demo whose warped trajectory the robot can follow.
    let mut refused = Vec::new();
    let mut chosen = None;
    for (k, demo) in selection.demos.iter().enumerate().take(config.execution.candidates) {
        let registration = selection.registration(k)?;
        match plan(sim, demo, &registration.forward, table.top_z_m, &config.execution) {
            Ok(planned) => {
                chosen = Some((demo, registration, planned));
                break;
            }
            Err(e) => refused.push(format!("transferring demo `{}`: nothing was executed: {e:#}", demo.info.id)),
        }
    }
    let Some((demo, registration, planned)) = chosen else {
        bail!("{}", refused.join("\n"));
    };
    viz.demo_cloud(demo, &registration.forward);
    viz.trajectories(&planned);
    let t0 = sim.time_secs();
    let mut watched = Observed::new(sim, WORLD_HZ, viz.world());
    let events = play(&mut watched, &planned.trajectories, config.execution.settle_secs)?;
    let empty_grasps = events.iter().filter(|e| e.event == GripperEvent::Close && e.held.is_none()).count();
    for t in &planned.trajectories {
        home(&mut watched, t.arm, &MotionParams::default())?;
    }
    drop(watched);
    let line = sim.rope_centre_line()?.context("the rope vanished")?;
    let outcome = step.outcome(&line);
    viz.note(
        "outcome",
        &format!(
            "step {}: `{}` (goal `{}`), knot determinant {}: **{}**",
            outcome.step,
            outcome.pattern,
            outcome.goal,
            outcome.knot_determinant,
            if outcome.success { "success" } else { "failure" }
        ),
    );
    viz.flush();
    Ok(Report {
        step: step.number(),
        chosen: demo.info.id.clone(),
        refused,
        ranking: selection.ranking,
        selection_seconds,
        slowdown: planned.slowdown,
        execution_sim_seconds: sim.time_secs() - t0,
        empty_grasps,
        outcome,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The test scene named on the command line: `--scene DIR` or `--generate rope:STEP:SEED`.
///
/// # Errors
/// A malformed `--generate`, or a scene directory that is not a rope scene.
pub fn test_scene(dir: Option<&Path>, generate: Option<&str>) -> Result<TestScene> {
    match (dir, generate) {
        (Some(dir), None) => {
            let (step, centre_line) = crate::cmd::scene::read_rope_scene(dir)?;
            Ok(TestScene::Laid { step: RopeStep::from_number(step)?, centre_line })
        }
        (None, Some(spec)) => {
            let parts: Vec<&str> = spec.split(':').collect();
            let [task, step, seed] = parts[..] else {
                bail!("--generate {spec}: TASK:STEP:SEED expected, e.g. rope:1:7");
            };
            if task != "rope" {
                bail!("--generate {spec}: task `{task}`: only rope transfers exist (rope:STEP:SEED)");
            }
            let step = RopeStep::parse(step)?;
            let seed =
                seed.parse().with_context(|| format!("--generate {spec}: seed `{seed}`: an integer expected"))?;
            Ok(TestScene::Generate { step, seed })
        }
        _ => bail!("give the test scene with --scene DIR or --generate rope:STEP:SEED"),
    }
}
