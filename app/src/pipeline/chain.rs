//! Tying the whole overhand knot from a straight rope, each transfer onto what the camera
//! sees after the last. Either the three steps in turn, each with the demos of that step,
//! ending at the first step whose outcome is wrong or whose transfer is refused; or, as
//! rll/lfd evaluated knot tying, up to a number of transfers that each choose among the
//! demos of every step (the step is not given), ending once the rope is an overhand knot.

use anyhow::{Context, Result};
use lfd_appearance::cnn::PatchNet;
use lfd_demos::Library;
use lfd_robot::scene::knot::OVERHAND_DETERMINANT;
use lfd_robot::scene::rope::RopeStep;
use lfd_robot::sim::Simulator;
use serde::Serialize;

use super::config::TransferConfig;
use super::execute::is_refusal;
use super::transfer::{NothingSeen, Report, TestScene, lay_out, see, transfer_seen};
use super::viz::Viz;
use crate::cli_error::chain_message;

/// How the transfers of a trial are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// Steps 1, 2 and 3 in turn, each with its own demos and judged against its goal.
    Steps,
    /// Up to this many transfers among the demos of every step, until the rope's knot
    /// determinant is an overhand knot's.
    Actions(usize),
}

/// One attempt at the knot.
#[derive(Debug, Clone, Serialize)]
pub struct Trial {
    /// Seed of the straight rope.
    pub seed: u64,
    /// The transfers performed, in order.
    pub steps: Vec<Report>,
    /// Why the next transfer was not performed, when one was refused.
    pub refused: Option<String>,
    /// Why the next transfer was not performed, when the camera no longer saw the rope
    /// on the table (a transfer had dragged it off, or out of view).
    pub lost: Option<String>,
    /// Whether the rope ended as an overhand knot: step 3's goal reached ([`Protocol::Steps`]),
    /// or an overhand knot's determinant, whatever other crossings lie beside it
    /// ([`Protocol::Actions`]).
    pub knotted: bool,
}

/// Lays out the straight rope of `seed` and transfers onto it as `protocol` says.
///
/// # Errors
/// Library, simulator, model and registration errors. A refused transfer is not an
/// error but ends the trial ([`Trial::refused`]).
#[allow(clippy::too_many_arguments)]
pub fn tie(
    sim: &mut impl Simulator,
    seed: u64,
    protocol: Protocol,
    library: &Library,
    model: &PatchNet,
    config: &TransferConfig,
    no_prior: bool,
    viz: &Viz,
) -> Result<Trial> {
    lay_out(sim, &TestScene::Generate { step: RopeStep::NoCrossing, seed })
        .with_context(|| format!("rope {seed}: laying it out"))?;
    let mut trial = Trial { seed, steps: Vec::new(), refused: None, lost: None, knotted: false };
    let (steps, count): (Vec<Option<RopeStep>>, usize) = match protocol {
        Protocol::Steps => (RopeStep::ALL.map(Some).to_vec(), RopeStep::ALL.len()),
        Protocol::Actions(n) => (vec![None; n], n),
    };
    for (step, k) in steps.into_iter().zip(1..=count) {
        let name = step.map_or_else(|| format!("transfer {k}"), |s| format!("step {}", s.number()));
        let seen = match see(sim, step, model) {
            Ok(seen) => seen,
            // The rope laid out for the trial is seen; one a transfer moved may not be.
            Err(e) if k > 1 && e.is::<NothingSeen>() => {
                trial.lost = Some(format!("{name}: {e}"));
                return Ok(trial);
            }
            Err(e) => return Err(e.context(format!("rope {seed}, {name}"))),
        };
        match transfer_seen(sim, &seen, library, config, no_prior, viz) {
            Ok(report) => {
                let outcome = &report.outcome;
                let (done, go_on) = match protocol {
                    Protocol::Steps => (outcome.success && k == count, outcome.success),
                    Protocol::Actions(_) => {
                        let knot = outcome.knot_determinant == OVERHAND_DETERMINANT;
                        (knot, !knot)
                    }
                };
                trial.steps.push(report);
                trial.knotted = done;
                if !go_on {
                    return Ok(trial);
                }
            }
            Err(e) if is_refusal(&e) => {
                trial.refused = Some(format!("{name}: {}", chain_message(&e)));
                return Ok(trial);
            }
            Err(e) => return Err(e.context(format!("rope {seed}, {name}"))),
        }
    }
    Ok(trial)
}
