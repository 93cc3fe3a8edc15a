//! `lfd demos synthesize`: scripted demonstrations of the overhand-knot steps recorded
//! into the library, each kept only when the rope ends as its step should.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use crate::pipeline::synthesize::{Attempt, ROPE_TASK, demonstrate};

/// The shipped rope model.
pub const ROPE_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../appearance/models/rope.safetensors");

/// Arguments of `lfd demos synthesize`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The task (only `rope-overhand` has a scripted demonstrator).
    #[arg(long, default_value = ROPE_TASK)]
    pub task: String,
    /// The step to demonstrate (1, 2 or 3); all three when absent.
    #[arg(long)]
    pub step: Option<u32>,
    /// Demos to keep per step.
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    /// Seed of the first scene; later scenes use the following seeds.
    #[arg(long, default_value_t = 100_000)]
    pub seed: u64,
    /// Scenes tried per step before giving up, as a multiple of `--count`.
    #[arg(long, default_value_t = 4)]
    pub tries: usize,
    /// The patch CNN that labels the demo scenes.
    #[arg(long, default_value = ROPE_MODEL)]
    pub model: PathBuf,
}

/// Runs `lfd demos synthesize`; returns the demos kept per step.
///
/// # Errors
/// Another task, a step that does not exist, a missing model or simulator, and
/// library errors.
pub fn run(library: &Library, args: &Args) -> Result<Vec<(RopeStep, usize)>> {
    if args.task != ROPE_TASK {
        bail!("--task {}: only `{ROPE_TASK}` has a scripted demonstrator", args.task);
    }
    let steps = match args.step {
        None => RopeStep::ALL.to_vec(),
        Some(n) => vec![RopeStep::from_number(n)?],
    };
    let model = PatchNet::load(&args.model)?;
    let config = WorldConfig::default();
    let mut sim = PyBullet::new(Pr2::builtin()?, config.clone()).context("starting the simulator")?;
    let mut kept_per_step = Vec::new();
    for (k, &step) in steps.iter().enumerate() {
        let tries = (args.count * args.tries).max(1);
        let bar = ProgressBar::new(args.count as u64).with_style(
            ProgressStyle::with_template("step {msg} [{bar:30}] {pos}/{len} kept, {elapsed} ({eta} left)")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(step.number().to_string());
        // A hidden bar (no terminal) prints nothing: then the lines go to stderr alone.
        let say = |line: String| if bar.is_hidden() { eprintln!("{line}") } else { bar.println(line) };
        let (mut kept, mut wrong, mut skipped) = (0, 0, 0);
        // Seeds of different steps do not overlap.
        let first = args.seed + k as u64 * tries as u64;
        for seed in first..first + tries as u64 {
            if kept == args.count {
                break;
            }
            match demonstrate(&mut sim, library, &model, step, seed, &config.table)? {
                Attempt::Kept(path, outcome) => {
                    kept += 1;
                    bar.inc(1);
                    say(format!("seed {seed}: kept {} (`{}`)", path.display(), outcome.pattern));
                }
                Attempt::WrongOutcome(outcome) => {
                    wrong += 1;
                    say(format!(
                        "seed {seed}: discarded, the rope ended `{}` (goal `{}`)",
                        outcome.pattern, outcome.goal
                    ));
                }
                Attempt::Skipped(why) => {
                    skipped += 1;
                    say(format!("seed {seed}: not demonstrated: {why}"));
                }
            }
        }
        bar.finish_and_clear();
        println!(
            "step {}: {kept} demos kept, {wrong} discarded for a wrong outcome, {skipped} scenes not demonstrable",
            step.number()
        );
        kept_per_step.push((step, kept));
    }
    // The index knows every new demo, so later readers change nothing in the library.
    library.entries()?;
    println!("library: {}", library.root().display());
    Ok(kept_per_step)
}
