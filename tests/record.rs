//! The terminal recorder end to end: the real binary in a real terminal (tmux), driven by
//! keys. A demo is recorded, saved, found in the library screen and played back; a
//! recorder killed mid-recording leaves a demo that recovery restores; SIGTERM ends it
//! cleanly. The transfer screen ranks the library, plays the transfer and judges it,
//! and the screen follows the terminal's size.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;

fn lfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lfd")).args(args).output().expect("running lfd")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A tmux server of its own (its own socket) with one plain 80x24 window running the
/// recorder.
struct Tmux {
    socket: PathBuf,
}

impl Tmux {
    fn start(dir: &Path, library: &Path, scene: &str, extra: &str) -> Self {
        // A socket per server: a server that is being killed may still hold the last one.
        static SERVERS: AtomicUsize = AtomicUsize::new(0);
        let socket = dir.join(format!("tmux-{}.sock", SERVERS.fetch_add(1, Ordering::Relaxed)));
        let command = format!(
            "{} record --library {} --scene {scene} {extra}; printf '\\r\\nlfd exited with [%s]\\r\\n' $?; sleep 600",
            env!("CARGO_BIN_EXE_lfd"),
            library.display()
        );
        let tmux = Self { socket };
        tmux.run(&[
            "-f",
            "/dev/null",
            "new-session",
            "-d",
            "-s",
            "lfd",
            "-x",
            "80",
            "-y",
            "24",
            "-e",
            "TERM=xterm-256color",
            &command,
        ]);
        tmux.run(&["set-option", "-t", "lfd", "remain-on-exit", "on"]);
        tmux
    }

    fn run(&self, args: &[&str]) -> String {
        let o = Command::new("tmux").arg("-S").arg(&self.socket).args(args).output().expect("running tmux");
        assert!(o.status.success(), "tmux {args:?}: {}", text(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    fn screen(&self) -> String {
        self.run(&["capture-pane", "-p", "-t", "lfd"])
    }

    fn keys(&self, keys: &[&str]) {
        for k in keys {
            self.run(&["send-keys", "-t", "lfd", k]);
            std::thread::sleep(Duration::from_millis(80));
        }
    }

    fn pane(&self, format: &str) -> String {
        self.run(&["display-message", "-p", "-t", "lfd", format]).trim().to_owned()
    }

    /// Waits until the screen shows `what`; returns the screen.
    fn wait_for(&self, what: &str, timeout: Duration) -> String {
        let until = Instant::now() + timeout;
        loop {
            let screen = self.screen();
            if screen.contains(what) {
                return screen;
            }
            assert!(Instant::now() < until, "no `{what}` within {timeout:?}; the screen:\n{screen}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    fn keys_then_screen(&self, keys: &[&str], what: &str) -> String {
        self.keys(keys);
        self.wait_for(what, Duration::from_secs(10))
    }

    /// Waits until `done` holds of the screen; returns the screen.
    fn wait_until(&self, timeout: Duration, done: impl Fn(&str) -> bool) -> String {
        let until = Instant::now() + timeout;
        loop {
            let screen = self.screen();
            if done(&screen) {
                return screen;
            }
            assert!(Instant::now() < until, "not there within {timeout:?}; the screen:\n{screen}");
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Waits until the recorder has ended; returns its exit status.
    fn wait_exit(&self, timeout: Duration) -> String {
        let screen = self.wait_for("lfd exited with [", timeout);
        // A killed recorder leaves its screen (and raw mode) behind: the status is printed
        // at the start of a line of its own and read between the brackets.
        let at = screen.find("lfd exited with [").unwrap_or(0) + "lfd exited with [".len();
        screen[at..].split(']').next().unwrap_or_default().to_owned()
    }

    /// Sends `signal` to the recorder (the pane's shell's child).
    fn signal(&self, signal: &str) {
        let shell = self.pane("#{pane_pid}");
        let sent = Command::new("pkill").args([&format!("-{signal}"), "-P", &shell]).status().expect("pkill");
        assert!(sent.success(), "no recorder to send {signal} to");
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux").arg("-S").arg(&self.socket).arg("kill-server").output();
    }
}

/// The number before `unit` in the header, e.g. the `60` of `60 fps`.
fn header_number(screen: &str, unit: &str) -> Option<f64> {
    let header = screen.lines().next()?;
    let before = &header[..header.find(unit)?];
    before.split_whitespace().last()?.parse().ok()
}

/// The seconds played of the playback bar (`paused 1.2 / 4.5 s x1 NAME`), -1 without.
fn playback_secs(screen: &str) -> f64 {
    screen
        .lines()
        .find_map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            let slash = words.iter().position(|w| *w == "/")?;
            words.get(slash.checked_sub(1)?)?.trim_start_matches(|c: char| !c.is_ascii_digit()).parse().ok()
        })
        .unwrap_or(-1.0)
}

fn demos(library: &Path) -> Vec<Value> {
    let o = lfd(&["demos", "--library", library.to_str().expect("a UTF-8 path"), "list", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let listed: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    listed["demos"].as_array().cloned().unwrap_or_default()
}

const START: Duration = Duration::from_mins(3);

#[test]
fn a_demo_recorded_with_keys_is_saved_found_and_played_back() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let tmux = Tmux::start(dir.path(), &library, "rope:1:3", "");
    tmux.wait_for("rope:1:3 |", START);
    tmux.wait_for("head camera", START);
    tmux.keys(&["Space"]);
    tmux.wait_for("REC teleop-", Duration::from_secs(30));
    // Jog the right gripper forward, left and down; a held key arrives as repeats.
    tmux.keys(&["w", "w", "w", "m", "a", "a", "f", "f"]);
    tmux.wait_for("segment 2 starts at", Duration::from_secs(5));
    std::thread::sleep(Duration::from_secs(2));
    let screen = tmux.keys_then_screen(&["Space"], "STOPPED");
    let latency = header_number(&screen, " ms");
    let fps = header_number(&screen, "fps");
    eprintln!("measured in tmux: {fps:?} redraws/s, key to motion {latency:?} ms");
    assert!(fps.is_some() && latency.is_some(), "the header reports both:\n{screen}");
    tmux.keys(&["Enter"]);
    tmux.wait_for("save the recording", Duration::from_secs(5));
    tmux.run(&["send-keys", "-t", "lfd", "-l", "three jogs"]);
    tmux.keys(&["Enter"]);
    tmux.wait_for("saved ", Duration::from_secs(10));
    tmux.keys(&["Tab"]);
    let screen = tmux.wait_for("demos: 1", Duration::from_secs(5));
    assert!(screen.contains("teleop-"), "{screen}");
    tmux.keys(&["p"]);
    tmux.wait_for("playing teleop-", Duration::from_mins(1));
    // Paused, seeked forward, then back (the scene is rebuilt and replayed to there).
    tmux.keys(&["Space"]);
    let at = playback_secs(&tmux.wait_for("paused ", Duration::from_secs(10)));
    tmux.keys(&["Right"]);
    let forward = tmux.wait_until(Duration::from_secs(20), |s| playback_secs(s) > at + 0.9);
    tmux.keys(&["Left"]);
    let back = tmux.wait_until(Duration::from_mins(1), |s| playback_secs(s) < playback_secs(&forward) - 0.9);
    assert!(back.contains("paused "), "still paused after seeking: {back}");
    tmux.keys(&["Space"]);
    tmux.wait_for("played to the end", Duration::from_mins(1));
    tmux.keys(&["q"]);
    assert_eq!(tmux.wait_exit(Duration::from_secs(20)), "0");

    let o = lfd(&["demos", "--library", library.to_str().unwrap(), "check"]);
    assert!(o.status.success(), "{}", text(&o));
    let listed = demos(&library);
    assert_eq!(listed.len(), 1, "{listed:?}");
    assert_eq!(listed[0]["source"], "teleop");
    assert_eq!(listed[0]["origin"], "rope:1:3", "recorded in the scene as laid out: {listed:?}");
    assert_eq!(listed[0]["notes"], "three jogs");
    assert!(listed[0]["duration_s"].as_f64().is_some_and(|d| d > 1.0), "{listed:?}");
    let id = listed[0]["id"].as_str().unwrap();
    let o = lfd(&["demos", "--library", library.to_str().unwrap(), "show", id, "--json"]);
    let shown: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    let starts: Vec<&str> =
        shown["segments"].as_array().unwrap().iter().filter_map(|s| s["starts_with"].as_str()).collect();
    assert!(starts.contains(&"mark segment 2"), "the mark starts a segment: {starts:?}");
}

#[test]
fn a_recorder_killed_mid_recording_leaves_a_recoverable_demo_and_sigterm_ends_it_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let lib = library.to_str().unwrap();
    let tmux = Tmux::start(dir.path(), &library, "rope:1:3", "");
    tmux.wait_for("rope:1:3 |", START);
    tmux.keys(&["Space"]);
    tmux.wait_for("REC teleop-", Duration::from_secs(30));
    tmux.keys(&["w", "w", "a"]);
    // Long enough for several of the writer's flushes (every 250 ms).
    std::thread::sleep(Duration::from_secs(2));
    tmux.signal("KILL");
    assert_eq!(tmux.wait_exit(Duration::from_secs(10)), "137");
    assert!(demos(&library).is_empty(), "nothing finished yet");
    let o = lfd(&["demos", "--library", lib, "recover"]);
    assert!(o.status.success(), "{}", text(&o));
    let listed = demos(&library);
    assert_eq!(listed.len(), 1, "{}", text(&o));
    assert!(listed[0]["notes"].as_str().is_some_and(|n| n.contains("recovered")), "{listed:?}");
    assert!(listed[0]["duration_s"].as_f64().is_some_and(|d| d > 0.5), "{listed:?}");
    let o = lfd(&["demos", "--library", lib, "check"]);
    assert!(o.status.success(), "{}", text(&o));

    // SIGTERM: the recorder ends by itself with status 0; the recording it had going
    // stays recoverable.
    drop(tmux);
    let tmux = Tmux::start(dir.path(), &library, "rope:1:3", "");
    tmux.wait_for("rope:1:3 |", START);
    tmux.keys(&["Space"]);
    tmux.wait_for("REC teleop-", Duration::from_secs(30));
    std::thread::sleep(Duration::from_secs(1));
    tmux.signal("TERM");
    assert_eq!(tmux.wait_exit(Duration::from_secs(20)), "0");
    let o = lfd(&["demos", "--library", lib, "recover"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(demos(&library).len(), 2);
}

#[test]
fn the_transfer_screen_ranks_the_library_plays_the_transfer_and_judges_it() {
    let dir = tempfile::tempdir().unwrap();
    let library = dir.path().join("library");
    let lib = library.to_str().unwrap();
    let o = lfd(&["demos", "--library", lib, "synthesize", "--step", "1", "--count", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    // A scene whose best demo the robot can follow (seen in `lfd transfer`).
    let rrd = dir.path().join("record.rrd");
    let tmux = Tmux::start(dir.path(), &library, "rope:1:5", &format!("--save {}", rrd.display()));
    tmux.wait_for("rope:1:5 |", START);
    // The screen follows the terminal's size: too small, it says so; larger, it fills it.
    tmux.run(&["resize-window", "-t", "lfd", "-x", "60", "-y", "20"]);
    tmux.wait_for("The terminal is 60x20: lfd record needs at least 80x24.", Duration::from_secs(10));
    tmux.run(&["resize-window", "-t", "lfd", "-x", "120", "-y", "40"]);
    let large = tmux.wait_for("rope:1:5 |", Duration::from_secs(10));
    let header = large.lines().next().unwrap_or_default();
    assert!(header.trim_end().chars().count() > 100, "the header spans 120 columns: {header:?}");
    assert!(large.lines().count() >= 39, "the screen fills 40 lines:\n{large}");
    tmux.run(&["resize-window", "-t", "lfd", "-x", "80", "-y", "24"]);
    // A stored scene is picked by its directory, a generated one by its name.
    let stored = dir.path().join("stored");
    let o =
        lfd(&["scene", "generate", "--task", "rope", "--step", "1", "--seed", "9", "--out", stored.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    tmux.keys(&["BTab", "s"]);
    tmux.wait_for("pick a test scene", Duration::from_secs(5));
    tmux.keys(&["BSpace"; 8]);
    tmux.run(&["send-keys", "-t", "lfd", "-l", stored.to_str().unwrap()]);
    tmux.keys(&["Enter"]);
    tmux.wait_for("laid from a stored scene", Duration::from_secs(30));
    tmux.keys(&["s"]);
    tmux.run(&["send-keys", "-t", "lfd", "-l", "rope:1:5"]);
    tmux.keys(&["Enter"]);
    tmux.wait_for("scene rope:1:5 |", Duration::from_secs(30));
    tmux.keys(&["Enter"]);
    // Two demos, no more than the exact fits' five: both are registered exactly.
    tmux.wait_for("exact 2/2", Duration::from_mins(1));
    tmux.wait_for("ranked 2 demos", Duration::from_mins(1));
    tmux.wait_for("playing transfer of rope-step1-", Duration::from_secs(30));
    // The transfer plays with the playback's keys: paused, it stays where it is.
    tmux.keys(&["Space"]);
    let paused = tmux.wait_for("paused ", Duration::from_secs(10));
    std::thread::sleep(Duration::from_secs(1));
    let (before, after) = (playback_secs(&paused), playback_secs(&tmux.screen()));
    assert!(
        before >= 0.0 && (after - before).abs() < 0.05,
        "a paused transfer stays where it is: {before} s, then {after} s"
    );
    tmux.keys(&["Space"]);
    let screen = tmux.wait_for("knot determinant", Duration::from_mins(1));
    assert!(screen.contains("SUCCESS") || screen.contains("FAILURE"), "{screen}");
    assert!(screen.contains("> 1 rope-step1-"), "the chosen demo is marked: {screen}");
    tmux.keys(&["q"]);
    assert_eq!(tmux.wait_exit(Duration::from_secs(20)), "0");
    // The session was streamed to Rerun: camera, arms, rope, and the transfer's stages.
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/rerun");
    let verify = Command::new(&venv).args(["rrd", "verify"]).arg(&rrd).output().expect("rerun rrd verify");
    assert!(verify.status.success(), "rerun rrd verify: {}", text(&verify));
    let printed = Command::new(&venv).args(["rrd", "print", "--verbose"]).arg(&rrd).output().expect("rerun rrd print");
    let printed = text(&printed);
    for entity in ["camera/image", "world/robot/arms", "world/rope", "ranking"] {
        assert!(printed.contains(entity), "no `{entity}` in the recording");
    }
}
