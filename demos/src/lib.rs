//! The demo library: demonstrations stored one per MCAP file, with standard foxglove
//! schemas so that any MCAP tool opens them, written by a streaming writer that a crash
//! cannot corrupt, and kept in a directory tree with an index.

pub mod error;
pub mod format;
pub mod library;
pub mod model;
pub mod read;
pub mod write;

pub use error::DemoError;
pub use library::{Entry, Library};
pub use model::{ArmSample, ArmTrajectory, Camera, Cloud, Demo, DemoInfo, Mark, Pose, Scene, Segment, Source};
pub use read::{read_demo, recover};
pub use write::{ArmSpec, DemoWriter};
