//! `lfd`: learning from demonstration on deformable objects.
//!
//! The front binary. It runs the registration commands (`fit`, `register`, `warp`,
//! `rank`) itself and hands every other command line, help included, to `lfd-full`
//! beside it: the full binary links libtorch for the appearance CNN, whose static
//! initialisers take about half a second at every start, longer than a ranking of
//! 300 clouds.

// Doc comments of the argument structs are the command-line help, where backticks
// around PLY property names would be printed literally.
#![allow(clippy::doc_markdown)]

mod cli_error;
mod closed_stdout;
mod cloud_io;
mod heap;
mod output;
mod ply;
mod registration_cli;
mod rpm_args;
mod warpfile;

/// The registration commands' modules (the rest of `cmd` belongs to `lfd-full`).
mod cmd {
    pub mod fit;
    pub mod rank;
    pub mod register;
    pub mod warp;
}

use std::os::unix::process::CommandExt;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The registration commands, parsed as `lfd-full` parses them.
#[derive(Debug, Parser)]
#[command(name = "lfd", version, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: registration_cli::Command,
}

fn main() -> ExitCode {
    closed_stdout::end_quietly();
    let first = std::env::args_os().nth(1);
    if first.as_ref().and_then(|a| a.to_str()).is_some_and(registration_cli::Command::has_subcommand) {
        return match Cli::try_parse() {
            Ok(cli) => cli_error::exit_code(cli.command.run()),
            Err(e) => cli_error::parse_failure(&e),
        };
    }
    let full = match std::env::current_exe() {
        Ok(exe) => exe.with_file_name("lfd-full"),
        Err(e) => {
            eprintln!("error: cannot find lfd's own path to start lfd-full: {e}");
            return ExitCode::from(1);
        }
    };
    // exec only returns on failure.
    let e = std::process::Command::new(&full).arg0("lfd").args(std::env::args_os().skip(1)).exec();
    eprintln!("error: cannot start {}: {e} (it is built with lfd: `make build`)", full.display());
    ExitCode::from(1)
}
