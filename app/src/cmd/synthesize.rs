//! `lfd demos synthesize`: scripted demonstrations of the overhand-knot steps recorded
//! into the library, each kept only when the rope ends as its step should.

use std::fmt::Write as _;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result, ensure};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use crate::cli_error::UsageError;
use crate::pipeline::synthesize::{Attempt, ROPE_TASK, demonstrate, demonstrate_chain};
use crate::pool;
use crate::seeds::seeds;

/// The shipped rope model.
pub const ROPE_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../appearance/models/rope.safetensors");

/// The shipped towel model.
pub const TOWEL_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../appearance/models/towel.safetensors");

/// Arguments of `lfd demos synthesize`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The task (only `rope-overhand` has a scripted demonstrator).
    #[arg(long, default_value = ROPE_TASK)]
    pub task: String,
    /// The step to demonstrate (1, 2 or 3); all three when absent.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=3))]
    pub step: Option<u32>,
    /// Demos to keep per step.
    #[arg(long, default_value_t = 10, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub count: usize,
    /// Seed of the first scene; later scenes use the following seeds.
    #[arg(long, default_value_t = 100_000)]
    pub seed: u64,
    /// Scenes tried per step before giving up, as a multiple of `--count`.
    #[arg(long, default_value_t = 4, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub tries: usize,
    /// The patch CNN that labels the demo scenes.
    #[arg(long, default_value = ROPE_MODEL)]
    pub model: PathBuf,
    /// Demonstrate whole knots: on each straight rope the three steps one after the
    /// other, each from the rope the carry before it left (a chain ends at its first
    /// step that goes wrong). `--count` is then the number of whole chains, and every
    /// step of every chain that comes out right is kept.
    #[arg(long, conflicts_with = "step")]
    pub chain: bool,
    /// Steps demonstrated at once, each in a process of its own on the seeds a single
    /// process gives it (the library takes concurrent writers): the same demos, sooner.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256), conflicts_with = "chain")]
    pub jobs: u64,
}

/// Runs `lfd demos synthesize`; returns the demos kept per step.
///
/// # Errors
/// Another task, a step that does not exist, a missing model or simulator, and
/// library errors.
pub fn run(library: &Library, args: &Args) -> Result<Vec<(RopeStep, usize)>> {
    if args.task != ROPE_TASK {
        let why = format!("--task {}: only `{ROPE_TASK}` has a scripted demonstrator", args.task);
        return Err(UsageError(why).into());
    }
    let steps = match args.step {
        None => RopeStep::ALL.to_vec(),
        Some(n) => vec![RopeStep::from_number(n)?],
    };
    // Each step (or the chain) has seeds of its own: all of them must be seeds.
    let runs = if args.chain { 1 } else { steps.len() as u64 };
    let scenes = scenes_tried(args).checked_mul(runs);
    seeds(args.seed, scenes, &format!("{} × {} scenes per step (--count × --tries)", args.count, args.tries))?;
    let kept = if args.jobs > 1 && steps.len() > 1 && !args.chain {
        in_jobs(library, args, &steps)?
    } else {
        let model = PatchNet::load(&args.model)?;
        let config = WorldConfig::default();
        let mut sim = PyBullet::new(Pr2::builtin()?, config.clone()).context("starting the simulator")?;
        if args.chain {
            chains(&mut sim, library, &model, args, &config)?
        } else {
            one_step_at_a_time(&mut sim, library, &model, &steps, args, &config)?
        }
    };
    // The index knows every new demo, so later readers change nothing in the library.
    library.reindex();
    println!("library: {}", library.root().display());
    Ok(kept)
}

/// Each of `steps` on scenes generated in its start configuration until `args.count`
/// demos are kept or `count × tries` scenes were tried; the demos kept per step.
fn one_step_at_a_time(
    sim: &mut PyBullet,
    library: &Library,
    model: &PatchNet,
    steps: &[RopeStep],
    args: &Args,
    config: &WorldConfig,
) -> Result<Vec<(RopeStep, usize)>> {
    let mut kept_per_step = Vec::new();
    for (k, &step) in steps.iter().enumerate() {
        let tries = scenes_tried(args);
        let bar = progress(args.count, &format!("step {}", step.number()), "kept");
        let (mut kept, mut wrong, mut skipped) = (0, 0, 0);
        let first = first_seed(args, k);
        for seed in first..first + tries {
            if kept == args.count {
                break;
            }
            let attempt = demonstrate(sim, library, model, step, seed, &config.table)?;
            match attempt {
                Attempt::Kept(..) | Attempt::Present(_) => {
                    kept += 1;
                    bar.inc(1);
                }
                Attempt::WrongOutcome(_) => wrong += 1,
                Attempt::Skipped(_) => skipped += 1,
            }
            say(&bar, format!("seed {seed}: {}", describe(&attempt)));
        }
        bar.finish_and_clear();
        println!(
            "step {}: {kept} demos kept from {} scenes, {wrong} discarded for a wrong outcome, {skipped} not demonstrable",
            step.number(),
            kept + wrong + skipped
        );
        kept_per_step.push((step, kept));
    }
    Ok(kept_per_step)
}

/// How many scenes a step tries at most (with `--chain`, how many ropes are tried); as
/// many as there are seeds when `--count × --tries` is more.
fn scenes_tried(args: &Args) -> u64 {
    (args.count as u64).saturating_mul(args.tries as u64)
}

/// The first seed of the `k`-th step demonstrated: seeds of different steps do not
/// overlap.
fn first_seed(args: &Args, k: usize) -> u64 {
    args.seed + k as u64 * scenes_tried(args)
}

/// `steps` in up to `args.jobs` processes of this program at once, each demonstrating
/// one step on the seeds [`one_step_at_a_time`] gives it; their lines pass through as
/// they come, under a bar per step, and their summaries follow in step order.
fn in_jobs(library: &Library, args: &Args, steps: &[RopeStep]) -> Result<Vec<(RopeStep, usize)>> {
    let exe = std::env::current_exe().context("finding this program to start the jobs")?;
    let bars = MultiProgress::new();
    let work: Vec<(u64, RopeStep)> = steps.iter().enumerate().map(|(k, &step)| (first_seed(args, k), step)).collect();
    let done =
        pool::in_turn(args.jobs, &work, |&(first, step)| step_job(&exe, library.root(), args, first, step, &bars));
    let mut kept = Vec::new();
    for result in done {
        let (step, n, summary) = result?;
        println!("{summary}");
        kept.push((step, n));
    }
    Ok(kept)
}

/// Runs `exe demos synthesize` on `step` from seed `first` into the library `root`,
/// relaying its lines; the step, the demos it kept and its summary line.
fn step_job(
    exe: &Path,
    root: &Path,
    args: &Args,
    first: u64,
    step: RopeStep,
    bars: &MultiProgress,
) -> Result<(RopeStep, usize, String)> {
    let name = format!("the job of step {}", step.number());
    let mut child = Command::new(exe)
        .args(["demos", "synthesize", "--step", &step.number().to_string(), "--seed", &first.to_string()])
        .args(["--count", &args.count.to_string(), "--tries", &args.tries.to_string()])
        .arg("--model")
        .arg(&args.model)
        .arg("--library")
        .arg(root)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("{name}: starting {}", exe.display()))?;
    let bar = bars.add(progress(args.count, &format!("step {}", step.number()), "kept"));
    let mut kept = 0;
    // Its bar is hidden (no terminal), so each scene comes as one line on stderr.
    if let Some(lines) = child.stderr.take() {
        for line in BufReader::new(lines).lines() {
            let line = line.with_context(|| format!("{name}: reading its lines"))?;
            if line.split_once(": ").is_some_and(|(_, what)| what.starts_with(KEPT)) {
                kept += 1;
                bar.inc(1);
            }
            say(&bar, line);
        }
    }
    let o = child.wait_with_output().with_context(|| format!("{name}: waiting for it"))?;
    bar.finish_and_clear();
    ensure!(o.status.success(), "{name}: {}", o.status);
    let out = String::from_utf8_lossy(&o.stdout);
    let summary = out.lines().find(|l| l.starts_with("step ")).with_context(|| format!("{name}: no summary"))?;
    Ok((step, kept, summary.to_owned()))
}

/// How the line of a scene whose demo was kept goes on after the seed.
const KEPT: &str = "kept ";

/// Whole chains from straight ropes until `args.count` of them reach the knot or
/// `count × tries` ropes were tried; the demos kept per step.
fn chains(
    sim: &mut PyBullet,
    library: &Library,
    model: &PatchNet,
    args: &Args,
    config: &WorldConfig,
) -> Result<Vec<(RopeStep, usize)>> {
    let bar = progress(args.count, "chains", "knotted");
    let mut kept = RopeStep::ALL.map(|step| (step, 0));
    let mut knotted = 0;
    for seed in args.seed..args.seed + scenes_tried(args) {
        if knotted == args.count {
            break;
        }
        let attempts = demonstrate_chain(sim, library, model, seed, &config.table)?;
        let mut line = format!("rope {seed}:");
        for (step, attempt) in &attempts {
            if let (true, Some((_, n))) = (attempt.is_kept(), kept.iter_mut().find(|(s, _)| s == step)) {
                *n += 1;
            }
            write!(line, " step {} {};", step.number(), describe(attempt))?;
        }
        if attempts.len() == RopeStep::ALL.len() && attempts.last().is_some_and(|(_, a)| a.is_kept()) {
            knotted += 1;
            bar.inc(1);
        }
        say(&bar, line);
    }
    bar.finish_and_clear();
    for (step, n) in &kept {
        println!("step {}: {n} demos kept", step.number());
    }
    println!("{knotted} chains tied the knot");
    Ok(kept.to_vec())
}

/// What became of a scene, in words.
fn describe(attempt: &Attempt) -> String {
    match attempt {
        Attempt::Kept(path, outcome) => format!("{KEPT}{} (`{}`)", path.display(), outcome.pattern),
        Attempt::Present(path) => format!("{KEPT}{} (by an earlier run)", path.display()),
        Attempt::WrongOutcome(outcome) => {
            format!("discarded, the rope ended `{}` (goal `{}`)", outcome.pattern, outcome.goal)
        }
        Attempt::Skipped(why) => format!("not demonstrated: {why}"),
    }
}

/// A progress bar of `len` items, `what` before it and `done` after its count.
pub fn progress(len: usize, what: &str, done: &str) -> ProgressBar {
    ProgressBar::new(len as u64).with_style(
        ProgressStyle::with_template(&format!(
            "{what} [{{bar:30}}] {{pos}}/{{len}} {done}, {{elapsed}} ({{eta}} left)"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    )
}

/// Prints `line` above `bar`; a hidden bar (no terminal) prints nothing, so then the
/// line goes to stderr alone.
fn say(bar: &ProgressBar, line: String) {
    if bar.is_hidden() { eprintln!("{line}") } else { bar.println(line) }
}
