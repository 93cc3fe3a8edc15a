//! Soft correspondences of TPS-RPM (paper eq. 4-5): the affinity matrix and its
//! Sinkhorn normalisation with an outlier row and column. The affinity is rapprentice's
//! `exp(-|f(x_i) - y_j| / r)`, of the distance over a radius `r`, in place of eq. 5's
//! `exp(-|f(x_i) - y_j|^2 / T)` of the squared distance over a temperature. Generic over the float type:
//! `f64` in the exact registration, `f32` in the screening pass of ranking.

use crate::kernel::{Columns, Point};
use faer::linalg::matmul::matmul;
use faer::{Accum, ColMut, ColRef, Mat, MatRef, Par};

use crate::real::{Real, combine, sum};

/// The outlier model of the normalisation (the padding of the N×M matrix).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlierModel {
    /// Affinity `p` of every point to the outlier bin.
    pub prior: f64,
    /// Fraction of points expected to be outliers: the outlier row's target is
    /// `M * fraction`, the outlier column's `N * fraction`.
    pub fraction: f64,
}

impl Default for OutlierModel {
    /// rapprentice / rll-lfd: `p = 0.1`, fraction 0.2.
    fn default() -> Self {
        Self { prior: 0.1, fraction: 0.2 }
    }
}

/// Scaling vectors of the normalisation, reused across annealing iterations.
#[derive(Debug, Clone, Default)]
pub struct Sinkhorn<T> {
    row_scale: Vec<T>,
    col_scale: Vec<T>,
}

impl<T: Real> Sinkhorn<T> {
    /// Normalises the N×M row-major affinity `prob` in place into the inlier block of a
    /// doubly-stochastic-with-outliers matrix: pads it to (N+1)×(M+1) with `p` in the
    /// outlier row and column and `p sqrt(N M)` in the corner, then alternates column
    /// and row scaling `iterations` times, rows last (so rows meet their targets
    /// exactly). Row targets are 1 (outlier row `M * fraction`), column targets 1
    /// (outlier column `N * fraction`). The two totals differ when N ≠ M, and then the
    /// columns settle at their targets times `(N + M f) / (M + N f)`.
    ///
    /// With `warm_start` the row scaling of the previous call (on a matrix of the same
    /// shape) is the starting point, which converges in fewer iterations when the
    /// affinities change little between calls, as between annealing steps. An empty
    /// matrix (N or M zero) is left as it is.
    ///
    /// # Panics
    /// When `prob` does not hold N×M entries.
    pub fn normalize(
        &mut self,
        prob: &mut [T],
        n: usize,
        m: usize,
        outlier: &OutlierModel,
        iterations: usize,
        warm_start: bool,
    ) {
        assert_eq!(prob.len(), n * m, "an N×M affinity matrix expected");
        if n == 0 || m == 0 {
            return;
        }
        let p = T::from_f64(outlier.prior);
        let corner = T::from_f64(outlier.prior * ((n * m) as f64).sqrt());
        let row_target_out = T::from_f64(m as f64 * outlier.fraction);
        let col_target_out = T::from_f64(n as f64 * outlier.fraction);
        if !(warm_start && self.row_scale.len() == n + 1 && self.col_scale.len() == m + 1) {
            self.row_scale.clear();
            self.row_scale.resize(n + 1, T::ONE);
            self.col_scale.clear();
            self.col_scale.resize(m + 1, T::ZERO);
        }
        let r = &mut self.row_scale;
        let c = &mut self.col_scale;
        // P (N×M row-major) is P^T column-major: `r^T P` sums its columns, `P c` is a
        // matrix-vector product with its transpose.
        let pt = MatRef::from_column_major_slice(prob, m, n);
        for _ in 0..iterations {
            // One iteration is homogeneous in r (r -> s r gives c -> c / s and the same
            // matrix). When N != M the targets are inconsistent and r drifts by a constant
            // factor per iteration; rescaling keeps long runs finite.
            let r_max = r.iter().fold(T::ZERO, |a, &b| if b > a { b } else { a });
            if r_max > T::ZERO {
                let inv = T::ONE / r_max;
                for v in r.iter_mut() {
                    *v *= inv;
                }
            }
            // c = b / (r^T P)
            let (c_in, c_out) = c.split_at_mut(m);
            let (r_in, r_out) = r.split_at_mut(n);
            let r_out = r_out[0];
            combine(prob, r_in, c_in);
            for cj in c_in.iter_mut() {
                *cj = T::ONE / (*cj + r_out * p);
            }
            c_out[0] = col_target_out / (sum(r_in) * p + r_out * corner);
            // r = a / (P c)
            let c_out = c_out[0];
            let (r_in, r_out) = r.split_at_mut(n);
            matmul(
                ColMut::from_slice_mut(r_in).as_mat_mut(),
                Accum::Replace,
                pt.transpose(),
                ColRef::from_slice(c_in).as_mat(),
                T::ONE,
                Par::Seq,
            );
            for ri in r_in.iter_mut() {
                *ri = T::ONE / (*ri + p * c_out);
            }
            r_out[0] = row_target_out / (p * sum(c_in) + corner * c_out);
        }
        let c_in = &c[..m];
        for (row, &ri) in prob.chunks_exact_mut(m).zip(r.iter()) {
            for (pij, &cj) in row.iter_mut().zip(c_in) {
                *pij = *pij * ri * cj;
            }
        }
    }

    /// Mass of each point in the outlier column after [`Self::normalize`]:
    /// `r_i p c_out`.
    #[must_use]
    pub fn outlier_column(&self, outlier: &OutlierModel) -> Vec<f64> {
        let n = self.row_scale.len().saturating_sub(1);
        let c_out = self.col_scale.last().map_or(0.0, |c| c.to_f64());
        self.row_scale[..n].iter().map(|ri| ri.to_f64() * outlier.prior * c_out).collect()
    }

    /// Mass of each point in the outlier row after [`Self::normalize`]:
    /// `r_out p c_j`.
    #[must_use]
    pub fn outlier_row(&self, outlier: &OutlierModel) -> Vec<f64> {
        let m = self.col_scale.len().saturating_sub(1);
        let r_out = self.row_scale.last().map_or(0.0, |r| r.to_f64());
        self.col_scale[..m].iter().map(|cj| r_out * outlier.prior * cj.to_f64()).collect()
    }
}

/// Affinities of the bidirectional variant:
/// `exp(-(|f(x_i) - y_j| + |x_i - g(y_j)|) / (2 r))`, times the prior where given.
/// `prob` is N×M row-major.
pub(crate) fn fill_bidirectional<T: Real>(
    prob: &mut [T],
    x: &Columns<T>,
    x_warped: &Columns<T>,
    y: &Columns<T>,
    y_warped: &Columns<T>,
    radius: f64,
    prior: Option<&[T]>,
) {
    let m = y.len();
    let scale = T::from_f64(-0.5 / radius);
    // Each row is computed over the padded columns, then copied (times the prior).
    let mut padded = vec![T::ZERO; y.x.len()];
    for (i, row) in prob.chunks_exact_mut(m).enumerate() {
        let (a0, a1, a2) = (x_warped.x[i], x_warped.y[i], x_warped.z[i]);
        let (b0, b1, b2) = (x.x[i], x.y[i], x.z[i]);
        let cols = y.x.iter().zip(&y.y).zip(&y.z);
        let cols_w = y_warped.x.iter().zip(&y_warped.y).zip(&y_warped.z);
        for ((out, ((&y0, &y1), &y2)), ((&w0, &w1), &w2)) in padded.iter_mut().zip(cols).zip(cols_w) {
            let fwd = squared_norm(a0 - y0, a1 - y1, a2 - y2).sqrt();
            let inv = squared_norm(b0 - w0, b1 - w1, b2 - w2).sqrt();
            *out = ((fwd + inv) * scale).exp_nonpositive();
        }
        finish_row(row, &padded, prior.map(|p| &p[i * m..(i + 1) * m]));
    }
}

/// Affinities of the one-way variant: `exp(-|f(x_i) - y_j| / r)`, times the prior.
pub(crate) fn fill_forward<T: Real>(
    prob: &mut [T],
    x_warped: &Columns<T>,
    y: &Columns<T>,
    radius: f64,
    prior: Option<&[T]>,
) {
    let m = y.len();
    let scale = T::from_f64(-1.0 / radius);
    let mut padded = vec![T::ZERO; y.x.len()];
    for (i, row) in prob.chunks_exact_mut(m).enumerate() {
        let (a0, a1, a2) = (x_warped.x[i], x_warped.y[i], x_warped.z[i]);
        let cols = y.x.iter().zip(&y.y).zip(&y.z);
        for (out, ((&y0, &y1), &y2)) in padded.iter_mut().zip(cols) {
            let fwd = squared_norm(a0 - y0, a1 - y1, a2 - y2).sqrt();
            *out = (fwd * scale).exp_nonpositive();
        }
        finish_row(row, &padded, prior.map(|p| &p[i * m..(i + 1) * m]));
    }
}

#[inline]
fn squared_norm<T: Real>(d0: T, d1: T, d2: T) -> T {
    d0.mul_add(d0, d1.mul_add(d1, d2 * d2))
}

/// Copies the affinities of one row from the padded row they were computed in, with
/// paper eq. 7 (`m_ij <- pi_ij m_ij` before normalisation) where a prior is given.
fn finish_row<T: Real>(row: &mut [T], padded: &[T], prior: Option<&[T]>) {
    let padded = &padded[..row.len()];
    match prior {
        Some(prior) => {
            for ((out, &v), &pi) in row.iter_mut().zip(padded).zip(prior) {
                *out = v * pi;
            }
        }
        None => row.copy_from_slice(padded),
    }
}

/// Points with a leading column of ones, `[1, x, y, z]` (N×4), the right-hand side
/// of the target computation below.
pub(crate) fn homogeneous<T: Real>(points: &[Point]) -> Mat<T> {
    Mat::from_fn(points.len(), 4, |i, k| if k == 0 { T::ONE } else { T::from_f64(points[i][k - 1]) })
}

/// Fit targets of paper eq. 6 for the rows of the N×M row-major `m_nm`, every entry
/// raised by `floor` (as rapprentice does, so that no weight is zero):
/// `w_i = sum_j m_ij`, `ybar_i = sum_j m_ij y_j / w_i`. `y1` is `[1, y]` (M×4).
pub(crate) fn row_targets<T: Real>(m_nm: &[T], y1: &Mat<T>, floor: f64, weights: &mut [f64], targets: &mut [Point]) {
    let (n, m) = (weights.len(), y1.nrows());
    let sums = weighted_sums(MatRef::from_column_major_slice(m_nm, m, n).transpose(), y1);
    finish_targets(&sums, y1, floor, weights, targets);
}

/// Fit targets of the backward map (columns of `m_nm`): `w_j = sum_i m_ij`,
/// `xbar_j = sum_i m_ij x_i / w_j`. `x1` is `[1, x]` (N×4).
pub(crate) fn column_targets<T: Real>(m_nm: &[T], x1: &Mat<T>, floor: f64, weights: &mut [f64], targets: &mut [Point]) {
    let (n, m) = (x1.nrows(), weights.len());
    let sums = weighted_sums(MatRef::from_column_major_slice(m_nm, m, n), x1);
    finish_targets(&sums, x1, floor, weights, targets);
}

fn weighted_sums<T: Real>(corr: MatRef<'_, T>, points1: &Mat<T>) -> Mat<T> {
    let mut sums = Mat::<T>::zeros(corr.nrows(), 4);
    matmul(sums.as_mut(), Accum::Replace, corr, points1.as_ref(), T::ONE, Par::Seq);
    sums
}

fn finish_targets<T: Real>(sums: &Mat<T>, points1: &Mat<T>, floor: f64, weights: &mut [f64], targets: &mut [Point]) {
    // The floor adds `floor * count` to every weight and `floor * sum(points)` to every
    // weighted sum.
    let count = points1.nrows() as f64;
    let total = [1, 2, 3].map(|k| (0..points1.nrows()).map(|j| points1[(j, k)].to_f64()).sum::<f64>());
    for (i, (w, t)) in weights.iter_mut().zip(targets.iter_mut()).enumerate() {
        *w = sums[(i, 0)].to_f64() + floor * count;
        *t = [0, 1, 2].map(|k| (sums[(i, k + 1)].to_f64() + floor * total[k]) / *w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::distance;

    fn points(count: usize, stretch: f64) -> Vec<Point> {
        (0..count).map(|i| [i as f64 * 0.1 * stretch, (i as f64 * stretch).sin(), 0.2]).collect()
    }

    #[test]
    fn affinities_match_their_formula_for_any_row_length() {
        let radius = 0.3;
        // Row lengths below, at and past the padding of the columns.
        for (n, m) in [(3, 1), (4, 7), (5, 32), (2, 33), (3, 70)] {
            let (x, xw, y, yw) = (points(n, 1.0), points(n, 1.3), points(m, 0.7), points(m, 0.9));
            let prior: Vec<f64> = (0..n * m).map(|k| 0.5 + (k % 3) as f64 * 0.2).collect();
            let cols = |p: &[Point]| Columns::<f64>::from_points(p);
            let mut both = vec![f64::NAN; n * m];
            fill_bidirectional(&mut both, &cols(&x), &cols(&xw), &cols(&y), &cols(&yw), radius, Some(&prior));
            let mut forward = vec![f64::NAN; n * m];
            fill_forward(&mut forward, &cols(&xw), &cols(&y), radius, None);
            for i in 0..n {
                for j in 0..m {
                    let k = i * m + j;
                    let expected =
                        (-(distance(&xw[i], &y[j]) + distance(&x[i], &yw[j])) / (2.0 * radius)).exp() * prior[k];
                    assert!(
                        (both[k] - expected).abs() <= 1e-14 * expected,
                        "{n}x{m} ({i}, {j}): {} vs {expected}",
                        both[k]
                    );
                    let expected = (-distance(&xw[i], &y[j]) / radius).exp();
                    assert!((forward[k] - expected).abs() <= 1e-14 * expected, "{n}x{m} ({i}, {j}) one-way");
                }
            }
        }
    }

    #[test]
    fn an_empty_matrix_normalises_to_itself_and_a_misshapen_one_is_refused() {
        let mut sinkhorn = Sinkhorn::<f64>::default();
        for (n, m) in [(0, 5), (5, 0), (0, 0)] {
            let mut empty: Vec<f64> = Vec::new();
            sinkhorn.normalize(&mut empty, n, m, &OutlierModel::default(), 10, false);
            assert!(empty.is_empty());
        }
        let misshapen = std::panic::catch_unwind(|| {
            let mut prob = vec![1.0; 5];
            Sinkhorn::<f64>::default().normalize(&mut prob, 2, 3, &OutlierModel::default(), 10, false);
        });
        assert!(misshapen.is_err());
    }
}
