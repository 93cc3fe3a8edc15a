//! `lfd register`: TPS-RPM between two clouds (paper eq. 4-8).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use lfd_registration::register;

use crate::cloud_io::load;
use crate::output::write_all_atomic;
use crate::ply::{self, PointCloud};
use crate::rpm_args::{PriorArg, RpmArgs};
use crate::warpfile::WarpFile;

/// Arguments of `lfd register`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Source cloud (PLY), e.g. a demonstration scene.
    pub source: PathBuf,
    /// Target cloud (PLY), e.g. the test scene.
    pub target: PathBuf,
    /// Write the warp (JSON) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the source cloud mapped through the warp (PLY) here.
    #[arg(long)]
    pub warped: Option<PathBuf>,
    #[command(flatten)]
    pub rpm: RpmArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd register`.
pub fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let use_labels = args.rpm.prior != PriorArg::None;
    let source = load(&args.source, "source", use_labels)?;
    let target = load(&args.target, "target", use_labels)?;
    let prior_used = use_labels && source.cloud.labels().is_some() && target.cloud.labels().is_some();
    if use_labels && source.cloud.labels().is_some() != target.cloud.labels().is_some() {
        eprintln!("note: only one of the clouds carries class probabilities; registering without the appearance prior");
    }
    let params = args.rpm.params();
    let reg = register(&source.cloud, &target.cloud, &params)
        .with_context(|| format!("registering {} to {}", args.source.display(), args.target.display()))?;
    // Both outputs are written together: a failure leaves neither (and no old file)
    // changed.
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    if let Some(path) = &args.out {
        outputs.push((path, WarpFile::from_registration(&reg).to_bytes()?));
    }
    if let Some(path) = &args.warped {
        // Per-point extras (pixels, ground truth) do not follow the warp: they are dropped.
        let warped =
            PointCloud { points: reg.forward.eval_many(&source.file.points), extra: Vec::new(), ..source.file.clone() };
        outputs.push((path, ply::encode(&warped).with_context(|| format!("warped cloud {}", path.display()))?));
    }
    write_all_atomic(&outputs)?;
    let seconds = start.elapsed().as_secs_f64();
    let cost = reg.cost(&params);
    if args.json {
        let summary = serde_json::json!({
            "source": args.source.display().to_string(),
            "target": args.target.display().to_string(),
            "points": {"source": source.cloud.len(), "target": target.cloud.len()},
            "bidirectional": !args.rpm.one_way,
            "prior": prior_used.then_some(match args.rpm.prior { PriorArg::Kl => "kl", _ => "histogram" }),
            "iterations": reg.iterations,
            "bending_forward": reg.bending_forward,
            "bending_backward": reg.bending_backward,
            "appearance": reg.appearance,
            "histogram": reg.histogram,
            "cost": cost,
            "residual_m": reg.residual_m,
            "out": args.out.as_ref().map(|p| p.display().to_string()),
            "warped": args.warped.as_ref().map(|p| p.display().to_string()),
            "seconds": seconds,
        });
        println!("{summary}");
    } else {
        println!(
            "registered {} ({} points) to {} ({} points) in {:.1} ms{}",
            args.source.display(),
            source.cloud.len(),
            args.target.display(),
            target.cloud.len(),
            seconds * 1e3,
            if prior_used { " with the appearance prior" } else { "" }
        );
        println!("  bending cost f: {:.6}", reg.bending_forward);
        if let Some(bg) = reg.bending_backward {
            println!("  bending cost g: {bg:.6}");
        }
        if let Some(a) = reg.appearance {
            println!("  appearance mismatch: {a:.4}");
        }
        if let Some(h) = reg.histogram {
            println!("  label histograms' chi-squared distance: {h:.4}");
        }
        println!("  cost: {cost:.6}   RMS residual: {:.4} (clouds' units)", reg.residual_m);
    }
    Ok(())
}
