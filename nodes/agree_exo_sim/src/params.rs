//! Parameters of agree_exo_sim (defaults: `config/exo_sim.yaml`).

use agree_runtime::{check_range, NodeInfo, NodeParams, ParamError};
use serde::Deserialize;

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "agree_exo_sim",
    defaults_yaml: include_str!("../../../config/exo_sim.yaml"),
    defaults_file: "config/exo_sim.yaml",
};

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MotionParams {
    pub center: Vec<f64>,
    pub amplitude: Vec<f64>,
    pub period_s: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExoSimParams {
    pub rate_hz: f64,
    pub joint_names: Vec<String>,
    pub frame_id: String,
    pub max_cycles: u64,
    pub wait_for_subscribers: u32,
    pub wait_timeout_s: f64,
    pub motion: MotionParams,
}

impl NodeParams for ExoSimParams {
    fn validate(&self) -> Result<(), ParamError> {
        check_range("rate_hz", self.rate_hz, 1.0, 5000.0)?;
        check_range("wait_timeout_s", self.wait_timeout_s, 0.0, 3600.0)?;
        let n = self.joint_names.len();
        if n == 0 {
            return Err(invalid("joint_names", "must name at least one joint"));
        }
        for (name, v) in [
            ("motion.center", &self.motion.center),
            ("motion.amplitude", &self.motion.amplitude),
            ("motion.period_s", &self.motion.period_s),
        ] {
            if v.len() != n {
                return Err(invalid(
                    name,
                    &format!("has {} values for {n} joints", v.len()),
                ));
            }
        }
        for p in &self.motion.period_s {
            check_range("motion.period_s", *p, 0.1, 3600.0)?;
        }
        Ok(())
    }
}

fn invalid(name: &str, message: &str) -> ParamError {
    ParamError::Invalid {
        name: name.to_string(),
        origin: "validation".into(),
        message: message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_runtime::NodeConfig;

    #[test]
    fn embedded_defaults_are_complete_and_valid() {
        let c = NodeConfig::<ExoSimParams>::from_args(&NODE_INFO, ["agree_exo_sim"]).unwrap();
        assert_eq!(c.params.rate_hz, 1000.0);
        assert_eq!(c.params.joint_names, agree_msgs::JOINT_NAMES);
    }

    #[test]
    fn mismatched_lengths_are_rejected() {
        let e = NodeConfig::<ExoSimParams>::from_args(
            &NODE_INFO,
            ["x", "--ros-args", "-p", "motion.center:=[0.0]"],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("motion.center"), "{e}");
    }
}
