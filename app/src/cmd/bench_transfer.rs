//! `lfd bench transfer`: transfer success over generated test scenes, with and without
//! the appearance prior, side by side on the same scenes, and the time selection takes.
//! `lfd bench knot`: the overhand knot tied from straight ropes, the three steps in turn
//! or transfers among the demos of every step until it is tied.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::knot::OVERHAND_DETERMINANT;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use super::demos::library_root;
use super::synthesize::ROPE_MODEL;
use crate::cli_error::chain_message;
use crate::pipeline::chain::{Protocol, Tying, tie};
use crate::pipeline::config::{ExecutionConfig, TransferConfig};
use crate::pipeline::execute::is_refusal;
use crate::pipeline::transfer::{Report, Selecting, TestScene, prepare, rank, transfer, transfer_seen_from};
use crate::pipeline::viz::{Sink, Viz};
use crate::pool;
use crate::rates::{mcnemar_exact, median, percent, wilson_95};
use crate::seeds::seeds;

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
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub scenes: u64,
    /// Only this step (1, 2 or 3); every step when absent.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=3))]
    pub step: Option<u32>,
    /// Seed of the first test scene (library scenes start at 100000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Transfer with the appearance prior, without it, or both on the same scenes.
    #[arg(long, value_enum, default_value_t = Priors::Both)]
    pub prior: Priors,
    /// Simulators run at once, each in a process of its own, on consecutive slices of
    /// the scenes; the report is the one a single simulator gives.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: u64,
    /// Also perform each of the demos ranked 1 to K alone, each on the scene laid out
    /// anew, and report how many scenes the best of the top k would have got right
    /// (k = 1..K): what a better ranking could gain over this one.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=10))]
    pub ranks: u64,
    /// Keep each scene's step from selection: the demos of every step are candidates,
    /// and the rope is still judged against the scene's step's goal.
    #[arg(long)]
    pub any_step: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Which transfers `lfd bench transfer` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Priors {
    /// With the appearance prior.
    With,
    /// Without it.
    Without,
    /// Both, side by side.
    Both,
}

impl Priors {
    /// Whether the prior is on, for each side run.
    fn sides(self) -> &'static [bool] {
        match self {
            Priors::With => &[true],
            Priors::Without => &[false],
            Priors::Both => &[true, false],
        }
    }

    fn name(prior: bool) -> &'static str {
        if prior { "with" } else { "without" }
    }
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
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    pub trials: u64,
    /// Seed of the first rope (library scenes start at 100000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Select without the appearance prior.
    #[arg(long)]
    pub no_prior: bool,
    /// Up to N transfers, each among the demos of every step (the step not given, as
    /// rll/lfd evaluated knot tying, with N = 5), until the rope is an overhand knot
    /// (knot determinant 3), instead of steps 1, 2 and 3 in turn, each with its own
    /// demos.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=20))]
    pub actions: Option<u64>,
    /// Simulators run at once, each in a process of its own, on consecutive slices of
    /// the ropes; the report is the one a single simulator gives.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

impl KnotArgs {
    fn protocol(&self) -> Protocol {
        self.actions.map_or(Protocol::Steps, |n| Protocol::Actions(n as usize))
    }
}

/// What both benchmarks run on: the library, the shipped rope model, the settings in
/// `config` (the defaults without one), no viewer and a headless simulator.
fn setup(library: Option<&Path>, config: Option<&Path>) -> Result<(Library, PatchNet, TransferConfig, Viz, PyBullet)> {
    let config = TransferConfig::load(config)?;
    let library = Library::new(library_root(library)?);
    let model = PatchNet::load(Path::new(ROPE_MODEL))?;
    let viz = Viz::open(&Sink::Off)?;
    let sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    Ok((library, model, config, viz, sim))
}

/// Transfers of one step with or without the prior.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Row {
    step: u32,
    prior: bool,
    scenes: u64,
    success: u64,
    /// The Wilson score interval of the success rate at 95 % (none without scenes).
    success_interval_95: Option<[f64; 2]>,
    refused: u64,
    /// Transfers that left an overhand knot (knot determinant 3), whatever the crossings
    /// around it: the knot check alone, without the step's crossing configuration.
    knotted: u64,
    /// Transfers that performed a demo of the scene's own step.
    own_step: u64,
    selection_median_s: Option<f64>,
    /// With `--ranks K`: for k = 1..K, the scenes one of the demos ranked 1 to k got
    /// right when performed alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    best_of: Vec<u64>,
    /// Each scene's transfer, in seed order.
    transfers: Vec<Scene>,
}

/// One test scene's transfer: what was chosen and how the rope ended, or why nothing
/// was executed.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Scene {
    seed: u64,
    chosen: Option<String>,
    /// The chosen demo's step.
    chosen_step: Option<u32>,
    pattern: Option<String>,
    /// The rope's knot determinant after the transfer (1 unknotted, 3 an overhand knot).
    knot_determinant: Option<u64>,
    success: bool,
    empty_grasps: usize,
    selection_s: Option<f64>,
    refused: Option<String>,
    /// With `--ranks K`: the demos ranked 1 to K, each performed alone.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    ranks: Vec<RankTry>,
}

/// One of the best-ranked demos performed alone on a test scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct RankTry {
    /// Its place in the ranking, from 1.
    rank: usize,
    demo: String,
    /// The ranking's costs: `bending(f) + bending(g)`, and the appearance mismatch.
    bending: f64,
    appearance: Option<f64>,
    /// How the rope ended, and its knot determinant; none when the warped trajectory
    /// was refused.
    pattern: Option<String>,
    knot_determinant: Option<u64>,
    success: bool,
}

/// What `lfd bench transfer --json` prints.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Bench {
    library_demos: usize,
    /// Whether each scene's step was kept from selection (`--any-step`).
    any_step: bool,
    rows: Vec<Row>,
    /// Each step run both with and without the prior, compared scene by scene.
    paired: Vec<Paired>,
}

impl Bench {
    fn of(library_demos: usize, any_step: bool, rows: Vec<Row>) -> Self {
        let paired = paired(&rows);
        Bench { library_demos, any_step, rows, paired }
    }
}

/// One step's transfers with and without the prior compared on each scene both ran.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Paired {
    step: u32,
    both: u64,
    with_only: u64,
    without_only: u64,
    neither: u64,
    /// The exact two-sided McNemar test: the probability, were the prior to make no
    /// difference, of the scenes only one side got right splitting at least this unevenly.
    p_value: f64,
}

/// The steps that have a row with the prior and a row without it, compared on the seeds
/// both hold.
fn paired(rows: &[Row]) -> Vec<Paired> {
    let mut out = Vec::new();
    for with in rows.iter().filter(|r| r.prior) {
        let Some(without) = rows.iter().find(|r| !r.prior && r.step == with.step) else { continue };
        let mut counts = [[0_u64; 2]; 2];
        for a in &with.transfers {
            if let Some(b) = without.transfers.iter().find(|b| b.seed == a.seed) {
                counts[usize::from(a.success)][usize::from(b.success)] += 1;
            }
        }
        let (with_only, without_only) = (counts[1][0], counts[0][1]);
        out.push(Paired {
            step: with.step,
            both: counts[1][1],
            with_only,
            without_only,
            neither: counts[0][0],
            p_value: mcnemar_exact(with_only, without_only),
        });
    }
    out
}

impl Row {
    /// The row of `transfers`, in seed order.
    fn of(step: u32, prior: bool, transfers: Vec<Scene>) -> Self {
        let mut selection: Vec<f64> = transfers.iter().filter_map(|t| t.selection_s).collect();
        selection.sort_by(f64::total_cmp);
        let success = transfers.iter().filter(|t| t.success).count() as u64;
        let ranks = transfers.iter().map(|t| t.ranks.len()).max().unwrap_or(0);
        let best_of = (1..=ranks)
            .map(|k| transfers.iter().filter(|t| t.ranks.iter().take(k).any(|r| r.success)).count() as u64)
            .collect();
        Row {
            step,
            prior,
            scenes: transfers.len() as u64,
            success,
            success_interval_95: wilson_95(success, transfers.len() as u64),
            refused: transfers.iter().filter(|t| t.refused.is_some()).count() as u64,
            knotted: transfers.iter().filter(|t| t.knot_determinant == Some(OVERHAND_DETERMINANT)).count() as u64,
            own_step: transfers.iter().filter(|t| t.chosen_step == Some(step)).count() as u64,
            selection_median_s: median(&selection),
            best_of,
            transfers,
        }
    }

    /// How the failed transfers ended, most frequent first: `pattern xN`, refusals and
    /// closes on nothing counted apart.
    fn failures(&self) -> String {
        let failed: Vec<&Scene> = self.transfers.iter().filter(|t| !t.success).collect();
        let mut patterns = std::collections::BTreeMap::<&str, usize>::new();
        for pattern in failed.iter().filter_map(|t| t.pattern.as_deref()) {
            *patterns.entry(pattern).or_default() += 1;
        }
        let mut counted: Vec<(&str, usize)> = patterns.into_iter().collect();
        counted.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.len().cmp(&b.0.len())));
        let mut parts: Vec<String> = counted
            .iter()
            .map(|(p, n)| if p.is_empty() { format!("no crossing x{n}") } else { format!("`{p}` x{n}") })
            .collect();
        let refused = failed.iter().filter(|t| t.refused.is_some()).count();
        if refused > 0 {
            parts.push(format!("{refused} refused"));
        }
        let empty = failed.iter().filter(|t| t.empty_grasps > 0).count();
        if empty > 0 {
            parts.push(format!("{empty} with a close on nothing"));
        }
        parts.join(", ")
    }
}

/// Runs `lfd bench transfer`.
///
/// # Errors
/// A library with no demos of a step, a missing model or simulator, a transfer that
/// fails other than by being refused (refusals are counted); a job that failed.
pub fn run(args: &TransferArgs) -> Result<()> {
    seeds(args.seed, Some(args.scenes), &format!("{} test scenes per step", args.scenes))?;
    let steps: Vec<u32> = match args.step {
        Some(n) => vec![RopeStep::from_number(n)?.number()],
        None => RopeStep::ALL.iter().map(|s| s.number()).collect(),
    };
    // One scene or none has nothing to share out.
    let bench = if args.jobs > 1 && args.scenes > 1 { in_jobs(args, &steps)? } else { here(args, &steps)? };
    if args.json {
        println!("{}", serde_json::to_string(&bench)?);
    } else {
        println!(
            "transfer success over {} scenes per step, library of {} demos{}:",
            args.scenes,
            bench.library_demos,
            if bench.any_step { ", the step kept from selection" } else { "" }
        );
        for r in &bench.rows {
            println!(
                "  step {} {:<13} {:>3}/{} succeeded{} ({} refused), selection median {}",
                r.step,
                if r.prior { "with prior" } else { "without prior" },
                r.success,
                r.scenes,
                r.success_interval_95.map_or_else(String::new, |i| format!(", {}", percent(i))),
                r.refused,
                r.selection_median_s.map_or_else(|| "-".into(), |s| format!("{s:.3} s"))
            );
            if r.success < r.scenes {
                println!("      failures: {}", r.failures());
            }
            if bench.any_step {
                println!("      a demo of the scene's own step chosen in {}/{}", r.own_step, r.scenes);
            }
            if r.knotted > 0 {
                println!(
                    "      an overhand knot (knot determinant {OVERHAND_DETERMINANT}) in {}/{}",
                    r.knotted, r.scenes
                );
            }
            if !r.best_of.is_empty() {
                let counts: Vec<String> = r.best_of.iter().map(u64::to_string).collect();
                println!("      right with one of the top k demos performed alone (k = 1..): {}", counts.join(", "));
            }
        }
        for p in &bench.paired {
            println!(
                "  step {}, scene by scene: both right {}, only with the prior {}, only without {}, neither {} \
                 (exact McNemar p = {:.2})",
                p.step, p.both, p.with_only, p.without_only, p.neither, p.p_value
            );
        }
    }
    Ok(())
}

impl Scene {
    /// A transfer that was performed.
    fn of(seed: u64, report: &Report) -> Self {
        Scene {
            seed,
            chosen: Some(report.chosen.clone()),
            chosen_step: Some(report.chosen_step),
            pattern: Some(report.outcome.pattern.clone()),
            knot_determinant: Some(report.outcome.knot_determinant),
            success: report.outcome.success,
            empty_grasps: report.empty_grasps,
            selection_s: Some(report.selection_seconds),
            refused: None,
            ranks: Vec::new(),
        }
    }

    /// A transfer refused for `why`, nothing executed.
    fn refused(seed: u64, why: String) -> Self {
        Scene {
            seed,
            chosen: None,
            chosen_step: None,
            pattern: None,
            knot_determinant: None,
            success: false,
            empty_grasps: 0,
            selection_s: None,
            refused: Some(why),
            ranks: Vec::new(),
        }
    }
}

/// The demos ranked 1 to `k` for `scene`, each performed alone on the scene laid out
/// anew. `transferred` is the scene's transfer (none when refused): the demo it chose is
/// not performed again, and those ranked above it were refused.
fn ranks(
    sim: &mut PyBullet,
    scene: &TestScene,
    (library, model, config): (&Library, &PatchNet, &TransferConfig),
    selecting: Selecting,
    k: u64,
    transferred: Option<&Report>,
    viz: &Viz,
) -> Result<Vec<RankTry>> {
    let alone =
        TransferConfig { execution: ExecutionConfig { candidates: 1, ..config.execution.clone() }, ..config.clone() };
    let ranking = if let Some(report) = transferred {
        report.ranking.clone()
    } else {
        let seen = prepare(sim, scene, selecting.any_step, model)?;
        rank(&seen, library, config, selecting.no_prior, &|_| {})?.ranking
    };
    let chosen_at = transferred.and_then(|r| ranking.iter().position(|d| d.id == r.chosen));
    let mut tried = Vec::new();
    for (at, ranked) in ranking.iter().enumerate().take(usize::try_from(k)?) {
        let ended = match (transferred, chosen_at) {
            (Some(_), Some(chosen)) if at < chosen => None,
            (Some(report), Some(chosen)) if at == chosen => Some(report.outcome.clone()),
            _ => {
                let seen = prepare(sim, scene, selecting.any_step, model)?;
                match transfer_seen_from(sim, &seen, library, &alone, selecting.no_prior, at, viz) {
                    Ok(report) => Some(report.outcome),
                    Err(e) if is_refusal(&e) => None,
                    Err(e) => return Err(e.context(format!("performing the demo ranked {}", at + 1))),
                }
            }
        };
        tried.push(RankTry {
            rank: at + 1,
            demo: ranked.id.clone(),
            bending: ranked.bending,
            appearance: ranked.appearance,
            pattern: ended.as_ref().map(|o| o.pattern.clone()),
            knot_determinant: ended.as_ref().map(|o| o.knot_determinant),
            success: ended.is_some_and(|o| o.success),
        });
    }
    Ok(tried)
}

/// Every transfer in this process, one simulator.
fn here(args: &TransferArgs, steps: &[u32]) -> Result<Bench> {
    let (library, model, config, viz, mut sim) = setup(args.library.as_deref(), args.config.as_deref())?;
    let mut rows = Vec::new();
    for &n in steps {
        let step = RopeStep::from_number(n)?;
        for &prior in args.prior.sides() {
            let selecting = Selecting { no_prior: !prior, any_step: args.any_step };
            let mut transfers = Vec::new();
            for seed in args.seed..args.seed + args.scenes {
                let scene = TestScene::Generate { step, seed };
                let (mut ended, report) = match transfer(&mut sim, &scene, &library, &model, &config, selecting, &viz) {
                    Ok(report) => (Scene::of(seed, &report), Some(report)),
                    Err(e) if is_refusal(&e) => {
                        let why = chain_message(&e);
                        eprintln!("step {n} seed {seed}{}: {why}", if prior { "" } else { " (no prior)" });
                        (Scene::refused(seed, why), None)
                    }
                    Err(e) => return Err(e.context(format!("step {n} seed {seed}, {} the prior", Priors::name(prior)))),
                };
                if args.ranks > 1 {
                    let tried = ranks(
                        &mut sim,
                        &scene,
                        (&library, &model, &config),
                        selecting,
                        args.ranks,
                        report.as_ref(),
                        &viz,
                    );
                    ended.ranks =
                        tried.with_context(|| format!("step {n} seed {seed}, {} the prior", Priors::name(prior)))?;
                }
                transfers.push(ended);
            }
            rows.push(Row::of(n, prior, transfers));
        }
    }
    Ok(Bench::of(library.entries().0.len(), args.any_step, rows))
}

/// The transfers in `args.jobs` processes of this program at once, each running
/// `lfd bench transfer` on one slice of the seeds of one step and side; their rows are
/// joined in seed order.
fn in_jobs(args: &TransferArgs, steps: &[u32]) -> Result<Bench> {
    let jobs = Jobs::new(args.library.as_deref(), args.config.as_deref())?;
    let slices = slices(args.seed, args.scenes, args.jobs);
    let mut work: Vec<(u32, bool, u64, u64)> = Vec::new();
    for &n in steps {
        for &prior in args.prior.sides() {
            work.extend(slices.iter().map(|&(first, count)| (n, prior, first, count)));
        }
    }
    let done = pool::in_turn(args.jobs, &work, |&piece| job(&jobs, args, piece));
    let mut rows: Vec<Row> = Vec::new();
    let mut library_demos = 0;
    for result in done {
        let bench = result?;
        library_demos = bench.library_demos;
        for row in bench.rows {
            match rows.last_mut() {
                Some(last) if last.step == row.step && last.prior == row.prior => last.transfers.extend(row.transfers),
                _ => rows.push(row),
            }
        }
    }
    let rows = rows.into_iter().map(|r| Row::of(r.step, r.prior, r.transfers)).collect();
    Ok(Bench::of(library_demos, args.any_step, rows))
}

/// Runs `lfd bench transfer` on the seeds `first..first + count` of step `n` with or
/// without the prior, and reads its report.
fn job(jobs: &Jobs, args: &TransferArgs, (n, prior, first, count): (u32, bool, u64, u64)) -> Result<Bench> {
    let name = format!("the job of step {n}, seeds {first}..{}, {} the prior", first + count, Priors::name(prior));
    let mut job = jobs.command("transfer");
    job.args(["--step", &n.to_string(), "--scenes", &count.to_string(), "--seed", &first.to_string()]).args([
        "--prior",
        Priors::name(prior),
        "--ranks",
        &args.ranks.to_string(),
    ]);
    if args.any_step {
        job.arg("--any-step");
    }
    report_of(job, &name)
}

/// What every job of a benchmark shares: this program, the library and the settings.
struct Jobs {
    exe: PathBuf,
    library: PathBuf,
    config: Option<PathBuf>,
}

impl Jobs {
    /// A bad settings file or library is refused here, once, before any job starts.
    fn new(library: Option<&Path>, config: Option<&Path>) -> Result<Self> {
        TransferConfig::load(config)?;
        Ok(Self {
            exe: std::env::current_exe().context("finding this program to start the jobs")?,
            library: library_root(library)?,
            config: config.map(Path::to_path_buf),
        })
    }

    /// `lfd bench BENCH --json --jobs 1` on the library, with the settings.
    fn command(&self, bench: &str) -> std::process::Command {
        let mut job = std::process::Command::new(&self.exe);
        job.args(["bench", bench, "--json", "--jobs", "1", "--library"]).arg(&self.library);
        if let Some(config) = &self.config {
            job.arg("--config").arg(config);
        }
        job
    }
}

/// Runs the job `job` (this program with a `--json` benchmark command line), its stderr
/// passed through, and reads the report it prints.
fn report_of<T: serde::de::DeserializeOwned>(mut job: std::process::Command, name: &str) -> Result<T> {
    let o = job
        .stderr(std::process::Stdio::inherit())
        .output()
        .with_context(|| format!("{name}: starting {}", job.get_program().to_string_lossy()))?;
    anyhow::ensure!(o.status.success(), "{name}: {}", o.status);
    serde_json::from_slice(&o.stdout).with_context(|| format!("{name}: reading its report"))
}

/// `scenes` seeds from `first` cut into at most `jobs` consecutive slices of nearly
/// equal length: (first seed, count) each.
fn slices(first: u64, scenes: u64, jobs: u64) -> Vec<(u64, u64)> {
    let jobs = jobs.clamp(1, scenes.max(1));
    let mut out = Vec::new();
    let mut at = first;
    for k in 0..jobs {
        let count = scenes / jobs + u64::from(k < scenes % jobs);
        if count > 0 {
            out.push((at, count));
        }
        at += count;
    }
    out
}

/// Runs `lfd bench knot`.
///
/// # Errors
/// As [`run`].
pub fn knot(args: &KnotArgs) -> Result<()> {
    let ropes = seeds(args.seed, Some(args.trials), &format!("{} ropes", args.trials))?;
    let trials = if args.jobs > 1 && args.trials > 1 { knots_in_jobs(args)? } else { knots_here(args, ropes)? };
    let right = |step: usize| trials.iter().filter(|t| t["steps"][step]["outcome"]["success"] == true).count();
    let knotted = trials.iter().filter(|t| t["knotted"] == true).count();
    let interval = wilson_95(knotted as u64, trials.len() as u64);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "prior": !args.no_prior,
                "actions": args.actions,
                "knotted": knotted,
                "knotted_interval_95": interval,
                "trials": trials
            })
        );
    } else {
        let tally = if args.actions.is_some() {
            let performed = trials.iter().flat_map(|t| t["steps"].as_array().into_iter().flatten());
            let chosen = |step: u32| performed.clone().filter(|r| r["chosen_step"] == step).count();
            format!("transfers by the step of the demo chosen: 1 x{}, 2 x{}, 3 x{}", chosen(1), chosen(2), chosen(3))
        } else {
            format!("steps right: 1 in {}, 1-2 in {}", right(0), right(1))
        };
        let lost = trials.iter().filter(|t| t["lost"].is_string()).count();
        println!(
            "overhand knots tied from {} straight ropes{}{}: {knotted}{}; {tally}{}",
            trials.len(),
            args.actions.map_or_else(String::new, |n| format!(" in at most {n} transfers each")),
            if args.no_prior { " without the prior" } else { "" },
            interval.map_or_else(String::new, |i| format!(" ({})", percent(i))),
            if lost > 0 { format!("; the camera lost the rope in {lost}") } else { String::new() },
        );
    }
    Ok(())
}

/// Ties the knot on each of `ropes` in one simulator, a line on stderr per rope; the
/// trials as the report writes them.
fn knots_here(args: &KnotArgs, ropes: std::ops::Range<u64>) -> Result<Vec<serde_json::Value>> {
    let (library, model, config, viz, mut sim) = setup(args.library.as_deref(), args.config.as_deref())?;
    let how = Tying {
        protocol: args.protocol(),
        library: &library,
        model: &model,
        config: &config,
        no_prior: args.no_prior,
        viz: &viz,
    };
    let mut trials = Vec::new();
    for seed in ropes {
        let trial = tie(&mut sim, seed, &how)?;
        let steps: Vec<String> = trial
            .steps
            .iter()
            .map(|r| {
                format!("step {} `{}` {}", r.step, r.outcome.pattern, if r.outcome.success { "right" } else { "wrong" })
            })
            .collect();
        let refused = trial.refused.as_deref().map_or_else(String::new, |why| format!("; refused: {why}"));
        let lost = trial.lost.as_deref().map_or_else(String::new, |why| format!("; lost: {why}"));
        eprintln!("rope {seed}: {}{refused}{lost}{}", steps.join(", "), if trial.knotted { ": KNOTTED" } else { "" });
        trials.push(serde_json::to_value(&trial)?);
    }
    Ok(trials)
}

/// The trials in `args.jobs` processes of this program at once, each running `lfd bench
/// knot` on one slice of the ropes; joined in seed order.
fn knots_in_jobs(args: &KnotArgs) -> Result<Vec<serde_json::Value>> {
    let jobs = Jobs::new(args.library.as_deref(), args.config.as_deref())?;
    let done = pool::in_turn(args.jobs, &slices(args.seed, args.trials, args.jobs), |&(first, count)| {
        let name = format!("the job of ropes {first}..{}", first + count);
        let mut job = jobs.command("knot");
        job.args(["--trials", &count.to_string(), "--seed", &first.to_string()]);
        if args.no_prior {
            job.arg("--no-prior");
        }
        if let Some(n) = args.actions {
            job.args(["--actions", &n.to_string()]);
        }
        let mut report: serde_json::Value = report_of(job, &name)?;
        match report["trials"].take() {
            serde_json::Value::Array(trials) => Ok(trials),
            _ => anyhow::bail!("{name}: its report has no trials"),
        }
    });
    let mut trials = Vec::new();
    for result in done {
        trials.extend(result?);
    }
    Ok(trials)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ended(seed: u64, pattern: &str, success: bool, empty_grasps: usize) -> Scene {
        let selection_s = Some(0.1 * f64::from(u32::try_from(seed).unwrap()));
        Scene {
            seed,
            chosen: Some("d".into()),
            chosen_step: Some(3),
            pattern: Some(pattern.into()),
            knot_determinant: Some(1),
            success,
            empty_grasps,
            selection_s,
            refused: None,
            ranks: Vec::new(),
        }
    }

    #[test]
    fn failures_are_tallied_by_how_the_rope_ended_most_frequent_first() {
        let refused = Scene::refused(5, "x".into());
        let mut transfers = vec![
            ended(1, "OUOUOU", true, 0),
            ended(2, "OUUO", false, 1),
            ended(3, "", false, 0),
            ended(4, "OUUO", false, 0),
            refused,
        ];
        // The knot, and one with crossings beyond it.
        transfers[0].knot_determinant = Some(3);
        transfers[2] = Scene { knot_determinant: Some(3), ..ended(3, "OUUUOOOUUO", false, 0) };
        transfers[1].chosen_step = Some(2);
        let row = Row::of(3, true, transfers);
        assert_eq!((row.scenes, row.success, row.refused, row.knotted), (5, 1, 1, 2));
        // Of the four performed, one chose a demo of another step.
        assert_eq!(row.own_step, 3);
        // The median of the four selections made: 0.1, 0.2, 0.3 and 0.4 s.
        assert!(row.selection_median_s.is_some_and(|s| (s - 0.25).abs() < 1e-12), "{:?}", row.selection_median_s);
        assert_eq!(row.failures(), "`OUUO` x2, `OUUUOOOUUO` x1, 1 refused, 1 with a close on nothing");
        // 1 of 5: p = 0.2, the Wilson interval 0.036-0.624.
        let [lo, hi] = row.success_interval_95.unwrap();
        assert!((lo - 0.0362).abs() < 1e-4 && (hi - 0.6245).abs() < 1e-4, "{lo} {hi}");
        assert!(Row::of(1, false, Vec::new()).success_interval_95.is_none());
        assert_eq!(Row::of(1, false, Vec::new()).failures(), "");
    }

    #[test]
    fn the_best_of_the_top_k_counts_a_scene_once_one_of_its_first_k_demos_came_out_right() {
        let tried = |rights: &[bool]| {
            rights
                .iter()
                .enumerate()
                .map(|(i, &success)| RankTry {
                    rank: i + 1,
                    demo: format!("d{i}"),
                    bending: 0.1,
                    appearance: None,
                    pattern: Some(String::new()),
                    knot_determinant: Some(1),
                    success,
                })
                .collect()
        };
        let mut transfers = vec![ended(1, "", true, 0), ended(2, "", false, 0), ended(3, "", false, 0)];
        transfers[0].ranks = tried(&[true, false, true]);
        transfers[1].ranks = tried(&[false, false, true]);
        // A scene whose ranking held two demos only.
        transfers[2].ranks = tried(&[false, true]);
        let row = Row::of(3, true, transfers);
        assert_eq!(row.best_of, vec![1, 2, 3]);
        assert!(Row::of(3, true, vec![ended(1, "", true, 0)]).best_of.is_empty());
    }

    #[test]
    fn the_sides_are_compared_scene_by_scene_with_the_exact_mcnemar_test() {
        // Seeds 1-8 right with the prior, 1 and 5-9 without: 5 both, 3 with it only, 1
        // without only, seed 10 neither; seed 11 was run with the prior only.
        let with = (1..=11).map(|s| ended(s, "", s <= 8, 0)).collect();
        let without = (1..=10).map(|s| ended(s, "", (5..=9).contains(&s) || s == 1, 0)).collect();
        let bench =
            Bench::of(30, false, vec![Row::of(2, true, with), Row::of(2, false, without), Row::of(3, true, vec![])]);
        assert_eq!(bench.paired.len(), 1, "step 3 has no side without the prior");
        let p = &bench.paired[0];
        assert_eq!((p.step, p.both, p.with_only, p.without_only, p.neither), (2, 5, 3, 1, 1));
        // 2 (C(4,0) + C(4,1)) / 2^4.
        assert!((p.p_value - 0.625).abs() < 1e-12, "{}", p.p_value);
    }

    #[test]
    fn seeds_are_sliced_for_the_jobs_whole_and_in_order() {
        assert_eq!(slices(1, 50, 4), vec![(1, 13), (14, 13), (27, 12), (39, 12)]);
        assert_eq!(slices(3000, 2, 8), vec![(3000, 1), (3001, 1)]);
        assert_eq!(slices(7, 5, 1), vec![(7, 5)]);
        assert!(slices(1, 0, 3).is_empty());
    }
}
