//! Parameters of agree_recorder (defaults: `config/recorder.yaml`).

use agree_data::segment::SegmentParams;
use agree_runtime::{check_range, NodeInfo, NodeParams, ParamError};
use serde::Deserialize;
use std::path::PathBuf;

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
    /// How repetitions are cut out of `/joint_states`.
    pub segment: SegmentParams,
    pub ask_simulator: bool,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecorderParams {
    /// The bag to write; None (`""`): `agree_bag_<UTC date-time>` in the working directory.
    #[serde(deserialize_with = "agree_runtime::params::empty_is_none")]
    pub output: Option<PathBuf>,
    pub topics: Vec<String>,
    pub storage: StorageParams,
    pub session: SessionParams,
}

impl NodeParams for RecorderParams {
    type Built = ();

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
        let g = &s.segment;
        check_range(
            "session.segment.stop_speed",
            g.stop_speed,
            1e-4,
            g.start_speed,
        )?;
        check_range(
            "session.segment.min_duration_s",
            g.min_duration_s,
            0.0,
            60.0,
        )?;
        if s.enabled && !self.topics.iter().any(|t| t == "/joint_states") {
            return Err(invalid(
                "topics",
                "a teaching session needs /joint_states among the topics",
            ));
        }
        Ok(())
    }
}
