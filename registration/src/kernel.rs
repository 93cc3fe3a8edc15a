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
/// vectorise over.
#[derive(Debug, Clone, Default)]
pub(crate) struct Columns<T> {
    pub x: Vec<T>,
    pub y: Vec<T>,
    pub z: Vec<T>,
}

impl<T: Real> Columns<T> {
    pub fn from_points(points: &[Point]) -> Self {
        let mut c = Self { x: Vec::new(), y: Vec::new(), z: Vec::new() };
        c.assign(points);
        c
    }

    pub fn assign(&mut self, points: &[Point]) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.x.extend(points.iter().map(|p| T::from_f64(p[0])));
        self.y.extend(points.iter().map(|p| T::from_f64(p[1])));
        self.z.extend(points.iter().map(|p| T::from_f64(p[2])));
    }

    pub fn len(&self) -> usize {
        self.x.len()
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
