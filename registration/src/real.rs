//! The floating-point types the correspondence kernels run in: `f64` for the exact
//! registration, `f32` for the screening pass of ranking (twice the SIMD lanes).

use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub};

/// A float the N×M kernels are generic over.
pub trait Real:
    faer::traits::ComplexField
    + faer::traits::Conjugate<Canonical = Self>
    + Copy
    + Default
    + PartialOrd
    + Send
    + Sync
    + Sum
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + MulAssign
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Conversion from `f64` (rounding).
    fn from_f64(v: f64) -> Self;
    /// Conversion to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Square root.
    #[must_use]
    fn sqrt(self) -> Self;
    /// `self * a + b` in one rounding (an FMA instruction where the target has one).
    #[must_use]
    fn mul_add(self, a: Self, b: Self) -> Self;
    /// `exp(self)` for `self <= 0`, vectorisable (see [`exp_nonpositive`]).
    #[must_use]
    fn exp_nonpositive(self) -> Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
    }
    #[inline]
    fn exp_nonpositive(self) -> Self {
        exp_nonpositive(self)
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
    #[inline]
    fn exp_nonpositive(self) -> Self {
        exp_nonpositive_f32(self)
    }
}

/// `exp(x)` for `x <= 0`, to within 2 ulp, written without branches or table look-ups so
/// that loops over it vectorise. Arguments below -708 return 0 (as `exp` underflows).
#[inline(always)]
#[must_use]
pub fn exp_nonpositive(x: f64) -> f64 {
    const LOG2_E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Adding and subtracting 1.5 * 2^52 rounds to the nearest integer in the FPU.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let underflow = x < -708.0;
    let x = x.max(-708.0);
    let k = x.mul_add(LOG2_E, ROUND) - ROUND;
    let r = k.mul_add(-LN2_LO, k.mul_add(-LN2_HI, x));
    // Taylor polynomial of exp on |r| <= ln2 / 2; degree 13 reaches f64 precision.
    let mut p = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    // 2^k through the exponent bits; k lies in [-1022, 0] here. Adding 2^52 puts the
    // integer k + 1023 in the low mantissa bits, which keeps the loop free of float ->
    // integer conversions (not vectorisable before AVX-512); the shift moves it into
    // the exponent and drops the exponent bits of 2^52.
    let scale = f64::from_bits((k + (1023.0 + 4_503_599_627_370_496.0)).to_bits() << 52);
    if underflow { 0.0 } else { p * scale }
}

/// The `f32` counterpart of [`exp_nonpositive`]; arguments below -87 return 0.
#[inline(always)]
#[must_use]
pub fn exp_nonpositive_f32(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const ROUND: f32 = 12_582_912.0;
    let underflow = x < -87.0;
    let x = x.max(-87.0);
    let k = x.mul_add(LOG2_E, ROUND) - ROUND;
    let r = k.mul_add(-LN2_LO, k.mul_add(-LN2_HI, x));
    // Taylor polynomial of degree 6: the remainder, r^7 / 7! <= 1.2e-7, is f32 rounding.
    let mut p = 1.0 / 720.0;
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p.mul_add(r, c);
    }
    let scale = f32::from_bits((k + (127.0 + 8_388_608.0)).to_bits() << 23);
    if underflow { 0.0 } else { p * scale }
}

/// Lanes of one vector accumulator (an AVX2 register of `f32`), and how many
/// accumulators run side by side: float addition is not reassociated on its own, so
/// independent partial sums are what lets the loop keep the FMA units busy.
const LANES: usize = 8;
const ACCUMULATORS: usize = 4;

/// `sum_i a_i b_i`, vectorised.
#[inline]
#[must_use]
pub fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [[T::ZERO; LANES]; ACCUMULATORS];
    let wide = n / (LANES * ACCUMULATORS) * (LANES * ACCUMULATORS);
    for (xa, xb) in a[..wide].chunks_exact(LANES * ACCUMULATORS).zip(b[..wide].chunks_exact(LANES * ACCUMULATORS)) {
        for (k, acc) in acc.iter_mut().enumerate() {
            for l in 0..LANES {
                acc[l] = xa[k * LANES + l].mul_add(xb[k * LANES + l], acc[l]);
            }
        }
    }
    let narrow = wide + (n - wide) / LANES * LANES;
    for (xa, xb) in a[wide..narrow].chunks_exact(LANES).zip(b[wide..narrow].chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[0][l] = xa[l].mul_add(xb[l], acc[0][l]);
        }
    }
    let tail: T = a[narrow..].iter().zip(&b[narrow..]).map(|(x, y)| *x * *y).sum();
    reduce(&acc) + tail
}

/// The sum of the accumulators, added pairwise: lane by lane across the accumulators,
/// then the lanes as a tree (8 -> 4 -> 2 -> 1), a few vector additions where a running
/// sum over every element would be a chain of `LANES * ACCUMULATORS` dependent ones.
#[inline]
fn reduce<T: Real>(acc: &[[T; LANES]; ACCUMULATORS]) -> T {
    const { assert!(LANES == 8 && ACCUMULATORS == 4, "the tree below is written out for 4 x 8") };
    let v: [T; LANES] = std::array::from_fn(|l| (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]));
    let half: [T; 4] = std::array::from_fn(|l| v[l] + v[l + 4]);
    (half[0] + half[2]) + (half[1] + half[3])
}

/// Rows per panel of a [`Panels`] matrix: two AVX2 registers of `f32`.
const PANEL_ROWS: usize = 2 * LANES;

/// A matrix stored for [`Panels::combine3`]: its rows in panels of `PANEL_ROWS`
/// (the last one padded with zeros), each panel column by column, so that a product
/// streams through memory in order.
#[derive(Debug, Clone)]
pub struct Panels<T> {
    data: Vec<[T; PANEL_ROWS]>,
    rows: usize,
    cols: usize,
}

impl<T: Real> Panels<T> {
    /// The `rows`×`cols` matrix with entries `entry(i, j)`.
    pub fn from_fn(rows: usize, cols: usize, entry: impl Fn(usize, usize) -> T) -> Self {
        let panels = rows.div_ceil(PANEL_ROWS);
        let mut data = Vec::with_capacity(panels * cols);
        for first in (0..panels).map(|panel| panel * PANEL_ROWS) {
            let height = PANEL_ROWS.min(rows - first);
            for j in 0..cols {
                let mut column = [T::ZERO; PANEL_ROWS];
                for (l, v) in column[..height].iter_mut().enumerate() {
                    *v = entry(first + l, j);
                }
                data.push(column);
            }
        }
        Self { data, rows, cols }
    }

    /// `out_d = A x_d` for three vectors `x_d`: the sums of one panel stay in registers
    /// (six accumulators) while its columns stream past, and each output is written
    /// once.
    pub fn combine3(&self, x: [&[T]; 3], out: &mut [Vec<T>; 3]) {
        let x = x.map(|v| &v[..self.cols]);
        for o in out.iter_mut() {
            o.clear();
        }
        for panel in self.data.chunks_exact(self.cols.max(1)) {
            let mut acc = [[T::ZERO; PANEL_ROWS]; 3];
            for (j, col) in panel.iter().enumerate() {
                for (acc, x) in acc.iter_mut().zip(&x) {
                    let c = x[j];
                    for (s, &q) in acc.iter_mut().zip(col) {
                        *s = q.mul_add(c, *s);
                    }
                }
            }
            for (o, acc) in out.iter_mut().zip(&acc) {
                o.extend_from_slice(acc);
            }
        }
        // Drops the padding (or, with no columns, makes the zero vector).
        for o in out.iter_mut() {
            o.resize(self.rows, T::ZERO);
        }
    }
}

/// `out = A x` for `A` column-major (`out.len()` rows, `x.len()` columns, packed):
/// each pass over `out` adds four columns, so that it is loaded and stored a quarter as
/// often as column by column.
pub fn combine<T: Real>(a: &[T], x: &[T], out: &mut [T]) {
    const BLOCK: usize = 4;
    let rows = out.len();
    let full = x.len() / BLOCK * BLOCK;
    out.fill(T::ZERO);
    for (block, c) in a[..rows * full].chunks_exact((rows * BLOCK).max(1)).zip(x.chunks_exact(BLOCK)) {
        let (c0, c123) = block.split_at(rows);
        let (c1, c23) = c123.split_at(rows);
        let (c2, c3) = c23.split_at(rows);
        for ((((o, &q0), &q1), &q2), &q3) in out.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            *o = q3.mul_add(c[3], q2.mul_add(c[2], q1.mul_add(c[1], q0.mul_add(c[0], *o))));
        }
    }
    for (col, &c) in a[rows * full..rows * x.len()].chunks_exact(rows.max(1)).zip(&x[full..]) {
        axpy(c, col, out);
    }
}

/// `y += alpha x`.
#[inline]
pub fn axpy<T: Real>(alpha: T, x: &[T], y: &mut [T]) {
    for (yj, &xj) in y.iter_mut().zip(x) {
        *yj = alpha.mul_add(xj, *yj);
    }
}

/// `sum_i a_i`, vectorised.
#[inline]
#[must_use]
pub fn sum<T: Real>(a: &[T]) -> T {
    let mut acc = [[T::ZERO; LANES]; ACCUMULATORS];
    let ca = a.chunks_exact(LANES * ACCUMULATORS);
    let tail: T = ca.remainder().iter().copied().sum();
    for xa in ca {
        for (k, acc) in acc.iter_mut().enumerate() {
            for l in 0..LANES {
                acc[l] += xa[k * LANES + l];
            }
        }
    }
    reduce(&acc) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std_exp() {
        let mut worst = 0.0_f64;
        let mut worst32 = 0.0_f64;
        for i in 0..200_000 {
            let x = -f64::from(i) * 707.9 / 200_000.0;
            worst = worst.max((exp_nonpositive(x) - x.exp()).abs() / x.exp());
            let x32 = -(i as f32) * 86.9 / 200_000.0;
            let e = f64::from(x32).exp();
            worst32 = worst32.max((f64::from(exp_nonpositive_f32(x32)) - e).abs() / e);
        }
        assert!(worst < 1e-15, "f64: worst relative error {worst:e}");
        assert!(worst32 < 1e-6, "f32: worst relative error {worst32:e}");
        assert!(exp_nonpositive(-800.0).abs() < f64::MIN_POSITIVE);
        assert!((exp_nonpositive(0.0) - 1.0).abs() < f64::EPSILON);
        assert!(exp_nonpositive_f32(-100.0).abs() < f32::MIN_POSITIVE);
        assert!((exp_nonpositive_f32(0.0) - 1.0).abs() < f32::EPSILON);
    }

    /// A deterministic matrix with entries in [-1, 1].
    fn entry(i: usize, j: usize) -> f64 {
        ((i * 31 + j * 17) % 23) as f64 / 11.0 - 1.0
    }

    #[test]
    fn panel_products_match_plain_products() {
        for (rows, cols) in [(1, 1), (5, 3), (16, 16), (17, 9), (150, 146), (33, 0)] {
            let a = Panels::from_fn(rows, cols, |i, j| entry(i, j) as f32);
            let x: [Vec<f32>; 3] = std::array::from_fn(|d| (0..cols).map(|j| entry(j, d + 5) as f32).collect());
            let mut out = [Vec::new(), Vec::new(), Vec::new()];
            a.combine3([&x[0], &x[1], &x[2]], &mut out);
            for (d, o) in out.iter().enumerate() {
                assert_eq!(o.len(), rows);
                for (i, &v) in o.iter().enumerate() {
                    let plain: f64 = (0..cols).map(|j| entry(i, j) * f64::from(x[d][j])).sum();
                    assert!((f64::from(v) - plain).abs() < 1e-4, "{rows}x{cols}, out {d}[{i}]: {v} vs {plain}");
                }
            }
        }
    }

    #[test]
    fn column_combinations_match_plain_products() {
        for (rows, cols) in [(1, 1), (7, 3), (8, 4), (150, 150), (3, 9)] {
            let a: Vec<f64> = (0..cols).flat_map(|j| (0..rows).map(move |i| entry(i, j))).collect();
            let x: Vec<f64> = (0..cols).map(|j| entry(j, 2)).collect();
            let mut out = vec![f64::NAN; rows];
            combine(&a, &x, &mut out);
            for (i, &v) in out.iter().enumerate() {
                let plain: f64 = (0..cols).map(|j| entry(i, j) * x[j]).sum();
                assert!((v - plain).abs() < 1e-12, "{rows}x{cols}, row {i}: {v} vs {plain}");
            }
        }
    }

    #[test]
    fn vectorised_reductions_match_plain_sums() {
        for n in [0, 1, 7, 8, 31, 32, 33, 150, 151] {
            let a: Vec<f64> = (0..n).map(|i| f64::from(i) * 0.5 - 3.0).collect();
            let b: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + f64::from(i))).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - plain).abs() < 1e-12, "dot, n = {n}");
            assert!((sum(&a) - a.iter().sum::<f64>()).abs() < 1e-12, "sum, n = {n}");
        }
    }
}
