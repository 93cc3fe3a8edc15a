//! `lfd bench transfer`: transfer success over generated test scenes, with and without
//! the appearance prior, side by side on the same scenes, and the time selection takes.

use std::path::PathBuf;

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use super::demos::library_root;
use super::synthesize::{ROPE_MODEL, SCRIPTED_STEPS};
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::{TestScene, transfer};
use crate::pipeline::viz::{Sink, Viz};

/// Arguments of `lfd bench transfer`.
#[derive(Debug, clap::Args)]
pub struct TransferArgs {
    /// The demo library (e.g. made by `lfd demos synthesize`).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Test scenes per step.
    #[arg(long, default_value_t = 10)]
    pub scenes: u64,
    /// Only this step (1 or 2); both when absent.
    #[arg(long)]
    pub step: Option<u32>,
    /// Seed of the first test scene (library scenes start at 100000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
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
    let library = Library::new(library_root(args.library.as_deref()));
    let model = PatchNet::load(std::path::Path::new(ROPE_MODEL))?;
    let config = TransferConfig::default();
    let viz = Viz::open(&Sink::Off)?;
    let mut sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    let steps = match args.step {
        Some(n) => vec![RopeStep::from_number(n)?],
        None => SCRIPTED_STEPS.to_vec(),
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
