//! The codes of the suite's messages in words, for logs, command output and reports. Each match
//! is exhaustive over the generated code type: a code added to a `.msg` file fails to compile
//! here until it has its words.

use crate::agree_msgs::msg::{
    AssessmentPromptEvent, ExerciseOutcome, ExerciseOutcomePatient, ExerciseOutcomeResult,
    ExoStatusMode, ModeCommandMode,
};

impl ExerciseOutcomeResult {
    pub fn name(self) -> &'static str {
        match self {
            ExerciseOutcomeResult::Completed => "completed",
            ExerciseOutcomeResult::Rejected => "rejected",
            ExerciseOutcomeResult::AbortedTracking => "aborted (tracking)",
            ExerciseOutcomeResult::AbortedTorque => "aborted (torque)",
            ExerciseOutcomeResult::Estop => "e-stop",
            ExerciseOutcomeResult::Cancelled => "cancelled",
            ExerciseOutcomeResult::Fault => "fault",
        }
    }
}

impl ExerciseOutcomePatient {
    pub fn name(self) -> &'static str {
        match self {
            ExerciseOutcomePatient::Passive => "passive",
            ExerciseOutcomePatient::Followed => "followed",
            ExerciseOutcomePatient::Resisted => "resisted",
        }
    }
}

impl ExoStatusMode {
    pub fn name(self) -> &'static str {
        match self {
            ExoStatusMode::Transparent => "transparent",
            ExoStatusMode::Impedance => "impedance",
            ExoStatusMode::Hold => "hold",
            ExoStatusMode::Estop => "e-stop",
        }
    }
}

impl ModeCommandMode {
    pub fn name(self) -> &'static str {
        ExoStatusMode::from(self).name()
    }
}

impl From<ModeCommandMode> for ExoStatusMode {
    /// The mode a request asks for is the mode the device then reports.
    fn from(m: ModeCommandMode) -> ExoStatusMode {
        match m {
            ModeCommandMode::Transparent => ExoStatusMode::Transparent,
            ModeCommandMode::Impedance => ExoStatusMode::Impedance,
            ModeCommandMode::Hold => ExoStatusMode::Hold,
            ModeCommandMode::Estop => ExoStatusMode::Estop,
        }
    }
}

impl AssessmentPromptEvent {
    pub fn name(self) -> &'static str {
        match self {
            AssessmentPromptEvent::Start => "start",
            AssessmentPromptEvent::End => "end",
            AssessmentPromptEvent::Finished => "finished",
            AssessmentPromptEvent::Abandoned => "abandoned",
        }
    }
}

impl ExerciseOutcome {
    /// The name of a `RESULT_*` code (`unknown N` for a code this build does not define).
    pub fn result_name(result: u8) -> String {
        ExerciseOutcomeResult::try_from(result)
            .map_or_else(|_| format!("unknown {result}"), |r| r.name().to_string())
    }

    /// The name of a `PATIENT_*` code.
    pub fn behaviour_name(behaviour: u8) -> String {
        ExerciseOutcomePatient::try_from(behaviour)
            .map_or_else(|_| format!("unknown {behaviour}"), |b| b.name().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips_and_an_unknown_one_is_named() {
        for r in ExerciseOutcomeResult::ALL {
            assert_eq!(ExerciseOutcomeResult::try_from(u8::from(r)), Ok(r));
        }
        assert_eq!(
            u8::from(ExerciseOutcomeResult::Fault),
            ExerciseOutcome::RESULT_FAULT
        );
        assert_eq!(ExerciseOutcomeResult::Fault.constant(), "RESULT_FAULT");
        let e = ExoStatusMode::try_from(9).unwrap_err();
        assert_eq!(e.to_string(), "unknown ExoStatus mode code 9");
        assert_eq!(ExerciseOutcome::result_name(42), "unknown 42");
        assert_eq!(ExerciseOutcome::result_name(0), "completed");
        for m in ModeCommandMode::ALL {
            assert_eq!(u8::from(ExoStatusMode::from(m)), u8::from(m));
        }
    }
}
