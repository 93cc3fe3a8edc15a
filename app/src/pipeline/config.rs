//! Settings of demo selection and trajectory transfer, read from a TOML file
//! (`lfd transfer --config FILE`); every field has a default, and `docs/transfer.toml`
//! lists them all with their meaning.

use std::path::Path;

use anyhow::{Context, Result, bail};
use lfd_registration::{RankParams, RpmParams, Similarity};
use lfd_robot::IkParams;
use lfd_robot::scene::rope::RopeStep;
use serde::{Deserialize, Serialize};

use crate::rpm_args::{MAX_ITERATIONS, MAX_TURNS};

/// Everything `lfd transfer` can be told.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct TransferConfig {
    /// How demos are ranked.
    pub selection: SelectionConfig,
    /// How the chosen demo's warp is fit.
    pub warp: WarpConfig,
    /// How the warped trajectory is executed.
    pub execution: ExecutionConfig,
}

/// Demo selection: each candidate's score is
/// `bending_weight * (bending(f) + bending(g)) + appearance_weight * appearance +
/// histogram_weight * histogram`, lowest first (paper section VI), with
/// `histogram_weight_across_steps` in place of `histogram_weight` when the candidates
/// are of several steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelectionConfig {
    /// Weight of the bending costs of the forward and backward warps.
    pub bending_weight: f64,
    /// Weight of the appearance mismatch (mean label dissimilarity of matched points).
    pub appearance_weight: f64,
    /// Weight of the chi-squared distance of the demo's and the scene's label histograms.
    pub histogram_weight: f64,
    /// The same weight when demos of several steps are ranked together (the scene's
    /// step kept from selection): the histograms tell the steps apart.
    pub histogram_weight_across_steps: f64,
    /// Label similarity of the prior: `histogram` (the paper's), `kl` or `none`.
    pub prior: String,
    /// Weight `beta` of the prior in the correspondences (paper eq. 7), for steps 1, 2
    /// and 3.
    pub beta: [f64; 3],
    /// Candidates registered exactly after the screening pass.
    pub top_k: usize,
    /// Starting rotations about the vertical axis tried per registration, for steps 1,
    /// 2 and 3: 1 anneals from the identity only, 2 also from the half turn (at most
    /// [`MAX_TURNS`]).
    pub turns: [usize; 3],
}

impl Default for SelectionConfig {
    fn default() -> Self {
        let rpm = RpmParams::default();
        Self {
            bending_weight: 1.0,
            appearance_weight: rpm.appearance_weight,
            histogram_weight: rpm.histogram_weight,
            // Across steps, with the prior at weight 0, a step-2 scene drew a step-1 or
            // step-3 demo on 19 of 50 scenes (30/50 right, against 43/50 without the
            // prior); at 100 on 2 (44/50).
            histogram_weight_across_steps: 100.0,
            prior: "histogram".into(),
            // At 10, step 3's transfers came out right less often than without the prior
            // (127 against 138 of 250 test scenes); at 5 as often (137).
            beta: [rpm.beta, rpm.beta, rpm.beta / 2.0],
            top_k: RankParams::default().top_k,
            // A straight rope's two ends look alike, so a step-1 demo fits the scene either
            // way round, and annealing from the identity only finds the nearer one.
            turns: [2, rpm.turns, rpm.turns],
        }
    }
}

/// The annealing of the registration whose forward map warps the chosen demo's
/// trajectory (paper eq. 4-6); its prior and every other setting are the ranking's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WarpConfig {
    /// Annealing iterations, 1 to [`MAX_ITERATIONS`].
    pub iterations: usize,
    /// Bending coefficient at the first iteration, log-spaced down to...
    pub bend_init: f64,
    /// ...the bending coefficient at the last.
    pub bend_final: f64,
}

impl Default for WarpConfig {
    fn default() -> Self {
        let rpm = RpmParams::default();
        Self { iterations: rpm.iterations, bend_init: rpm.bend_init, bend_final: rpm.bend_final }
    }
}

impl WarpConfig {
    /// The ranking's registration parameters `exact` with this annealing.
    #[must_use]
    pub fn params(&self, exact: &RpmParams) -> RpmParams {
        RpmParams {
            iterations: self.iterations,
            bend_init: self.bend_init,
            bend_final: self.bend_final,
            ..exact.clone()
        }
    }
}

/// Execution of the warped trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutionConfig {
    /// Largest joint speed as a fraction of its limit, 0.01 to 1; a warped trajectory
    /// that would be faster is slowed down uniformly.
    pub max_speed_fraction: f64,
    /// Seconds to move from the robot's current joints to the trajectory's start, at
    /// most 3600.
    pub lead_in_secs: f64,
    /// Seconds the world runs after the trajectory before the outcome is judged, 0 to
    /// 3600.
    pub settle_secs: f64,
    /// A demo's manipulation is its stretch with the tool within this height above the
    /// table, metres; it is warped and followed. The arm reaches its first pose in one
    /// joint-space move from where it stands (the lead-in) and goes home after it.
    pub manipulation_height_m: f64,
    /// How many of the best-ranked demos are tried, in order, until one's warped
    /// trajectory can be followed.
    pub candidates: usize,
    /// How close IK must bring the tool to each warped pose: position, metres.
    pub position_tolerance_m: f64,
    /// ...and rotation, radians.
    pub rotation_tolerance_rad: f64,
}

impl Default for ExecutionConfig {
    fn default() -> Self {
        Self {
            max_speed_fraction: 0.8,
            lead_in_secs: 1.0,
            settle_secs: 1.0,
            manipulation_height_m: 0.12,
            candidates: 3,
            position_tolerance_m: 2e-3,
            rotation_tolerance_rad: 0.05,
        }
    }
}

impl ExecutionConfig {
    /// The IK settings of following warped poses.
    #[must_use]
    pub fn ik(&self) -> IkParams {
        IkParams {
            position_tolerance_m: self.position_tolerance_m,
            rotation_tolerance_rad: self.rotation_tolerance_rad,
            ..IkParams::default()
        }
    }
}

impl TransferConfig {
    /// The configuration in `path`, or the defaults without one.
    ///
    /// # Errors
    /// An unreadable file, TOML errors (with the offending key) and out-of-range values,
    /// each naming the file.
    pub fn load(path: Option<&Path>) -> Result<Self> {
        let Some(path) = path else { return Ok(Self::default()) };
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let config: Self =
            toml::from_str(&text).with_context(|| format!("{}: not a transfer configuration", path.display()))?;
        config.validate().with_context(|| path.display().to_string())?;
        Ok(config)
    }

    fn validate(&self) -> Result<()> {
        let s = &self.selection;
        let e = &self.execution;
        let w = &self.warp;
        if let Some((k, b)) = s.beta.into_iter().enumerate().find(|(_, b)| !(b.is_finite() && *b >= 0.0)) {
            bail!("field `selection.beta`: entry {} (step {}) is {b}: a number ≥ 0 expected", k + 1, k + 1);
        }
        let most_turns = MAX_TURNS as usize;
        if let Some((k, t)) = s.turns.into_iter().enumerate().find(|(_, t)| !(1..=most_turns).contains(t)) {
            bail!("field `selection.turns`: entry {} (step {}) is {t}: 1 to {most_turns} expected", k + 1, k + 1);
        }
        // Seconds as `lfd bench robot --sim-secs` takes them; a slower fraction of the
        // joints' speed limits stretches a trajectory past any simulated time worth waiting.
        let (positive, non_negative, fraction) = ("> 0", "≥ 0", "in [0.01, 1]");
        let (seconds, some_seconds) = ("in (0, 3600]", "in [0, 3600]");
        for (field, value, ok, expected) in [
            ("warp.bend_init", w.bend_init, w.bend_init > 0.0, positive),
            ("warp.bend_final", w.bend_final, w.bend_final > 0.0, positive),
            ("selection.bending_weight", s.bending_weight, s.bending_weight > 0.0, positive),
            ("selection.appearance_weight", s.appearance_weight, s.appearance_weight >= 0.0, non_negative),
            ("selection.histogram_weight", s.histogram_weight, s.histogram_weight >= 0.0, non_negative),
            (
                "selection.histogram_weight_across_steps",
                s.histogram_weight_across_steps,
                s.histogram_weight_across_steps >= 0.0,
                non_negative,
            ),
            (
                "execution.max_speed_fraction",
                e.max_speed_fraction,
                (0.01..=1.0).contains(&e.max_speed_fraction),
                fraction,
            ),
            ("execution.lead_in_secs", e.lead_in_secs, e.lead_in_secs > 0.0 && e.lead_in_secs <= 3600.0, seconds),
            ("execution.settle_secs", e.settle_secs, (0.0..=3600.0).contains(&e.settle_secs), some_seconds),
            ("execution.manipulation_height_m", e.manipulation_height_m, e.manipulation_height_m > 0.0, positive),
            ("execution.position_tolerance_m", e.position_tolerance_m, e.position_tolerance_m > 0.0, positive),
            ("execution.rotation_tolerance_rad", e.rotation_tolerance_rad, e.rotation_tolerance_rad > 0.0, positive),
        ] {
            if !(value.is_finite() && ok) {
                bail!("field `{field}`: {value} is out of range: a number {expected} expected");
            }
        }
        for (field, value) in [("selection.top_k", s.top_k), ("execution.candidates", e.candidates)] {
            if value == 0 {
                bail!("field `{field}`: at least 1 expected");
            }
        }
        let most_iterations = MAX_ITERATIONS as usize;
        if !(1..=most_iterations).contains(&w.iterations) {
            bail!("field `warp.iterations`: {}: 1 to {most_iterations} expected", w.iterations);
        }
        // The ranker scores with the weights' ratios to the bending weight.
        for (field, weight) in [
            ("selection.appearance_weight", s.appearance_weight),
            ("selection.histogram_weight", s.histogram_weight),
            ("selection.histogram_weight_across_steps", s.histogram_weight_across_steps),
        ] {
            if !(weight / s.bending_weight).is_finite() {
                bail!(
                    "field `{field}`: {weight} is {} times `selection.bending_weight` ({}): a finite ratio expected",
                    weight / s.bending_weight,
                    s.bending_weight
                );
            }
        }
        self.similarity()?;
        Ok(())
    }

    /// The prior's similarity (`None`: no prior).
    ///
    /// # Errors
    /// An unknown name.
    pub fn similarity(&self) -> Result<Option<Similarity>> {
        match self.selection.prior.as_str() {
            "histogram" => Ok(Some(Similarity::HistogramIntersection)),
            "kl" => Ok(Some(Similarity::SymmetricKl)),
            "none" => Ok(None),
            other => bail!("field `selection.prior`: `{other}`: histogram, kl or none expected"),
        }
    }

    /// The ranking parameters of the demos of `step`; `no_prior` turns the appearance
    /// prior and score off, `across_steps` says that demos of other steps are ranked with
    /// them.
    ///
    /// # Errors
    /// As [`TransferConfig::similarity`].
    pub fn rank_params(&self, step: RopeStep, no_prior: bool, across_steps: bool) -> Result<RankParams> {
        let s = &self.selection;
        let prior = if no_prior { None } else { self.similarity()? };
        let histogram_weight = if across_steps { s.histogram_weight_across_steps } else { s.histogram_weight };
        let exact = RpmParams {
            prior,
            beta: s.beta[step as usize],
            // The ranker orders by bending + weights * appearance terms; the ratios keep the
            // order of the configured combination.
            appearance_weight: if prior.is_some() { s.appearance_weight / s.bending_weight } else { 0.0 },
            histogram_weight: if prior.is_some() { histogram_weight / s.bending_weight } else { 0.0 },
            turns: s.turns[step as usize],
            ..RpmParams::default()
        };
        Ok(RankParams { exact, top_k: s.top_k, ..RankParams::default() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_file_holds_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/transfer.toml");
        assert_eq!(TransferConfig::load(Some(&path)).unwrap(), TransferConfig::default());
    }

    #[test]
    fn bad_files_name_the_file_and_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.toml");
        for (text, words) in [
            ("[selection]\nbending_wieght = 2.0\n", "bending_wieght"),
            ("[selection]\nprior = \"cosine\"\n", "selection.prior"),
            ("[selection]\nhistogram_weight = -1.0\n", "selection.histogram_weight`: -1 is out of range"),
            (
                "[selection]\nhistogram_weight_across_steps = inf\n",
                "selection.histogram_weight_across_steps`: inf is out of range",
            ),
            (
                "[execution]\nmax_speed_fraction = 1.5\n",
                "execution.max_speed_fraction`: 1.5 is out of range: a number in [0.01, 1]",
            ),
            ("[selection]\ntop_k = 0\n", "selection.top_k"),
            ("[selection]\nturns = [2, 0, 1]\n", "selection.turns"),
            ("[selection]\nturns = 2\n", "expected an array of length 3"),
            ("[selection]\nbeta = [10.0, -1.0, 5.0]\n", "selection.beta`: entry 2 (step 2) is -1: a number ≥ 0"),
            ("[selection]\nbeta = [10.0, nan, 5.0]\n", "selection.beta"),
            ("[warp]\niterations = 0\n", "warp.iterations"),
            ("[warp]\niterations = 4611686018427387904\n", "warp.iterations`: 4611686018427387904: 1 to 10000"),
            ("[selection]\nturns = [1, 1000000000, 1]\n", "selection.turns`: entry 2 (step 2) is 1000000000: 1 to 36"),
            ("[execution]\nsettle_secs = 1e17\n", "execution.settle_secs`: 100000000000000000 is out of range"),
            ("[execution]\nlead_in_secs = 4000.0\n", "execution.lead_in_secs"),
            ("[execution]\nmax_speed_fraction = 1e-20\n", "execution.max_speed_fraction"),
            (
                "[selection]\nbending_weight = 1e-10\nappearance_weight = 1e300\n",
                "is inf times `selection.bending_weight` (0.0000000001)",
            ),
            ("[warp]\nbend_final = -0.1\n", "warp.bend_final`: -0.1 is out of range: a number > 0 expected"),
        ] {
            std::fs::write(&path, text).unwrap();
            let e = format!("{:#}", TransferConfig::load(Some(&path)).unwrap_err());
            assert!(e.contains("t.toml") && e.contains(words), "{text:?}: {e}");
        }
    }

    #[test]
    fn no_prior_turns_the_prior_and_its_score_off_and_weights_keep_their_ratio() {
        let mut config = TransferConfig::default();
        config.selection.bending_weight = 2.0;
        config.selection.appearance_weight = 0.5;
        config.selection.histogram_weight = 3.0;
        config.selection.histogram_weight_across_steps = 50.0;
        let on = config.rank_params(RopeStep::Loop, false, false).unwrap();
        assert_eq!(on.exact.prior, Some(Similarity::HistogramIntersection));
        assert!((on.exact.appearance_weight - 0.25).abs() < 1e-12);
        assert!((on.exact.histogram_weight - 1.5).abs() < 1e-12);
        let across = config.rank_params(RopeStep::Loop, false, true).unwrap();
        assert!((across.exact.histogram_weight - 25.0).abs() < 1e-12);
        assert!((across.exact.appearance_weight - 0.25).abs() < 1e-12);
        for across_steps in [false, true] {
            let off = config.rank_params(RopeStep::Loop, true, across_steps).unwrap();
            assert_eq!((off.exact.prior, off.exact.appearance_weight, off.exact.histogram_weight), (None, 0.0, 0.0));
        }
    }

    #[test]
    fn each_step_registers_with_its_own_starting_rotations_and_prior_weight() {
        let mut config = TransferConfig::default();
        config.selection.turns = [3, 1, 4];
        config.selection.beta = [1.0, 2.0, 3.0];
        let params: Vec<(usize, f64)> = RopeStep::ALL
            .iter()
            .map(|&step| config.rank_params(step, false, false).unwrap().exact)
            .map(|exact| (exact.turns, exact.beta))
            .collect();
        assert_eq!(params, [(3, 1.0), (1, 2.0), (4, 3.0)]);
        let defaults = TransferConfig::default();
        let (first, last) = (
            defaults.rank_params(RopeStep::NoCrossing, true, false).unwrap().exact,
            defaults.rank_params(RopeStep::ReadyToPull, true, false).unwrap().exact,
        );
        assert_eq!((first.turns, last.turns), (2, 1));
        assert!((first.beta - 10.0).abs() < 1e-12 && (last.beta - 5.0).abs() < 1e-12, "{} {}", first.beta, last.beta);
    }
}
