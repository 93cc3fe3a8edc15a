//! `lfd warp`: a saved warp applied to a cloud or to gripper poses.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use lfd_registration::warp::warp_trajectory;
use nalgebra::Matrix4;

use crate::cli_error::UsageError;
use crate::cloud_io::read_ply;
use crate::ply::{self, PointCloud};
use crate::warpfile::WarpFile;

/// Arguments of `lfd warp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The warp (JSON from `lfd fit` or `lfd register`).
    pub warp: PathBuf,
    /// Input: a PLY cloud, or with --poses a JSON list of 4x4 row-major pose matrices.
    pub input: PathBuf,
    /// Output file (same kind as the input).
    pub output: PathBuf,
    /// Warp poses (`world_from_tool`) instead of a cloud: positions through f, rotations
    /// through its Jacobian, projected back to rotations.
    #[arg(long)]
    pub poses: bool,
    /// Use the inverse map stored with a bidirectional registration.
    #[arg(long)]
    pub backward: bool,
}

/// Runs `lfd warp`.
pub fn run(args: &Args) -> Result<()> {
    let file = WarpFile::read(&args.warp)?;
    let map = if args.backward {
        match &file.backward {
            Some(b) => b.tps()?,
            None => {
                return Err(UsageError(format!(
                    "--backward: warp {} holds no inverse map (register without --one-way)",
                    args.warp.display()
                ))
                .into());
            }
        }
    } else {
        file.tps()?
    };
    if args.poses {
        let text =
            std::fs::read_to_string(&args.input).with_context(|| format!("reading poses {}", args.input.display()))?;
        let poses = parse_poses(&text).with_context(|| format!("poses {}", args.input.display()))?;
        let warped = warp_trajectory(&map, &poses).with_context(|| format!("poses {}", args.input.display()))?;
        crate::output::write_atomic(&args.output, &crate::output::poses_json(&warped)?)
            .with_context(|| format!("writing poses {}", args.output.display()))?;
        println!("warped {} poses -> {}", warped.len(), args.output.display());
    } else {
        let cloud = read_ply(&args.input, "cloud")?;
        // Per-point extras (pixels, ground truth) do not follow the warp: they are dropped.
        let warped = PointCloud { points: map.eval_many(&cloud.points), extra: Vec::new(), ..cloud };
        ply::write(&args.output, &warped).with_context(|| format!("writing {}", args.output.display()))?;
        println!("warped {} points -> {}", warped.points.len(), args.output.display());
    }
    Ok(())
}

/// A JSON list of 4x4 row-major matrices.
fn parse_poses(text: &str) -> Result<Vec<Matrix4<f64>>> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let Some(list) = value.as_array() else {
        bail!("expected a JSON list of 4x4 row-major matrices");
    };
    list.iter()
        .enumerate()
        .map(|(k, m)| {
            let rows: [[f64; 4]; 4] = serde_json::from_value(m.clone())
                .with_context(|| format!("pose {k}: expected a 4x4 matrix as 4 rows of 4 numbers"))?;
            Ok(Matrix4::from_fn(|i, j| rows[i][j]))
        })
        .collect()
}
