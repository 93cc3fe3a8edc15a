//! Non-rigid registration for learning from demonstration: thin-plate splines (TPS),
//! TPS-RPM with appearance priors, and trajectory warping.
#![allow(non_snake_case)]

pub mod error;
pub mod fit;
pub mod kernel;
mod linalg;
pub mod tps;

pub use error::RegistrationError;
pub use fit::{Regularization, TpsBasis};
pub use kernel::Point;
pub use tps::Tps;
pub mod correspondence;
pub mod normalize;
pub mod prior;
pub mod real;
pub mod rpm;
pub mod screening;

pub use prior::{ClassProbabilities, Similarity};
pub use rpm::{Cloud, Registration, RpmParams, register};
pub mod rank;
pub mod synthetic;
pub use rank::{Candidate, RankEntry, RankParams, Ranking, rank};
pub mod warp;
