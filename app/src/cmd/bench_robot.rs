//! `lfd bench robot`: inverse kinematics, simulation speed and camera rate.

use std::time::Instant;

use anyhow::{Context, Result};
use lfd_robot::kinematics::random_configuration;
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::sim::pybullet::PyBullet;
use lfd_robot::sim::{RopeSpec, Simulator, WorldConfig};
use lfd_robot::{IkParams, solve_ik};
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Arguments of `lfd bench robot`.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// IK round trips (random configuration -> FK -> IK from another random state).
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub ik_samples: u32,
    /// Simulated seconds of the PR2 with a 40-link rope.
    #[arg(long, default_value_t = 10.0)]
    pub sim_secs: f64,
    /// Camera frames (render + cloud) to time.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub frames: u32,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `lfd bench robot`.
///
/// # Errors
/// When the simulator cannot start.
pub fn run(args: &RobotArgs) -> Result<()> {
    if !(args.sim_secs > 0.0 && args.sim_secs <= 3600.0) {
        return Err(
            crate::cli_error::UsageError(format!("--sim-secs {}: 0 to 3600 seconds expected", args.sim_secs)).into()
        );
    }
    let pr2 = Pr2::builtin()?;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let params = IkParams::default();
    let mut times = Vec::with_capacity(args.ik_samples as usize);
    let mut converged = 0;
    for sample in 0..args.ik_samples {
        let chain = pr2.arm(if sample % 2 == 0 { Arm::Left } else { Arm::Right });
        let target = chain.forward(&random_configuration(chain, &mut rng));
        let seed = random_configuration(chain, &mut rng);
        let t = Instant::now();
        let solved = solve_ik(chain, &target, &seed, &params);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        converged += usize::from(solved.is_ok());
    }
    times.sort_by(f64::total_cmp);
    let ik_median_ms = times[times.len() / 2];
    let ik_p95_ms = times[times.len() * 95 / 100];
    let ik_rate = converged as f64 / f64::from(args.ik_samples);

    let config = WorldConfig::default();
    let top = config.table.top_z_m;
    let mut sim = PyBullet::new(pr2, config).context("starting the simulator")?;
    let rope = RopeSpec::default();
    let line: Vec<Point3<f64>> =
        (0..=rope.links).map(|i| Point3::new(0.6, -0.5 + i as f64 * rope.link_length_m, top + 0.008)).collect();
    sim.add_rope(&rope, &line)?;
    let steps = (args.sim_secs / sim.time_step_secs()).ceil() as usize;
    let t = Instant::now();
    sim.step(steps)?;
    let wall = t.elapsed().as_secs_f64();
    let real_time_factor = steps as f64 * sim.time_step_secs() / wall;
    let step_ms = wall * 1e3 / steps as f64;

    let t = Instant::now();
    let mut points = 0;
    for _ in 0..args.frames {
        points = sim.capture()?.cloud().points.len();
    }
    let camera_hz = f64::from(args.frames) / t.elapsed().as_secs_f64();

    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "ik_samples": args.ik_samples, "ik_converged": ik_rate, "ik_median_ms": ik_median_ms, "ik_p95_ms": ik_p95_ms,
                "sim_step_ms": step_ms, "sim_real_time_factor": real_time_factor, "rope_links": rope.links,
                "camera_hz": camera_hz, "camera_points": points,
            })
        );
    } else {
        println!(
            "IK round trip: {:.1} % of {} converged, median {ik_median_ms:.3} ms, 95th percentile {ik_p95_ms:.3} ms",
            100.0 * ik_rate,
            args.ik_samples
        );
        println!("PR2 + {}-link rope: {step_ms:.3} ms per 1/240 s step, {real_time_factor:.1}x real time", rope.links);
        println!("head camera 320x240 (render + cloud of {points} points): {camera_hz:.1} Hz");
    }
    Ok(())
}
