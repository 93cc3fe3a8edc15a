//! `lfd bench`: the performance figures of the README, measured side by side in one run.

use std::time::Instant;

use anyhow::Result;
use lfd_registration::rpm::register_screening;
use lfd_registration::synthetic::rope_pair;
use lfd_registration::{Candidate, Cloud, RankParams, RpmParams, rank_clouds, register};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Arguments of `lfd bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to measure.
#[derive(Debug, clap::Subcommand)]
pub enum What {
    /// Registration: exact pairs, screening throughput and ranking, on synthetic ropes.
    Registration(RegistrationArgs),
    /// Robot: IK round trips, PR2 + rope simulation speed, head camera rate.
    Robot(super::bench_robot::RobotArgs),
    /// Demo library: how long recording blocks its caller, and listing 1,000 demos.
    Demos(super::bench_demos::DemosArgs),
    /// Appearance: patch CNN inference rate.
    Appearance(super::bench_appearance::AppearanceArgs),
    /// Transfer: success over generated scenes with and without the prior.
    Transfer(super::bench_transfer::TransferArgs),
    /// Knot: the overhand knot tied from straight ropes.
    Knot(super::bench_transfer::KnotArgs),
    /// Appearance priors: registration error and bending cost against ground-truth
    /// correspondences, and the precision and recall of demo selection, with and without
    /// the prior, on generated rope scenes (paper Table III and Fig. 4) or towel scenes
    /// (Table IV and Fig. 5).
    Priors(super::bench_priors::PriorsArgs),
    /// Terminal recorder: redraw rate while the simulator runs, key press to arm motion.
    Record(super::bench_record::RecordArgs),
}

/// Arguments of `lfd bench registration`.
#[derive(Debug, clap::Args)]
pub struct RegistrationArgs {
    /// Points per cloud.
    #[arg(long, default_value_t = 150, value_parser = clap::value_parser!(u32).range(4..=20_000))]
    pub points: u32,
    /// Source/target pairs (and sources of the ranking).
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub pairs: u32,
    /// Annealing iterations of the exact registration.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub iterations: u32,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd bench`.
pub fn run(args: &Args) -> Result<()> {
    match &args.what {
        What::Registration(a) => registration(a),
        What::Robot(a) => super::bench_robot::run(a),
        What::Demos(a) => super::bench_demos::run(a),
        What::Appearance(a) => super::bench_appearance::run(a),
        What::Transfer(a) => super::bench_transfer::run(a),
        What::Knot(a) => super::bench_transfer::knot(a),
        What::Priors(a) => super::bench_priors::run(a),
        What::Record(a) => super::bench_record::run(a),
    }
}

fn registration(args: &RegistrationArgs) -> Result<()> {
    // The heap the registration commands run with, so that the figures are theirs.
    crate::heap::keep_freed_memory();
    let n = args.points as usize;
    let pairs = args.pairs as usize;
    let threads = rayon::current_num_threads();
    let clouds: Vec<(Cloud, Cloud)> = (0..pairs as u64)
        .into_par_iter()
        .map(|seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (x, y, _) = rope_pair(&mut rng, n);
            Ok((Cloud::new(&x, None, "source")?, Cloud::new(&y, None, "target")?))
        })
        .collect::<Result<_>>()?;

    // Exact registration, one pair at a time on one thread.
    let exact = RpmParams { iterations: args.iterations as usize, ..RpmParams::default() };
    let exact_pairs = pairs.min(30);
    let mut times = Vec::with_capacity(exact_pairs);
    for (x, y) in &clouds[..exact_pairs] {
        let t = Instant::now();
        register(x, y, &exact)?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let exact_ms = times[times.len() / 2] * 1e3;

    // Screening pass: factorisations per cloud, then fits on all threads.
    let params = RankParams { exact: exact.clone(), ..RankParams::default() };
    let t = Instant::now();
    let candidates: Vec<(Candidate, Candidate)> = clouds
        .par_iter()
        .map(|(x, y)| Ok((Candidate::new(x.clone(), &params)?, Candidate::new(y.clone(), &params)?)))
        .collect::<Result<_>>()?;
    let prepare_ms_per_cloud = t.elapsed().as_secs_f64() * 1e3 / (2 * pairs) as f64 * threads as f64;
    let screening = params.screening();
    // Screening fits per second over every pair, each source against its own target or,
    // as the screening pass of `rank` runs, all against one (whose factorisations then
    // stay in cache).
    let screen_rate = |shared: Option<&Candidate>| -> Result<f64> {
        let t = Instant::now();
        candidates
            .par_iter()
            .map(|(x, y)| {
                let y = shared.unwrap_or(y);
                register_screening(x.cloud(), x.screening(), y.cloud(), y.screening(), &screening)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(pairs as f64 / t.elapsed().as_secs_f64())
    };
    let fits_per_s = screen_rate(None)?;
    let ranking_fits_per_s = screen_rate(Some(&candidates[0].1))?;

    // Ranking: one target against every source, from clouds to the ranking.
    let sources: Vec<Cloud> = clouds.iter().map(|(x, _)| x.clone()).collect();
    let t = Instant::now();
    let target = Candidate::new(clouds[0].1.clone(), &params)?;
    rank_clouds(&target, &sources, &params)?;
    let rank_s = t.elapsed().as_secs_f64();

    if args.json {
        let summary = serde_json::json!({
            "points": n,
            "pairs": pairs,
            "threads": threads,
            "exact_iterations": args.iterations,
            "exact_ms_per_pair": exact_ms,
            "screening_fits_per_s": fits_per_s,
            "ranking_fits_per_s": ranking_fits_per_s,
            "screening_prepare_ms_per_cloud": prepare_ms_per_cloud,
            "rank_seconds": rank_s,
        });
        println!("{summary}");
    } else {
        println!("points {n}, pairs {pairs}, threads {threads}");
        println!(
            "exact bidirectional registration, {} iterations: {exact_ms:.2} ms per pair (median of {exact_pairs}, one thread)",
            args.iterations
        );
        println!(
            "screening pass, {} iterations: {fits_per_s:.0} bidirectional fits/s on {threads} threads ({pairs} distinct pairs), \
             {ranking_fits_per_s:.0} ranking one target against {pairs} sources",
            params.screening_iterations
        );
        println!("screening factorisations: {prepare_ms_per_cloud:.2} ms per cloud (one thread)");
        println!(
            "rank 1 target against {pairs} sources (prepare + screen + exact top {}): {rank_s:.3} s",
            params.top_k
        );
    }
    Ok(())
}
