//! Forward kinematics against the full-mesh reference description, the Jacobian against
//! finite differences, and the IK round trip.

use std::path::Path;

use lfd_robot::kinematics::random_configuration;
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::{IkParams, RobotError, solve_ik};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const REFERENCE: &str = "../../shared/assets/pr2_description/pr2.urdf";

#[test]
fn builtin_description_equals_the_reference_at_random_configurations() {
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join(REFERENCE);
    if !reference.exists() {
        eprintln!("SKIPPED: the reference PR2 description {} is absent", reference.display());
        return;
    }
    let ours = Pr2::builtin().unwrap();
    let theirs = Pr2::from_file(&reference).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut worst_m, mut worst_rad) = (0.0_f64, 0.0_f64);
    for _ in 0..1000 {
        let torso = random_configuration(&ours.torso, &mut rng)[0];
        for arm in Arm::BOTH {
            let q = random_configuration(ours.arm(arm), &mut rng);
            let (a, b) = (ours.tool_pose(arm, torso, &q), theirs.tool_pose(arm, torso, &q));
            worst_m = worst_m.max((a.translation.vector - b.translation.vector).norm());
            worst_rad = worst_rad.max(a.rotation.angle_to(&b.rotation));
        }
    }
    assert!(worst_m < 1e-6 && worst_rad < 1e-6, "worst {worst_m:.2e} m, {worst_rad:.2e} rad");
}

#[test]
fn zero_configuration_puts_the_right_tool_frame_where_the_pr2_has_it() {
    let pr2 = Pr2::builtin().unwrap();
    let p = pr2.tool_pose(Arm::Right, 0.0, &[0.0; 7]).translation.vector;
    assert!((p - Vector3::new(0.951, -0.188, 0.790_675)).norm() < 1e-9, "{p}");
    assert_eq!(pr2.head.dof(), 2);
}

#[test]
fn ik_round_trip_converges_for_nearly_every_reachable_configuration() {
    let pr2 = Pr2::builtin().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let params = IkParams::default();
    let mut failures = Vec::new();
    for sample in 0..1000 {
        let arm = if sample % 2 == 0 { Arm::Left } else { Arm::Right };
        let chain = pr2.arm(arm);
        let truth = random_configuration(chain, &mut rng);
        let target = chain.forward(&truth);
        // Seeded from another random state, as a jog from wherever the arm happens to be.
        let seed = random_configuration(chain, &mut rng);
        match solve_ik(chain, &target, &seed, &params) {
            Ok(solution) => {
                let reached = chain.forward(&solution.joints);
                let dp = (reached.translation.vector - target.translation.vector).norm();
                let dr = reached.rotation.angle_to(&target.rotation);
                assert!(dp < 1e-3 && dr < 0.01, "sample {sample}: reported success at {dp:.2e} m {dr:.2e} rad");
                assert!(chain.check("solution", &solution.joints, 1e-12).is_ok());
                for ((s, q), j) in seed.iter().zip(&solution.joints).zip(&chain.joints) {
                    if j.limits.is_none() {
                        assert!((q - s).abs() <= std::f64::consts::PI + 1e-9, "{}: {q} far from seed {s}", j.name);
                    }
                }
            }
            Err(e) => failures.push(format!("sample {sample}: {e}")),
        }
    }
    assert!(failures.len() <= 10, "{} of 1000 failed: {failures:?}", failures.len());
}

#[test]
fn ik_refuses_bad_seeds_and_unreachable_targets_with_the_numbers() {
    let pr2 = Pr2::builtin().unwrap();
    let chain = pr2.arm(Arm::Right);
    let far = Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.0), UnitQuaternion::identity());
    let err = solve_ik(chain, &far, &[0.0; 7], &IkParams::default()).unwrap_err();
    assert!(matches!(err, RobotError::Unreachable { distance_m, reach_m, .. } if distance_m > reach_m), "{err}");
    let mut seed = [0.0; 7];
    seed[3] = 1.0; // elbow flex upper limit is 0
    let err = solve_ik(chain, &chain.forward(&[0.0; 7]), &seed, &IkParams::default()).unwrap_err();
    assert!(matches!(err, RobotError::JointOutOfLimit { ref joint, .. } if joint == "r_elbow_flex_joint"), "{err}");
    let err = solve_ik(chain, &chain.forward(&[0.0; 7]), &[0.0; 6], &IkParams::default()).unwrap_err();
    assert!(matches!(err, RobotError::JointCount { expected: 7, got: 6, .. }), "{err}");
    // Within reach of the bound but behind the robot, where the joint limits forbid it.
    let behind = Isometry3::from_parts(Translation3::new(-0.6, -0.4, 0.0), UnitQuaternion::identity());
    let params = IkParams { restarts: 3, ..IkParams::default() };
    let err = solve_ik(chain, &behind, &[0.0; 7], &params).unwrap_err();
    assert!(matches!(err, RobotError::NotConverged { position_error_m, .. } if position_error_m > 1e-3), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn jacobian_equals_finite_differences(seed in 0u64..10_000) {
        let pr2 = Pr2::builtin().unwrap();
        let chain = pr2.arm(Arm::Left);
        let q = random_configuration(chain, &mut ChaCha8Rng::seed_from_u64(seed));
        let (pose, jacobian) = chain.forward_with_jacobian(&q);
        let h = 1e-6;
        for c in 0..chain.dof() {
            let mut qh = q.clone();
            qh[c] += h;
            let moved = chain.forward(&qh);
            let dp = (moved.translation.vector - pose.translation.vector) / h;
            let dw = (moved.rotation * pose.rotation.inverse()).scaled_axis() / h;
            for r in 0..3 {
                prop_assert!((jacobian[(r, c)] - dp[r]).abs() < 1e-5);
                prop_assert!((jacobian[(r + 3, c)] - dw[r]).abs() < 1e-5);
            }
        }
    }
}
