//! End to end, headless: `lfd bench priors` on a few generated rope and towel scenes,
//! with and without the appearance prior (paper Tables III and IV, Figs. 4 and 5), and
//! its refusals.

use std::process::{Command, Output};

use serde_json::Value;

fn lfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lfd")).args(args).output().expect("running lfd")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("an array").iter().map(|x| x.as_f64().expect("a number")).collect()
}

fn uint(v: &Value) -> u64 {
    v.as_u64().expect("a whole number")
}

fn float(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

fn string(v: &Value) -> &str {
    v.as_str().expect("a string")
}

/// Checks one step's rows of Table III or IV: its regions' errors and its bending.
fn check_step(s: &Value, regions: &[&str], max_pairs: u64) {
    let pairs = uint(&s["pairs"]);
    assert!((1..=max_pairs).contains(&pairs), "{s}");
    let errors = s["errors"].as_array().expect("errors");
    assert_eq!(errors.iter().map(|e| string(&e["region"])).collect::<Vec<_>>(), regions, "{s}");
    for e in errors {
        assert!(uint(&e["with_lower_error"]) + uint(&e["without_lower_error"]) <= pairs);
        for side in ["with", "without"] {
            let error = float(&e[side]["mean_cm"]);
            assert!(error > 0.0 && error < 100.0, "{s}");
        }
        assert!((0.0..=1.0).contains(&float(&e["sign_test_p"])));
    }
    for side in ["bending_with_mean", "bending_without_mean"] {
        assert!(float(&s[side]) > 0.0, "{s}");
    }
    assert!(float(&s["ground_truth_bending_mean"]) >= 0.0);
}

/// Checks Fig. 4 or 5: each side's mean curve over `sources` cut-offs.
fn check_selection(selection: &Value, sources: usize, max_targets: u64) {
    assert_eq!(selection["sources"], sources);
    let targets = uint(&selection["targets"]);
    assert!((1..=max_targets).contains(&targets), "{selection}");
    for side in ["with", "without"] {
        let (precision, recall) = (numbers(&selection[side]["precision"]), numbers(&selection[side]["recall"]));
        assert_eq!((precision.len(), recall.len()), (sources, sources));
        assert!((recall[sources - 1] - 1.0).abs() < 1e-12, "{recall:?}");
        assert!(recall.windows(2).all(|w| w[0] <= w[1]), "{recall:?}");
        // Interpolated precision never rises as the cut-off deepens.
        assert!(precision.windows(2).all(|w| w[0] >= w[1]), "{precision:?}");
        assert!(precision.iter().all(|p| (0.0..=1.0).contains(p)), "{precision:?}");
        let ap = float(&selection[side]["average_precision"]);
        assert!(ap > 0.0 && ap <= 1.0 && ap <= precision[0] + 1e-12, "{ap}");
        assert!(uint(&selection[side]["top_1"]) <= targets);
    }
}

/// The mean error of region `r` of `step`'s row, on `side`.
fn error(step: &Value, r: usize, side: &str) -> f64 {
    float(&step["errors"][r][side]["mean_cm"])
}

#[test]
fn every_step_has_its_warp_errors_and_selection_its_curves_down_to_full_recall() {
    let o = lfd(&["bench", "priors", "--sources", "3", "--targets", "2", "--seed", "40", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["task"], "rope");
    assert_eq!((v["source_seeds"].to_string(), v["target_seeds"].to_string()), ("[40,42]".into(), "[43,44]".into()));
    // 9 sources and 6 targets, each pair registered with and without the prior.
    assert_eq!(v["registrations"], 2 * 9 * 6);
    let steps = v["steps"].as_array().expect("steps");
    assert_eq!(steps.iter().map(|s| string(&s["name"])).collect::<Vec<_>>(), ["1", "2", "3"]);
    for s in steps {
        check_step(s, &["points"], 6);
    }
    // Straight ropes register to within centimetres of their ground-truth
    // correspondences; a rope matched end to end the wrong way round is off by tens.
    assert!(float(&steps[0]["errors"][0]["with"]["median_cm"]) < 5.0, "{}", steps[0]);
    assert!(
        steps.iter().any(|s| (error(s, 0, "with") - error(s, 0, "without")).abs() > 1e-9),
        "the prior changed no warp"
    );
    check_selection(&v["selection"], 9, 6);
}

#[test]
fn towels_are_measured_at_their_corners_and_edge_midpoints_within_each_state() {
    let o = lfd(&["bench", "priors", "--task", "towel", "--sources", "2", "--targets", "1", "--seed", "4", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["task"], "towel");
    assert_eq!(v["registrations"], 2 * 6 * 3);
    let steps = v["steps"].as_array().expect("steps");
    assert_eq!(steps.iter().map(|s| string(&s["name"])).collect::<Vec<_>>(), ["flat", "folded", "crumpled"]);
    for s in steps {
        // Only the two sources of the target's state have a ground truth.
        assert_eq!(s["pairs"], 2, "{s}");
        check_step(s, &["corners", "midpoints"], 2);
    }
    // A flat towel's ground truth is a rigid motion: no bending. Its corners are labelled
    // corners, and with the prior they register to within a couple of centimetres, closer
    // than without it; a corner matched to an edge's middle is 16 cm off.
    let flat = &steps[0];
    assert!(float(&flat["ground_truth_bending_mean"]) < 1e-3, "{flat}");
    assert!(error(flat, 0, "with") < 3.0 && error(flat, 0, "with") < error(flat, 0, "without"), "{flat}");
    // A folded towel is not rigidly a flat one: its ground truth bends.
    assert!(float(&steps[1]["ground_truth_bending_mean"]) > 1e-3, "{}", steps[1]);
    // Every target has its state's two sources among the six.
    check_selection(&v["selection"], 6, 3);
    assert_eq!(v["selection"]["targets"], 3);
}

#[test]
fn the_tables_are_printed_for_every_step() {
    let o = lfd(&["bench", "priors", "--sources", "1", "--targets", "1", "--seed", "7"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("1 sources (seeds 7-7) and 1 targets (seeds 8-8) per step"), "{out}");
    assert!(out.contains("(paper Table III)") && out.contains("(paper Fig. 4)"), "{out}");
    assert!(out.contains("D_points") && out.contains("bending of f"), "{out}");
    for step in 1..=3 {
        let row = |l: &str| l.split_whitespace().take(2).collect::<Vec<_>>() == [step.to_string(), "1".into()];
        assert!(out.lines().any(row), "step {step}: {out}");
    }
}

#[test]
fn a_comparison_with_nothing_to_compare_is_refused_before_any_scene_is_made() {
    for (args, what) in [
        (&["--prior", "none"][..], "--prior none"),
        (&["--task", "cloth"][..], "task `cloth`: rope or towel expected"),
        (&["--sources", "0"][..], "--sources"),
        (&["--seed", "18446744073709551610", "--sources", "30"][..], "--seed 18446744073709551610"),
    ] {
        let o = lfd(&[&["bench", "priors"][..], args].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(what), "{args:?}: {}", text(&o));
    }
}
