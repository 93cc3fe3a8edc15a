//! Teleop primitives on a kinematic stand-in for the simulator: no Python needed.

use lfd_robot::camera::CameraFrame;
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::sim::{Held, ObjectIds, RopeSpec, Simulator, TowelSpec};
use lfd_robot::teleop::{Jog, JogFrame, MotionParams, home, jog, jogged, tool_pose};
use lfd_robot::{RobotError, kinematics::random_configuration};
use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;

/// Joints follow their targets at their velocity limits; nothing else exists.
struct Kinematic {
    pr2: Pr2,
    q: [Vec<f64>; 2],
    target: [Vec<f64>; 2],
    steps: usize,
    /// The largest step any command asked of a joint, as a fraction of its speed limit.
    fastest_rad_per_s: f64,
}

impl Kinematic {
    fn new() -> Self {
        let pr2 = Pr2::builtin().expect("built-in PR2");
        let home = |arm| pr2.home_configuration(arm, 0.2).expect("home");
        let q = [home(Arm::Left), home(Arm::Right)];
        Self { pr2, target: q.clone(), q, steps: 0, fastest_rad_per_s: 0.0 }
    }
}

impl Simulator for Kinematic {
    fn time_step_secs(&self) -> f64 {
        1.0 / 240.0
    }
    fn time_secs(&self) -> f64 {
        self.steps as f64 / 240.0
    }
    fn reset(&mut self) -> Result<(), RobotError> {
        *self = Self::new();
        Ok(())
    }
    fn step(&mut self, steps: usize) -> Result<(), RobotError> {
        for _ in 0..steps {
            for arm in Arm::BOTH {
                let chain = self.pr2.arm(arm);
                for (k, j) in chain.joints.iter().enumerate() {
                    let max = j.velocity_limit / 240.0;
                    let wanted = self.target[arm.index()][k] - self.q[arm.index()][k];
                    // What the commands asked of the joint, before the limit holds it back.
                    self.fastest_rad_per_s = self.fastest_rad_per_s.max(wanted.abs() / max);
                    self.q[arm.index()][k] += wanted.clamp(-max, max);
                }
            }
            self.steps += 1;
        }
        Ok(())
    }
    fn pr2(&self) -> &Pr2 {
        &self.pr2
    }
    fn torso_m(&self) -> f64 {
        0.2
    }
    fn arm_joints(&self, arm: Arm) -> Result<Vec<f64>, RobotError> {
        Ok(self.q[arm.index()].clone())
    }
    fn reset_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.q[arm.index()] = q.to_vec();
        self.target[arm.index()] = q.to_vec();
        Ok(())
    }
    fn command_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.pr2.arm(arm).check("target", q, 1e-9)?;
        self.target[arm.index()] = q.to_vec();
        Ok(())
    }
    fn command_gripper(&mut self, _: Arm, _: f64) -> Result<(), RobotError> {
        Ok(())
    }
    fn gripper_opening(&self, _: Arm) -> Result<f64, RobotError> {
        Ok(0.08)
    }
    fn close_gripper(&mut self, _: Arm) -> Result<Option<Held>, RobotError> {
        Ok(None)
    }
    fn held(&self, _: Arm) -> Option<Held> {
        None
    }
    fn add_rope(&mut self, _: &RopeSpec, _: &[Point3<f64>]) -> Result<(), RobotError> {
        Err(RobotError::Simulator("no ropes here".into()))
    }
    fn rope_centre_line(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        Ok(None)
    }
    fn add_towel(&mut self, _: &TowelSpec, _: &Isometry3<f64>) -> Result<(), RobotError> {
        Err(RobotError::Simulator("no towels here".into()))
    }
    fn towel_nodes(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        Ok(None)
    }
    fn hold_towel_nodes(&mut self, _: &[usize], _: &Point3<f64>) -> Result<(), RobotError> {
        Ok(())
    }
    fn move_towel_handle(&mut self, _: &Point3<f64>) -> Result<(), RobotError> {
        Ok(())
    }
    fn clear_objects(&mut self) -> Result<(), RobotError> {
        Ok(())
    }
    fn capture(&mut self) -> Result<CameraFrame, RobotError> {
        Err(RobotError::Simulator("no camera here".into()))
    }
    fn object_ids(&self) -> ObjectIds {
        ObjectIds::default()
    }
}

#[test]
fn jogs_move_the_tool_by_the_asked_amount_in_either_frame() {
    let mut sim = Kinematic::new();
    let params = MotionParams::default();
    for (frame, translation, rotation) in [
        (JogFrame::World, [0.05, 0.0, 0.0], [0.0; 3]),
        (JogFrame::World, [0.0, -0.03, 0.02], [0.0, 0.0, 0.3]),
        (JogFrame::Tool, [0.02, 0.01, 0.0], [0.2, 0.0, 0.0]),
    ] {
        let before = tool_pose(&sim, Arm::Left).unwrap();
        let step = Jog { translation_m: translation, rotation_rad: rotation, frame };
        let want = jogged(&before, &step);
        jog(&mut sim, Arm::Left, &step, &params).unwrap();
        let after = tool_pose(&sim, Arm::Left).unwrap();
        assert!((after.translation.vector - want.translation.vector).norm() < 1e-3, "{frame:?}");
        assert!(after.rotation.angle_to(&want.rotation) < 0.01, "{frame:?}");
    }
    // A tool-frame jog along x moves along the gripper's own axis (pointing down at home).
    let before = tool_pose(&sim, Arm::Right).unwrap();
    let forward =
        jogged(&before, &Jog { translation_m: [0.1, 0.0, 0.0], rotation_rad: [0.0; 3], frame: JogFrame::Tool });
    let moved = forward.translation.vector - before.translation.vector;
    assert!((moved - before.rotation * Vector3::x() * 0.1).norm() < 1e-12);
    // The smooth motions never asked a joint to go faster than its velocity limit.
    assert!(sim.fastest_rad_per_s <= 1.0 + 1e-9, "a command asked {:.2}x a joint's speed limit", sim.fastest_rad_per_s);
}

#[test]
fn an_unreachable_jog_is_refused_and_nothing_moves() {
    let mut sim = Kinematic::new();
    let before = sim.arm_joints(Arm::Right).unwrap();
    let err = jog(
        &mut sim,
        Arm::Right,
        &Jog { translation_m: [2.0, 0.0, 0.0], rotation_rad: [0.0; 3], frame: JogFrame::World },
        &MotionParams::default(),
    )
    .unwrap_err();
    assert!(matches!(err, RobotError::Unreachable { .. }), "{err}");
    assert_eq!(sim.arm_joints(Arm::Right).unwrap(), before);
}

#[test]
fn switching_arms_jogs_the_other_gripper_only() {
    let mut sim = Kinematic::new();
    let active = Arm::Left.other();
    assert_eq!((active, active.other()), (Arm::Right, Arm::Left));
    let idle_before = sim.arm_joints(active.other()).unwrap();
    let before = tool_pose(&sim, active).unwrap();
    let up = Jog { translation_m: [0.0, 0.0, 0.03], rotation_rad: [0.0; 3], frame: JogFrame::World };
    jog(&mut sim, active, &up, &MotionParams::default()).unwrap();
    assert!((tool_pose(&sim, active).unwrap().translation.z - before.translation.z - 0.03).abs() < 1e-3);
    assert_eq!(sim.arm_joints(active.other()).unwrap(), idle_before);
}

#[test]
fn home_returns_from_anywhere_the_short_way_round() {
    use std::f64::consts::{PI, TAU};
    let mut sim = Kinematic::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let home_q = sim.pr2.home_configuration(Arm::Left, 0.2).unwrap();
    let continuous: Vec<bool> = sim.pr2.arm(Arm::Left).joints.iter().map(|j| j.limits.is_none()).collect();
    assert!(continuous.iter().any(|&c| c), "the PR2's forearm and wrist roll are continuous");
    for wound in [0.0, 2.0 * TAU] {
        let mut q = random_configuration(sim.pr2.arm(Arm::Left), &mut rng);
        // Turns wound up on the continuous joints, as tool-frame jogs can.
        for (v, &c) in q.iter_mut().zip(&continuous) {
            if c {
                *v += wound;
            }
        }
        sim.reset_arm(Arm::Left, &q).unwrap();
        home(&mut sim, Arm::Left, &MotionParams::default()).unwrap();
        let reached = sim.arm_joints(Arm::Left).unwrap();
        for (k, ((a, b), start)) in reached.iter().zip(&home_q).zip(&q).enumerate() {
            let d = a - b;
            if continuous[k] {
                assert!((d - TAU * (d / TAU).round()).abs() < 3e-3, "joint {k}: {a} is not the angle {b}");
                assert!((a - start).abs() <= PI + 3e-3, "joint {k} unwound from {start} to {a}");
            } else {
                assert!(d.abs() < 3e-3, "joint {k}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn a_player_stepped_with_pauses_ends_where_play_ends() {
    use lfd_robot::motion::{GripperEvent, JointTrajectory, Player, play};
    let start = Kinematic::new();
    let home = start.pr2.home_configuration(Arm::Left, 0.2).expect("home");
    let mut bent = home.clone();
    bent[3] -= 0.3;
    bent[0] += 0.2;
    let trajectory = JointTrajectory {
        arm: Arm::Left,
        times_secs: vec![0.0, 1.0, 2.0],
        joints: vec![home.clone(), bent, home],
        events: vec![(0.5, GripperEvent::Close), (1.5, GripperEvent::Open)],
    };
    let mut whole = Kinematic::new();
    let played = play(&mut whole, std::slice::from_ref(&trajectory), 0.25).expect("play");
    let mut stepped = Kinematic::new();
    let mut player = Player::new(&stepped, vec![trajectory], 0.25).expect("player");
    // 2 s of trajectory, the step that commands its end, 0.25 s of settling.
    assert!((player.duration_secs() - (2.25 + 1.0 / 240.0)).abs() < 1e-9, "{}", player.duration_secs());
    // Stepping in uneven bursts, with pauses between (nothing steps while paused).
    let mut bursts = 0;
    while !player.finished() {
        for _ in 0..=(bursts % 7) {
            player.step(&mut stepped).expect("step");
        }
        bursts += 1;
    }
    assert!(!player.step(&mut stepped).expect("a finished player"));
    // A finished playback has played what it said it would.
    assert!((player.elapsed_secs() - player.duration_secs()).abs() < 1e-12);
    assert!((stepped.time_secs() - player.duration_secs()).abs() < 1e-9, "{}", stepped.time_secs());
    assert_eq!(stepped.steps, whole.steps);
    assert_eq!(stepped.q, whole.q);
    assert_eq!(player.outcomes(), &played[..]);
    assert_eq!(played.len(), 2);
}

#[test]
fn a_waypoint_out_of_limits_names_the_arm_the_waypoint_and_its_time() {
    use lfd_robot::motion::{JointTrajectory, Player};
    let sim = Kinematic::new();
    let home = sim.pr2.home_configuration(Arm::Right, 0.2).expect("home");
    let mut bent = home.clone();
    // The elbow flexes to -2.32 rad at most.
    bent[3] = -3.0;
    let trajectory =
        JointTrajectory { arm: Arm::Right, times_secs: vec![0.0, 1.5], joints: vec![home, bent], events: Vec::new() };
    let err = Player::new(&sim, vec![trajectory], 0.0).unwrap_err();
    assert!(
        matches!(err, RobotError::TrajectoryWaypoint { arm: Arm::Right, index: 1, time_secs: Some(t), .. } if (t - 1.5).abs() < 1e-12),
        "{err}"
    );
    let message = err.to_string();
    assert!(message.contains("right arm") && message.contains("waypoint 1 at 1.500 s"), "{message}");
    assert!(message.contains("r_elbow_flex_joint"), "{message}");
}

#[test]
fn a_playback_of_no_finite_length_or_past_a_day_is_refused_before_anything_moves() {
    use lfd_robot::motion::{JointTrajectory, MAX_PLAYBACK_SECS, Player};
    let sim = Kinematic::new();
    let home = sim.pr2.home_configuration(Arm::Right, 0.2).expect("home");
    let lasting = |end: f64| JointTrajectory {
        arm: Arm::Right,
        times_secs: vec![0.0, end],
        joints: vec![home.clone(), home.clone()],
        events: Vec::new(),
    };
    for (end, settle) in [(1e17, 0.0), (1.0, 1e17), (1.0, f64::NAN), (f64::INFINITY, 0.0), (1.0, -1.0)] {
        let Err(err) = Player::new(&sim, vec![lasting(end)], settle) else { panic!("{end} {settle}: played") };
        assert!(matches!(err, RobotError::PlaybackLength { .. }), "{end} {settle}: {err}");
        assert!(err.to_string().contains("at most 86400 s"), "{err}");
    }
    // A day is played, or at least is not refused.
    let day = Player::new(&sim, vec![lasting(MAX_PLAYBACK_SECS - 1.0)], 1.0).expect("a day");
    assert!((day.duration_secs() - MAX_PLAYBACK_SECS).abs() < 0.1, "{}", day.duration_secs());
}

#[test]
fn a_carry_moves_with_the_ik_settings_its_reach_was_checked_with() {
    use lfd_robot::kinematics::IkParams;
    use lfd_robot::motion::LineParams;
    use lfd_robot::script::{Carry, CarryHeights, perform, reachable_yaw};
    use lfd_robot::sim::Table;
    use lfd_robot::teleop::move_tool;
    use nalgebra::{Translation3, UnitQuaternion, Vector2};
    let (table, heights) = (Table::default(), CarryHeights::default());
    // Settings that reach a little farther than the default's, at the edge of the left
    // arm's reach pointing down.
    let ik = IkParams { position_tolerance_m: 0.03, rotation_tolerance_rad: 0.1, ..IkParams::default() };
    let line = LineParams { ik, ..LineParams::default() };
    let grasp = Point3::new(0.79, 0.2, 0.71);
    let carry = Carry { arm: Arm::Left, grasp_index: 4, grasp, yaw_rad: 0.0, path: vec![Vector2::new(0.79, 0.25)] };
    let approach = Isometry3::from_parts(
        Translation3::new(grasp.x, grasp.y, grasp.z + heights.grasp_above_rope_m + heights.approach_m),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), carry.yaw_rad) * lfd_robot::pr2::pointing_down(),
    );
    let mut sim = Kinematic::new();
    assert!(reachable_yaw(&sim, &carry, &table, &heights, &line.ik).is_some());
    assert!(move_tool(&mut sim, Arm::Left, &approach, &MotionParams::default()).is_err());
    // The approach and the descent go through: the gripper closes on nothing (no rope here).
    let err = perform(&mut Kinematic::new(), &carry, &table, &heights, &line).unwrap_err();
    assert!(err.to_string().contains("closed on nothing at rope point 4"), "{err}");
}
