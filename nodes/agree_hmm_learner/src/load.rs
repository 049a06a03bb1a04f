//! Reading demonstrations for `agree_hmm_learner learn`: a HuG-MP-layout CSV, or a rosbag2 bag
//! holding a DemonstrationSet (what the recorder publishes) or a raw JointState stream (cut into
//! repetitions by the recorder's segmenter, with its default thresholds).

use agree_bag::{BagReader, Filter};
use agree_data::segment::{SegmentParams, Segmenter};
use agree_data::{DemoSet, Repetition};
use agree_msgs::agree_msgs::msg::DemonstrationSet;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::RosMessage;
use anyhow::{bail, Context};
use serde::Deserialize;
use std::path::Path;

/// Where the demonstrations came from, for the report.
pub struct Loaded {
    pub set: DemoSet,
    pub source: String,
}

/// `topic`: which bag topic to read; None = the first DemonstrationSet topic, else the first
/// JointState topic.
pub fn load(path: &Path, topic: Option<&str>, segment: &SegmentParams) -> anyhow::Result<Loaded> {
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        // As recorded: NaN stretches and bad times reach the screening, which leaves those
        // repetitions out (a strict read would refuse the whole file).
        let set = agree_data::read_csv_raw(path)?;
        return Ok(Loaded {
            set,
            source: format!("CSV {}", path.display()),
        });
    }
    if !path.exists() {
        bail!("--input {}: no such file or directory", path.display());
    }
    let bag = BagReader::open(path).with_context(|| {
        format!(
            "--input {}: not a CSV and not a readable bag",
            path.display()
        )
    })?;
    let info = bag.info();
    if let Some(name) = topic {
        if !info.topics.iter().any(|t| t.name == name) {
            let names: Vec<&str> = info.topics.iter().map(|t| t.name.as_str()).collect();
            bail!(
                "--topic {name}: not in the bag {} (it has {})",
                path.display(),
                names.join(", ")
            );
        }
    }
    let chosen = |ros_type: &str| {
        info.topics
            .iter()
            .find(|t| t.ros_type == ros_type && topic.is_none_or(|n| n == t.name))
    };
    if let Some(t) = chosen(DemonstrationSet::ROS_TYPE) {
        let set = agree_bag::convert::export_demoset(path, &t.name)?;
        return Ok(Loaded {
            set,
            source: format!("bag {} ({})", path.display(), t.name),
        });
    }
    let Some(t) = chosen(JointState::ROS_TYPE) else {
        bail!(
            "--input {}: {} is neither a DemonstrationSet nor a JointState topic",
            path.display(),
            topic.unwrap_or("the bag has no topic that")
        );
    };
    let msgs = bag.messages(&Filter {
        topics: vec![t.name.clone()],
        ..Filter::default()
    })?;
    let mut seg = Segmenter::new(segment.clone());
    let mut names: Vec<String> = Vec::new();
    let mut reps: Vec<Repetition> = Vec::new();
    let mut prev: Option<(f64, Vec<f64>)> = None;
    let t0 = msgs.first().map_or(0, |m| m.log_time);
    for m in &msgs {
        let js: JointState = agree_msgs::decode(&m.data)
            .with_context(|| format!("{}: message at log time {}", t.name, m.log_time))?;
        if names.is_empty() {
            names = js.name.clone();
        } else if js.name != names {
            bail!("{}: joint names change at log time {}", t.name, m.log_time);
        }
        let time = (m.log_time - t0) as f64 * 1e-9;
        // The published velocity when there is one, else a backward difference.
        let qd = if js.velocity.len() == js.position.len() {
            js.velocity.clone()
        } else {
            match &prev {
                Some((tp, qp)) if time > *tp => js
                    .position
                    .iter()
                    .zip(qp)
                    .map(|(a, b)| (a - b) / (time - tp))
                    .collect(),
                _ => vec![0.0; js.position.len()],
            }
        };
        if let Some(r) = seg.push(time, &js.position, &qd) {
            reps.push(r);
        }
        prev = Some((time, js.position));
    }
    if reps.is_empty() {
        bail!(
            "{}: no repetition found in {} JointState samples (the recorder's segmenter found no movement)",
            t.name,
            msgs.len()
        );
    }
    Ok(Loaded {
        set: DemoSet {
            joint_names: names,
            repetitions: reps,
        },
        source: format!("bag {} ({}, segmented)", path.display(), t.name),
    })
}

/// The recorder's segmentation thresholds (its `session.segment` defaults, read from the
/// parameter file the recorder embeds), so a JointState bag is cut into repetitions exactly as
/// the recorder would have cut it live.
pub fn recorder_segmenter() -> anyhow::Result<SegmentParams> {
    // Only the thresholds are read here; the recorder checks the rest of its file.
    #[derive(Deserialize)]
    struct Recorder {
        session: Session,
    }
    #[derive(Deserialize)]
    struct Session {
        segment: SegmentParams,
    }
    impl agree_runtime::NodeParams for Recorder {
        type Built = ();

        fn validate(&self) -> Result<(), agree_runtime::ParamError> {
            Ok(())
        }
    }
    const RECORDER: agree_runtime::NodeInfo = agree_runtime::NodeInfo {
        name: "agree_recorder",
        defaults: &[(
            "config/recorder.yaml",
            include_str!("../../../config/recorder.yaml"),
        )],
    };
    let r: Recorder = RECORDER.params_with(&[])?;
    Ok(r.session.segment)
}
