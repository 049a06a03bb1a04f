//! Parameters of the agree_session node (defaults: `config/session.yaml`).

use agree_runtime::{NodeInfo, NodeParams, ParamError};
use serde::Deserialize;
use std::path::PathBuf;

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "therapy_session",
    defaults: &[
        agree_model::params::DEFAULTS,
        (
            "config/session.yaml",
            include_str!("../../../config/session.yaml"),
        ),
    ],
};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionParams {
    pub diagnostics: agree_runtime::health::LossThresholds,
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub report_dir: Option<PathBuf>,
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub bag: Option<PathBuf>,
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub learner_output_dir: Option<PathBuf>,
    pub demonstrations: u32,
    pub play_learned: bool,
    pub scheduled_exercises: u32,
    pub rest_between_s: f64,
    pub timeout_s: f64,
    pub closing_wait_s: f64,
    pub health_wait_s: f64,
    pub comparison_wait_s: f64,
    pub exercise_timeout_s: f64,
    /// The session begins with the active assessment: it waits for the measured profile.
    pub assessment: bool,
    pub assessment_timeout_s: f64,
    /// The measured profile's YAML (derivations, gaps) for the report.
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub assessment_profile: Option<PathBuf>,
    /// The profile the patient had before the assessment, shown beside the measured one.
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub previous_profile: Option<PathBuf>,
    pub estop_on_violation: bool,
    pub model: agree_model::ModelParams,
    pub human: agree_model::HumanParams,
}

impl SessionParams {
    pub fn script(&self) -> Script {
        Script {
            demonstrations: self.demonstrations,
            play_learned: self.play_learned,
            scheduled_exercises: self.scheduled_exercises,
            rest_between_s: self.rest_between_s,
            timeout_s: self.timeout_s,
            closing_wait_s: self.closing_wait_s,
            health_wait_s: self.health_wait_s,
            comparison_wait_s: self.comparison_wait_s,
            exercise_timeout_s: self.exercise_timeout_s,
            assessment: self.assessment,
            assessment_timeout_s: self.assessment_timeout_s,
        }
    }
}

/// What the session does, and how long it waits for each step.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pub demonstrations: u32,
    pub play_learned: bool,
    pub scheduled_exercises: u32,
    pub rest_between_s: f64,
    pub timeout_s: f64,
    pub closing_wait_s: f64,
    /// After the last exercise, at least this long: every node's next /diagnostics report
    /// (once a second) arrives, so a fault in the last exercise is in the health section.
    pub health_wait_s: f64,
    pub comparison_wait_s: f64,
    pub exercise_timeout_s: f64,
    /// Begin with the assessment; its wait is its own, and `timeout_s` counts from its end.
    pub assessment: bool,
    pub assessment_timeout_s: f64,
}

impl NodeParams for SessionParams {
    type Built = ();

    /// The script's ranges are declared in config/session.yaml and checked before this.
    fn validate(&self) -> Result<(), ParamError> {
        agree_model::ArmModel::new(&self.model, &self.human)
            .map_err(|e| ParamError::invalid("model", e.to_string()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    agree_runtime::every_number_declares_its_range!(NODE_INFO);

    #[test]
    fn the_config_file_holds_the_script_defaults() {
        let c = NODE_INFO
            .resolve::<SessionParams>(["agree_session"])
            .unwrap();
        let s = c.params.script();
        assert_eq!((s.demonstrations, s.scheduled_exercises), (5, 4));
        assert!(s.play_learned);
    }

    #[test]
    fn a_bad_value_is_named() {
        let e = NODE_INFO
            .resolve::<SessionParams>(["x", "--ros-args", "-p", "rest_between_s:=-1.0"])
            .unwrap_err();
        assert!(e.to_string().contains("rest_between_s"), "{e}");
    }
}
