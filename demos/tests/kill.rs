//! A recorder killed with SIGKILL at random moments: finished demos still read, every
//! partial recording recovers to a prefix of what was recorded or is reported, and the
//! index stays consistent.
//!
//! The recorder is this test binary run again with `LFD_KILL_TEST_LIBRARY` set: the
//! `recorder` test then records demos into that library until it is killed.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use lfd_demos::{Library, read_demo, recover};
use rand::{Rng, SeedableRng};

const LIBRARY_VAR: &str = "LFD_KILL_TEST_LIBRARY";
const ROUND_VAR: &str = "LFD_KILL_TEST_ROUND";

/// The demo the recorder makes as its `k`-th of round `round`.
fn planned(round: u64, k: u64) -> lfd_demos::Demo {
    let mut demo = common::demo(round * 1000 + k, 64, 48, 3000, 2, 120);
    demo.info.id = format!("kill-{round}-{k}");
    demo.info.step = (1 + k % 3).to_string();
    demo
}

/// The child process (ignored in ordinary runs): records demos, one sample every 2 ms,
/// until killed.
#[test]
#[ignore = "the recorder process of killed_recorders_lose_nothing_that_was_finished"]
fn recorder() {
    let (Some(root), Some(round)) = (std::env::var_os(LIBRARY_VAR), std::env::var_os(ROUND_VAR)) else { return };
    let library = Library::new(root);
    let round: u64 = round.to_string_lossy().parse().unwrap();
    for k in 0.. {
        let demo = planned(round, k);
        let mut w = library.record(demo.info.clone(), demo.scene.clone(), &common::specs(&demo)).unwrap();
        for (a, b) in demo.arms[0].samples.iter().zip(&demo.arms[1].samples) {
            w.push("left", a.clone()).unwrap();
            w.push("right", b.clone()).unwrap();
            std::thread::sleep(Duration::from_millis(2));
        }
        w.finish().unwrap();
    }
}

#[test]
fn killed_recorders_lose_nothing_that_was_finished() {
    if std::env::var_os(LIBRARY_VAR).is_some() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let library = Library::new(dir.path());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
    let (mut finished, mut recovered, mut reported) = (0, 0, 0);
    for round in 0..30u64 {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "recorder", "--ignored", "--nocapture", "--test-threads", "1"])
            .env(LIBRARY_VAR, dir.path())
            .env(ROUND_VAR, round.to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(rng.random_range(20..1500)));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();

        // Every partial recording: recover it, or be told why not.
        for partial in library.partial_files() {
            match recover(&partial) {
                Ok(r) => {
                    recovered += 1;
                    let demo = read_demo(&r.path).unwrap();
                    let (round, k) = parse_id(&demo.info.id);
                    let plan = planned(round, k);
                    let mut prefix = plan.clone();
                    for (cut, got) in prefix.arms.iter_mut().zip(&demo.arms) {
                        cut.samples.truncate(got.samples.len());
                    }
                    prefix.info.notes.clone_from(&demo.info.notes);
                    common::assert_same(&demo, &prefix);
                }
                Err(e) => {
                    reported += 1;
                    assert!(e.to_string().contains(&*partial.to_string_lossy()), "{e}");
                    std::fs::remove_file(&partial).unwrap();
                }
            }
        }
        // Every demo file reads, and the index lists exactly the demo files.
        let (entries, unreadable) = library.entries();
        assert!(unreadable.is_empty(), "{:?}", unreadable.iter().map(|u| u.error.to_string()).collect::<Vec<_>>());
        for e in &entries {
            read_demo(&library.absolute(e)).unwrap();
        }
        finished = entries.len() - recovered;
        let index: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("index.json")).unwrap()).unwrap();
        assert_eq!(index["entries"].as_array().unwrap().len(), entries.len());
    }
    eprintln!(
        "30 kills: {finished} demos finished, {recovered} recordings recovered, {reported} reported unrecoverable"
    );
    assert!(finished > 0 && recovered > 0, "the kills should land both between and during recordings");
    assert!(!Path::new(&dir.path().join("index.json")).is_dir());
}

fn parse_id(id: &str) -> (u64, u64) {
    let mut parts = id
        .strip_prefix("kill-")
        .expect("a kill-<round>-<k> id")
        .split('-')
        .map(|p| p.parse().expect("a kill-<round>-<k> id"));
    (parts.next().expect("a kill-<round>-<k> id"), parts.next().expect("a kill-<round>-<k> id"))
}
