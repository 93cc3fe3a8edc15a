//! Scenes with ground truth: ropes and towels on the table, and the knot check.

pub mod knot;
