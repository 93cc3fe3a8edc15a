//! Trajectory warping: gripper poses mapped through a registration's `f`.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};

use crate::error::RegistrationError;
use crate::tps::Tps;

/// The rotation nearest to `m` in the Frobenius norm (the polar factor, by SVD), with
/// `det = +1`: `U diag(1, 1, det(U V^T)) V^T`.
#[must_use]
pub fn nearest_rotation(m: &Matrix3<f64>) -> Rotation3<f64> {
    let svd = m.svd(true, true);
    // Both factors are requested above, so they are present.
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Rotation3::identity();
    };
    let sign = (u * v_t).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, if sign == 0.0 { 1.0 } else { sign }));
    Rotation3::from_matrix_unchecked(u * fix * v_t)
}

/// Warps a pose `world_from_tool` (4×4 homogeneous): the position goes through `f`, the
/// orientation through `J_f` at that position, projected back to SO(3).
///
/// # Errors
/// [`RegistrationError::NotFinite`] when the pose has non-finite entries, or
/// [`RegistrationError::InvalidParameter`] when its last row is not `[0 0 0 1]` or its
/// rotation block is not a rotation (to 1e-6).
pub fn warp_pose(f: &Tps, pose: &Matrix4<f64>, index: usize) -> Result<Matrix4<f64>, RegistrationError> {
    if pose.iter().any(|v| !v.is_finite()) {
        return Err(RegistrationError::NotFinite { what: "pose", index });
    }
    let last = pose.row(3);
    if (last[0].abs() + last[1].abs() + last[2].abs() + (last[3] - 1.0).abs()) > 1e-9 {
        return Err(RegistrationError::InvalidParameter {
            name: "pose last row",
            value: index as f64,
            expected: "[0, 0, 0, 1] (the value is the pose's index)",
        });
    }
    let rotation: Matrix3<f64> = pose.fixed_view::<3, 3>(0, 0).into_owned();
    if (rotation.transpose() * rotation - Matrix3::identity()).amax() > 1e-6 || rotation.determinant() < 0.0 {
        return Err(RegistrationError::InvalidParameter {
            name: "pose rotation",
            value: index as f64,
            expected: "an orthonormal rotation block with det +1 (the value is the pose's index)",
        });
    }
    let p = [pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]];
    let q = f.eval(&p);
    let r = nearest_rotation(&(f.jacobian(&p) * rotation));
    let mut out = Matrix4::identity();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    out[(0, 3)] = q[0];
    out[(1, 3)] = q[1];
    out[(2, 3)] = q[2];
    Ok(out)
}

/// [`warp_pose`] for every pose of a trajectory.
///
/// # Errors
/// The first pose that fails, by index.
pub fn warp_trajectory(f: &Tps, poses: &[Matrix4<f64>]) -> Result<Vec<Matrix4<f64>>, RegistrationError> {
    poses.iter().enumerate().map(|(i, p)| warp_pose(f, p, i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rotation_of_a_rotation_is_itself_and_flips_reflections() {
        let r = Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let got = nearest_rotation(r.matrix());
        assert!((got.matrix() - r.matrix()).amax() < 1e-12);
        let scaled = r.matrix() * 2.5;
        assert!((nearest_rotation(&scaled).matrix() - r.matrix()).amax() < 1e-12);
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!((nearest_rotation(&reflection).matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rigid_warp_moves_poses_rigidly() {
        let rot = Rotation3::from_euler_angles(0.0, 0.0, 0.7);
        let f = Tps::affine(*rot.matrix(), Vector3::new(0.1, -0.2, 0.3));
        let mut pose = Matrix4::identity();
        pose.fixed_view_mut::<3, 3>(0, 0).copy_from(Rotation3::from_euler_angles(0.1, 0.2, 0.3).matrix());
        pose[(0, 3)] = 0.5;
        let out = warp_pose(&f, &pose, 0).expect("warp");
        let expected_r = rot.matrix() * pose.fixed_view::<3, 3>(0, 0);
        assert!((out.fixed_view::<3, 3>(0, 0) - expected_r).amax() < 1e-12);
        assert!((out[(0, 3)] - (rot.matrix()[(0, 0)] * 0.5 + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn bad_poses_are_rejected() {
        let f = Tps::identity();
        let mut pose = Matrix4::identity();
        pose[(0, 0)] = f64::NAN;
        assert!(matches!(warp_pose(&f, &pose, 3), Err(RegistrationError::NotFinite { index: 3, .. })));
        let mut pose = Matrix4::identity();
        pose[(0, 0)] = 2.0;
        assert!(warp_pose(&f, &pose, 0).is_err());
        let mut pose = Matrix4::identity();
        pose[(3, 0)] = 1.0;
        assert!(warp_pose(&f, &pose, 0).is_err());
    }
}
