//! Appearance priors on correspondences (paper eq. 7-8).

use crate::error::RegistrationError;

/// Per-point class probabilities (N×C, row-major), e.g. from the patch CNN.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassProbabilities {
    classes: usize,
    values: Vec<f64>,
}

impl ClassProbabilities {
    /// Wraps `values` (one row of `classes` entries per point), normalising each row to
    /// sum to 1.
    ///
    /// # Errors
    /// [`RegistrationError::ProbabilityRows`] naming `what` for no classes or a length
    /// that is not a multiple of `classes`; [`RegistrationError::InvalidProbabilities`]
    /// for a row that is negative, not finite or sums to zero.
    pub fn new(classes: usize, mut values: Vec<f64>, what: &'static str) -> Result<Self, RegistrationError> {
        if classes == 0 || !values.len().is_multiple_of(classes) {
            return Err(RegistrationError::ProbabilityRows { what, classes, got: values.len() });
        }
        for (index, row) in values.chunks_exact_mut(classes).enumerate() {
            if row.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(RegistrationError::InvalidProbabilities {
                    what,
                    index,
                    reason: "entries must be finite and non-negative",
                });
            }
            let sum: f64 = row.iter().sum();
            if sum <= 0.0 {
                return Err(RegistrationError::InvalidProbabilities { what, index, reason: "entries sum to zero" });
            }
            for v in row.iter_mut() {
                *v /= sum;
            }
        }
        Ok(Self { classes, values })
    }

    /// Number of classes C.
    #[must_use]
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.values.len() / self.classes
    }

    /// Whether there are no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The distribution of point `i`.
    #[must_use]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.classes..(i + 1) * self.classes]
    }

    /// The label histogram of the whole cloud: the mean of its points' distributions.
    #[must_use]
    pub fn histogram(&self) -> Vec<f64> {
        let mut sum = vec![0.0; self.classes];
        for row in self.values.chunks_exact(self.classes) {
            sum.iter_mut().zip(row).for_each(|(s, v)| *s += v);
        }
        let n = self.len().max(1) as f64;
        sum.iter().map(|s| s / n).collect()
    }
}

/// The chi-squared distance `1/2 sum_c (p_c - q_c)^2 / (p_c + q_c)` of two label
/// histograms, in [0, 1] for distributions: the appearance metric by which the authors'
/// code filtered demos before registering them.
#[must_use]
pub fn chi_squared(p: &[f64], q: &[f64]) -> f64 {
    0.5 * p.iter().zip(q).filter(|(a, b)| *a + *b > 0.0).map(|(a, b)| (a - b).powi(2) / (a + b)).sum::<f64>()
}

/// How label distributions are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Similarity {
    /// Histogram intersection `s = sum_c min(p_c, q_c)` (paper eq. 8); dissimilarity
    /// `1 - s` in [0, 1].
    #[default]
    HistogramIntersection,
    /// Symmetric Kullback-Leibler divergence `(KL(p|q) + KL(q|p)) / 2`, with
    /// probabilities floored at 1e-6 (what the reference code used).
    SymmetricKl,
}

/// Floor on probabilities inside the logarithms of the KL divergence.
const KL_FLOOR: f64 = 1e-6;

impl Similarity {
    /// Dissimilarity `delta(p, q) >= 0`, zero for identical distributions.
    #[must_use]
    pub fn dissimilarity(self, p: &[f64], q: &[f64]) -> f64 {
        match self {
            Self::HistogramIntersection => 1.0 - p.iter().zip(q).map(|(a, b)| a.min(*b)).sum::<f64>(),
            Self::SymmetricKl => {
                let kl: f64 = p
                    .iter()
                    .zip(q)
                    .map(|(&a, &b)| {
                        let (a, b) = (a.max(KL_FLOOR), b.max(KL_FLOOR));
                        (a - b) * (a / b).ln()
                    })
                    .sum();
                0.5 * kl
            }
        }
    }
}

/// The label dissimilarity `delta_ij` of every source/target pair (N×M row-major).
///
/// # Errors
/// [`RegistrationError::ClassCountMismatch`] when the two sets use different classes.
pub fn dissimilarity_matrix(
    source: &ClassProbabilities,
    target: &ClassProbabilities,
    similarity: Similarity,
) -> Result<Vec<f64>, RegistrationError> {
    if source.classes() != target.classes() {
        return Err(RegistrationError::ClassCountMismatch {
            source_classes: source.classes(),
            target_classes: target.classes(),
        });
    }
    let (n, m) = (source.len(), target.len());
    let mut out = Vec::with_capacity(n * m);
    for i in 0..n {
        let p = source.row(i);
        out.extend((0..m).map(|j| similarity.dissimilarity(p, target.row(j))));
    }
    Ok(out)
}

/// The prior of paper eq. 7, `pi_ij ∝ exp(beta s_ij)`, taken as
/// `exp(-beta delta_ij)`: the proportionality constant is chosen so that identical
/// label distributions leave a correspondence unchanged (`pi = 1`), and a prior that
/// carries no information reduces TPS-RPM to its plain form.
#[must_use]
pub fn prior_matrix(dissimilarity: &[f64], beta: f64) -> Vec<f64> {
    dissimilarity.iter().map(|d| (-beta * d).exp()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cloud_s_histogram_is_its_mean_distribution_and_chi_squared_runs_from_0_to_1() {
        let labels = ClassProbabilities::new(2, vec![1.0, 0.0, 1.0, 3.0, 0.0, 2.0], "labels").unwrap();
        let h = labels.histogram();
        assert!((h[0] - 1.25 / 3.0).abs() < 1e-12 && (h[1] - 1.75 / 3.0).abs() < 1e-12, "{h:?}");
        assert!(chi_squared(&h, &h).abs() < 1e-15);
        assert!((chi_squared(&[1.0, 0.0], &[0.0, 1.0]) - 1.0).abs() < 1e-12);
        // Half of 0.25^2 / 0.75 + 0.25^2 / 1.25; the empty class adds nothing.
        let expected = 0.5 * (0.0625 / 0.75 + 0.0625 / 1.25);
        assert!((chi_squared(&[0.5, 0.5, 0.0], &[0.25, 0.75, 0.0]) - expected).abs() < 1e-12);
    }

    #[test]
    fn probabilities_that_are_not_whole_rows_are_refused_naming_the_cloud() {
        let err = ClassProbabilities::new(3, vec![0.5; 10], "demo").unwrap_err();
        assert_eq!(err, RegistrationError::ProbabilityRows { what: "demo", classes: 3, got: 10 });
        assert_eq!(
            err.to_string(),
            "demo probabilities: 10 values; a multiple of 3 values expected (one row of 3 per point)"
        );
        let err = ClassProbabilities::new(0, Vec::new(), "scene").unwrap_err();
        assert_eq!(err.to_string(), "scene probabilities: 0 classes; at least 1 expected");
    }
}
