//! The PR2 and its world: the robot description, kinematics, the simulator bridge and
//! scenes with ground truth.

pub mod camera;
pub mod error;
pub mod kinematics;
pub mod model;
pub mod motion;
pub mod pr2;
pub mod scene;
pub mod script;
pub mod sim;
pub mod teleop;

pub use error::RobotError;
pub use kinematics::{IkParams, IkSolution, solve_ik};
pub use model::{Chain, Joint, JointKind, Limits, RobotModel};
