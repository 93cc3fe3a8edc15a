//! `lfd bench priors`: what the appearance prior does to registration, measured as the
//! paper measures it (section VI) on generated scenes, with and without the prior on the
//! same pairs: the error of TPS-RPM's warp at ground-truth correspondences and its
//! bending cost, and the precision and recall of demo selection. Rope scenes of the
//! three knot steps give Table III and Fig. 4 (VI-A); towel scenes, flat, folded and
//! crumpled, give Table IV and Fig. 5 (VI-B).

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_registration::normalize::UnitBox;
use lfd_registration::{Cloud, Regularization, RpmParams, TpsBasis, register};
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::correspondence::correspondences;
use lfd_robot::scene::towel::{TowelState, TowelTruth};
use lfd_robot::scene::{Task, Truth, generate};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{Simulator, Table, WorldConfig};
use nalgebra::Point3;
use rayon::prelude::*;
use serde::Serialize;

use super::synthesize::{ROPE_MODEL, TOWEL_MODEL, progress};
use crate::cli_error::UsageError;
use crate::pipeline::perceive::label_frame;
use crate::pipeline::select::scene_cloud;
use crate::precision_recall::Curve;
use crate::rates::{mcnemar_exact, median};
use crate::rpm_args::{PriorArg, RpmArgs};
use crate::seeds::seeds;

/// Ground-truth correspondences lie at most this far apart along the rope, metres.
const SPACING_M: f64 = 0.01;

/// The steps of either task: the knot's steps, the towel's states, numbered 1 to 3.
const STEPS: [u32; 3] = [1, 2, 3];

/// Arguments of `lfd bench priors`.
#[derive(Debug, clap::Args)]
pub struct PriorsArgs {
    /// The scenes: `rope` (the three steps of an overhand knot, paper VI-A) or `towel`
    /// (flat, folded and crumpled, VI-B).
    #[arg(long, default_value = "rope")]
    pub task: String,
    /// Source scenes per step: the demonstrations' starting states.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub sources: u64,
    /// Target scenes per step: the test scenes.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub targets: u64,
    /// Seed of each step's first scene: its sources are the seeds from this one on, its
    /// targets the seeds after them.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub rpm: RpmArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A generated scene: its labelled cloud and its ground truth.
struct BenchScene {
    /// As `lfd scene generate` and `lfd transfer --generate` name it.
    name: String,
    step: u32,
    cloud: Cloud,
    truth: Truth,
}

/// Source points, and the target points they correspond to, in order.
type Matched = (Vec<Point3<f64>>, Vec<Point3<f64>>);

/// One way a target corresponds to a source: `source[i]` lies where `target[i]` does,
/// the points of the ground-truth fit; and the same for each region where a warp's
/// error is measured ([`regions`]).
struct Reading {
    source: Vec<Point3<f64>>,
    target: Vec<Point3<f64>>,
    regions: Vec<Matched>,
}

/// The sides compared: registration without the prior, and with it.
const WITHOUT: usize = 0;
const WITH: usize = 1;

/// One source registered to one target, without the prior and with it.
struct Pair {
    target: usize,
    /// By side: [`WITHOUT`], [`WITH`].
    warps: [Warp; 2],
    /// Bending cost of the ground-truth warp (scenes of one configuration only).
    truth_bending: Option<f64>,
}

/// What one registration gave.
struct Warp {
    /// The ranking cost under the side's weights (`Registration::cost`).
    cost: f64,
    /// `bending(f)`, in the registration frame.
    bending: f64,
    /// Per region, the mean distance from `f(p_i^s)` to `p_i^t` over its ground-truth
    /// correspondences, centimetres, in the reading nearest the warp (scenes of one
    /// configuration only).
    errors_cm: Option<Vec<f64>>,
}

/// What `lfd bench priors --json` prints.
#[derive(Debug, Serialize)]
struct Report {
    task: &'static str,
    sources_per_step: u64,
    targets_per_step: u64,
    /// Each step's seeds: `[first, last]` of its sources, then of its targets.
    source_seeds: [u64; 2],
    target_seeds: [u64; 2],
    /// How far apart a rope's ground-truth points lie at most (none for towels, whose
    /// points are the cloth's nodes).
    spacing_m: Option<f64>,
    scenes_seconds: f64,
    registrations: usize,
    registration_seconds: f64,
    /// Table III or IV: the pairs of each step whose scenes have one configuration.
    steps: Vec<StepQuality>,
    /// Fig. 4 or 5: every source ranked for every target.
    selection: SelectionQuality,
}

/// One step's warps, compared pair by pair.
#[derive(Debug, Serialize)]
struct StepQuality {
    step: u32,
    name: String,
    pairs: usize,
    /// The error in each region ([`regions`]).
    errors: Vec<RegionQuality>,
    bending_without_mean: f64,
    bending_with_mean: f64,
    ground_truth_bending_mean: f64,
}

/// One region's registration errors over a step's pairs.
#[derive(Debug, Serialize)]
struct RegionQuality {
    region: &'static str,
    without: Spread,
    with: Spread,
    /// Pairs whose error is lower with the prior, and lower without it.
    with_lower_error: u64,
    without_lower_error: u64,
    /// Two-sided exact sign test of those counts.
    sign_test_p: f64,
}

/// Mean and median of a region's errors, centimetres.
#[derive(Debug, Serialize)]
struct Spread {
    mean_cm: f64,
    median_cm: f64,
}

/// Demo selection over every target.
#[derive(Debug, Serialize)]
struct SelectionQuality {
    sources: usize,
    /// Targets with a source of their configuration; the others have no curve.
    targets: usize,
    /// Each side's curves (none when no target has a source of its configuration).
    without: Option<Ranked>,
    with: Option<Ranked>,
}

/// The mean precision-recall curve of one side, and how often its best-ranked source
/// has the target's configuration.
#[derive(Debug, Serialize)]
struct Ranked {
    top_1: usize,
    #[serde(flatten)]
    curve: Curve,
}

/// Runs `lfd bench priors`.
///
/// # Errors
/// An unknown task, a prior switched off (nothing to compare), seeds past the last, a
/// missing model or simulator, a scene that cannot be generated (named), and
/// registration errors.
pub fn run(args: &PriorsArgs) -> Result<()> {
    let task = Task::parse(&args.task).map_err(|e| UsageError(format!("--task: {e}")))?;
    if args.rpm.prior == PriorArg::None {
        let why = "--prior none: the benchmark compares registration with the prior and without it (histogram or kl)";
        return Err(UsageError(why.into()).into());
    }
    let per_step = args.sources + args.targets;
    let seeds = seeds(args.seed, Some(per_step), &format!("{per_step} scenes per step"))?;
    let with = args.rpm.params();
    let without = RpmParams { prior: None, ..with.clone() };
    let model = PatchNet::load(Path::new(match task {
        Task::Rope => ROPE_MODEL,
        Task::Towel => TOWEL_MODEL,
    }))?;

    let started = Instant::now();
    let (sources, targets) = scenes(task, seeds.clone(), args.sources, &model)?;
    let scenes_seconds = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let work: Vec<(usize, usize)> = (0..targets.len()).flat_map(|t| (0..sources.len()).map(move |s| (t, s))).collect();
    let bar = progress(work.len(), "registering", "pairs with and without the prior");
    let truth_fit = Regularization { bend: with.bend_final, rot: with.rot };
    let pairs = work
        .par_iter()
        .map(|&(target, source)| {
            let pair = pair(&sources[source], &targets[target], target, [&without, &with], &truth_fit);
            bar.inc(1);
            pair
        })
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();
    let registration_seconds = started.elapsed().as_secs_f64();

    let report = Report {
        task: task_name(task),
        sources_per_step: args.sources,
        targets_per_step: args.targets,
        source_seeds: [seeds.start, seeds.start + args.sources - 1],
        target_seeds: [seeds.start + args.sources, seeds.end - 1],
        spacing_m: (task == Task::Rope).then_some(SPACING_M),
        scenes_seconds,
        registrations: 2 * pairs.len(),
        registration_seconds,
        steps: STEPS.iter().filter_map(|&s| step_quality(task, s, &pairs, &targets)).collect(),
        selection: selection_quality(&pairs, &sources, &targets),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print(task, &report, &with);
    }
    Ok(())
}

/// The task's name, as `--task` takes it.
fn task_name(task: Task) -> &'static str {
    match task {
        Task::Rope => "rope",
        Task::Towel => "towel",
    }
}

/// A step's name: the knot step's number, the towel's state.
fn step_name(task: Task, step: u32) -> String {
    match task {
        Task::Rope => step.to_string(),
        Task::Towel => TowelState::ALL[step as usize - 1].name().into(),
    }
}

/// Where a task's warp errors are measured, each point of a [`Reading`]'s regions: along
/// the whole rope (`D_points`, Table III); at the towel's four corners and four edge
/// midpoints (`D_corners`, `D_midpoints`, Table IV).
fn regions(task: Task) -> &'static [&'static str] {
    match task {
        Task::Rope => &["points"],
        Task::Towel => &["corners", "midpoints"],
    }
}

/// Each step's source and target scenes, generated in one simulator and labelled by
/// `model`: the first `sources` of `seeds` are sources, the rest targets.
fn scenes(
    task: Task,
    seeds: std::ops::Range<u64>,
    sources: u64,
    model: &PatchNet,
) -> Result<(Vec<BenchScene>, Vec<BenchScene>)> {
    let mut sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    let table = Table::default();
    let bar = progress(STEPS.len() * seeds.clone().count(), "scenes", "laid out and labelled");
    let (mut as_sources, mut as_targets) = (Vec::new(), Vec::new());
    for step in STEPS {
        for seed in seeds.clone() {
            let name = format!("{}:{}:{seed}", task_name(task), step_name(task, step));
            sim.reset()?;
            let scene = generate(&mut sim, task, &step.to_string(), seed, &table)
                .with_context(|| format!("generating scene {name}"))?;
            let labelled = label_frame(&scene.frame, &table, model).with_context(|| format!("scene {name}"))?;
            let cloud = scene_cloud(&labelled).with_context(|| format!("scene {name}"))?;
            let scene = BenchScene { name, step, cloud, truth: scene.truth };
            if seed - seeds.start < sources {
                as_sources.push(scene);
            } else {
                as_targets.push(scene);
            }
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok((as_sources, as_targets))
}

/// `source` registered to `target` (the `t`-th) with each of `params` (by side), and
/// the warps' errors at the ground-truth correspondences when the scenes have one
/// configuration.
fn pair(
    source: &BenchScene,
    target: &BenchScene,
    t: usize,
    params: [&RpmParams; 2],
    truth_fit: &Regularization,
) -> Result<Pair> {
    let context = || format!("registering scene {} to {}", source.name, target.name);
    let truth = ground_truth(source, target, truth_fit).with_context(context)?;
    let warp = |p: &RpmParams| -> Result<Warp> {
        let reg = register(&source.cloud, &target.cloud, p).with_context(context)?;
        let mean_distance = |(from, to): &Matched| {
            let mapped = from.iter().map(|p| Point3::from(reg.forward.eval(&[p.x, p.y, p.z])));
            100.0 * mapped.zip(to).map(|(f, t)| (f - t).norm()).sum::<f64>() / to.len() as f64
        };
        // Against the reading nearest the warp, where the scenes fit more than one way.
        let errors_cm = truth.as_ref().and_then(|(readings, _)| {
            readings
                .iter()
                .map(|r| r.regions.iter().map(mean_distance).collect::<Vec<f64>>())
                .min_by(|a, b| a.iter().sum::<f64>().total_cmp(&b.iter().sum()))
        });
        Ok(Warp { cost: reg.cost(p), bending: reg.bending_forward, errors_cm })
    };
    Ok(Pair {
        target: t,
        warps: [warp(params[WITHOUT])?, warp(params[WITH])?],
        truth_bending: truth.map(|(_, bending)| bending),
    })
}

/// The ground truth of `source` to `target` (paper VI-A(i), VI-B(ii)): every reading
/// of the target that corresponds to the source ([`readings`]), and the bending cost of
/// the one whose TPS fit has the lowest TPS objective (eq. 1), in the registration
/// frame (each scene in its cloud's unit box); none for scenes of different
/// configurations. Where the scenes fit more than one way, each reading is as right a
/// warp as another.
fn ground_truth(source: &BenchScene, target: &BenchScene, fit: &Regularization) -> Result<Option<(Vec<Reading>, f64)>> {
    let (from, to) = (source.cloud.frame(), target.cloud.frame());
    let boxed = |frame: &UnitBox, points: &[Point3<f64>]| -> Vec<[f64; 3]> {
        points.iter().map(|p| frame.apply(&[p.x, p.y, p.z])).collect()
    };
    let readings = readings(&source.truth, &target.truth);
    let mut best: Option<(f64, f64)> = None;
    // A towel's readings share their source points, and so the basis of the fit.
    let mut basis: Option<(Vec<[f64; 3]>, TpsBasis)> = None;
    for r in &readings {
        let (x, y) = (boxed(from, &r.source), boxed(to, &r.target));
        let (_, b) = match basis.take() {
            Some((points, b)) if points == x => basis.insert((points, b)),
            _ => basis.insert((x.clone(), TpsBasis::new(&x, "ground-truth points")?)),
        };
        let f = b.fit(&y, None, fit)?;
        let objective = fit.objective(&f, &x, &y);
        if best.is_none_or(|b| objective < b.0) {
            best = Some((objective, f.bending_cost()));
        }
    }
    Ok(best.map(|(_, bending)| (readings, bending)))
}

/// Every reading of `target` whose points correspond to those of `source`.
///
/// Two ropes of one crossing configuration (VI-A(i)) are cut at their ends and passes,
/// and their segments resampled in order; their regions are the whole rope. Two towels
/// of one state (VI-B(ii)) correspond node to node under each of the grid's eight
/// symmetries, which name the same cloth; their regions are the four corners and the
/// four edge midpoints. Scenes of different configurations, states or tasks have none.
fn readings(source: &Truth, target: &Truth) -> Vec<Reading> {
    match (source, target) {
        (Truth::Rope(s), Truth::Rope(t)) => {
            let line = |l: &[[f64; 3]]| l.iter().map(|&p| Point3::from(p)).collect::<Vec<_>>();
            correspondences(&line(&s.centre_line), &line(&t.centre_line), SPACING_M)
                .into_iter()
                .map(|c| Reading {
                    regions: vec![(c.source.clone(), c.target.clone())],
                    source: c.source,
                    target: c.target,
                })
                .collect()
        }
        (Truth::Towel(s), Truth::Towel(t)) => towel_readings(s, t),
        _ => Vec::new(),
    }
}

/// The readings of two towels of one state and grid, one per symmetry of `target`'s grid.
fn towel_readings(source: &TowelTruth, target: &TowelTruth) -> Vec<Reading> {
    if source.state != target.state || source.nodes_per_side != target.nodes_per_side {
        return Vec::new();
    }
    let nodes: Vec<Point3<f64>> = source.nodes.iter().map(|&p| Point3::from(p)).collect();
    target
        .symmetries()
        .iter()
        .map(|s| {
            let to = |k: usize| Point3::from(target.nodes[s[k]]);
            let region = |ks: &[usize]| (ks.iter().map(|&k| nodes[k]).collect(), ks.iter().map(|&k| to(k)).collect());
            Reading {
                source: nodes.clone(),
                target: (0..nodes.len()).map(to).collect(),
                regions: vec![region(&source.corners), region(&source.edge_midpoints)],
            }
        })
        .collect()
}

/// Table III's (IV's) rows of `step`: its pairs with a ground truth; `None` without any.
fn step_quality(task: Task, step: u32, pairs: &[Pair], targets: &[BenchScene]) -> Option<StepQuality> {
    let mine: Vec<&Pair> =
        pairs.iter().filter(|p| targets[p.target].step == step && p.truth_bending.is_some()).collect();
    if mine.is_empty() {
        return None;
    }
    let n = mine.len() as f64;
    let error = |p: &Pair, side: usize, r: usize| p.warps[side].errors_cm.as_ref().map_or(f64::NAN, |e| e[r]);
    let errors = regions(task)
        .iter()
        .enumerate()
        .map(|(r, &region)| {
            let spread = |side: usize| {
                let mut errors: Vec<f64> = mine.iter().map(|p| error(p, side, r)).collect();
                errors.sort_by(f64::total_cmp);
                Spread { mean_cm: errors.iter().sum::<f64>() / n, median_cm: median(&errors).unwrap_or(f64::NAN) }
            };
            let lower = |a: usize, b: usize| mine.iter().filter(|p| error(p, a, r) < error(p, b, r)).count() as u64;
            let (with_lower_error, without_lower_error) = (lower(WITH, WITHOUT), lower(WITHOUT, WITH));
            RegionQuality {
                region,
                without: spread(WITHOUT),
                with: spread(WITH),
                with_lower_error,
                without_lower_error,
                sign_test_p: mcnemar_exact(with_lower_error, without_lower_error),
            }
        })
        .collect();
    let bending = |side: usize| mine.iter().map(|p| p.warps[side].bending).sum::<f64>() / n;
    Some(StepQuality {
        step,
        name: step_name(task, step),
        pairs: mine.len(),
        errors,
        bending_without_mean: bending(WITHOUT),
        bending_with_mean: bending(WITH),
        ground_truth_bending_mean: mine.iter().filter_map(|p| p.truth_bending).sum::<f64>() / n,
    })
}

/// Fig. 4 (5): for each target, every source ranked by its cost, `V_g` the sources of
/// the target's configuration (those with a ground truth); the curves averaged over the
/// targets with any.
fn selection_quality(pairs: &[Pair], sources: &[BenchScene], targets: &[BenchScene]) -> SelectionQuality {
    let side = |side: usize| {
        let curves: Vec<Curve> = (0..targets.len())
            .filter_map(|t| {
                let mut ranked: Vec<&Pair> = pairs.iter().filter(|p| p.target == t).collect();
                ranked.sort_by(|a, b| a.warps[side].cost.total_cmp(&b.warps[side].cost));
                let relevant: Vec<bool> = ranked.iter().map(|p| p.truth_bending.is_some()).collect();
                Curve::of(&relevant)
            })
            .collect();
        let top_1 = curves.iter().filter(|c| c.recall[0] > 0.0).count();
        (curves.len(), Curve::mean(&curves).map(|curve| Ranked { top_1, curve }))
    };
    let (targets_with_match, without) = side(WITHOUT);
    let (_, with) = side(WITH);
    SelectionQuality { sources: sources.len(), targets: targets_with_match, without, with }
}

/// The report as two tables and a curve.
fn print(task: Task, report: &Report, params: &RpmParams) {
    let (scenes, table, figure, relevant) = match task {
        Task::Rope => ("rope scenes of steps 1-3", "III", "4", "crossing configuration and handedness"),
        Task::Towel => ("towel scenes flat, folded and crumpled", "IV", "5", "state"),
    };
    println!(
        "{scenes}: {} sources (seeds {}-{}) and {} targets (seeds {}-{}) per step, laid out and labelled in {:.0} s",
        report.sources_per_step,
        report.source_seeds[0],
        report.source_seeds[1],
        report.targets_per_step,
        report.target_seeds[0],
        report.target_seeds[1],
        report.scenes_seconds
    );
    println!(
        "TPS-RPM, {} iterations, {} starting rotation(s), prior beta {}, ranking weights {} (appearance) and {} \
         (histogram): {} registrations in {:.0} s",
        params.iterations,
        params.turns,
        params.beta,
        params.appearance_weight,
        params.histogram_weight,
        report.registrations,
        report.registration_seconds
    );
    println!();
    println!("registration error at ground-truth correspondences, and bending cost of f (paper Table {table}):");
    println!("  step      pairs  measure        without (median)   with prior (median)  lower, with / without prior");
    for s in &report.steps {
        for (k, e) in s.errors.iter().enumerate() {
            let lead = if k == 0 { format!("{:<8}  {:>5}", s.name, s.pairs) } else { " ".repeat(15) };
            println!(
                "  {lead}  D_{:<10} cm {:>6.2} ({:>6.2})    {:>6.2} ({:>6.2})       {} / {} (sign test {})",
                e.region,
                e.without.mean_cm,
                e.without.median_cm,
                e.with.mean_cm,
                e.with.median_cm,
                e.with_lower_error,
                e.without_lower_error,
                if e.sign_test_p < 0.001 { "p < 0.001".into() } else { format!("p = {:.2}", e.sign_test_p) }
            );
        }
        println!(
            "  {}  bending of f   {:>9.4}           {:>9.4}             ground truth {:.4}",
            " ".repeat(15),
            s.bending_without_mean,
            s.bending_with_mean,
            s.ground_truth_bending_mean
        );
    }
    let sel = &report.selection;
    println!();
    println!(
        "demo selection, {} sources ranked for each of {} targets; relevant: the sources of the target's \
         {relevant} (paper Fig. {figure}):",
        sel.sources, sel.targets
    );
    let (Some(without), Some(with)) = (&sel.without, &sel.with) else {
        println!("  no target has a source of its configuration");
        return;
    };
    println!(
        "  best-ranked source relevant: {} / {} targets without the prior, {} / {} with it",
        without.top_1, sel.targets, with.top_1, sel.targets
    );
    println!(
        "  average precision: {:.3} without the prior, {:.3} with it",
        without.curve.average_precision, with.curve.average_precision
    );
    println!("     k   recall  precision (without)   recall  precision (with prior)");
    // Every curve has a point per source: each target ranks them all.
    let (a, b) = (&without.curve, &with.curve);
    for k in cut_offs(sel.sources) {
        println!(
            "  {k:>4}   {:>6.3}  {:>9.3}             {:>6.3}  {:>9.3}",
            a.recall[k - 1],
            a.precision[k - 1],
            b.recall[k - 1],
            b.precision[k - 1]
        );
    }
}

/// The cut-offs printed of a ranking of `n`: 1, 2, 5, every 10th, and `n`.
fn cut_offs(n: usize) -> Vec<usize> {
    let mut ks: Vec<usize> = [1, 2, 5].into_iter().chain((10..n).step_by(10)).filter(|&k| k < n).collect();
    ks.push(n);
    ks
}

#[cfg(test)]
mod tests {
    use lfd_robot::scene::rope::{RopeStep, RopeTruth};
    use nalgebra::Vector3;

    use super::*;

    fn towel(state: TowelState, shift_m: f64) -> TowelTruth {
        TowelTruth {
            state,
            nodes_per_side: 3,
            size_m: 0.2,
            nodes: (0..9).map(|k| [f64::from(k / 3) * 0.1 + shift_m, f64::from(k % 3) * 0.1, 0.7]).collect(),
            corners: [0, 2, 8, 6],
            edge_midpoints: [1, 5, 7, 3],
        }
    }

    #[test]
    fn towels_of_one_state_correspond_node_to_node_under_each_symmetry() {
        let (source, target) = (towel(TowelState::Flat, 0.0), towel(TowelState::Flat, 0.5));
        let all = towel_readings(&source, &target);
        assert_eq!(all.len(), 8);
        // The first is the identity: every node onto itself, moved as the towel moved.
        let moved = Vector3::new(0.5, 0.0, 0.0);
        assert!(all[0].source.iter().zip(&all[0].target).all(|(s, t)| (t - s - moved).norm() < 1e-12));
        let sorted = |points: &[Point3<f64>]| {
            let mut v: Vec<[i64; 2]> =
                points.iter().map(|p| [(p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64]).collect();
            v.sort_unstable();
            v
        };
        let at = |t: &TowelTruth, ks: &[usize]| ks.iter().map(|&k| Point3::from(t.nodes[k])).collect::<Vec<_>>();
        for r in &all {
            assert_eq!(r.source.len(), 9);
            assert_eq!(r.regions[0].0, at(&source, &source.corners));
            // Corners go to corners and midpoints to midpoints, whatever the symmetry.
            assert_eq!(sorted(&r.regions[0].1), sorted(&at(&target, &target.corners)));
            assert_eq!(sorted(&r.regions[1].1), sorted(&at(&target, &target.edge_midpoints)));
        }
        assert!(towel_readings(&source, &towel(TowelState::Folded, 0.0)).is_empty());
        let line: Vec<Point3<f64>> = (0..10).map(|i| Point3::new(0.05 * f64::from(i), 0.0, 0.7)).collect();
        let rope = Truth::Rope(RopeTruth::of(RopeStep::NoCrossing, &line));
        assert!(readings(&Truth::Towel(source), &rope).is_empty());
    }

    #[test]
    fn cut_offs_run_from_the_top_to_the_whole_ranking() {
        assert_eq!(cut_offs(1), [1]);
        assert_eq!(cut_offs(6), [1, 2, 5, 6]);
        assert_eq!(cut_offs(30), [1, 2, 5, 10, 20, 30]);
        assert_eq!(cut_offs(31), [1, 2, 5, 10, 20, 30, 31]);
    }
}
