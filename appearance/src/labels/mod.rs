//! Patch labels from simulation ground truth instead of by hand, for the classes of the
//! paper's section IV.

pub mod rope;
pub mod towel;

pub use rope::{RopeClass, rope_class};
pub use towel::{TowelClass, TowelMesh, TowelPlace, towel_class};
