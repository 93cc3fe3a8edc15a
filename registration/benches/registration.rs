//! Criterion benchmarks of the registration targets: an exact bidirectional
//! 20-iteration registration of a 150-point pair, a 10-iteration screening fit, and
//! ranking one target against 300 sources.

// criterion's macros generate undocumented items.
#![allow(missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use lfd_registration::rpm::register_screening;
use lfd_registration::synthetic::rope_pair;
use lfd_registration::{Candidate, Cloud, RankParams, RpmParams, rank, register};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn pair(seed: u64, n: usize) -> (Cloud, Cloud) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (x, y, _) = rope_pair(&mut rng, n);
    (Cloud::new(&x, None, "source").expect("source"), Cloud::new(&y, None, "target").expect("target"))
}

fn exact_pair(c: &mut Criterion) {
    let (x, y) = pair(1, 150);
    let params = RpmParams::default();
    c.bench_function("exact bidirectional 20 it, 150 points", |b| {
        b.iter(|| register(&x, &y, &params).expect("register"));
    });
}

fn screening_fit(c: &mut Criterion) {
    let (x, y) = pair(2, 150);
    let params = RankParams::default();
    let x = Candidate::new(x, &params).expect("x");
    let y = Candidate::new(y, &params).expect("y");
    let screening = params.screening();
    c.bench_function("screening bidirectional 10 it, 150 points", |b| {
        b.iter(|| register_screening(x.cloud(), x.screening(), y.cloud(), y.screening(), &screening).expect("screen"));
    });
    c.bench_function("screening precompute, 150 points", |b| {
        b.iter_batched(
            || x.cloud().clone(),
            |cloud| Candidate::new(cloud, &params).expect("prepare"),
            BatchSize::SmallInput,
        );
    });
}

fn ranking(c: &mut Criterion) {
    let params = RankParams::default();
    let sources: Vec<Candidate> =
        (0..300).map(|s| Candidate::new(pair(100 + s, 150).0, &params).expect("source")).collect();
    let target = Candidate::new(pair(7, 150).1, &params).expect("target");
    let mut group = c.benchmark_group("rank");
    group.sample_size(10);
    group.bench_function("300 sources x 150 points (prepared)", |b| {
        b.iter(|| rank(&target, &sources, &params).expect("rank"));
    });
    group.finish();
}

criterion_group!(benches, exact_pair, screening_fit, ranking);
criterion_main!(benches);
