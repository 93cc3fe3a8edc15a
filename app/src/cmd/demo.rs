//! `lfd demo`: the registration pipeline on a built-in scene, end to end: a library of
//! demonstrated rope configurations with gripper trajectories, a new test scene, demo
//! selection with the appearance prior, registration, and the warped trajectory,
//! checked against the scene's ground truth.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use lfd_registration::synthetic::{SmoothWarp, rope};
use lfd_registration::warp::warp_trajectory;
use lfd_registration::{Candidate, ClassProbabilities, Cloud, Point, RankParams};
use nalgebra::{Matrix3, Matrix4, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::output::{poses_json, write_all_atomic};
use crate::ply::{self, PointCloud};
use crate::svg::{Layer, top_view};
use crate::warpfile::WarpFile;

/// Arguments of `lfd demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where to write the scene, the chosen demo, the warp and the trajectories.
    #[arg(long, default_value = "lfd-demo")]
    pub out: PathBuf,
    /// Seed of the built-in scenes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Rope configurations in the library, demonstrations of each, points per rope.
const CONFIGURATIONS: usize = 4;
const DEMOS_PER_CONFIGURATION: usize = 3;
const POINTS: usize = 100;
/// Where along the rope (fraction of its points) the demonstrations grasp.
const GRASP_AT: f64 = 0.3;
/// Rope classes of the patch CNN: endpoint, crossing, regular, background.
const CLASSES: usize = 4;

struct Demo {
    points: Vec<Point>,
    labels: Vec<f64>,
    trajectory: Vec<Matrix4<f64>>,
}

/// Runs `lfd demo`.
pub fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let bases: Vec<Vec<Point>> = (0..CONFIGURATIONS).map(|_| rope(&mut rng, POINTS, 1.0, 0.0)).collect();
    let mut demos = Vec::with_capacity(CONFIGURATIONS * DEMOS_PER_CONFIGURATION);
    for base in &bases {
        for _ in 0..DEMOS_PER_CONFIGURATION {
            demos.push(demo(&mut rng, base));
        }
    }
    // The test scene: a new instance of the second configuration.
    let truth_config = 1;
    let scene = demo(&mut rng, &bases[truth_config]);

    let params = RankParams::default();
    let candidate = |d: &Demo| -> Result<Candidate> {
        let labels = ClassProbabilities::new(CLASSES, d.labels.clone(), "demo")?;
        Ok(Candidate::new(Cloud::new(&d.points, Some(labels), "demo")?, &params)?)
    };
    let library = demos.iter().map(candidate).collect::<Result<Vec<_>>>()?;
    let target = candidate(&scene)?;
    let ranking = lfd_registration::rank(&target, &library, &params)?;
    let best = ranking.entries[0].source;
    let reg = &ranking.best;
    let warped = warp_trajectory(&reg.forward, &demos[best].trajectory)?;

    // Ground truth: the demos and the scene are instances of one rope with point k
    // corresponding to point k, so the demo's grasp belongs at the scene's point k.
    let k = grasp_index();
    let p = warped[GRASP_POSE].fixed_view::<3, 1>(0, 3).into_owned();
    let want = Vector3::from(scene.points[k]) + Vector3::new(0.0, 0.0, GRASP_HEIGHT_M);
    let grasp_error_m = (p - want).norm();

    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let cloud = |points: &[Point], labels: &[f64]| {
        ply::encode(&PointCloud {
            points: points.to_vec(),
            colors: None,
            probabilities: Some((CLASSES, labels.to_vec())),
            extra: Vec::new(),
        })
    };
    let paths: Vec<PathBuf> = [
        "test_scene.ply",
        "best_demo.ply",
        "warped_demo.ply",
        "warp.json",
        "demo_trajectory.json",
        "warped_trajectory.json",
        "top_view.svg",
    ]
    .iter()
    .map(|name| args.out.join(name))
    .collect();
    let warped_points = reg.forward.eval_many(&demos[best].points);
    let contents = vec![
        cloud(&scene.points, &scene.labels)?,
        cloud(&demos[best].points, &demos[best].labels)?,
        cloud(&warped_points, &demos[best].labels)?,
        WarpFile::from_registration(reg).to_bytes()?,
        poses_json(&demos[best].trajectory)?,
        poses_json(&warped)?,
        picture(&scene, &demos[best], &warped_points, &warped).into_bytes(),
    ];
    let files: Vec<(&Path, Vec<u8>)> = paths.iter().map(PathBuf::as_path).zip(contents).collect();
    write_all_atomic(&files)?;

    println!("lfd demo: {} demonstrations of {CONFIGURATIONS} rope configurations, one new test scene", demos.len());
    println!("rank  demo  configuration  cost      pass");
    for (r, e) in ranking.entries.iter().take(5).enumerate() {
        println!(
            "{:>4}  {:>4}  {:>13}  {:<8.4}  {}",
            r + 1,
            e.source,
            e.source / DEMOS_PER_CONFIGURATION,
            e.cost,
            if e.exact { "exact" } else { "screened" }
        );
    }
    let chose_right = best / DEMOS_PER_CONFIGURATION == truth_config;
    println!(
        "selected demo {best} (configuration {}; the scene is an instance of configuration {truth_config}: {})",
        best / DEMOS_PER_CONFIGURATION,
        if chose_right { "right" } else { "wrong" }
    );
    println!(
        "registration: bending f {:.4}, g {:.4}, appearance mismatch {:.4}",
        reg.bending_forward,
        reg.bending_backward.unwrap_or(0.0),
        reg.appearance.unwrap_or(0.0)
    );
    println!("warped grasp lands {:.1} mm from where the scene's rope must be grasped", grasp_error_m * 1e3);
    for path in &paths {
        println!("  wrote {}", path.display());
    }
    println!("done in {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}

fn grasp_index() -> usize {
    (GRASP_AT * (POINTS - 1) as f64).round() as usize
}

/// Top view: the scene coloured by label, the chosen demo before (grey) and after
/// (red rings) warping, and both trajectories.
fn picture(scene: &Demo, demo: &Demo, warped_points: &[Point], warped: &[Matrix4<f64>]) -> String {
    let label_color = |labels: &[f64]| -> Vec<&'static str> {
        labels.chunks_exact(CLASSES).map(|p| if p[0] > p[2] { "#00a0a0" } else { "#e0b000" }).collect()
    };
    let positions =
        |poses: &[Matrix4<f64>]| -> Vec<Point> { poses.iter().map(|m| [m[(0, 3)], m[(1, 3)], m[(2, 3)]]).collect() };
    let layers = [
        Layer::Points { points: &demo.points, colors: vec!["#b0b0b0"; demo.points.len()], radius: 3.0, hollow: false },
        Layer::Path { points: positions(&demo.trajectory), color: "#808080" },
        Layer::Points { points: &scene.points, colors: label_color(&scene.labels), radius: 4.0, hollow: false },
        Layer::Points {
            points: warped_points,
            colors: vec!["#d02020"; warped_points.len()],
            radius: 4.0,
            hollow: true,
        },
        Layer::Path { points: positions(warped), color: "#d02020" },
    ];
    let legend = [
        ("#00a0a0", "test scene: endpoint"),
        ("#e0b000", "test scene: regular"),
        ("#b0b0b0", "chosen demo and its gripper path"),
        ("#d02020", "demo warped into the scene, and the warped gripper path"),
    ];
    top_view(&layers, &legend, 640.0)
}

/// Height of the tool frame above the rope's centre line when grasping.
const GRASP_HEIGHT_M: f64 = 0.012;
/// Index of the grasping pose in a demonstrated trajectory.
const GRASP_POSE: usize = 2;

/// A deformed instance of a rope configuration with its labels and a demonstrated
/// grasp-lift-place trajectory.
fn demo(rng: &mut ChaCha8Rng, base: &[Point]) -> Demo {
    let warp = SmoothWarp::random(rng, base, 0.35, 0.1, 0.03, 0.15, false);
    let points: Vec<Point> = base.iter().map(|p| warp.apply(p)).collect();
    let n = points.len();
    let labels = (0..n)
        .flat_map(|i| {
            let s = i as f64 / (n - 1) as f64;
            let class = if (0.05..=0.95).contains(&s) { 2 } else { 0 };
            (0..CLASSES).map(move |c| if c == class { 0.85 } else { 0.05 })
        })
        .collect();
    let k = grasp_index();
    let p = Vector3::from(points[k]);
    let tangent = (Vector3::from(points[k + 1]) - Vector3::from(points[k - 1])).normalize();
    // Gripper pointing down, fingers closing across the rope.
    let z = -Vector3::z();
    let x = tangent.cross(&z).normalize();
    let y = z.cross(&x);
    let rotation = Matrix3::from_columns(&[x, y, z]);
    let above = |h: f64, shift: Vector3<f64>| {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&(p + shift + Vector3::new(0.0, 0.0, h)));
        m
    };
    let place = Vector3::new(0.0, 0.15, 0.0);
    let trajectory = vec![
        above(0.10, Vector3::zeros()),
        above(0.04, Vector3::zeros()),
        above(GRASP_HEIGHT_M, Vector3::zeros()), // GRASP_POSE
        above(0.10, Vector3::zeros()),
        above(0.10, place),
        above(GRASP_HEIGHT_M, place),
        above(0.10, place),
    ];
    Demo { points, labels, trajectory }
}
