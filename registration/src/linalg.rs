//! Dense linear-algebra building blocks over faer, all sequential: parallelism in this
//! crate lives one level up, across point-set pairs.

use faer::Spec;
use faer::linalg::cholesky::llt;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use nalgebra::DMatrix;

use crate::real::dot;

/// In-place Cholesky factorisation `A = L L^T` of a symmetric positive definite matrix;
/// on success the lower triangle holds `L`. On failure returns the index of the first
/// non-positive pivot.
pub fn cholesky_in_place(a: &mut Mat<f64>) -> Result<(), usize> {
    let n = a.nrows();
    let mut buf =
        dyn_stack::MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Spec::default()));
    let stack = dyn_stack::MemStack::new(&mut buf);
    llt::factor::cholesky_in_place(a.as_mut(), LltRegularization::default(), Par::Seq, stack, Spec::default())
        .map(|_| ())
        .map_err(|e| match e {
            llt::factor::LltError::NonPositivePivot { index } => index,
        })
}

/// Solves `L L^T X = B` in place, `l` from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: MatRef<'_, f64>, rhs: MatMut<'_, f64>) {
    let mut buf =
        dyn_stack::MemBuffer::new(llt::solve::solve_in_place_scratch::<f64>(l.nrows(), rhs.ncols(), Par::Seq));
    let stack = dyn_stack::MemStack::new(&mut buf);
    llt::solve::solve_in_place(l, rhs, Par::Seq, stack);
}

/// `dst = lhs * rhs` (or `dst += lhs * rhs` with `accumulate`), times `alpha`.
pub fn matmul(dst: MatMut<'_, f64>, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, alpha: f64, accumulate: bool) {
    let accum = if accumulate { Accum::Add } else { Accum::Replace };
    faer::linalg::matmul::matmul(dst, accum, lhs, rhs, alpha, Par::Seq);
}

/// The tridiagonal form `A = Q T Q^T` of a symmetric matrix (lower triangle read):
/// `Q` explicit, and the diagonal and subdiagonal of `T`.
pub fn tridiagonalize(a: MatRef<'_, f64>) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
    use faer::linalg::{evd::tridiag, householder, qr::no_pivoting::factor::recommended_block_size};
    let n = a.nrows();
    let mut t = Mat::<f64>::zeros(n, n);
    t.copy_from_triangular_lower(a);
    let mut q = Mat::<f64>::identity(n, n);
    if n < 2 {
        let diag = (0..n).map(|i| t[(i, i)]).collect();
        return (q, diag, Vec::new());
    }
    let bs = recommended_block_size::<f64>(n, n);
    let mut h = Mat::<f64>::zeros(bs, n - 1);
    let mut buf = dyn_stack::MemBuffer::new(
        tridiag::tridiag_in_place_scratch::<f64>(n, Par::Seq, Spec::default())
            .or(householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(n - 1, bs, n)),
    );
    let stack = dyn_stack::MemStack::new(&mut buf);
    tridiag::tridiag_in_place(t.as_mut(), h.as_mut(), Par::Seq, stack, Spec::default());
    let stack = dyn_stack::MemStack::new(&mut buf);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        t.submatrix(1, 0, n - 1, n - 1),
        h.as_ref(),
        faer::Conj::No,
        q.as_mut().subrows_mut(1, n - 1),
        Par::Seq,
        stack,
    );
    let diag = (0..n).map(|i| t[(i, i)]).collect();
    let offdiag = (0..n - 1).map(|i| t[(i + 1, i)]).collect();
    (q, diag, offdiag)
}

/// `T + shift I = L D L^T` for a symmetric tridiagonal `T` (diagonal `d`, subdiagonal
/// `e`): the subdiagonal of `L` and `1 / D`, or `None` when a pivot is not positive.
pub fn ldlt_tridiagonal(d: &[f64], e: &[f64], shift: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = d.len();
    let mut l = vec![0.0; n];
    let mut inv_d = vec![0.0; n];
    let mut prev = 0.0;
    for i in 0..n {
        let mut di = d[i] + shift;
        if i > 0 {
            l[i] = e[i - 1] * prev;
            di -= l[i] * e[i - 1];
        }
        if di.is_nan() || di <= 0.0 {
            return None;
        }
        inv_d[i] = 1.0 / di;
        prev = inv_d[i];
    }
    Some((l, inv_d))
}

/// Solves `L D L^T x = b` in place with the factors of [`ldlt_tridiagonal`].
pub fn solve_tridiagonal(l: &[f64], inv_d: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in 1..n {
        b[i] -= l[i] * b[i - 1];
    }
    for (bi, &s) in b.iter_mut().zip(inv_d) {
        *bi *= s;
    }
    for i in (0..n.saturating_sub(1)).rev() {
        b[i] -= l[i + 1] * b[i + 1];
    }
}

/// [`solve_tridiagonal`] for three right-hand sides at once: the sweeps are chains of
/// dependent multiply-adds, and three independent chains keep the FPU busy where one
/// waits on each result. The scaling by `1 / D` is folded into the backward sweep.
pub fn solve_tridiagonal3(l: &[f64], inv_d: &[f64], b: &mut [Vec<f64>; 3]) {
    let n = inv_d.len();
    let [b0, b1, b2] = b;
    let (b0, b1, b2, l) = (&mut b0[..n], &mut b1[..n], &mut b2[..n], &l[..n]);
    if n == 0 {
        return;
    }
    let mut prev = [b0[0], b1[0], b2[0]];
    for i in 1..n {
        prev = [b0[i] - l[i] * prev[0], b1[i] - l[i] * prev[1], b2[i] - l[i] * prev[2]];
        (b0[i], b1[i], b2[i]) = (prev[0], prev[1], prev[2]);
    }
    let last = n - 1;
    let mut next = [b0[last] * inv_d[last], b1[last] * inv_d[last], b2[last] * inv_d[last]];
    (b0[last], b1[last], b2[last]) = (next[0], next[1], next[2]);
    for i in (0..last).rev() {
        let (li, si) = (l[i + 1], inv_d[i]);
        next = [b0[i] * si - li * next[0], b1[i] * si - li * next[1], b2[i] * si - li * next[2]];
        (b0[i], b1[i], b2[i]) = (next[0], next[1], next[2]);
    }
}

/// An orthogonal `Q = H_0 H_1 ... H_{r-1}` (N×N) stored as `r` Householder reflectors
/// `H_k = I - tau_k v_k v_k^T`, `v_k` zero above row `k`.
#[derive(Debug, Clone)]
pub struct Householder {
    vectors: Mat<f64>,
    taus: Vec<f64>,
    /// Upper triangular `T` of the compact form `Q = I - V T V^T`.
    t: Mat<f64>,
}

/// Result of the column-pivoted QR of a tall matrix with few columns.
pub struct PivotedQr {
    /// `Q`, of which the first `rank` columns span the columns of the input.
    pub q: Householder,
    /// Numerical rank.
    pub rank: usize,
}

impl Householder {
    /// Column-pivoted Householder QR of `a` (N×c, c small); columns whose remaining norm
    /// falls below `rel_tol` times the largest column norm count as dependent.
    pub fn pivoted_qr(a: MatRef<'_, f64>, rel_tol: f64) -> PivotedQr {
        let (n, c) = (a.nrows(), a.ncols());
        let mut work = a.to_owned();
        let mut vectors = Mat::<f64>::zeros(n, c.min(n));
        let mut taus = Vec::new();
        let col_norm =
            |w: &Mat<f64>, k: usize, j: usize| -> f64 { (k..n).map(|i| w[(i, j)] * w[(i, j)]).sum::<f64>().sqrt() };
        let first = (0..c).map(|j| col_norm(&work, 0, j)).fold(0.0, f64::max);
        for k in 0..c.min(n) {
            let (best, norm) = (k..c)
                .map(|j| (j, col_norm(&work, k, j)))
                .fold((k, -1.0), |acc, cur| if cur.1 > acc.1 { cur } else { acc });
            if norm <= rel_tol * first || norm == 0.0 {
                break;
            }
            for i in 0..n {
                let t = work[(i, k)];
                work[(i, k)] = work[(i, best)];
                work[(i, best)] = t;
            }
            let x0 = work[(k, k)];
            let alpha = if x0 >= 0.0 { -norm } else { norm };
            for i in k..n {
                vectors[(i, k)] = work[(i, k)];
            }
            vectors[(k, k)] -= alpha;
            let vtv: f64 = (k..n).map(|i| vectors[(i, k)] * vectors[(i, k)]).sum();
            let tau = 2.0 / vtv;
            taus.push(tau);
            for j in k..c {
                let s: f64 = tau * (k..n).map(|i| vectors[(i, k)] * work[(i, j)]).sum::<f64>();
                for i in k..n {
                    work[(i, j)] -= s * vectors[(i, k)];
                }
            }
        }
        let rank = taus.len();
        let vectors = vectors.subcols(0, rank).to_owned();
        // T_kk = tau_k, T[..k, k] = -tau_k T[..k, ..k] V[:, ..k]^T v_k (LAPACK's larft).
        let mut t = Mat::<f64>::zeros(rank, rank);
        for k in 0..rank {
            t[(k, k)] = taus[k];
            let vtv: Vec<f64> = (0..k).map(|l| dot(vectors.col_as_slice(l), vectors.col_as_slice(k))).collect();
            for i in 0..k {
                t[(i, k)] = -taus[k] * (i..k).map(|l| t[(i, l)] * vtv[l]).sum::<f64>();
            }
        }
        PivotedQr { q: Self { vectors, taus, t }, rank }
    }

    fn reflect(&self, k: usize, col: &mut [f64]) {
        let v = self.vectors.col_as_slice(k);
        let s = self.taus[k] * dot(&v[k..], &col[k..]);
        for (c, vi) in col[k..].iter_mut().zip(&v[k..]) {
            *c -= s * vi;
        }
    }

    /// `B <- Q^T B`.
    pub fn apply_qt(&self, b: &mut Mat<f64>) {
        for k in 0..self.taus.len() {
            for j in 0..b.ncols() {
                self.reflect(k, b.col_as_slice_mut(j));
            }
        }
    }

    /// `B <- Q B`.
    pub fn apply_q(&self, b: &mut Mat<f64>) {
        for k in (0..self.taus.len()).rev() {
            for j in 0..b.ncols() {
                self.reflect(k, b.col_as_slice_mut(j));
            }
        }
    }

    /// `A <- Q^T A Q` for a symmetric `A`, by the rank-2 update
    /// `H A H = A - v u^T - u v^T`, `u = tau A v - tau^2 (v^T A v) v / 2`, per reflector.
    pub fn sandwich(&self, a: &mut Mat<f64>) {
        let n = a.nrows();
        let mut u = vec![0.0; n];
        for k in 0..self.taus.len() {
            let v = self.vectors.col_as_slice(k);
            let tau = self.taus[k];
            for (i, ui) in u.iter_mut().enumerate() {
                // A is symmetric: read column i (contiguous) instead of row i.
                *ui = tau * dot(&a.col_as_slice(i)[k..], &v[k..]);
            }
            let vav = dot(&v[k..], &u[k..]);
            for l in k..n {
                u[l] -= 0.5 * tau * vav * v[l];
            }
            // v is stored with zeros above row k, so the update runs over whole columns.
            for j in 0..n {
                let (vj, uj) = (v[j], u[j]);
                let col = a.col_as_slice_mut(j);
                for ((aij, &ui), &vi) in col.iter_mut().zip(&u).zip(v) {
                    *aij -= vi * uj + ui * vj;
                }
            }
        }
    }

    /// Columns `first..` of `Q^T D Q` for a diagonal `D` (N×(N-first)), as the single
    /// rank-2r update `D - U V^T - V U^T` with `U = D V T - V C / 2`,
    /// `C = T^T V^T D V T`, written to `out`.
    pub fn diagonal_sandwich_columns(&self, d: &[f64], first: usize, out: &mut Mat<f64>) {
        let n = d.len();
        let r = self.taus.len();
        let v = self.vectors.as_ref();
        let dv = Mat::from_fn(n, r, |i, j| d[i] * v[(i, j)]);
        let mut w = Mat::<f64>::zeros(n, r);
        matmul(w.as_mut(), dv.as_ref(), self.t.as_ref(), 1.0, false);
        let mut vtw = Mat::<f64>::zeros(r, r);
        matmul(vtw.as_mut(), v.transpose(), w.as_ref(), 1.0, false);
        let mut c = Mat::<f64>::zeros(r, r);
        matmul(c.as_mut(), self.t.transpose(), vtw.as_ref(), 1.0, false);
        matmul(w.as_mut(), v, c.as_ref(), -0.5, true);
        let m = n - first;
        if out.nrows() != n || out.ncols() != m {
            *out = Mat::zeros(n, m);
        } else {
            out.fill(0.0);
        }
        for j in 0..m {
            out[(first + j, j)] = d[first + j];
        }
        matmul(out.as_mut(), w.as_ref(), v.subrows(first, m).transpose(), -1.0, true);
        matmul(out.as_mut(), v, w.subrows(first, m).transpose(), -1.0, true);
    }
}

/// Solves the small dense system `A X = B` by LU with full pivoting after scaling each
/// row to unit maximum; returns `None` when the scaled matrix is singular to `rel_tol`.
pub fn solve_small(a: &DMatrix<f64>, b: &DMatrix<f64>, rel_tol: f64) -> Option<DMatrix<f64>> {
    let mut a = a.clone();
    let mut b = b.clone();
    for i in 0..a.nrows() {
        let s = a.row(i).amax();
        if s == 0.0 {
            return None;
        }
        a.row_mut(i).scale_mut(1.0 / s);
        b.row_mut(i).scale_mut(1.0 / s);
    }
    // Full pivoting orders the pivots by size, so the last one against the first is a
    // rank test; after the row scaling above it tracks the singular values closely
    // enough for systems of at most 8 unknowns.
    let lu = a.full_piv_lu();
    let u = lu.u();
    let pivots: Vec<f64> = (0..u.nrows().min(u.ncols())).map(|i| u[(i, i)].abs()).collect();
    let max = pivots.iter().copied().fold(0.0, f64::max);
    if pivots.iter().any(|&p| p <= rel_tol * max) {
        return None;
    }
    lu.solve(&b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_tridiagonal_solves_at_once_match_one_at_a_time() {
        for n in [1, 2, 5, 40] {
            let d: Vec<f64> = (0..n).map(|i| 3.0 + (i % 3) as f64).collect();
            let e: Vec<f64> = (1..n).map(|i| 0.5 - (i % 2) as f64).collect();
            let (l, inv_d) = ldlt_tridiagonal(&d, &e, 0.1).expect("positive definite");
            let mut together: [Vec<f64>; 3] =
                std::array::from_fn(|c| (0..n).map(|i| (i * (c + 2)) as f64 - 1.5).collect());
            let mut apart = together.clone();
            solve_tridiagonal3(&l, &inv_d, &mut together);
            for (b, x) in apart.iter_mut().zip(&together) {
                solve_tridiagonal(&l, &inv_d, b);
                for (u, v) in b.iter().zip(x) {
                    assert!((u - v).abs() < 1e-12 * u.abs().max(1.0), "n {n}: {u} vs {v}");
                }
            }
            // And they solve (T + 0.1 I) x = b for the first right-hand side.
            let b0: Vec<f64> = (0..n).map(|i| i as f64 * 2.0 - 1.5).collect();
            let x = &together[0];
            for i in 0..n {
                let mut tx = (d[i] + 0.1) * x[i];
                if i > 0 {
                    tx += e[i - 1] * x[i - 1];
                }
                if i + 1 < n {
                    tx += e[i] * x[i + 1];
                }
                assert!((tx - b0[i]).abs() < 1e-10, "n {n}, row {i}: {tx} vs {}", b0[i]);
            }
        }
    }
}
