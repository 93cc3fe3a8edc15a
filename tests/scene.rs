//! End-to-end tests of `lfd scene` and `lfd bench robot`: scenes written whole or not at
//! all, read back by independent code, and clear errors for bad input.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn lfd_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_lfd"));
    command.args(args);
    for (k, v) in env {
        command.env(k, v);
    }
    command.output().expect("running lfd")
}

fn lfd(args: &[&str]) -> Output {
    lfd_with(args, &[])
}

/// `lfd scene generate --task TASK --step STEP --out OUT` plus `extra` flags.
fn generate(task: &str, step: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args =
        vec!["scene", "generate", "--task", task, "--step", step, "--out", out.to_str().expect("a UTF-8 path")];
    args.extend_from_slice(extra);
    lfd(&args)
}

/// `lfd appearance dataset --task TASK --scenes SCENES --seed SEED --out OUT`.
fn dataset(task: &str, out: &Path, scenes: u32, seed: u64) -> Output {
    let (scenes, seed) = (scenes.to_string(), seed.to_string());
    lfd(&[
        "appearance",
        "dataset",
        "--task",
        task,
        "--scenes",
        &scenes,
        "--seed",
        &seed,
        "--out",
        out.to_str().expect("a UTF-8 path"),
    ])
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// The PLY header's vertex count and property names.
fn ply_header(path: &Path) -> (usize, Vec<String>) {
    let bytes = std::fs::read(path).expect("reading cloud.ply");
    let end = bytes.windows(11).position(|w| w == b"end_header\n").expect("a PLY header");
    let header = String::from_utf8_lossy(&bytes[..end]).into_owned();
    let n = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .and_then(|n| n.trim().parse().ok())
        .expect("vertex count");
    let names = header
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .filter_map(|l| l.split_whitespace().nth(1))
        .map(String::from)
        .collect();
    (n, names)
}

#[test]
fn rope_scene_is_written_whole_and_checks_out() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene");
    let o = generate("rope", "2", &out, &["--seed", "11"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}{stderr}");
    assert!(stderr.is_empty(), "nothing on stderr, got {stderr}");
    for file in ["cloud.ply", "image.png", "depth.png", "scene.json"] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let png = std::fs::read(out.join("image.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let (n, names) = ply_header(&out.join("cloud.ply"));
    for name in ["x", "y", "z", "red", "green", "blue", "u", "v", "surface", "rope_s"] {
        assert!(names.iter().any(|p| p == name), "cloud.ply lacks {name}: {names:?}");
    }
    let scene: Value = serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap();
    assert_eq!(scene["cloud"]["points"].as_u64(), Some(n as u64));
    assert_eq!(scene["truth"]["pattern"], "OU");
    assert_eq!(scene["truth"]["centre_line"].as_array().map(Vec::len), Some(41));
    assert!(scene["camera"]["fx"].as_f64().unwrap() > 100.0);
    let o = lfd(&["scene", "check", out.to_str().unwrap(), "--json"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stdout}{stderr}");
    let check: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(check["pattern"], "OU");
    assert_eq!(check["knot_determinant"], 1);
    // Only the scene directory: no leftover partial directory beside it.
    let entries: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(entries.len(), 1);
}

#[test]
fn scene_check_reports_a_tampered_scene_and_bad_fields() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene");
    assert!(generate("rope", "3", &out, &["--seed", "2"]).status.success());
    let path = out.join("scene.json");
    let mut scene: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let original = scene.clone();
    scene["truth"]["pattern"] = Value::from("OU");
    std::fs::write(&path, serde_json::to_vec(&scene).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("OUUO"), "{}", text(&o).1);
    scene["truth"]["centre_line"][3] = Value::from("here");
    std::fs::write(&path, serde_json::to_vec(&scene).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("truth.centre_line[3]"), "{}", text(&o).1);
    // Three numbers and something else: not read as the three numbers.
    scene["truth"]["centre_line"][3] = serde_json::json!([0.5, "x", 0.0, 0.71]);
    std::fs::write(&path, serde_json::to_vec(&scene).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("truth.centre_line[3]`: three finite numbers expected"), "{}", text(&o).1);
    // A centre line the simulated rope cannot be laid along, and no stored pattern.
    let mut short = scene.clone();
    short["truth"]["centre_line"] = Value::from(vec![vec![0.5, 0.0, 0.71]; 12]);
    std::fs::write(&path, serde_json::to_vec(&short).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("field `truth.centre_line`: 41 points expected"), "{}", text(&o).1);
    let mut unsaid = scene.clone();
    unsaid["truth"]["centre_line"][3] = Value::from(vec![0.5, 0.0, 0.71]);
    unsaid["truth"].as_object_mut().unwrap().remove("pattern");
    std::fs::write(&path, serde_json::to_vec(&unsaid).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("field `truth.pattern`"), "{}", text(&o).1);
    // Points that are not a link apart, or another rope than the one simulated.
    let mut spread = original.clone();
    for p in spread["truth"]["centre_line"].as_array_mut().unwrap() {
        for c in p.as_array_mut().unwrap().iter_mut().take(2) {
            *c = Value::from(c.as_f64().unwrap() * 2.0);
        }
    }
    std::fs::write(&path, serde_json::to_vec(&spread).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).1.contains("field `truth.centre_line`: points one link (0.025 m) apart expected"),
        "{}",
        text(&o).1
    );
    let mut thick = original;
    thick["objects"]["rope"]["radius_m"] = Value::from(0.02);
    std::fs::write(&path, serde_json::to_vec(&thick).unwrap()).unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("field `objects.rope`: the simulated rope expected"), "{}", text(&o).1);
    std::fs::write(&path, "{").unwrap();
    let o = lfd(&["scene", "check", out.to_str().unwrap()]);
    assert!(text(&o).1.contains("scene.json"), "{}", text(&o).1);
}

#[test]
fn bad_scene_requests_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene");
    let out_s = out.to_str().unwrap();
    let cases: [(&[&str], i32, &str); 3] = [
        (&["--task", "cloth", "--step", "1"], 2, "rope or towel"),
        (&["--task", "rope", "--step", "4"], 2, "rope step `4`"),
        (&["--task", "towel", "--step", "wet"], 2, "flat (1), folded (2) or crumpled (3)"),
    ];
    for (args, code, words) in cases {
        let mut all = vec!["scene", "generate", "--out", out_s];
        all.extend_from_slice(args);
        let o = lfd(&all);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", text(&o).1);
        assert!(text(&o).1.contains(words), "{args:?}: {}", text(&o).1);
        assert!(!out.exists());
    }
    // An existing output is never touched.
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let o = generate("rope", "1", &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("already exists"));
    assert_eq!(std::fs::read_to_string(out.join("keep.txt")).unwrap(), "mine");
    std::fs::remove_dir_all(&out).unwrap();
    // A malformed robot description names the file.
    let urdf = dir.path().join("broken.urdf");
    std::fs::write(&urdf, "<robot name='pr2'><link name='base_footprint'/>").unwrap();
    let o = generate("rope", "1", &out, &["--urdf", urdf.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("broken.urdf"), "{}", text(&o).1);
    assert!(!out.exists());
    // Without the Python environment the message says what to do.
    let o = lfd_with(
        &["scene", "generate", "--task", "rope", "--step", "1", "--out", out_s],
        &[("LFD_PYTHON", "/nonexistent/python")],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("make setup"), "{}", text(&o).1);
    assert!(!out.exists());
}

#[test]
fn towel_scenes_carry_grid_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("towel");
    let o = generate("towel", "folded", &out, &["--seed", "3"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let scene: Value = serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap();
    assert_eq!(scene["truth"]["state"], "folded");
    let n = scene["truth"]["nodes_per_side"].as_u64().unwrap() as usize;
    assert_eq!(scene["truth"]["nodes"].as_array().map(Vec::len), Some(n * n));
    let (_, names) = ply_header(&out.join("cloud.ply"));
    assert!(names.iter().any(|p| p == "towel_row") && names.iter().any(|p| p == "towel_col"));
}

#[test]
fn robot_bench_reports_its_figures() {
    let o = lfd(&["bench", "robot", "--ik-samples", "50", "--sim-secs", "0.5", "--frames", "2", "--json"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert!(v["ik_converged"].as_f64().unwrap() > 0.9);
    assert!(v["sim_real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(v["camera_points"].as_u64().unwrap() > 10_000);
}

#[test]
fn any_pr2_description_can_be_used_and_pybullet_errors_carry_its_message() {
    let dir = tempfile::tempdir().unwrap();
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/assets/pr2_description/pr2.urdf");
    if reference.exists() {
        let out = dir.path().join("with-reference");
        let o = generate("rope", "1", &out, &["--urdf", reference.to_str().unwrap()]);
        let (stdout, stderr) = text(&o);
        assert!(o.status.success(), "{stderr}");
        assert!(
            stderr.is_empty() && stdout.lines().count() == 1,
            "PyBullet's warnings must not leak: {stdout}{stderr}"
        );
    } else {
        eprintln!("SKIPPED the full-mesh PR2: {} is absent", reference.display());
    }
    // lfd's own description with a mesh that does not exist: urdf-rs reads it, PyBullet refuses it.
    let text_urdf =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../robot/assets/pr2.urdf")).unwrap();
    let start = text_urdf.find("<box size=").unwrap();
    let end = start + text_urdf[start..].find("/>").unwrap() + 2;
    let broken = format!("{}<mesh filename=\"missing.stl\"/>{}", &text_urdf[..start], &text_urdf[end..]);
    let urdf = dir.path().join("meshless.urdf");
    std::fs::write(&urdf, broken).unwrap();
    let out = dir.path().join("scene");
    let o = generate("rope", "1", &out, &["--urdf", urdf.to_str().unwrap()]);
    let (_, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("pybullet: loadURDF") && stderr.contains("Cannot load URDF"), "{stderr}");
    assert!(!out.exists());
}

#[test]
fn appearance_dataset_labels_patches_from_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("patches");
    let o = dataset("rope", &out, 3, 40);
    assert!(o.status.success(), "{}", text(&o).1);
    let manifest: Value = serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    let samples = manifest["samples"].as_array().unwrap();
    let counts: Vec<u64> = manifest["class_counts"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).collect();
    assert_eq!(manifest["classes"], serde_json::json!(["endpoint", "crossing", "regular", "background"]));
    // Two ends per rope (several voxels each), crossings in the loop scenes, and background.
    assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
    assert_eq!(counts.iter().sum::<u64>(), samples.len() as u64);
    assert_eq!(std::fs::metadata(out.join("patches.bin")).unwrap().len(), samples.len() as u64 * 64 * 64 * 3);
    let seeds: std::collections::BTreeSet<u64> = samples.iter().map(|s| s["seed"].as_u64().unwrap()).collect();
    assert_eq!(seeds.into_iter().collect::<Vec<_>>(), [40, 41, 42]);
    // Bad requests: no output.
    let other = dir.path().join("other");
    let o = lfd(&["appearance", "dataset", "--task", "cloth", "--scenes", "1", "--out", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = lfd(&["appearance", "dataset", "--task", "rope", "--scenes", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("already exists"));
    assert!(!other.exists());
}

#[test]
fn towel_datasets_have_the_papers_ten_classes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("towel");
    // Seeds 60, 61, 62: flat, folded, crumpled.
    let o = dataset("towel", &out, 3, 60);
    assert!(o.status.success(), "{}", text(&o).1);
    let manifest: Value = serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(manifest["task"], "towel");
    let classes: Vec<&str> = manifest["classes"].as_array().unwrap().iter().map(|c| c.as_str().unwrap()).collect();
    assert_eq!(classes.len(), 10);
    assert_eq!(classes[0], "corner-background");
    assert_eq!(classes[9], "background");
    let samples = manifest["samples"].as_array().unwrap();
    let count = |class: &str, step: u64| {
        let c = classes.iter().position(|&n| n == class).unwrap() as u64;
        samples.iter().filter(|s| s["class"].as_u64() == Some(c) && s["step"].as_u64() == Some(step)).count()
    };
    // A flat towel: four corners on the table, its border, flat interior, no folds or wrinkles.
    for class in ["corner-background", "edge-background", "flat", "background"] {
        assert!(count(class, 1) > 0, "{class} in the flat scene");
    }
    assert!(count("flat", 1) > 50, "the flat towel is mostly flat interior");
    for class in ["fold-background", "fold-interior", "wrinkled"] {
        assert_eq!(count(class, 1), 0, "no {class} in the flat scene");
    }
    assert!(count("fold-background", 2) > 0, "the folded towel's fold");
    assert!(count("wrinkled", 3) + count("fold-background", 3) > 5, "the crumpled towel's wrinkles and folds");
    assert_eq!(std::fs::metadata(out.join("patches.bin")).unwrap().len(), samples.len() as u64 * 64 * 64 * 3);
}

#[test]
fn train_eval_and_label_with_the_patch_cnn() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let model = dir.path().join("model/rope.safetensors");
    // Two datasets read as one: seeds 70-72, and 73-74 (74 is held out for validation).
    let more = dir.path().join("more");
    assert!(dataset("rope", &data, 3, 70).status.success());
    assert!(dataset("rope", &more, 2, 73).status.success());
    let (data, more) = (data.to_str().unwrap(), more.to_str().unwrap());
    let unused = dir.path().join("unused.safetensors");
    let o = lfd(&["appearance", "train", "--data", data, data, "--out", unused.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "a seed in two datasets: {}", text(&o).1);
    assert!(text(&o).1.contains("scene seed 70 is also in"), "{}", text(&o).1);
    assert!(!unused.exists());
    let o = lfd(&["appearance", "train", "--data", data, more, "--out", model.to_str().unwrap(), "--epochs", "2"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).1.contains("epoch   2/2"), "per-epoch progress: {}", text(&o).1);
    let sidecar: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("model/rope.safetensors.json")).unwrap()).unwrap();
    assert_eq!(sidecar["training"]["parameters"], 272_676);
    assert_eq!(sidecar["training"]["history"].as_array().unwrap().len(), 2);
    let o = lfd(&["appearance", "eval", "--model", model.to_str().unwrap(), "--data", data, more, "--json"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let eval: Value = serde_json::from_str(&text(&o).0).unwrap();
    let confusion = eval["confusion"].as_array().unwrap();
    let total: u64 = confusion.iter().flat_map(|r| r.as_array().unwrap()).map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(total, eval["patches"].as_u64().unwrap());
    // The HOG + linear SVM baseline on the same split, reported the same way.
    let o = lfd(&["appearance", "baseline", "--data", data, more, "--c", "1", "--json"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let baseline: Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(baseline["patches"], eval["patches"], "the held-out scenes: {baseline}");
    assert_eq!(baseline["classes"], eval["classes"]);
    let accuracy = baseline["accuracy"].as_f64().unwrap();
    let background = baseline["confusion"][3].as_array().unwrap().iter().map(|n| n.as_u64().unwrap()).sum::<u64>();
    let majority =
        background.max(baseline["confusion"][2].as_array().unwrap().iter().map(|n| n.as_u64().unwrap()).sum());
    assert!(
        accuracy > majority as f64 / total as f64,
        "HOG + SVM beats always answering the largest class: {accuracy} vs {majority}/{total}"
    );
    let o = lfd(&["appearance", "baseline", "--data", data, more, "--c", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
    // Label a fresh scene with it.
    let scene = dir.path().join("scene");
    assert!(generate("rope", "2", &scene, &["--seed", "3"]).status.success());
    let labelled = dir.path().join("labelled.ply");
    let s = |p: &str| scene.join(p).to_str().unwrap().to_owned();
    let label = |cloud: &str, camera: &str| {
        let model = model.to_str().unwrap();
        let out = labelled.to_str().unwrap();
        lfd(&["label", cloud, "--image", &s("image.png"), "--camera", camera, "--model", model, "--out", out])
    };
    let o = label(&s("cloud.ply"), &s("scene.json"));
    assert!(o.status.success(), "{}", text(&o).1);
    let (n, names) = ply_header(&labelled);
    assert!(n > 20 && n < 1000, "{n} points after preprocessing");
    assert!(names.iter().any(|p| p == "prob_3") && !names.iter().any(|p| p == "prob_4"));
    // A cloud without the pixel of each point is refused, naming what is missing.
    let bare = dir.path().join("bare.ply");
    let header = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n";
    let colour = "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n0.6 0 0.71 200 180 120\n";
    std::fs::write(&bare, format!("{header}{colour}")).unwrap();
    let o = label(bare.to_str().unwrap(), &s("scene.json"));
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("bare.ply") && text(&o).1.contains("`u`"), "{}", text(&o).1);
    // An image that is not the camera's is refused, naming both files.
    let mut other: Value = serde_json::from_slice(&std::fs::read(scene.join("scene.json")).unwrap()).unwrap();
    other["camera"]["width"] = Value::from(640);
    let other_camera = dir.path().join("other-camera.json");
    std::fs::write(&other_camera, serde_json::to_vec(&other).unwrap()).unwrap();
    let o = label(&s("cloud.ply"), other_camera.to_str().unwrap());
    assert_eq!(o.status.code(), Some(1));
    let e = text(&o).1;
    assert!(e.contains("other-camera.json: field `camera.width`/`camera.height`") && e.contains("image.png"), "{e}");
    // A table extent with something other than a number in it is refused, naming the field.
    let mut odd: Value = serde_json::from_slice(&std::fs::read(scene.join("scene.json")).unwrap()).unwrap();
    odd["table"]["x_m"] = serde_json::json!([0.38, "far", 1.1]);
    let odd_table = dir.path().join("odd-table.json");
    std::fs::write(&odd_table, serde_json::to_vec(&odd).unwrap()).unwrap();
    let o = label(&s("cloud.ply"), odd_table.to_str().unwrap());
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("odd-table.json: field `table.x_m`: [low, high] expected"), "{}", text(&o).1);
    // Seeds 70-72 hold no scene set aside for validation: nothing to evaluate on.
    let o = lfd(&["appearance", "eval", "--model", model.to_str().unwrap(), "--data", data]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("no held-out patches") && text(&o).1.contains("--all"), "{}", text(&o).1);
    let o = lfd(&[
        "appearance",
        "eval",
        "--model",
        dir.path().join("absent.safetensors").to_str().unwrap(),
        "--data",
        data,
        more,
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("absent.safetensors"), "{}", text(&o).1);
}

/// The accuracy of a shipped model on `scenes` fresh scenes of `task` from `seed` on.
fn shipped_model_accuracy(task: &str, scenes: u32, seed: u64) -> f64 {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let data = dir.path().join("fresh");
    assert!(dataset(task, &data, scenes, seed).status.success());
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../appearance/models/{task}.safetensors"));
    let o = lfd(&[
        "appearance",
        "eval",
        "--model",
        model.to_str().expect("a UTF-8 path"),
        "--data",
        data.to_str().expect("a UTF-8 path"),
        "--all",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let eval: Value = serde_json::from_str(&text(&o).0).expect("eval's JSON");
    eprintln!("{task}: {eval}");
    eval["accuracy"].as_f64().expect("an accuracy")
}

#[test]
fn the_shipped_rope_model_labels_fresh_scenes() {
    // Seeds far from the ones it was trained on (20000-20999).
    let accuracy = shipped_model_accuracy("rope", 10, 7_000_000);
    assert!(accuracy >= 0.98, "the shipped rope model reaches {accuracy} on fresh scenes");
}

#[test]
fn the_shipped_towel_model_labels_fresh_scenes() {
    // Seeds far from the ones it was trained on (0-399).
    let accuracy = shipped_model_accuracy("towel", 6, 7_000_000);
    // 0.948 when the model was made (0.9395 on its own held-out scenes).
    assert!(accuracy >= 0.92, "the shipped towel model reaches {accuracy} on fresh scenes");
}
