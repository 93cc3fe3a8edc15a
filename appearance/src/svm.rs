//! A linear SVM, one class against the rest: the classifier of the paper's Table I
//! baseline ("linear SVM with L2 penalty, L2 loss, C = 0.001", on HOG and DAISY
//! features).
//!
//! Each class's `w` minimises `1/2 |w|^2 + C sum_i max(0, 1 - y_i w.x_i)^2` over the
//! features with a constant 1 appended (the bias, regularised as liblinear's `-B 1`
//! does). It is solved in the dual by coordinate descent (Hsieh et al. 2008, liblinear's
//! `-s 1`): `min 1/2 a^T (Q + D) a - sum a`, `a >= 0`, `Q_ij = y_i y_j x_i.x_j`,
//! `D_ii = 1 / (2C)`, keeping `w = sum_i a_i y_i x_i`; it stops when the projected
//! gradient's spread is below `tolerance`.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::AppearanceError;

/// How an SVM is trained.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SvmParams {
    /// The loss weight `C` (the paper's 0.001).
    pub c: f64,
    /// Stop when the projected gradient's spread is below this (liblinear's 0.1).
    pub tolerance: f64,
    /// At most this many passes over the samples.
    pub max_passes: usize,
    /// Seed of the order the samples are visited in.
    pub seed: u64,
}

impl Default for SvmParams {
    fn default() -> Self {
        Self { c: 0.001, tolerance: 0.1, max_passes: 1000, seed: 0 }
    }
}

/// One-against-the-rest linear SVMs.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSvm {
    /// Features per sample (without the bias).
    dim: usize,
    /// Per class, `dim` weights and the bias.
    weights: Vec<Vec<f32>>,
    /// Passes each class's solver made.
    pub passes: Vec<usize>,
}

impl LinearSvm {
    /// Trains one SVM per class on `features` (row-major, `labels.len()` rows) whose
    /// `labels` lie in `0..classes`.
    ///
    /// # Errors
    /// [`AppearanceError::Parameter`] when the features are not one row per label, for
    /// no samples, a label out of range or a `C` that is not positive.
    pub fn train(
        features: &[f32],
        labels: &[i64],
        classes: usize,
        params: &SvmParams,
    ) -> Result<Self, AppearanceError> {
        let n = labels.len();
        let invalid = |what, message| Err(AppearanceError::Parameter { what, message });
        if n == 0 || features.is_empty() || !features.len().is_multiple_of(n) {
            return invalid(
                "features",
                format!("{} values are not one row of equal length for each of {n} labels", features.len()),
            );
        }
        if !(params.c > 0.0 && params.c.is_finite()) {
            return invalid("C", format!("{}: a positive number expected", params.c));
        }
        if let Some(bad) = labels.iter().find(|&&l| !usize::try_from(l).is_ok_and(|l| l < classes)) {
            return invalid("labels", format!("{bad}: classes 0..{classes} expected"));
        }
        let dim = features.len() / n;
        let rows: Vec<&[f32]> = features.chunks_exact(dim).collect();
        let solved: Vec<(Vec<f32>, usize)> =
            (0..classes).into_par_iter().map(|class| solve(&rows, labels, class, params)).collect();
        let (weights, passes) = solved.into_iter().unzip();
        Ok(Self { dim, weights, passes })
    }

    /// The class whose SVM scores `x` highest.
    ///
    /// # Panics
    /// When `x` is not one row of the features it was trained on.
    #[must_use]
    pub fn predict(&self, x: &[f32]) -> usize {
        assert_eq!(x.len(), self.dim, "a row of {} features", self.dim);
        let score = |w: &[f32]| f64::from(dot(w, x)) + f64::from(w[self.dim]);
        (0..self.weights.len())
            .max_by(|&a, &b| score(&self.weights[a]).total_cmp(&score(&self.weights[b])))
            .unwrap_or(0)
    }

    /// [`LinearSvm::predict`] of every row of `features`.
    #[must_use]
    pub fn predict_all(&self, features: &[f32]) -> Vec<usize> {
        features.par_chunks_exact(self.dim).map(|x| self.predict(x)).collect()
    }
}

fn dot(w: &[f32], x: &[f32]) -> f32 {
    w.iter().zip(x).map(|(a, b)| a * b).sum()
}

/// The dual coordinate descent of one class against the rest: its weights (bias last)
/// and the passes it made.
fn solve(rows: &[&[f32]], labels: &[i64], class: usize, params: &SvmParams) -> (Vec<f32>, usize) {
    let dim = rows.first().map_or(0, |r| r.len());
    let y: Vec<f32> = labels.iter().map(|&l| if usize::try_from(l) == Ok(class) { 1.0 } else { -1.0 }).collect();
    let diagonal = 0.5 / params.c;
    // Q_ii + D_ii, with the bias feature's 1.
    let q: Vec<f64> = rows.iter().map(|x| f64::from(dot(x, x)) + 1.0 + diagonal).collect();
    let mut alpha = vec![0.0f64; rows.len()];
    let mut w = vec![0.0f32; dim + 1];
    let mut order: Vec<usize> = (0..rows.len()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed ^ class as u64);
    let mut passes = 0;
    while passes < params.max_passes {
        passes += 1;
        order.shuffle(&mut rng);
        let (mut highest, mut lowest) = (f64::NEG_INFINITY, f64::INFINITY);
        for &i in &order {
            let x = rows[i];
            let margin = f64::from(y[i]) * (f64::from(dot(&w[..dim], x)) + f64::from(w[dim]));
            let gradient = margin - 1.0 + diagonal * alpha[i];
            let projected = if alpha[i] == 0.0 { gradient.min(0.0) } else { gradient };
            highest = highest.max(projected);
            lowest = lowest.min(projected);
            if projected.abs() > 1e-12 {
                let old = alpha[i];
                alpha[i] = (old - gradient / q[i]).max(0.0);
                // The step lands in f32 weights; the change is small next to them.
                #[allow(clippy::cast_possible_truncation)]
                let step = ((alpha[i] - old) * f64::from(y[i])) as f32;
                w[..dim].iter_mut().zip(x).for_each(|(wj, xj)| *wj += step * xj);
                w[dim] += step;
            }
        }
        if highest - lowest < params.tolerance {
            break;
        }
    }
    (w, passes)
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;

    /// Three Gaussian blobs in 5 dimensions, `per` samples each.
    fn blobs(per: usize, spread: f32, seed: u64) -> (Vec<f32>, Vec<i64>) {
        let centres = [[2.0, 0.0, 0.0, 1.0, 0.0], [0.0, 2.0, 0.0, 0.0, 1.0], [0.0, 0.0, 2.0, 1.0, 1.0]];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for (label, centre) in (0i64..).zip(&centres) {
            for _ in 0..per {
                x.extend(centre.iter().map(|c| c + spread * (rng.random::<f32>() - 0.5)));
                y.push(label);
            }
        }
        (x, y)
    }

    #[test]
    fn separable_classes_are_separated_and_held_out_ones_too() {
        let (x, y) = blobs(60, 1.0, 1);
        let svm = LinearSvm::train(&x, &y, 3, &SvmParams { c: 1.0, ..SvmParams::default() }).unwrap();
        let wrong = svm.predict_all(&x).iter().zip(&y).filter(|(p, t)| i64::try_from(**p).ok() != Some(**t)).count();
        assert_eq!(wrong, 0);
        assert!(svm.passes.iter().all(|&p| p < 1000), "converged: {:?}", svm.passes);
        let (x, y) = blobs(30, 1.0, 2);
        let wrong = svm.predict_all(&x).iter().zip(&y).filter(|(p, t)| i64::try_from(**p).ok() != Some(**t)).count();
        assert_eq!(wrong, 0, "fresh samples of the same blobs");
    }

    #[test]
    fn the_dual_solution_meets_its_optimality_conditions() {
        // At the optimum, w = C' sum_i max(0, 1 - y_i w.x_i) y_i x_i with C' = 2C (the
        // gradient of the primal vanishes): check it for class 0 on overlapping blobs.
        let (x, y) = blobs(40, 3.0, 3);
        let params = SvmParams { c: 0.05, tolerance: 1e-4, ..SvmParams::default() };
        let rows: Vec<&[f32]> = x.chunks_exact(5).collect();
        let (w, _) = solve(&rows, &y, 0, &params);
        let mut implied = [0.0f64; 6];
        for (r, &l) in rows.iter().zip(&y) {
            let t = if l == 0 { 1.0 } else { -1.0 };
            let margin = t * (f64::from(dot(&w[..5], r)) + f64::from(w[5]));
            let loss = (1.0 - margin).max(0.0);
            for (j, v) in r.iter().chain(std::iter::once(&1.0)).enumerate() {
                implied[j] += 2.0 * params.c * loss * t * f64::from(*v);
            }
        }
        for (j, (a, b)) in w.iter().zip(implied).enumerate() {
            assert!((f64::from(*a) - b).abs() < 1e-3, "weight {j}: {a} vs {b}");
        }
    }

    #[test]
    fn bad_training_input_is_refused() {
        let (x, y) = blobs(5, 1.0, 4);
        assert!(LinearSvm::train(&x[..x.len() - 1], &y, 3, &SvmParams::default()).is_err());
        assert!(LinearSvm::train(&x, &y, 2, &SvmParams::default()).is_err(), "label 2 of 2 classes");
        assert!(LinearSvm::train(&x, &y, 3, &SvmParams { c: 0.0, ..SvmParams::default() }).is_err());
        assert!(LinearSvm::train(&[], &[], 3, &SvmParams::default()).is_err());
    }
}
