//! Names of the ExerciseOutcome codes, for logs, command output and reports.

use crate::agree_msgs::msg::ExerciseOutcome;

impl ExerciseOutcome {
    /// The name of a `RESULT_*` code.
    pub fn result_name(result: u8) -> &'static str {
        match result {
            ExerciseOutcome::RESULT_COMPLETED => "completed",
            ExerciseOutcome::RESULT_REJECTED => "rejected",
            ExerciseOutcome::RESULT_ABORTED_TRACKING => "aborted (tracking)",
            ExerciseOutcome::RESULT_ABORTED_TORQUE => "aborted (torque)",
            ExerciseOutcome::RESULT_ESTOP => "e-stop",
            ExerciseOutcome::RESULT_CANCELLED => "cancelled",
            ExerciseOutcome::RESULT_FAULT => "fault",
            _ => "unknown",
        }
    }

    /// The name of a `PATIENT_*` code.
    pub fn behaviour_name(behaviour: u8) -> &'static str {
        match behaviour {
            ExerciseOutcome::PATIENT_PASSIVE => "passive",
            ExerciseOutcome::PATIENT_FOLLOWED => "followed",
            ExerciseOutcome::PATIENT_RESISTED => "resisted",
            _ => "unknown",
        }
    }
}
