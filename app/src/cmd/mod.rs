//! One module per subcommand.

pub mod appearance;
pub mod bench;
pub mod bench_appearance;
pub mod bench_demos;
pub mod bench_priors;
pub mod bench_record;
pub mod bench_robot;
pub mod bench_transfer;
pub mod demo;
pub mod demos;
pub mod fit;
pub mod label;
pub mod rank;
pub mod record;
pub mod register;
pub mod scene;
pub mod synthesize;
pub mod transfer;
pub mod warp;
