//! One transfer, end to end: lay out the test scene, see and label it, select the demo,
//! warp and plan its trajectory, execute it on the PR2 and judge the outcome, streaming
//! each stage to Rerun.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::{Demo, Library};
use lfd_registration::Registration;
use lfd_registration::rpm::MIN_POINTS;
use lfd_robot::motion::{EventOutcome, GripperEvent, JointTrajectory, play};
use lfd_robot::scene::rope::{Outcome, RopeStep};
use lfd_robot::scene::{Task, generate};
use lfd_robot::sim::{RopeSpec, Simulator, Table};
use lfd_robot::teleop::{MotionParams, home};
use nalgebra::Point3;
use serde::Serialize;

use super::config::TransferConfig;
use super::execute::{Plan, Refused, plan};
use super::observe::Observed;
use super::perceive::{Labelled, label_frame};
use super::select::{Progress, Ranked, Selection, candidates, select};
use super::synthesize::{ROPE_TASK, SETTLE_SECS};
use super::viz::{Viz, WORLD_HZ};
use crate::cli_error::{UsageError, chain_message};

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

impl TestScene {
    /// The step it starts.
    #[must_use]
    pub fn step(&self) -> RopeStep {
        match self {
            TestScene::Generate { step, .. } | TestScene::Laid { step, .. } => *step,
        }
    }

    /// Its name when generated, `rope:STEP:SEED` (what a demo keeps as its `origin`).
    #[must_use]
    pub fn name(&self) -> Option<String> {
        match self {
            TestScene::Generate { step, seed } => Some(format!("rope:{}:{seed}", step.number())),
            TestScene::Laid { .. } => None,
        }
    }

    /// What to call it on screen.
    #[must_use]
    pub fn describe(&self) -> String {
        self.name().unwrap_or_else(|| format!("rope step {}, laid from a stored scene", self.step().number()))
    }

    /// The generated scene `rope:STEP:SEED` (a demo's `origin`).
    ///
    /// # Errors
    /// As [`origin`].
    pub fn generated(spec: &str) -> Result<Self> {
        let (step, seed) = origin(spec)?;
        Ok(TestScene::Generate { step, seed })
    }
}

/// The rope step and seed of a generated scene's name, `rope:STEP:SEED`.
///
/// # Errors
/// Another form, another task, a bad step or seed.
pub fn origin(spec: &str) -> Result<(RopeStep, u64)> {
    let parts: Vec<&str> = spec.split(':').collect();
    let [task, step, seed] = parts[..] else {
        bail!("`{spec}`: TASK:STEP:SEED expected, e.g. rope:1:7");
    };
    if task != "rope" {
        bail!("`{spec}`: task `{task}`: only rope scenes can be rebuilt (rope:STEP:SEED)");
    }
    let step = RopeStep::parse(step)?;
    let seed = seed.parse().with_context(|| format!("`{spec}`: seed `{seed}`: an integer expected"))?;
    Ok((step, seed))
}

/// What a transfer did.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The step whose goal the rope was judged against.
    pub step: u32,
    /// The ranking, best first.
    pub ranking: Vec<Ranked>,
    /// The chosen demo.
    pub chosen: String,
    /// Its step (the scene's, unless the step was kept from selection or not known).
    pub chosen_step: u32,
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

/// What a transfer knows of the step its scene starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Told {
    /// The step, told to selection: its demos are the candidates, and the rope is judged
    /// against its goal.
    Step(RopeStep),
    /// The step, kept from selection: the demos of every step are the candidates, and
    /// the rope is judged against the step's goal.
    Hidden(RopeStep),
    /// Nothing: the demos of every step are the candidates, and the rope is judged
    /// against the goal of the chosen demo's step.
    Nothing,
}

impl Told {
    /// The step whose demos are the candidates; `None`: every step's.
    #[must_use]
    pub fn candidates(self) -> Option<RopeStep> {
        match self {
            Told::Step(step) => Some(step),
            Told::Hidden(_) | Told::Nothing => None,
        }
    }

    /// The step whose goal the rope is judged against; `None`: the chosen demo's.
    #[must_use]
    pub fn goal(self) -> Option<RopeStep> {
        match self {
            Told::Step(step) | Told::Hidden(step) => Some(step),
            Told::Nothing => None,
        }
    }
}

/// A test scene laid out in the simulator and labelled.
pub struct Seen {
    /// What is known of the step the scene starts.
    pub told: Told,
    /// The camera's cloud with class probabilities.
    pub labelled: Labelled,
}

/// The demo chosen for a scene, its registration and its plan.
pub struct Chosen {
    /// Every candidate, ranked.
    pub selection: Selection,
    /// The chosen demo's place in the ranking.
    pub rank: usize,
    /// Its registration to the scene.
    pub registration: Registration,
    /// Its warped trajectory, solved for the robot.
    pub planned: Plan,
    /// Better-ranked demos the robot could not follow, and why.
    pub refused: Vec<String>,
    /// Wall-clock seconds of reading and ranking the demos.
    pub selection_seconds: f64,
}

impl Chosen {
    /// The chosen demo.
    #[must_use]
    pub fn demo(&self) -> &Demo {
        &self.selection.demos[self.rank]
    }

    /// Shows the choice in the viewer: the ranking, the demo's cloud before and after
    /// warping, and the demo and warped gripper paths.
    pub fn show(&self, viz: &Viz) {
        viz.ranking(&self.selection.ranking);
        viz.demo_cloud(self.demo(), &self.registration.forward);
        viz.trajectories(&self.planned);
    }
}

/// After a transfer's trajectories have played: the arms that moved go home, and the
/// rope is judged against `step`'s goal.
///
/// # Errors
/// As [`home`] and [`judge`].
pub fn home_and_judge(
    sim: &mut impl Simulator,
    played: &[JointTrajectory],
    step: RopeStep,
    viz: &Viz,
) -> Result<Outcome> {
    for t in played {
        home(sim, t.arm, &MotionParams::default())?;
    }
    judge(sim, step, viz)
}

/// How a transfer selects its demo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Selecting {
    /// Register and rank without the appearance prior.
    pub no_prior: bool,
    /// Keep the scene's step from selection ([`Told::Hidden`]): the demos of every step
    /// are the candidates; the rope is still judged against the scene's step's goal.
    pub any_step: bool,
}

/// Rebuilds the world with the test scene and labels what the camera sees of it, its
/// step told to selection unless `any_step`.
///
/// # Errors
/// As [`lay_out`] and [`see`].
pub fn prepare(sim: &mut impl Simulator, scene: &TestScene, any_step: bool, model: &PatchNet) -> Result<Seen> {
    let step = lay_out(sim, scene)?;
    see(sim, if any_step { Told::Hidden(step) } else { Told::Step(step) }, model)
}

/// Rebuilds the world with the test scene: the rope generated, or laid along its centre
/// line, and settled. Returns the step it starts.
///
/// # Errors
/// A scene that cannot be generated, or a simulator error.
pub fn lay_out(sim: &mut impl Simulator, scene: &TestScene) -> Result<RopeStep> {
    sim.reset()?;
    match scene {
        TestScene::Generate { step, seed } => {
            generate(sim, Task::Rope, &step.number().to_string(), *seed, &Table::default())?;
            Ok(*step)
        }
        TestScene::Laid { step, centre_line } => {
            sim.add_rope(&RopeSpec::default(), centre_line)?;
            sim.step((SETTLE_SECS / sim.time_step_secs()) as usize)?;
            Ok(*step)
        }
    }
}

/// The camera saw too little on the table to register (fewer points than
/// [`MIN_POINTS`]): the rope has left it, or left the camera's view. Holds the points
/// seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NothingSeen(pub usize);

impl std::fmt::Display for NothingSeen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the camera sees {} points on the table, fewer than the {MIN_POINTS} a registration needs", self.0)
    }
}

impl std::error::Error for NothingSeen {}

/// What the camera sees of the world now, labelled, as a test scene of which `told` is
/// known.
///
/// # Errors
/// [`NothingSeen`] when too little lies on the table's top to register, and simulator
/// or model errors.
pub fn see(sim: &mut impl Simulator, told: Told, model: &PatchNet) -> Result<Seen> {
    let frame = sim.capture()?;
    let labelled = label_frame(&frame, &Table::default(), model)?;
    if labelled.points.len() < MIN_POINTS {
        return Err(NothingSeen(labelled.points.len()).into());
    }
    Ok(Seen { told, labelled })
}

/// Reads the demos of the scene's step (of every step when it is not told) from
/// `library` and ranks them for the scene.
/// `progress` hears of each stage and of each demo's fit as it ends.
///
/// # Errors
/// No candidate demos, demos of another task, and registration errors.
pub fn rank(
    seen: &Seen,
    library: &Library,
    config: &TransferConfig,
    no_prior: bool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Selection> {
    let step = seen.told.candidates().map(|s| s.number().to_string());
    let demos = candidates(library, ROPE_TASK, step.as_deref())?;
    let of = step.map_or_else(|| "every step".to_owned(), |s| format!("step {s}"));
    progress(Progress::Stage(format!("registering {} demos of {of}", demos.len())));
    select(&seen.labelled, demos, config, no_prior, progress)
}

/// Reads the candidate demos from `library` (see [`rank`]), ranks them for the scene and
/// plans the best-ranked one the robot can follow (trying up to `execution.candidates`).
/// `progress` hears of each stage and of each demo's fit as it ends.
///
/// # Errors
/// [`Refused`] when no candidate tried can be followed; no candidate demos, demos of
/// another task, and registration errors.
pub fn choose(
    sim: &impl Simulator,
    seen: &Seen,
    library: &Library,
    config: &TransferConfig,
    no_prior: bool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Chosen> {
    choose_from(sim, seen, library, config, no_prior, 0, progress)
}

/// As [`choose`], passing over the `first` best-ranked demos: the candidates tried are
/// those ranked `first + 1` to `first + execution.candidates`.
///
/// # Errors
/// As [`choose`]; [`Refused`] too when the ranking holds no more than `first` demos.
pub fn choose_from(
    sim: &impl Simulator,
    seen: &Seen,
    library: &Library,
    config: &TransferConfig,
    no_prior: bool,
    first: usize,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Chosen> {
    let selecting = Instant::now();
    let selection = rank(seen, library, config, no_prior, progress)?;
    let selection_seconds = selecting.elapsed().as_secs_f64();
    progress(Progress::Stage(format!("ranked {} demos in {selection_seconds:.2} s", selection.ranking.len())));
    let mut refused = Vec::new();
    if first >= selection.demos.len() {
        refused.push(format!("the ranking holds {} demos, none ranked {}", selection.demos.len(), first + 1));
    }
    for (rank, demo) in selection.demos.iter().enumerate().skip(first).take(config.execution.candidates) {
        progress(Progress::Stage(format!("planning demo `{}`", demo.info.id)));
        let registration = selection.warp(rank, &config.warp)?;
        match plan(sim, demo, &registration.forward, Table::default().top_z_m, &config.execution) {
            Ok(planned) => {
                return Ok(Chosen { selection, rank, registration, planned, refused, selection_seconds });
            }
            Err(e) => {
                let why = e.downcast::<Refused>()?;
                let id = &demo.info.id;
                refused.extend(why.0.iter().map(|w| format!("transferring demo `{id}`: nothing was executed: {w}")));
            }
        }
    }
    Err(Refused(refused).into())
}

/// Performs one transfer in `sim` with the demos of `library`.
///
/// # Errors
/// [`Refused`] for warped poses the robot cannot reach (nothing is executed then); no
/// candidate demos, demos of another task, and simulator, model or registration errors.
pub fn transfer(
    sim: &mut impl Simulator,
    scene: &TestScene,
    library: &Library,
    model: &PatchNet,
    config: &TransferConfig,
    selecting: Selecting,
    viz: &Viz,
) -> Result<Report> {
    let start = Instant::now();
    let seen = prepare(sim, scene, selecting.any_step, model)?;
    let mut report = transfer_seen(sim, &seen, library, config, selecting.no_prior, viz)?;
    report.seconds = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Performs one transfer in `sim` onto the world as `seen` (what is known of the step it
/// starts, and the labelled cloud): selection, planning, execution, and the judged
/// outcome.
///
/// # Errors
/// As [`transfer`].
pub fn transfer_seen(
    sim: &mut impl Simulator,
    seen: &Seen,
    library: &Library,
    config: &TransferConfig,
    no_prior: bool,
    viz: &Viz,
) -> Result<Report> {
    transfer_seen_from(sim, seen, library, config, no_prior, 0, viz)
}

/// As [`transfer_seen`], passing over the `first` best-ranked demos (see [`choose_from`]).
///
/// # Errors
/// As [`transfer`].
pub fn transfer_seen_from(
    sim: &mut impl Simulator,
    seen: &Seen,
    library: &Library,
    config: &TransferConfig,
    no_prior: bool,
    first: usize,
    viz: &Viz,
) -> Result<Report> {
    let start = Instant::now();
    viz.scene(&seen.labelled);
    let chosen = choose_from(sim, seen, library, config, no_prior, first, &|_| {})?;
    chosen.show(viz);
    let t0 = sim.time_secs();
    let mut watched = Observed::new(sim, WORLD_HZ, viz.world());
    let events = play(&mut watched, &chosen.planned.trajectories, config.execution.settle_secs)?;
    let chosen_step = RopeStep::parse(&chosen.demo().info.step)?;
    let step = seen.told.goal().unwrap_or(chosen_step);
    let outcome = home_and_judge(&mut watched, &chosen.planned.trajectories, step, viz)?;
    drop(watched);
    Ok(Report {
        step: step.number(),
        chosen: chosen.demo().info.id.clone(),
        chosen_step: chosen_step.number(),
        refused: chosen.refused,
        ranking: chosen.selection.ranking,
        selection_seconds: chosen.selection_seconds,
        slowdown: chosen.planned.slowdown,
        execution_sim_seconds: sim.time_secs() - t0,
        empty_grasps: empty_grasps(&events),
        outcome,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Gripper closes that found nothing between the pads.
#[must_use]
pub fn empty_grasps(events: &[EventOutcome]) -> usize {
    events.iter().filter(|e| e.event == GripperEvent::Close && e.held.is_none()).count()
}

/// Judges the rope against the step's goal and notes the outcome in the viewer.
///
/// # Errors
/// A simulator error, or a world without its rope.
fn judge(sim: &impl Simulator, step: RopeStep, viz: &Viz) -> Result<Outcome> {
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
    Ok(outcome)
}

/// The test scene named on the command line: `--scene DIR` or `--generate rope:STEP:SEED`.
///
/// # Errors
/// A [`UsageError`] for a malformed `--generate` or neither flag, and a scene directory
/// that is not a rope scene.
pub fn test_scene(dir: Option<&Path>, generate: Option<&str>) -> Result<TestScene> {
    match (dir, generate) {
        (Some(dir), None) => {
            let scene = crate::cmd::scene::read_rope_scene(dir)?;
            Ok(TestScene::Laid { step: RopeStep::from_number(scene.step)?, centre_line: scene.centre_line })
        }
        (None, Some(spec)) => TestScene::generated(spec)
            .map_err(|e| UsageError(format!("--generate {spec}: {}", chain_message(&e))).into()),
        _ => Err(UsageError("give the test scene with --scene DIR or --generate rope:STEP:SEED".into()).into()),
    }
}

#[cfg(test)]
mod tests {
    use lfd_robot::pr2::Pr2;
    use lfd_robot::sim::WorldConfig;
    use lfd_robot::sim::pybullet::PyBullet;

    use super::*;
    use crate::cmd::synthesize::ROPE_MODEL;

    #[test]
    fn a_step_kept_from_selection_still_sets_the_goal() {
        let step = RopeStep::Loop;
        assert_eq!((Told::Step(step).candidates(), Told::Step(step).goal()), (Some(step), Some(step)));
        assert_eq!((Told::Hidden(step).candidates(), Told::Hidden(step).goal()), (None, Some(step)));
        assert_eq!((Told::Nothing.candidates(), Told::Nothing.goal()), (None, None));
    }

    #[test]
    fn a_table_with_nothing_on_it_is_reported_as_nothing_seen() {
        let mut sim = PyBullet::new(Pr2::builtin().unwrap(), WorldConfig::default()).unwrap();
        let model = PatchNet::load(Path::new(ROPE_MODEL)).unwrap();
        sim.reset().unwrap();
        let e = see(&mut sim, Told::Nothing, &model).err().expect("nothing to see");
        assert_eq!(e.downcast_ref::<NothingSeen>(), Some(&NothingSeen(0)), "{e:#}");
        // With the rope laid out, the camera sees it.
        lay_out(&mut sim, &TestScene::Generate { step: RopeStep::Loop, seed: 1 }).unwrap();
        let seen = see(&mut sim, Told::Nothing, &model).unwrap();
        assert!(seen.labelled.points.len() > 20, "{} points", seen.labelled.points.len());
    }
}
