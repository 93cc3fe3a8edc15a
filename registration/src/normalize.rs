//! The registration frame: each cloud is mapped into a unit box, as rapprentice does, so
//! that the annealing schedules (in metres for clouds of about a metre) fit clouds of
//! any size anywhere in space, and bending costs compare across clouds.

use crate::error::RegistrationError;
use crate::kernel::Point;
use crate::tps::Tps;

/// `x' = (x - center) / scale`, with `center` the bounding-box centre and `scale` the
/// largest side of the bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitBox {
    /// Bounding-box centre.
    pub center: Point,
    /// Largest bounding-box side.
    pub scale: f64,
}

impl UnitBox {
    /// The unit box of `points`.
    ///
    /// # Errors
    /// [`RegistrationError::TooFewPoints`] for an empty cloud,
    /// [`RegistrationError::DuplicatePoints`] for one whose points all coincide.
    pub fn of(points: &[Point], what: &'static str) -> Result<Self, RegistrationError> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let scale = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        if points.is_empty() {
            return Err(RegistrationError::TooFewPoints { what, got: 0, needed: 1 });
        }
        if scale <= 0.0 {
            return Err(RegistrationError::DuplicatePoints { what, first: 0, second: 1, distance: 0.0 });
        }
        Ok(Self { center: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])], scale })
    }

    /// Maps a point into the box.
    #[must_use]
    pub fn apply(&self, p: &Point) -> Point {
        let s = 1.0 / self.scale;
        [(p[0] - self.center[0]) * s, (p[1] - self.center[1]) * s, (p[2] - self.center[2]) * s]
    }

    /// Maps every point into the box.
    #[must_use]
    pub fn apply_all(&self, points: &[Point]) -> Vec<Point> {
        points.iter().map(|p| self.apply(p)).collect()
    }
}

/// The metric map `f(x) = s_y f'((x - c_x) / s_x) + c_y` of a map `f'` between unit
/// boxes, again a TPS: control points back in metres, coefficients and linear part
/// times `s_y / s_x`.
#[must_use]
pub fn to_metric(normalized: &Tps, from: &UnitBox, to: &UnitBox, control_points: &[Point]) -> Tps {
    let ratio = to.scale / from.scale;
    let linear = normalized.linear * ratio;
    let c_from = nalgebra::Vector3::from(from.center);
    let translation = normalized.translation * to.scale + nalgebra::Vector3::from(to.center) - linear * c_from;
    Tps {
        control_points: control_points.to_vec(),
        coefficients: normalized.coefficients.iter().map(|a| [a[0] * ratio, a[1] * ratio, a[2] * ratio]).collect(),
        linear,
        translation,
    }
}
