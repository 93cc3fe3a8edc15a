//! Trajectory warping: gripper poses mapped through a registration's `f`.

use nalgebra::{Matrix3, Matrix4, Rotation3, Unit, Vector3};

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
    // det(U V^T) is ±1: a reflection is turned into the nearest rotation.
    let sign = (u * v_t).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign));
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
    let (rotation, p) = checked_parts(pose, index)?;
    Ok(assemble(&nearest_rotation(&(f.jacobian(&p) * rotation)), &f.eval(&p)))
}

/// [`warp_pose`] for scenes lying on a support surface with unit `normal` (a table):
/// orientations go through the part of `J_f` along the surface, and the normal is kept,
/// `J' = P J P + n nᵀ` with `P = I - n nᵀ`. Clouds on a surface determine how `f` bends
/// along it but not its derivative across it, which can tip a gripper over; with `J'` a
/// gripper pointing along the normal keeps pointing along it and turns only about it.
///
/// # Errors
/// As [`warp_pose`].
pub fn warp_pose_on_plane(
    f: &Tps,
    pose: &Matrix4<f64>,
    index: usize,
    normal: &Unit<Vector3<f64>>,
) -> Result<Matrix4<f64>, RegistrationError> {
    let (rotation, p) = checked_parts(pose, index)?;
    let n = normal.into_inner();
    let along = Matrix3::identity() - n * n.transpose();
    let jacobian = along * f.jacobian(&p) * along + n * n.transpose();
    Ok(assemble(&nearest_rotation(&(jacobian * rotation)), &f.eval(&p)))
}

/// The rotation block and position of a checked pose.
fn checked_parts(pose: &Matrix4<f64>, index: usize) -> Result<(Matrix3<f64>, [f64; 3]), RegistrationError> {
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
    Ok((rotation, [pose[(0, 3)], pose[(1, 3)], pose[(2, 3)]]))
}

fn assemble(r: &Rotation3<f64>, q: &[f64; 3]) -> Matrix4<f64> {
    let mut out = Matrix4::identity();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
    out[(0, 3)] = q[0];
    out[(1, 3)] = q[1];
    out[(2, 3)] = q[2];
    out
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
    fn on_a_plane_a_gripper_pointing_along_the_normal_only_turns_about_it() {
        // A map that turns about z and also shears z by x and y: the full Jacobian tips
        // a downward-pointing gripper, the planar one keeps it pointing down.
        let turn = Rotation3::from_euler_angles(0.0, 0.0, 0.9);
        let mut linear = *turn.matrix();
        linear[(2, 0)] = 0.8;
        linear[(2, 1)] = -0.5;
        let f = Tps::affine(linear, Vector3::new(0.1, 0.0, 0.0));
        let down = Rotation3::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        let mut pose = Matrix4::identity();
        pose.fixed_view_mut::<3, 3>(0, 0).copy_from(down.matrix());
        let x_axis = |m: &Matrix4<f64>| m.fixed_view::<3, 1>(0, 0).into_owned();
        let tipped = warp_pose(&f, &pose, 0).expect("warp");
        assert!(x_axis(&tipped).angle(&-Vector3::z()) > 0.2);
        let planar = warp_pose_on_plane(&f, &pose, 0, &Vector3::z_axis()).expect("warp");
        assert!(x_axis(&planar).angle(&-Vector3::z()) < 1e-12);
        // ...and its turn about the normal is the map's.
        let expected = turn * down;
        assert!((planar.fixed_view::<3, 3>(0, 0) - expected.matrix()).amax() < 1e-9);
        assert_eq!(planar.fixed_view::<3, 1>(0, 3), tipped.fixed_view::<3, 1>(0, 3));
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
