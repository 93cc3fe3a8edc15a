//! The recorder's state and `update`: every key press and every word from the simulator
//! arrives as one [`AppEvent`], changes the state, and may ask the simulator for work.
//! Drawing only reads the state (`view`).

use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use lfd_demos::{Entry, Library};
use lfd_robot::pr2::Arm;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::teleop::{Jog, JogFrame};
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::keys::{Action, JogAxis, Keymap, Scope};
use super::messages::{CameraImage, Control, Level, PlaybackState, Recording, Request, RobotState, Update};
use crate::cli_error::chain_message;
use crate::pipeline::select::{Progress, Ranked};
use crate::pipeline::transfer::{TestScene, test_scene};

/// Jog step sizes: translation (metres) and rotation (degrees), smallest first.
pub const STEPS: [(f64, f64); 5] = [(0.002, 1.0), (0.005, 2.5), (0.01, 5.0), (0.02, 10.0), (0.05, 20.0)];
/// Messages kept in the log.
const LOG_LINES: usize = 200;

/// The screens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
    /// Teleoperate and record.
    Record,
    /// Browse and play back.
    Library,
    /// Select a demo for a test scene and execute it.
    Transfer,
}

impl Screen {
    /// All, in tab order.
    pub const ALL: [Screen; 3] = [Screen::Record, Screen::Library, Screen::Transfer];

    /// Its tab's title.
    #[must_use]
    pub fn title(self) -> &'static str {
        match self {
            Screen::Record => "Record",
            Screen::Library => "Library",
            Screen::Transfer => "Transfer",
        }
    }
}

/// Everything that can happen to the recorder.
#[derive(Debug, Clone, PartialEq)]
pub enum AppEvent {
    /// A key was pressed (or repeats while held).
    Key(KeyEvent),
    /// The simulator says something.
    Sim(Update),
    /// The simulator's thread has stopped.
    SimGone,
    /// The process was asked to end (SIGTERM, SIGHUP).
    Terminate,
}

/// The save form's fields.
pub const FORM_FIELDS: [&str; 3] = ["task", "step", "notes"];

/// A dialog over the screen, which takes the keys while it is open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Modal {
    /// Save the stopped recording: task, step and notes, and the field being edited.
    Save {
        /// The fields' text.
        fields: [String; 3],
        /// The field being edited.
        focus: usize,
    },
    /// Discard the stopped recording?
    Discard,
    /// Move this demo to the trash?
    Delete(String),
    /// Quit, losing the unsaved recording?
    Quit,
    /// Pick a test scene: the text typed so far.
    Scene(String),
}

/// The transfer screen's state.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferView {
    /// The test scene.
    pub scene: TestScene,
    /// Without the appearance prior.
    pub no_prior: bool,
    /// Stages so far.
    pub progress: Vec<String>,
    /// The ranking's fits so far, once it has begun.
    pub scoring: Option<Scoring>,
    /// The ranking, best first: while it fills in, the exact fits first and then the
    /// screening estimates, each by score.
    pub ranking: Vec<Ranked>,
    /// The demo chosen.
    pub chosen: Option<String>,
    /// The outcome and whether it succeeded.
    pub outcome: Option<(String, bool)>,
    /// A transfer is under way.
    pub running: bool,
}

impl TransferView {
    fn heard(&mut self, progress: Progress) {
        match progress {
            Progress::Stage(text) => self.progress.push(text),
            Progress::Ranking { screened, exact } => {
                self.scoring = Some(Scoring { screen: screened, exact, screened: 0, registered: 0 });
                self.ranking.clear();
            }
            Progress::Scored(ranked) => {
                if let Some(s) = &mut self.scoring {
                    if ranked.exact { s.registered += 1 } else { s.screened += 1 }
                }
                if ranked.exact {
                    self.ranking.retain(|r| r.id != ranked.id);
                }
                let at = self.ranking.partition_point(|r| (!r.exact, r.score) <= (!ranked.exact, ranked.score));
                self.ranking.insert(at, ranked);
            }
        }
    }
}

/// How far the ranking has come.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scoring {
    /// Demos to screen (none when every one is registered exactly).
    pub screen: usize,
    /// Demos to register exactly.
    pub exact: usize,
    /// Screening fits done.
    pub screened: usize,
    /// Exact fits done.
    pub registered: usize,
}

impl Scoring {
    /// The fits done, of all the ranking makes.
    #[must_use]
    pub fn done(&self) -> (usize, usize) {
        (self.screened + self.registered, self.screen + self.exact)
    }
}

/// The recorder's state.
// Its flags are independent of each other (colour depth, a pane shown, the simulator
// gone, time to quit): no state machine joins them.
#[allow(clippy::struct_excessive_bools)]
pub struct App {
    /// The screen shown.
    pub screen: Screen,
    /// Key bindings.
    pub keys: Keymap,
    /// The demo library.
    pub library: Library,
    /// Colours as 24-bit RGB (else the 256-colour palette).
    pub truecolor: bool,
    /// The robot, as last heard.
    pub robot: Option<Box<RobotState>>,
    /// The head camera's last image.
    pub camera: Option<Arc<CameraImage>>,
    /// The scene (`rope:STEP:SEED`) and whether it is still being built.
    pub scene: Option<(String, bool)>,
    /// The step and seed of the record screen's scenes.
    pub scene_choice: (RopeStep, u64),
    /// The arm the keys drive.
    pub arm: Arm,
    /// The frame jogs are in.
    pub frame: JogFrame,
    /// Index into [`STEPS`].
    pub step_index: usize,
    /// The recording.
    pub recording: Recording,
    /// The playback.
    pub playback: Option<PlaybackState>,
    /// The library's demos, by task, step and date.
    pub entries: Vec<Entry>,
    /// Files in the library that are not readable demos.
    pub unreadable: usize,
    /// Recordings cut short, waiting for recovery.
    pub partials: usize,
    /// The selected entry.
    pub selected: usize,
    /// The selected demo's details are shown.
    pub details: bool,
    /// The transfer screen.
    pub transfer: TransferView,
    /// Messages, oldest first.
    pub log: VecDeque<(Level, String)>,
    /// The open dialog.
    pub modal: Option<Modal>,
    /// Redraws per second, as measured by the terminal loop.
    pub fps: Option<f64>,
    /// Key press to arm motion, last measured.
    pub latency: Option<Duration>,
    /// The simulator's thread has stopped.
    pub sim_gone: bool,
    /// Time to leave.
    pub quit: bool,
}

impl App {
    /// A recorder on `library` with `keys`, its screens on the scene `rope:STEP:SEED`.
    #[must_use]
    pub fn new(library: Library, keys: Keymap, scene: (RopeStep, u64)) -> Self {
        let mut app = Self {
            screen: Screen::Record,
            keys,
            library,
            truecolor: true,
            robot: None,
            camera: None,
            scene: None,
            scene_choice: scene,
            arm: Arm::Right,
            frame: JogFrame::World,
            step_index: 2,
            recording: Recording::Idle,
            playback: None,
            entries: Vec::new(),
            unreadable: 0,
            partials: 0,
            selected: 0,
            details: false,
            transfer: TransferView {
                scene: TestScene::Generate { step: scene.0, seed: scene.1 },
                no_prior: false,
                progress: Vec::new(),
                scoring: None,
                ranking: Vec::new(),
                chosen: None,
                outcome: None,
                running: false,
            },
            log: VecDeque::new(),
            modal: None,
            fps: None,
            latency: None,
            sim_gone: false,
            quit: false,
        };
        app.refresh_library();
        app
    }

    /// Whether a recording would be lost by quitting now.
    #[must_use]
    pub fn unsaved(&self) -> bool {
        !matches!(self.recording, Recording::Idle)
    }

    /// Handles one event; returns what the simulator is asked to do.
    pub fn update(&mut self, event: AppEvent) -> Vec<Request> {
        match event {
            AppEvent::Key(key) => self.key(&key),
            AppEvent::Sim(update) => {
                self.heard(update);
                Vec::new()
            }
            AppEvent::SimGone => {
                if !self.sim_gone {
                    self.sim_gone = true;
                    self.say(Level::Error, "the simulator has stopped: saved demos are safe; quit with q".into());
                }
                Vec::new()
            }
            AppEvent::Terminate => {
                self.quit = true;
                Vec::new()
            }
        }
    }

    /// Adds a message to the log.
    pub fn say(&mut self, level: Level, text: String) {
        self.log.push_back((level, text));
        while self.log.len() > LOG_LINES {
            self.log.pop_front();
        }
    }

    /// Reads the library's index again (after a save, delete or recovery).
    pub fn refresh_library(&mut self) {
        let (mut entries, unreadable) = self.library.entries();
        entries.sort_by(Entry::listing_order);
        self.entries = entries;
        self.unreadable = unreadable.len();
        self.partials = self.library.partial_files().len();
        self.selected = self.selected.min(self.entries.len().saturating_sub(1));
    }

    fn heard(&mut self, update: Update) {
        match update {
            Update::Robot(state) => self.robot = Some(state),
            Update::Camera(image) => self.camera = Some(image),
            Update::Scene { origin, building } => self.scene = Some((origin, building)),
            Update::Recording(state) => self.recording = state,
            Update::Saved(_) => self.refresh_library(),
            Update::Playback(state) => self.playback = state,
            Update::TransferProgress(progress) => self.transfer.heard(progress),
            Update::Ranking(ranking, chosen) => {
                self.transfer.ranking = ranking;
                self.transfer.chosen = Some(chosen);
            }
            Update::TransferOutcome(text, success) => {
                self.transfer.outcome = Some((text, success));
                self.transfer.running = false;
            }
            Update::Moved(latency) => self.latency = Some(latency),
            Update::Log(level, text) => self.say(level, text),
        }
    }

    fn scopes(&self) -> Vec<Scope> {
        let screen = match self.screen {
            Screen::Record => Scope::Record,
            Screen::Library => Scope::Library,
            Screen::Transfer => Scope::Transfer,
        };
        if self.playback.is_some() && self.screen != Screen::Record {
            vec![Scope::Playback, screen]
        } else {
            vec![screen]
        }
    }

    fn key(&mut self, key: &KeyEvent) -> Vec<Request> {
        if let Some(modal) = self.modal.take() {
            return self.modal_key(modal, key);
        }
        let Some(action) = self.keys.action(&self.scopes(), key) else { return Vec::new() };
        self.act(action)
    }

    fn modal_key(&mut self, modal: Modal, key: &KeyEvent) -> Vec<Request> {
        let yes = matches!(key.code, KeyCode::Char('y' | 'Y'));
        match modal {
            Modal::Save { mut fields, mut focus } => match key.code {
                KeyCode::Esc => self.say(Level::Info, "not saved: the recording waits (enter saves it)".into()),
                KeyCode::Enter if focus + 1 == FORM_FIELDS.len() => {
                    let [task, step, notes] = fields;
                    return vec![Request::Save { task, step, notes }];
                }
                KeyCode::Enter | KeyCode::Tab | KeyCode::Down => {
                    focus = (focus + 1) % FORM_FIELDS.len();
                    self.modal = Some(Modal::Save { fields, focus });
                }
                KeyCode::BackTab | KeyCode::Up => {
                    focus = (focus + FORM_FIELDS.len() - 1) % FORM_FIELDS.len();
                    self.modal = Some(Modal::Save { fields, focus });
                }
                _ => {
                    edit(&mut fields[focus], key);
                    self.modal = Some(Modal::Save { fields, focus });
                }
            },
            Modal::Scene(mut text) => match key.code {
                KeyCode::Esc => {}
                KeyCode::Enter => return self.pick_scene(&text),
                _ => {
                    edit(&mut text, key);
                    self.modal = Some(Modal::Scene(text));
                }
            },
            Modal::Discard if yes => return vec![Request::Discard],
            Modal::Delete(id) if yes => {
                match self.library.remove(&id) {
                    Ok(to) => self.say(Level::Info, format!("moved {id} to {}", to.display())),
                    Err(e) => self.say(Level::Error, format!("deleting {id}: {e}")),
                }
                self.refresh_library();
            }
            Modal::Quit if yes => {
                self.quit = true;
                return match self.recording {
                    Recording::Active { .. } => vec![Request::StopRecording, Request::Discard],
                    Recording::Stopped { .. } => vec![Request::Discard],
                    Recording::Idle => Vec::new(),
                };
            }
            Modal::Discard | Modal::Delete(_) | Modal::Quit => {}
        }
        Vec::new()
    }

    fn act(&mut self, action: Action) -> Vec<Request> {
        let one = |r: Request| vec![r];
        match action {
            Action::Quit => {
                if self.unsaved() {
                    self.modal = Some(Modal::Quit);
                } else {
                    self.quit = true;
                }
            }
            Action::NextScreen | Action::PreviousScreen => {
                let k = Screen::ALL.iter().position(|s| *s == self.screen).unwrap_or(0);
                let n = Screen::ALL.len();
                self.screen = Screen::ALL[if action == Action::NextScreen { (k + 1) % n } else { (k + n - 1) % n }];
                if self.screen == Screen::Library {
                    self.refresh_library();
                }
            }
            Action::Jog(axis) => return one(self.jog(axis)),
            Action::ToggleFrame => {
                self.frame = if self.frame == JogFrame::World { JogFrame::Tool } else { JogFrame::World };
            }
            Action::StepUp => self.step_index = (self.step_index + 1).min(STEPS.len() - 1),
            Action::StepDown => self.step_index = self.step_index.saturating_sub(1),
            Action::Gripper => return one(Request::Gripper(self.arm)),
            Action::SwitchArm => self.arm = self.arm.other(),
            Action::Home => return one(Request::Home(self.arm)),
            Action::Record => match self.recording {
                Recording::Idle => return one(Request::StartRecording),
                Recording::Active { .. } => return one(Request::StopRecording),
                Recording::Stopped { .. } => self.say(
                    Level::Error,
                    format!(
                        "the last recording is not saved: {} saves it, {} discards it",
                        self.keys.key_of(Scope::Record, Action::Save),
                        self.keys.key_of(Scope::Record, Action::Discard)
                    ),
                ),
            },
            Action::Mark => match self.recording {
                Recording::Active { .. } => return one(Request::Mark),
                _ => self.say(Level::Error, "nothing is being recorded: a mark starts a segment of a recording".into()),
            },
            Action::Save => match &self.recording {
                Recording::Stopped { task, step, .. } => {
                    self.modal = Some(Modal::Save { fields: [task.clone(), step.clone(), String::new()], focus: 2 });
                }
                _ => self.say(Level::Error, "nothing to save: record a demo and stop it first".into()),
            },
            Action::Discard => match self.recording {
                Recording::Stopped { .. } => self.modal = Some(Modal::Discard),
                _ => self.say(Level::Error, "nothing to discard: no stopped recording".into()),
            },
            Action::ResetScene => return one(self.record_scene()),
            Action::RandomScene => {
                self.scene_choice.1 = fresh_seed(self.scene_choice.1);
                return one(self.record_scene());
            }
            Action::SceneStep => {
                if self.screen == Screen::Transfer {
                    let t = &mut self.transfer;
                    t.scene = TestScene::Generate { step: t.scene.step().next(), seed: seed_of(&t.scene) };
                } else {
                    self.scene_choice.0 = self.scene_choice.0.next();
                    return one(self.record_scene());
                }
            }
            Action::Up => self.selected = self.selected.saturating_sub(1),
            Action::Down => self.selected = (self.selected + 1).min(self.entries.len().saturating_sub(1)),
            Action::Details => self.details = !self.details,
            Action::Play => match self.entries.get(self.selected) {
                Some(entry) => return one(Request::Play(self.library.absolute(entry))),
                None => self.say(Level::Error, "the library is empty: nothing to play".into()),
            },
            Action::Delete => match self.entries.get(self.selected) {
                Some(entry) => self.modal = Some(Modal::Delete(entry.info.id.clone())),
                None => self.say(Level::Error, "the library is empty: nothing to delete".into()),
            },
            Action::Recover => self.recover(),
            Action::NewTestScene => {
                let t = &mut self.transfer;
                t.scene = TestScene::Generate { step: t.scene.step(), seed: fresh_seed(seed_of(&t.scene)) };
                return one(Request::Scene(t.scene.clone()));
            }
            Action::PickScene => {
                let text = self.transfer.scene.name().unwrap_or_default();
                self.modal = Some(Modal::Scene(text));
            }
            Action::RunTransfer => {
                if self.transfer.running {
                    self.say(Level::Error, "a transfer is under way".into());
                    return Vec::new();
                }
                let t = &mut self.transfer;
                (t.progress, t.scoring, t.ranking) = (Vec::new(), None, Vec::new());
                (t.chosen, t.outcome, t.running) = (None, None, true);
                return one(Request::Transfer { scene: t.scene.clone(), no_prior: t.no_prior });
            }
            Action::TogglePrior => self.transfer.no_prior = !self.transfer.no_prior,
            Action::Pause => return one(Request::Playback(Control::Pause)),
            Action::StepOnce => return one(Request::Playback(Control::StepOnce)),
            Action::Faster => return one(Request::Playback(Control::Faster)),
            Action::Slower => return one(Request::Playback(Control::Slower)),
            Action::SeekBack => return one(Request::Playback(Control::Seek(-1.0))),
            Action::SeekForward => return one(Request::Playback(Control::Seek(1.0))),
            Action::Stop => return one(Request::Playback(Control::Stop)),
        }
        Vec::new()
    }

    /// The record screen's chosen scene, to build.
    fn record_scene(&self) -> Request {
        let (step, seed) = self.scene_choice;
        Request::Scene(TestScene::Generate { step, seed })
    }

    /// The test scene named by `text`: a directory written by `lfd scene generate`, or
    /// `rope:STEP:SEED`.
    fn pick_scene(&mut self, text: &str) -> Vec<Request> {
        let text = text.trim();
        let picked =
            if Path::new(text).is_dir() { test_scene(Some(Path::new(text)), None) } else { TestScene::generated(text) };
        match picked {
            Ok(scene) => {
                self.transfer.scene = scene.clone();
                vec![Request::Scene(scene)]
            }
            Err(e) => {
                self.say(
                    Level::Error,
                    format!("test scene `{text}`: {} (or a directory from `lfd scene generate`)", chain_message(&e)),
                );
                Vec::new()
            }
        }
    }

    fn jog(&self, axis: JogAxis) -> Request {
        let (metres, degrees) = STEPS[self.step_index];
        let mut jog = Jog { translation_m: [0.0; 3], rotation_rad: [0.0; 3], frame: self.frame };
        let sign = f64::from(axis.sign);
        if axis.rotate {
            jog.rotation_rad[axis.axis] = sign * degrees.to_radians();
        } else {
            jog.translation_m[axis.axis] = sign * metres;
        }
        Request::Jog { arm: self.arm, jog, sent: Instant::now() }
    }

    fn recover(&mut self) {
        let results = self.library.recover_all();
        if results.is_empty() {
            self.say(Level::Info, "no recordings were cut short".into());
        }
        for (partial, result) in results {
            match result {
                Ok(r) => self.say(Level::Info, format!("recovered {} ({} samples)", r.path.display(), r.samples)),
                Err(e) => self.say(Level::Error, format!("{}: {e}", partial.display())),
            }
        }
        self.refresh_library();
    }
}

/// Edits a text field with a key: characters add, backspace removes; chords with ctrl
/// or alt type nothing.
fn edit(text: &mut String, key: &KeyEvent) {
    match key.code {
        KeyCode::Backspace => {
            text.pop();
        }
        KeyCode::Char(c) if !c.is_control() && !key.modifiers.intersects(KeyModifiers::CONTROL | KeyModifiers::ALT) => {
            text.push(c);
        }
        _ => {}
    }
}

/// A generated scene's seed; 0 for a laid one.
fn seed_of(scene: &TestScene) -> u64 {
    match scene {
        TestScene::Generate { seed, .. } => *seed,
        TestScene::Laid { .. } => 0,
    }
}

/// A seed unlike `previous`, from the clock.
fn fresh_seed(previous: u64) -> u64 {
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    let seed = u64::from(nanos % 1_000_000);
    if seed == previous { seed + 1 } else { seed }
}
