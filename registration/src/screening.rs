//! The cheap first pass of demo ranking: TPS-RPM whose fits reuse factorisations made
//! once per point set.
//!
//! With unit weights the system matrix of a fit is `K^22 + lambda I` for a fixed
//! annealing schedule. One tridiagonal form `K^22 = Q T Q^T` per point set serves every
//! level: `(K^22 + lambda I)^-1 = Q (T + lambda I)^-1 Q^T`, a tridiagonal solve between
//! two products with `Q` (merged with the affine QR's `Q_2`, see [`Screening`]); the
//! dense system of the side conditions is computed once per level. The weights of
//! paper eq. 6 enter through the majorisation
//! `w |f - ybar|^2 <= |f - (w ybar + (1 - w) f_prev)|^2 + const` (for `w <= 1`): an
//! unweighted fit to the blended targets never increases the weighted objective, so
//! two such steps per annealing level stand in for the weighted fit. Weights above 1
//! are taken as 1: they arise for the backward map when the source has more points than
//! the target (its column sums settle at `(N + M f) / (M + N f)`, see
//! [`crate::correspondence::Sinkhorn::normalize`]), so the screening `g` is then a
//! little stiffer than the exact one. Screening only chooses which sources the exact
//! pass ranks, and the exact pass uses the weights as they are.

use faer::Mat;
use nalgebra::DMatrix;

use crate::error::RegistrationError;
use crate::fit::{Regularization, TpsBasis};
use crate::kernel::Point;
use crate::linalg::{ldlt_tridiagonal, matmul, solve_small, solve_tridiagonal, solve_tridiagonal3, tridiagonalize};
use crate::real::{Panels, axpy};

/// Precomputed factorisations of one point set for one annealing schedule.
///
/// With `Q_2` the columns of the affine QR that span the kernel's part (`a = Q_2 z`)
/// and `K^22 = Q T Q^T`, a fit works in `y`-coordinates `Q^T z` throughout:
/// `P = Q_2 Q` takes the targets there (`P^T t`) and brings the coefficients back
/// (`a = P y`), and every other product has a side of the affine rank.
#[derive(Debug, Clone)]
pub struct Screening {
    levels: Vec<Level>,
    /// `[P^T; Q_1^T]` ((M+r)×N) and `[P; K^12 Q]` ((N+r)×M), `P = Q_2 Q`, in `f32`:
    /// the screening pass streams each once per fit, and half the bytes is what counts
    /// once a library of them no longer fits in cache. Both products run as sums of
    /// columns (multiply-adds, no reductions), so each has its own layout; the `r`
    /// rows below `P^T` and `P` give `t^_1 = Q_1^T t` and `K^12 z0 = (K^12 Q) y` in the
    /// same passes.
    pt_q1t: Panels<f32>,
    p_k12q: Panels<f32>,
    /// The affine rank `r`.
    rank: usize,
    /// Diagonal and subdiagonal of `T`, for the bending cost `u^T T u`.
    diag: Vec<f64>,
    offdiag: Vec<f64>,
    /// The penalty on the linear part the levels were built for.
    rot: [f64; 3],
    /// Points of the cloud whose basis they factorise.
    points: usize,
}

#[derive(Debug, Clone)]
struct Level {
    bend: f64,
    /// `T + lambda I = L D L^T`: the subdiagonal of `L`.
    l: Vec<f64>,
    /// ... and `1 / D`.
    inv_d: Vec<f64>,
    /// `(T + lambda I)^-1 Q^T G^_2` (M×r): `Q^T z = y + W nu`.
    w: Mat<f64>,
    /// `G - lambda P W` (N×r): `f(x_i) = t_i - lambda (P y)_i + (H nu)_i`.
    h: Mat<f64>,
    /// The rows of the dense system's inverse that give `nu` (r×(r+4)).
    nu_rows: DMatrix<f64>,
}

/// The buffers of one side's screening fits, and the unknowns of its last fit.
#[derive(Debug, Clone, Default)]
pub(crate) struct ScreeningWork {
    /// The targets of the next fit, one column per axis.
    pub targets: [Vec<f64>; 3],
    targets32: [Vec<f32>; 3],
    /// `y = (T + lambda I)^-1 P^T t`.
    y: [Vec<f64>; 3],
    y32: [Vec<f32>; 3],
    /// `P y`, then `(K^12 Q) y`.
    py: [Vec<f32>; 3],
    /// `f(x_i)`, one column per axis.
    warped: [Vec<f64>; 3],
    /// `nu` by row (affine index) and axis.
    nu: [[f64; 3]; 4],
    /// The level of the last fit, `None` before the first.
    level: Option<usize>,
}

impl ScreeningWork {
    /// Buffers for a basis of `n` points.
    pub fn new(n: usize) -> Self {
        let mut work = Self::default();
        for t in &mut work.targets {
            t.resize(n, 0.0);
        }
        work
    }
}

impl Screening {
    /// Factorises `basis` for the bending coefficients `bends` and penalty `rot`.
    ///
    /// # Errors
    /// [`RegistrationError::Undetermined`] when the side conditions cannot be solved.
    pub fn new(basis: &TpsBasis, bends: &[f64], rot: [f64; 3]) -> Result<Self, RegistrationError> {
        let n = basis.len();
        let r = basis.affine_rank();
        let m = n - r;
        let (q, diag, offdiag) = tridiagonalize(basis.k_hat().submatrix(r, r, m, m));
        // P = Q_2 Q and Q_1, by applying the affine QR's reflectors to [0; Q] and [I; 0].
        let mut p = Mat::<f64>::zeros(n, m);
        p.submatrix_mut(r, 0, m, m).copy_from(&q);
        basis.q().apply_q(&mut p);
        let mut q1 = Mat::<f64>::zeros(n, r);
        for i in 0..r {
            q1[(i, i)] = 1.0;
        }
        basis.q().apply_q(&mut q1);
        let mut k12_q = Mat::<f64>::zeros(m, r);
        matmul(k12_q.as_mut(), q.transpose(), basis.k_hat().submatrix(r, 0, m, r), 1.0, false);
        // Q^T G^_2, shared by every level's W = (T + lambda)^-1 Q^T G^_2.
        let mut qt_g = Mat::<f64>::zeros(m, r);
        matmul(qt_g.as_mut(), q.transpose(), basis.g_hat().submatrix(r, 0, m, r), 1.0, false);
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
                let mut w = qt_g.clone();
                for j in 0..r {
                    solve_tridiagonal(&l, &inv_d, w.col_as_slice_mut(j));
                }
                // [0 | K^12 F] with F = Q W, in the layout that `small_system` expects:
                // columns 3.. hold K^12 F.
                let mut a12_zf = Mat::<f64>::zeros(r, 3 + r);
                matmul(a12_zf.as_mut().subcols_mut(3, r), k12_q.transpose(), w.as_ref(), 1.0, false);
                let (lhs, _) = basis.small_system(&reg, &a12_zf, basis.g_hat(), &Mat::zeros(r, 3));
                let small_inv = solve_small(&lhs, &DMatrix::identity(r + 4, r + 4), 1e-13)
                    .ok_or(RegistrationError::Undetermined { rank: r, needed: 4 })?;
                let mut h = basis.g().clone();
                matmul(h.as_mut(), p.as_ref(), w.as_ref(), -bend, true);
                Ok(Level { bend, l, inv_d, w, h, nu_rows: small_inv.rows(4, r).into_owned() })
            })
            .collect::<Result<Vec<_>, RegistrationError>>()?;
        let pt_q1t = Panels::from_fn(m + r, n, |i, j| if i < m { p[(j, i)] } else { q1[(j, i - m)] } as f32);
        let p_k12q = Panels::from_fn(n + r, m, |i, j| if i < n { p[(i, j)] } else { k12_q[(j, i - n)] } as f32);
        Ok(Self { levels, pt_q1t, p_k12q, rank: r, diag, offdiag, rot, points: n })
    }

    /// Whether these factorisations can be those of `basis`: a cloud of as many points,
    /// of the same affine rank.
    #[must_use]
    pub fn fits(&self, basis: &TpsBasis) -> bool {
        self.points == basis.len() && self.rank == basis.affine_rank()
    }

    /// Points of the cloud whose basis these factorise.
    #[must_use]
    pub fn points(&self) -> usize {
        self.points
    }

    /// The first parameter of the schedule `bends` and penalty `rot` that these
    /// factorisations were not built for, with its value in `bends` or `rot`:
    /// `iterations` (the number of levels), `bend_final` (the last level), `bend_init`
    /// (the first, of two or more) or `rot[k]`; `None` when they were built for both. The
    /// levels between follow from the ends.
    #[must_use]
    pub fn mismatch(&self, bends: &[f64], rot: [f64; 3]) -> Option<(&'static str, f64)> {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        let n = bends.len();
        if self.levels.len() != n {
            return Some(("iterations", n as f64));
        }
        if let Some(last) = n.checked_sub(1) {
            for (name, k) in [("bend_final", last), ("bend_init", 0)] {
                if !close(self.levels[k].bend, bends[k]) {
                    return Some((name, bends[k]));
                }
            }
        }
        let k = self.rot.iter().zip(rot).position(|(&a, b)| !close(a, b))?;
        Some((["rot[0]", "rot[1]", "rot[2]"][k], rot[k]))
    }

    /// The unweighted fit at `level` to `work.targets`; writes `f(x_i)` to `warped`.
    pub(crate) fn fit(&self, level: usize, work: &mut ScreeningWork, warped: &mut [Point]) {
        let lv = &self.levels[level];
        let (r, m) = (self.rank, lv.inv_d.len());
        let t = &work.targets;
        for (t32, t) in work.targets32.iter_mut().zip(t) {
            t32.clear();
            t32.extend(t.iter().map(|&v| v as f32));
        }
        // y = (T + lambda I)^-1 P^T t, and t^_1 = Q_1^T t from the same pass.
        let [t0, t1, t2] = &work.targets32;
        self.pt_q1t.combine3([t0, t1, t2], &mut work.y32);
        let mut rhs = [[0.0; 3]; 8];
        for (c, (y, y32)) in work.y.iter_mut().zip(&work.y32).enumerate() {
            y.clear();
            y.extend(y32[..m].iter().map(|&v| f64::from(v)));
            for (l, row) in rhs.iter_mut().enumerate().take(r) {
                row[c] = f64::from(y32[m + l]);
            }
        }
        solve_tridiagonal3(&lv.l, &lv.inv_d, &mut work.y);
        for (y32, y) in work.y32.iter_mut().zip(&work.y) {
            y32.clear();
            y32.extend(y.iter().map(|&v| v as f32));
        }
        // P y, and K^12 z0 = (K^12 Q) y from the same pass.
        let [y0, y1, y2] = &work.y32;
        self.p_k12q.combine3([y0, y1, y2], &mut work.py);
        let n = work.py[0].len() - r;
        // The right-hand side [t^_1 - K^12 z0; 0; diag(rot)] of the dense system, and
        // nu from the rows 4..4+r of its inverse.
        for (c, py) in work.py.iter().enumerate() {
            for (l, row) in rhs.iter_mut().enumerate().take(r) {
                row[c] -= f64::from(py[n + l]);
            }
        }
        for k in 0..3 {
            rhs[r + 1 + k][k] = self.rot[k];
        }
        for (l, row) in work.nu.iter_mut().enumerate().take(r) {
            for (c, v) in row.iter_mut().enumerate() {
                *v = (0..r + 4).map(|k| lv.nu_rows[(l, k)] * rhs[k][c]).sum();
            }
        }
        // f(x_i) = t_i + r_i with the residual r = G nu - lambda a (unit weights).
        for (c, fx) in work.warped.iter_mut().enumerate() {
            fx.clear();
            fx.extend(t[c].iter().zip(&work.py[c][..n]).map(|(&ti, &ai)| ti - lv.bend * f64::from(ai)));
            for l in 0..r {
                axpy(work.nu[l][c], lv.h.col_as_slice(l), fx);
            }
        }
        for (i, out) in warped.iter_mut().enumerate() {
            *out = [work.warped[0][i], work.warped[1][i], work.warped[2][i]];
        }
        work.level = Some(level);
    }

    /// Bending cost of the last fit in `work` (0 before the first):
    /// `sum_d z_d^T K^22 z_d = sum_d u_d^T T u_d` with `u = Q^T z = y + W nu`.
    pub(crate) fn bending(&self, work: &ScreeningWork) -> f64 {
        let Some(level) = work.level else { return 0.0 };
        let w = &self.levels[level].w;
        let mut total = 0.0;
        for (c, y) in work.y.iter().enumerate() {
            let u: Vec<f64> = y
                .iter()
                .enumerate()
                .map(|(i, &yi)| yi + (0..w.ncols()).map(|l| w[(i, l)] * work.nu[l][c]).sum::<f64>())
                .collect();
            let diagonal: f64 = u.iter().zip(&self.diag).map(|(ui, di)| di * ui * ui).sum();
            let off: f64 = u.windows(2).zip(&self.offdiag).map(|(pair, e)| e * pair[0] * pair[1]).sum();
            total += diagonal + 2.0 * off;
        }
        total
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
                let mut work = ScreeningWork::new(n);
                for (c, col) in work.targets.iter_mut().enumerate() {
                    for (i, v) in col.iter_mut().enumerate() {
                        *v = y[i][c];
                    }
                }
                screening.fit(level, &mut work, &mut warped);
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
                let (b_fast, b_exact) = (screening.bending(&work), basis.bending(&exact.z));
                assert!((b_fast - b_exact).abs() < 1e-3 * b_exact.max(1e-3), "bending {b_fast} vs {b_exact}");
            }
        }
    }
}
