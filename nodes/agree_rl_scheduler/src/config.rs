//! Parameters of the agree_rl_scheduler node and commands (defaults: `config/rl_scheduler.yaml`
//! and `config/agree_model.yaml`).

use crate::env::EnvParams;
use crate::lattice::LatticeParams;
use crate::train::TrainParams;
use agree_model::{ArmModel, HumanParams, ModelParams};
use agree_runtime::{NodeInfo, NodeParams, ParamError};
use serde::Deserialize;
use std::path::PathBuf;

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "agree_rl_scheduler",
    defaults: &[
        (
            agree_model::params::DEFAULTS_FILE,
            agree_model::params::DEFAULTS_YAML,
        ),
        (
            "config/rl_scheduler.yaml",
            include_str!("../../../config/rl_scheduler.yaml"),
        ),
    ],
};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SchedulerParams {
    /// Patient profile YAML read at start (a PatientProfile message replaces it).
    pub profile_file: PathBuf,
    /// Start from the first PatientProfile received (the recorder's assessment), not from
    /// `profile_file`.
    pub wait_for_assessment: bool,
    /// Directory of a trained policy; None (`""`) = train one at start (and keep it in the state).
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub policy_dir: Option<PathBuf>,
    /// Where each patient's ladder position and history are kept; None (`""`) = $ROS_HOME or
    /// ~/.ros, then agree_rl_scheduler.
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub state_dir: Option<PathBuf>,
    /// Exercise name put on each ExerciseTarget.
    pub exercise: String,
    /// Largest final hand error of a completed exercise that still counts as reached, m.
    pub success_tolerance_m: f64,
    /// Publish the profile in use on /agree/patient_profile (latched) for the player.
    pub publish_profile: bool,
    pub lattice: LatticeParams,
    pub env: EnvParams,
    pub train: TrainParams,
    pub model: ModelParams,
    pub human: HumanParams,
}

fn invalid(name: &str, message: impl Into<String>) -> ParamError {
    ParamError::Invalid {
        name: name.to_string(),
        origin: "the merged parameters".to_string(),
        message: message.into(),
    }
}

impl NodeParams for SchedulerParams {
    type Built = ArmModel;

    fn validate(&self) -> Result<ArmModel, ParamError> {
        check(self)
    }
}

/// The checks of every scheduler parameter group, also used by the commands; the arm model
/// they built.
pub fn check(p: &SchedulerParams) -> Result<ArmModel, ParamError> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(name, format!("{v}: must be > 0")))
        }
    };
    positive("lattice.step_m", p.lattice.step_m)?;
    if p.lattice.limit_margin_deg.is_nan() || p.lattice.limit_margin_deg < 0.0 {
        return Err(invalid("lattice.limit_margin_deg", "must be >= 0"));
    }
    positive("success_tolerance_m", p.success_tolerance_m)?;
    let model = ArmModel::new(&p.model, &p.human).map_err(|e| invalid("model", e.to_string()))?;
    p.env
        .check(&model.limits)
        .map_err(|(name, message)| invalid(&name, message))?;
    let a = &p.train.agent;
    if !(a.gamma > 0.0 && a.gamma < 1.0) {
        return Err(invalid(
            "train.agent.gamma",
            format!("{}: must be in (0, 1)", a.gamma),
        ));
    }
    if !(a.tau > 0.0 && a.tau <= 1.0) {
        return Err(invalid(
            "train.agent.tau",
            format!("{}: must be in (0, 1]", a.tau),
        ));
    }
    positive("train.agent.actor_lr", a.actor_lr)?;
    positive("train.agent.critic_lr", a.critic_lr)?;
    if a.batch == 0 || a.buffer < a.batch {
        return Err(invalid(
            "train.agent.batch",
            "must be > 0 and at most train.agent.buffer",
        ));
    }
    if a.hidden.is_empty() || a.hidden.contains(&0) {
        return Err(invalid(
            "train.agent.hidden",
            format!("{:?}: widths > 0", a.hidden),
        ));
    }
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults live in config/rl_scheduler.yaml only; a few of seed 000's values.
    #[test]
    fn the_config_file_holds_the_defaults() {
        let c = NODE_INFO.resolve::<SchedulerParams>(["s"]).unwrap();
        assert_eq!(c.params.lattice.step_m, 0.05);
        assert_eq!(c.params.train.algo, crate::agent::Algo::Td3);
        assert_eq!(c.params.train.agent.hidden, [64, 64]);
        assert_eq!(
            c.params.profile_file,
            std::path::Path::new(crate::CASE_STUDY_FILE)
        );
        assert!(!c.params.wait_for_assessment);
    }

    #[test]
    fn a_bad_value_is_named() {
        let e = NODE_INFO
            .resolve::<SchedulerParams>(["s", "--ros-args", "-p", "env.speed_fraction:=1.5"])
            .unwrap_err();
        assert!(e.to_string().contains("env.speed_fraction"), "{e}");
        let e = NODE_INFO
            .resolve::<SchedulerParams>(["s", "--ros-args", "-p", "train.algo:=ppo"])
            .unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("train.algo") && e.contains("ddpg") && e.contains("ppo"),
            "{e}"
        );
    }
}
