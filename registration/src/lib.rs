//! Non-rigid registration for learning from demonstration: thin-plate splines (TPS,
//! paper eq. 1-3), TPS-RPM with appearance priors (eq. 4-8), demo ranking, and
//! trajectory warping. Pure math: no I/O, no other crate of the project.
//!
//! ```
//! use lfd_registration::synthetic::rope_pair;
//! use lfd_registration::{Cloud, RpmParams, register};
//! use rand::SeedableRng;
//!
//! // A rope on a table and a bent, moved copy of it, resampled.
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let (demo, scene, truth) = rope_pair(&mut rng, 60);
//! let reg = register(
//!     &Cloud::new(&demo, None, "demo")?,
//!     &Cloud::new(&scene, None, "scene")?,
//!     &RpmParams::default(),
//! )?;
//! // f maps the demonstration into the scene: a gripper position on the demo rope
//! // lands on the corresponding place of the scene's rope.
//! let (p, q) = (reg.forward.eval(&demo[20]), truth.apply(&demo[20]));
//! let error_m = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
//! assert!(error_m < 0.02);
//! # Ok::<(), lfd_registration::RegistrationError>(())
//! ```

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
pub use rank::{Candidate, RankEntry, RankParams, Ranking, exact_count, rank, rank_clouds, rank_clouds_observed};
pub mod warp;
