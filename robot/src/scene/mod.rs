//! Scenes with ground truth: ropes and towels on the table, and the knot check.

pub mod correspondence;
pub mod generate;
pub mod knot;
pub mod rope;
pub mod towel;

pub use generate::{LabelledCloud, Scene, Surface, Task, Truth, generate};
