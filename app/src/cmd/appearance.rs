//! `lfd appearance`: patch datasets labelled from simulation ground truth.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use lfd_appearance::labels::rope_class;
use lfd_appearance::{Crop, Image, PixelPoints, Preprocess, RopeClass, patches};
use lfd_robot::pr2::Pr2;
use lfd_robot::scene::{Scene, Surface, Task, Truth, generate};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{Table, WorldConfig};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde_json::json;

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
    /// with its class from ground truth: DIR/patches.bin (u8 RGB, 12,288 bytes a patch) and
    /// DIR/dataset.json (classes, and per patch its scene seed, step, class, pixel).
    Dataset(DatasetArgs),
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
    }
}

/// The part of the table where scenes are: above its top, below the arms at rest.
fn workspace(table: &Table) -> Crop {
    Crop {
        min: [table.x_m[0], table.y_m[0], table.top_z_m - 0.01],
        max: [table.x_m[1], table.y_m[1], table.top_z_m + 0.12],
    }
}

/// One labelled patch.
struct Sample {
    seed: u64,
    step: u32,
    class: RopeClass,
    pixel: [u32; 2],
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
    let counts: Vec<usize> = RopeClass::ALL.iter().map(|c| samples.iter().filter(|s| s.class == *c).count()).collect();
    let manifest = json!({
        "format": "lfd-patches",
        "version": 1,
        "task": "rope",
        "patch": lfd_appearance::PATCH,
        "classes": RopeClass::ALL.map(RopeClass::name),
        "class_counts": counts,
        "scenes": { "first_seed": args.seed, "count": args.scenes },
        "samples": samples.iter().map(|s| json!({ "seed": s.seed, "step": s.step, "class": s.class as usize, "pixel": s.pixel })).collect::<Vec<_>>(),
    });
    let parent = args.out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let partial = parent.join(format!(
        ".{}.partial-{}",
        args.out.file_name().map(|n| n.to_string_lossy()).unwrap_or_default(),
        std::process::id()
    ));
    std::fs::create_dir_all(&partial).with_context(|| format!("creating {}", partial.display()))?;
    let written = (|| -> Result<()> {
        crate::output::write_all_atomic(&[
            (&partial.join("patches.bin"), bytes),
            (&partial.join("dataset.json"), serde_json::to_vec_pretty(&manifest)?),
        ])?;
        if args.out.exists() {
            bail!("{} appeared while the dataset was being written", args.out.display());
        }
        std::fs::rename(&partial, &args.out).with_context(|| format!("moving the dataset to {}", args.out.display()))
    })();
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&partial);
    }
    written?;
    let summary: Vec<String> = RopeClass::ALL.iter().zip(&counts).map(|(c, n)| format!("{n} {}", c.name())).collect();
    println!(
        "{} patches from {} scenes ({}) written to {}",
        samples.len(),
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
    let kept = Preprocess { crop: Some(workspace(table)), ..Preprocess::default() }.run(cloud, k.width, k.height)?;
    let everything = Preprocess { crop: Some(workspace(table)), background: Vec::new(), ..Preprocess::default() }
        .run(cloud, k.width, k.height)?;
    let crossings: Vec<[f64; 2]> =
        truth.configuration.crossings.iter().map(|x| [x.position[0], x.position[1]]).collect();
    let length = truth.arc_length_m.last().copied().unwrap_or(0.0);
    let class_of = |representative: usize, position: [f64; 3]| {
        let on_rope = c.surface[representative] == Surface::Rope;
        rope_class(on_rope.then_some(c.rope_s_m[representative]), length, position, &crossings)
    };
    let mut chosen: Vec<([u32; 2], RopeClass)> = kept
        .representative
        .iter()
        .zip(&kept.points)
        .zip(&kept.pixels)
        .map(|((&r, &p), &px)| (px, class_of(r, p)))
        .collect();
    let rope = chosen.iter().filter(|(_, cl)| *cl != RopeClass::Background).count();
    let mut removed: Vec<([u32; 2], RopeClass)> = everything
        .representative
        .iter()
        .zip(&everything.points)
        .zip(&everything.pixels)
        .map(|((&r, &p), &px)| (px, class_of(r, p)))
        .filter(|(px, cl)| *cl == RopeClass::Background && !kept.pixels.contains(px))
        .collect();
    removed.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    removed.truncate((rope as f64 * background_ratio).round() as usize);
    chosen.extend(removed);
    let image = Image::new(k.width, k.height, &scene.frame.rgb)?;
    let pixels: Vec<[u32; 2]> = chosen.iter().map(|(px, _)| *px).collect();
    let bytes = patches(&image, &pixels)?;
    let samples = chosen.into_iter().map(|(pixel, class)| Sample { seed, step: scene.step, class, pixel }).collect();
    Ok((samples, bytes))
}
