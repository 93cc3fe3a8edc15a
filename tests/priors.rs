//! End to end, headless: `lfd bench priors` on a few generated rope scenes, with and
//! without the appearance prior (paper Table III and Fig. 4), and its refusals.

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

#[test]
fn every_step_has_its_warp_errors_and_selection_its_curves_down_to_full_recall() {
    let o = lfd(&["bench", "priors", "--sources", "3", "--targets", "2", "--seed", "40", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!((v["source_seeds"].to_string(), v["target_seeds"].to_string()), ("[40,42]".into(), "[43,44]".into()));
    // 9 sources and 6 targets, each pair registered with and without the prior.
    assert_eq!(v["registrations"], 2 * 9 * 6);
    let steps = v["steps"].as_array().expect("steps");
    assert_eq!(steps.iter().map(|s| s["step"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 2, 3]);
    for s in steps {
        let pairs = s["pairs"].as_u64().unwrap();
        assert!((1..=6).contains(&pairs), "{s}");
        assert!(s["with_lower_error"].as_u64().unwrap() + s["without_lower_error"].as_u64().unwrap() <= pairs);
        for side in ["with", "without"] {
            let error = s[side]["error_cm_mean"].as_f64().unwrap();
            assert!(error > 0.0 && error < 100.0, "{s}");
            assert!(s[side]["bending_mean"].as_f64().unwrap() > 0.0, "{s}");
        }
        assert!(s["ground_truth_bending_mean"].as_f64().unwrap() >= 0.0);
        assert!((0.0..=1.0).contains(&s["sign_test_p"].as_f64().unwrap()));
    }
    // Straight ropes register to within centimetres of their ground-truth
    // correspondences; a rope matched end to end the wrong way round is off by tens.
    assert!(steps[0]["with"]["error_cm_median"].as_f64().unwrap() < 5.0, "{}", steps[0]);
    assert!(
        steps.iter().any(|s| s["with"]["error_cm_mean"] != s["without"]["error_cm_mean"]),
        "the prior changed no warp"
    );

    let selection = &v["selection"];
    assert_eq!(selection["sources"], 9);
    let targets = selection["targets"].as_u64().unwrap();
    assert!((1..=6).contains(&targets), "{selection}");
    for side in ["with", "without"] {
        let (precision, recall) = (numbers(&selection[side]["precision"]), numbers(&selection[side]["recall"]));
        assert_eq!((precision.len(), recall.len()), (9, 9));
        assert!((recall[8] - 1.0).abs() < 1e-12, "{recall:?}");
        assert!(recall.windows(2).all(|w| w[0] <= w[1]), "{recall:?}");
        // Interpolated precision never rises as the cut-off deepens.
        assert!(precision.windows(2).all(|w| w[0] >= w[1]), "{precision:?}");
        assert!(precision.iter().all(|p| (0.0..=1.0).contains(p)), "{precision:?}");
        let ap = selection[side]["average_precision"].as_f64().unwrap();
        assert!(ap > 0.0 && ap <= 1.0 && ap <= precision[0] + 1e-12, "{ap}");
        assert!(selection[side]["top_1"].as_u64().unwrap() <= targets);
    }
}

#[test]
fn the_tables_are_printed_for_every_step() {
    let o = lfd(&["bench", "priors", "--sources", "1", "--targets", "1", "--seed", "7"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("1 sources (seeds 7-7) and 1 targets (seeds 8-8) per step"), "{out}");
    assert!(out.contains("(paper Table III)") && out.contains("(paper Fig. 4)"), "{out}");
    for step in 1..=3 {
        let row = |l: &str| l.split_whitespace().take(2).collect::<Vec<_>>() == [step.to_string(), "1".into()];
        assert!(out.lines().any(row), "step {step}: {out}");
    }
}

#[test]
fn a_comparison_with_nothing_to_compare_is_refused_before_any_scene_is_made() {
    for (args, what) in [
        (&["--prior", "none"][..], "--prior none"),
        (&["--sources", "0"][..], "--sources"),
        (&["--seed", "18446744073709551610", "--sources", "30"][..], "--seed 18446744073709551610"),
    ] {
        let o = lfd(&[&["bench", "priors"][..], args].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(what), "{args:?}: {}", text(&o));
    }
}
