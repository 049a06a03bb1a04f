//! `trajectory_file`: a CSV (the learner's or the scheduler's layout) or a bag holding a
//! LearnedTrajectory or a JointTrajectory.

use crate::job::Job;
use crate::trajectory::Trajectory;
use agree_bag::{BagReader, Filter};
use agree_msgs::agree_msgs::msg::LearnedTrajectory;
use agree_msgs::topics::{LEARNED_TRAJECTORY, PLANNED_TRAJECTORY};
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use anyhow::{anyhow, Context};
use std::path::Path;

pub fn load(path: &Path, topic: Option<&str>) -> anyhow::Result<Job> {
    let shown = path.display().to_string();
    let exercise = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    if path.extension().is_some_and(|e| e == "csv") {
        let text = std::fs::read_to_string(path).with_context(|| shown.clone())?;
        return Ok(Job {
            trajectory: Trajectory::from_csv(&text, &shown)?,
            exercise,
            target_id: None,
            origin: shown,
        });
    }
    let bag = BagReader::open(path).with_context(|| shown.clone())?;
    let topics: Vec<String> = match topic {
        None => vec![
            LEARNED_TRAJECTORY.name.into(),
            PLANNED_TRAJECTORY.name.into(),
        ],
        Some(topic) => vec![topic.to_string()],
    };
    for t in &topics {
        let msgs = bag.messages(&Filter {
            topics: vec![t.clone()],
            ..Filter::default()
        })?;
        let Some(last) = msgs.last() else { continue };
        let origin = format!("{shown} {t}");
        if &*last.ros_type == "agree_msgs/msg/LearnedTrajectory" {
            let m: LearnedTrajectory =
                agree_msgs::decode(&last.data).map_err(|e| anyhow!("{origin}: {e}"))?;
            return Ok(Job {
                trajectory: Trajectory::from_msg(&m.trajectory, &origin)?,
                exercise: m.exercise,
                target_id: None,
                origin,
            });
        }
        let m: JointTrajectory =
            agree_msgs::decode(&last.data).map_err(|e| anyhow!("{origin}: {e}"))?;
        return Ok(Job {
            trajectory: Trajectory::from_msg(&m, &origin)?,
            exercise,
            target_id: None,
            origin,
        });
    }
    Err(anyhow!("{shown}: no trajectory on {}", topics.join(" or ")))
}
