//! End-to-end tests of `lfd demos` on a library written through the demo library's API.

use std::path::Path;
use std::process::{Command, Output};

use lfd_demos::{ArmSample, ArmSpec, Camera, Cloud, DemoInfo, Library, Pose, Scene, Source};
use serde_json::Value;

fn lfd(library: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lfd"))
        .arg("demos")
        .args(args)
        .arg("--library")
        .arg(library)
        .output()
        .expect("running lfd")
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn record(library: &Library, id: &str, task: &str, samples: u64) {
    let scene = Scene {
        camera: Camera { width: 8, height: 6, fx: 5.0, fy: 5.0, cx: 3.5, cy: 2.5, world_from_camera: Pose::IDENTITY },
        rgb: (0..144).map(|i| i as u8).collect(),
        depth_m: vec![1.0; 48],
        cloud: Cloud {
            points: vec![[0.1, 0.2, 0.7], [0.3, 0.2, 0.7]],
            rgb: vec![[255, 0, 0], [0, 255, 0]],
            pixels: vec![[1, 1], [4, 3]],
            probabilities: Some((2, vec![0.9, 0.1, 0.2, 0.8])),
        },
    };
    let info = DemoInfo {
        id: id.into(),
        task: task.into(),
        step: "1".into(),
        created_unix_ns: 1_765_700_000_000_000_000,
        source: Source::Teleop,
        notes: "test".into(),
        origin: None,
    };
    let arms = [ArmSpec { arm: "left".into(), joint_names: vec!["a".into(), "b".into()] }];
    let mut w = library.record(info, scene, &arms).expect("recording");
    for k in 0..samples {
        let sample = ArmSample {
            time_ns: 1 + k * 100_000_000,
            world_from_tool: Pose::IDENTITY,
            gripper_m: if k < 5 { 0.08 } else { 0.01 },
            joints: vec![0.0, 1.0],
        };
        w.push("left", sample).expect("a sample");
    }
    w.finish().expect("finishing");
}

#[test]
fn list_show_export_rm_and_check_a_library() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path().join("lib"));
    record(&library, "rope-a", "rope-overhand", 10);
    record(&library, "towel-a", "towel-fold", 3);
    let root = library.root();

    let o = lfd(root, &["list", "--json"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let v: Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(v["demos"].as_array().unwrap().len(), 2);
    let o = lfd(root, &["list", "--task", "rope-overhand", "--json"]);
    let v: Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(v["demos"][0]["id"], "rope-a");
    assert!((v["demos"][0]["duration_s"].as_f64().unwrap() - 0.9).abs() < 1e-6);
    let (table, _) = text(&lfd(root, &["list"]));
    assert!(table.contains("rope-a") && table.contains("teleop") && table.contains("2025-12-14"), "{table}");

    let o = lfd(root, &["show", "rope-a", "--json"]);
    let v: Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(v["classes"], 2);
    assert_eq!(v["segments"].as_array().unwrap().len(), 2, "split where the gripper closed: {v}");

    let out = dir.path().join("export");
    let o = lfd(root, &["export", "rope-a", "--ply", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let ply = std::fs::read(out.join("rope-a.ply")).unwrap();
    let header =
        String::from_utf8_lossy(&ply[..ply.windows(10).position(|w| w == b"end_header").unwrap()]).into_owned();
    assert!(
        header.contains("element vertex 2") && header.contains("prob_1") && header.contains("property float u"),
        "{header}"
    );
    assert!(out.join("rope-a.png").is_file() && out.join("rope-a.json").is_file());
    // Exports never overwrite.
    assert_eq!(lfd(root, &["export", "rope-a", "--ply", out.to_str().unwrap()]).status.code(), Some(1));
    // A directory where a file goes is bad usage, found before anything is written.
    let blocked = dir.path().join("blocked");
    std::fs::create_dir_all(blocked.join("rope-a.png")).unwrap();
    let o = lfd(root, &["export", "rope-a", "--ply", blocked.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
    assert!(text(&o).1.contains("rope-a.png: a directory"), "{}", text(&o).1);
    assert!(!blocked.join("rope-a.ply").exists(), "nothing written beside it");

    assert!(lfd(root, &["check"]).status.success());
    let o = lfd(root, &["rm", "towel-a"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(root.join(".trash/towel-fold/1/towel-a.mcap").is_file());
    let o = lfd(root, &["show", "towel-a"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("no demo `towel-a`"));

    // A damaged file fails the check, naming it.
    let path = root.join("rope-overhand/1/rope-a.mcap");
    let mut bytes = std::fs::read(&path).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&path, bytes).unwrap();
    let o = lfd(root, &["check"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).0.contains("BAD") && text(&o).0.contains("rope-a.mcap"), "{}", text(&o).0);
}

#[test]
fn recover_never_overwrites_a_finished_demo() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    record(&library, "done", "rope-overhand", 4);
    let finished = std::fs::read(dir.path().join("rope-overhand/1/done.mcap")).unwrap();
    // An unfinished recording: the finished file cut after its data, before the summary.
    let cut = finished.len() * 3 / 4;
    std::fs::write(dir.path().join("rope-overhand/1/cut.mcap.partial"), &finished[..cut]).unwrap();
    let o = lfd(dir.path(), &["recover"]);
    let (stdout, stderr) = text(&o);
    // Its metadata says `done`, which exists: recovery refuses to overwrite it.
    assert_eq!(o.status.code(), Some(1), "{stdout}{stderr}");
    assert!(stdout.contains("exists"), "{stdout}");
    assert_eq!(std::fs::read(dir.path().join("rope-overhand/1/done.mcap")).unwrap(), finished);
    assert!(lfd(dir.path(), &["check"]).status.success());
}

#[test]
fn the_library_comes_from_the_flag_then_the_environment() {
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path().join("env-lib"));
    record(&library, "from-env", "rope-overhand", 2);
    let o = Command::new(env!("CARGO_BIN_EXE_lfd"))
        .args(["demos", "list", "--json"])
        .env("LFD_LIBRARY", library.root())
        .output()
        .unwrap();
    let v: Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(v["demos"][0]["id"], "from-env");
    let o = lfd(&dir.path().join("empty"), &["list"]);
    assert!(o.status.success() && text(&o).0.contains("no demos"));
}
