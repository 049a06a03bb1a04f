//! The AGREE exoskeleton with the human arm in it: modified-DH kinematics ([`kinematics`]), rigid-body
//! dynamics ([`dynamics`]), and the parameters that build both from `config/agree_model.yaml`
//! ([`params`]). One implementation, used by the simulator, the learner's metrics and the scheduler.

pub mod dynamics;
pub mod kinematics;
pub mod params;

pub use dynamics::{Dynamics, Inertial};
pub use kinematics::{Chain, DhRow};
pub use params::{ArmModel, HumanParams, JointLimits, ModelParams};
