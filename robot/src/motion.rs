//! Timed joint trajectories: straight-line tool paths turned into joint waypoints by IK,
//! and playback of one or both arms' trajectories with their gripper events on any
//! [`Simulator`].

use nalgebra::Isometry3;

use crate::error::RobotError;
use crate::kinematics::IkParams;
use crate::pr2::{Arm, max_opening_m};
use crate::sim::{Held, Simulator};
use crate::teleop::solve_tool_ik;

/// A gripper event at a time of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GripperEvent {
    /// Open fully, releasing what is held.
    Open,
    /// Close, grasping what lies between the pads.
    Close,
}

/// One arm's timed joint waypoints, with gripper events.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTrajectory {
    /// The arm.
    pub arm: Arm,
    /// Waypoint times, seconds from the start, non-decreasing.
    pub times_secs: Vec<f64>,
    /// Joint positions at each waypoint (7 each).
    pub joints: Vec<Vec<f64>>,
    /// Gripper events: time (seconds from the start) and what happens.
    pub events: Vec<(f64, GripperEvent)>,
}

impl JointTrajectory {
    /// The time of the last waypoint or event.
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        let last = self.times_secs.last().copied().unwrap_or(0.0);
        self.events.iter().map(|e| e.0).fold(last, f64::max)
    }

    /// Joint positions at `t`: linear between waypoints, held before the first and after
    /// the last.
    #[must_use]
    pub fn at(&self, t: f64) -> Option<Vec<f64>> {
        let (first, last) = (self.times_secs.first()?, self.times_secs.last()?);
        if t <= *first {
            return self.joints.first().cloned();
        }
        if t >= *last {
            return self.joints.last().cloned();
        }
        let k = self.times_secs.partition_point(|&s| s <= t);
        let (t0, t1) = (self.times_secs[k - 1], self.times_secs[k]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        Some(self.joints[k - 1].iter().zip(&self.joints[k]).map(|(a, b)| a + w * (b - a)).collect())
    }

    /// The largest joint speed between waypoints as a fraction of the joint's limit
    /// (`velocity_limits` per joint, rad/s).
    #[must_use]
    pub fn peak_speed_fraction(&self, velocity_limits: &[f64]) -> f64 {
        self.times_secs
            .windows(2)
            .zip(self.joints.windows(2))
            .map(|(t, q)| {
                let dt = (t[1] - t[0]).max(1e-9);
                q[0].iter()
                    .zip(&q[1])
                    .zip(velocity_limits)
                    .map(|((a, b), v)| (b - a).abs() / dt / v.max(1e-3))
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }
}

/// What happened at a gripper event during [`play`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOutcome {
    /// The arm.
    pub arm: Arm,
    /// Simulated time of the event, seconds from the start of the playback.
    pub time_secs: f64,
    /// The event.
    pub event: GripperEvent,
    /// What a close grasped (`None` for an empty grasp or an open).
    pub held: Option<Held>,
}

/// Plays `trajectories` together: at every physics step each arm is commanded to its
/// interpolated position, and gripper events fire at their times. Afterwards the
/// simulation runs `settle_secs` more. Returns the events and what each close grasped.
///
/// # Errors
/// [`RobotError::TrajectoryWaypoint`] when a waypoint leaves the arm's limits and
/// [`RobotError::PlaybackLength`] for a playback of no finite length or longer than
/// [`MAX_PLAYBACK_SECS`] (both before anything moves), or a simulator error.
pub fn play(
    sim: &mut impl Simulator,
    trajectories: &[JointTrajectory],
    settle_secs: f64,
) -> Result<Vec<EventOutcome>, RobotError> {
    let mut player = Player::new(sim, trajectories.to_vec(), settle_secs)?;
    while player.step(sim)? {}
    Ok(player.into_outcomes())
}

/// A playback that advances one physics step at a time, so that a caller can pause it,
/// step it, run it faster or slower than real time, or stop it between any two steps.
#[derive(Debug, Clone)]
pub struct Player {
    trajectories: Vec<JointTrajectory>,
    pending: Vec<(f64, Arm, GripperEvent)>,
    next_event: usize,
    outcomes: Vec<EventOutcome>,
    dt: f64,
    /// Physics steps played.
    step: usize,
    /// Physics steps in all.
    steps: usize,
}

/// The longest playback a [`Player`] plays: a simulated day.
pub const MAX_PLAYBACK_SECS: f64 = 86_400.0;

impl Player {
    /// A playback of `trajectories` in `sim` followed by `settle_secs` of settling;
    /// nothing moves yet.
    ///
    /// # Errors
    /// [`RobotError::TrajectoryWaypoint`] naming the arm, the waypoint and its time when
    /// a waypoint leaves the arm's limits; [`RobotError::PlaybackLength`] when the
    /// trajectories and the settling (which may not be negative) last no finite time or
    /// longer than [`MAX_PLAYBACK_SECS`].
    pub fn new(sim: &impl Simulator, trajectories: Vec<JointTrajectory>, settle_secs: f64) -> Result<Self, RobotError> {
        for t in &trajectories {
            let chain = sim.pr2().arm(t.arm);
            for (index, q) in t.joints.iter().enumerate() {
                chain.check("trajectory waypoint", q, 1e-6).map_err(|e| RobotError::TrajectoryWaypoint {
                    arm: t.arm,
                    index,
                    time_secs: t.times_secs.get(index).copied(),
                    reason: e.to_string(),
                })?;
            }
        }
        let dt = sim.time_step_secs();
        let duration = trajectories.iter().map(JointTrajectory::duration_secs).fold(0.0, f64::max);
        let secs = duration + settle_secs;
        if !(secs.is_finite() && settle_secs >= 0.0 && secs <= MAX_PLAYBACK_SECS) {
            return Err(RobotError::PlaybackLength { secs, most: MAX_PLAYBACK_SECS });
        }
        // The steps up to the trajectories' end, the one that commands it, the settling.
        let steps = (duration / dt).ceil() as usize + 1 + (settle_secs / dt).ceil() as usize;
        let mut pending: Vec<(f64, Arm, GripperEvent)> =
            trajectories.iter().flat_map(|t| t.events.iter().map(|&(time, e)| (time, t.arm, e))).collect();
        pending.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self { trajectories, pending, next_event: 0, outcomes: Vec::new(), dt, step: 0, steps })
    }

    /// Seconds of playback done.
    #[must_use]
    pub fn elapsed_secs(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Seconds of playback in all: the trajectories, the step that commands their end,
    /// and the settling; what [`Player::elapsed_secs`] is once it has finished.
    #[must_use]
    pub fn duration_secs(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// Whether every step has been played.
    #[must_use]
    pub fn finished(&self) -> bool {
        self.step >= self.steps
    }

    /// The gripper events so far.
    #[must_use]
    pub fn outcomes(&self) -> &[EventOutcome] {
        &self.outcomes
    }

    /// The gripper events of the playback.
    #[must_use]
    pub fn into_outcomes(self) -> Vec<EventOutcome> {
        self.outcomes
    }

    /// Plays one physics step: the events due fire, the arms are commanded, the world
    /// steps. Returns whether steps remain.
    ///
    /// # Errors
    /// A simulator error.
    pub fn step(&mut self, sim: &mut impl Simulator) -> Result<bool, RobotError> {
        if self.finished() {
            return Ok(false);
        }
        let t = self.elapsed_secs();
        while let Some(&(time, arm, event)) = self.pending.get(self.next_event)
            && time <= t
        {
            let held = match event {
                GripperEvent::Open => {
                    sim.command_gripper(arm, max_opening_m())?;
                    None
                }
                GripperEvent::Close => sim.close_gripper(arm)?,
            };
            self.outcomes.push(EventOutcome { arm, time_secs: t, event, held });
            self.next_event += 1;
        }
        for trajectory in &self.trajectories {
            if let Some(q) = trajectory.at(t) {
                sim.command_arm(trajectory.arm, &q)?;
            }
        }
        sim.step(1)?;
        self.step += 1;
        Ok(!self.finished())
    }
}

/// Joint positions that put the tool of `arm` at each of `poses` in turn, each IK solve
/// seeded by the previous solution (the first by `start`). With `from_start`, the first
/// solution must also lie near `start`.
///
/// # Errors
/// The index of the first pose that fails and why: its IK error, or
/// [`RobotError::Discontinuous`] where a joint would jump more than
/// [`MAX_JOINT_STEP_RAD`] from the previous solution (an IK branch change the path would
/// sweep through).
pub fn follow_poses<'p>(
    sim: &impl Simulator,
    arm: Arm,
    start: &[f64],
    poses: impl IntoIterator<Item = &'p Isometry3<f64>>,
    from_start: bool,
    ik: &IkParams,
) -> Result<Vec<Vec<f64>>, (usize, RobotError)> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for (i, pose) in poses.into_iter().enumerate() {
        let seed = out.last().map_or(start, Vec::as_slice);
        let q = solve_tool_ik(sim, arm, pose, seed, ik).map_err(|e| (i, e))?;
        let jump = q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if (i > 0 || from_start) && jump > MAX_JOINT_STEP_RAD {
            return Err((i, RobotError::Discontinuous { position: pose.translation.vector.into(), jump_rad: jump }));
        }
        out.push(q);
    }
    Ok(out)
}

/// Joint waypoints that move the tool of `arm` from where `start` puts it along a
/// straight line (positions linear, rotations by slerp) to `target`, at most `spacing_m`
/// (and 0.1 rad) apart; a `spacing_m` below [`MIN_SPACING_M`] (or not a number) counts
/// as [`MIN_SPACING_M`].
///
/// # Errors
/// [`RobotError::Waypoint`] for the first waypoint IK cannot reach, naming its position,
/// or [`RobotError::Discontinuous`] (see [`follow_poses`]).
pub fn line_waypoints(
    sim: &impl Simulator,
    arm: Arm,
    start: &[f64],
    target: &Isometry3<f64>,
    spacing_m: f64,
    ik: &IkParams,
) -> Result<Vec<Vec<f64>>, RobotError> {
    let from = sim.pr2().tool_pose(arm, sim.torso_m(), start);
    let distance = (target.translation.vector - from.translation.vector).norm();
    let angle = from.rotation.angle_to(&target.rotation);
    let n = ((distance / spacing_m.max(MIN_SPACING_M)).max(angle / 0.1).ceil() as usize).max(1);
    let poses: Vec<Isometry3<f64>> = (1..=n)
        .map(|k| {
            let w = k as f64 / n as f64;
            Isometry3::from_parts(
                (from.translation.vector.lerp(&target.translation.vector, w)).into(),
                from.rotation.try_slerp(&target.rotation, w, 1e-9).unwrap_or(target.rotation),
            )
        })
        .collect();
    follow_poses(sim, arm, start, &poses, true, ik).map_err(|(i, e)| match e {
        RobotError::Discontinuous { .. } => e,
        other => RobotError::Waypoint { position: poses[i].translation.vector.into(), reason: other.to_string() },
    })
}

/// The smallest spacing of [`line_waypoints`], metres.
pub const MIN_SPACING_M: f64 = 1e-3;

/// The largest joint change allowed between neighbouring waypoints of a path, radians.
pub const MAX_JOINT_STEP_RAD: f64 = 0.6;

/// Times for `waypoints` (after `start`) so that the tool moves with a smooth (cosine)
/// speed profile along them, no joint faster than `speed_fraction` of its limit and the
/// whole move no shorter than `min_duration_secs`. Returns the time of each waypoint
/// from the start of the move.
#[must_use]
pub fn smooth_times(
    start: &[f64],
    waypoints: &[Vec<f64>],
    velocity_limits: &[f64],
    speed_fraction: f64,
    min_duration_secs: f64,
) -> Vec<f64> {
    // Progress along the path by the slowest joint's share of each leg's time.
    let mut leg_times = Vec::with_capacity(waypoints.len());
    let mut previous = start;
    for q in waypoints {
        let leg = q
            .iter()
            .zip(previous)
            .zip(velocity_limits)
            .map(|((a, b), v)| (a - b).abs() / (v.max(1e-3) * speed_fraction))
            .fold(0.0, f64::max);
        leg_times.push(leg);
        previous = q;
    }
    let total: f64 = leg_times.iter().sum();
    // A cosine profile's peak speed is π/2 times its mean.
    let duration = (total * std::f64::consts::FRAC_PI_2).max(min_duration_secs);
    let mut progress = 0.0;
    leg_times
        .iter()
        .map(|leg| {
            progress += leg;
            let s = if total > 0.0 { progress / total } else { 1.0 };
            // Inverse of s = (1 - cos πτ)/2.
            duration * (1.0 - 2.0 * s).clamp(-1.0, 1.0).acos() / std::f64::consts::PI
        })
        .collect()
}

/// How straight-line tool moves go.
#[derive(Debug, Clone, PartialEq)]
pub struct LineParams {
    /// Largest distance between IK waypoints, metres (at least [`MIN_SPACING_M`]: less
    /// counts as that).
    pub spacing_m: f64,
    /// Fraction of each joint's velocity limit used at the peak of a move.
    pub speed_fraction: f64,
    /// Shortest duration of a move, seconds.
    pub min_duration_secs: f64,
    /// Time given to the joints to settle after a move, seconds.
    pub settle_secs: f64,
    /// IK settings.
    pub ik: IkParams,
}

impl Default for LineParams {
    fn default() -> Self {
        Self {
            spacing_m: 0.01,
            speed_fraction: 0.3,
            min_duration_secs: 0.3,
            settle_secs: 0.15,
            ik: IkParams::default(),
        }
    }
}

/// Moves the tool of `arm` along a straight line to `target` with a smooth speed profile.
/// Returns the simulated seconds taken.
///
/// # Errors
/// As [`line_waypoints`] (nothing moves then), or a simulator error.
pub fn move_tool_line(
    sim: &mut impl Simulator,
    arm: Arm,
    target: &Isometry3<f64>,
    params: &LineParams,
) -> Result<f64, RobotError> {
    let start = sim.arm_joints(arm)?;
    let joints = line_waypoints(sim, arm, &start, target, params.spacing_m, &params.ik)?;
    let limits = sim.pr2().arm(arm).velocity_limits();
    let mut times_secs = vec![0.0];
    times_secs.extend(smooth_times(&start, &joints, &limits, params.speed_fraction, params.min_duration_secs));
    let mut all = vec![start];
    all.extend(joints);
    let t0 = sim.time_secs();
    play(sim, &[JointTrajectory { arm, times_secs, joints: all, events: Vec::new() }], params.settle_secs)?;
    Ok(sim.time_secs() - t0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trajectory() -> JointTrajectory {
        JointTrajectory {
            arm: Arm::Left,
            times_secs: vec![0.0, 1.0, 3.0],
            joints: vec![vec![0.0; 7], vec![1.0; 7], vec![-1.0; 7]],
            events: vec![(3.5, GripperEvent::Open)],
        }
    }

    #[test]
    fn trajectories_interpolate_between_waypoints_and_hold_at_the_ends() {
        let t = trajectory();
        assert_eq!(t.at(-1.0).unwrap(), vec![0.0; 7]);
        assert!((t.at(0.25).unwrap()[3] - 0.25).abs() < 1e-12);
        assert!((t.at(2.0).unwrap()[0] - 0.0).abs() < 1e-12);
        assert_eq!(t.at(9.0).unwrap(), vec![-1.0; 7]);
        assert!((t.duration_secs() - 3.5).abs() < 1e-12, "the last event counts");
        // 1 rad/s then 1 rad/s against limits of 2 rad/s.
        assert!((t.peak_speed_fraction(&[2.0; 7]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn smooth_times_rise_to_the_duration_the_speed_limits_allow() {
        let start = vec![0.0; 7];
        let waypoints: Vec<Vec<f64>> = (1..=10).map(|k| vec![0.1 * f64::from(k); 7]).collect();
        let limits = [1.0; 7];
        let times = smooth_times(&start, &waypoints, &limits, 0.5, 0.1);
        assert!(times.windows(2).all(|w| w[1] > w[0]));
        // 1 rad at 0.5 rad/s is 2 s at constant speed; a cosine profile takes π/2 times that.
        assert!((times[9] - std::f64::consts::PI).abs() < 1e-9, "{}", times[9]);
        let mut all = vec![0.0];
        all.extend(&times);
        let mut joints = vec![start];
        joints.extend(waypoints);
        let t = JointTrajectory { arm: Arm::Left, times_secs: all, joints, events: Vec::new() };
        assert!(t.peak_speed_fraction(&limits) <= 0.5 + 0.02, "{}", t.peak_speed_fraction(&limits));
        // A move too short for its floor takes the floor.
        let short = smooth_times(&[0.0; 7], &[vec![1e-4; 7]], &limits, 0.5, 0.3);
        assert!((short[0] - 0.3).abs() < 1e-12);
    }
}
