//! `metadata.yaml` of a rosbag2 bag directory, written in `ros2 bag record`'s layout (version 9,
//! or 8 for Humble-era readers) and read leniently (other writers' bags).

use crate::error::BagError;
use crate::qos::{parse_qos_list, qos_yaml, BagVersion};
use agree_msgs::qos::QosSpec;
use serde_yaml_ng::Value;

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    pub name: String,
    /// ROS type, `sensor_msgs/msg/JointState`.
    pub ros_type: String,
    pub serialization_format: String,
    /// QoS offered by each publisher the recorder saw.
    pub offered_qos: Vec<QosSpec>,
    pub type_hash: String,
    pub message_count: u64,
}

/// One storage file of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct FileInfo {
    pub path: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
}

/// What metadata.yaml says about a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagInfo {
    pub version: u32,
    pub storage_identifier: String,
    pub starting_time_ns: u64,
    pub duration_ns: u64,
    pub message_count: u64,
    pub topics: Vec<TopicInfo>,
    pub files: Vec<FileInfo>,
    pub ros_distro: String,
    /// Free-form key/values (rosbag2's `custom_data`), e.g. the recorder's loss counts.
    pub custom_data: std::collections::BTreeMap<String, String>,
}

fn quoted(s: &str) -> String {
    // A YAML double-quoted scalar.
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl BagInfo {
    /// The body rosbag2 stores in the MCAP `rosbag2` metadata record (no top-level wrapper).
    pub fn body_yaml(&self, version: BagVersion) -> String {
        let mut y = String::new();
        y.push_str(&format!("version: {}\n", version.number()));
        y.push_str(&format!(
            "storage_identifier: {}\n",
            self.storage_identifier
        ));
        y.push_str(&format!("duration:\n  nanoseconds: {}\n", self.duration_ns));
        y.push_str(&format!(
            "starting_time:\n  nanoseconds_since_epoch: {}\n",
            self.starting_time_ns
        ));
        y.push_str(&format!("message_count: {}\n", self.message_count));
        if self.topics.is_empty() {
            y.push_str("topics_with_message_count: []\n");
        } else {
            y.push_str("topics_with_message_count:\n");
        }
        for t in &self.topics {
            y.push_str("  - topic_metadata:\n");
            y.push_str(&format!("      name: {}\n", t.name));
            y.push_str(&format!("      type: {}\n", t.ros_type));
            y.push_str(&format!(
                "      serialization_format: {}\n",
                t.serialization_format
            ));
            match version {
                BagVersion::V9 => {
                    y.push_str("      offered_qos_profiles:\n");
                    y.push_str(&qos_yaml(&t.offered_qos, version, 8));
                }
                BagVersion::V8 => {
                    y.push_str(&format!(
                        "      offered_qos_profiles: {}\n",
                        quoted(&qos_yaml(&t.offered_qos, version, 0))
                    ));
                }
            }
            y.push_str(&format!(
                "      type_description_hash: {}\n",
                quoted_if_empty(&t.type_hash)
            ));
            y.push_str(&format!("    message_count: {}\n", t.message_count));
        }
        y.push_str("compression_format: \"\"\ncompression_mode: \"\"\n");
        y.push_str("relative_file_paths:\n");
        for f in &self.files {
            y.push_str(&format!("  - {}\n", f.path));
        }
        y.push_str("files:\n");
        for f in &self.files {
            y.push_str(&format!("  - path: {}\n", f.path));
            y.push_str(&format!(
                "    starting_time:\n      nanoseconds_since_epoch: {}\n",
                f.starting_time_ns
            ));
            y.push_str(&format!(
                "    duration:\n      nanoseconds: {}\n",
                f.duration_ns
            ));
            y.push_str(&format!("    message_count: {}\n", f.message_count));
        }
        if self.custom_data.is_empty() {
            y.push_str("custom_data: ~\n");
        } else {
            y.push_str("custom_data:\n");
            for (k, v) in &self.custom_data {
                y.push_str(&format!("  {}: {}\n", quoted(k), quoted(v)));
            }
        }
        y.push_str(&format!("ros_distro: {}\n", self.ros_distro));
        y
    }

    /// The whole metadata.yaml.
    pub fn to_yaml(&self, version: BagVersion) -> String {
        let mut out = String::from("rosbag2_bagfile_information:\n");
        for line in self.body_yaml(version).lines() {
            out.push_str("  ");
            out.push_str(line);
            out.push('\n');
        }
        out
    }

    /// Parse metadata.yaml (any version rosbag2 or rosbags writes). `file` names it in errors.
    pub fn from_yaml(text: &str, file: &str) -> Result<BagInfo, BagError> {
        let bad = |m: String| BagError::Metadata {
            file: file.to_string(),
            message: m,
        };
        let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| bad(e.to_string()))?;
        let b = doc
            .get("rosbag2_bagfile_information")
            .ok_or_else(|| bad("no `rosbag2_bagfile_information` at the top".into()))?;
        let u = |v: Option<&Value>| v.and_then(Value::as_u64).unwrap_or(0);
        let s = |v: Option<&Value>| v.and_then(Value::as_str).unwrap_or("").to_string();
        let mut topics = Vec::new();
        for t in b
            .get("topics_with_message_count")
            .and_then(Value::as_sequence)
            .into_iter()
            .flatten()
        {
            let m = t
                .get("topic_metadata")
                .ok_or_else(|| bad("a topic without `topic_metadata`".into()))?;
            topics.push(TopicInfo {
                name: s(m.get("name")),
                ros_type: s(m.get("type")),
                serialization_format: s(m.get("serialization_format")),
                offered_qos: m
                    .get("offered_qos_profiles")
                    .map(parse_qos_list)
                    .unwrap_or_default(),
                type_hash: s(m.get("type_description_hash")),
                message_count: u(t.get("message_count")),
            });
        }
        let mut files = Vec::new();
        for f in b
            .get("files")
            .and_then(Value::as_sequence)
            .into_iter()
            .flatten()
        {
            files.push(FileInfo {
                path: s(f.get("path")),
                starting_time_ns: u(f
                    .get("starting_time")
                    .and_then(|x| x.get("nanoseconds_since_epoch"))),
                duration_ns: u(f.get("duration").and_then(|x| x.get("nanoseconds"))),
                message_count: u(f.get("message_count")),
            });
        }
        if files.is_empty() {
            // Older layouts list only relative_file_paths.
            for p in b
                .get("relative_file_paths")
                .and_then(Value::as_sequence)
                .into_iter()
                .flatten()
            {
                files.push(FileInfo {
                    path: s(Some(p)),
                    starting_time_ns: 0,
                    duration_ns: 0,
                    message_count: 0,
                });
            }
        }
        Ok(BagInfo {
            version: u(b.get("version")) as u32,
            storage_identifier: s(b.get("storage_identifier")),
            starting_time_ns: u(b
                .get("starting_time")
                .and_then(|x| x.get("nanoseconds_since_epoch"))),
            duration_ns: u(b.get("duration").and_then(|x| x.get("nanoseconds"))),
            message_count: u(b.get("message_count")),
            topics,
            files,
            ros_distro: s(b.get("ros_distro")),
            custom_data: b
                .get("custom_data")
                .and_then(Value::as_mapping)
                .map(|m| {
                    m.iter()
                        .filter_map(|(k, v)| {
                            Some((
                                k.as_str()?.to_string(),
                                v.as_str().map(str::to_string).unwrap_or_else(|| {
                                    serde_yaml_ng::to_string(v)
                                        .unwrap_or_default()
                                        .trim()
                                        .to_string()
                                }),
                            ))
                        })
                        .collect()
                })
                .unwrap_or_default(),
        })
    }
}

fn quoted_if_empty(s: &str) -> String {
    if s.is_empty() {
        "\"\"".into()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> BagInfo {
        BagInfo {
            version: 9,
            storage_identifier: "mcap".into(),
            starting_time_ns: 1_700_000_000_000_000_000,
            duration_ns: 5_000_000,
            message_count: 6,
            topics: vec![TopicInfo {
                name: "/joint_states".into(),
                ros_type: "sensor_msgs/msg/JointState".into(),
                serialization_format: "cdr".into(),
                offered_qos: vec![QosSpec::reliable_stream(100)],
                type_hash: String::new(),
                message_count: 6,
            }],
            files: vec![FileInfo {
                path: "b_0.mcap".into(),
                starting_time_ns: 1_700_000_000_000_000_000,
                duration_ns: 5_000_000,
                message_count: 6,
            }],
            ros_distro: "jazzy".into(),
            custom_data: [("agree_recorder.lost".to_string(), "0".to_string())].into(),
        }
    }

    #[test]
    fn yaml_round_trips_in_both_versions() {
        for v in [BagVersion::V9, BagVersion::V8] {
            let y = info().to_yaml(v);
            let back = BagInfo::from_yaml(&y, "metadata.yaml").unwrap();
            assert_eq!(back.version, v.number());
            assert_eq!(BagInfo { version: 9, ..back }, info(), "{y}");
        }
    }

    #[test]
    fn v9_layout_is_rosbag2s() {
        let y = info().to_yaml(BagVersion::V9);
        assert!(y.starts_with("rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: 5000000\n"));
        assert!(y.contains(
            "  topics_with_message_count:\n    - topic_metadata:\n        name: /joint_states\n"
        ));
        assert!(y.contains("        offered_qos_profiles:\n          - history: keep_last\n            depth: 100\n"));
        assert!(
            y.ends_with(
                "  custom_data:\n    \"agree_recorder.lost\": \"0\"\n  ros_distro: jazzy\n"
            ),
            "{y}"
        );
    }

    #[test]
    fn malformed_metadata_is_named() {
        let e = BagInfo::from_yaml("x: [", "bag/metadata.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bag/metadata.yaml"), "{e}");
        let e = BagInfo::from_yaml("other: 1\n", "m.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("rosbag2_bagfile_information"), "{e}");
    }
}
