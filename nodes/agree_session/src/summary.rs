//! What the session prints when it ends: one line per fact a user looks for first, each fault
//! named and said not to count against the patient.

use crate::session_log::{ExerciseKind, SessionLog};
use agree_msgs::agree_msgs::msg::ExerciseOutcome;
use std::path::Path;

/// One line per fact a user looks for first.
pub fn summary(log: &SessionLog, bag: Option<&Path>, report: &Path) -> String {
    let scheduled: Vec<_> = log
        .exercises
        .iter()
        .filter(|e| e.kind == ExerciseKind::Scheduled)
        .collect();
    let levels: Vec<String> = log.ladder.iter().map(|p| p.level.to_string()).collect();
    let faults: Vec<_> = log
        .exercises
        .iter()
        .filter(|e| e.result == ExerciseOutcome::RESULT_FAULT)
        .collect();
    let status = match (&log.failure, faults.len()) {
        (Some(_), _) => "FAILED".to_string(),
        (None, 0) => "completed".to_string(),
        (None, n) => format!("completed with {n} fault(s)"),
    };
    let mut s = format!(
        "therapy session {} in {:.1} s: {} demonstrations, {} exercise(s) ({} scheduled), \
         levels {}\n",
        status,
        log.ended_s,
        log.demos.len(),
        log.exercises.len(),
        scheduled.len(),
        if levels.is_empty() {
            "-".into()
        } else {
            levels.join(" -> ")
        }
    );
    if let Some(f) = &log.failure {
        s.push_str(&format!("  reason: {f}\n"));
    }
    for e in &faults {
        // A fault of the device or the communication: the ladder did not move on it.
        let target = e.target.as_ref().map_or(String::new(), |t| {
            format!(" target {} (level {})", t.target_id, t.level)
        });
        s.push_str(&format!(
            "  fault:  {}{target}: {} (not counted against the patient)\n",
            e.exercise, e.reason
        ));
    }
    if let Some(bag) = bag {
        s.push_str(&format!("  bag:    {}\n", bag.display()));
    }
    s.push_str(&format!("  report: {}\n", report.display()));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session_log::{ExerciseRecord, TargetRecord};

    #[test]
    fn the_summary_names_each_fault_and_says_the_session_completed_with_it() {
        let o = |result: u8, reason: &str| ExerciseOutcome {
            exercise: "reach_target".into(),
            result,
            reason: reason.into(),
            ..Default::default()
        };
        let target = TargetRecord {
            target_id: 12,
            level: 3,
            level_count: 55,
            difficulty_m: 0.1,
            position_m: [0.0; 3],
        };
        let mut log = SessionLog::default();
        let done = o(ExerciseOutcome::RESULT_COMPLETED, "completed: 2.1 s");
        log.exercises.push(ExerciseRecord::new(
            ExerciseKind::Scheduled,
            None,
            0.0,
            1.0,
            &done,
        ));
        let clean = summary(&log, None, Path::new("r.md"));
        assert!(clean.starts_with("therapy session completed in"), "{clean}");
        let fault = o(
            ExerciseOutcome::RESULT_FAULT,
            "fault: the player did not run for 212 ms",
        );
        log.exercises.push(ExerciseRecord::new(
            ExerciseKind::Scheduled,
            Some(target),
            1.0,
            2.0,
            &fault,
        ));
        let s = summary(&log, None, Path::new("r.md"));
        assert!(
            s.starts_with("therapy session completed with 1 fault(s) in"),
            "{s}"
        );
        assert!(
            s.contains(
                "  fault:  reach_target target 12 (level 3): fault: the player did not run for \
                 212 ms (not counted against the patient)\n"
            ),
            "{s}"
        );
        log.failure = Some("timed out".into());
        assert!(summary(&log, None, Path::new("r.md")).starts_with("therapy session FAILED"));
    }
}
