//! End to end, headless: scripted demos synthesised into a library, a transfer to a new
//! scene executed on the PR2 in PyBullet, its outcome and its Rerun recording (saved, and
//! streamed to a listening viewer); and the transfer's refusals.

use std::collections::BTreeMap;
use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use lfd_demos::{ArmSample, ArmSpec, Camera, Cloud, DemoInfo, Library, Pose, Scene, Source};
use serde_json::Value;

fn lfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lfd")).args(args).output().expect("running lfd")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// Every file of the library with its bytes.
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("listing the library") {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.insert(path.clone(), std::fs::read(&path).expect("reading a library file"));
            }
        }
    }
    out
}

fn venv_bin(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin").join(name)
}

/// A Rerun server that listens for SDKs on a free port and streams what it hears to
/// an `.rrd` file, as a viewer on another machine would receive it.
struct Listener {
    port: u16,
    child: Child,
    rrd: PathBuf,
}

impl Listener {
    fn start(rrd: &Path) -> Self {
        let port = TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).expect("a free port").port();
        // A process group of its own: the venv's `rerun` is a launcher whose server is a
        // child process, and both must go when the test ends.
        let child = Command::new(venv_bin("rerun"))
            .args(["--port", &port.to_string(), "--save"])
            .arg(rrd)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("starting rerun");
        let until = Instant::now() + Duration::from_secs(30);
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(Instant::now() < until, "rerun is not listening on {port}");
            std::thread::sleep(Duration::from_millis(100));
        }
        Self { port, child, rrd: rrd.to_path_buf() }
    }

    /// Waits until the file has stopped growing (the server writes behind the stream),
    /// then stops the server.
    fn finish(self) {
        let size = || std::fs::metadata(&self.rrd).map_or(0, |m| m.len());
        let until = Instant::now() + Duration::from_secs(10);
        let mut last = size();
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let now = size();
            if (now == last && now > 0) || Instant::now() > until {
                break;
            }
            last = now;
        }
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        let group = format!("-{}", self.child.id());
        let _ = Command::new("kill").args(["-KILL", "--", &group]).status();
        let _ = self.child.wait();
    }
}

#[test]
fn synthesized_demos_transfer_to_a_new_scene_and_the_recording_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let lib = library.to_str().unwrap();
    let o = lfd(&["demos", "synthesize", "--library", lib, "--step", "2", "--count", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("step 2: 2 demos kept"), "{}", text(&o));
    let before = snapshot(&library);
    assert_eq!(before.keys().filter(|p| p.extension().is_some_and(|e| e == "mcap")).count(), 2);

    let rrd = dir.path().join("transfer.rrd");
    let o = lfd(&["transfer", "--generate", "rope:2:1", "--library", lib, "--save", rrd.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let report: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(report["ranking"].as_array().map(Vec::len), Some(2), "{report}");
    assert!(report["chosen"].as_str().is_some_and(|id| id.starts_with("rope-step2-")), "{report}");
    assert_eq!(report["outcome"]["goal"], "OUUO");
    assert_eq!(report["outcome"]["success"], true, "{report}");
    assert!(report["ranking"][0]["appearance"].as_f64().is_some(), "the prior is on by default: {report}");

    let verify = Command::new(venv_bin("rerun")).args(["rrd", "verify"]).arg(&rrd).output().expect("rerun rrd verify");
    assert!(verify.status.success(), "rerun rrd verify: {}", text(&verify));
    assert_eq!(snapshot(&library), before, "a transfer changed the library");

    // Chaining the steps from a straight rope needs demos of every step: with none of
    // step 1 the benchmark stops with the library's reason (not a count of refusals),
    // and the library is untouched.
    let o = lfd(&["bench", "knot", "--library", lib, "--trials", "1", "--seed", "5", "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(o.stdout.is_empty(), "no report for a benchmark that could not run: {}", text(&o));
    assert!(text(&o).contains("rope 5, step 1") && text(&o).contains("no demos"), "{}", text(&o));
    assert_eq!(snapshot(&library), before, "the knot benchmark changed the library");

    // Without the prior the ranking carries no appearance term.
    let o = lfd(&["transfer", "--generate", "rope:2:1", "--library", lib, "--no-prior", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let report: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert!(report["ranking"][0]["appearance"].is_null(), "{report}");

    // The benchmark reports each scene, and two jobs at once report what one does; with
    // `--ranks 2` the second-ranked demo of each scene is performed alone too.
    let bench = |jobs: &str| {
        let args =
            ["bench", "transfer", "--library", lib, "--step", "2", "--scenes", "2", "--prior", "with", "--ranks", "2"];
        let o = lfd(&[&args[..], &["--jobs", jobs, "--json"]].concat());
        assert!(o.status.success(), "{}", text(&o));
        let mut bench: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        for t in bench["rows"][0]["transfers"].as_array_mut().into_iter().flatten() {
            t["selection_s"] = Value::Null;
        }
        bench["rows"][0]["selection_median_s"] = Value::Null;
        bench
    };
    let alone = bench("1");
    let row = &alone["rows"][0];
    assert_eq!(alone["rows"].as_array().map(Vec::len), Some(1), "{alone}");
    assert_eq!((row["step"].as_u64(), row["prior"].as_bool(), row["scenes"].as_u64()), (Some(2), Some(true), Some(2)));
    let transfers = row["transfers"].as_array().expect("the scenes' transfers");
    assert_eq!(transfers.iter().map(|t| t["seed"].as_u64()).collect::<Vec<_>>(), [Some(1), Some(2)], "{alone}");
    assert!(transfers.iter().all(|t| t["chosen"].as_str().is_some_and(|id| id.starts_with("rope-step2-"))), "{alone}");
    let right = transfers.iter().filter(|t| t["success"] == true).count() as u64;
    assert_eq!(row["success"].as_u64(), Some(right), "{alone}");
    for t in transfers {
        let ranks = t["ranks"].as_array().expect("the demos performed alone");
        assert_eq!(ranks.iter().map(|r| r["rank"].as_u64()).collect::<Vec<_>>(), [Some(1), Some(2)], "{t}");
        assert_eq!((&ranks[0]["demo"], &ranks[0]["success"]), (&t["chosen"], &t["success"]), "{t}");
        assert_ne!(ranks[1]["demo"], t["chosen"], "{t}");
        assert!(ranks[1]["pattern"].is_string(), "the second demo was performed: {t}");
    }
    let by_second = transfers.iter().filter(|t| t["success"] == true || t["ranks"][1]["success"] == true).count();
    assert_eq!(row["best_of"], serde_json::json!([right, by_second]), "{alone}");
    assert_eq!(alone["paired"], serde_json::json!([]), "one side run, nothing to compare: {alone}");
    assert_eq!(bench("2"), alone);
    // A bad settings file is refused once, before any job starts.
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[selection]\nbeta = [10.0, -1.0, 5.0]\n").unwrap();
    let o = lfd(&[
        "bench",
        "transfer",
        "--library",
        lib,
        "--scenes",
        "2",
        "--jobs",
        "2",
        "--config",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("bad.toml: field `selection.beta`"), "{}", text(&o));
    assert_eq!(snapshot(&library), before, "the transfer benchmark changed the library");

    // `--connect`: the run streams to a viewer listening at the address.
    let streamed = dir.path().join("streamed.rrd");
    let listener = Listener::start(&streamed);
    let addr = format!("127.0.0.1:{}", listener.port);
    let o = lfd(&["transfer", "--generate", "rope:2:1", "--library", lib, "--connect", &addr]);
    assert!(o.status.success(), "{}", text(&o));
    listener.finish();
    let printed = Command::new(venv_bin("rerun")).args(["rrd", "print"]).arg(&streamed).output().expect("rrd print");
    let printed = text(&printed);
    for entity in ["scene/labels", "ranking", "world/robot/arms", "world/rope"] {
        assert!(printed.contains(entity), "no `{entity}` reached the viewer:\n{printed}");
    }
}

#[test]
fn chained_demonstrations_record_each_step_from_the_rope_the_step_before_left() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let lib = library.to_str().unwrap();
    // A chain demonstrates every step: it takes no --step.
    let o = lfd(&["demos", "synthesize", "--library", lib, "--chain", "--step", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--step"), "{}", text(&o));

    let o = lfd(&["demos", "synthesize", "--library", lib, "--chain", "--count", "1", "--tries", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    let ropes: Vec<&str> = out.lines().filter(|l| l.starts_with("rope 1000")).collect();
    let knotted = out.lines().find_map(|l| l.strip_suffix(" chains tied the knot")).expect("the chains' summary");
    // Three straight ropes (--count 1 × --tries 3), fewer when a chain tied the knot.
    match knotted {
        "0" => assert_eq!(ropes.len(), 3, "{out}"),
        "1" => assert!(ropes.last().is_some_and(|l| l.contains("step 3 kept")), "{out}"),
        other => panic!("{other} chains tied the knot, of 1 asked: {out}"),
    }
    let mut kept_ids = Vec::new();
    for (k, line) in ropes.iter().enumerate() {
        let seed = 100_000 + k;
        assert!(line.starts_with(&format!("rope {seed}: step 1 ")), "{line}");
        let steps: Vec<&str> = line.split(';').map(str::trim).filter(|s| !s.is_empty()).collect();
        for (n, step) in steps.iter().enumerate() {
            assert!(step.contains(&format!("step {} ", n + 1)), "{line}");
            if step.contains(" kept ") {
                kept_ids.push(format!("rope-step{}-chain{seed}", n + 1));
            } else {
                // A chain ends at its first step that is not kept.
                assert_eq!(n + 1, steps.len(), "{line}");
            }
        }
    }
    // The kept steps, and nothing else, are in the library. Step 1 starts from the
    // generated scene of its seed; no generator lays out the rope of a later step again.
    let (entries, unreadable) = Library::new(&library).entries();
    assert!(unreadable.is_empty());
    let mut ids: Vec<String> = entries.iter().map(|e| e.info.id.clone()).collect();
    ids.sort();
    kept_ids.sort();
    assert_eq!(ids, kept_ids, "{out}");
    for e in &entries {
        assert_eq!(Some(e.info.step.as_str()), e.info.id.strip_prefix("rope-step").and_then(|r| r.get(..1)));
        let seed = e.info.id.rsplit("chain").next().unwrap_or_default();
        if e.info.step == "1" {
            assert_eq!(e.info.origin, Some(format!("rope:1:{seed}")), "{}", e.info.id);
        } else {
            assert_eq!(e.info.origin, None, "{}", e.info.id);
            assert!(e.info.notes.contains("the scripted steps before it"), "{}", e.info.notes);
        }
    }
    for n in 1..=3 {
        let count = kept_ids.iter().filter(|id| id.starts_with(&format!("rope-step{n}-"))).count();
        assert!(out.contains(&format!("step {n}: {count} demos kept")), "{out}");
    }
    // Run again, a chain that kept steps stands as it is, and what a run cut short left
    // of its next step (a scripted recording never judged) goes.
    let first = kept_ids.iter().find(|id| id.starts_with("rope-step1-")).expect("a chain kept step 1").clone();
    let seed = first.rsplit("chain").next().unwrap_or_default().to_owned();
    let next = (2..=3).find(|n| !kept_ids.contains(&format!("rope-step{n}-chain{seed}")));
    let planted = next.map(|n| library.join(format!("rope-overhand/{n}/rope-step{n}-chain{seed}.mcap.partial")));
    if let Some(planted) = &planted {
        std::fs::create_dir_all(planted.parent().unwrap()).unwrap();
        std::fs::copy(library.join(format!("rope-overhand/1/{first}.mcap")), planted).unwrap();
    }
    let o = lfd(&["demos", "synthesize", "--library", lib, "--chain", "--count", "1", "--tries", "3"]);
    assert!(o.status.success(), "{}", text(&o));
    let again = text(&o);
    let line = again.lines().find(|l| l.starts_with(&format!("rope {seed}:"))).expect("the rope's line");
    assert!(line.contains(&format!("step 1 kept {lib}/rope-overhand/1/{first}.mcap (by an earlier run)")), "{line}");
    assert!(planted.is_none_or(|p| !p.exists()), "the unfinished step was left: {again}");
    let mut ids: Vec<String> = Library::new(&library).entries().0.iter().map(|e| e.info.id.clone()).collect();
    ids.sort();
    assert_eq!(ids, kept_ids, "{again}");
}

#[test]
fn steps_synthesised_side_by_side_keep_the_demos_one_process_keeps() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, jobs: &str| {
        let library = dir.path().join(name);
        let lib = library.to_str().unwrap();
        let o = lfd(&["demos", "synthesize", "--library", lib, "--count", "1", "--tries", "2", "--jobs", jobs]);
        assert!(o.status.success(), "{}", text(&o));
        let (entries, unreadable) = Library::new(&library).entries();
        assert!(unreadable.is_empty());
        let mut ids: Vec<String> = entries.iter().map(|e| e.info.id.clone()).collect();
        ids.sort();
        let summaries: Vec<String> =
            String::from_utf8_lossy(&o.stdout).lines().filter(|l| l.starts_with("step ")).map(String::from).collect();
        // Each scene's line, the library's path left out.
        let mut scenes: Vec<String> = String::from_utf8_lossy(&o.stderr)
            .lines()
            .filter(|l| l.starts_with("seed "))
            .map(|l| l.replace(lib, "LIB"))
            .collect();
        scenes.sort();
        (ids, summaries, scenes)
    };
    let (one, two) = (run("one", "1"), run("two", "2"));
    assert_eq!(one, two);
    let (ids, summaries, scenes) = one;
    // Steps 1 and 2 keep one demo each from these seeds; the comparison is not of nothing.
    assert!(ids.len() >= 2, "{ids:?}");
    assert_eq!(summaries.len(), 3, "{summaries:?}");
    assert!(summaries.iter().zip(1..).all(|(l, n)| l.starts_with(&format!("step {n}: "))), "{summaries:?}");
    // Two scenes at most per step (--count 1 × --tries 2), every one reported.
    assert!((3..=6).contains(&scenes.len()), "{scenes:?}");
    for id in &ids {
        let step = id.strip_prefix("rope-step").and_then(|r| r.get(..1)).expect("a step in the id");
        assert!(scenes.iter().any(|l| l.contains(&format!("kept LIB/rope-overhand/{step}/{id}.mcap"))), "{id}");
    }
    // Run again on the same library, a synthesis keeps what the first kept without
    // performing it again, and changes nothing.
    let library = dir.path().join("one");
    let before = snapshot(&library);
    let o = lfd(&["demos", "synthesize", "--library", library.to_str().unwrap(), "--count", "1", "--tries", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let again: Vec<String> =
        String::from_utf8_lossy(&o.stderr).lines().map(|l| l.replace(library.to_str().unwrap(), "LIB")).collect();
    for id in &ids {
        let step = id.strip_prefix("rope-step").and_then(|r| r.get(..1)).expect("a step in the id");
        let kept = format!("kept LIB/rope-overhand/{step}/{id}.mcap (by an earlier run)");
        assert!(again.iter().any(|l| l.ends_with(&kept)), "{id}: {again:?}");
    }
    assert_eq!(snapshot(&library), before, "a synthesis run again changed the library");
    // Jobs share out steps: whole chains are not split.
    let o =
        lfd(&["demos", "synthesize", "--library", dir.path().join("c").to_str().unwrap(), "--chain", "--jobs", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--jobs"), "{}", text(&o));
}

#[test]
fn the_knot_benchmark_in_two_jobs_reports_what_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let lib = library.to_str().unwrap();
    // One demo of each step: steps 1 and 2 from their first scenes, step 3 from later
    // seeds (its first scenes keep none).
    let o = lfd(&["demos", "synthesize", "--library", lib, "--count", "1", "--tries", "2", "--step", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = lfd(&["demos", "synthesize", "--library", lib, "--count", "1", "--tries", "2", "--step", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = lfd(&[
        "demos",
        "synthesize",
        "--library",
        lib,
        "--count",
        "1",
        "--tries",
        "10",
        "--step",
        "3",
        "--seed",
        "100010",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (entries, _) = Library::new(&library).entries();
    let mut steps: Vec<&str> = entries.iter().map(|e| e.info.step.as_str()).collect();
    steps.sort_unstable();
    assert_eq!(steps, ["1", "2", "3"], "one demo per step");
    let before = snapshot(&library);
    let bench = |jobs: &str| {
        let o = lfd(&["bench", "knot", "--library", lib, "--trials", "2", "--seed", "1", "--jobs", jobs, "--json"]);
        assert!(o.status.success(), "{}", text(&o));
        let mut report: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
        // Times differ from run to run; nothing else may.
        for trial in report["trials"].as_array_mut().into_iter().flatten() {
            for step in trial["steps"].as_array_mut().into_iter().flatten() {
                for key in ["seconds", "selection_seconds", "execution_sim_seconds"] {
                    step[key] = Value::Null;
                }
            }
        }
        report
    };
    let alone = bench("1");
    let trials = alone["trials"].as_array().expect("the trials");
    assert_eq!(trials.iter().map(|t| t["seed"].as_u64()).collect::<Vec<_>>(), [Some(1), Some(2)], "{alone}");
    // Each trial goes step by step until a step goes wrong or is refused.
    for t in trials {
        let steps = t["steps"].as_array().expect("the steps performed");
        assert!(steps.iter().zip(1..).all(|(s, n)| s["step"] == n), "{t}");
        let right = steps.iter().take_while(|s| s["outcome"]["success"] == true).count();
        let stopped = t["refused"].is_string() || t["lost"].is_string();
        let ended = if stopped { steps.len() == right } else { steps.len() == (right + 1).min(3) };
        assert!(ended, "{t}");
        assert_eq!(t["knotted"], right == 3, "{t}");
    }
    assert!(trials.iter().any(|t| !t["steps"].as_array().unwrap().is_empty()), "no step was performed: {alone}");
    let knotted = trials.iter().filter(|t| t["knotted"] == true).count();
    assert_eq!(alone["knotted"].as_u64(), Some(knotted as u64), "{alone}");
    assert_eq!(bench("2"), alone);
    assert_eq!(snapshot(&library), before, "the knot benchmark changed the library");

    // Transfers that choose among the demos of every step, until the rope is knotted.
    let o = lfd(&["bench", "knot", "--library", lib, "--trials", "1", "--seed", "1", "--actions", "2", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let report: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(report["actions"], 2, "{report}");
    let trial = &report["trials"][0];
    let transfers = trial["steps"].as_array().expect("the transfers performed");
    let stopped = trial["refused"].is_string() || trial["lost"].is_string();
    assert!(transfers.len() <= 2 && (stopped || !transfers.is_empty()), "{trial}");
    for t in transfers {
        assert_eq!(t["ranking"].as_array().map(Vec::len), Some(3), "every step's demo is a candidate: {t}");
        // Judged against the goal of the step of the demo performed.
        let chosen = t["chosen"].as_str().expect("the demo chosen");
        assert!(chosen.starts_with(&format!("rope-step{}-", t["step"])), "{t}");
        assert_eq!(t["chosen_step"], t["step"], "{t}");
    }
    let knots: Vec<bool> = transfers.iter().map(|t| t["outcome"]["knot_determinant"] == 3).collect();
    let knotted = knots.last() == Some(&true);
    assert_eq!(trial["knotted"], knotted, "{trial}");
    assert!(!knots.iter().rev().skip(1).any(|&k| k), "a knotted rope ends the trial: {trial}");
    if !knotted && !stopped {
        assert_eq!(transfers.len(), 2, "{trial}");
    }
    assert_eq!(report["knotted"], u64::from(knotted), "{report}");
    assert_eq!(snapshot(&library), before, "the knot benchmark changed the library");

    // A scene whose step is kept from selection: every step's demo is a candidate, and
    // the rope is judged against the scene's own step.
    let o = lfd(&["transfer", "--generate", "rope:2:1", "--library", lib, "--any-step", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let report: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(report["ranking"].as_array().map(Vec::len), Some(3), "{report}");
    assert_eq!((&report["step"], &report["outcome"]["goal"]), (&Value::from(2), &Value::from("OUUO")), "{report}");
    let chosen = report["chosen"].as_str().expect("the demo chosen");
    assert!(chosen.starts_with(&format!("rope-step{}-", report["chosen_step"])), "{report}");
    // With `--ranks 3` each scene's best three demos are performed: told the step, its
    // one demo; kept from it, a demo of each step, also in jobs of their own.
    let bench = |scenes: &str, flags: &[&str]| {
        let args = ["bench", "transfer", "--library", lib, "--step", "2", "--prior", "with", "--ranks", "3"];
        let o = lfd(&[&args[..], &["--scenes", scenes, "--json"], flags].concat());
        assert!(o.status.success(), "{}", text(&o));
        serde_json::from_slice::<Value>(&o.stdout).expect("one JSON object")
    };
    for (scenes, flags, any_step) in [("1", &[][..], false), ("2", &["--any-step", "--jobs", "2"][..], true)] {
        let bench = bench(scenes, flags);
        assert_eq!(bench["any_step"], any_step, "{bench}");
        let row = &bench["rows"][0];
        let transfers = row["transfers"].as_array().expect("the scenes' transfers");
        assert_eq!(transfers.len().to_string(), scenes, "{bench}");
        for t in transfers {
            let chosen = t["chosen"].as_str().expect("the demo chosen");
            assert!(chosen.starts_with(&format!("rope-step{}-", t["chosen_step"])), "{bench}");
            let performed = t["ranks"].as_array().map(Vec::len);
            assert_eq!(performed, Some(if any_step { 3 } else { 1 }), "the candidates: {bench}");
        }
        let own = transfers.iter().filter(|t| t["chosen_step"] == 2).count();
        assert_eq!(row["own_step"], own, "{bench}");
        if !any_step {
            assert_eq!(own, 1, "told the step, only its demos are candidates: {bench}");
        }
    }
    assert_eq!(snapshot(&library), before, "a transfer changed the library");
}

/// A library with one step-1 demo whose gripper path runs just above the table 3 m to the
/// robot's left, beyond either arm's reach wherever the warp takes it; its cloud carries
/// the rope's four class probabilities when `labelled`.
fn library_with_an_unreachable_demo(root: &Path, labelled: bool) {
    let library = Library::new(root);
    let points: Vec<[f32; 3]> =
        (0..40).map(|i| [0.6 + 0.03 * (i % 2) as f32, -0.45 + 0.025 * i as f32, 0.707]).collect();
    let scene = Scene {
        camera: Camera { width: 8, height: 6, fx: 5.0, fy: 5.0, cx: 3.5, cy: 2.5, world_from_camera: Pose::IDENTITY },
        rgb: vec![0; 144],
        depth_m: vec![1.0; 48],
        cloud: Cloud {
            rgb: vec![[230, 200, 140]; points.len()],
            pixels: vec![[1, 1]; points.len()],
            probabilities: labelled.then(|| (4, points.iter().flat_map(|_| [0.1, 0.1, 0.7, 0.1]).collect())),
            points,
        },
    };
    let info = DemoInfo {
        id: "out-of-reach".into(),
        task: "rope-overhand".into(),
        step: "1".into(),
        created_unix_ns: 1_765_700_000_000_000_000,
        source: Source::Imported,
        notes: "test".into(),
        origin: None,
    };
    let joints: Vec<String> = (0..7).map(|k| format!("j{k}")).collect();
    let arms = [ArmSpec { arm: "left".into(), joint_names: joints }];
    let mut w = library.record(info, scene, &arms).expect("recording");
    for k in 0..10u64 {
        let pose = Pose { translation: [0.6, 3.0 + 0.05 * k as f64, 0.75], rotation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        let sample = ArmSample {
            time_ns: k * 50_000_000,
            world_from_tool: pose,
            gripper_m: 0.08,
            joints: vec![0.1 * k as f64; 7],
        };
        w.push("left", sample).expect("a sample");
    }
    w.finish().expect("finishing");
    library.reindex();
}

#[test]
fn transfer_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty");
    // A transfer that fails leaves an earlier recording of the name it was to save as it
    // was, and nothing beside it.
    let saved = dir.path().join("saved");
    std::fs::create_dir(&saved).unwrap();
    std::fs::write(saved.join("run.rrd"), b"an earlier run").unwrap();
    let rrd = saved.join("run.rrd");
    let o = lfd(&[
        "transfer",
        "--generate",
        "rope:1:3",
        "--library",
        empty.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("has no demos of task `rope-overhand` step 1"), "{}", text(&o));
    assert_eq!(std::fs::read(&rrd).unwrap(), b"an earlier run");
    assert_eq!(std::fs::read_dir(&saved).unwrap().count(), 1, "a partial recording was left");

    let towel = dir.path().join("towel");
    let o =
        lfd(&["scene", "generate", "--task", "towel", "--step", "1", "--seed", "1", "--out", towel.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = lfd(&["transfer", "--scene", towel.to_str().unwrap(), "--library", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("field `task`: a rope scene expected"), "{}", text(&o));

    let o =
        lfd(&["transfer", "--generate", "rope:1:3", "--library", empty.to_str().unwrap(), "--connect", "127.0.0.1:9"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("--connect 127.0.0.1:9: no Rerun viewer is listening there"), "{}", text(&o));

    // Command-line mistakes are usage errors (exit 2), named by their flag.
    let o = lfd(&["transfer", "--generate", "rope:4:1", "--library", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--generate rope:4:1: ") && text(&o).contains("rope step `4`"), "{}", text(&o));
    let o = lfd(&["record", "--scene", "rope:4:1", "--library", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--scene rope:4:1: ") && text(&o).contains("rope step `4`"), "{}", text(&o));
    let o = lfd(&["bench", "transfer", "--step", "4", "--library", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--step"), "{}", text(&o));
    let o = lfd(&["bench", "knot", "--seed", "18446744073709551615", "--library", empty.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("--seed 18446744073709551615: the seeds of 20 ropes"), "{}", text(&o));

    // With the prior, a demo without labels is refused by name rather than ranked with
    // no appearance term; without the prior it is ranked.
    let unlabelled = dir.path().join("unlabelled");
    library_with_an_unreachable_demo(&unlabelled, false);
    let o = lfd(&["transfer", "--generate", "rope:1:3", "--library", unlabelled.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("out-of-reach.mcap: demo `out-of-reach` has no class probabilities"), "{}", text(&o));
    let o = lfd(&["transfer", "--generate", "rope:1:3", "--library", unlabelled.to_str().unwrap(), "--no-prior"]);
    assert!(text(&o).contains("transferring demo `out-of-reach`: nothing was executed"), "{}", text(&o));

    let high = dir.path().join("high");
    library_with_an_unreachable_demo(&high, true);
    let before = snapshot(&high);
    let o = lfd(&["transfer", "--generate", "rope:1:3", "--library", high.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let message = text(&o);
    assert!(message.contains("transferring demo `out-of-reach`: nothing was executed"), "{message}");
    assert!(message.contains("is unreachable"), "{message}");
    // Every arm and grasp was tried, pointing down and then tilted for reach.
    assert!(message.contains("with the right arm, segment"), "{message}");
    assert!(message.contains("with the right arm (tilted for reach), segment"), "{message}");
    assert_eq!(snapshot(&high), before, "a refused transfer changed the library");
}
