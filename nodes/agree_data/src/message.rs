//! Demonstrations as the DemonstrationSet message carries them (what the recorder publishes and
//! the learner learns from): one Demonstration per repetition, positions flattened row-major.

use crate::{DemoSet, Repetition};
use agree_msgs::agree_msgs::msg::{Demonstration, DemonstrationSet};
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::std_msgs::msg::Header;

/// Velocity by central differences (one-sided at the ends), rad/s.
pub fn velocities(r: &Repetition) -> Vec<Vec<f64>> {
    let n = r.time.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = r.time[b] - r.time[a];
            (0..r.position[i].len())
                .map(|j| {
                    if dt > 0.0 {
                        (r.position[b][j] - r.position[a][j]) / dt
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// A DemonstrationSet message of a demonstration set; repetition k starts at `starts_ns[k]`.
pub fn to_message(
    set: &DemoSet,
    exercise: &str,
    source: &str,
    stamp_ns: i64,
    starts_ns: &[i64],
) -> DemonstrationSet {
    let demonstrations = set
        .repetitions
        .iter()
        .zip(starts_ns)
        .map(|(r, &start)| Demonstration {
            header: Header {
                stamp: Time::from_nanos(start),
                frame_id: String::new(),
            },
            repetition: r.rep,
            joint_names: set.joint_names.clone(),
            sample_time: r.time.clone(),
            position: r.position.iter().flatten().copied().collect(),
            velocity: velocities(r).into_iter().flatten().collect(),
            effort: Vec::new(),
        })
        .collect();
    DemonstrationSet {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        exercise: exercise.to_string(),
        source: source.to_string(),
        demonstrations,
    }
}

/// Back from a DemonstrationSet message; errors name the demonstration that is inconsistent.
pub fn from_message(m: &DemonstrationSet) -> Result<DemoSet, String> {
    let names = m
        .demonstrations
        .first()
        .map(|d| d.joint_names.clone())
        .ok_or("no demonstrations in the set")?;
    let n = names.len();
    let mut reps = Vec::new();
    for (k, d) in m.demonstrations.iter().enumerate() {
        if d.joint_names != names {
            return Err(format!(
                "demonstration {k}: joint names differ from the first"
            ));
        }
        if n == 0 || d.position.len() != d.sample_time.len() * n {
            return Err(format!(
                "demonstration {k}: {} positions for {} samples x {n} joints",
                d.position.len(),
                d.sample_time.len()
            ));
        }
        reps.push(Repetition {
            rep: d.repetition,
            time: d.sample_time.clone(),
            position: d.position.chunks(n).map(<[f64]>::to_vec).collect(),
        });
    }
    Ok(DemoSet {
        joint_names: names,
        repetitions: reps,
    })
}
