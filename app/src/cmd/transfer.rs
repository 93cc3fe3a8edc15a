//! `lfd transfer`: choose the demo that fits a test scene, warp its trajectory into the
//! scene and execute it on the PR2 in PyBullet, streaming to Rerun.

use std::path::PathBuf;

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::pr2::Pr2;
use lfd_robot::sim::WorldConfig;
use lfd_robot::sim::pybullet::PyBullet;

use super::demos::library_root;
use super::synthesize::ROPE_MODEL;
use crate::pipeline::config::TransferConfig;
use crate::pipeline::transfer::{Report, Selecting, test_scene, transfer};
use crate::pipeline::viz::{Sink, Viz};

/// Arguments of `lfd transfer`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scene directory written by `lfd scene generate` (the rope is laid along its
    /// centre line).
    #[arg(long, conflicts_with = "generate", required_unless_present = "generate")]
    pub scene: Option<PathBuf>,
    /// A scene to generate: rope:STEP:SEED.
    #[arg(long)]
    pub generate: Option<String>,
    /// The demo library. Default: $LFD_LIBRARY, else $XDG_DATA_HOME/lfd/demos.
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Register and rank without the appearance prior.
    #[arg(long)]
    pub no_prior: bool,
    /// Keep the scene's step from selection: the demos of every step are candidates,
    /// and the rope is still judged against the scene's step's goal.
    #[arg(long)]
    pub any_step: bool,
    /// Selection, warp and execution settings (TOML; see docs/transfer.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The patch CNN that labels the scene.
    #[arg(long, default_value = ROPE_MODEL)]
    pub model: PathBuf,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// How the demo is selected.
    #[must_use]
    pub fn selecting(&self) -> Selecting {
        Selecting { no_prior: self.no_prior, any_step: self.any_step }
    }
}

/// Where the Rerun stream goes.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewerArgs {
    /// Start a Rerun viewer and stream to it.
    #[arg(long, conflicts_with_all = ["connect", "save"])]
    pub spawn: bool,
    /// Stream to a running viewer at HOST:PORT (its gRPC port, 9876 by default).
    #[arg(long, conflicts_with = "save")]
    pub connect: Option<String>,
    /// Save the stream to an .rrd file.
    #[arg(long)]
    pub save: Option<PathBuf>,
}

impl ViewerArgs {
    /// The sink named.
    #[must_use]
    pub fn sink(&self) -> Sink {
        match (self.spawn, &self.connect, &self.save) {
            (true, _, _) => Sink::Spawn,
            (_, Some(addr), _) => Sink::Connect(addr.clone()),
            (_, _, Some(path)) => Sink::Save(path.clone()),
            _ => Sink::Off,
        }
    }
}

/// Runs `lfd transfer`.
///
/// # Errors
/// Bad scenes, libraries, models and settings, and a transfer that cannot be executed.
pub fn run(args: &Args) -> Result<()> {
    let scene = test_scene(args.scene.as_deref(), args.generate.as_deref())?;
    let config = TransferConfig::load(args.config.as_deref())?;
    let library = Library::new(library_root(args.library.as_deref())?);
    let model = PatchNet::load(&args.model)?;
    let mut viz = Viz::open(&args.viewer.sink())?;
    let mut sim = PyBullet::new(Pr2::builtin()?, WorldConfig::default()).context("starting the simulator")?;
    let report = transfer(&mut sim, &scene, &library, &model, &config, args.selecting(), &viz)?;
    viz.finish()?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    Ok(())
}

/// The ranking (top 5), the choice and the outcome, for people.
pub fn print_report(report: &Report) {
    println!("ranking ({} candidates, {:.2} s):", report.ranking.len(), report.selection_seconds);
    for (i, r) in report.ranking.iter().take(5).enumerate() {
        let appearance = r.appearance.map_or_else(|| "-".into(), |a| format!("{a:.4}"));
        println!(
            "  {}. {:<28} score {:.4}  bending {:.4}  appearance {appearance}{}",
            i + 1,
            r.id,
            r.score,
            r.bending,
            if r.exact { "" } else { "  (screening)" }
        );
    }
    for r in &report.refused {
        println!("{r}");
    }
    if report.empty_grasps > 0 {
        println!("{} of the gripper closes found no rope between the pads", report.empty_grasps);
    }
    let o = &report.outcome;
    println!(
        "transferred {} (step {}, x{:.2} of its speed), {:.1} s simulated: rope `{}`, goal of step {} `{}`, \
         knot determinant {}: {}",
        report.chosen,
        report.chosen_step,
        1.0 / report.slowdown,
        report.execution_sim_seconds,
        o.pattern,
        report.step,
        o.goal,
        o.knot_determinant,
        if o.success { "SUCCESS" } else { "FAILURE" }
    );
}
