//! `lfd appearance`: patch datasets labelled from simulation ground truth.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lfd_appearance::cnn::{PatchNet, TrainParams};
use lfd_appearance::dataset::{self, Manifest, PatchSet, is_validation};
use lfd_appearance::hog::{HOG_LEN, hog_all};
use lfd_appearance::svm::{LinearSvm, SvmParams};
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::{Task, generate};
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use crate::cli_error::UsageError;
use crate::patch_labels::{class_names, label_scene};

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
    /// Dataset directories from `lfd appearance dataset` (one or more, of distinct seeds).
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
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
    /// Dataset directories from `lfd appearance dataset` (one or more, of distinct seeds).
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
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
    /// `cpu`, the only device lfd trains on.
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

/// Arguments of `lfd appearance eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The model.
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset directories from `lfd appearance dataset` (one or more, of distinct seeds).
    #[arg(long, required = true, num_args = 1..)]
    pub data: Vec<PathBuf>,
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
    /// rope (endpoint, crossing, regular, background) or towel (the paper's ten classes:
    /// corner, edge and fold against the table or the towel, flat and wrinkled interior,
    /// background).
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
    /// Background patches kept per patch of the rope or towel (table points are removed
    /// by preprocessing but the class must still be learnt).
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
    let task = Task::parse(&args.task).map_err(|e| UsageError(format!("--task: {e}")))?;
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
    let seeds = crate::seeds::seeds(args.seed, Some(u64::from(args.scenes)), &format!("{} scenes", args.scenes))?;
    let config = WorldConfig::default();
    let table = config.table;
    let mut sim = PyBullet::new(Pr2::builtin()?, config).context("starting the simulator")?;
    let tty = std::io::stderr().is_terminal();
    let (mut samples, mut bytes) = (Vec::new(), Vec::new());
    for (k, seed) in seeds.enumerate() {
        let step = (k % 3 + 1).to_string();
        let scene = generate(&mut sim, task, &step, seed, &table)?;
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
    let classes = class_names(task);
    let counts: Vec<usize> = (0..classes.len()).map(|c| samples.iter().filter(|s| s.class == c).count()).collect();
    let manifest = Manifest {
        format: dataset::FORMAT.into(),
        version: 1,
        task: args.task.clone(),
        patch: lfd_appearance::PATCH,
        classes: classes.clone(),
        class_counts: counts.clone(),
        samples,
    };
    crate::output_dir::write_dir_atomic(
        &args.out,
        &[("patches.bin", bytes), ("dataset.json", serde_json::to_vec_pretty(&manifest)?)],
    )?;
    let summary: Vec<String> = classes.iter().zip(&counts).map(|(c, n)| format!("{n} {c}")).collect();
    println!(
        "{} patches from {} scenes ({}) written to {}",
        counts.iter().sum::<usize>(),
        args.scenes,
        summary.join(", "),
        args.out.display()
    );
    Ok(())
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
    let data = PatchSet::load_all(&args.data)?;
    let ((train_x, train_y), (valid_x, valid_y)) = split(&data)?;
    let (mean, std) = lfd_appearance::cnn::channel_stats(&train_x);
    let mut model = PatchNet::new(data.manifest.classes.clone(), mean, std, args.seed);
    crate::heap::keep_freed_memory();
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
    // A model that appeared under the name while this one trained is not replaced: the
    // training is kept under the first free name beside it.
    let taken = |p: &Path| p.exists() || lfd_appearance::cnn::sidecar_path(p).exists();
    let out = (0..1000)
        .map(|n| if n == 0 { args.out.clone() } else { numbered(&args.out, n) })
        .find(|p| !taken(p))
        .with_context(|| format!("--out {}: it and the 999 numbered names beside it are taken", args.out.display()))?;
    if out != args.out {
        eprintln!("--out {} appeared while training: the model goes to {} instead", args.out.display(), out.display());
    }
    model.save(&out)?;
    println!(
        "trained on {} patches in {seconds:.0} s: best validation accuracy {best:.4}; model written to {}",
        train_y.len(),
        out.display()
    );
    Ok(())
}

fn eval(args: &EvalArgs) -> Result<()> {
    let model = PatchNet::load(&args.model)?;
    let data = PatchSet::load_all(&args.data)?;
    if model.info.classes != data.manifest.classes {
        bail!(
            "{}: the model's classes {:?} are not the dataset's {:?}",
            args.model.display(),
            model.info.classes,
            data.manifest.classes
        );
    }
    let (x, y) = data.select(|s| args.all || is_validation(s.seed));
    if y.is_empty() {
        let data = args.data.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(" ");
        if args.all {
            bail!("--data {data}: no patches to evaluate on");
        }
        bail!(
            "--data {data}: no held-out patches (scenes whose seed is 4 modulo 5) to evaluate on; --all evaluates \
             on every scene"
        );
    }
    let k = model.info.classes.len();
    let p = model.probabilities(&x, y.len())?;
    let predicted: Vec<usize> = p.chunks_exact(k).map(lfd_appearance::cnn::argmax).collect();
    report(&model.info.classes, &y, &predicted, args.json, serde_json::json!({}));
    Ok(())
}

/// `dir/name.N.ext` beside `dir/name.ext`.
fn numbered(path: &Path, n: u32) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!("{stem}.{n}{ext}"))
}

fn baseline(args: &BaselineArgs) -> Result<()> {
    if !(args.c > 0.0 && args.c.is_finite()) {
        return Err(UsageError(format!("--c {}: a positive number expected", args.c)).into());
    }
    let data = PatchSet::load_all(&args.data)?;
    let ((train_x, train_y), (valid_x, valid_y)) = split(&data)?;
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

/// The training and the held-out patches of `data`.
///
/// # Errors
/// A dataset with no scenes on one side of the split.
fn split(data: &PatchSet) -> Result<(Patches, Patches)> {
    let train = data.select(|s| !is_validation(s.seed));
    let valid = data.select(|s| is_validation(s.seed));
    if train.1.is_empty() || valid.1.is_empty() {
        bail!(
            "--data: training needs scenes on both sides of the split (every fifth seed is held out); use 5 or more scenes"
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_model_name_is_numbered_before_its_extension() {
        assert_eq!(numbered(Path::new("m/rope.safetensors"), 2), Path::new("m/rope.2.safetensors"));
        assert_eq!(numbered(Path::new("rope"), 1), Path::new("rope.1"));
    }
}
