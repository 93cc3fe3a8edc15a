//! The TPS kernel of paper eq. 3, `sigma(r) = -r`, and point layouts.

use crate::real::Real;

/// A point in R^3.
pub type Point = [f64; 3];

/// Euclidean distance between two points.
#[inline]
#[must_use]
pub fn distance(a: &Point, b: &Point) -> f64 {
    let d0 = a[0] - b[0];
    let d1 = a[1] - b[1];
    let d2 = a[2] - b[2];
    (d0 * d0 + d1 * d1 + d2 * d2).sqrt()
}

/// The 3-D thin-plate kernel `sigma(x - x_i) = -|x - x_i|` (paper eq. 3).
#[inline]
#[must_use]
pub fn tps_kernel(a: &Point, b: &Point) -> f64 {
    -distance(a, b)
}

/// Kernel matrix `K_ij = -|x_i - x_j|` of one point set (N×N), column-major.
#[must_use]
pub fn kernel_matrix(x: &[Point]) -> faer::Mat<f64> {
    let n = x.len();
    faer::Mat::from_fn(n, n, |i, j| tps_kernel(&x[i], &x[j]))
}

/// Points as three coordinate columns (structure of arrays), the layout the N×M loops
/// vectorise over. Each column is padded to a multiple of [`Columns::PADDING`] with
/// copies of the last point, so that a loop over a whole column runs in full vector
/// steps and never reaches the compiler's scalar remainder; [`Columns::len`] is the
/// number of points.
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns<T> {
    pub x: Vec<T>,
    pub y: Vec<T>,
    pub z: Vec<T>,
    len: usize,
}

impl<T: Real> Columns<T> {
    /// Four AVX2 registers of `f32`: the widest step the vectorised loops take.
    pub const PADDING: usize = 32;

    pub fn from_points(points: &[Point]) -> Self {
        let mut c = Self { x: Vec::new(), y: Vec::new(), z: Vec::new(), len: 0 };
        c.assign(points);
        c
    }

    pub fn assign(&mut self, points: &[Point]) {
        let padded = points.len().div_ceil(Self::PADDING) * Self::PADDING;
        let last = points.last().copied().unwrap_or_default();
        for (k, column) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
            column.clear();
            column.extend(points.iter().map(|p| T::from_f64(p[k])));
            column.resize(padded, T::from_f64(last[k]));
        }
        self.len = points.len();
    }

    pub fn len(&self) -> usize {
        self.len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_matrix_is_symmetric_with_zero_diagonal() {
        let x = [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 2.0]];
        let k = kernel_matrix(&x);
        assert!((k[(0, 1)] + 5.0).abs() < 1e-15);
        assert!((k[(1, 0)] + 5.0).abs() < 1e-15);
        assert!(k[(2, 2)].abs() < 1e-15);
    }
}
