//! Command-line parameters of TPS-RPM shared by `register` and `rank`.

use lfd_registration::correspondence::OutlierModel;
use lfd_registration::{RpmParams, Similarity};

/// Which label similarity the appearance prior uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PriorArg {
    /// Histogram intersection of class probabilities (paper eq. 8).
    Histogram,
    /// Symmetric Kullback-Leibler divergence.
    Kl,
    /// No prior, even when both clouds carry class probabilities.
    None,
}

/// The most annealing iterations a registration may be asked for.
pub const MAX_ITERATIONS: u32 = 10_000;
/// The most starting rotations a registration may be asked for.
pub const MAX_TURNS: u32 = 36;

/// TPS-RPM parameters. Lengths are in the registration frame, where each cloud is scaled
/// to fit a unit box (so they read as metres for clouds about a metre across).
#[derive(Debug, Clone, clap::Args)]
pub struct RpmArgs {
    /// Annealing iterations.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_ITERATIONS)))]
    pub iterations: u32,
    /// Bending coefficient lambda at the first iteration (log-spaced to --bend-final).
    #[arg(long, default_value_t = 0.1, value_parser = positive)]
    pub bend_init: f64,
    /// Bending coefficient lambda at the last iteration.
    #[arg(long, default_value_t = 0.001, value_parser = positive)]
    pub bend_final: f64,
    /// Correspondence radius at the first iteration (log-spaced to --radius-final), in the
    /// registration frame where each cloud is scaled to fit a unit box.
    #[arg(long, default_value_t = 0.1, value_parser = positive)]
    pub radius_init: f64,
    /// Correspondence radius at the last iteration.
    #[arg(long, default_value_t = 0.005, value_parser = positive)]
    pub radius_final: f64,
    /// Penalty on the linear part's deviation from the identity, per input axis:
    /// one value for all axes or three comma-separated (x,y,z).
    #[arg(long, default_value = "1e-4,1e-4,1e-1", value_parser = rot_penalty)]
    pub rot: RotPenalty,
    /// Affinity of every point to the outlier bin.
    #[arg(long, default_value_t = 0.1, value_parser = positive)]
    pub outlier_prior: f64,
    /// Expected fraction of outliers.
    #[arg(long, default_value_t = 0.2, value_parser = positive)]
    pub outlier_fraction: f64,
    /// Sinkhorn normalisation iterations per annealing step (of the exact registration;
    /// the screening pass of `rank` warm-starts 5).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub sinkhorn_iterations: u32,
    /// Fit the forward map only (default: forward and inverse together).
    #[arg(long)]
    pub one_way: bool,
    /// Appearance prior, used when both clouds carry class probabilities prob_0..prob_{K-1}.
    #[arg(long, value_enum, default_value_t = PriorArg::Histogram)]
    pub prior: PriorArg,
    /// Weight beta of the appearance prior, pi_ij = exp(-beta * dissimilarity_ij).
    #[arg(long, default_value_t = 10.0, value_parser = non_negative)]
    pub beta: f64,
    /// Weight w of the appearance mismatch in the cost bending(f) + bending(g) + w * mismatch
    /// (+ the histogram term).
    #[arg(long, default_value_t = 1.0, value_parser = non_negative)]
    pub appearance_weight: f64,
    /// Weight of the chi-squared distance of the two clouds' label histograms in that cost
    /// (with the prior on; 0: not used).
    #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
    pub histogram_weight: f64,
    /// Start from this many rotations about the vertical axis (evenly spaced) and keep the
    /// lowest cost: 2 also tries the source turned half way round.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_TURNS)))]
    pub turns: u32,
}

impl RpmArgs {
    /// The library's parameters.
    pub fn params(&self) -> RpmParams {
        RpmParams {
            iterations: self.iterations as usize,
            bend_init: self.bend_init,
            bend_final: self.bend_final,
            radius_init: self.radius_init,
            radius_final: self.radius_final,
            rot: self.rot.0,
            outlier: OutlierModel { prior: self.outlier_prior, fraction: self.outlier_fraction },
            sinkhorn_iterations: self.sinkhorn_iterations as usize,
            sinkhorn_warm_start: false,
            bidirectional: !self.one_way,
            prior: match self.prior {
                PriorArg::Histogram => Some(Similarity::HistogramIntersection),
                PriorArg::Kl => Some(Similarity::SymmetricKl),
                PriorArg::None => None,
            },
            beta: self.beta,
            appearance_weight: self.appearance_weight,
            histogram_weight: self.histogram_weight,
            turns: self.turns as usize,
        }
    }
}

/// A per-axis penalty on the linear part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotPenalty(pub [f64; 3]);

/// Parses `R` or `Rx,Ry,Rz` (finite, >= 0).
pub fn rot_penalty(s: &str) -> Result<RotPenalty, String> {
    let values: Vec<f64> = s.split(',').map(|v| non_negative(v.trim())).collect::<Result<_, _>>()?;
    match values[..] {
        [r] => Ok(RotPenalty([r; 3])),
        [x, y, z] => Ok(RotPenalty([x, y, z])),
        _ => Err(format!("expected one value or three comma-separated values, got {}", values.len())),
    }
}

/// Parses a finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("expected a finite number > 0, got {v}")),
        Err(_) => Err(format!("expected a number, got '{s}'")),
    }
}

/// Parses a finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("expected a finite number >= 0, got {v}")),
        Err(_) => Err(format!("expected a number, got '{s}'")),
    }
}
