//! `lfd appearance`: patch datasets labelled from simulation ground truth.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::{PatchNet, TrainParams};
use lfd_appearance::dataset::{self, Manifest, PatchSet, Sample, is_validation};
use lfd_appearance::hog::{HOG_LEN, hog_all};
use lfd_appearance::labels::rope_class;
use lfd_appearance::svm::{LinearSvm, SvmParams};
use lfd_appearance::{Crop, Downsampled, Image, PixelPoints, Preprocess, RopeClass, patches};
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::{Scene, Surface, Task, Truth, generate};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{Table, WorldConfig};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::cli_error::UsageError;

/// Arguments of `lfd appearance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: AppearanceCommand,
}

/// What to do.
#[derive(Debug, clap::Subcommand)]
pub enum AppearanceCommand {
    /// Generate scenes in simulation and write the 64x64 patch of every preprocessed point
    /// with its class from ground truth (points in the margin between two classes are
    /// left out): DIR/patches.bin (u8 RGB, 12,288 bytes a patch) and
    /// DIR/dataset.json (classes, and per patch its scene seed, step, class, pixel).
    Dataset(DatasetArgs),
    /// Train the patch CNN on a dataset (every fifth scene held out for validation) and
    /// keep the epoch with the best validation accuracy.
    Train(TrainArgs),
    /// Accuracy, per-class precision and recall, and the confusion matrix of a model on the
    /// held-out scenes of a dataset (or all of it with --all).
    Eval(EvalArgs),
    /// The paper's Table I baseline: linear SVMs (one class against the rest, L2 penalty,
    /// L2 loss) on the HOG features of the patches, trained on the training scenes and
    /// evaluated on the held-out ones as `eval` evaluates the CNN.
    Baseline(BaselineArgs),
}

/// Arguments of `lfd appearance baseline`.
#[derive(Debug, clap::Args)]
pub struct BaselineArgs {
    /// A dataset directory from `lfd appearance dataset`.
    #[arg(long)]
    pub data: PathBuf,
    /// The SVM's loss weight C (the paper's 0.001).
    #[arg(long, default_value_t = 0.001)]
    pub c: f64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `lfd appearance train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// A dataset directory from `lfd appearance dataset`.
    #[arg(long)]
    pub data: PathBuf,
    /// The model to write (safetensors; the sidecar goes to MODEL.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Passes over the training patches.
    #[arg(long, default_value_t = 15)]
    pub epochs: usize,
    /// Patches per optimisation step.
    #[arg(long, default_value_t = 128)]
    pub batch: usize,
    /// Adam learning rate of the first epoch.
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    /// Let the learning rate fall along half a cosine towards this by the last epoch
    /// (without it, the rate stays constant).
    #[arg(long)]
    pub final_learning_rate: Option<f64>,
    /// Seed of initialisation and shuffling.
    #[arg(long, default_value_t = 0)]
    pub seed: i64,
    /// cpu (training on a GPU needs a CUDA build of lfd).
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

/// Arguments of `lfd appearance eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The model.
    #[arg(long)]
    pub model: PathBuf,
    /// A dataset directory.
    #[arg(long)]
    pub data: PathBuf,
    /// Evaluate on every scene, not only the held-out ones.
    #[arg(long)]
    pub all: bool,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `lfd appearance dataset`.
#[derive(Debug, clap::Args)]
pub struct DatasetArgs {
    /// rope (towel datasets are not available yet).
    #[arg(long)]
    pub task: String,
    /// Number of scenes; they use seeds FIRST, FIRST+1, ... and cycle through the steps.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub scenes: u32,
    /// Seed of the first scene.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory (must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// Background patches kept per rope patch (table points are removed by preprocessing
    /// but the class must still be learnt).
    #[arg(long, default_value_t = 0.3)]
    pub background_ratio: f64,
}

/// Runs `lfd appearance`.
///
/// # Errors
/// Usage errors for an unknown task or an existing output; data errors otherwise.
pub fn run(args: &Args) -> Result<()> {
    match &args.command {
        AppearanceCommand::Dataset(a) => dataset(a),
        AppearanceCommand::Train(a) => train(a),
        AppearanceCommand::Eval(a) => eval(a),
        AppearanceCommand::Baseline(a) => baseline(a),
    }
}

fn dataset(args: &DatasetArgs) -> Result<()> {
    if args.task != "rope" {
        return Err(UsageError(format!("--task {}: only rope datasets can be made so far", args.task)).into());
    }
    if !(args.background_ratio.is_finite() && args.background_ratio >= 0.0) {
        return Err(UsageError(format!(
            "--background-ratio {}: a non-negative number expected",
            args.background_ratio
        ))
        .into());
    }
    if args.out.exists() {
        return Err(UsageError(format!(
            "--out {}: already exists; datasets are never overwritten",
            args.out.display()
        ))
        .into());
    }
    if args.seed.checked_add(u64::from(args.scenes)).is_none() {
        return Err(UsageError(format!("--seed {}: too large for {} scenes", args.seed, args.scenes)).into());
    }
    let config = WorldConfig::default();
    let table = config.table;
    let mut sim = PyBullet::new(Pr2::builtin()?, config).context("starting the simulator")?;
    let tty = std::io::stderr().is_terminal();
    let (mut samples, mut bytes) = (Vec::new(), Vec::new());
    for k in 0..u64::from(args.scenes) {
        let seed = args.seed + k;
        let step = (k % 3 + 1).to_string();
        let scene = generate(&mut sim, Task::Rope, &step, seed, &table)?;
        let (mut these, patch_bytes) = label_scene(&scene, &table, args.background_ratio, seed)?;
        samples.append(&mut these);
        bytes.extend_from_slice(&patch_bytes);
        if tty {
            eprint!("\rscene {}/{}  {} patches", k + 1, args.scenes, samples.len());
        }
    }
    if tty {
        eprintln!();
    }
    let counts: Vec<usize> =
        (0..RopeClass::ALL.len()).map(|c| samples.iter().filter(|s| s.class == c).count()).collect();
    let manifest = Manifest {
        format: dataset::FORMAT.into(),
        version: 1,
        task: "rope".into(),
        patch: lfd_appearance::PATCH,
        classes: RopeClass::ALL.iter().map(|c| c.name().to_owned()).collect(),
        class_counts: counts.clone(),
        samples,
    };
    crate::output::write_dir_atomic(
        &args.out,
        &[("patches.bin", bytes), ("dataset.json", serde_json::to_vec_pretty(&manifest)?)],
    )?;
    let summary: Vec<String> = RopeClass::ALL.iter().zip(&counts).map(|(c, n)| format!("{n} {}", c.name())).collect();
    println!(
        "{} patches from {} scenes ({}) written to {}",
        counts.iter().sum::<usize>(),
        args.scenes,
        summary.join(", "),
        args.out.display()
    );
    Ok(())
}

/// The patches of one scene: every point that survives preprocessing, plus a share of
/// the background it removed, each with its class.
fn label_scene(scene: &Scene, table: &Table, background_ratio: f64, seed: u64) -> Result<(Vec<Sample>, Vec<u8>)> {
    let Truth::Rope(truth) = &scene.truth else { bail!("a rope scene was expected") };
    let c = &scene.cloud;
    let positions: Vec<[f64; 3]> = c.cloud.points.iter().map(|p| [p.x, p.y, p.z]).collect();
    let cloud = PixelPoints { positions: &positions, rgb: &c.cloud.rgb, pixels: &c.cloud.pixels };
    let k = &scene.frame.intrinsics;
    let kept =
        Preprocess { crop: Some(Crop::above_table(table.x_m, table.y_m, table.top_z_m)), ..Preprocess::default() }
            .run(cloud, k.width, k.height)?;
    let everything = Preprocess {
        crop: Some(Crop::above_table(table.x_m, table.y_m, table.top_z_m)),
        background: Vec::new(),
        ..Preprocess::default()
    }
    .run(cloud, k.width, k.height)?;
    let crossings: Vec<[f64; 2]> =
        truth.configuration.crossings.iter().map(|x| [x.position[0], x.position[1]]).collect();
    // rope_s runs along the rope's capsules at their nominal length; so does this.
    let length = scene.rope.length_m();
    let class_of = |representative: usize, position: [f64; 3]| {
        let on_rope = c.surface[representative] == Surface::Rope;
        rope_class(on_rope.then_some(c.rope_s_m[representative]), length, position, &crossings)
    };
    // Each voxel's pixel and class; voxels in a margin between classes have none.
    let labelled = |d: &Downsampled| -> Vec<([u32; 2], RopeClass)> {
        d.representative
            .iter()
            .zip(&d.points)
            .zip(&d.pixels)
            .filter_map(|((&r, &p), &px)| class_of(r, p).map(|class| (px, class)))
            .collect()
    };
    let mut chosen = labelled(&kept);
    let rope = chosen.iter().filter(|(_, cl)| *cl != RopeClass::Background).count();
    let kept_pixels: std::collections::HashSet<[u32; 2]> = kept.pixels.iter().copied().collect();
    let mut removed: Vec<([u32; 2], RopeClass)> = labelled(&everything)
        .into_iter()
        .filter(|(px, cl)| *cl == RopeClass::Background && !kept_pixels.contains(px))
        .collect();
    removed.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    removed.truncate((rope as f64 * background_ratio).round() as usize);
    chosen.extend(removed);
    let image = Image::new(k.width, k.height, &scene.frame.rgb)?;
    let pixels: Vec<[u32; 2]> = chosen.iter().map(|(px, _)| *px).collect();
    let bytes = patches(&image, &pixels)?;
    let samples = chosen
        .into_iter()
        .map(|(pixel, class)| Sample { seed, step: scene.step, class: class as usize, pixel })
        .collect();
    Ok((samples, bytes))
}

fn train(args: &TrainArgs) -> Result<()> {
    if args.device != "cpu" {
        return Err(UsageError(format!("--device {}: this build of lfd trains on the cpu", args.device)).into());
    }
    let positive = |r: f64| r > 0.0 && r.is_finite();
    let final_learning_rate = args.final_learning_rate.unwrap_or(args.learning_rate);
    if args.epochs == 0 || args.batch == 0 || !positive(args.learning_rate) || !positive(final_learning_rate) {
        return Err(
            UsageError("--epochs, --batch, --learning-rate and --final-learning-rate must be positive".into()).into()
        );
    }
    let sidecar = lfd_appearance::cnn::sidecar_path(&args.out);
    if let Some(existing) = [&args.out, &sidecar].into_iter().find(|p| p.exists()) {
        return Err(UsageError(format!("--out: {} exists; models are never overwritten", existing.display())).into());
    }
    let data = PatchSet::load(&args.data)?;
    let ((train_x, train_y), (valid_x, valid_y)) = split(&data, &args.data)?;
    let (mean, std) = lfd_appearance::cnn::channel_stats(&train_x);
    let mut model = PatchNet::new(data.manifest.classes.clone(), mean, std, args.seed);
    let params = TrainParams {
        epochs: args.epochs,
        batch: args.batch,
        learning_rate: args.learning_rate,
        final_learning_rate,
        seed: args.seed,
    };
    let started = std::time::Instant::now();
    let history =
        lfd_appearance::cnn::train(&mut model, (&train_x, &train_y), (&valid_x, &valid_y), &params, |epoch, e| {
            eprintln!(
                "epoch {:>3}/{}: loss {:.4}, validation accuracy {:.4}",
                epoch + 1,
                args.epochs,
                e.loss,
                e.accuracy
            );
        })?;
    let seconds = started.elapsed().as_secs_f64();
    let best = history.iter().map(|e| e.accuracy).fold(0.0, f64::max);
    model.info.training = serde_json::json!({
        "data": args.data, "train_patches": train_y.len(), "validation_patches": valid_y.len(),
        "validation": "scenes whose seed is 4 mod 5", "params": params, "history": history,
        "best_validation_accuracy": best, "seconds": seconds, "parameters": model.parameter_count(),
    });
    if let Some(dir) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    model.save(&args.out)?;
    println!(
        "trained on {} patches in {seconds:.0} s: best validation accuracy {best:.4}; model written to {}",
        train_y.len(),
        args.out.display()
    );
    Ok(())
}

fn eval(args: &EvalArgs) -> Result<()> {
    let model = PatchNet::load(&args.model)?;
    let data = PatchSet::load(&args.data)?;
    if model.info.classes != data.manifest.classes {
        bail!(
            "{}: the model's classes {:?} are not the dataset's {:?}",
            args.model.display(),
            model.info.classes,
            data.manifest.classes
        );
    }
    let (x, y) = data.select(|s| args.all || is_validation(s.seed));
    let k = model.info.classes.len();
    let p = model.probabilities(&x, y.len())?;
    let predicted: Vec<usize> = p.chunks_exact(k).map(lfd_appearance::cnn::argmax).collect();
    report(&model.info.classes, &y, &predicted, args.json, serde_json::json!({}));
    Ok(())
}

fn baseline(args: &BaselineArgs) -> Result<()> {
    if !(args.c > 0.0 && args.c.is_finite()) {
        return Err(UsageError(format!("--c {}: a positive number expected", args.c)).into());
    }
    let data = PatchSet::load(&args.data)?;
    let ((train_x, train_y), (valid_x, valid_y)) = split(&data, &args.data)?;
    let started = std::time::Instant::now();
    let features = hog_all(&train_x, train_y.len());
    let classes = &data.manifest.classes;
    let params = SvmParams { c: args.c, ..SvmParams::default() };
    let svm = LinearSvm::train(&features, &train_y, classes.len(), &params)?;
    let seconds = started.elapsed().as_secs_f64();
    let predicted = svm.predict_all(&hog_all(&valid_x, valid_y.len()));
    if !args.json {
        println!(
            "HOG ({HOG_LEN} features) + linear SVM (C = {}) trained on {} patches in {seconds:.1} s ({:?} passes)",
            args.c,
            train_y.len(),
            svm.passes
        );
    }
    let about =
        serde_json::json!({ "train_patches": train_y.len(), "seconds": seconds, "c": args.c, "passes": svm.passes });
    report(classes, &valid_y, &predicted, args.json, about);
    Ok(())
}

/// Patches (row-major RGB bytes) and their labels.
type Patches = (Vec<u8>, Vec<i64>);

/// The training and the held-out patches of `data` (read from `dir`).
///
/// # Errors
/// A dataset with no scenes on one side of the split.
fn split(data: &PatchSet, dir: &Path) -> Result<(Patches, Patches)> {
    let train = data.select(|s| !is_validation(s.seed));
    let valid = data.select(|s| is_validation(s.seed));
    if train.1.is_empty() || valid.1.is_empty() {
        bail!(
            "{}: training needs scenes on both sides of the split (every fifth seed is held out); use 5 or more scenes",
            dir.display()
        );
    }
    Ok((train, valid))
}

/// Prints the accuracy, per-class precision and recall and the confusion matrix of
/// `predicted` against `truth` (as one JSON object with `about`'s fields added, with
/// `json`).
fn report(classes: &[String], truth: &[i64], predicted: &[usize], json: bool, about: serde_json::Value) {
    let k = classes.len();
    let mut confusion = vec![vec![0usize; k]; k];
    for (&t, &p) in truth.iter().zip(predicted) {
        confusion[usize::try_from(t).unwrap_or(0)][p] += 1;
    }
    let right: usize = (0..k).map(|c| confusion[c][c]).sum();
    let accuracy = right as f64 / truth.len().max(1) as f64;
    let precision: Vec<f64> =
        (0..k).map(|c| confusion[c][c] as f64 / (0..k).map(|t| confusion[t][c]).sum::<usize>().max(1) as f64).collect();
    let recall: Vec<f64> =
        (0..k).map(|c| confusion[c][c] as f64 / confusion[c].iter().sum::<usize>().max(1) as f64).collect();
    if json {
        let mut out = serde_json::json!({ "patches": truth.len(), "accuracy": accuracy, "classes": classes, "precision": precision, "recall": recall, "confusion": confusion });
        if let (Some(out), serde_json::Value::Object(about)) = (out.as_object_mut(), about) {
            out.extend(about);
        }
        println!("{out}");
        return;
    }
    println!("{} patches: accuracy {accuracy:.4}", truth.len());
    println!("{:<12} {:>9} {:>9}   confusion (rows: truth, columns: predicted)", "class", "precision", "recall");
    for c in 0..k {
        let row: Vec<String> = confusion[c].iter().map(|n| format!("{n:>6}")).collect();
        println!("{:<12} {:>9.4} {:>9.4}   {}", classes[c], precision[c], recall[c], row.join(""));
    }
}
