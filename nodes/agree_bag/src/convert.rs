//! Conversions between demonstration data (the HuG-MP CSV layout) and bags: JointState streams
//! and DemonstrationSet messages.

use crate::error::BagError;
use crate::reader::{BagReader, Filter};
use crate::writer::{BagWriter, WriterOptions};
use agree_data::message::{from_message, to_message, velocities};
use agree_data::{DemoSet, Repetition};
use agree_msgs::agree_msgs::msg::DemonstrationSet;
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::topics::{DEMONSTRATIONS, JOINT_STATES};
use agree_msgs::RosMessage;
use std::path::Path;

/// `agree_bag import-csv`: every sample as a JointState on /joint_states (repetitions one after
/// another with `gap_s` between them, starting at `start_ns`), then the DemonstrationSet on
/// /agree/demonstrations. Returns the number of messages.
pub fn import_demoset(
    set: &DemoSet,
    exercise: &str,
    source: &str,
    out: &Path,
    start_ns: i64,
    gap_s: f64,
) -> Result<u64, BagError> {
    let mut w = BagWriter::create(out, WriterOptions::default())?;
    let js = w.add_typed_topic::<JointState>(
        &format!("/{}", JOINT_STATES.name),
        vec![JOINT_STATES.qos],
    )?;
    let ds = w.add_typed_topic::<DemonstrationSet>(
        &format!("/{}", DEMONSTRATIONS.name),
        vec![DEMONSTRATIONS.qos],
    )?;
    let mut t0 = start_ns;
    let mut starts = Vec::new();
    let mut count = 0;
    for r in &set.repetitions {
        starts.push(t0);
        let v = velocities(r);
        for (i, (t, q)) in r.time.iter().zip(&r.position).enumerate() {
            let stamp = t0 + ((t - r.time[0]) * 1e9).round() as i64;
            let msg = JointState {
                header: Header {
                    stamp: Time::from_nanos(stamp),
                    frame_id: String::new(),
                },
                name: set.joint_names.clone(),
                position: q.clone(),
                velocity: v[i].clone(),
                effort: Vec::new(),
            };
            let bytes = agree_msgs::encode(&msg).map_err(|e| BagError::Write(e.to_string()))?;
            w.write(js, stamp as u64, stamp as u64, &bytes)?;
            count += 1;
        }
        t0 += ((r.duration() + gap_s) * 1e9).round() as i64;
    }
    let msg = to_message(set, exercise, source, t0, &starts);
    let bytes = agree_msgs::encode(&msg).map_err(|e| BagError::Write(e.to_string()))?;
    w.write(ds, t0 as u64, t0 as u64, &bytes)?;
    w.finish()?;
    Ok(count + 1)
}

/// `agree_bag export-csv`: the demonstrations in a bag. A DemonstrationSet topic gives its
/// repetitions (the last set in the bag); a JointState topic gives one repetition of every sample.
pub fn export_demoset(bag: &Path, topic: &str) -> Result<DemoSet, BagError> {
    let r = BagReader::open(bag)?;
    let invalid = |m: String| BagError::Invalid {
        bag: bag.display().to_string(),
        message: m,
    };
    let msgs = r.messages(&Filter {
        topics: vec![topic.to_string()],
        ..Filter::default()
    })?;
    let first = msgs
        .first()
        .ok_or_else(|| invalid(format!("no messages on {topic}")))?;
    let decode_err = |e: agree_msgs::CdrError| invalid(format!("{topic}: {e}"));
    match &*first.ros_type {
        t if t == DemonstrationSet::ROS_TYPE => {
            let last = msgs.last().expect("non-empty");
            let m: DemonstrationSet = agree_msgs::decode(&last.data).map_err(decode_err)?;
            from_message(&m).map_err(|e| invalid(format!("{topic}: {e}")))
        }
        t if t == JointState::ROS_TYPE => {
            let mut rep = Repetition {
                rep: 1,
                time: Vec::new(),
                position: Vec::new(),
            };
            let mut names = Vec::new();
            let t0 = first.log_time;
            for m in &msgs {
                let js: JointState = agree_msgs::decode(&m.data).map_err(decode_err)?;
                if names.is_empty() {
                    names = js.name.clone();
                } else if js.name != names {
                    return Err(invalid(format!(
                        "{topic}: joint names change at log time {}",
                        m.log_time
                    )));
                }
                rep.time.push((m.log_time - t0) as f64 * 1e-9);
                rep.position.push(js.position);
            }
            Ok(DemoSet {
                joint_names: names,
                repetitions: vec![rep],
            })
        }
        other => Err(invalid(format!(
            "{topic} is {other}: expected JointState or DemonstrationSet"
        ))),
    }
}
