//! Tying the whole overhand knot: a straight rope is laid out, and the three steps are
//! transferred one after the other, each onto what the camera sees after the last, with
//! the demos of that step. A trial ends at the first step whose outcome is wrong or
//! whose transfer is refused.

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::Simulator;
use serde::Serialize;

use super::config::TransferConfig;
use super::execute::is_refusal;
use super::transfer::{Report, TestScene, lay_out, see, transfer_seen};
use super::viz::Viz;
use crate::cli_error::chain_message;

/// One attempt at the knot.
#[derive(Debug, Clone, Serialize)]
pub struct Trial {
    /// Seed of the straight rope.
    pub seed: u64,
    /// The transfers performed, in order.
    pub steps: Vec<Report>,
    /// Why the next step was not performed, when a transfer was refused.
    pub refused: Option<String>,
    /// Whether the rope ended as an overhand knot.
    pub knotted: bool,
}

/// Lays out the straight rope of `seed` and transfers steps 1, 2 and 3 in turn.
///
/// # Errors
/// Library, simulator, model and registration errors. A refused transfer is not an
/// error but ends the trial ([`Trial::refused`]).
pub fn tie(
    sim: &mut impl Simulator,
    seed: u64,
    library: &Library,
    model: &PatchNet,
    config: &TransferConfig,
    no_prior: bool,
    viz: &Viz,
) -> Result<Trial> {
    lay_out(sim, &TestScene::Generate { step: RopeStep::NoCrossing, seed })
        .with_context(|| format!("rope {seed}: laying it out"))?;
    let mut trial = Trial { seed, steps: Vec::new(), refused: None, knotted: false };
    for step in RopeStep::ALL {
        let seen = see(sim, step, model).with_context(|| format!("rope {seed}, step {}", step.number()))?;
        match transfer_seen(sim, &seen, library, config, no_prior, viz) {
            Ok(report) => {
                let right = report.outcome.success;
                trial.steps.push(report);
                if !right {
                    return Ok(trial);
                }
            }
            Err(e) if is_refusal(&e) => {
                trial.refused = Some(format!("step {}: {}", step.number(), chain_message(&e)));
                return Ok(trial);
            }
            Err(e) => return Err(e.context(format!("rope {seed}, step {}", step.number()))),
        }
    }
    trial.knotted = true;
    Ok(trial)
}
