//! Geometric identities of the TPS fit and the correspondence normalisation, on seeded
//! random inputs.

use lfd_registration::correspondence::{OutlierModel, Sinkhorn};
use lfd_registration::{Point, RegistrationError, Regularization, TpsBasis};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn cloud(seed: u64, n: usize, flat: bool) -> Vec<Point> {
    // xorshift: the tests need reproducible, not cryptographic, randomness.
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| [next(), next(), if flat { 0.75 } else { next() }]).collect()
}

fn max_dist(a: &[Point], b: &[Point]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn affine_maps_are_recovered_exactly_with_zero_bending(seed in 0u64..10_000, n in 5usize..60, m in prop::array::uniform9(-0.3f64..0.3), t in prop::array::uniform3(-2.0f64..2.0)) {
        let x = cloud(seed, n, false);
        let lin = Matrix3::identity() + Matrix3::from_row_slice(&m);
        let y: Vec<Point> = x.iter().map(|p| (lin * Vector3::from(*p) + Vector3::from(t)).into()).collect();
        let basis = TpsBasis::new(&x, "source").expect("basis");
        let f = basis.fit(&y, None, &Regularization { bend: 1e-3, rot: [0.0; 3] }).expect("fit");
        prop_assert!((f.linear - lin).amax() < 1e-8, "linear part off by {}", (f.linear - lin).amax());
        prop_assert!(f.bending_cost().abs() < 1e-12, "bending {}", f.bending_cost());
        prop_assert!(max_dist(&f.eval_many(&x), &y) < 1e-8);
    }

    #[test]
    fn a_fit_minimises_its_objective(seed in 0u64..10_000, n in 5usize..60, flat in any::<bool>(), step in -1e-3f64..1e-3, axis in 0usize..3) {
        let (x, y) = (cloud(seed, n, flat), cloud(seed + 1, n, flat));
        let reg = Regularization { bend: 0.05, rot: [0.3, 1.0, 3.0] };
        let f = TpsBasis::new(&x, "source").expect("basis").fit(&y, None, &reg).expect("fit");
        let at_fit = reg.objective(&f, &x, &y);
        // Moves that keep the side conditions: the translation, the linear part, and the
        // kernel coefficients scaled together.
        let mut moved = vec![f.clone(), f.clone(), f.clone()];
        moved[0].translation[axis] += step;
        moved[1].linear[(axis, (axis + 1) % 3)] += step;
        moved[2].coefficients.iter_mut().for_each(|a| a.iter_mut().for_each(|v| *v *= 1.0 + step));
        for g in &moved {
            let there = reg.objective(g, &x, &y);
            prop_assert!(at_fit <= there + 1e-12 * there.abs(), "{at_fit} at the fit, {there} moved by {step}");
        }
    }

    #[test]
    fn vanishing_bending_interpolates(seed in 0u64..10_000, n in 5usize..60, flat in any::<bool>()) {
        let x = cloud(seed, n, flat);
        let y = cloud(seed + 1, n, false);
        let basis = TpsBasis::new(&x, "source").expect("basis");
        // A penalty on the linear part trades residual for stiffness, except along z for
        // coplanar points, where the data cannot see the z column at all.
        let rot = if flat { [0.0, 0.0, 0.1] } else { [0.0; 3] };
        let f = basis.fit(&y, None, &Regularization { bend: 1e-10, rot }).expect("fit");
        prop_assert!(max_dist(&f.eval_many(&x), &y) < 1e-6, "max residual {}", max_dist(&f.eval_many(&x), &y));
        prop_assert!(f.side_condition_violation() < 1e-8);
    }

    #[test]
    fn jacobian_equals_finite_differences(seed in 0u64..10_000, n in 5usize..40) {
        let x = cloud(seed, n, false);
        let y = cloud(seed + 7, n, false);
        let w: Vec<f64> = cloud(seed + 3, n, false).iter().map(|p| 0.05 + p[0]).collect();
        let basis = TpsBasis::new(&x, "source").expect("basis");
        let f = basis.fit(&y, Some(&w), &Regularization { bend: 0.01, rot: [1e-3; 3] }).expect("fit");
        for p in cloud(seed + 11, 5, false) {
            let jac = f.jacobian(&p);
            let h = 1e-6;
            for k in 0..3 {
                let (mut a, mut b) = (p, p);
                a[k] += h;
                b[k] -= h;
                let (fa, fb) = (f.eval(&a), f.eval(&b));
                for d in 0..3 {
                    let fd = (fa[d] - fb[d]) / (2.0 * h);
                    prop_assert!((jac[(d, k)] - fd).abs() < 1e-5 * (1.0 + fd.abs()), "J[{d}][{k}] = {} vs {fd}", jac[(d, k)]);
                }
            }
        }
    }

    #[test]
    fn weighted_fits_keep_the_side_conditions(seed in 0u64..10_000, n in 5usize..80, flat in any::<bool>()) {
        let x = cloud(seed, n, flat);
        let y = cloud(seed + 5, n, false);
        let w: Vec<f64> = cloud(seed + 9, n, false).iter().map(|p| p[1] * p[1]).collect();
        let basis = TpsBasis::new(&x, "source").expect("basis");
        let f = basis.fit(&y, Some(&w), &Regularization { bend: 0.05, rot: [1e-4, 1e-4, 1e-1] }).expect("fit");
        prop_assert!(f.side_condition_violation() < 1e-8, "violation {}", f.side_condition_violation());
        prop_assert!(f.bending_cost() >= -1e-12);
    }

    #[test]
    fn sinkhorn_meets_row_and_column_targets(seed in 0u64..10_000, n in 2usize..60) {
        let vals = cloud(seed, n * n, false);
        let mut prob: Vec<f64> = vals.iter().map(|p| (-3.0 * p[0]).exp() * p[1]).collect();
        let outlier = OutlierModel::default();
        let mut s = Sinkhorn::default();
        s.normalize(&mut prob, n, n, &outlier, 2000, false);
        let out_col = s.outlier_column(&outlier);
        let out_row = s.outlier_row(&outlier);
        for i in 0..n {
            let row: f64 = prob[i * n..(i + 1) * n].iter().sum::<f64>() + out_col[i];
            prop_assert!((row - 1.0).abs() < 1e-9, "row {i} sums to {row}");
        }
        for j in 0..n {
            let col: f64 = (0..n).map(|i| prob[i * n + j]).sum::<f64>() + out_row[j];
            prop_assert!((col - 1.0).abs() < 1e-6, "column {j} sums to {col}");
        }
    }
}

#[test]
fn sinkhorn_with_unequal_sizes_meets_rows_and_scales_columns() {
    let (n, m) = (30, 20);
    let vals = cloud(4, n * m, false);
    let mut prob: Vec<f64> = vals.iter().map(|p| p[0] + 0.01).collect();
    let outlier = OutlierModel::default();
    let mut s = Sinkhorn::default();
    s.normalize(&mut prob, n, m, &outlier, 5000, false);
    let out_col = s.outlier_column(&outlier);
    let out_row = s.outlier_row(&outlier);
    let f = outlier.fraction;
    // Row and column totals cannot both hold when N != M: columns settle at this ratio.
    let ratio = (n as f64 + m as f64 * f) / (m as f64 + n as f64 * f);
    for i in 0..n {
        let row: f64 = prob[i * m..(i + 1) * m].iter().sum::<f64>() + out_col[i];
        assert!((row - 1.0).abs() < 1e-9, "row {i} sums to {row}");
    }
    for j in 0..m {
        let col: f64 = (0..n).map(|i| prob[i * m + j]).sum::<f64>() + out_row[j];
        assert!((col - ratio).abs() < 1e-6, "column {j} sums to {col}, expected {ratio}");
    }
}

#[test]
fn coplanar_points_need_a_penalty_on_the_linear_part() {
    let x = cloud(1, 30, true);
    let y = cloud(2, 30, false);
    let basis = TpsBasis::new(&x, "source").expect("basis");
    assert_eq!(basis.affine_rank(), 3);
    let err = basis.fit(&y, None, &Regularization { bend: 0.01, rot: [0.0; 3] }).expect_err("undetermined");
    assert!(matches!(err, RegistrationError::Undetermined { rank: 3, needed: 4 }), "{err}");
    let f = basis.fit(&y, None, &Regularization { bend: 0.01, rot: [1e-4, 1e-4, 1e-1] }).expect("regularised fit");
    // The penalty pins the z column of the linear part to the identity's.
    assert!((f.linear[(2, 2)] - 1.0).abs() < 1e-9 && f.linear[(0, 2)].abs() < 1e-9);
}

#[test]
fn bad_point_sets_are_rejected_with_the_offending_index() {
    let mut x = cloud(3, 10, false);
    x[7] = x[2];
    assert!(matches!(TpsBasis::new(&x, "source"), Err(RegistrationError::DuplicatePoints { first: 2, second: 7, .. })));
    let mut x = cloud(3, 10, false);
    x[4][1] = f64::NAN;
    assert!(matches!(TpsBasis::new(&x, "source"), Err(RegistrationError::NotFinite { index: 4, .. })));
    assert!(matches!(TpsBasis::new(&[], "source"), Err(RegistrationError::TooFewPoints { got: 0, .. })));
    let x = cloud(3, 10, false);
    let basis = TpsBasis::new(&x, "source").expect("basis");
    let reg = Regularization { bend: 0.1, rot: [0.1; 3] };
    assert!(matches!(
        basis.fit(&x[..9], None, &reg),
        Err(RegistrationError::LengthMismatch { expected: 10, got: 9, .. })
    ));
    assert!(matches!(
        basis.fit(&x, None, &Regularization { bend: -1.0, rot: [0.1; 3] }),
        Err(RegistrationError::InvalidParameter { name: "bend", .. })
    ));
}
