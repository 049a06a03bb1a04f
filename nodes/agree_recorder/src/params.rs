//! Parameters of agree_recorder (defaults: `config/recorder.yaml`).

use crate::segment::SegmentParams;
use agree_runtime::{check_range, NodeInfo, NodeParams, ParamError};
use serde::Deserialize;

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "agree_recorder",
    defaults: &[(
        "config/recorder.yaml",
        include_str!("../../../config/recorder.yaml"),
    )],
};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StorageParams {
    pub flush_interval_s: f64,
    pub max_file_size_mb: f64,
    pub max_file_duration_s: f64,
    pub humble: bool,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionParams {
    pub enabled: bool,
    pub exercise: String,
    pub repetitions: u32,
    pub start_speed: f64,
    pub stop_speed: f64,
    pub start_hold_s: f64,
    pub still_s: f64,
    pub min_duration_s: f64,
    pub pre_roll_s: f64,
    pub return_deg: f64,
    pub ask_simulator: bool,
}

impl SessionParams {
    pub fn segmenter(&self) -> SegmentParams {
        SegmentParams {
            start_speed: self.start_speed,
            stop_speed: self.stop_speed,
            start_hold_s: self.start_hold_s,
            still_s: self.still_s,
            min_duration_s: self.min_duration_s,
            pre_roll_s: self.pre_roll_s,
            return_tolerance: self.return_deg.to_radians(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderParams {
    pub output: String,
    pub topics: Vec<String>,
    pub storage: StorageParams,
    pub session: SessionParams,
}

impl NodeParams for RecorderParams {
    fn validate(&self) -> Result<(), ParamError> {
        let invalid = |name: &str, m: &str| ParamError::Invalid {
            name: name.into(),
            origin: "validation".into(),
            message: m.into(),
        };
        if self.topics.is_empty() {
            return Err(invalid("topics", "name at least one topic"));
        }
        if let Some(t) = self.topics.iter().find(|t| !t.starts_with('/')) {
            return Err(invalid(
                "topics",
                &format!("`{t}` must be an absolute name"),
            ));
        }
        check_range(
            "storage.flush_interval_s",
            self.storage.flush_interval_s,
            0.01,
            60.0,
        )?;
        check_range(
            "storage.max_file_size_mb",
            self.storage.max_file_size_mb,
            0.0,
            1e6,
        )?;
        check_range(
            "storage.max_file_duration_s",
            self.storage.max_file_duration_s,
            0.0,
            1e7,
        )?;
        let s = &self.session;
        check_range("session.repetitions", s.repetitions, 1, 100)?;
        check_range("session.stop_speed", s.stop_speed, 1e-4, s.start_speed)?;
        check_range("session.min_duration_s", s.min_duration_s, 0.0, 60.0)?;
        if s.enabled && !self.topics.iter().any(|t| t == "/joint_states") {
            return Err(invalid(
                "topics",
                "a teaching session needs /joint_states among the topics",
            ));
        }
        Ok(())
    }
}
