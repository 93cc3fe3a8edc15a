//! Demo files open with tools that are not ours: python-mcap (with the protobuf decoder)
//! decodes every channel, `rerun mcap check` accepts the file, and Rerun converts it to a
//! recording that `rerun rrd verify` accepts. The tools come from the project's `.venv`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn venv_bin(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin").join(name)
}

fn run(program: &Path, args: &[&str]) -> (bool, String) {
    let out = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e} (run `make setup`)", program.display()));
    (out.status.success(), format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)))
}

fn demo_file(dir: &Path) -> PathBuf {
    common::write(&dir.join("demo-7.mcap"), &common::demo(7, 32, 24, 300, 3, 30)).expect("writing the demo")
}

#[test]
fn python_mcap_decodes_every_channel() {
    let dir = tempfile::tempdir().unwrap();
    let path = demo_file(dir.path());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/tools/decode_demo.py");
    let (ok, out) = run(&venv_bin("python"), &[script.to_str().unwrap(), path.to_str().unwrap()]);
    assert!(ok, "{out}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["metadata"]["lfd.demo"]["id"], "demo-7");
    let topics = v["topics"].as_object().unwrap();
    assert_eq!(topics.len(), 9, "{topics:?}");
    assert_eq!(topics["/scene/cloud"]["schema"], "foxglove.PointCloud");
    assert!(topics["/scene/cloud"]["fields"].as_array().unwrap().iter().any(|f| f == "point_stride"));
    assert_eq!(topics["/left/tool"]["messages"], 30);
    assert_eq!(topics["/right/state"]["keys"], serde_json::json!(["gripper_m", "joints"]));
}

#[test]
fn rerun_checks_the_file_and_converts_it_to_a_valid_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = demo_file(dir.path());
    let rerun = venv_bin("rerun");
    let (ok, out) = run(&rerun, &["mcap", "check", path.to_str().unwrap()]);
    assert!(ok, "rerun mcap check: {out}");
    let rrd = dir.path().join("demo.rrd");
    let (ok, out) = run(&rerun, &[path.to_str().unwrap(), "--save", rrd.to_str().unwrap()]);
    assert!(ok, "rerun --save: {out}");
    let (ok, out) = run(&rerun, &["rrd", "verify", rrd.to_str().unwrap()]);
    assert!(ok, "rerun rrd verify: {out}");
    // Rerun understood the standard messages: the cloud, the images, the camera.
    let (ok, out) = run(&rerun, &["rrd", "stats", rrd.to_str().unwrap()]);
    assert!(ok, "rerun rrd stats: {out}");
    for archetype in ["Points3D:positions", "Image:buffer", "Pinhole:image_from_camera", "InstancePoses3D:translations"]
    {
        assert!(out.contains(archetype), "the recording has no {archetype}: {out}");
    }
}
