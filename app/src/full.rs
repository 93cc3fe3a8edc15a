//! `lfd-full`: every command of `lfd`, started by `lfd` for all but the registration
//! commands (which `lfd` runs itself, without loading libtorch).
//!
//! This binary is glue: the algorithms live in the library crates. Only `main` maps
//! outcomes to exit codes: 0 success, 1 bad data, 2 bad usage.

// Doc comments of the argument structs are the command-line help, where backticks
// around PLY property names would be printed literally.
#![allow(clippy::doc_markdown)]

mod cli_error;
mod closed_stdout;
mod cloud_io;
mod cmd;
mod heap;
mod output;
mod output_dir;
mod patch_labels;
mod pipeline;
mod ply;
mod pool;
mod precision_recall;
mod rates;
mod registration_cli;
mod rpm_args;
mod seeds;
mod tui;
mod warpfile;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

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
    #[command(flatten)]
    Registration(registration_cli::Command),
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
    closed_stdout::end_quietly();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return cli_error::parse_failure(&e),
    };
    let result = match cli.command {
        Command::Registration(command) => command.run(),
        Command::Appearance(args) => cmd::appearance::run(&args),
        Command::Label(args) => cmd::label::run(&args),
        Command::Demos(args) => cmd::demos::run(&args),
        Command::Scene(args) => cmd::scene::run(&args),
        Command::Bench(args) => cmd::bench::run(&args),
        Command::Demo(args) => cmd::demo::run(&args),
        Command::Transfer(args) => cmd::transfer::run(&args),
        Command::Record(args) => cmd::record::run(&args),
    };
    cli_error::exit_code(result)
}
