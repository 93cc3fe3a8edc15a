//! TPS-RPM (paper eq. 4-6) with appearance priors (eq. 7-8): deterministic annealing
//! that alternates soft correspondences and TPS fits.

use faer::Mat;
use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::correspondence::{
    OutlierModel, Sinkhorn, column_targets, fill_bidirectional, fill_forward, homogeneous, row_targets,
};
use crate::error::RegistrationError;
use crate::fit::{Regularization, Solution, TpsBasis, Workspace, validate_points};
use crate::kernel::{Columns, Point};
use crate::normalize::{UnitBox, to_metric};
use crate::prior::{ClassProbabilities, Similarity, chi_squared, dissimilarity_matrix, prior_matrix};
use crate::real::Real;
use crate::screening::{Screening, ScreeningWork};
use crate::tps::Tps;

/// Majorisation steps per annealing level of the screening pass: one step lags behind
/// the weighted fit enough to reorder close demos; two track it.
const SCREENING_MM_STEPS: usize = 2;

/// Fewest points a registered cloud may have.
pub const MIN_POINTS: usize = 4;
/// Added to every correspondence after normalisation, as rapprentice does, so that no
/// point's weight is exactly zero (folded into the targets, never stored).
const CORRESPONDENCE_FLOOR: f64 = 1e-9;

/// Parameters of TPS-RPM. Lengths are in the registration frame, where each cloud fills
/// a unit box (so they read as metres for clouds of about a metre). Defaults are those
/// of the reference systems (rapprentice, rll/lfd).
#[derive(Debug, Clone, PartialEq)]
pub struct RpmParams {
    /// Annealing iterations (20 for selection and transfer; 10 for the ranking pass).
    /// A single iteration is the annealing's last level: it runs at `bend_final` and
    /// `radius_final`.
    pub iterations: usize,
    /// Bending coefficient at the first iteration (0.1), log-spaced down to...
    pub bend_init: f64,
    /// ...the bending coefficient at the last iteration (0.001).
    pub bend_final: f64,
    /// Correspondence radius `r` of the affinity `exp(-d / r)` at the first iteration
    /// (0.1; a length, where eq. 5's temperature is a squared one), log-spaced...
    pub radius_init: f64,
    /// ...down to the radius at the last iteration (0.005).
    pub radius_final: f64,
    /// Penalty per input axis on the linear part's deviation from the identity
    /// (`[1e-4, 1e-4, 1e-1]`: a rope or towel lying on a table is flat in z).
    pub rot: [f64; 3],
    /// Outlier padding of the correspondence matrix.
    pub outlier: OutlierModel,
    /// Sinkhorn iterations per annealing step (10).
    pub sinkhorn_iterations: usize,
    /// Start each normalisation from the previous step's scaling (off: every step
    /// starts from ones, as the reference systems do).
    pub sinkhorn_warm_start: bool,
    /// Fit `f` and its inverse `g` together (default) or `f` alone.
    pub bidirectional: bool,
    /// Label similarity of the appearance prior; `None` disables the prior.
    pub prior: Option<Similarity>,
    /// Weight `beta` of the prior (paper eq. 7), 10 as in the authors' code.
    pub beta: f64,
    /// Weight of the appearance mismatch in the cost `bending(f) + bending(g) +
    /// weight * appearance + histogram_weight * histogram` (1).
    pub appearance_weight: f64,
    /// Weight of the chi-squared distance of the two clouds' label histograms in that
    /// cost (0: not used, as the paper ranks).
    pub histogram_weight: f64,
    /// Starting rotations about the vertical axis, evenly spaced over a full turn (1:
    /// the identity only, as the reference systems). Annealing is local and never turns
    /// a cloud half way round; with several starts the lowest cost wins, so that labels
    /// decide between alignments that geometry alone cannot tell apart (paper Fig. 3).
    pub turns: usize,
}

impl Default for RpmParams {
    fn default() -> Self {
        Self {
            iterations: 20,
            bend_init: 0.1,
            bend_final: 0.001,
            radius_init: 0.1,
            radius_final: 0.005,
            rot: [1e-4, 1e-4, 1e-1],
            outlier: OutlierModel::default(),
            sinkhorn_iterations: 10,
            sinkhorn_warm_start: false,
            bidirectional: true,
            prior: Some(Similarity::HistogramIntersection),
            beta: 10.0,
            appearance_weight: 1.0,
            histogram_weight: 0.0,
            turns: 1,
        }
    }
}

impl RpmParams {
    /// Checks every parameter's range.
    ///
    /// # Errors
    /// [`RegistrationError::InvalidParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<(), RegistrationError> {
        let positive = [
            ("bend_init", self.bend_init),
            ("bend_final", self.bend_final),
            ("radius_init", self.radius_init),
            ("radius_final", self.radius_final),
            ("outlier.prior", self.outlier.prior),
            ("outlier.fraction", self.outlier.fraction),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(RegistrationError::InvalidParameter { name, value, expected: "a finite number > 0" });
            }
        }
        if self.iterations == 0 {
            return Err(RegistrationError::InvalidParameter { name: "iterations", value: 0.0, expected: "at least 1" });
        }
        if self.sinkhorn_iterations == 0 {
            return Err(RegistrationError::InvalidParameter {
                name: "sinkhorn_iterations",
                value: 0.0,
                expected: "at least 1",
            });
        }
        if self.turns == 0 {
            return Err(RegistrationError::InvalidParameter { name: "turns", value: 0.0, expected: "at least 1" });
        }
        for (name, value) in
            [("appearance_weight", self.appearance_weight), ("histogram_weight", self.histogram_weight)]
        {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RegistrationError::InvalidParameter { name, value, expected: "a finite number >= 0" });
            }
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(RegistrationError::InvalidParameter {
                name: "beta",
                value: self.beta,
                expected: "a finite number >= 0",
            });
        }
        Regularization { bend: self.bend_final, rot: self.rot }.validate()
    }

    /// Bending coefficients of the annealing schedule, log-spaced, ends included
    /// (`[bend_final]` for one iteration).
    #[must_use]
    pub fn bends(&self) -> Vec<f64> {
        log_space(self.bend_init, self.bend_final, self.iterations)
    }

    /// Correspondence radii of the annealing schedule, log-spaced, ends included
    /// (`[radius_final]` for one iteration).
    #[must_use]
    pub fn radii(&self) -> Vec<f64> {
        log_space(self.radius_init, self.radius_final, self.iterations)
    }
}

/// `n` values from `a` to `b` evenly spaced in log scale (numpy's `geomspace`), except
/// that a single value is `b`, where numpy's is `a`: a schedule of one level is its
/// last.
#[must_use]
pub(crate) fn log_space(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![b],
        _ => (0..n).map(|k| a * (b / a).powf(k as f64 / (n - 1) as f64)).collect(),
    }
}

/// A point cloud made ready for registration: its unit box, the normalised points and
/// their TPS basis, and optional class probabilities. Build once, register many times.
#[derive(Debug, Clone)]
pub struct Cloud {
    points: Vec<Point>,
    labels: Option<ClassProbabilities>,
    frame: UnitBox,
    normalized: Vec<Point>,
    median: Point,
    basis: TpsBasis,
}

impl Cloud {
    /// Prepares `points` (metres) with optional per-point class probabilities.
    ///
    /// # Errors
    /// Fewer than [`MIN_POINTS`] points, non-finite or coinciding points, or a label
    /// array that does not have one row per point.
    pub fn new(
        points: &[Point],
        labels: Option<ClassProbabilities>,
        what: &'static str,
    ) -> Result<Self, RegistrationError> {
        validate_points(points, what, MIN_POINTS)?;
        if let Some(l) = &labels
            && l.len() != points.len()
        {
            return Err(RegistrationError::LengthMismatch {
                what: "class probabilities",
                expected: points.len(),
                got: l.len(),
            });
        }

        let frame = UnitBox::of(points, what)?;
        let normalized = frame.apply_all(points);
        // The basis sees the unit box: a distance it reports is scaled back to the units
        // of `points`.
        let basis = TpsBasis::new(&normalized, what).map_err(|e| match e {
            RegistrationError::DuplicatePoints { what, first, second, distance } => {
                RegistrationError::DuplicatePoints { what, first, second, distance: distance * frame.scale }
            }
            e => e,
        })?;
        Ok(Self { points: points.to_vec(), labels, frame, median: median(&normalized), normalized, basis })
    }

    /// The points, in metres.
    #[must_use]
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// The class probabilities, if any.
    #[must_use]
    pub fn labels(&self) -> Option<&ClassProbabilities> {
        self.labels.as_ref()
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud is empty (never true for a constructed cloud).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The registration frame: the cloud's unit box.
    #[must_use]
    pub fn frame(&self) -> &UnitBox {
        &self.frame
    }

    /// The TPS basis of the normalised points.
    #[must_use]
    pub fn basis(&self) -> &TpsBasis {
        &self.basis
    }
}

/// Per-axis median (the mean of the two middle values for an even count).
fn median(points: &[Point]) -> Point {
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut v: Vec<f64> = points.iter().map(|p| p[k]).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        *o = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    }
    out
}

/// The result of a registration.
#[derive(Debug, Clone)]
pub struct Registration {
    /// `f`: source -> target, in metres.
    pub forward: Tps,
    /// `g`: target -> source, in metres (bidirectional variant only).
    pub backward: Option<Tps>,
    /// Bending cost of `f` in the registration frame (unit boxes), comparable across
    /// clouds of any size.
    pub bending_forward: f64,
    /// Bending cost of `g` in the registration frame.
    pub bending_backward: Option<f64>,
    /// Appearance mismatch: the correspondence-weighted mean label dissimilarity
    /// `sum m_ij delta_ij / sum m_ij`, when both clouds carry labels and the prior is on.
    pub appearance: Option<f64>,
    /// The chi-squared distance of the two clouds' label histograms
    /// ([`crate::prior::chi_squared`]), when both carry labels and the prior is on.
    pub histogram: Option<f64>,
    /// Weighted RMS distance (metres) between `f(x_i)` and the soft targets of the last
    /// iteration.
    pub residual_m: f64,
    /// The same for `g` (bidirectional only).
    pub residual_backward_m: Option<f64>,
    /// Annealing iterations run.
    pub iterations: usize,
}

impl Registration {
    /// Ranking cost under `params`' weights: `bending(f) + bending(g) +
    /// appearance_weight * appearance + histogram_weight * histogram`.
    #[must_use]
    pub fn cost(&self, params: &RpmParams) -> f64 {
        self.costs().cost(params)
    }

    /// The costs ranking compares.
    #[must_use]
    pub fn costs(&self) -> RegistrationCosts {
        RegistrationCosts {
            bending_forward: self.bending_forward,
            bending_backward: self.bending_backward,
            appearance: self.appearance,
            histogram: self.histogram,
        }
    }
}

/// The starting rotations of [`RpmParams::turns`] (about z, in the registration frame).
fn turns(params: &RpmParams) -> impl Iterator<Item = Matrix3<f64>> {
    let n = params.turns;
    (0..n).map(move |k| {
        *Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::TAU * k as f64 / n as f64).matrix()
    })
}

/// Runs `run` from every starting rotation of [`RpmParams::turns`] and keeps the result
/// of lowest cost (the first among equals).
fn best_over_turns<R>(
    params: &RpmParams,
    mut run: impl FnMut(&Matrix3<f64>) -> Result<(R, f64), RegistrationError>,
) -> Result<R, RegistrationError> {
    let mut best: Option<(R, f64)> = None;
    for start in turns(params) {
        let (result, cost) = run(&start)?;
        if best.as_ref().is_none_or(|b| cost < b.1) {
            best = Some((result, cost));
        }
    }
    best.map(|b| b.0).ok_or(RegistrationError::InvalidParameter { name: "turns", value: 0.0, expected: "at least 1" })
}

/// Registers `source` to `target` with TPS-RPM.
///
/// # Errors
/// Invalid parameters, label class counts that differ, or a fit that fails.
pub fn register(source: &Cloud, target: &Cloud, params: &RpmParams) -> Result<Registration, RegistrationError> {
    params.validate()?;
    let bends = params.bends();
    let regs: Vec<Regularization> = bends.iter().map(|&bend| Regularization { bend, rot: params.rot }).collect();
    let appearance = Appearance::<f64>::of(source, target, params)?;
    best_over_turns(params, |start| {
        let mut f = ExactFitter::new(&source.basis, &regs);
        let mut g = ExactFitter::new(&target.basis, &regs);
        let outcome =
            anneal(source, target, params, appearance.as_ref(), start, &mut f, params.bidirectional.then_some(&mut g))?;
        let f_sol = f.last.ok_or(RegistrationError::InvalidParameter {
            name: "iterations",
            value: 0.0,
            expected: "at least 1",
        })?;
        let reg = Registration {
            forward: to_metric(&source.basis.to_tps(&f_sol), &source.frame, &target.frame, &source.points),
            backward: g
                .last
                .as_ref()
                .map(|s| to_metric(&target.basis.to_tps(s), &target.frame, &source.frame, &target.points)),
            bending_forward: source.basis.bending(&f_sol.z),
            bending_backward: g.last.as_ref().map(|s| target.basis.bending(&s.z)),
            appearance: outcome.appearance,
            histogram: appearance.as_ref().map(|a| a.histogram),
            residual_m: outcome.residual * target.frame.scale,
            residual_backward_m: outcome.residual_backward.map(|r| r * source.frame.scale),
            iterations: params.iterations,
        };
        let cost = reg.cost(params);
        Ok((reg, cost))
    })
}

/// The costs of a registration that ranking compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegistrationCosts {
    /// Bending cost of `f` (registration frame).
    pub bending_forward: f64,
    /// Bending cost of `g` (bidirectional only).
    pub bending_backward: Option<f64>,
    /// Appearance mismatch, when both clouds carry labels and the prior is on.
    pub appearance: Option<f64>,
    /// Chi-squared distance of the label histograms, likewise.
    pub histogram: Option<f64>,
}

impl RegistrationCosts {
    /// `bending(f) + bending(g) + appearance_weight * appearance + histogram_weight *
    /// histogram`, with `params`' weights.
    #[must_use]
    pub fn cost(&self, params: &RpmParams) -> f64 {
        self.bending_forward
            + self.bending_backward.unwrap_or(0.0)
            + self.appearance.map_or(0.0, |a| params.appearance_weight * a)
            + self.histogram.map_or(0.0, |h| params.histogram_weight * h)
    }
}

/// The cheap registration of the ranking pass (see [`crate::screening`]):
/// `source_levels` and `target_levels` must have been built for `params`' schedule and
/// for the bases of `source` and `target`.
///
/// # Errors
/// As [`register`]; [`RegistrationError::InvalidParameter`] naming the parameter of
/// `params` (`iterations`, `bend_init`, `bend_final`, `rot[k]`) that differs from the
/// one the factorisations were built for, or factorisations of another point count.
pub fn register_screening(
    source: &Cloud,
    source_levels: &Screening,
    target: &Cloud,
    target_levels: &Screening,
    params: &RpmParams,
) -> Result<RegistrationCosts, RegistrationError> {
    params.validate()?;
    let bends = params.bends();
    if let Some((name, value)) =
        source_levels.mismatch(&bends, params.rot).or_else(|| target_levels.mismatch(&bends, params.rot))
    {
        return Err(RegistrationError::InvalidParameter {
            name,
            value,
            expected: "the value the screening factorisations were built for",
        });
    }
    for (levels, cloud) in [(source_levels, source), (target_levels, target)] {
        if !levels.fits(&cloud.basis) {
            return Err(RegistrationError::InvalidParameter {
                name: "screening factorisations' points",
                value: levels.points() as f64,
                expected: "the factorisations of the cloud registered, of as many points",
            });
        }
    }
    let appearance = Appearance::<f32>::of(source, target, params)?;
    best_over_turns(params, |start| {
        let mut f = ScreeningFitter::new(&source.basis, source_levels);
        let mut g = ScreeningFitter::new(&target.basis, target_levels);
        let outcome =
            anneal(source, target, params, appearance.as_ref(), start, &mut f, params.bidirectional.then_some(&mut g))?;
        let costs = RegistrationCosts {
            bending_forward: f.bending(),
            bending_backward: params.bidirectional.then(|| g.bending()),
            appearance: outcome.appearance,
            histogram: appearance.as_ref().map(|a| a.histogram),
        };
        Ok((costs, costs.cost(params)))
    })
}

/// One side of the annealing loop: fits to weighted soft targets and reports `f(x_i)`.
trait Fitter {
    fn fit(
        &mut self,
        level: usize,
        targets: &[Point],
        weights: &[f64],
        warped: &mut [Point],
    ) -> Result<(), RegistrationError>;
}

struct ExactFitter<'a> {
    basis: &'a TpsBasis,
    regs: &'a [Regularization],
    last: Option<Solution>,
    workspace: Workspace,
}

impl<'a> ExactFitter<'a> {
    fn new(basis: &'a TpsBasis, regs: &'a [Regularization]) -> Self {
        Self { basis, regs, last: None, workspace: Workspace::default() }
    }
}

impl Fitter for ExactFitter<'_> {
    fn fit(
        &mut self,
        level: usize,
        targets: &[Point],
        weights: &[f64],
        warped: &mut [Point],
    ) -> Result<(), RegistrationError> {
        let t = Mat::from_fn(targets.len(), 3, |i, j| targets[i][j]);
        let sol = self.basis.solve(t, Some(weights), &self.regs[level], &mut self.workspace)?;
        self.basis.eval_at_points(&sol, warped);
        self.last = Some(sol);
        Ok(())
    }
}

struct ScreeningFitter<'a> {
    levels: &'a Screening,
    work: ScreeningWork,
}

impl<'a> ScreeningFitter<'a> {
    fn new(basis: &TpsBasis, levels: &'a Screening) -> Self {
        Self { levels, work: ScreeningWork::new(basis.len()) }
    }

    fn bending(&self) -> f64 {
        self.levels.bending(&self.work)
    }
}

impl Fitter for ScreeningFitter<'_> {
    fn fit(
        &mut self,
        level: usize,
        targets: &[Point],
        weights: &[f64],
        warped: &mut [Point],
    ) -> Result<(), RegistrationError> {
        for _ in 0..SCREENING_MM_STEPS {
            for (i, ((t, &w), f)) in targets.iter().zip(weights).zip(warped.iter()).enumerate() {
                let w = w.min(1.0);
                for (k, column) in self.work.targets.iter_mut().enumerate() {
                    column[i] = w * t[k] + (1.0 - w) * f[k];
                }
            }
            self.levels.fit(level, &mut self.work, warped);
        }
        Ok(())
    }
}

struct Outcome {
    appearance: Option<f64>,
    residual: f64,
    residual_backward: Option<f64>,
}

/// `sqrt(sum_i w_i |p_i - t_i|^2 / sum_i w_i)`.
fn weighted_rms(points: &[Point], targets: &[Point], weights: &[f64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for ((p, t), &w) in points.iter().zip(targets).zip(weights) {
        num += w * ((p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2) + (p[2] - t[2]).powi(2));
        den += w;
    }
    (num / den).sqrt()
}

/// The label terms of a registration, computed once for all of its starts: the
/// dissimilarity `delta_ij` (N×M) and the prior `exp(-beta delta_ij)` (paper eq. 7-8).
struct Appearance<T> {
    dissimilarity: Vec<f64>,
    prior: Option<Vec<T>>,
    /// The chi-squared distance of the two clouds' label histograms.
    histogram: f64,
}

impl<T: Real> Appearance<T> {
    /// `None` unless both clouds carry labels and the prior is on.
    fn of(source: &Cloud, target: &Cloud, params: &RpmParams) -> Result<Option<Self>, RegistrationError> {
        let (Some(similarity), Some(ls), Some(lt)) = (params.prior, &source.labels, &target.labels) else {
            return Ok(None);
        };
        let dissimilarity = dissimilarity_matrix(ls, lt, similarity)?;
        let prior = (params.beta > 0.0)
            .then(|| prior_matrix(&dissimilarity, params.beta).into_iter().map(T::from_f64).collect());
        let histogram = chi_squared(&ls.histogram(), &lt.histogram());
        Ok(Some(Self { dissimilarity, prior, histogram }))
    }
}

/// The annealing loop shared by the exact registration (`T = f64`) and the screening
/// pass (`T = f32` correspondences; the fits stay in `f64`).
/// `start` is the initial rotation of `f` about the source's median (`g` starts from
/// its inverse), after the medians are aligned.
fn anneal<T: Real>(
    source: &Cloud,
    target: &Cloud,
    params: &RpmParams,
    appearance: Option<&Appearance<T>>,
    start: &Matrix3<f64>,
    f: &mut impl Fitter,
    mut g: Option<&mut impl Fitter>,
) -> Result<Outcome, RegistrationError> {
    let (n, m) = (source.len(), target.len());
    let prior = appearance.and_then(|a| a.prior.as_deref());
    let radii = params.radii();
    let x = &source.normalized;
    let (mx, my) = (Vector3::from(source.median), Vector3::from(target.median));
    let mut x_warped: Vec<Point> = x.iter().map(|p| (start * (Vector3::from(*p) - mx) + my).into()).collect();
    let mut y_warped: Vec<Point> =
        target.normalized.iter().map(|p| (start.transpose() * (Vector3::from(*p) - my) + mx).into()).collect();
    let x_cols = Columns::<T>::from_points(x);
    let y_cols = Columns::<T>::from_points(&target.normalized);
    let mut x_warped_cols = Columns::<T>::from_points(&x_warped);
    let mut y_warped_cols = Columns::<T>::from_points(&y_warped);
    let x1 = homogeneous::<T>(x);
    let y1 = homogeneous::<T>(&target.normalized);
    let mut prob = vec![T::ZERO; n * m];
    let mut sinkhorn = Sinkhorn::default();
    let mut w_n = vec![0.0; n];
    let mut t_n = vec![[0.0; 3]; n];
    let mut w_m = vec![0.0; m];
    let mut t_m = vec![[0.0; 3]; m];
    for (level, &radius) in radii.iter().enumerate() {
        if g.is_some() {
            fill_bidirectional(&mut prob, &x_cols, &x_warped_cols, &y_cols, &y_warped_cols, radius, prior);
        } else {
            fill_forward(&mut prob, &x_warped_cols, &y_cols, radius, prior);
        }
        sinkhorn.normalize(&mut prob, n, m, &params.outlier, params.sinkhorn_iterations, params.sinkhorn_warm_start);
        row_targets(&prob, &y1, CORRESPONDENCE_FLOOR, &mut w_n, &mut t_n);
        f.fit(level, &t_n, &w_n, &mut x_warped)?;
        x_warped_cols.assign(&x_warped);
        if let Some(g) = g.as_deref_mut() {
            column_targets(&prob, &x1, CORRESPONDENCE_FLOOR, &mut w_m, &mut t_m);
            g.fit(level, &t_m, &w_m, &mut y_warped)?;
            y_warped_cols.assign(&y_warped);
        }
    }
    let appearance = appearance.map(|a| {
        let total: f64 = prob.iter().map(|v| v.to_f64() + CORRESPONDENCE_FLOOR).sum();
        prob.iter().zip(&a.dissimilarity).map(|(mij, dij)| (mij.to_f64() + CORRESPONDENCE_FLOOR) * dij).sum::<f64>()
            / total
    });
    Ok(Outcome {
        appearance,
        residual: weighted_rms(&x_warped, &t_n, &w_n),
        residual_backward: g.is_some().then(|| weighted_rms(&y_warped, &t_m, &w_m)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points in general position, within a box of side about `size`.
    fn spiral(n: usize, size: f64) -> Vec<Point> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.37;
                [size * t.sin(), size * (1.3 * t).cos(), size * (0.7 * t).sin() * 0.3]
            })
            .collect()
    }

    #[test]
    fn one_iteration_runs_at_the_final_values() {
        let params = RpmParams { iterations: 1, ..RpmParams::default() };
        assert_eq!(params.bends(), [params.bend_final]);
        assert_eq!(params.radii(), [params.radius_final]);
        let two = RpmParams { iterations: 2, ..params };
        assert_eq!(two.bends(), [two.bend_init, two.bend_final]);
        assert_eq!(two.radii(), [two.radius_init, two.radius_final]);
    }

    #[test]
    fn coinciding_points_are_reported_at_their_distance_in_the_cloud_s_units() {
        let mut points = spiral(12, 10.0);
        points.push([points[3][0] + 1e-9, points[3][1], points[3][2]]);
        let err = Cloud::new(&points, None, "demo").unwrap_err();
        let RegistrationError::DuplicatePoints { first: 3, second: 12, distance, .. } = err else {
            panic!("{err}");
        };
        assert!((distance - 1e-9).abs() < 1e-12, "{err}");
        assert!(err.to_string().contains("distance 1.000e-9"), "{err}");
    }

    #[test]
    fn screening_levels_of_another_schedule_are_refused_naming_the_parameter() {
        let cloud = Cloud::new(&spiral(12, 1.0), None, "cloud").unwrap();
        let params = RpmParams { iterations: 4, ..RpmParams::default() };
        let levels = Screening::new(&cloud.basis, &params.bends(), params.rot).unwrap();
        assert!(register_screening(&cloud, &levels, &cloud, &levels, &params).is_ok());
        let mut rot = params.rot;
        rot[2] = 0.5;
        for (other, name, value) in [
            (RpmParams { iterations: 5, ..params.clone() }, "iterations", 5.0),
            (RpmParams { bend_init: 0.2, ..params.clone() }, "bend_init", 0.2),
            (RpmParams { bend_final: 0.002, ..params.clone() }, "bend_final", 0.002),
            (RpmParams { rot, ..params.clone() }, "rot[2]", 0.5),
        ] {
            let err = register_screening(&cloud, &levels, &cloud, &levels, &other).unwrap_err();
            assert!(matches!(err, RegistrationError::InvalidParameter { name: n, .. } if n == name), "{err}");
            assert!(err.to_string().starts_with(&format!("parameter {name} = {value} is invalid")), "{err}");
        }
        // One level is the last: its bend is `bend_final`, and `bend_init` is not used.
        let one = RpmParams { iterations: 1, ..params };
        let single = Screening::new(&cloud.basis, &one.bends(), one.rot).unwrap();
        let unused = RpmParams { bend_init: 0.5, ..one.clone() };
        assert!(register_screening(&cloud, &single, &cloud, &single, &unused).is_ok());
        let other = RpmParams { bend_final: 0.002, ..one };
        let err = register_screening(&cloud, &single, &cloud, &single, &other).unwrap_err();
        assert!(matches!(err, RegistrationError::InvalidParameter { name: "bend_final", .. }), "{err}");
    }
}
