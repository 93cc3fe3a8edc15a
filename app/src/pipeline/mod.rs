//! The loop lfd exists for, joining the library crates: see a scene and label it,
//! record demonstrations (scripted or teleoperated), select the demo that fits a new
//! scene, warp its trajectory and execute it, and show it all in Rerun.

pub mod chain;
pub mod config;
pub mod execute;
#[cfg(test)]
mod fixtures;
pub mod observe;
pub mod perceive;
pub mod pose;
pub mod recorder;
pub mod select;
pub mod synthesize;
pub mod transfer;
pub mod viz;
