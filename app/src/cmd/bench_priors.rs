//! `lfd bench priors`: what the appearance prior does to registration, measured as the
//! paper measures it (section VI-A) on generated rope scenes of the three knot steps,
//! with and without the prior on the same pairs: the error of TPS-RPM's warp at
//! ground-truth point correspondences and its bending cost (Table III), and the
//! precision and recall of demo selection (Fig. 4).

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::PatchNet;
use lfd_registration::normalize::UnitBox;
use lfd_registration::{Cloud, Regularization, RpmParams, TpsBasis, register};
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::correspondence::{Correspondence, correspondences};
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::scene::{Task, Truth, generate};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{Simulator, Table, WorldConfig};
use nalgebra::Point3;
use rayon::prelude::*;
use serde::Serialize;

use super::synthesize::{ROPE_MODEL, progress};
use crate::cli_error::UsageError;
use crate::pipeline::perceive::label_frame;
use crate::pipeline::select::scene_cloud;
use crate::precision_recall::Curve;
use crate::rates::{mcnemar_exact, median};
use crate::rpm_args::{PriorArg, RpmArgs};
use crate::seeds::seeds;

/// Ground-truth correspondences lie at most this far apart along the rope, metres.
const SPACING_M: f64 = 0.01;

/// Arguments of `lfd bench priors`.
#[derive(Debug, clap::Args)]
pub struct PriorsArgs {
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

/// A generated rope scene: its labelled cloud and its ground truth.
struct RopeScene {
    step: u32,
    seed: u64,
    cloud: Cloud,
    centre_line: Vec<Point3<f64>>,
}

/// The sides compared: registration without the prior, and with it.
const WITHOUT: usize = 0;
const WITH: usize = 1;

/// One source registered to one target, without the prior and with it.
struct Pair {
    target: usize,
    /// By side: [`WITHOUT`], [`WITH`].
    warps: [Warp; 2],
    /// Bending cost of the ground-truth warp (ropes of one configuration only).
    truth_bending: Option<f64>,
}

/// What one registration gave.
struct Warp {
    /// The ranking cost under the side's weights (`Registration::cost`).
    cost: f64,
    /// `bending(f)`, in the registration frame.
    bending: f64,
    /// `D_points` over its count: the mean distance from `f(p_i^s)` to `p_i^t` over the
    /// ground-truth correspondences, centimetres (ropes of one configuration only).
    error_cm: Option<f64>,
}

/// What `lfd bench priors --json` prints.
#[derive(Debug, Serialize)]
struct Report {
    sources_per_step: u64,
    targets_per_step: u64,
    /// Each step's seeds: `[first, last]` of its sources, then of its targets.
    source_seeds: [u64; 2],
    target_seeds: [u64; 2],
    spacing_m: f64,
    scenes_seconds: f64,
    registrations: usize,
    registration_seconds: f64,
    /// Table III: the pairs of each step whose ropes have one crossing configuration.
    steps: Vec<StepQuality>,
    /// Fig. 4: every source ranked for every target.
    selection: SelectionQuality,
}

/// One step's warps, compared pair by pair.
#[derive(Debug, Serialize)]
struct StepQuality {
    step: u32,
    pairs: usize,
    without: Quality,
    with: Quality,
    ground_truth_bending_mean: f64,
    /// Pairs whose error is lower with the prior, and lower without it.
    with_lower_error: u64,
    without_lower_error: u64,
    /// Two-sided exact sign test of those counts.
    sign_test_p: f64,
}

/// Registration error and bending over a step's pairs.
#[derive(Debug, Serialize)]
struct Quality {
    error_cm_mean: f64,
    error_cm_median: f64,
    bending_mean: f64,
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
/// A prior switched off (nothing to compare), seeds past the last, a missing model or
/// simulator, a scene that cannot be generated (named), and registration errors.
pub fn run(args: &PriorsArgs) -> Result<()> {
    if args.rpm.prior == PriorArg::None {
        let why = "--prior none: the benchmark compares registration with the prior and without it (histogram or kl)";
        return Err(UsageError(why.into()).into());
    }
    let per_step = args.sources + args.targets;
    let seeds = seeds(args.seed, Some(per_step), &format!("{per_step} scenes per step"))?;
    let with = args.rpm.params();
    let without = RpmParams { prior: None, ..with.clone() };
    let model = PatchNet::load(Path::new(ROPE_MODEL))?;

    let started = Instant::now();
    let (sources, targets) = scenes(seeds.clone(), args.sources, &model)?;
    let scenes_seconds = started.elapsed().as_secs_f64();

    let started = Instant::now();
    let work: Vec<(usize, usize)> = (0..targets.len()).flat_map(|t| (0..sources.len()).map(move |s| (t, s))).collect();
    let bar = progress(work.len(), "registering", "pairs with and without the prior");
    let truth_fit = Regularization { bend: with.bend_final, rot: with.rot };
    let pairs = work
        .par_iter()
        .map(|&(target, source)| {
            let pair = pair(&sources, &targets, target, source, [&without, &with], &truth_fit);
            bar.inc(1);
            pair
        })
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();
    let registration_seconds = started.elapsed().as_secs_f64();

    let report = Report {
        sources_per_step: args.sources,
        targets_per_step: args.targets,
        source_seeds: [seeds.start, seeds.start + args.sources - 1],
        target_seeds: [seeds.start + args.sources, seeds.end - 1],
        spacing_m: SPACING_M,
        scenes_seconds,
        registrations: 2 * pairs.len(),
        registration_seconds,
        steps: RopeStep::ALL.iter().filter_map(|s| step_quality(s.number(), &pairs, &targets)).collect(),
        selection: selection_quality(&pairs, &sources, &targets),
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print(&report, &with);
    }
    Ok(())
}

/// Each step's source and target scenes, generated in one simulator and labelled by
/// `model`: the first `sources` of `seeds` are sources, the rest targets.
fn scenes(seeds: std::ops::Range<u64>, sources: u64, model: &PatchNet) -> Result<(Vec<RopeScene>, Vec<RopeScene>)> {
    let mut sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    let table = Table::default();
    let bar = progress(RopeStep::ALL.len() * seeds.clone().count(), "scenes", "laid out and labelled");
    let (mut as_sources, mut as_targets) = (Vec::new(), Vec::new());
    for step in RopeStep::ALL {
        for seed in seeds.clone() {
            let name = format!("rope:{}:{seed}", step.number());
            sim.reset()?;
            let scene = generate(&mut sim, Task::Rope, &step.number().to_string(), seed, &table)
                .with_context(|| format!("generating scene {name}"))?;
            let Truth::Rope(truth) = scene.truth else { bail!("scene {name}: the generator made no rope") };
            let labelled = label_frame(&scene.frame, &table, model).with_context(|| format!("scene {name}"))?;
            let rope = RopeScene {
                step: step.number(),
                seed,
                cloud: scene_cloud(&labelled).with_context(|| format!("scene {name}"))?,
                centre_line: truth.centre_line.iter().map(|&p| Point3::from(p)).collect(),
            };
            if seed - seeds.start < sources {
                as_sources.push(rope);
            } else {
                as_targets.push(rope);
            }
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok((as_sources, as_targets))
}

/// Source `s` registered to target `t` with each of `params` (by side), and the warps'
/// error at the ground-truth correspondences when the ropes have one configuration.
fn pair(
    sources: &[RopeScene],
    targets: &[RopeScene],
    t: usize,
    s: usize,
    params: [&RpmParams; 2],
    truth_fit: &Regularization,
) -> Result<Pair> {
    let (source, target) = (&sources[s], &targets[t]);
    let context =
        || format!("registering scene rope:{}:{} to rope:{}:{}", source.step, source.seed, target.step, target.seed);
    let truth = ground_truth(source, target, truth_fit).with_context(context)?;
    let warp = |p: &RpmParams| -> Result<Warp> {
        let reg = register(&source.cloud, &target.cloud, p).with_context(context)?;
        // Against the reading nearest the warp, where the ropes fit more than one way.
        let error_cm = truth.as_ref().map(|(readings, _)| {
            let error = |c: &Correspondence| {
                let mapped = c.source.iter().map(|p| Point3::from(reg.forward.eval(&[p.x, p.y, p.z])));
                mapped.zip(&c.target).map(|(f, t)| (f - t).norm()).sum::<f64>() / c.target.len() as f64
            };
            100.0 * readings.iter().map(error).fold(f64::INFINITY, f64::min)
        });
        Ok(Warp { cost: reg.cost(p), bending: reg.bending_forward, error_cm })
    };
    Ok(Pair {
        target: t,
        warps: [warp(params[WITHOUT])?, warp(params[WITH])?],
        truth_bending: truth.map(|(_, bending)| bending),
    })
}

/// The ground truth of `source` to `target` (paper VI-A(i)): every reading of the
/// target with the source's crossing configuration, and the bending cost of the one
/// whose TPS fit has the lowest TPS objective (eq. 1), in the registration frame (each
/// rope in its cloud's unit box); none for ropes of different configurations. Ropes
/// without crossings fit either way round, which is as right a warp as the other.
fn ground_truth(
    source: &RopeScene,
    target: &RopeScene,
    fit: &Regularization,
) -> Result<Option<(Vec<Correspondence>, f64)>> {
    let (from, to) = (source.cloud.frame(), target.cloud.frame());
    let boxed = |frame: &UnitBox, points: &[Point3<f64>]| -> Vec<[f64; 3]> {
        points.iter().map(|p| frame.apply(&[p.x, p.y, p.z])).collect()
    };
    let readings = correspondences(&source.centre_line, &target.centre_line, SPACING_M);
    let mut best: Option<(f64, f64)> = None;
    for c in &readings {
        let (x, y) = (boxed(from, &c.source), boxed(to, &c.target));
        let f = TpsBasis::new(&x, "ground-truth points")?.fit(&y, None, fit)?;
        let objective = fit.objective(&f, &x, &y);
        if best.is_none_or(|b| objective < b.0) {
            best = Some((objective, f.bending_cost()));
        }
    }
    Ok(best.map(|(_, bending)| (readings, bending)))
}

/// Table III's row of `step`: its pairs with a ground truth; `None` without any.
fn step_quality(step: u32, pairs: &[Pair], targets: &[RopeScene]) -> Option<StepQuality> {
    let mine: Vec<&Pair> =
        pairs.iter().filter(|p| targets[p.target].step == step && p.truth_bending.is_some()).collect();
    if mine.is_empty() {
        return None;
    }
    let n = mine.len() as f64;
    let quality = |side: usize| {
        let mut errors: Vec<f64> = mine.iter().filter_map(|p| p.warps[side].error_cm).collect();
        errors.sort_by(f64::total_cmp);
        Quality {
            error_cm_mean: errors.iter().sum::<f64>() / n,
            error_cm_median: median(&errors).unwrap_or(f64::NAN),
            bending_mean: mine.iter().map(|p| p.warps[side].bending).sum::<f64>() / n,
        }
    };
    let lower = |a: usize, b: usize| mine.iter().filter(|p| p.warps[a].error_cm < p.warps[b].error_cm).count() as u64;
    let (with_lower_error, without_lower_error) = (lower(WITH, WITHOUT), lower(WITHOUT, WITH));
    Some(StepQuality {
        step,
        pairs: mine.len(),
        without: quality(WITHOUT),
        with: quality(WITH),
        ground_truth_bending_mean: mine.iter().filter_map(|p| p.truth_bending).sum::<f64>() / n,
        with_lower_error,
        without_lower_error,
        sign_test_p: mcnemar_exact(with_lower_error, without_lower_error),
    })
}

/// Fig. 4: for each target, every source ranked by its cost, `V_g` the sources of the
/// target's crossing configuration (those with a ground truth); the curves averaged
/// over the targets with any.
fn selection_quality(pairs: &[Pair], sources: &[RopeScene], targets: &[RopeScene]) -> SelectionQuality {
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
fn print(report: &Report, params: &RpmParams) {
    println!(
        "rope scenes of steps 1-3: {} sources (seeds {}-{}) and {} targets (seeds {}-{}) per step, laid out and labelled in {:.0} s",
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
    println!("registration error at ground-truth correspondences, and bending cost of f (paper Table III):");
    println!("  step  pairs   D_points cm, mean (median)       bending cost of f        lower error");
    println!("                without         with prior       without  with   truth    with / without prior");
    for s in &report.steps {
        println!(
            "  {:<4}  {:>5}   {:>5.2} ({:>5.2})   {:>5.2} ({:>5.2})    {:>6.3}  {:>6.3} {:>6.3}   {} / {} (sign test p = {:.2})",
            s.step,
            s.pairs,
            s.without.error_cm_mean,
            s.without.error_cm_median,
            s.with.error_cm_mean,
            s.with.error_cm_median,
            s.without.bending_mean,
            s.with.bending_mean,
            s.ground_truth_bending_mean,
            s.with_lower_error,
            s.without_lower_error,
            s.sign_test_p
        );
    }
    let sel = &report.selection;
    println!();
    println!(
        "demo selection, {} sources ranked for each of {} targets; relevant: the sources of the target's \
         crossing configuration and handedness (paper Fig. 4):",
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
    use super::*;

    #[test]
    fn cut_offs_run_from_the_top_to_the_whole_ranking() {
        assert_eq!(cut_offs(1), [1]);
        assert_eq!(cut_offs(6), [1, 2, 5, 6]);
        assert_eq!(cut_offs(30), [1, 2, 5, 10, 20, 30]);
        assert_eq!(cut_offs(31), [1, 2, 5, 10, 20, 30, 31]);
    }
}
