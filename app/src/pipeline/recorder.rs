//! Recording a demonstration: an [`Observer`] that samples both arms (tool pose,
//! gripper opening, joints) into a demo library's streaming writer.

use lfd_demos::write::{ArmSpec, DemoWriter};
use lfd_demos::{ArmSample, DemoError};
use lfd_robot::RobotError;
use lfd_robot::pr2::{Arm, Pr2};
use lfd_robot::sim::Simulator;

use super::observe::Observer;
use super::pose::pose_of;

/// Arm samples per simulated second.
pub const SAMPLE_HZ: f64 = 20.0;

/// The arm declarations of a recording of the PR2 `pr2`: both arms.
#[must_use]
pub fn arm_specs(pr2: &Pr2) -> Vec<ArmSpec> {
    Arm::BOTH
        .iter()
        .map(|&arm| ArmSpec {
            arm: arm.name().to_owned(),
            joint_names: pr2.arm(arm).joints.iter().map(|j| j.name.clone()).collect(),
        })
        .collect()
}

/// A recording in progress: samples go to the writer, times count from its start.
pub struct Recorder {
    writer: DemoWriter,
    start_secs: Option<f64>,
    /// The first error met, reported by [`Recorder::into_writer`].
    failed: Option<DemoError>,
}

impl Recorder {
    /// Records into `writer` (whose arms are [`arm_specs`]).
    #[must_use]
    pub fn new(writer: DemoWriter) -> Self {
        Self { writer, start_secs: None, failed: None }
    }

    /// Marks the start of a segment now (simulated time); before the first sample this
    /// is the start itself.
    ///
    /// # Errors
    /// A writer that has failed.
    pub fn mark(&mut self, sim: &impl Simulator, label: &str) -> Result<(), DemoError> {
        let start = self.start_secs.unwrap_or(sim.time_secs());
        self.writer.mark(((sim.time_secs() - start).max(0.0) * 1e9).round() as u64, label)
    }

    /// Stops recording and hands back the writer (to finish or discard).
    ///
    /// # Errors
    /// The first writer or simulator error met while sampling; the recording is
    /// discarded then, since it has a gap.
    pub fn into_writer(self) -> Result<DemoWriter, DemoError> {
        match self.failed {
            Some(e) => {
                let _ = self.writer.discard();
                Err(e)
            }
            None => Ok(self.writer),
        }
    }
}

impl<S: Simulator> Observer<S> for Recorder {
    fn observe(&mut self, sim: &S) {
        if self.failed.is_some() {
            return;
        }
        let start = *self.start_secs.get_or_insert(sim.time_secs());
        let time_ns = ((sim.time_secs() - start) * 1e9).round() as u64;
        for arm in Arm::BOTH {
            let pushed = arm_sample(sim, arm, time_ns)
                .map_err(|e| DemoError::field(&format!("arms.{}", arm.name()), format!("sampling the simulator: {e}")))
                .and_then(|s| self.writer.push(arm.name(), s));
            if let Err(e) = pushed {
                self.failed = Some(e);
                return;
            }
        }
    }
}

/// One sample of `arm` as the simulator has it now.
///
/// # Errors
/// A simulator error.
pub fn arm_sample(sim: &impl Simulator, arm: Arm, time_ns: u64) -> Result<ArmSample, RobotError> {
    let joints = sim.arm_joints(arm)?;
    let pose = sim.pr2().tool_pose(arm, sim.torso_m(), &joints);
    Ok(ArmSample { time_ns, world_from_tool: pose_of(&pose), gripper_m: sim.gripper_opening(arm)?, joints })
}
