//! The registration commands, which both binaries run in process: `lfd` itself (the
//! front, which links no libtorch and so starts in milliseconds) and `lfd-full`.

use anyhow::Result;
use clap::Subcommand;

use crate::cmd;

/// The commands that need only the registration crate.
#[derive(Debug, Subcommand)]
pub enum Command {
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
}

impl Command {
    /// Runs the command.
    pub fn run(self) -> Result<()> {
        crate::heap::keep_freed_memory();
        match self {
            Self::Fit(args) => cmd::fit::run(&args),
            Self::Register(args) => cmd::register::run(&args),
            Self::Warp(args) => cmd::warp::run(&args),
            Self::Rank(args) => cmd::rank::run(&args),
        }
    }
}
