//! `lfd bench transfer`: transfer success over generated test scenes, with and without
//! the appearance prior, side by side on the same scenes, and the time selection takes.
//! `lfd bench knot`: the three steps chained from straight ropes.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use super::demos::library_root;
use super::synthesize::ROPE_MODEL;
use crate::pipeline::chain::tie;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::{TestScene, transfer};
use crate::pipeline::viz::{Sink, Viz};

/// Arguments of `lfd bench transfer`.
#[derive(Debug, clap::Args)]
pub struct TransferArgs {
    /// The demo library (e.g. made by `lfd demos synthesize`).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Selection, warp and execution settings (TOML; see docs/transfer.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Test scenes per step.
    #[arg(long, default_value_t = 10)]
    pub scenes: u64,
    /// Only this step (1, 2 or 3); every step when absent.
    #[arg(long)]
    pub step: Option<u32>,
    /// Seed of the first test scene (library scenes start at 100000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `lfd bench knot`.
#[derive(Debug, clap::Args)]
pub struct KnotArgs {
    /// The demo library, with demos of all three steps.
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Selection, warp and execution settings (TOML; see docs/transfer.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Straight ropes to knot.
    #[arg(long, default_value_t = 20)]
    pub trials: u64,
    /// Seed of the first rope (library scenes start at 100000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Select without the appearance prior.
    #[arg(long)]
    pub no_prior: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// What both benchmarks run on: the library, the shipped rope model, the settings in
/// `config` (the defaults without one), no viewer and a headless simulator.
fn setup(library: Option<&Path>, config: Option<&Path>) -> Result<(Library, PatchNet, TransferConfig, Viz, PyBullet)> {
    let config = TransferConfig::load(config)?;
    let library = Library::new(library_root(library));
    let model = PatchNet::load(Path::new(ROPE_MODEL))?;
    let viz = Viz::open(&Sink::Off)?;
    let sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    Ok((library, model, config, viz, sim))
}

/// Transfers of one step with or without the prior.
#[derive(Debug, Default, serde::Serialize)]
struct Row {
    step: u32,
    prior: bool,
    scenes: u64,
    success: u64,
    refused: u64,
    selection_median_s: Option<f64>,
}

/// Runs `lfd bench transfer`.
///
/// # Errors
/// A missing library, model or simulator.
pub fn run(args: &TransferArgs) -> Result<()> {
    let (library, model, config, viz, mut sim) = setup(args.library.as_deref(), args.config.as_deref())?;
    let steps = match args.step {
        Some(n) => vec![RopeStep::from_number(n)?],
        None => RopeStep::ALL.to_vec(),
    };
    let mut rows = Vec::new();
    for step in steps {
        for prior in [true, false] {
            let mut row = Row { step: step.number(), prior, scenes: args.scenes, ..Row::default() };
            let mut selection = Vec::new();
            for seed in args.seed..args.seed + args.scenes {
                let scene = TestScene::Generate { step, seed };
                match transfer(&mut sim, &scene, &library, &model, &config, !prior, &viz) {
                    Ok(report) => {
                        row.success += u64::from(report.outcome.success);
                        selection.push(report.selection_seconds);
                    }
                    Err(e) => {
                        row.refused += 1;
                        eprintln!(
                            "step {} seed {seed}{}: {e:#}",
                            step.number(),
                            if prior { "" } else { " (no prior)" }
                        );
                    }
                }
            }
            selection.sort_by(f64::total_cmp);
            row.selection_median_s = selection.get(selection.len() / 2).copied();
            rows.push(row);
        }
    }
    let demos = library.entries()?.0.len();
    if args.json {
        println!("{}", serde_json::json!({ "library_demos": demos, "rows": rows }));
    } else {
        println!("transfer success over {} scenes per step, library of {demos} demos:", args.scenes);
        for r in &rows {
            println!(
                "  step {} {:<13} {:>3}/{} succeeded ({} refused), selection median {}",
                r.step,
                if r.prior { "with prior" } else { "without prior" },
                r.success,
                r.scenes,
                r.refused,
                r.selection_median_s.map_or_else(|| "-".into(), |s| format!("{s:.3} s"))
            );
        }
    }
    Ok(())
}

/// Runs `lfd bench knot`.
///
/// # Errors
/// A missing library, model or simulator.
pub fn knot(args: &KnotArgs) -> Result<()> {
    let (library, model, config, viz, mut sim) = setup(args.library.as_deref(), args.config.as_deref())?;
    let mut trials = Vec::new();
    for seed in args.seed..args.seed + args.trials {
        let trial = tie(&mut sim, seed, &library, &model, &config, args.no_prior, &viz)?;
        let steps: Vec<String> = trial
            .steps
            .iter()
            .map(|r| {
                format!("step {} `{}` {}", r.step, r.outcome.pattern, if r.outcome.success { "right" } else { "wrong" })
            })
            .collect();
        let refused = trial.refused.as_deref().map_or_else(String::new, |why| format!("; refused: {why}"));
        eprintln!("rope {seed}: {}{refused}{}", steps.join(", "), if trial.knotted { ": KNOTTED" } else { "" });
        trials.push(trial);
    }
    let right = |step: usize| trials.iter().filter(|t| t.steps.get(step).is_some_and(|r| r.outcome.success)).count();
    let knotted = trials.iter().filter(|t| t.knotted).count();
    if args.json {
        println!("{}", serde_json::json!({ "prior": !args.no_prior, "knotted": knotted, "trials": trials }));
    } else {
        println!(
            "overhand knots tied from {} straight ropes{}: {knotted}; steps right: 1 in {}, 1-2 in {}",
            trials.len(),
            if args.no_prior { " without the prior" } else { "" },
            right(0),
            right(1)
        );
    }
    Ok(())
}
