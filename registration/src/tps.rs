//! The thin-plate-spline function of paper eq. 3 and what can be asked of it.

use nalgebra::{Matrix3, Vector3};

use crate::kernel::{Point, distance};

/// `f(x) = linear · x + translation + sum_i coefficients_i · sigma(x - control_points_i)`
/// with `sigma(r) = -|r|` (paper eq. 3). The coefficients satisfy the side conditions
/// `sum_i a_i = 0` and `sum_i a_i x_i^T = 0` when they come from a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Tps {
    /// Control points `x_i` (N).
    pub control_points: Vec<Point>,
    /// Kernel coefficients `a_i` (N).
    pub coefficients: Vec<Point>,
    /// Linear part `B^T` (acts as `linear * x`).
    pub linear: Matrix3<f64>,
    /// Translation `c`.
    pub translation: Vector3<f64>,
}

impl Tps {
    /// A pure affine map with no control points.
    #[must_use]
    pub fn affine(linear: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { control_points: Vec::new(), coefficients: Vec::new(), linear, translation }
    }

    /// The identity map.
    #[must_use]
    pub fn identity() -> Self {
        Self::affine(Matrix3::identity(), Vector3::zeros())
    }

    /// `f(x)`.
    #[must_use]
    pub fn eval(&self, x: &Point) -> Point {
        let p = Vector3::from(*x);
        let mut out = self.linear * p + self.translation;
        for (c, a) in self.control_points.iter().zip(&self.coefficients) {
            let s = -distance(x, c);
            out += Vector3::from(*a) * s;
        }
        out.into()
    }

    /// `f` applied to every point.
    #[must_use]
    pub fn eval_many(&self, points: &[Point]) -> Vec<Point> {
        points.iter().map(|p| self.eval(p)).collect()
    }

    /// Jacobian `J_f(x) = B^T - sum_i a_i (x - x_i)^T / |x - x_i|`.
    ///
    /// At a control point the kernel is not differentiable; its term is left out there
    /// (the subgradient of `-|r|` at 0 that is symmetric).
    #[must_use]
    pub fn jacobian(&self, x: &Point) -> Matrix3<f64> {
        let p = Vector3::from(*x);
        let mut jac = self.linear;
        for (c, a) in self.control_points.iter().zip(&self.coefficients) {
            let d = p - Vector3::from(*c);
            let r = d.norm();
            if r > 0.0 {
                jac -= Vector3::from(*a) * (d / r).transpose();
            }
        }
        jac
    }

    /// Bending cost `sum_d a_d^T K a_d` with `K_ij = -|x_i - x_j|`: paper eq. 2's
    /// integral of the squared second derivatives over 8π for the 3-D kernel (whose
    /// bilaplacian is `8π δ`), as the reference systems compute it; zero exactly for
    /// affine maps.
    #[must_use]
    pub fn bending_cost(&self) -> f64 {
        let n = self.control_points.len();
        let mut cost = 0.0;
        for i in 0..n {
            let ai = Vector3::from(self.coefficients[i]);
            for j in 0..i {
                let aj = Vector3::from(self.coefficients[j]);
                cost += 2.0 * -distance(&self.control_points[i], &self.control_points[j]) * ai.dot(&aj);
            }
        }
        cost
    }

    /// How far the side conditions are from holding: the largest absolute entry of
    /// `sum_i a_i` and `sum_i a_i x_i^T`.
    #[must_use]
    pub fn side_condition_violation(&self) -> f64 {
        let mut sum = Vector3::zeros();
        let mut moment = Matrix3::zeros();
        for (c, a) in self.control_points.iter().zip(&self.coefficients) {
            let a = Vector3::from(*a);
            sum += a;
            moment += a * Vector3::from(*c).transpose();
        }
        sum.amax().max(moment.amax())
    }
}
