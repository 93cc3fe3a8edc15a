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
use super::transfer::{NothingSeen, Report, TestScene, Told, lay_out, see, transfer_seen};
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

/// What every trial is tied with: how, from which demos, the model that labels what the
/// camera sees, the settings, whether the prior is off, and the viewer.
pub struct Tying<'a> {
    /// How the transfers are chosen.
    pub protocol: Protocol,
    /// The demos.
    pub library: &'a Library,
    /// The patch CNN.
    pub model: &'a PatchNet,
    /// Selection, warp and execution settings.
    pub config: &'a TransferConfig,
    /// Select without the appearance prior.
    pub no_prior: bool,
    /// Where the run is shown.
    pub viz: &'a Viz,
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
    /// Whether the rope ended as an overhand knot: step 3's goal reached
    /// ([`Protocol::Steps`]), or an overhand knot's determinant, whatever other crossings
    /// lie beside it ([`Protocol::Actions`]).
    pub knotted: bool,
}

/// Lays out the straight rope of `seed` and transfers onto it as `how.protocol` says.
///
/// # Errors
/// Library, simulator, model and registration errors. A refused transfer, or a rope
/// the camera no longer sees, is not an error but ends the trial ([`Trial::refused`],
/// [`Trial::lost`]).
pub fn tie(sim: &mut impl Simulator, seed: u64, how: &Tying) -> Result<Trial> {
    lay_out(sim, &TestScene::Generate { step: RopeStep::NoCrossing, seed })
        .with_context(|| format!("rope {seed}: laying it out"))?;
    let mut trial = Trial { seed, steps: Vec::new(), refused: None, lost: None, knotted: false };
    let steps: Vec<Told> = match how.protocol {
        Protocol::Steps => RopeStep::ALL.map(Told::Step).to_vec(),
        Protocol::Actions(n) => vec![Told::Nothing; n],
    };
    let count = steps.len();
    for (k, told) in (1..).zip(steps) {
        let name = told.goal().map_or_else(|| format!("transfer {k}"), |s| format!("step {}", s.number()));
        let seen = match see(sim, told, how.model) {
            Ok(seen) => seen,
            // The rope laid out for the trial is seen; one a transfer moved may not be.
            Err(e) if k > 1 && e.is::<NothingSeen>() => {
                trial.lost = Some(format!("{name}: {e}"));
                return Ok(trial);
            }
            Err(e) => return Err(e.context(format!("rope {seed}, {name}"))),
        };
        match transfer_seen(sim, &seen, how.library, how.config, how.no_prior, how.viz) {
            Ok(report) => {
                let outcome = &report.outcome;
                let (done, go_on) = match how.protocol {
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
