//! Demo-file poses (translation and x y z w quaternion) and transforms, both ways.

use lfd_demos::Pose;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// A demo-file pose of a transform.
#[must_use]
pub fn pose_of(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose { translation: iso.translation.vector.into(), rotation_xyzw: [q.i, q.j, q.k, q.w] }
}

/// A demo-file pose as a transform.
#[must_use]
pub fn isometry(pose: &Pose) -> Isometry3<f64> {
    let [x, y, z, w] = pose.rotation_xyzw;
    Isometry3::from_parts(
        Translation3::from(pose.translation),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_go_both_ways() {
        let iso = Isometry3::new(nalgebra::Vector3::new(0.5, -0.2, 0.9), nalgebra::Vector3::new(0.3, -1.1, 2.0));
        let back = isometry(&pose_of(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-12);
    }
}
