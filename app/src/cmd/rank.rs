//! `lfd rank`: demo selection by registration cost (paper section VI).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lfd_registration::{Candidate, RankParams, rank_clouds};
use rayon::prelude::*;

use crate::cloud_io::load;
use crate::rpm_args::{PriorArg, RpmArgs};

/// Arguments of `lfd rank`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The test scene (PLY).
    pub target: PathBuf,
    /// Candidate demonstration scenes (PLY).
    #[arg(required = true)]
    pub sources: Vec<PathBuf>,
    /// Show the best K sources (all with --json).
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Register the best K of the screening pass exactly and rank them by the exact cost.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    pub exact: u32,
    /// Annealing iterations of the screening pass.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub screening_iterations: u32,
    #[command(flatten)]
    pub rpm: RpmArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd rank`.
pub fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let params = RankParams {
        exact: args.rpm.params(),
        screening_iterations: args.screening_iterations as usize,
        top_k: args.exact as usize,
        ..RankParams::default()
    };
    let use_labels = args.rpm.prior != PriorArg::None;
    let loaded = load(&args.target, "target", use_labels)?;
    let target = Candidate::new(loaded.cloud, &params).with_context(|| format!("target {}", args.target.display()))?;
    let sources =
        args.sources.par_iter().map(|p| Ok(load(p, "source", use_labels)?.cloud)).collect::<Result<Vec<_>>>()?;
    if target.cloud().labels().is_some()
        && let Some(k) = sources.iter().position(|s| s.labels().is_none())
        && sources.iter().any(|s| s.labels().is_some())
    {
        // Scored without an appearance term it would outrank every labelled source.
        bail!(
            "source {}: no class probabilities (prob_0 ...), while the target and other sources carry them: \
             give every source its labels, or rank without the prior (--prior none)",
            args.sources[k].display()
        );
    }
    let prepared = start.elapsed().as_secs_f64();
    let ranking = rank_clouds(&target, &sources, &params).map_err(|e| match e {
        lfd_registration::RegistrationError::InSource { index, error } => {
            anyhow::anyhow!("source {}: {error}", args.sources[index].display())
        }
        other => other.into(),
    })?;
    let seconds = start.elapsed().as_secs_f64();
    if args.json {
        let entries: Vec<_> = ranking
            .entries
            .iter()
            .enumerate()
            .map(|(k, e)| {
                serde_json::json!({
                    "rank": k + 1,
                    "source": args.sources[e.source].display().to_string(),
                    "cost": e.cost,
                    "bending_forward": e.bending_forward,
                    "bending_backward": e.bending_backward,
                    "appearance": e.appearance,
                    "histogram": e.histogram,
                    "exact": e.exact,
                })
            })
            .collect();
        let summary = serde_json::json!({
            "target": args.target.display().to_string(),
            "sources": args.sources.len(),
            "ranking": entries,
            "seconds": seconds,
            "seconds_reading": prepared,
        });
        println!("{summary}");
    } else {
        println!("rank  cost        bend f      bend g      appear.   pass      source");
        for (k, e) in ranking.entries.iter().take(args.top).enumerate() {
            let opt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.6}"));
            println!(
                "{:>4}  {:<10.6}  {:<10.6}  {:<10}  {:<8}  {:<8}  {}",
                k + 1,
                e.cost,
                e.bending_forward,
                opt(e.bending_backward),
                opt(e.appearance),
                if e.exact { "exact" } else { "screened" },
                args.sources[e.source].display()
            );
        }
        println!("{} sources ranked in {:.3} s ({:.3} s reading)", sources.len(), seconds, prepared);
    }
    Ok(())
}
