//! `lfd fit`: a TPS fitted to known correspondences (paper eq. 1-3).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use lfd_registration::{Regularization, TpsBasis};

use crate::cloud_io::read_ply;
use crate::rpm_args::{RotPenalty, positive, rot_penalty};
use crate::warpfile::WarpFile;

/// Arguments of `lfd fit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Source cloud (PLY); point i corresponds to point i of TARGET.
    pub source: PathBuf,
    /// Target cloud (PLY), as many points as SOURCE.
    pub target: PathBuf,
    /// Bending coefficient lambda (> 0; small values interpolate). Unlike `register`, the
    /// fit works in the clouds' own units, so lambda and the penalty scale with them.
    #[arg(long, value_parser = positive)]
    pub bend: f64,
    /// Penalty on the linear part's deviation from the identity, per input axis: one
    /// value or three comma-separated. 0 leaves the linear part free, which coplanar
    /// points cannot determine.
    #[arg(long, default_value = "1e-4,1e-4,1e-1", value_parser = rot_penalty)]
    pub rot: RotPenalty,
    /// Where to write the warp (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd fit`.
pub fn run(args: &Args) -> Result<()> {
    let start = std::time::Instant::now();
    let source = read_ply(&args.source, "source")?;
    let target = read_ply(&args.target, "target")?;
    if source.points.len() != target.points.len() {
        bail!(
            "source {} has {} points and target {} has {}: a fit to known correspondences needs one target point per source point",
            args.source.display(),
            source.points.len(),
            args.target.display(),
            target.points.len()
        );
    }
    let basis = TpsBasis::new(&source.points, "source").with_context(|| format!("source {}", args.source.display()))?;
    let reg = Regularization { bend: args.bend, rot: args.rot.0 };
    let f = basis
        .fit(&target.points, None, &reg)
        .with_context(|| format!("fitting {} to {}", args.source.display(), args.target.display()))?;
    let warped = f.eval_many(&source.points);
    let sq: f64 =
        warped.iter().zip(&target.points).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>()).sum();
    let residual = (sq / warped.len() as f64).sqrt();
    let file = WarpFile::new(&f, residual, 0, None);
    file.write(&args.out)?;
    let seconds = start.elapsed().as_secs_f64();
    if args.json {
        let summary = serde_json::json!({
            "points": source.points.len(),
            "affine_rank": basis.affine_rank(),
            "bending_cost": file.bending_cost,
            "residual": residual,
            "out": args.out.display().to_string(),
            "seconds": seconds,
        });
        println!("{summary}");
    } else {
        println!(
            "fitted {} points: bending cost {:.6}, RMS residual {:.3e} (clouds' units) -> {}",
            source.points.len(),
            file.bending_cost,
            residual,
            args.out.display()
        );
    }
    Ok(())
}
