//! The simulator's own thread. PyBullet holds the interpreter while it steps and renders,
//! so it lives here and the terminal never waits on it: the screen sends [`Request`]s and
//! draws from the [`Update`]s that come back.
//!
//! The world runs in real time: each tick steps the physics by the wall-clock time since
//! the last. Jogs are coalesced, not queued: a jog that arrives while the arm is still
//! more than a step from its last target is dropped, so a held key (its auto-repeat)
//! moves the arm continuously and stops within a step of the key's release.

use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::model::CLOSED_BELOW_M;
use lfd_demos::{DemoError, DemoInfo, DemoWriter, Library, Source, read_demo};
use lfd_robot::kinematics::IkParams;
use lfd_robot::motion::{JointTrajectory, Player};
use lfd_robot::pr2::{Arm, max_opening_m};
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::{Simulator, Table};
use lfd_robot::teleop::{Jog, MotionParams, jogged, solve_tool_ik, tool_pose};
use nalgebra::{Isometry3, Point3};

use super::messages::{
    ArmState, CameraImage, Control, Level, PlaybackState, Recording, Request, RobotState, Update, holding,
};
use crate::cli_error::chain_message;
use crate::cmd::demos::utc;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::execute::recorded;
use crate::pipeline::observe::Observer;
use crate::pipeline::perceive::{demo_scene, label_frame};
use crate::pipeline::recorder::{Recorder, SAMPLE_HZ, arm_specs};
use crate::pipeline::select::Progress;
use crate::pipeline::synthesize::ROPE_TASK;
use crate::pipeline::transfer::{TestScene, Told, choose, home_and_judge, lay_out, see};
use crate::pipeline::viz::{Viz, WORLD_HZ, WorldLog};

/// Simulator ticks per wall-clock second.
pub const TICK_HZ: f64 = 60.0;
/// Camera frames per second sent to the screen (rendering takes about a third of their
/// period).
pub const CAMERA_HZ: f64 = 12.0;
/// The most simulated time one tick may advance, seconds: a slow tick slows the world
/// rather than making it jump.
const MAX_TICK_SECS: f64 = 0.1;
/// A single step of a paused playback, seconds (one recorded sample).
pub const SINGLE_STEP_SECS: f64 = 0.05;
/// Seconds a demo's playback runs on after its last sample, for the rope to settle.
const PLAYBACK_SETTLE_SECS: f64 = 1.0;
/// A motion that has not arrived after this long is given up (the arm is blocked).
const GOAL_TIMEOUT: Duration = Duration::from_secs(3);
/// Tool motion that counts as the arm having started to move, metres.
const MOVED_M: f64 = 5e-4;
/// A rope farther than this from where its scene laid it (at any point) is no longer
/// that scene, metres: a recording started then has no origin to rebuild.
const RELAID_M: f64 = 0.005;

/// What the thread needs besides its simulator.
pub struct Setup {
    /// The demo library.
    pub library: Library,
    /// The patch CNN that labels scenes.
    pub model: PatchNet,
    /// Selection and execution settings.
    pub config: TransferConfig,
    /// The Rerun stream.
    pub viz: Viz,
    /// The scene to start with.
    pub scene: TestScene,
}

struct Goal {
    arm: Arm,
    joints: Vec<f64>,
    /// The tool target of a jog (none for a move home).
    pose: Option<Isometry3<f64>>,
    jog: Option<Jog>,
    /// Where the tool was and when the jog was sent, until the arm is seen to move.
    started: Option<(Isometry3<f64>, Instant)>,
    since: Instant,
}

enum Rec {
    Idle,
    Active { recorder: Recorder, id: String, start_secs: f64, next_secs: f64, frames: usize, marks: usize },
    Stopped { writer: DemoWriter, elapsed_secs: f64, frames: usize },
}

struct Playback {
    title: String,
    trajectories: Vec<JointTrajectory>,
    settle_secs: f64,
    player: Player,
    /// The scene to rebuild for seeking back, and the arms' joints at the start.
    origin: Option<TestScene>,
    start: Vec<(Arm, Vec<f64>, bool)>,
    paused: bool,
    speed: f64,
    /// The fraction of a physics step that slowed ticks have not played yet.
    owed_steps: f64,
    /// A transfer's step, judged when the playback ends.
    judge: Option<RopeStep>,
}

/// The thread's state.
pub struct Worker<S: Simulator> {
    sim: S,
    setup: Setup,
    table: Table,
    updates: Sender<Update>,
    scene: TestScene,
    /// The rope's centre line as [`Worker::show`] laid it out.
    laid: Option<Vec<Point3<f64>>>,
    goal: Option<Goal>,
    rec: Rec,
    playback: Option<Playback>,
    world: WorldLog,
    next_world_secs: f64,
    next_camera: Instant,
}

/// The whole physics steps due when `steps` more are asked for with `owed` left over
/// from before, and what is owed then: a playback slower than one step a tick keeps pace.
fn due_steps(steps: f64, owed: f64) -> (usize, f64) {
    let due = steps + owed;
    let whole = due.floor();
    (whole as usize, due - whole)
}

/// Whether a rope now along `now` has moved from where it was laid along `laid`: some
/// point farther than [`RELAID_M`] from where it was (or a rope come or gone).
fn moved_since(laid: Option<&[Point3<f64>]>, now: Option<&[Point3<f64>]>) -> bool {
    match (laid, now) {
        (Some(laid), Some(now)) => {
            laid.len() != now.len() || laid.iter().zip(now).any(|(a, b)| (a - b).norm() > RELAID_M)
        }
        (laid, now) => laid.is_some() != now.is_some(),
    }
}

impl<S: Simulator> Worker<S> {
    /// The thread's state over `sim`; nothing runs yet.
    pub fn new(sim: S, setup: Setup, updates: Sender<Update>) -> Self {
        let world = setup.viz.world();
        let scene = setup.scene.clone();
        Self {
            sim,
            setup,
            table: Table::default(),
            updates,
            scene,
            laid: None,
            goal: None,
            rec: Rec::Idle,
            playback: None,
            world,
            next_world_secs: 0.0,
            next_camera: Instant::now(),
        }
    }

    /// Builds the first scene, then serves requests and ticks the world until
    /// [`Request::Quit`] or until the screen hangs up; then saves the Rerun recording.
    ///
    /// # Errors
    /// A Rerun recording that cannot be saved.
    pub fn run(mut self, requests: &Receiver<Request>) -> Result<()> {
        let built = self.show(&self.scene.clone());
        self.report(built);
        let tick = Duration::from_secs_f64(1.0 / TICK_HZ);
        let mut last = Instant::now();
        let mut next_tick = last + tick;
        loop {
            match requests.recv_timeout(next_tick.saturating_duration_since(Instant::now())) {
                Ok(Request::Quit) | Err(RecvTimeoutError::Disconnected) => break,
                Ok(request) => {
                    let handled = self.handle(request);
                    self.report(handled);
                    continue;
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
            let now = Instant::now();
            let ticked = self.tick(now - last);
            self.report(ticked);
            last = now;
            next_tick = (next_tick + tick).max(now);
        }
        // A recording in progress is dropped unfinished: its partial file stays for
        // `lfd demos recover`, as after a crash. The session's Rerun recording is saved.
        self.setup.viz.finish()
    }

    fn send(&self, update: Update) {
        // The screen has gone when this fails; the loop ends at the next receive.
        let _ = self.updates.send(update);
    }

    fn log(&self, level: Level, text: impl Into<String>) {
        self.send(Update::Log(level, text.into()));
    }

    fn report(&self, result: Result<()>) {
        if let Err(e) = result {
            self.log(Level::Error, chain_message(&e));
        }
    }

    fn handle(&mut self, request: Request) -> Result<()> {
        match request {
            Request::Jog { arm, jog, sent } => self.jog(arm, jog, sent),
            Request::Gripper(arm) => self.gripper(arm),
            Request::Home(arm) => {
                self.idle_only("move home")?;
                let joints = self.sim.pr2().home_near(arm, self.sim.torso_m(), &self.sim.arm_joints(arm)?)?;
                self.sim.command_arm(arm, &joints)?;
                self.goal = Some(Goal { arm, joints, pose: None, jog: None, started: None, since: Instant::now() });
                Ok(())
            }
            Request::Scene(scene) => {
                self.no_recording("build a new scene")?;
                self.stop_playback();
                self.show(&scene)
            }
            Request::StartRecording => self.on_recording(Self::start_recording),
            Request::Mark => self.on_recording(Self::mark),
            Request::StopRecording => self.on_recording(Self::stop_recording),
            Request::Save { task, step, notes } => self.on_recording(|w| w.save(&task, &step, &notes)),
            Request::Discard => self.on_recording(Self::discard),
            Request::Play(path) => self.play(&path),
            Request::Transfer { scene, no_prior } => {
                let started = self.transfer(&scene, no_prior);
                if let Err(e) = &started {
                    self.send(Update::TransferOutcome(chain_message(e), false));
                }
                started
            }
            Request::Playback(control) => self.control(control),
            Request::Quit => Ok(()),
        }
    }

    /// Refuses `what` while a playback or transfer drives the arms.
    fn idle_only(&self, what: &str) -> Result<()> {
        if self.playback.is_some() {
            bail!("cannot {what} during a playback: stop it first");
        }
        Ok(())
    }

    fn no_recording(&self, what: &str) -> Result<()> {
        match self.rec {
            Rec::Idle => Ok(()),
            Rec::Active { .. } => bail!("cannot {what} while recording: stop the recording first"),
            Rec::Stopped { .. } => bail!("cannot {what} with an unsaved recording: save or discard it first"),
        }
    }

    /// Rebuilds the world with `scene`.
    fn show(&mut self, scene: &TestScene) -> Result<()> {
        let origin = scene.describe();
        self.send(Update::Scene { origin: origin.clone(), building: true });
        self.goal = None;
        lay_out(&mut self.sim, scene).with_context(|| format!("building the scene {origin}"))?;
        self.scene = scene.clone();
        self.laid = self.sim.rope_centre_line()?;
        self.next_world_secs = self.sim.time_secs();
        self.send(Update::Scene { origin, building: false });
        self.publish()?;
        self.next_camera = Instant::now();
        Ok(())
    }

    fn jog(&mut self, arm: Arm, jog: Jog, sent: Instant) -> Result<()> {
        self.idle_only("jog")?;
        let now = tool_pose(&self.sim, arm)?;
        let (base, seed) = match &self.goal {
            Some(g) if g.arm == arm && g.jog == Some(jog) => {
                let target = g.pose.unwrap_or(now);
                if steps_ahead(&now, &target, &jog) > 1.0 {
                    // Coalesced: the arm is still more than a step from its target.
                    return Ok(());
                }
                (target, g.joints.clone())
            }
            _ => (now, self.sim.arm_joints(arm)?),
        };
        let target = jogged(&base, &jog);
        let joints = solve_tool_ik(&self.sim, arm, &target, &seed, &IkParams::default())
            .with_context(|| format!("{} arm: cannot jog there", arm.name()))?;
        self.sim.command_arm(arm, &joints)?;
        let started = match &self.goal {
            Some(g) if g.arm == arm && g.started.is_none() => None,
            _ => Some((now, sent)),
        };
        self.goal = Some(Goal { arm, joints, pose: Some(target), jog: Some(jog), started, since: Instant::now() });
        Ok(())
    }

    fn gripper(&mut self, arm: Arm) -> Result<()> {
        self.idle_only("use the gripper")?;
        if self.sim.gripper_opening(arm)? < CLOSED_BELOW_M {
            self.sim.command_gripper(arm, max_opening_m())?;
            self.log(Level::Info, format!("{} gripper opens", arm.name()));
        } else {
            let held = self.sim.close_gripper(arm)?;
            let what = held.map_or_else(|| "closes on nothing".into(), holding);
            self.log(Level::Info, format!("{} gripper {what}", arm.name()));
        }
        Ok(())
    }

    /// The scene the world still is, by name: none when it was laid from a stored scene,
    /// or when the rope has been moved since it was laid out (a playback that rebuilt the
    /// scene would replay the demo in another world).
    fn origin(&self) -> Result<Option<String>> {
        let now = self.sim.rope_centre_line()?;
        if moved_since(self.laid.as_deref(), now.as_deref())
            && let Some(name) = self.scene.name()
        {
            self.log(
                Level::Info,
                format!(
                    "the rope has moved since {name} was laid out: the recording names no scene, and a playback \
                     plays it in the scene as it is then"
                ),
            );
            return Ok(None);
        }
        Ok(self.scene.name())
    }

    fn start_recording(&mut self) -> Result<()> {
        self.no_recording("start a recording")?;
        self.idle_only("record")?;
        let frame = self.sim.capture()?;
        let labelled = label_frame(&frame, &self.table, &self.setup.model)?;
        let created_unix_ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
        let base = format!("teleop-{}", utc(created_unix_ns).replace([' ', ':'], "-"));
        let scene = demo_scene(&frame, &labelled);
        let origin = self.origin()?;
        let mut attempt = 0;
        let writer = loop {
            let id = if attempt == 0 { base.clone() } else { format!("{base}-{attempt}") };
            let info = DemoInfo {
                id,
                task: ROPE_TASK.into(),
                step: self.scene.step().number().to_string(),
                created_unix_ns,
                source: Source::Teleop,
                notes: String::new(),
                origin: origin.clone(),
            };
            match self.setup.library.record(info, scene.clone(), &arm_specs(self.sim.pr2())) {
                Err(DemoError::Exists { .. }) if attempt < 99 => attempt += 1,
                other => break other?,
            }
        };
        let id = writer.info().id.clone();
        let mut recorder = Recorder::new(writer);
        recorder.observe(&self.sim);
        let start_secs = self.sim.time_secs();
        self.rec = Rec::Active {
            recorder,
            id: id.clone(),
            start_secs,
            next_secs: start_secs + 1.0 / SAMPLE_HZ,
            frames: 1,
            marks: 0,
        };
        self.log(Level::Info, format!("recording {id}"));
        Ok(())
    }

    fn mark(&mut self) -> Result<()> {
        let Rec::Active { recorder, start_secs, marks, .. } = &mut self.rec else {
            bail!("nothing is being recorded: a mark starts a segment of a recording");
        };
        *marks += 1;
        let label = format!("segment {}", *marks + 1);
        recorder.mark(&self.sim, &label)?;
        let at = self.sim.time_secs() - *start_secs;
        self.log(Level::Info, format!("{label} starts at {at:.2} s"));
        Ok(())
    }

    fn stop_recording(&mut self) -> Result<()> {
        let Rec::Active { recorder, start_secs, frames, .. } = std::mem::replace(&mut self.rec, Rec::Idle) else {
            bail!("nothing is being recorded");
        };
        let writer = recorder.into_writer().context("the recording failed and was discarded")?;
        self.rec = Rec::Stopped { writer, elapsed_secs: self.sim.time_secs() - start_secs, frames };
        Ok(())
    }

    fn save(&mut self, task: &str, step: &str, notes: &str) -> Result<()> {
        let Rec::Stopped { mut writer, elapsed_secs, frames } = std::mem::replace(&mut self.rec, Rec::Idle) else {
            bail!("no stopped recording to save");
        };
        let info = writer.info().clone();
        if (info.task.as_str(), info.step.as_str(), info.notes.as_str()) != (task, step, notes)
            && let Err(e) = self.setup.library.amend(&mut writer, task, step, notes)
        {
            self.rec = Rec::Stopped { writer, elapsed_secs, frames };
            return Err(e).context("not saved: the recording waits");
        }
        let partial = writer.partial_path().to_path_buf();
        let path = writer.finish().with_context(|| {
            format!("not saved: what was recorded is left as {}, for recover (R in the library)", partial.display())
        })?;
        self.log(Level::Info, format!("saved {}", path.display()));
        self.send(Update::Saved(path));
        Ok(())
    }

    fn discard(&mut self) -> Result<()> {
        let Rec::Stopped { writer, .. } = std::mem::replace(&mut self.rec, Rec::Idle) else {
            bail!("no stopped recording to discard");
        };
        let id = writer.info().id.clone();
        writer.discard()?;
        self.log(Level::Info, format!("discarded {id}"));
        Ok(())
    }

    /// Performs a request on the recording, then tells the screen how the recording
    /// stands, whether the request succeeded or not (a failed amend leaves it stopped; a
    /// failed save leaves none, its file left for recovery; a failed stop leaves none).
    fn on_recording(&mut self, act: impl FnOnce(&mut Self) -> Result<()>) -> Result<()> {
        let done = act(self);
        self.publish_recording();
        done
    }

    fn publish_recording(&self) {
        let state = match &self.rec {
            Rec::Idle => Recording::Idle,
            Rec::Active { id, start_secs, frames, marks, .. } => Recording::Active {
                id: id.clone(),
                elapsed_secs: self.sim.time_secs() - start_secs,
                frames: *frames,
                marks: *marks,
            },
            Rec::Stopped { writer, elapsed_secs, frames } => Recording::Stopped {
                id: writer.info().id.clone(),
                task: writer.info().task.clone(),
                step: writer.info().step.clone(),
                elapsed_secs: *elapsed_secs,
                frames: *frames,
            },
        };
        self.send(Update::Recording(state));
    }

    fn play(&mut self, path: &Path) -> Result<()> {
        self.no_recording("play a demo")?;
        self.stop_playback();
        let demo = read_demo(path)?;
        let trajectories = recorded(&demo)?;
        let origin = match demo.info.origin.as_deref().map(TestScene::generated) {
            Some(Ok(scene)) => Some(scene),
            Some(Err(e)) => {
                self.log(
                    Level::Error,
                    format!("{}: origin: {}: playing in the scene as it is", path.display(), chain_message(&e)),
                );
                None
            }
            None => {
                self.log(Level::Info, format!("{}: no scene origin: playing in the scene as it is", demo.info.id));
                None
            }
        };
        if let Some(scene) = &origin {
            self.show(scene)?;
        }
        let start = demo
            .arms
            .iter()
            .filter_map(|t| Some((Arm::named(&t.arm)?, t.samples.first()?)))
            .map(|(arm, s)| (arm, s.joints.clone(), s.gripper_m < CLOSED_BELOW_M))
            .collect();
        self.start_playback(Playback {
            title: demo.info.id.clone(),
            player: Player::new(&self.sim, trajectories.clone(), PLAYBACK_SETTLE_SECS)?,
            trajectories,
            settle_secs: PLAYBACK_SETTLE_SECS,
            origin,
            start,
            paused: false,
            speed: 1.0,
            owed_steps: 0.0,
            judge: None,
        })
    }

    fn transfer(&mut self, scene: &TestScene, no_prior: bool) -> Result<()> {
        self.no_recording("run a transfer")?;
        self.stop_playback();
        self.send(Update::TransferProgress(Progress::Stage(format!(
            "building and labelling the test scene {}",
            scene.describe()
        ))));
        self.show(scene)?;
        let seen = see(&mut self.sim, Told::Step(scene.step()), &self.setup.model)?;
        self.setup.viz.scene(&seen.labelled);
        let updates = self.updates.clone();
        let chosen = choose(&self.sim, &seen, &self.setup.library, &self.setup.config, no_prior, &|p| {
            let _ = updates.send(Update::TransferProgress(p));
        })?;
        for refusal in &chosen.refused {
            self.log(Level::Info, refusal.clone());
        }
        let id = chosen.demo().info.id.clone();
        self.send(Update::Ranking(chosen.selection.ranking.clone(), id.clone()));
        chosen.show(&self.setup.viz);
        let start = Arm::BOTH.iter().map(|&a| Ok((a, self.sim.arm_joints(a)?, false))).collect::<Result<_>>()?;
        let trajectories = chosen.planned.trajectories;
        let settle_secs = self.setup.config.execution.settle_secs;
        self.start_playback(Playback {
            title: format!("transfer of {id}"),
            player: Player::new(&self.sim, trajectories.clone(), settle_secs)?,
            trajectories,
            settle_secs,
            origin: Some(scene.clone()),
            start,
            paused: false,
            speed: 1.0,
            owed_steps: 0.0,
            judge: Some(scene.step()),
        })
    }

    fn start_playback(&mut self, playback: Playback) -> Result<()> {
        for (arm, joints, closed) in &playback.start {
            self.sim.reset_arm(*arm, joints)?;
            if *closed {
                self.sim.close_gripper(*arm)?;
            } else {
                self.sim.command_gripper(*arm, max_opening_m())?;
            }
        }
        self.goal = None;
        self.log(Level::Info, format!("playing {}", playback.title));
        self.playback = Some(playback);
        self.publish_playback();
        Ok(())
    }

    fn stop_playback(&mut self) {
        if let Some(stopped) = self.playback.take() {
            self.publish_playback();
            if stopped.judge.is_some() {
                let text = format!("{} stopped before the end: not judged", stopped.title);
                self.send(Update::TransferOutcome(text, false));
            }
        }
    }

    fn publish_playback(&self) {
        self.send(Update::Playback(self.playback.as_ref().map(|p| PlaybackState {
            title: p.title.clone(),
            elapsed_secs: p.player.elapsed_secs(),
            duration_secs: p.player.duration_secs(),
            paused: p.paused,
            speed: p.speed,
        })));
    }

    fn control(&mut self, control: Control) -> Result<()> {
        let Some(playback) = &mut self.playback else { bail!("nothing is playing") };
        match control {
            Control::Pause => playback.paused = !playback.paused,
            Control::Faster => playback.speed = (playback.speed * 2.0).min(8.0),
            Control::Slower => playback.speed = (playback.speed / 2.0).max(0.125),
            Control::StepOnce => {
                playback.paused = true;
                let steps = (SINGLE_STEP_SECS / self.sim.time_step_secs()).round() as usize;
                self.advance_playback(steps)?;
            }
            Control::Seek(delta) => {
                let target = (playback.player.elapsed_secs() + delta).clamp(0.0, playback.player.duration_secs());
                if target < playback.player.elapsed_secs() {
                    self.rewind()?;
                }
                let Some(playback) = &self.playback else { return Ok(()) };
                let steps = ((target - playback.player.elapsed_secs()) / self.sim.time_step_secs()).round();
                self.advance_playback(steps.max(0.0) as usize)?;
            }
            Control::Stop => {
                let title = playback.title.clone();
                self.stop_playback();
                self.log(Level::Info, format!("stopped {title}"));
            }
        }
        self.publish_playback();
        Ok(())
    }

    /// Back to the playback's start: the scene rebuilt from its origin, the arms where
    /// they began.
    fn rewind(&mut self) -> Result<()> {
        let Some(mut playback) = self.playback.take() else { return Ok(()) };
        let Some(scene) = playback.origin.clone() else {
            let title = playback.title.clone();
            self.playback = Some(playback);
            bail!("cannot seek back in {title}: its scene cannot be rebuilt (no origin)");
        };
        self.show(&scene)?;
        playback.player = Player::new(&self.sim, playback.trajectories.clone(), playback.settle_secs)?;
        self.start_playback(playback)
    }

    /// Plays `steps` physics steps of the playback, finishing it at the end.
    fn advance_playback(&mut self, steps: usize) -> Result<()> {
        for _ in 0..steps {
            let Some(playback) = &mut self.playback else { return Ok(()) };
            if !playback.player.step(&mut self.sim)? {
                return self.finish_playback();
            }
            self.observe();
        }
        Ok(())
    }

    fn finish_playback(&mut self) -> Result<()> {
        let Some(playback) = self.playback.take() else { return Ok(()) };
        self.publish_playback();
        let Some(step) = playback.judge else {
            self.log(Level::Info, format!("{} played to the end", playback.title));
            return Ok(());
        };
        let o = home_and_judge(&mut self.sim, &playback.trajectories, step, &self.setup.viz)?;
        let empty = crate::pipeline::transfer::empty_grasps(playback.player.outcomes());
        let text = format!(
            "{}: rope `{}`, goal `{}`, knot determinant {}{}: {}",
            playback.title,
            o.pattern,
            o.goal,
            o.knot_determinant,
            if empty > 0 { format!(", {empty} empty grasps") } else { String::new() },
            if o.success { "SUCCESS" } else { "FAILURE" }
        );
        self.log(Level::Info, text.clone());
        self.send(Update::TransferOutcome(text, o.success));
        Ok(())
    }

    /// One tick: the world advances by `wall` (the playback by `wall` times its speed),
    /// then the screen hears of it.
    fn tick(&mut self, wall: Duration) -> Result<()> {
        let ticked = wall.as_secs_f64().min(MAX_TICK_SECS) / self.sim.time_step_secs();
        let steps = ticked.round() as usize;
        if let Some(playback) = &mut self.playback {
            if !playback.paused {
                let steps;
                (steps, playback.owed_steps) = due_steps(ticked * playback.speed, playback.owed_steps);
                self.advance_playback(steps)?;
                self.publish_playback();
            }
        } else {
            for _ in 0..steps {
                self.sim.step(1)?;
                self.observe();
            }
            self.follow_goal()?;
        }
        if matches!(self.rec, Rec::Active { .. }) {
            self.publish_recording();
        }
        self.publish()
    }

    /// Samples the world for the recording and the viewer when their times come.
    fn observe(&mut self) {
        let now = self.sim.time_secs();
        if let Rec::Active { recorder, next_secs, frames, .. } = &mut self.rec
            && now + 1e-9 >= *next_secs
        {
            recorder.observe(&self.sim);
            *next_secs += 1.0 / SAMPLE_HZ;
            *frames += 1;
        }
        if now + 1e-9 >= self.next_world_secs {
            self.world.observe(&self.sim);
            self.next_world_secs = now + 1.0 / WORLD_HZ;
        }
    }

    fn follow_goal(&mut self) -> Result<()> {
        let Some(goal) = &mut self.goal else { return Ok(()) };
        let mut moved = None;
        if let Some((from, sent)) = goal.started {
            let now = tool_pose(&self.sim, goal.arm)?;
            if (now.translation.vector - from.translation.vector).norm() > MOVED_M
                || now.rotation.angle_to(&from.rotation) > MOVED_M * 10.0
            {
                goal.started = None;
                moved = Some(sent.elapsed());
            }
        }
        let q = self.sim.arm_joints(goal.arm)?;
        let arrived = q.iter().zip(&goal.joints).all(|(a, b)| (a - b).abs() < MotionParams::default().arrived_rad);
        if arrived || goal.since.elapsed() > GOAL_TIMEOUT {
            self.goal = None;
        }
        if let Some(latency) = moved {
            self.send(Update::Moved(latency));
        }
        Ok(())
    }

    /// The robot's state, and the camera when its frame is due.
    fn publish(&mut self) -> Result<()> {
        let arm = |a: Arm| -> Result<ArmState> {
            Ok(ArmState {
                tool: tool_pose(&self.sim, a)?,
                gripper_m: self.sim.gripper_opening(a)?,
                held: self.sim.held(a),
                joints: self.sim.arm_joints(a)?,
            })
        };
        let state = RobotState { sim_secs: self.sim.time_secs(), arms: [arm(Arm::Left)?, arm(Arm::Right)?] };
        self.send(Update::Robot(Box::new(state)));
        let now = Instant::now();
        if now >= self.next_camera {
            // At a fixed rate: the next frame is due a period after this one was, not
            // after this one's rendering ends.
            self.next_camera = (self.next_camera + Duration::from_secs_f64(1.0 / CAMERA_HZ)).max(now);
            let frame = self.sim.capture()?;
            let (width, height) = (frame.intrinsics.width, frame.intrinsics.height);
            self.setup.viz.camera(width, height, &frame.rgb);
            self.send(Update::Camera(Arc::new(CameraImage { width, height, rgb: frame.rgb })));
        }
        Ok(())
    }
}

/// How many steps of `jog` the tool at `now` is from `target`.
fn steps_ahead(now: &Isometry3<f64>, target: &Isometry3<f64>, jog: &Jog) -> f64 {
    let step_m = nalgebra::Vector3::from(jog.translation_m).norm();
    let step_rad = nalgebra::Vector3::from(jog.rotation_rad).norm();
    let along = if step_m > 0.0 { (target.translation.vector - now.translation.vector).norm() / step_m } else { 0.0 };
    let about = if step_rad > 0.0 { target.rotation.angle_to(&now.rotation) / step_rad } else { 0.0 };
    along.max(about)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lfd_robot::teleop::JogFrame;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_playback_at_an_eighth_of_its_speed_plays_an_eighth_of_the_steps() {
        // Ticks of 4 physics steps at x0.125: half a step a tick.
        let (mut played, mut owed) = (0, 0.0);
        for _ in 0..8 {
            let steps;
            (steps, owed) = due_steps(4.0 * 0.125, owed);
            played += steps;
        }
        assert_eq!(played, 4);
        assert_eq!(due_steps(4.0 * 0.25, 0.0), (1, 0.0));
        assert_eq!(due_steps(4.0 * 8.0, 0.0), (32, 0.0));
    }

    #[test]
    fn a_rope_is_moved_once_any_point_strays_past_the_tolerance() {
        let laid: Vec<Point3<f64>> = (0..40).map(|i| Point3::new(0.5 + 0.025 * f64::from(i), 0.0, 0.7)).collect();
        let mut now = laid.clone();
        now[7].y += 0.9 * RELAID_M;
        assert!(!moved_since(Some(&laid), Some(&now)), "settling by less than the tolerance");
        now[7].y += 0.2 * RELAID_M;
        assert!(moved_since(Some(&laid), Some(&now)), "one point past it");
        assert!(moved_since(Some(&laid), Some(&laid[1..])));
        assert!(moved_since(Some(&laid), None) && moved_since(None, Some(&laid)));
        assert!(!moved_since(None, None), "no rope, nothing to move");
    }

    #[test]
    fn jogs_are_measured_in_steps_of_their_own_kind() {
        let now = Isometry3::identity();
        let push = Jog { translation_m: [0.01, 0.0, 0.0], rotation_rad: [0.0; 3], frame: JogFrame::World };
        let ahead = Isometry3::from_parts(Translation3::new(0.025, 0.0, 0.0), UnitQuaternion::identity());
        assert!((steps_ahead(&now, &ahead, &push) - 2.5).abs() < 1e-12);
        let turn = Jog { translation_m: [0.0; 3], rotation_rad: [0.0, 0.0, 0.1], frame: JogFrame::Tool };
        let turned =
            Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_scaled_axis(Vector3::z() * 0.05));
        assert!((steps_ahead(&now, &turned, &turn) - 0.5).abs() < 1e-9);
    }
}
