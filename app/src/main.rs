//! `lfd`: learning from demonstration on deformable objects.
//!
//! This binary is glue: the algorithms live in the library crates. Only `main` maps
//! outcomes to exit codes: 0 success, 1 bad data, 2 bad usage.

// Doc comments of the argument structs are the command-line help, where backticks
// around PLY property names would be printed literally.
#![allow(clippy::doc_markdown)]

mod cli_error;
mod cloud_io;
mod cmd;
mod heap;
mod output;
mod patch_labels;
mod pipeline;
mod ply;
mod rpm_args;
mod tui;
mod warpfile;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::cli_error::UsageError;

/// Learning from demonstration on deformable objects: non-rigid registration with
/// appearance priors, demo ranking and trajectory warping.
#[derive(Debug, Parser)]
#[command(name = "lfd", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fit a thin-plate spline to known correspondences (point i of SOURCE -> point i of TARGET).
    #[command(allow_negative_numbers = true)]
    Fit(cmd::fit::Args),
    /// Register SOURCE to TARGET with TPS-RPM (with the appearance prior when both carry labels).
    #[command(allow_negative_numbers = true)]
    Register(cmd::register::Args),
    /// Apply a saved warp to a point cloud or to a list of poses.
    Warp(cmd::warp::Args),
    /// Rank SOURCE clouds by how well they register to TARGET.
    #[command(allow_negative_numbers = true)]
    Rank(cmd::rank::Args),
    /// Label a camera cloud with the patch CNN's class probabilities.
    Label(cmd::label::Args),
    /// Appearance: patch datasets from simulation, training and evaluating the patch CNN.
    Appearance(cmd::appearance::Args),
    /// The demo library: list, show, check, remove, export and recover demonstrations.
    Demos(cmd::demos::Args),
    /// Generate and check simulated rope and towel scenes with ground truth.
    Scene(cmd::scene::Args),
    /// Measure performance.
    Bench(cmd::bench::Args),
    /// The main job: a cached library of scripted demos, a new scene, selection,
    /// transfer and replay on the PR2, saved for Rerun.
    Demo(cmd::demo::Args),
    /// Choose the demo that fits a scene, warp its trajectory and execute it on the PR2.
    Transfer(cmd::transfer::Args),
    /// The terminal recorder: drive the PR2 from the keyboard, record demos, browse and
    /// play them back, run transfers.
    Record(cmd::record::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version print to stdout and succeed; real usage errors exit 2.
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Fit(args) => cmd::fit::run(&args),
        Command::Register(args) => cmd::register::run(&args),
        Command::Warp(args) => cmd::warp::run(&args),
        Command::Rank(args) => cmd::rank::run(&args),
        Command::Appearance(args) => cmd::appearance::run(&args),
        Command::Label(args) => cmd::label::run(&args),
        Command::Demos(args) => cmd::demos::run(&args),
        Command::Scene(args) => cmd::scene::run(&args),
        Command::Bench(args) => cmd::bench::run(&args),
        Command::Demo(args) => cmd::demo::run(&args),
        Command::Transfer(args) => cmd::transfer::run(&args),
        Command::Record(args) => cmd::record::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(if e.downcast_ref::<UsageError>().is_some() { 2 } else { 1 })
        }
    }
}
