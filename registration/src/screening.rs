//! The cheap first pass of demo ranking: TPS-RPM whose fits reuse factorisations made
//! once per point set.
//!
//! With unit weights the system matrix of a fit is `K^22 + lambda I` for a fixed
//! annealing schedule. One tridiagonal form `K^22 = Q T Q^T` per point set serves every
//! level: `(K^22 + lambda I)^-1 = Q (T + lambda I)^-1 Q^T`, a tridiagonal solve between
//! two products with `Q`; the dense system of the side conditions is computed once per
//! level. The weights of paper eq. 6 enter through the majorisation
//! `w |f - ybar|^2 <= |f - (w ybar + (1 - w) f_prev)|^2 + const` (for `w <= 1`): an
//! unweighted fit to the blended targets never increases the weighted objective, so
//! two such steps per annealing level stand in for the weighted fit.

use faer::Mat;
use nalgebra::DMatrix;

use crate::error::RegistrationError;
use crate::fit::{Regularization, TpsBasis};
use crate::kernel::Point;
use crate::linalg::{ldlt_tridiagonal, matmul, matmul32, solve_small, solve_tridiagonal, tridiagonalize};
use crate::real::{axpy, dot};

/// Precomputed factorisations of one point set for one annealing schedule.
#[derive(Debug, Clone)]
pub struct Screening {
    levels: Vec<Level>,
    /// `Q` of the tridiagonal form `K^22 = Q T Q^T`, in `f32`: the screening pass
    /// streams it twice per fit, and half the bytes is what counts once a library of
    /// them no longer fits in cache.
    q: Mat<f32>,
    /// The penalty on the linear part the levels were built for.
    rot: [f64; 3],
}

#[derive(Debug, Clone)]
struct Level {
    bend: f64,
    /// `T + lambda I = L D L^T`: the subdiagonal of `L`.
    l: Vec<f64>,
    /// ... and `1 / D`.
    inv_d: Vec<f64>,
    /// `(K^22 + lambda I)^-1 G^_2`.
    f: Mat<f64>,
    /// Inverse of the dense system in `[d; nu]`.
    small_inv: DMatrix<f64>,
}

/// The unknowns of one fit.
#[derive(Debug, Clone)]
pub(crate) struct ScreenedFit {
    /// `z` with `a = Q_2 z`.
    pub z: Mat<f64>,
}

impl Screening {
    /// Factorises `basis` for the bending coefficients `bends` and penalty `rot`.
    ///
    /// # Errors
    /// [`RegistrationError::Undetermined`] when the side conditions cannot be solved.
    pub fn new(basis: &TpsBasis, bends: &[f64], rot: [f64; 3]) -> Result<Self, RegistrationError> {
        let r = basis.affine_rank();
        let m = basis.len() - r;
        let (q, diag, offdiag) = tridiagonalize(basis.k_hat().submatrix(r, r, m, m));
        // W = Q^T G^_2, shared by every level's F = Q (T + lambda)^-1 W.
        let mut w = Mat::<f64>::zeros(m, r);
        matmul(w.as_mut(), q.transpose(), basis.g_hat().submatrix(r, 0, m, r), 1.0, false);
        let levels = bends
            .iter()
            .map(|&bend| {
                let reg = Regularization { bend, rot };
                let (l, inv_d) =
                    ldlt_tridiagonal(&diag, &offdiag, bend).ok_or(RegistrationError::InvalidParameter {
                        name: "bend",
                        value: bend,
                        expected: "a value for which the regularised kernel is positive definite",
                    })?;
                let mut tw = w.clone();
                for j in 0..r {
                    solve_tridiagonal(&l, &inv_d, tw.col_as_slice_mut(j));
                }
                let mut f = Mat::<f64>::zeros(m, r);
                matmul(f.as_mut(), q.as_ref(), tw.as_ref(), 1.0, false);
                // [0 | F] in the layout that `small_system` expects: columns 3.. hold F.
                let mut zf = Mat::<f64>::zeros(m, 3 + r);
                zf.submatrix_mut(0, 3, m, r).copy_from(&f);
                let mut a12_zf = Mat::<f64>::zeros(r, 3 + r);
                matmul(a12_zf.as_mut(), basis.k_hat().submatrix(0, r, r, m), zf.as_ref(), 1.0, false);
                let (lhs, _) = basis.small_system(&reg, &a12_zf, basis.g_hat(), &Mat::zeros(r, 3));
                let small_inv = solve_small(&lhs, &DMatrix::identity(r + 4, r + 4), 1e-13)
                    .ok_or(RegistrationError::Undetermined { rank: r, needed: 4 })?;
                Ok(Level { bend, l, inv_d, f, small_inv })
            })
            .collect::<Result<Vec<_>, RegistrationError>>()?;
        let q = Mat::from_fn(m, m, |i, j| q[(i, j)] as f32);
        Ok(Self { levels, q, rot })
    }

    /// Whether these factorisations are those of the schedule `bends` and penalty `rot`.
    #[must_use]
    pub fn is_built_for(&self, bends: &[f64], rot: [f64; 3]) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        self.levels.len() == bends.len()
            && self.levels.iter().zip(bends).all(|(l, &b)| close(l.bend, b))
            && self.rot.iter().zip(rot).all(|(&a, b)| close(a, b))
    }

    /// The unweighted fit at `level` to targets `t` (N×3); writes `f(x_i)` to `warped`.
    pub(crate) fn fit(&self, basis: &TpsBasis, level: usize, t: &Mat<f64>, warped: &mut [Point]) -> ScreenedFit {
        // Every product here has a side of at most 4 (the affine rank) or 3 (the axes):
        // plain dot products and axpys over contiguous columns beat general matrix
        // multiplication at these shapes.
        let lv = &self.levels[level];
        let n = basis.len();
        let r = basis.affine_rank();
        let m = n - r;
        let mut t_hat = t.clone();
        basis.q().apply_qt(&mut t_hat);
        // z0 = Q (T + lambda I)^-1 Q^T t^_2.
        let t32 = Mat::from_fn(m, 3, |i, j| t_hat[(r + i, j)] as f32);
        let mut y32 = Mat::<f32>::zeros(m, 3);
        matmul32(y32.as_mut(), self.q.transpose(), t32.as_ref());
        let mut y = Mat::from_fn(m, 3, |i, j| f64::from(y32[(i, j)]));
        for j in 0..3 {
            solve_tridiagonal(&lv.l, &lv.inv_d, y.col_as_slice_mut(j));
        }
        let y32 = Mat::from_fn(m, 3, |i, j| y[(i, j)] as f32);
        let mut z32 = Mat::<f32>::zeros(m, 3);
        matmul32(z32.as_mut(), self.q.as_ref(), y32.as_ref());
        let mut z = Mat::from_fn(m, 3, |i, j| f64::from(z32[(i, j)]));
        // The right-hand side [t^_1 - K^12 z0; 0; diag(rot)] of the dense system; K^ is
        // symmetric, so row i of K^12 is column i of K^ below row r.
        let mut rhs = [[0.0; 3]; 8];
        for (i, row) in rhs.iter_mut().enumerate().take(r) {
            let k_col = &basis.k_hat().col_as_slice(i)[r..];
            for (j, v) in row.iter_mut().enumerate() {
                *v = t_hat[(i, j)] - dot(k_col, z.col_as_slice(j));
            }
        }
        for k in 0..3 {
            rhs[r + 1 + k][k] = self.rot[k];
        }
        // [d; nu] = small_inv rhs; only nu (rows 4..4+r) is needed.
        let mut nu = [[0.0; 3]; 4];
        for (l, row) in nu.iter_mut().enumerate().take(r) {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..r + 4).map(|k| lv.small_inv[(4 + l, k)] * rhs[k][j]).sum();
            }
        }
        for j in 0..3 {
            for (l, row) in nu.iter().enumerate().take(r) {
                axpy(row[j], lv.f.col_as_slice(l), z.col_as_slice_mut(j));
            }
        }
        let mut a = Mat::<f64>::zeros(n, 3);
        a.submatrix_mut(r, 0, m, 3).copy_from(&z);
        basis.q().apply_q(&mut a);
        // f(x_i) = t_i + r_i with the residual r = G nu - lambda a (unit weights).
        let mut fx = t.clone();
        for j in 0..3 {
            axpy(-lv.bend, a.col_as_slice(j), fx.col_as_slice_mut(j));
            for (l, row) in nu.iter().enumerate().take(r) {
                axpy(row[j], basis.g().col_as_slice(l), fx.col_as_slice_mut(j));
            }
        }
        for (i, w) in warped.iter_mut().enumerate() {
            *w = [fx[(i, 0)], fx[(i, 1)], fx[(i, 2)]];
        }
        ScreenedFit { z }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screening_fit_matches_the_exact_unweighted_fit() {
        for flat in [false, true] {
            let n = 40;
            let x: Vec<Point> = (0..n)
                .map(|i| {
                    let t = i as f64 * 0.37;
                    [t.sin(), (1.3 * t).cos(), if flat { 0.2 } else { (0.7 * t).sin() * 0.3 }]
                })
                .collect();
            let y: Vec<Point> = x.iter().map(|p| [p[0] + 0.1 * p[1] * p[1], p[1] - 0.05, p[2] + 0.02 * p[0]]).collect();
            let basis = TpsBasis::new(&x, "x").expect("basis");
            let rot = [1e-4, 1e-4, 1e-1];
            let bends = [0.1, 0.01];
            let screening = Screening::new(&basis, &bends, rot).expect("screening");
            let t = Mat::from_fn(n, 3, |i, j| y[i][j]);
            for (level, &bend) in bends.iter().enumerate() {
                let mut warped = vec![[0.0; 3]; n];
                let fast = screening.fit(&basis, level, &t, &mut warped);
                let exact = basis
                    .solve(t.clone(), None, &Regularization { bend, rot }, &mut crate::fit::Workspace::default())
                    .expect("exact");
                let mut direct = vec![[0.0; 3]; n];
                basis.eval_at_points(&exact, &mut direct);
                for i in 0..n {
                    for k in 0..3 {
                        assert!(
                            (warped[i][k] - direct[i][k]).abs() < 1e-4,
                            "flat {flat} level {level}: f(x_{i})[{k}] {} vs {}",
                            warped[i][k],
                            direct[i][k]
                        );
                    }
                }
                let (b_fast, b_exact) = (basis.bending(&fast.z), basis.bending(&exact.z));
                assert!((b_fast - b_exact).abs() < 1e-3 * b_exact.max(1e-3), "bending {b_fast} vs {b_exact}");
            }
        }
    }
}
