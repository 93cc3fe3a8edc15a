//! A simulator under observation: every call passes through, and as simulated time
//! steps an observer sees the world at a fixed rate. Demo recording and the live viewer
//! are observers, so teleoperation, scripted demonstrations and replays drive an observed
//! simulator exactly as they drive the bare one.

use lfd_robot::RobotError;
use lfd_robot::camera::CameraFrame;
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::sim::{Held, ObjectIds, RopeSpec, Simulator, TowelSpec};
use nalgebra::{Isometry3, Point3};

/// Something that looks at the world as it runs.
pub trait Observer<S: Simulator> {
    /// Called once when observation starts and then at the observation rate.
    fn observe(&mut self, sim: &S);
}

impl<S: Simulator, F: FnMut(&S)> Observer<S> for F {
    fn observe(&mut self, sim: &S) {
        self(sim);
    }
}

/// `sim` watched by `observer` every `1/hz` simulated seconds.
pub struct Observed<'a, S: Simulator, O: Observer<S>> {
    sim: &'a mut S,
    observer: O,
    every_steps: usize,
    steps_since: usize,
}

impl<'a, S: Simulator, O: Observer<S>> Observed<'a, S, O> {
    /// Starts observing `sim` at `hz` observations per simulated second; the first one is
    /// made now.
    pub fn new(sim: &'a mut S, hz: f64, mut observer: O) -> Self {
        let every_steps = ((1.0 / hz) / sim.time_step_secs()).round().max(1.0) as usize;
        observer.observe(sim);
        Self { sim, observer, every_steps, steps_since: 0 }
    }

    /// Stops observing and hands the observer back.
    pub fn into_observer(self) -> O {
        self.observer
    }
}

impl<S: Simulator, O: Observer<S>> Simulator for Observed<'_, S, O> {
    fn time_step_secs(&self) -> f64 {
        self.sim.time_step_secs()
    }
    fn time_secs(&self) -> f64 {
        self.sim.time_secs()
    }
    fn reset(&mut self) -> Result<(), RobotError> {
        Err(RobotError::Simulator("the world cannot be reset while it is observed (recorded or streamed)".into()))
    }
    fn step(&mut self, steps: usize) -> Result<(), RobotError> {
        for _ in 0..steps {
            self.sim.step(1)?;
            self.steps_since += 1;
            if self.steps_since >= self.every_steps {
                self.steps_since = 0;
                self.observer.observe(self.sim);
            }
        }
        Ok(())
    }
    fn pr2(&self) -> &Pr2 {
        self.sim.pr2()
    }
    fn torso_m(&self) -> f64 {
        self.sim.torso_m()
    }
    fn arm_joints(&self, arm: Arm) -> Result<Vec<f64>, RobotError> {
        self.sim.arm_joints(arm)
    }
    fn reset_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.sim.reset_arm(arm, q)
    }
    fn command_arm(&mut self, arm: Arm, q: &[f64]) -> Result<(), RobotError> {
        self.sim.command_arm(arm, q)
    }
    fn command_gripper(&mut self, arm: Arm, opening_m: f64) -> Result<(), RobotError> {
        self.sim.command_gripper(arm, opening_m)
    }
    fn gripper_opening(&self, arm: Arm) -> Result<f64, RobotError> {
        self.sim.gripper_opening(arm)
    }
    fn close_gripper(&mut self, arm: Arm) -> Result<Option<Held>, RobotError> {
        self.sim.close_gripper(arm)
    }
    fn held(&self, arm: Arm) -> Option<Held> {
        self.sim.held(arm)
    }
    fn add_rope(&mut self, spec: &RopeSpec, centre_line: &[Point3<f64>]) -> Result<(), RobotError> {
        self.sim.add_rope(spec, centre_line)
    }
    fn rope_centre_line(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        self.sim.rope_centre_line()
    }
    fn add_towel(&mut self, spec: &TowelSpec, world_from_towel: &Isometry3<f64>) -> Result<(), RobotError> {
        self.sim.add_towel(spec, world_from_towel)
    }
    fn towel_nodes(&self) -> Result<Option<Vec<Point3<f64>>>, RobotError> {
        self.sim.towel_nodes()
    }
    fn hold_towel_nodes(&mut self, nodes: &[usize], handle: &Point3<f64>) -> Result<(), RobotError> {
        self.sim.hold_towel_nodes(nodes, handle)
    }
    fn move_towel_handle(&mut self, handle: &Point3<f64>) -> Result<(), RobotError> {
        self.sim.move_towel_handle(handle)
    }
    fn clear_objects(&mut self) -> Result<(), RobotError> {
        self.sim.clear_objects()
    }
    fn capture(&mut self) -> Result<CameraFrame, RobotError> {
        self.sim.capture()
    }
    fn object_ids(&self) -> ObjectIds {
        self.sim.object_ids()
    }
}
