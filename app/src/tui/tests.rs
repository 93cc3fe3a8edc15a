//! Every screen driven by injected key events and simulator updates, drawn on ratatui's
//! `TestBackend` and compared with its snapshot (`app/src/tui/snapshots`).

use std::sync::Arc;

use lfd_demos::{ArmSample, Camera, Cloud, DemoInfo, Library, Pose, Scene, Source};
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::teleop::JogFrame;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};

use super::app::{App, AppEvent, Modal, Screen};
use super::keys::Keymap;
use super::messages::{ArmState, CameraImage, Control, Level, PlaybackState, Recording, Request, RobotState, Update};
use super::view::render;
use crate::pipeline::select::{Progress, Ranked};
use crate::pipeline::transfer::TestScene;

fn pr2() -> Pr2 {
    Pr2::builtin().unwrap()
}

fn press(app: &mut App, code: KeyCode) -> Vec<Request> {
    let modifiers = if matches!(code, KeyCode::Char(c) if c.is_ascii_uppercase()) {
        KeyModifiers::SHIFT
    } else {
        KeyModifiers::NONE
    };
    app.update(AppEvent::Key(KeyEvent::new(code, modifiers)))
}

fn typed(app: &mut App, text: &str) {
    for c in text.chars() {
        press(app, KeyCode::Char(c));
    }
}

fn draw(app: &App, columns: u16, rows: u16) -> String {
    let mut terminal = Terminal::new(TestBackend::new(columns, rows)).unwrap();
    terminal.draw(|f| render(app, &pr2(), f)).unwrap();
    terminal.backend().to_string()
}

/// The robot at home, 12.5 s into the simulation.
fn robot() -> RobotState {
    let pr2 = pr2();
    let arm = |a: Arm| {
        let joints = pr2.home_configuration(a, 0.2).unwrap();
        ArmState { tool: pr2.tool_pose(a, 0.2, &joints), gripper_m: 0.086, held: None, joints }
    };
    RobotState { sim_secs: 12.5, arms: [arm(Arm::Left), arm(Arm::Right)] }
}

/// A 32×24 gradient.
fn image() -> Arc<CameraImage> {
    let rgb = (0..24).flat_map(|y| (0..32).flat_map(move |x| [x as u8 * 8, y as u8 * 10, 128])).collect();
    Arc::new(CameraImage { width: 32, height: 24, rgb })
}

/// An app on a fresh library, its simulator up with the scene rope:1:3.
fn app(library: &Library) -> App {
    let mut app = App::new(library.clone(), Keymap::default(), (RopeStep::NoCrossing, 3));
    for update in [
        Update::Scene { origin: "rope:1:3".into(), building: false },
        Update::Robot(Box::new(robot())),
        Update::Camera(image()),
    ] {
        app.update(AppEvent::Sim(update));
    }
    app
}

/// A small demo in `library`, recorded at a fixed date.
fn demo(library: &Library, id: &str, step: &str, minutes: u64) {
    let info = DemoInfo {
        id: id.into(),
        task: "rope-overhand".into(),
        step: step.into(),
        created_unix_ns: 1_797_000_000_000_000_000 + minutes * 60_000_000_000,
        source: Source::Teleop,
        notes: format!("demo {id}"),
        origin: Some(format!("rope:{step}:{minutes}")),
    };
    let camera = Camera { width: 2, height: 2, fx: 1.0, fy: 1.0, cx: 1.0, cy: 1.0, world_from_camera: Pose::IDENTITY };
    let scene = Scene { camera, rgb: vec![0; 12], depth_m: vec![1.0; 4], cloud: Cloud::default() };
    let arms = crate::pipeline::recorder::arm_specs(&pr2());
    let mut writer = library.record(info, scene, &arms).unwrap();
    for k in 0..20u64 {
        for arm in &arms {
            let sample = ArmSample {
                time_ns: k * 50_000_000,
                world_from_tool: Pose::IDENTITY,
                gripper_m: 0.08,
                joints: vec![0.0; 7],
            };
            writer.push(&arm.arm, sample).unwrap();
        }
    }
    writer.finish().unwrap();
}

#[test]
fn record_screen_jogs_the_chosen_arm_in_the_chosen_frame() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    assert!(press(&mut app, KeyCode::Char('e')).is_empty());
    press(&mut app, KeyCode::Char(']'));
    press(&mut app, KeyCode::Char('t'));
    let requests = press(&mut app, KeyCode::Char('w'));
    let [Request::Jog { arm, jog, .. }] = &requests[..] else { panic!("{requests:?}") };
    assert_eq!(
        (*arm, jog.frame, jog.translation_m, jog.rotation_rad),
        (Arm::Left, JogFrame::Tool, [0.02, 0.0, 0.0], [0.0; 3])
    );
    let requests = press(&mut app, KeyCode::Char('l'));
    let [Request::Jog { jog, .. }] = &requests[..] else { panic!("{requests:?}") };
    assert!((jog.rotation_rad[2] + 10f64.to_radians()).abs() < 1e-12);
    assert_eq!(press(&mut app, KeyCode::Char('g')), vec![Request::Gripper(Arm::Left)]);
    assert_eq!(press(&mut app, KeyCode::Char(' ')), vec![Request::StartRecording]);
    app.update(AppEvent::Sim(Update::Recording(Recording::Active {
        id: "teleop-1".into(),
        elapsed_secs: 2.5,
        frames: 51,
        marks: 1,
    })));
    app.update(AppEvent::Sim(Update::Log(Level::Info, "recording teleop-1".into())));
    assert_eq!(press(&mut app, KeyCode::Char('m')), vec![Request::Mark]);
    insta::assert_snapshot!("record", draw(&app, 80, 24));
    assert_eq!(press(&mut app, KeyCode::Char(' ')), vec![Request::StopRecording]);
}

#[test]
fn a_stopped_recording_is_saved_with_task_step_and_notes() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    // Nothing to save or mark yet.
    assert!(press(&mut app, KeyCode::Enter).is_empty());
    assert!(app.log.back().is_some_and(|(l, t)| *l == Level::Error && t.contains("nothing to save")));
    assert!(press(&mut app, KeyCode::Char('m')).is_empty());
    let stopped = Recording::Stopped {
        id: "teleop-1".into(),
        task: "rope-overhand".into(),
        step: "1".into(),
        elapsed_secs: 4.0,
        frames: 81,
    };
    app.update(AppEvent::Sim(Update::Recording(stopped)));
    // A new recording must wait for this one.
    assert!(press(&mut app, KeyCode::Char(' ')).is_empty());
    press(&mut app, KeyCode::Enter);
    typed(&mut app, "loop, left end");
    press(&mut app, KeyCode::BackTab);
    press(&mut app, KeyCode::Backspace);
    typed(&mut app, "2");
    insta::assert_snapshot!("save_form", draw(&app, 80, 24));
    press(&mut app, KeyCode::Tab);
    let requests = press(&mut app, KeyCode::Enter);
    assert_eq!(
        requests,
        vec![Request::Save { task: "rope-overhand".into(), step: "2".into(), notes: "loop, left end".into() }]
    );
    assert_eq!(app.modal, None);
}

#[test]
fn quitting_with_an_unsaved_recording_asks_first() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    app.update(AppEvent::Sim(Update::Recording(Recording::Active {
        id: "teleop-1".into(),
        elapsed_secs: 1.0,
        frames: 21,
        marks: 0,
    })));
    assert!(press(&mut app, KeyCode::Char('q')).is_empty());
    assert_eq!((app.modal.clone(), app.quit), (Some(Modal::Quit), false));
    insta::assert_snapshot!("quit", draw(&app, 80, 24));
    press(&mut app, KeyCode::Char('n'));
    assert_eq!((app.modal.clone(), app.quit), (None, false));
    press(&mut app, KeyCode::Char('q'));
    assert_eq!(press(&mut app, KeyCode::Char('y')), vec![Request::StopRecording, Request::Discard]);
    assert!(app.quit);
    // Without a recording, quitting does not ask; SIGTERM never does.
    let mut idle = self::app(&Library::new(dir.path()));
    press(&mut idle, KeyCode::Char('q'));
    assert!(idle.quit);
}

#[test]
fn library_screen_lists_details_plays_and_deletes() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    demo(&library, "teleop-a", "1", 0);
    demo(&library, "teleop-b", "2", 5);
    demo(&library, "teleop-c", "1", 9);
    let mut app = app(&library);
    press(&mut app, KeyCode::Tab);
    assert_eq!(app.screen, Screen::Library);
    let ids: Vec<&str> = app.entries.iter().map(|e| e.info.id.as_str()).collect();
    assert_eq!(ids, ["teleop-a", "teleop-c", "teleop-b"], "by task, step, date");
    press(&mut app, KeyCode::Char('j'));
    press(&mut app, KeyCode::Enter);
    insta::assert_snapshot!("library", draw(&app, 80, 24));
    let requests = press(&mut app, KeyCode::Char('p'));
    assert_eq!(requests, vec![Request::Play(dir.path().join("rope-overhand/1/teleop-c.mcap"))]);
    press(&mut app, KeyCode::Char('d'));
    assert_eq!(app.modal, Some(Modal::Delete("teleop-c".into())));
    press(&mut app, KeyCode::Char('y'));
    assert_eq!(app.entries.len(), 2);
    assert!(dir.path().join(".trash/rope-overhand/1/teleop-c.mcap").is_file());
}

#[test]
fn playback_is_paused_stepped_sped_seeked_and_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    demo(&library, "teleop-a", "1", 0);
    let mut app = app(&library);
    press(&mut app, KeyCode::Tab);
    app.update(AppEvent::Sim(Update::Playback(Some(PlaybackState {
        title: "teleop-a".into(),
        elapsed_secs: 0.45,
        duration_secs: 1.95,
        paused: true,
        speed: 0.5,
    }))));
    insta::assert_snapshot!("playback", draw(&app, 80, 24));
    let controls: Vec<Request> = [
        KeyCode::Char(' '),
        KeyCode::Char('.'),
        KeyCode::Char('+'),
        KeyCode::Char('-'),
        KeyCode::Left,
        KeyCode::Right,
        KeyCode::Char('x'),
    ]
    .into_iter()
    .flat_map(|k| press(&mut app, k))
    .collect();
    let expected = [
        Control::Pause,
        Control::StepOnce,
        Control::Faster,
        Control::Slower,
        Control::Seek(-1.0),
        Control::Seek(1.0),
        Control::Stop,
    ];
    assert_eq!(controls, expected.map(Request::Playback).to_vec());
    // The library's own keys still work under the playback's.
    assert!(press(&mut app, KeyCode::Char('j')).is_empty());
}

#[test]
fn transfer_screen_runs_and_shows_ranking_and_outcome() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    press(&mut app, KeyCode::BackTab);
    assert_eq!(app.screen, Screen::Transfer);
    press(&mut app, KeyCode::Char('1'));
    press(&mut app, KeyCode::Char('a'));
    let scene = TestScene::Generate { step: RopeStep::Loop, seed: 3 };
    assert_eq!(press(&mut app, KeyCode::Enter), vec![Request::Transfer { scene, no_prior: true }]);
    assert!(app.transfer.running);
    assert!(press(&mut app, KeyCode::Enter).is_empty(), "one transfer at a time");
    let ranked = |id: &str, score: f64| Ranked {
        id: id.into(),
        step: "2".into(),
        score,
        bending: score * 0.8,
        appearance: Some(score * 0.2),
        histogram: None,
        exact: true,
    };
    let screened = |id: &str, score: f64| Ranked { exact: false, ..ranked(id, score) };
    // The ranking fills in as the fits end: screening estimates of all four, then the
    // exact fits of the best two, which go first and replace their estimates.
    for p in [
        Progress::Stage("registering 4 demos of step 2".into()),
        Progress::Ranking { screened: 4, exact: 2 },
        Progress::Scored(screened("rope-step2-seed9", 0.30)),
        Progress::Scored(screened("rope-step2-seed7", 0.10)),
        Progress::Scored(screened("rope-step2-seed4", 0.90)),
    ] {
        app.update(AppEvent::Sim(Update::TransferProgress(p)));
    }
    let ids = |app: &App| app.transfer.ranking.iter().map(|r| r.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&app), ["rope-step2-seed7", "rope-step2-seed9", "rope-step2-seed4"]);
    insta::assert_snapshot!("transfer_ranking", draw(&app, 80, 24));
    for p in [
        Progress::Scored(screened("rope-step2-seed5", 0.50)),
        Progress::Scored(ranked("rope-step2-seed9", 0.31)),
        Progress::Scored(ranked("rope-step2-seed7", 0.12)),
    ] {
        app.update(AppEvent::Sim(Update::TransferProgress(p)));
    }
    assert_eq!(ids(&app), ["rope-step2-seed7", "rope-step2-seed9", "rope-step2-seed5", "rope-step2-seed4"]);
    assert_eq!(app.transfer.scoring.map(|s| s.done()), Some((6, 6)));
    for update in [
        Update::TransferProgress(Progress::Stage("ranked 4 demos in 0.04 s".into())),
        Update::Ranking(
            vec![ranked("rope-step2-seed7", 0.12), ranked("rope-step2-seed9", 0.31)],
            "rope-step2-seed7".into(),
        ),
        Update::TransferOutcome("transfer of rope-step2-seed7: rope `OUUO`, goal `OUUO`: SUCCESS".into(), true),
    ] {
        app.update(AppEvent::Sim(update));
    }
    assert!(!app.transfer.running);
    insta::assert_snapshot!("transfer", draw(&app, 80, 24));
}

#[test]
fn a_test_scene_is_picked_by_name_and_a_bad_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    press(&mut app, KeyCode::BackTab);
    press(&mut app, KeyCode::Char('s'));
    assert_eq!(app.modal, Some(Modal::Scene("rope:1:3".into())));
    for _ in 0..8 {
        press(&mut app, KeyCode::Backspace);
    }
    typed(&mut app, "rope:3:42");
    insta::assert_snapshot!("pick_scene", draw(&app, 80, 24));
    let picked = TestScene::Generate { step: RopeStep::ReadyToPull, seed: 42 };
    assert_eq!(press(&mut app, KeyCode::Enter), vec![Request::Scene(picked.clone())]);
    assert_eq!((app.modal.clone(), app.transfer.scene.clone()), (None, picked.clone()));
    // A name that is neither a scene nor a directory changes nothing and says why.
    press(&mut app, KeyCode::Char('s'));
    typed(&mut app, "x");
    assert!(press(&mut app, KeyCode::Enter).is_empty());
    assert_eq!(app.transfer.scene, picked);
    assert!(app.log.back().is_some_and(|(l, t)| *l == Level::Error && t.contains("test scene `rope:3:42x`")));
    // A directory that is not a stored scene is refused too.
    press(&mut app, KeyCode::Char('s'));
    for _ in 0..9 {
        press(&mut app, KeyCode::Backspace);
    }
    typed(&mut app, dir.path().to_str().unwrap());
    assert!(press(&mut app, KeyCode::Enter).is_empty());
    assert!(app.log.back().is_some_and(|(l, t)| *l == Level::Error && t.contains(dir.path().to_str().unwrap())));
}

#[test]
fn a_small_terminal_gets_a_message_and_a_lost_simulator_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app(&Library::new(dir.path()));
    insta::assert_snapshot!("too_small", draw(&app, 60, 20));
    // A question asked while the screen is too small is asked in the message.
    app.modal = Some(Modal::Quit);
    let drawn = draw(&app, 60, 20);
    assert!(drawn.contains("Unsaved recording.") && drawn.contains("discard it? y yes, n no"), "{drawn}");
    app.modal = None;
    app.update(AppEvent::SimGone);
    assert!(app.log.back().is_some_and(|(l, t)| *l == Level::Error && t.contains("simulator has stopped")));
    app.update(AppEvent::Terminate);
    assert!(app.quit);
}
