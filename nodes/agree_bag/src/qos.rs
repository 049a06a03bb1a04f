//! Offered QoS profiles as rosbag2 stores them: `offered_qos_profiles` in each MCAP channel's
//! metadata and in metadata.yaml, written identically (rosbags reads no messages when they differ).

use agree_msgs::qos::QosSpec;

/// rosbag2's "infinite" duration.
const INFINITE: (i64, i64) = (9_223_372_036, 854_775_807);

/// The metadata.yaml / rosbag2 format generation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BagVersion {
    /// Jazzy: version 9, QoS policies by name, `offered_qos_profiles` a YAML list.
    V9,
    /// Humble: version 8 (5+ layout), QoS policies as integers, `offered_qos_profiles` a YAML string.
    V8,
}

impl BagVersion {
    pub fn number(self) -> u32 {
        match self {
            BagVersion::V9 => 9,
            BagVersion::V8 => 8,
        }
    }
}

/// The QoS list (one profile per publisher) as a YAML block sequence, each line indented by
/// `indent` spaces.
pub fn qos_yaml(profiles: &[QosSpec], version: BagVersion, indent: usize) -> String {
    let pad = " ".repeat(indent);
    if profiles.is_empty() {
        return format!("{pad}[]\n");
    }
    let mut out = String::new();
    let dur = |name: &str| {
        format!(
            "{pad}  {name}:\n{pad}    sec: {}\n{pad}    nsec: {}\n",
            INFINITE.0, INFINITE.1
        )
    };
    for q in profiles {
        // Depth 0 stands for a history DDS did not announce (remote writers): rosbag2's "unknown".
        let unknown = q.depth == Some(0);
        let (history, reliability, durability, liveliness) = match version {
            BagVersion::V9 => (
                if unknown {
                    "unknown"
                } else if q.depth.is_some() {
                    "keep_last"
                } else {
                    "keep_all"
                }
                .to_string(),
                if q.reliable {
                    "reliable"
                } else {
                    "best_effort"
                }
                .to_string(),
                if q.transient_local {
                    "transient_local"
                } else {
                    "volatile"
                }
                .to_string(),
                "automatic".to_string(),
            ),
            BagVersion::V8 => (
                if unknown {
                    "3"
                } else if q.depth.is_some() {
                    "1"
                } else {
                    "2"
                }
                .to_string(),
                if q.reliable { "1" } else { "2" }.to_string(),
                if q.transient_local { "1" } else { "2" }.to_string(),
                "1".to_string(),
            ),
        };
        out.push_str(&format!("{pad}- history: {history}\n"));
        out.push_str(&format!("{pad}  depth: {}\n", q.depth.unwrap_or(0)));
        out.push_str(&format!("{pad}  reliability: {reliability}\n"));
        out.push_str(&format!("{pad}  durability: {durability}\n"));
        out.push_str(&dur("deadline"));
        out.push_str(&dur("lifespan"));
        out.push_str(&format!("{pad}  liveliness: {liveliness}\n"));
        out.push_str(&dur("liveliness_lease_duration"));
        out.push_str(&format!("{pad}  avoid_ros_namespace_conventions: false\n"));
    }
    out
}

/// Read one QoS profile back from its YAML mapping (names or integers).
pub fn qos_from_yaml(v: &serde_yaml_ng::Value) -> Option<QosSpec> {
    let s = |k: &str| -> Option<String> {
        match v.get(k)? {
            serde_yaml_ng::Value::String(s) => Some(s.clone()),
            serde_yaml_ng::Value::Number(n) => Some(n.to_string()),
            _ => None,
        }
    };
    let keep_all = matches!(s("history").as_deref(), Some("keep_all") | Some("2"));
    let depth = v.get("depth").and_then(|d| d.as_u64()).unwrap_or(0) as u32;
    Some(QosSpec {
        reliable: !matches!(s("reliability").as_deref(), Some("best_effort") | Some("2")),
        transient_local: matches!(
            s("durability").as_deref(),
            Some("transient_local") | Some("1")
        ),
        depth: if keep_all { None } else { Some(depth) },
    })
}

/// Parse an `offered_qos_profiles` value: a YAML list, or a string holding one (v8).
pub fn parse_qos_list(text_or_list: &serde_yaml_ng::Value) -> Vec<QosSpec> {
    let list = match text_or_list {
        serde_yaml_ng::Value::String(s) => {
            serde_yaml_ng::from_str(s).unwrap_or(serde_yaml_ng::Value::Null)
        }
        other => other.clone(),
    };
    list.as_sequence()
        .map(|l| l.iter().filter_map(qos_from_yaml).collect())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_round_trip_in_both_versions() {
        let qs = [
            QosSpec::LATCHED,
            QosSpec::SENSOR_DATA,
            QosSpec {
                reliable: true,
                transient_local: false,
                depth: None,
            },
        ];
        for v in [BagVersion::V9, BagVersion::V8] {
            let y = qos_yaml(&qs, v, 0);
            let parsed = parse_qos_list(&serde_yaml_ng::from_str(&y).unwrap());
            let expect: Vec<QosSpec> = qs
                .iter()
                .map(|q| QosSpec {
                    depth: q.depth.or(Some(0)).filter(|_| q.depth.is_some()),
                    ..*q
                })
                .collect();
            assert_eq!(parsed, expect, "{v:?}\n{y}");
        }
        let y = qos_yaml(&[QosSpec::LATCHED], BagVersion::V9, 0);
        assert!(y.starts_with("- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: transient_local\n"));
        assert!(y.contains("  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"));
    }
}
