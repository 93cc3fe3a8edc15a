//! TPS-RPM recovers known deformations, with and without appearance priors.

use lfd_registration::synthetic::{SmoothWarp, rope, rope_pair, sheet};
use lfd_registration::{ClassProbabilities, Cloud, Point, RpmParams, Similarity, register};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn mean_error(f: &lfd_registration::Tps, x: &[Point], truth: &SmoothWarp) -> f64 {
    x.iter()
        .map(|p| {
            let (a, b) = (f.eval(p), truth.apply(p));
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / x.len() as f64
}

/// Registers two unlabelled clouds.
fn register_plain(x: &[Point], y: &[Point], params: &RpmParams) -> lfd_registration::Registration {
    register(&Cloud::new(x, None, "source").expect("source"), &Cloud::new(y, None, "target").expect("target"), params)
        .expect("register")
}

#[test]
fn recovers_a_smooth_deformation_of_a_rope() {
    for seed in 0..8 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (x, y, truth) = rope_pair(&mut rng, 80);
        let reg = register_plain(&x, &y, &RpmParams::default());
        let err = mean_error(&reg.forward, &x, &truth);
        // The target resamples the curve between the source's points (spacing 1.3 cm),
        // so correspondences are only defined up to about half a spacing.
        assert!(err < 0.012, "seed {seed}: mean error {err:.4} m");
        assert!(reg.residual_m < 0.01, "seed {seed}: residual {}", reg.residual_m);
    }
}

#[test]
fn recovers_a_smooth_deformation_of_a_sheet() {
    for seed in 0..4 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // A 40 cm towel sampled every 2.9 cm (about the 2.5 cm voxel grid of real
        // scenes), draped by bumps up to 5 cm high, turned by up to 0.15 rad and moved.
        let x = sheet(&mut rng, 15, 15, 0.4, 0.001);
        let truth = SmoothWarp::random(&mut rng, &x, 0.15, 0.1, 0.05, 0.15, true);
        let y = truth.apply_all(&sheet(&mut rng, 16, 14, 0.4, 0.001));
        let reg = register_plain(&x, &y, &RpmParams::default());
        let err = mean_error(&reg.forward, &x, &truth);
        let before = mean_error(&lfd_registration::Tps::identity(), &x, &truth);
        // In the plane a flat sheet's interior can slide unseen; the error that remains
        // is about half the sampling spacing.
        assert!(
            err < 0.018 && err < 0.35 * before,
            "seed {seed}: mean error {err:.4} m (before registration {before:.4} m)"
        );
    }
}

#[test]
fn one_way_variant_recovers_a_rope_too() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (x, y, truth) = rope_pair(&mut rng, 80);
    let params = RpmParams { bidirectional: false, ..RpmParams::default() };
    let reg = register_plain(&x, &y, &params);
    assert!(reg.backward.is_none() && reg.bending_backward.is_none());
    let err = mean_error(&reg.forward, &x, &truth);
    assert!(err < 0.015, "mean error {err:.4} m");
}

#[test]
fn registration_does_not_depend_on_where_the_clouds_are_or_their_units() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (x, y, _) = rope_pair(&mut rng, 60);
    let params = RpmParams::default();
    let base = register_plain(&x, &y, &params);
    // Far from the origin and in millimetres.
    let moved = |p: &Point| [1000.0 * (p[0] + 40.0), 1000.0 * (p[1] - 25.0), 1000.0 * (p[2] + 3.0)];
    let xm: Vec<Point> = x.iter().map(moved).collect();
    let ym: Vec<Point> = y.iter().map(moved).collect();
    let far = register_plain(&xm, &ym, &params);
    assert!((far.bending_forward - base.bending_forward).abs() < 1e-6 * base.bending_forward.max(1e-3));
    for p in &x {
        let (a, b) = (moved(&base.forward.eval(p)), far.forward.eval(&moved(p)));
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-4, "{a:?} vs {b:?}");
        }
    }
}

/// A rope on the table whose two halves differ only in their labels: an S-curve is
/// symmetric under a half turn, so geometry alone cannot tell which way round a copy
/// turned by 180 degrees lies (the paper's Fig. 3). Labels: endpoints (class 0) at both
/// ends and a crossing (class 1) a quarter of the way along; the rest regular (class 2).
fn labelled_s_curve(n: usize) -> (Vec<Point>, Vec<f64>) {
    let points: Vec<Point> = (0..n)
        .map(|i| {
            let t = i as f64 / (n - 1) as f64 * 2.0 - 1.0;
            [0.45 * t, 0.18 * (std::f64::consts::PI * t).sin(), 0.76]
        })
        .collect();
    let mut probs = Vec::with_capacity(n * 4);
    for i in 0..n {
        let s = i as f64 / (n - 1) as f64;
        let class = if !(0.06..=0.94).contains(&s) {
            0
        } else if (0.18..=0.32).contains(&s) {
            1
        } else {
            2
        };
        for c in 0..4 {
            probs.push(if c == class { 0.85 } else { 0.05 });
        }
    }
    (points, probs)
}

#[test]
fn appearance_prior_resolves_the_half_turn_ambiguity() {
    let n = 70;
    let (x, px) = labelled_s_curve(n);
    // The target is the same rope turned by 180 degrees about the vertical through its
    // centre, moved on the table, and sampled slightly differently.
    let (y0, py) = labelled_s_curve(n - 3);
    let turn = |p: &Point| [-p[0] + 0.1, -p[1] - 0.05, p[2]];
    let y: Vec<Point> = y0.iter().map(turn).collect();
    let labels = |p: Vec<f64>| ClassProbabilities::new(4, p, "labels").expect("labels");
    let source = Cloud::new(&x, Some(labels(px)), "source").expect("source");
    let target = Cloud::new(&y, Some(labels(py)), "target").expect("target");
    let error = |reg: &lfd_registration::Registration| {
        x.iter()
            .map(|p| {
                let (a, b) = (reg.forward.eval(p), turn(p));
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
            })
            .sum::<f64>()
            / n as f64
    };
    // Geometry alone: the unturned start and the half-turned start both end at a rigid,
    // perfect fit of the shape, at the same cost; only one maps each point to its own.
    let geometric = |turns| {
        register(&source, &target, &RpmParams { prior: None, turns, ..RpmParams::default() }).expect("without prior")
    };
    let (stay, both) = (geometric(1), geometric(2));
    assert!(error(&stay) > 0.3, "the unturned start keeps the rope the wrong way round; error {:.3} m", error(&stay));
    assert!(
        (stay.cost(&RpmParams::default()) - both.cost(&RpmParams::default())).abs() < 0.01,
        "both alignments cost the same: {} vs {}",
        stay.cost(&RpmParams::default()),
        both.cost(&RpmParams::default())
    );
    // With the labels the half-turned alignment is the one whose endpoints and crossing
    // agree, for either similarity.
    for similarity in [Similarity::HistogramIntersection, Similarity::SymmetricKl] {
        let params = RpmParams { prior: Some(similarity), turns: 2, ..RpmParams::default() };
        let with = register(&source, &target, &params).expect("with prior");
        assert!(error(&with) < 0.02, "{similarity:?}: error {:.3} m", error(&with));
        assert!(with.appearance.expect("labels") < 0.05, "{similarity:?}: appearance {:?}", with.appearance);
        assert!(with.bending_forward < 0.05, "{similarity:?}: bending {}", with.bending_forward);
    }
}

#[test]
fn a_rope_registers_to_itself_with_zero_cost() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x = rope(&mut rng, 60, 1.0, 0.002);
    let c = Cloud::new(&x, None, "x").expect("x");
    let reg = register(&c, &c, &RpmParams::default()).expect("self");
    assert!(
        reg.bending_forward < 1e-3 && reg.bending_backward.expect("bidirectional") < 1e-3,
        "{} {:?}",
        reg.bending_forward,
        reg.bending_backward
    );
    for p in &x {
        let q = reg.forward.eval(p);
        assert!(((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt() < 2e-3);
    }
}
