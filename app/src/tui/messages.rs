//! What the screen and the simulator's thread say to each other: requests one way,
//! updates the other.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use lfd_robot::pr2::Arm;
use lfd_robot::sim::Held;
use lfd_robot::teleop::Jog;
use nalgebra::Isometry3;

use crate::pipeline::select::{Progress, Ranked};
use crate::pipeline::transfer::TestScene;

/// What the screen asks of the simulator.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Jog `arm` by `jog`, asked at `sent`.
    Jog {
        /// The arm.
        arm: Arm,
        /// One step.
        jog: Jog,
        /// When the key was pressed.
        sent: Instant,
    },
    /// Open the gripper if closed, close it if open.
    Gripper(Arm),
    /// Move the arm home.
    Home(Arm),
    /// Rebuild the world with this scene.
    Scene(TestScene),
    /// Start recording a demo from the scene as it is now.
    StartRecording,
    /// Mark the start of a segment in the recording.
    Mark,
    /// Stop sampling; the recording waits to be saved or discarded.
    StopRecording,
    /// Save the stopped recording.
    Save {
        /// Task.
        task: String,
        /// Step.
        step: String,
        /// Notes.
        notes: String,
    },
    /// Discard the stopped recording.
    Discard,
    /// Play a demo file back.
    Play(PathBuf),
    /// Lay out a test scene, select a demo and play its warped trajectory.
    Transfer {
        /// The test scene.
        scene: TestScene,
        /// Without the appearance prior.
        no_prior: bool,
    },
    /// Control the playback.
    Playback(Control),
    /// Stop the thread (a recording in progress stays recoverable).
    Quit,
}

/// Playback controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Control {
    /// Pause or resume.
    Pause,
    /// Pause and advance one sample.
    StepOnce,
    /// Twice as fast.
    Faster,
    /// Half as fast.
    Slower,
    /// Seek by this many seconds.
    Seek(f64),
    /// Stop.
    Stop,
}

/// One arm as the simulator has it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// `world_from_tool`.
    pub tool: Isometry3<f64>,
    /// Gripper opening, metres.
    pub gripper_m: f64,
    /// What the gripper holds.
    pub held: Option<Held>,
    /// Joint positions, radians.
    pub joints: Vec<f64>,
}

/// The robot now.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Simulated seconds.
    pub sim_secs: f64,
    /// Left, then right.
    pub arms: [ArmState; 2],
}

/// A camera image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB, row-major from the top left.
    pub rgb: Vec<u8>,
}

/// What is being recorded.
#[derive(Debug, Clone, PartialEq)]
pub enum Recording {
    /// Nothing.
    Idle,
    /// Sampling.
    Active {
        /// The demo's id.
        id: String,
        /// Simulated seconds since the start.
        elapsed_secs: f64,
        /// Samples of each arm so far.
        frames: usize,
        /// Segment marks so far.
        marks: usize,
    },
    /// Stopped, waiting to be saved or discarded.
    Stopped {
        /// The demo's id.
        id: String,
        /// Its task (as it would be saved).
        task: String,
        /// Its step.
        step: String,
        /// Simulated seconds recorded.
        elapsed_secs: f64,
        /// Samples of each arm.
        frames: usize,
    },
}

/// A playback in progress.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaybackState {
    /// What plays: a demo's id, or the transfer of one.
    pub title: String,
    /// Seconds played.
    pub elapsed_secs: f64,
    /// Seconds in all.
    pub duration_secs: f64,
    /// Paused.
    pub paused: bool,
    /// Speed, times real time.
    pub speed: f64,
}

/// How serious a message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Information.
    Info,
    /// Something was refused or went wrong; the session goes on.
    Error,
}

/// What the simulator tells the screen.
#[derive(Debug, Clone, PartialEq)]
pub enum Update {
    /// The robot now.
    Robot(Box<RobotState>),
    /// A new camera image.
    Camera(Arc<CameraImage>),
    /// The world holds this scene, or is being rebuilt with it.
    Scene {
        /// The scene, as [`TestScene::describe`] names it.
        origin: String,
        /// Still being built.
        building: bool,
    },
    /// The recording's state.
    Recording(Recording),
    /// A demo was saved there.
    Saved(PathBuf),
    /// The playback's state; `None` when none runs.
    Playback(Option<PlaybackState>),
    /// A stage of the transfer, or a fit of the ranking.
    TransferProgress(Progress),
    /// The demos ranked for the test scene, and the one chosen.
    Ranking(Vec<Ranked>, String),
    /// The transfer has ended: its outcome (or why it failed or was stopped), and whether
    /// it reached the step's goal.
    TransferOutcome(String, bool),
    /// The arm began to move this long after the jog that started it was sent.
    Moved(Duration),
    /// A message for the log.
    Log(Level, String),
}

/// What a gripper holds, in words: `holds rope link 12`.
#[must_use]
pub fn holding(held: Held) -> String {
    match held {
        Held::RopeLink(k) => format!("holds rope link {k}"),
        Held::TowelNodes(n) => format!("holds {n} towel nodes"),
    }
}
