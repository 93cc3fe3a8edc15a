//! Forward kinematics, the geometric Jacobian, and inverse kinematics by damped least
//! squares (Levenberg-Marquardt) under joint limits.

use nalgebra::{DMatrix, Isometry3, Matrix6, SMatrix, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::RobotError;
use crate::model::{Chain, JointKind};

impl Chain {
    /// `base_from_tip` at joint positions `q` (one per movable joint, unchecked length).
    #[must_use]
    pub fn forward(&self, q: &[f64]) -> Isometry3<f64> {
        let mut base_from_link = Isometry3::identity();
        for (joint, &v) in self.joints.iter().zip(q) {
            base_from_link = base_from_link * joint.previous_from_joint * joint.motion(v);
        }
        base_from_link * self.last_from_tip
    }

    /// The origins of every joint and then the tip at `q`, in the base frame: the chain
    /// drawn as a polyline.
    #[must_use]
    pub fn joint_origins(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        let mut base_from_link = Isometry3::identity();
        let mut out = Vec::with_capacity(self.joints.len() + 1);
        for (joint, &v) in self.joints.iter().zip(q) {
            let base_from_joint = base_from_link * joint.previous_from_joint;
            out.push(base_from_joint.translation.vector);
            base_from_link = base_from_joint * joint.motion(v);
        }
        out.push((base_from_link * self.last_from_tip).translation.vector);
        out
    }

    /// `base_from_tip` and the geometric Jacobian (6×n: linear velocity rows, then angular,
    /// both in the base frame, of the tip's origin).
    #[must_use]
    pub fn forward_with_jacobian(&self, q: &[f64]) -> (Isometry3<f64>, DMatrix<f64>) {
        let n = self.dof();
        let mut axes = Vec::with_capacity(n);
        let mut base_from_link = Isometry3::identity();
        for (joint, &v) in self.joints.iter().zip(q) {
            let base_from_joint = base_from_link * joint.previous_from_joint;
            axes.push((
                base_from_joint.rotation * joint.axis.into_inner(),
                base_from_joint.translation.vector,
                joint.kind,
            ));
            base_from_link = base_from_joint * joint.motion(v);
        }
        let base_from_tip = base_from_link * self.last_from_tip;
        let tip = base_from_tip.translation.vector;
        let mut jacobian = DMatrix::zeros(6, n);
        for (c, (axis, origin, kind)) in axes.into_iter().enumerate() {
            let (linear, angular) = match kind {
                JointKind::Prismatic => (axis, Vector3::zeros()),
                JointKind::Revolute | JointKind::Continuous => (axis.cross(&(tip - origin)), axis),
            };
            jacobian.fixed_view_mut::<3, 1>(0, c).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, c).copy_from(&angular);
        }
        (base_from_tip, jacobian)
    }

    /// The farthest the tip can get from the first joint's origin: the sum of the lengths
    /// of the links after it (an upper bound used to refuse hopeless targets early).
    #[must_use]
    pub fn reach_m(&self) -> f64 {
        self.joints.iter().skip(1).map(|j| j.previous_from_joint.translation.vector.norm()).sum::<f64>()
            + self.last_from_tip.translation.vector.norm()
            + self
                .joints
                .iter()
                .filter(|j| j.kind == JointKind::Prismatic)
                .filter_map(|j| j.limits)
                .map(|l| l.upper.abs().max(l.lower.abs()))
                .sum::<f64>()
    }
}

/// Settings of [`solve_ik`].
#[derive(serde::Serialize, serde::Deserialize, Debug, Clone, PartialEq)]
pub struct IkParams {
    /// Position tolerance, metres.
    pub position_tolerance_m: f64,
    /// Rotation tolerance, radians.
    pub rotation_tolerance_rad: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Attempts from random configurations after the seed's attempt fails.
    pub restarts: usize,
    /// Metres of position error one radian of rotation error counts as.
    pub rotation_weight_m: f64,
    /// Initial Levenberg-Marquardt damping.
    pub damping: f64,
    /// Seed of the random restarts (the result is deterministic for a given seed).
    pub seed: u64,
}

impl Default for IkParams {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-4,
            rotation_tolerance_rad: 1e-3,
            max_iterations: 60,
            restarts: 40,
            rotation_weight_m: 0.2,
            damping: 1e-2,
            seed: 0,
        }
    }
}

/// A configuration that reaches an IK target.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions, base to tip, within limits; continuous joints within ±π of the seed.
    pub joints: Vec<f64>,
    /// Position error, metres.
    pub position_error_m: f64,
    /// Rotation error, radians.
    pub rotation_error_rad: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Random restarts used.
    pub restarts: usize,
}

/// The pose error `[dp; w·dθ]` that moves `current` onto `target` (both base frame).
fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>, rotation_weight_m: f64) -> (Vector6<f64>, f64, f64) {
    let dp = target.translation.vector - current.translation.vector;
    let dtheta = (target.rotation * current.rotation.inverse()).scaled_axis();
    let e = Vector6::new(
        dp.x,
        dp.y,
        dp.z,
        rotation_weight_m * dtheta.x,
        rotation_weight_m * dtheta.y,
        rotation_weight_m * dtheta.z,
    );
    (e, dp.norm(), dtheta.norm())
}

/// Inverse kinematics of `chain` for `base_from_tip = target`, starting from `seed`.
///
/// Levenberg-Marquardt on the weighted pose error: each step solves
/// `(J Jᵀ + λ² I) y = e`, `Δq = Jᵀ y`, clamps bounded joints into their limits, and keeps
/// the step only when the error drops (λ shrinks then, grows otherwise). When an attempt
/// stalls (at a limit, or near a singularity) it restarts from a random configuration
/// within limits. Continuous joints end within ±π of the seed, so that following the
/// solution never spins a wrist a full turn.
///
/// # Errors
/// [`RobotError::JointCount`], [`RobotError::NotFinite`] or [`RobotError::JointOutOfLimit`]
/// for a bad seed, [`RobotError::Unreachable`] for a target beyond the arm's reach, and
/// [`RobotError::NotConverged`] with the best errors reached.
pub fn solve_ik(
    chain: &Chain,
    target: &Isometry3<f64>,
    seed: &[f64],
    params: &IkParams,
) -> Result<IkSolution, RobotError> {
    chain.check("IK seed", seed, 1e-9)?;
    if let Some(first) = chain.joints.first() {
        let distance_m = (target.translation.vector - first.previous_from_joint.translation.vector).norm();
        let reach_m = chain.reach_m();
        if distance_m > reach_m {
            return Err(RobotError::Unreachable { from: first.name.clone(), distance_m, reach_m });
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut q: Vec<f64> = seed.iter().zip(&chain.joints).map(|(&v, j)| j.clamp(v)).collect();
    let mut iterations = 0;
    let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for attempt in 0..=params.restarts {
        if attempt > 0 {
            q = random_configuration(chain, &mut rng);
        }
        if let Some((position_error_m, rotation_error_rad)) =
            descend(chain, target, &mut q, params, &mut iterations, &mut best)
        {
            for ((v, s), j) in q.iter_mut().zip(seed).zip(&chain.joints) {
                if j.kind == JointKind::Continuous {
                    *v = s + wrap_angle(*v - s);
                }
            }
            return Ok(IkSolution { joints: q, position_error_m, rotation_error_rad, iterations, restarts: attempt });
        }
    }
    Err(RobotError::NotConverged {
        iterations,
        restarts: params.restarts,
        position_error_m: best.1,
        rotation_error_rad: best.2,
    })
}

/// One Levenberg-Marquardt attempt from `q`; the errors when it converged.
fn descend(
    chain: &Chain,
    target: &Isometry3<f64>,
    q: &mut [f64],
    params: &IkParams,
    iterations: &mut usize,
    best: &mut (f64, f64, f64),
) -> Option<(f64, f64)> {
    let w = params.rotation_weight_m;
    let (pose, mut jacobian) = chain.forward_with_jacobian(q);
    let (mut e, mut dp, mut dtheta) = pose_error(&pose, target, w);
    let mut lambda = params.damping;
    let mut trial = q.to_vec();
    for _ in 0..params.max_iterations {
        *iterations += 1;
        if e.norm() < best.0 {
            *best = (e.norm(), dp, dtheta);
        }
        if dp <= params.position_tolerance_m && dtheta <= params.rotation_tolerance_rad {
            return Some((dp, dtheta));
        }
        let mut weighted = jacobian.clone();
        for r in 3..6 {
            weighted.row_mut(r).scale_mut(w);
        }
        let jjt: Matrix6<f64> = SMatrix::from_iterator((&weighted * weighted.transpose()).iter().copied());
        let y = (jjt + Matrix6::identity() * (lambda * lambda)).cholesky()?.solve(&e);
        let step = weighted.transpose() * y;
        for ((t, &v), (s, j)) in trial.iter_mut().zip(q.iter()).zip(step.iter().zip(&chain.joints)) {
            *t = j.clamp(v + s);
        }
        let (trial_pose, trial_jacobian) = chain.forward_with_jacobian(&trial);
        let (trial_e, trial_dp, trial_dtheta) = pose_error(&trial_pose, target, w);
        if trial_e.norm() < e.norm() {
            q.copy_from_slice(&trial);
            (jacobian, e, dp, dtheta) = (trial_jacobian, trial_e, trial_dp, trial_dtheta);
            lambda = (lambda * 0.5).max(1e-6);
        } else {
            lambda *= 4.0;
            if lambda > 10.0 {
                return None;
            }
        }
    }
    // The last step accepted counts too.
    if e.norm() < best.0 {
        *best = (e.norm(), dp, dtheta);
    }
    (dp <= params.position_tolerance_m && dtheta <= params.rotation_tolerance_rad).then_some((dp, dtheta))
}

/// A configuration drawn uniformly within limits (continuous joints in [-π, π)).
pub fn random_configuration(chain: &Chain, rng: &mut impl Rng) -> Vec<f64> {
    chain
        .joints
        .iter()
        .map(|j| match j.limits {
            Some(l) => rng.random_range(l.lower..=l.upper),
            None => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        })
        .collect()
}

/// `a` wrapped into [-π, π).
#[must_use]
pub fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}
