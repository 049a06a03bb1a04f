//! One DemonstrationSet learned as the node learns it: the set to demonstrations, learning
//! with a method, the LearnedTrajectory and its metrics as messages, and the files written. No
//! DDS: the node and the in-process course learn here.

use crate::config::LearnerNodeParams;
use crate::input::Demos;
use crate::learn::Method;
use crate::report::{write_comparison, write_method, RunInfo};
use crate::run::{run, Outcome};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{DemonstrationSet, LearnedTrajectory, TrajectoryMetrics};
use agree_msgs::builtin_interfaces::msg::Duration as RosDuration;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::topics::DEMONSTRATIONS;
use agree_msgs::trajectory_msgs::msg::{JointTrajectory, JointTrajectoryPoint};
use std::path::Path;

/// The trajectory as a JointTrajectory: one point per sample with positions, velocities and
/// accelerations, times from the start.
pub fn joint_trajectory(o: &Outcome, header: Header) -> JointTrajectory {
    let t = &o.learned.trajectory;
    JointTrajectory {
        header,
        joint_names: t.joint_names.clone(),
        points: (0..t.len())
            .map(|i| JointTrajectoryPoint {
                positions: t.position.iter().map(|x| x[i]).collect(),
                velocities: t.velocity.iter().map(|x| x[i]).collect(),
                accelerations: t.acceleration.iter().map(|x| x[i]).collect(),
                effort: Vec::new(),
                time_from_start: RosDuration::from_secs_f64(i as f64 / t.fs),
            })
            .collect(),
    }
}

/// Metrics on the wire; a metric that does not exist is NaN.
pub fn metrics_message(o: &Outcome) -> TrajectoryMetrics {
    let m = &o.metrics;
    let nan = |v: &[Option<f64>]| v.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
    TrajectoryMetrics {
        end_point_error: m.end_point_error.clone(),
        hand_end_point_error: m.hand_end_point_error.unwrap_or(f64::NAN),
        njs: nan(&m.njs),
        mean_jerk: nan(&m.mean_jerk),
        sparc: nan(&m.sparc),
        ldlj: nan(&m.ldlj),
        shoulder_elbow_delay: m.shoulder_elbow_delay.unwrap_or(f64::NAN),
        computation_time: o.computation_time_s,
    }
}

/// The demonstrations of a received set that are learned; Err is a message for the log.
pub fn demos_of(p: &LearnerNodeParams, set: &DemonstrationSet) -> Result<Demos, String> {
    let mut demo_set = agree_data::message::from_message(set)?;
    if p.max_demonstrations > 0 {
        demo_set.repetitions.truncate(p.max_demonstrations);
    }
    Demos::from_demoset(&demo_set).map_err(|e| e.to_string())
}

/// Learn one received set with `method` for the arm `model` (the one validating `p` built); Err
/// is a message for the log.
pub fn learn_set(
    p: &LearnerNodeParams,
    model: &ArmModel,
    demos: &Demos,
    method: Method,
) -> Result<Outcome, String> {
    run(demos, method, &p.learner, Some(model), &mut |_| {}).map_err(|e| e.to_string())
}

/// The learned trajectory as published for the set's exercise.
pub fn learned_message(exercise: &str, o: &Outcome, header: Header) -> LearnedTrajectory {
    LearnedTrajectory {
        header: header.clone(),
        exercise: exercise.to_string(),
        method: o.learned.method.name().to_string(),
        trajectory: joint_trajectory(o, header),
        metrics: metrics_message(o),
    }
}

/// After publishing: every method on the same demonstrations, written as `learn --method all`
/// writes them (one subdirectory per method, `comparison.svg`, a summary `report.json`).
pub fn write_outputs(
    p: &LearnerNodeParams,
    model: &ArmModel,
    set: &DemonstrationSet,
    demos: &Demos,
    published: Outcome,
    dir: &Path,
) -> Result<(), String> {
    let input = format!("{} on {}", set.source, DEMONSTRATIONS.name);
    let info = RunInfo {
        input: &input,
        source: &set.source,
        params: &p.learner,
    };
    let mut outcomes = vec![published];
    for m in Method::ALL {
        if m != p.method {
            // One method failing leaves the others' comparison.
            match learn_set(p, model, demos, m) {
                Ok(o) => outcomes.push(o),
                Err(e) => tracing::warn!("{}: {} not compared: {e}", set.exercise, m.name()),
            }
        }
    }
    // The comparison lists the methods in their usual order whichever was published.
    outcomes.sort_by_key(|o| Method::ALL.iter().position(|m| *m == o.learned.method));
    for o in &outcomes {
        write_method(&dir.join(o.learned.method.name()), &info, demos, o)
            .map_err(|e| e.to_string())?;
    }
    write_comparison(dir, &info, demos, &outcomes).map_err(|e| e.to_string())
}
