//! The two-pass ranking (screening every source, exact registration of the best few)
//! picks the winner that exact registration of every source picks.

use lfd_registration::synthetic::{SmoothWarp, rope, rope_pair};
use std::sync::Mutex;

use lfd_registration::{
    Candidate, Cloud, RankEntry, RankParams, RegistrationError, exact_count, rank, rank_clouds, rank_clouds_observed,
};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const POINTS: usize = 80;

fn candidate(points: &[[f64; 3]], params: &RankParams) -> Candidate {
    Candidate::new(Cloud::new(points, None, "cloud").expect("cloud"), params).expect("candidate")
}

/// A deformed instance of `base`: bent, turned and moved on the table, resampled.
fn instance(rng: &mut ChaCha8Rng, base: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let warp = SmoothWarp::random(rng, base, 0.4, 0.15, 0.04, 0.15, false);
    base.windows(2)
        .map(|w| {
            let t = rng.random_range(0.2..0.8);
            warp.apply(&[
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
                w[0][2] + t * (w[1][2] - w[0][2]),
            ])
        })
        .collect()
}

#[test]
fn screening_then_exact_top_k_picks_the_exact_winner() {
    let params = RankParams::default();
    let exhaustive = RankParams { top_k: usize::MAX, ..RankParams::default() };
    // Ten rope configurations, each demonstrated three times (three deformed
    // instances), and four new instances of each as test scenes: the best demo is one of
    // three siblings, a close call that the screening pass must not get wrong.
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut library = Vec::new();
    let mut targets = Vec::new();
    for _ in 0..10 {
        let base = rope(&mut rng, POINTS + 1, 1.0, 0.002);
        for _ in 0..3 {
            library.push(candidate(&instance(&mut rng, &base), &params));
        }
        for _ in 0..4 {
            targets.push(candidate(&instance(&mut rng, &base), &params));
        }
    }
    let mut agree = 0;
    for target in &targets {
        let fast = rank(target, &library, &params).expect("rank");
        let exact = rank(target, &library, &exhaustive).expect("exhaustive rank");
        assert!(exact.entries.iter().all(|e| e.exact));
        assert_eq!(fast.entries.len(), library.len());
        assert!(fast.entries[..params.top_k].iter().all(|e| e.exact) && !fast.entries[params.top_k].exact);
        if fast.entries[0].source == exact.entries[0].source {
            agree += 1;
        }
    }
    let share = f64::from(agree) / targets.len() as f64;
    eprintln!("two-pass ranking agreed with the exhaustive winner for {agree} of {} targets", targets.len());
    assert!(
        share >= 0.95,
        "the two-pass ranking picked the exhaustive winner for {agree} of {} targets",
        targets.len()
    );
}

#[test]
fn ranking_orders_by_cost_and_reports_bad_sources() {
    let params = RankParams::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (x, y, _) = rope_pair(&mut rng, POINTS);
    let target = candidate(&y, &params);
    let sources: Vec<Candidate> = (0..8u64)
        .map(|s| {
            let mut rng = ChaCha8Rng::seed_from_u64(50 + s);
            candidate(&rope(&mut rng, POINTS, 1.0, 0.002), &params)
        })
        .chain(std::iter::once(candidate(&x, &params)))
        .collect();
    let ranking = rank(&target, &sources, &params).expect("rank");
    assert_eq!(ranking.entries[0].source, 8, "the rope the target was made from wins");
    let exact: Vec<f64> = ranking.entries.iter().filter(|e| e.exact).map(|e| e.cost).collect();
    assert!(exact.windows(2).all(|w| w[0] <= w[1]), "exact costs ascend: {exact:?}");
    assert!(matches!(rank(&target, &[], &params), Err(RegistrationError::TooFewPoints { .. })));
    // Preparing each source on the fly gives the same ranking.
    let clouds: Vec<Cloud> = sources.iter().map(|c| c.cloud().clone()).collect();
    let once = rank_clouds(&target, &clouds, &params).expect("rank_clouds");
    assert_eq!(once.entries, ranking.entries);

    // Observed, every source is heard of once screened and the winners once more, exact,
    // with the costs the ranking reports.
    let heard = Mutex::new(Vec::<RankEntry>::new());
    let observed = rank_clouds_observed(&target, &clouds, &params, &|e| heard.lock().expect("lock").push(e.clone()))
        .expect("rank_clouds_observed");
    assert_eq!(observed.entries, ranking.entries);
    let heard = heard.into_inner().expect("lock");
    assert_eq!(heard.len(), clouds.len() + exact_count(clouds.len(), &params));
    let mut screened: Vec<usize> = heard.iter().filter(|e| !e.exact).map(|e| e.source).collect();
    screened.sort_unstable();
    assert_eq!(screened, (0..clouds.len()).collect::<Vec<_>>());
    assert!(heard[..clouds.len()].iter().all(|e| !e.exact), "screening is heard of before the exact fits");
    let exact_of = |entries: &[RankEntry]| {
        let mut exact: Vec<RankEntry> = entries.iter().filter(|e| e.exact).cloned().collect();
        exact.sort_by_key(|e| e.source);
        exact
    };
    assert_eq!(exact_of(&heard), exact_of(&ranking.entries));
    assert_eq!(exact_of(&heard).len(), exact_count(clouds.len(), &params));
    assert_eq!(exact_count(3, &params), 3, "no more sources than top_k: all exact");
}

#[test]
fn label_histograms_far_from_the_target_s_rank_a_source_down_by_their_weight() {
    use lfd_registration::{ClassProbabilities, RpmParams, Similarity};
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (x, y, _) = rope_pair(&mut rng, POINTS);
    // The target: three classes, its first half of class 0, its second of class 1.
    let one_hot = |class: &dyn Fn(usize) -> usize| -> ClassProbabilities {
        let values = (0..POINTS).flat_map(|i| (0..3).map(move |c| if c == class(i) { 1.0 } else { 0.0 })).collect();
        ClassProbabilities::new(3, values, "labels").expect("labels")
    };
    let target_labels = || one_hot(&|i| usize::from(i >= POINTS / 2));
    let labelled = |points: &[[f64; 3]], labels| Cloud::new(points, Some(labels), "cloud").expect("cloud");
    // The rope the target was made from, all of class 2, and other ropes labelled as the
    // target is. A prior of weight 0 leaves the correspondences alone.
    let mut sources = vec![labelled(&x, one_hot(&|_| 2))];
    for s in 0..5u64 {
        sources.push(labelled(&rope(&mut ChaCha8Rng::seed_from_u64(50 + s), POINTS, 1.0, 0.002), target_labels()));
    }
    let ranking = |histogram_weight: f64| {
        let exact = RpmParams {
            prior: Some(Similarity::HistogramIntersection),
            beta: 0.0,
            appearance_weight: 0.0,
            histogram_weight,
            ..RpmParams::default()
        };
        let params = RankParams { exact, top_k: usize::MAX, ..RankParams::default() };
        let target = Candidate::new(labelled(&y, target_labels()), &params).expect("target");
        (rank_clouds(&target, &sources, &params).expect("rank"), params)
    };
    let (plain, _) = ranking(0.0);
    assert_eq!(plain.entries[0].source, 0, "without the histogram term geometry decides");
    let (weighted, params) = ranking(100.0);
    assert_ne!(weighted.entries[0].source, 0);
    for e in &weighted.entries {
        let h = e.histogram.expect("both clouds are labelled");
        assert!((h - if e.source == 0 { 1.0 } else { 0.0 }).abs() < 1e-12, "source {}: {h}", e.source);
        let bending = e.bending_forward + e.bending_backward.unwrap_or(0.0);
        assert!((e.cost - (bending + params.exact.histogram_weight * h)).abs() < 1e-9, "{e:?}");
    }
    // Without the prior nothing is read of the labels.
    let off = RankParams {
        exact: RpmParams { prior: None, histogram_weight: 100.0, ..RpmParams::default() },
        ..RankParams::default()
    };
    let target = Candidate::new(labelled(&y, target_labels()), &off).expect("target");
    let unlabelled = rank_clouds(&target, &sources, &off).expect("rank");
    assert!(unlabelled.entries.iter().all(|e| e.histogram.is_none()));
    assert_eq!(unlabelled.entries[0].source, 0);
}
