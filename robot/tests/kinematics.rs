//! Forward kinematics against the full-mesh reference description, the Jacobian against
//! finite differences, and the IK round trip.

use std::path::Path;

use lfd_robot::kinematics::random_configuration;
use lfd_robot::pr2::{
    Arm, Pr2, TILT_FROM_M, TILT_FULL_M, TILT_MAX_RAD, pointing_down, tilted_for_reach, tilted_gripper,
};
use lfd_robot::{IkParams, RobotError, solve_ik};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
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

#[test]
fn a_tilted_gripper_reaches_across_the_table_where_one_pointing_down_does_not() {
    let pr2 = Pr2::builtin().unwrap();
    let torso = 0.2;
    let shoulder = pr2.shoulder(Arm::Left, torso);
    assert!((shoulder.y - 0.188).abs() < 1e-6 && shoulder.z > 0.9, "{shoulder}");
    let down = Isometry3::from_parts(Translation3::new(0.82, 0.25, 0.80), pointing_down());
    let tilted = tilted_gripper(&down, &shoulder, 0.7);
    // The tool point stays; its approach axis (tool x) leans 0.7 rad from straight down,
    // away from the shoulder.
    assert!((tilted.translation.vector - down.translation.vector).norm() < 1e-12);
    let approach = tilted.rotation * Vector3::x();
    let out = (down.translation.vector - shoulder.coords).xy().normalize();
    assert!((approach.z + 0.7_f64.cos()).abs() < 1e-12, "{approach}");
    assert!((approach.xy() - out * 0.7_f64.sin()).norm() < 1e-12, "{approach}");
    let seed = pr2.home_configuration(Arm::Left, torso).unwrap();
    let solve = |pose: &Isometry3<f64>| {
        solve_ik(pr2.arm(Arm::Left), &(pr2.base_from_torso(torso).inverse() * pose), &seed, &IkParams::default())
    };
    assert!(solve(&down).is_err(), "pointing down, 0.82 m out is beyond the arm");
    assert!(solve(&tilted).is_ok(), "tilted, it is within reach");
}

#[test]
fn poses_tilt_for_reach_with_their_distance_from_the_shoulder_and_no_more_than_the_most() {
    let shoulder = Point3::new(-0.05, 0.19, 0.95);
    let lean = |x: f64| {
        let pose = Isometry3::from_parts(Translation3::new(x, 0.19, 0.75), pointing_down());
        let tilted = tilted_for_reach(&pose, &shoulder);
        assert!((pose.translation.vector - tilted.translation.vector).norm() < 1e-12);
        (tilted.rotation * Vector3::x()).angle(&-Vector3::z())
    };
    // Within TILT_FROM_M of the shoulder (x < 0.65 m here) poses point straight down;
    // then the lean grows with the distance up to TILT_MAX_RAD, which it keeps.
    assert!(lean(0.5) < 1e-9 && lean(0.6) < 1e-9);
    let between = |x: f64| TILT_MAX_RAD * (x + 0.05 - TILT_FROM_M) / (TILT_FULL_M - TILT_FROM_M);
    assert!((lean(0.7) - between(0.7)).abs() < 1e-9, "{}", lean(0.7));
    assert!((lean(0.8) - between(0.8)).abs() < 1e-9, "{}", lean(0.8));
    assert!((lean(0.9) - TILT_MAX_RAD).abs() < 1e-9 && (lean(1.2) - TILT_MAX_RAD).abs() < 1e-9);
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
