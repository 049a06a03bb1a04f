//! The AGREE exoskeleton with the human arm in it: modified-DH kinematics ([`kinematics`]), rigid-body
//! dynamics ([`dynamics`]), and the parameters that build both from `config/agree_model.yaml`
//! ([`params`]), and the trajectory maths every node that makes or plays a trajectory uses
//! ([`spline`]). One implementation, used by the simulator, the learner, the scheduler and the player.
//! [`urdf`] writes the same model as URDF for ROS 2's tools.

pub mod drive;
pub mod dynamics;
pub mod kinematics;
pub mod params;
pub mod spline;
pub mod urdf;

pub use dynamics::{Dynamics, Inertial, JointVector};
pub use kinematics::{Chain, DhRow, JointFrame};

/// AGREE's joints: three of the shoulder and the elbow's flexion.
pub const DOF: usize = 4;

/// The dynamics of the AGREE arm.
pub type ArmDynamics = Dynamics<DOF>;
pub use params::{ArmModel, HumanParams, JointLimits, ModelError, ModelParams};
