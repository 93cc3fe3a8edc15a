//! End-to-end tests of the `lfd` binary: every subcommand on files it did not write,
//! and what it does with bad input (exit codes, messages, files left untouched).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use lfd_registration::synthetic::rope_pair;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

fn lfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lfd")).args(args).output().expect("running lfd")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Class count and the probabilities of point i.
type Labels<'a> = (usize, &'a dyn Fn(usize) -> Vec<f64>);

/// An ASCII PLY written by hand (not by lfd), optionally with class probabilities.
fn write_ply(path: &Path, points: &[[f64; 3]], probs: Option<Labels<'_>>) {
    let mut s = format!("ply\nformat ascii 1.0\ncomment test cloud\nelement vertex {}\n", points.len());
    s += "property double x\nproperty double y\nproperty double z\n";
    if let Some((k, _)) = probs {
        for c in 0..k {
            let _ = writeln!(s, "property float prob_{c}");
        }
    }
    s += "end_header\n";
    for (i, p) in points.iter().enumerate() {
        let _ = write!(s, "{} {} {}", p[0], p[1], p[2]);
        if let Some((_, f)) = probs {
            for v in f(i) {
                let _ = write!(s, " {v}");
            }
        }
        s += "\n";
    }
    std::fs::write(path, s).expect("writing ply");
}

fn read_ply_points(path: &Path) -> Vec<[f64; 3]> {
    // Warped clouds are binary little-endian doubles, one vertex after another.
    let bytes = std::fs::read(path).expect("reading ply");
    let end = bytes.windows(11).position(|w| w == b"end_header\n").expect("header") + 11;
    let header = String::from_utf8_lossy(&bytes[..end]).into_owned();
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .expect("vertex count")
        .trim()
        .parse()
        .expect("count");
    let floats = header.lines().filter(|l| l.starts_with("property float")).count();
    let stride = 24 + 4 * floats;
    (0..n)
        .map(|i| {
            let at = |k: usize| {
                f64::from_le_bytes(
                    bytes[end + i * stride + 8 * k..end + i * stride + 8 * k + 8].try_into().expect("8 bytes"),
                )
            };
            [at(0), at(1), at(2)]
        })
        .collect()
}

fn labels_of(n: usize) -> impl Fn(usize) -> Vec<f64> {
    move |i| {
        let s = i as f64 / (n - 1) as f64;
        if (0.06..=0.94).contains(&s) { vec![0.05, 0.05, 0.85, 0.05] } else { vec![0.85, 0.05, 0.05, 0.05] }
    }
}

struct Scene {
    dir: tempfile::TempDir,
}

impl Scene {
    fn new() -> Self {
        Self { dir: tempfile::tempdir().expect("tempdir") }
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn s(&self, name: &str) -> String {
        self.path(name).to_string_lossy().into_owned()
    }
}

#[test]
fn fit_and_warp_recover_an_affine_map() {
    let sc = Scene::new();
    let x: Vec<[f64; 3]> = (0..30)
        .map(|i| {
            let t = f64::from(i);
            [(0.37 * t).sin(), (0.71 * t).cos(), (0.13 * t).sin() * 0.5]
        })
        .collect();
    let map = |p: &[f64; 3]| [1.1 * p[0] + 0.1 * p[1] + 2.0, -0.05 * p[0] + 0.95 * p[1] - 1.0, p[2] + 0.3];
    let y: Vec<[f64; 3]> = x.iter().map(map).collect();
    write_ply(&sc.path("src.ply"), &x, None);
    write_ply(&sc.path("dst.ply"), &y, None);
    let o = lfd(&["fit", &sc.s("src.ply"), &sc.s("dst.ply"), "--bend", "1e-6", "--rot", "0", "--out", &sc.s("w.json")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w: Value = serde_json::from_str(&std::fs::read_to_string(sc.path("w.json")).expect("warp")).expect("json");
    assert_eq!(w["type"], "tps3");
    assert!(w["bending_cost"].as_f64().expect("bending").abs() < 1e-9);
    assert!((w["linear"][0][0].as_f64().expect("linear") - 1.1).abs() < 1e-6);
    assert_eq!(w["control_points"].as_array().expect("control points").len(), 30);
    let o = lfd(&["warp", &sc.s("w.json"), &sc.s("src.ply"), &sc.s("out.ply")]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (p, q) in read_ply_points(&sc.path("out.ply")).iter().zip(&y) {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-6), "{p:?} vs {q:?}");
    }
}

#[test]
fn register_with_labels_writes_the_warp_the_warped_cloud_and_json() {
    let sc = Scene::new();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (x, y, _) = rope_pair(&mut rng, 60);
    write_ply(&sc.path("x.ply"), &x, Some((4, &labels_of(x.len()))));
    write_ply(&sc.path("y.ply"), &y, Some((4, &labels_of(y.len()))));
    let o = lfd(&[
        "register",
        &sc.s("x.ply"),
        &sc.s("y.ply"),
        "--out",
        &sc.s("w.json"),
        "--warped",
        &sc.s("xw.ply"),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).expect("one JSON object");
    assert_eq!(v["prior"], "histogram");
    assert!(v["seconds"].as_f64().expect("seconds") > 0.0);
    assert!(v["cost"].as_f64().expect("cost") < 1.0);
    assert!(v["appearance"].as_f64().is_some() && v["bending_backward"].as_f64().is_some());
    let w: Value = serde_json::from_str(&std::fs::read_to_string(sc.path("w.json")).expect("warp")).expect("json");
    assert_eq!(w["backward"]["type"], "tps3");
    assert_eq!(w["iterations"], 20);
    // The warped source lies on the target: every warped point is near some target point.
    for p in read_ply_points(&sc.path("xw.ply")) {
        let d = y
            .iter()
            .map(|q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 0.02, "warped point {p:?} is {d:.3} m from the target");
    }
    // Without the prior the same command reports no appearance term.
    let o = lfd(&[
        "register",
        &sc.s("x.ply"),
        &sc.s("y.ply"),
        "--prior",
        "none",
        "--one-way",
        "--iterations",
        "10",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).expect("json");
    assert!(v["prior"].is_null() && v["appearance"].is_null() && v["bending_backward"].is_null());
    assert_eq!(v["iterations"], 10);
}

#[test]
fn warp_poses_keeps_rotations_orthonormal() {
    let sc = Scene::new();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (x, y, _) = rope_pair(&mut rng, 50);
    write_ply(&sc.path("x.ply"), &x, None);
    write_ply(&sc.path("y.ply"), &y, None);
    assert!(lfd(&["register", &sc.s("x.ply"), &sc.s("y.ply"), "--out", &sc.s("w.json")]).status.success());
    let poses: Vec<[[f64; 4]; 4]> = x
        .iter()
        .step_by(10)
        .map(|p| [[1.0, 0.0, 0.0, p[0]], [0.0, -1.0, 0.0, p[1]], [0.0, 0.0, -1.0, p[2] + 0.05], [0.0, 0.0, 0.0, 1.0]])
        .collect();
    std::fs::write(sc.path("poses.json"), serde_json::to_string(&poses).expect("json")).expect("write");
    let o = lfd(&["warp", &sc.s("w.json"), "--poses", &sc.s("poses.json"), &sc.s("out.json")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out: Vec<[[f64; 4]; 4]> =
        serde_json::from_str(&std::fs::read_to_string(sc.path("out.json")).expect("read")).expect("poses");
    assert_eq!(out.len(), poses.len());
    for m in &out {
        let r = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
        assert!(
            (r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-9 && (r.determinant() - 1.0).abs() < 1e-9
        );
        assert!(m[3].iter().zip([0.0, 0.0, 0.0, 1.0]).all(|(a, b)| (a - b).abs() < 1e-12), "{:?}", m[3]);
    }
}

#[test]
fn rank_puts_the_source_of_the_scene_first() {
    let sc = Scene::new();
    let mut sources = Vec::new();
    let mut target = Vec::new();
    for seed in 0..6u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(10 + seed);
        let (x, y, _) = rope_pair(&mut rng, 60);
        let name = format!("s{seed}.ply");
        write_ply(&sc.path(&name), &x, None);
        sources.push(sc.s(&name));
        if seed == 3 {
            target = y;
        }
    }
    write_ply(&sc.path("t.ply"), &target, None);
    let mut args = vec!["rank".to_owned(), sc.s("t.ply"), "--json".to_owned(), "--exact".to_owned(), "2".to_owned()];
    args.extend(sources.iter().cloned());
    let o = lfd(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).expect("json");
    let ranking = v["ranking"].as_array().expect("ranking");
    assert_eq!(ranking.len(), 6);
    assert_eq!(ranking[0]["source"], sources[3]);
    assert_eq!(ranking[0]["exact"], true);
    assert_eq!(ranking[2]["exact"], false);
}

#[test]
fn rank_refuses_a_source_without_labels_among_labelled_ones_and_ranks_them_all_without_the_prior() {
    let sc = Scene::new();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (x, y, _) = rope_pair(&mut rng, 60);
    let labels = labels_of(60);
    write_ply(&sc.path("t.ply"), &y, Some((4, &labels)));
    write_ply(&sc.path("labelled.ply"), &x, Some((4, &labels)));
    write_ply(&sc.path("plain.ply"), &x, None);
    let (t, a, b) = (sc.s("t.ply"), sc.s("labelled.ply"), sc.s("plain.ply"));
    fails(&["rank", &t, &a, &b], 1, &["plain.ply", "no class probabilities", "--prior none"]);
    let o = lfd(&["rank", &t, &a, &b, "--prior", "none", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).expect("json");
    assert_eq!(v["ranking"].as_array().map(Vec::len), Some(2));
}

#[test]
fn bench_runs_small() {
    let o = lfd(&["bench", "registration", "--points", "40", "--pairs", "6", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(stdout(&o).trim()).expect("json");
    assert!(v["screening_fits_per_s"].as_f64().expect("fits/s") > 0.0);
    assert!(v["ranking_fits_per_s"].as_f64().expect("ranking fits/s") > 0.0);
    assert!(v["exact_ms_per_pair"].as_f64().expect("ms") > 0.0);
}

/// Runs lfd and checks that it failed with `code` and a message containing every `words`.
fn fails(args: &[&str], code: i32, words: &[&str]) {
    let o = lfd(args);
    assert_eq!(o.status.code(), Some(code), "lfd {args:?}: {}", stderr(&o));
    let e = stderr(&o);
    for w in words {
        assert!(e.contains(w), "lfd {args:?}: message {e:?} lacks {w:?}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn counts_of_nothing_are_refused_naming_the_flag() {
    let sc = Scene::new();
    let library = sc.s("library");
    let refused: [(&[&str], &str); 7] = [
        (&["demos", "--library", &library, "synthesize", "--count", "0"], "--count"),
        (&["demos", "--library", &library, "synthesize", "--tries", "0"], "--tries"),
        (&["demo", "--library", &library, "--demos", "0"], "--demos"),
        (&["bench", "transfer", "--library", &library, "--scenes", "0"], "--scenes"),
        (&["bench", "knot", "--library", &library, "--trials", "0"], "--trials"),
        (&["bench", "demos", "--demos", "0"], "--demos"),
        (&["bench", "demos", "--seconds", "0"], "--seconds"),
    ];
    for (args, flag) in refused {
        fails(args, 2, &[flag, "'0'"]);
    }
    assert!(!sc.path("library").exists(), "a refused command made the library");
}

#[test]
fn a_library_that_is_a_file_is_refused_naming_it_and_left_as_it_is() {
    let sc = Scene::new();
    let file = sc.path("notes.txt");
    std::fs::write(&file, "not a library").unwrap();
    let f = sc.s("notes.txt");
    let refused: [&[&str]; 7] = [
        &["demos", "--library", &f, "list"],
        &["demos", "--library", &f, "synthesize", "--step", "1", "--count", "1"],
        &["transfer", "--generate", "rope:2:3", "--library", &f],
        &["bench", "transfer", "--library", &f, "--scenes", "1"],
        &["bench", "knot", "--library", &f, "--trials", "1"],
        &["demo", "--library", &f],
        &["record", "--library", &f],
    ];
    for args in refused {
        fails(args, 2, &["--library", "notes.txt", "a demo library is a directory"]);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a library");
}

#[test]
fn bad_input_gets_clear_errors_and_leaves_no_output() {
    let sc = Scene::new();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (x, y, _) = rope_pair(&mut rng, 30);
    write_ply(&sc.path("x.ply"), &x, None);
    write_ply(&sc.path("y.ply"), &y, None);
    let (xs, ys) = (sc.s("x.ply"), sc.s("y.ply"));
    write_ply(&sc.path("empty.ply"), &[], None);
    write_ply(&sc.path("three.ply"), &x[..3], None);
    let mut dup = x.clone();
    dup[7] = dup[2];
    write_ply(&sc.path("dup.ply"), &dup, None);
    std::fs::write(sc.path("nan.ply"), "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 nan 0\n").expect("write");
    std::fs::write(sc.path("garbage.ply"), "this is not a point cloud\n").expect("write");
    let bytes = std::fs::read(sc.path("x.ply")).expect("read");
    std::fs::write(sc.path("cut.ply"), &bytes[..bytes.len() / 2]).expect("write");
    write_ply(&sc.path("x4.ply"), &x, Some((4, &labels_of(x.len()))));
    write_ply(&sc.path("y3.ply"), &y, Some((3, &|_| vec![0.2, 0.3, 0.5])));
    let flat: Vec<[f64; 3]> = x.iter().map(|p| [p[0], p[1], 0.75]).collect();
    write_ply(&sc.path("flat.ply"), &flat, None);
    std::fs::write(sc.path("keep.json"), "precious").expect("write");

    fails(&["register", &sc.s("empty.ply"), &ys], 1, &["empty.ply", "0 points"]);
    fails(&["register", &sc.s("three.ply"), &ys], 1, &["three.ply", "4 or more"]);
    fails(
        &["register", &sc.s("dup.ply"), &ys, "--out", &sc.s("keep.json")],
        1,
        &["dup.ply", "points 2 and 7 coincide"],
    );
    fails(&["register", &sc.s("nan.ply"), &ys], 1, &["nan.ply", "vertex 1", "not finite"]);
    fails(&["register", &sc.s("garbage.ply"), &ys], 1, &["garbage.ply"]);
    fails(&["register", &xs, &sc.s("cut.ply")], 1, &["cut.ply", "vertex"]);
    fails(
        &["register", &sc.s("x4.ply"), &sc.s("y3.ply"), "--out", &sc.s("keep.json")],
        1,
        &["4 class probabilities", "3"],
    );
    fails(&["register", &xs, &sc.s("missing.ply")], 1, &["missing.ply"]);
    fails(
        &["fit", &sc.s("flat.ply"), &ys, "--bend", "0.01", "--rot", "0", "--out", &sc.s("keep.json")],
        1,
        &["undetermined", "3 of the 4"],
    );
    fails(&["fit", &xs, &sc.s("three.ply"), "--bend", "0.01", "--out", &sc.s("w.json")], 1, &["30 points", "3"]);
    fails(&["fit", &xs, &ys, "--bend", "-1", "--out", &sc.s("w.json")], 2, &["--bend", "> 0"]);
    fails(&["fit", &xs, &ys, "--bend", "0.1", "--rot", "1,2", "--out", &sc.s("w.json")], 2, &["--rot", "three"]);
    fails(&["register", &xs, &ys, "--iterations", "0"], 2, &["--iterations"]);
    fails(&["register", &xs, &ys, "--prior", "magic"], 2, &["--prior"]);
    fails(&["register", &xs, &ys, "--no-such-flag"], 2, &["--no-such-flag"]);
    fails(&["warp", &sc.s("keep.json"), &xs, &sc.s("o.ply")], 1, &["keep.json"]);
    // One file named twice among the outputs, or a directory, is refused before anything
    // is written.
    let here = format!("{}/./keep.json", sc.dir.path().display());
    fails(&["register", &xs, &ys, "--out", &sc.s("keep.json"), "--warped", &here], 2, &["named twice"]);
    fails(&["register", &xs, &ys, "--out", &sc.s("keep.json"), "--warped", &sc.s("")], 2, &["a directory"]);
    // Nothing was written by the failed commands, and the file they were asked to
    // overwrite is as it was.
    assert_eq!(std::fs::read_to_string(sc.path("keep.json")).expect("read"), "precious");
    assert!(!sc.path("w.json").exists() && !sc.path("o.ply").exists());
    let leftovers: Vec<_> = std::fs::read_dir(sc.dir.path())
        .expect("dir")
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn the_front_binary_runs_registration_without_libtorch_and_hands_on_the_rest() {
    let front = Path::new(env!("CARGO_BIN_EXE_lfd"));
    let ldd = Command::new("ldd").arg(front).output().expect("running ldd");
    let libraries = stdout(&ldd);
    assert!(ldd.status.success() && libraries.contains("libc.so"), "ldd lfd: {libraries}");
    assert!(!libraries.contains("libtorch") && !libraries.contains("libpython"), "lfd links {libraries}");
    // Every other command reaches lfd-full, which names itself lfd.
    let o = lfd(&["scene", "--help"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("Usage: lfd scene"), "{}", stdout(&o));
    // Alone, the front runs the registration commands and says what it misses for the rest.
    let dir = tempfile::tempdir().expect("tempdir");
    let alone = dir.path().join("lfd");
    std::fs::copy(front, &alone).expect("copying lfd");
    let o = Command::new(&alone).args(["rank", "--help"]).output().expect("running lfd");
    assert!(o.status.success() && stdout(&o).contains("Usage: lfd rank"), "{}", stderr(&o));
    let o = Command::new(&alone).args(["scene", "--help"]).output().expect("running lfd");
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("cannot start") && e.contains("lfd-full"), "{e}");
}

#[test]
fn a_reader_that_goes_away_ends_the_listing_quietly() {
    use std::os::unix::process::ExitStatusExt as _;
    use std::process::Stdio;
    let dir = tempfile::tempdir().expect("tempdir");
    let library = dir.path().join("library");
    std::fs::create_dir(&library).expect("library");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lfd"))
        .args(["demos", "--library", library.to_str().expect("UTF-8"), "list", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("running lfd");
    // Closed before anything is written, as `| head -0` would.
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("waiting for lfd");
    assert!(o.status.success() || o.status.signal() == Some(libc::SIGPIPE), "{:?}: {}", o.status, stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}
