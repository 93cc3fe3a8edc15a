//! Golden tests against the independent numpy reference in
//! `python/reference/tps_reference.py` (which wrote the fixtures in `tests/fixtures/`).

// 3×3 blocks compared entry by entry read best as index loops.
#![allow(clippy::needless_range_loop)]

use lfd_registration::{Point, Regularization, TpsBasis};
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("reading {path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parsing {path}: {e}"))
}

fn points(v: &Value) -> Vec<Point> {
    v.as_array()
        .expect("array of points")
        .iter()
        .map(|p| {
            let c: Vec<f64> = p.as_array().expect("point").iter().map(|x| x.as_f64().expect("number")).collect();
            [c[0], c[1], c[2]]
        })
        .collect()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn max_abs_diff(a: &[Point], b: &[Point]) -> f64 {
    a.iter().zip(b).flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs())).fold(0.0, f64::max)
}

#[test]
fn weighted_fit_matches_numpy_reference() {
    let fx = fixture("tps_fit.json");
    let cases = fx["cases"].as_array().expect("cases");
    assert!(cases.len() >= 4);
    for case in cases {
        let name = case["name"].as_str().expect("name");
        let x = points(&case["x"]);
        let y = points(&case["y"]);
        let w = numbers(&case["w"]);
        let rot = numbers(&case["rot"]);
        let reg = Regularization { bend: case["bend"].as_f64().expect("bend"), rot: [rot[0], rot[1], rot[2]] };
        let basis = TpsBasis::new(&x, "source").expect("basis");
        let f = basis.fit(&y, Some(&w), &reg).expect("fit");
        let coef = points(&case["coefficients"]);
        let scale = coef.iter().flat_map(|p| p.iter()).fold(1.0_f64, |m, v| m.max(v.abs()));
        let d_coef = max_abs_diff(&f.coefficients, &coef);
        assert!(d_coef < 1e-8 * scale, "{name}: coefficients differ by {d_coef:e}");
        let lin = points(&case["linear"]);
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (f.linear[(i, j)] - lin[i][j]).abs() < 1e-8,
                    "{name}: linear[{i}][{j}] {} vs {}",
                    f.linear[(i, j)],
                    lin[i][j]
                );
            }
        }
        let tr = numbers(&case["translation"]);
        for k in 0..3 {
            assert!((f.translation[k] - tr[k]).abs() < 1e-8, "{name}: translation[{k}]");
        }
        let bend = case["bending_cost"].as_f64().expect("bending_cost");
        assert!(
            (f.bending_cost() - bend).abs() < 1e-8 * bend.max(1.0),
            "{name}: bending {} vs {bend}",
            f.bending_cost()
        );
        assert!(f.side_condition_violation() < 1e-10, "{name}: side conditions");
    }
}

fn tps_matches(name: &str, side: &str, got: &lfd_registration::Tps, want: &Value, tol: f64) {
    let coef = points(&want["coefficients"]);
    let scale = coef.iter().flat_map(|p| p.iter()).fold(1.0_f64, |m, v| m.max(v.abs()));
    let d = max_abs_diff(&got.coefficients, &coef);
    assert!(d < tol * scale, "{name} {side}: coefficients differ by {d:e} (scale {scale:e})");
    assert!(max_abs_diff(&got.control_points, &points(&want["control_points"])) < 1e-12);
    let lin = points(&want["linear"]);
    let tr = numbers(&want["translation"]);
    for i in 0..3 {
        for j in 0..3 {
            assert!((got.linear[(i, j)] - lin[i][j]).abs() < tol, "{name} {side}: linear[{i}][{j}]");
        }
        assert!((got.translation[i] - tr[i]).abs() < tol, "{name} {side}: translation[{i}]");
    }
}

#[test]
fn tps_rpm_matches_numpy_reference() {
    use lfd_registration::{ClassProbabilities, Cloud, RpmParams, Similarity, register};
    let fx = fixture("tps_rpm.json");
    let cases = fx["cases"].as_array().expect("cases");
    assert!(cases.len() >= 3);
    for case in cases {
        let name = case["name"].as_str().expect("name");
        let p = &case["params"];
        let rot = numbers(&p["rot"]);
        let params = RpmParams {
            iterations: p["n_iter"].as_u64().expect("n_iter") as usize,
            bend_init: p["reg_init"].as_f64().expect("reg_init"),
            bend_final: p["reg_final"].as_f64().expect("reg_final"),
            radius_init: p["rad_init"].as_f64().expect("rad_init"),
            radius_final: p["rad_final"].as_f64().expect("rad_final"),
            rot: [rot[0], rot[1], rot[2]],
            outlier: lfd_registration::correspondence::OutlierModel {
                prior: p["outlier_prior"].as_f64().expect("outlier_prior"),
                fraction: p["outlier_frac"].as_f64().expect("outlier_frac"),
            },
            sinkhorn_iterations: p["sinkhorn_iters"].as_u64().expect("sinkhorn_iters") as usize,
            sinkhorn_warm_start: false,
            bidirectional: true,
            prior: Some(Similarity::HistogramIntersection),
            beta: case["beta"].as_f64().unwrap_or(0.0),
            ..RpmParams::default()
        };
        let labels = |key: &str| -> Option<ClassProbabilities> {
            case[key].as_array().map(|rows| {
                let flat: Vec<f64> = rows.iter().flat_map(numbers).collect();
                ClassProbabilities::new(4, flat, "fixture").expect("labels")
            })
        };
        let source = Cloud::new(&points(&case["x"]), labels("x_labels"), "source").expect("source");
        let target = Cloud::new(&points(&case["y"]), labels("y_labels"), "target").expect("target");
        let reg = register(&source, &target, &params).expect("register");
        let bf = case["bending_f"].as_f64().expect("bending_f");
        let bg = case["bending_g"].as_f64().expect("bending_g");
        assert!(
            (reg.bending_forward - bf).abs() < 1e-6 * bf.max(1.0),
            "{name}: bending_f {} vs {bf}",
            reg.bending_forward
        );
        let got_bg = reg.bending_backward.expect("bidirectional");
        assert!((got_bg - bg).abs() < 1e-6 * bg.max(1.0), "{name}: bending_g {got_bg} vs {bg}");
        tps_matches(name, "f", &reg.forward, &case["f"], 1e-6);
        tps_matches(name, "g", reg.backward.as_ref().expect("backward"), &case["g"], 1e-6);
    }
}
