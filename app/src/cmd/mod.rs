//! One module per subcommand.

pub mod bench;
pub mod demo;
pub mod fit;
pub mod rank;
pub mod register;
pub mod warp;
