//! Thin-plate-spline fitting with known correspondences (paper eq. 1-3, and eq. 6 with
//! weights), solved exactly under the side conditions.
//!
//! The problem, for control points `x` (N×3), targets `t` (N×3), weights `w` (N):
//!
//! ```text
//! minimise  sum_i w_i |f(x_i) - t_i|^2 + lambda sum_d a_d^T K a_d
//!           + sum_k rot_k sum_d (B_kd - delta_kd)^2       subject to  P^T a = 0
//! ```
//!
//! with `f(x) = B^T x + c + sum_i a_i sigma(x - x_i)`, `K_ij = -|x_i - x_j|`,
//! `P = [1, x]` (N×4). Its optimality conditions reduce to
//! `(K + lambda W^-1) a + P d - W^-1 K^-1 Q_1 nu = t`, `P^T a = 0` and
//! `R_P^T (Q_1^T K^-1 Q_1) nu + rot (B - I) = 0` (`P = Q_1 R_P`, `nu` the
//! multipliers of the side conditions, which only the penalty on `B` makes non-zero).
//! In the basis `Q = [Q_1 Q_2]` from a QR of `P`, `a = Q_2 z` and the system splits
//! into one symmetric positive definite solve of size N - rank(P) (Cholesky) and a
//! dense system of at most 8 unknowns. No N×N product such as `K W K` is ever formed,
//! which keeps a fit at about one Cholesky factorisation.

use faer::Mat;
use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::RegistrationError;
use crate::kernel::{Point, kernel_matrix};
use crate::linalg::{Householder, cholesky_in_place, cholesky_solve_in_place, matmul, solve_small};
use crate::tps::Tps;

/// Weights below this are raised to it: a point with zero weight still needs a finite
/// `1 / w` in the solve, and points this light have no influence left to lose.
pub(crate) const MIN_WEIGHT: f64 = 1e-9;
/// Relative column norm below which the affine columns `[1, x]` count as dependent.
const RANK_TOL: f64 = 1e-9;
/// Relative singular value below which the small system counts as singular.
const SINGULAR_TOL: f64 = 1e-13;

/// How stiff a fit is: bending coefficient `lambda` and the per-axis penalty `rot` on the
/// linear part's deviation from the identity (rows of `B`, i.e. input axes x, y, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regularization {
    /// Bending coefficient `lambda` (paper eq. 1), on the bending cost of
    /// [`crate::Tps::bending_cost`] (eq. 2 over 8π): 8π times the paper's `lambda`.
    pub bend: f64,
    /// Penalty per input axis on `B - I`.
    pub rot: [f64; 3],
}

impl Regularization {
    /// Checks that both coefficients are finite and non-negative (`bend > 0`).
    ///
    /// # Errors
    /// [`RegistrationError::InvalidParameter`] naming the coefficient.
    pub fn validate(&self) -> Result<(), RegistrationError> {
        if !(self.bend.is_finite() && self.bend > 0.0) {
            return Err(RegistrationError::InvalidParameter {
                name: "bend",
                value: self.bend,
                expected: "a finite number > 0",
            });
        }
        for &r in &self.rot {
            if !(r.is_finite() && r >= 0.0) {
                return Err(RegistrationError::InvalidParameter {
                    name: "rot",
                    value: r,
                    expected: "finite numbers >= 0",
                });
            }
        }
        Ok(())
    }

    /// The objective a fit minimises (eq. 1 with unit weights, as the module writes it)
    /// of `f` mapping `points` to `targets`: the squared residuals, `bend` times the
    /// bending cost, and the penalty on the linear part.
    #[must_use]
    pub fn objective(&self, f: &Tps, points: &[Point], targets: &[Point]) -> f64 {
        let residual: f64 = points
            .iter()
            .zip(targets)
            .map(|(x, t)| {
                let y = f.eval(x);
                (0..3).map(|d| (y[d] - t[d]).powi(2)).sum::<f64>()
            })
            .sum();
        // `f.linear` is `B^T`: row k of `B - I` is column k of `f.linear - I`.
        let deviation = f.linear - Matrix3::identity();
        let penalty: f64 = (0..3).map(|k| self.rot[k] * deviation.column(k).norm_squared()).sum();
        residual + self.bend * f.bending_cost() + penalty
    }
}

/// Everything about a point set that every fit on it shares: the QR of the affine
/// columns and the kernel matrix in that basis. Build it once per point set.
#[derive(Debug, Clone)]
pub struct TpsBasis {
    points: Vec<Point>,
    /// `Q` with `range(Q_1) = range(P)`.
    q: Householder,
    /// `rank(P)`: 4, or less for coplanar / collinear points.
    rank: usize,
    /// `R_P = Q_1^T P` (rank×4).
    r_p: DMatrix<f64>,
    /// `K^ = Q^T K Q` (N×N).
    k_hat: Mat<f64>,
    /// `G = K^-1 Q_1` (N×rank).
    g: Mat<f64>,
    /// `G^ = Q^T G` (N×rank).
    g_hat: Mat<f64>,
}

/// Buffers of [`TpsBasis::solve`] reused across the fits of one registration: the two
/// N×N-sized matrices, which would otherwise cost fresh pages on every fit.
#[derive(Debug)]
pub(crate) struct Workspace {
    /// `A^22` and then its Cholesky factor.
    a22: Mat<f64>,
    /// Columns `rank..` of `Q^T W^-1 Q`.
    d_hat: Mat<f64>,
}

impl Default for Workspace {
    fn default() -> Self {
        Self { a22: Mat::new(), d_hat: Mat::new() }
    }
}

/// A fit in the solver's terms, kept for the registration loop.
#[derive(Debug, Clone)]
pub(crate) struct Solution {
    /// `z` with the kernel coefficients `a = Q_2 z` ((N-rank)×3): the bending cost,
    /// `f(x_i)` and the spline all follow from it.
    pub z: Mat<f64>,
    /// `B^T`.
    pub linear: Matrix3<f64>,
    /// `c`.
    pub translation: Vector3<f64>,
}

impl TpsBasis {
    /// Precomputes the basis of `points` (at least 4, finite, pairwise distinct: the
    /// affine part alone has 4 coefficients per axis).
    ///
    /// # Errors
    /// Non-finite coordinates, too few points, or points that coincide.
    pub fn new(points: &[Point], what: &'static str) -> Result<Self, RegistrationError> {
        validate_points(points, what, 4)?;
        let n = points.len();
        let p = Mat::from_fn(n, 4, |i, j| if j == 0 { 1.0 } else { points[i][j - 1] });
        let qr = Householder::pivoted_qr(p.as_ref(), RANK_TOL);
        let (q, rank) = (qr.q, qr.rank);
        let mut qtp = p.clone();
        q.apply_qt(&mut qtp);
        let r_p = DMatrix::from_fn(rank, 4, |i, j| qtp[(i, j)]);
        let mut k_hat = kernel_matrix(points);
        check_distinct(points, &k_hat, what)?;
        q.sandwich(&mut k_hat);
        let m = n - rank;
        // K^22 is positive definite on distinct points (the kernel is conditionally
        // positive definite); its Cholesky gives K^-1 [I; 0] by a Schur complement.
        let mut l22 = k_hat.submatrix(rank, rank, m, m).to_owned();
        if cholesky_in_place(&mut l22).is_err() {
            return Err(closest_pair(points, what));
        }
        let mut x2 = k_hat.submatrix(rank, 0, m, rank).to_owned();
        cholesky_solve_in_place(l22.as_ref(), x2.as_mut());
        let mut schur = k_hat.submatrix(0, 0, rank, rank).to_owned();
        matmul(schur.as_mut(), k_hat.submatrix(0, rank, rank, m), x2.as_ref(), -1.0, true);
        let schur = DMatrix::from_fn(rank, rank, |i, j| schur[(i, j)]);
        let sigma = schur.try_inverse().ok_or_else(|| closest_pair(points, what))?;
        let mut g_hat = Mat::<f64>::zeros(n, rank);
        for i in 0..rank {
            for j in 0..rank {
                g_hat[(i, j)] = sigma[(i, j)];
            }
        }
        for i in 0..m {
            for j in 0..rank {
                g_hat[(rank + i, j)] = -(0..rank).map(|l| x2[(i, l)] * sigma[(l, j)]).sum::<f64>();
            }
        }
        let mut g = g_hat.clone();
        q.apply_q(&mut g);
        Ok(Self { points: points.to_vec(), q, rank, r_p, k_hat, g, g_hat })
    }

    /// Number of points N.
    #[must_use]
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the basis has no points (never true for a constructed basis).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Affine rank of the points: 4 in general position, 3 when coplanar.
    #[must_use]
    pub fn affine_rank(&self) -> usize {
        self.rank
    }

    pub(crate) fn k_hat(&self) -> &Mat<f64> {
        &self.k_hat
    }

    pub(crate) fn g(&self) -> &Mat<f64> {
        &self.g
    }

    pub(crate) fn g_hat(&self) -> &Mat<f64> {
        &self.g_hat
    }

    pub(crate) fn q(&self) -> &Householder {
        &self.q
    }

    /// Fits `f` with `f(x_i) ≈ targets_i` (paper eq. 1, or eq. 6 with `weights`).
    ///
    /// # Errors
    /// Mismatched lengths, non-finite input, invalid regularisation, or a fit that the
    /// data leave undetermined.
    pub fn fit(
        &self,
        targets: &[Point],
        weights: Option<&[f64]>,
        reg: &Regularization,
    ) -> Result<Tps, RegistrationError> {
        validate_points(targets, "target", 0)?;
        if targets.len() != self.len() {
            return Err(RegistrationError::LengthMismatch {
                what: "targets",
                expected: self.len(),
                got: targets.len(),
            });
        }
        if let Some(w) = weights {
            if w.len() != self.len() {
                return Err(RegistrationError::LengthMismatch { what: "weights", expected: self.len(), got: w.len() });
            }
            if let Some(index) = w.iter().position(|v| !v.is_finite()) {
                return Err(RegistrationError::NotFinite { what: "weight", index });
            }
            if let Some(&value) = w.iter().find(|v| **v < 0.0) {
                return Err(RegistrationError::InvalidParameter { name: "weight", value, expected: "weights >= 0" });
            }
        }
        reg.validate()?;
        let t = Mat::from_fn(self.len(), 3, |i, j| targets[i][j]);
        let sol = self.solve(t, weights, reg, &mut Workspace::default())?;
        Ok(self.to_tps(&sol))
    }

    /// The exact solve described in the module docs. `t` is N×3.
    pub(crate) fn solve(
        &self,
        mut t: Mat<f64>,
        weights: Option<&[f64]>,
        reg: &Regularization,
        ws: &mut Workspace,
    ) -> Result<Solution, RegistrationError> {
        let n = self.len();
        let r = self.rank;
        let m = n - r;
        let lambda = reg.bend;
        // Columns r.. of D^ = Q^T W^-1 Q, and D G in the Q basis.
        let Workspace { a22, d_hat } = ws;
        let dg = match weights {
            None => self.g_hat.clone(),
            Some(w) => {
                let dinv: Vec<f64> = w.iter().map(|&wi| 1.0 / wi.max(MIN_WEIGHT)).collect();
                self.q.diagonal_sandwich_columns(&dinv, r, d_hat);
                let mut dg = Mat::from_fn(n, r, |i, j| dinv[i] * self.g[(i, j)]);
                self.q.apply_qt(&mut dg);
                dg
            }
        };
        if a22.nrows() != m {
            *a22 = Mat::zeros(m, m);
        }
        a22.copy_from(self.k_hat.submatrix(r, r, m, m));
        let mut a12 = self.k_hat.submatrix(0, r, r, m).to_owned();
        if weights.is_some() {
            zip_add(a22, d_hat.submatrix(r, 0, m, m), lambda);
            zip_add(&mut a12, d_hat.submatrix(0, 0, r, m), lambda);
        } else {
            for i in 0..m {
                a22[(i, i)] += lambda;
            }
        }
        cholesky_in_place(a22).map_err(|_| RegistrationError::InvalidParameter {
            name: "bend",
            value: lambda,
            expected: "a value for which the regularised kernel is positive definite",
        })?;
        self.q.apply_qt(&mut t);
        // [z0 | F] = A^22^-1 [t^_2 | DG_2].
        let mut zf = Mat::<f64>::zeros(m, 3 + r);
        for i in 0..m {
            for j in 0..3 {
                zf[(i, j)] = t[(r + i, j)];
            }
            for j in 0..r {
                zf[(i, 3 + j)] = dg[(r + i, j)];
            }
        }
        cholesky_solve_in_place(a22.as_ref(), zf.as_mut());
        // A^12 [z0 | F], A^12 = K^12 + lambda D^12 (rank×m).
        let mut a12_zf = Mat::<f64>::zeros(r, 3 + r);
        matmul(a12_zf.as_mut(), a12.as_ref(), zf.as_ref(), 1.0, false);
        let (lhs, rhs) = self.small_system(reg, &a12_zf, &dg, &t);
        let sol =
            solve_small(&lhs, &rhs, SINGULAR_TOL).ok_or(RegistrationError::Undetermined { rank: r, needed: 4 })?;
        let nu = sol.rows(4, r).into_owned();
        // z = z0 + F nu.
        let mut z = zf.subcols(0, 3).to_owned();
        let nu = Mat::from_fn(r, 3, |i, j| nu[(i, j)]);
        matmul(z.as_mut(), zf.subcols(3, r), nu.as_ref(), 1.0, true);
        Ok(Solution {
            z,
            linear: Matrix3::from_fn(|i, j| sol[(1 + j, i)]),
            translation: Vector3::new(sol[(0, 0)], sol[(0, 1)], sol[(0, 2)]),
        })
    }

    /// The dense system in `[d; nu]` ((4+rank) unknowns per output axis):
    /// `R_P d + (A^12 F - DG_1) nu = t^_1 - A^12 z0` and
    /// `diag(0, rot) d + R_P^T Sigma nu = [0; diag(rot)]`, `Sigma = G^_1`.
    pub(crate) fn small_system(
        &self,
        reg: &Regularization,
        a12_zf: &Mat<f64>,
        dg: &Mat<f64>,
        t_hat: &Mat<f64>,
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        let r = self.rank;
        let mut lhs = DMatrix::<f64>::zeros(r + 4, r + 4);
        let mut rhs = DMatrix::<f64>::zeros(r + 4, 3);
        for i in 0..r {
            for j in 0..4 {
                lhs[(i, j)] = self.r_p[(i, j)];
            }
            for j in 0..r {
                lhs[(i, 4 + j)] = a12_zf[(i, 3 + j)] - dg[(i, j)];
            }
            for j in 0..3 {
                rhs[(i, j)] = t_hat[(i, j)] - a12_zf[(i, j)];
            }
        }
        for k in 0..3 {
            lhs[(r + 1 + k, 1 + k)] = reg.rot[k];
            rhs[(r + 1 + k, k)] = reg.rot[k];
        }
        for i in 0..4 {
            for j in 0..r {
                lhs[(r + i, 4 + j)] = (0..r).map(|l| self.r_p[(l, i)] * self.g_hat[(l, j)]).sum::<f64>();
            }
        }
        (lhs, rhs)
    }

    /// `f(x_i)` at the control points (N×3), as `K a + P d` with
    /// `K a = Q K^ Q^T a = Q K^ [0; z]`.
    pub(crate) fn eval_at_points(&self, sol: &Solution, out: &mut [Point]) {
        let (n, r) = (self.len(), self.rank);
        let mut ka = Mat::<f64>::zeros(n, 3);
        matmul(ka.as_mut(), self.k_hat.subcols(r, n - r), sol.z.as_ref(), 1.0, false);
        self.q.apply_q(&mut ka);
        for (i, o) in out.iter_mut().enumerate() {
            let p = sol.linear * Vector3::from(self.points[i]) + sol.translation;
            *o = [p[0] + ka[(i, 0)], p[1] + ka[(i, 1)], p[2] + ka[(i, 2)]];
        }
    }

    /// Bending cost `sum_d a_d^T K a_d = sum_d z_d^T K^22 z_d`.
    pub(crate) fn bending(&self, z: &Mat<f64>) -> f64 {
        let r = self.rank;
        let m = self.len() - r;
        let mut kz = Mat::<f64>::zeros(m, 3);
        matmul(kz.as_mut(), self.k_hat.submatrix(r, r, m, m), z.as_ref(), 1.0, false);
        (0..3).map(|d| (0..m).map(|i| z[(i, d)] * kz[(i, d)]).sum::<f64>()).sum()
    }

    /// The spline of `sol`, with its kernel coefficients `a = Q_2 z`.
    pub(crate) fn to_tps(&self, sol: &Solution) -> Tps {
        let (n, r) = (self.len(), self.rank);
        let mut a = Mat::<f64>::zeros(n, 3);
        a.submatrix_mut(r, 0, n - r, 3).copy_from(&sol.z);
        self.q.apply_q(&mut a);
        Tps {
            control_points: self.points.clone(),
            coefficients: (0..n).map(|i| [a[(i, 0)], a[(i, 1)], a[(i, 2)]]).collect(),
            linear: sol.linear,
            translation: sol.translation,
        }
    }
}

/// `a += alpha * b`, column by column.
fn zip_add(a: &mut Mat<f64>, b: faer::MatRef<'_, f64>, alpha: f64) {
    for j in 0..a.ncols() {
        let bj = b.col(j);
        for (i, aij) in a.col_as_slice_mut(j).iter_mut().enumerate() {
            *aij += alpha * bj[i];
        }
    }
}

/// Checks a point array: at least `min` points, all coordinates finite.
///
/// # Errors
/// [`RegistrationError::TooFewPoints`] or [`RegistrationError::NotFinite`].
pub(crate) fn validate_points(points: &[Point], what: &'static str, min: usize) -> Result<(), RegistrationError> {
    if points.len() < min {
        return Err(RegistrationError::TooFewPoints { what, got: points.len(), needed: min });
    }
    match points.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        Some(index) => Err(RegistrationError::NotFinite { what, index }),
        None => Ok(()),
    }
}

/// Points closer than this fraction of the cloud's extent count as coincident.
const DUPLICATE_TOL: f64 = 1e-9;

fn check_distinct(points: &[Point], kernel: &Mat<f64>, what: &'static str) -> Result<(), RegistrationError> {
    let n = points.len();
    let extent = (0..n).map(|j| (0..n).map(|i| -kernel[(i, j)]).fold(0.0, f64::max)).fold(0.0, f64::max);
    for j in 0..n {
        for i in 0..j {
            let d = -kernel[(i, j)];
            if d <= DUPLICATE_TOL * extent {
                return Err(RegistrationError::DuplicatePoints { what, first: i, second: j, distance: d });
            }
        }
    }
    Ok(())
}

fn closest_pair(points: &[Point], what: &'static str) -> RegistrationError {
    let mut best = (0, 1, f64::INFINITY);
    for j in 0..points.len() {
        for i in 0..j {
            let d = crate::kernel::distance(&points[i], &points[j]);
            if d < best.2 {
                best = (i, j, d);
            }
        }
    }
    RegistrationError::DuplicatePoints { what, first: best.0, second: best.1, distance: best.2 }
}
