//! Moving a patient along the difficulty ladder (seed 000 Eq. 11-12) and keeping where they are
//! across restarts: one JSON file per patient.
//!
//! - Up (Eq. 11): the exercise completed, the patient did not resist, and the hand ended within
//!   the tolerance of the target ("the patient can repeat the trajectory movement").
//! - Down (Eq. 12): the patient resisted (discomfort), the player aborted (tracking or torque),
//!   the e-stop was pressed, or the hand ended too far from the target.
//! - Stay: the player rejected the trajectory (nothing moved: not the patient's doing) or the
//!   exercise was cancelled.
//! - Success at the top level completes the stage: the patient stays at the top and should be
//!   re-assessed (§3.3). A re-assessment (a new profile) starts a new stage at the easiest level.

use crate::profile::Profile;
use agree_msgs::agree_msgs::msg::{ExerciseOutcomePatient, ExerciseOutcomeResult};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

pub const STATE_FORMAT: &str = "agree_rl_scheduler/patient_state";
pub const STATE_VERSION: u32 = 1;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Up,
    Down,
    Stay,
}

/// Why the ladder moved (or did not) on one outcome: the cause of each verdict, for the words a
/// report and the log give it and for counting failures by their kind (the history keeps its
/// words).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Why {
    /// Up: completed without resisting, the hand within the tolerance (m).
    Reached {
        error_m: f64,
        tolerance_m: f64,
    },
    /// Down: the patient worked against the motion.
    Resisted,
    /// Down: completed, the hand ended farther than the tolerance from the target (NaN: not
    /// measured).
    ShortOfTarget {
        error_m: f64,
        tolerance_m: f64,
    },
    /// Down: the player held the arm (tracking or torque above its threshold too long).
    AbortedTracking,
    AbortedTorque,
    /// Down: the e-stop was pressed during the exercise.
    Estop,
    /// Stay: the device or the link failed, not the patient.
    Fault,
    /// Stay: the trajectory was rejected; nothing moved.
    Rejected,
    /// Stay: the operator or a shutdown stopped it.
    Cancelled,
}

impl Why {
    pub fn verdict(self) -> Verdict {
        match self {
            Why::Reached { .. } => Verdict::Up,
            Why::Resisted
            | Why::ShortOfTarget { .. }
            | Why::AbortedTracking
            | Why::AbortedTorque
            | Why::Estop => Verdict::Down,
            Why::Fault | Why::Rejected | Why::Cancelled => Verdict::Stay,
        }
    }

    /// What happened, in words.
    pub fn words(self) -> String {
        let cm = |m: f64| m * 100.0;
        match self {
            Why::Reached {
                error_m,
                tolerance_m,
            } => format!(
                "reached the target: the hand ended {:.1} cm from it (tolerance {:.1} cm)",
                cm(error_m),
                cm(tolerance_m)
            ),
            Why::Resisted => "the patient resisted the motion".into(),
            Why::ShortOfTarget {
                error_m,
                tolerance_m,
            } if error_m.is_finite() => format!(
                "short of the target: the hand ended {:.1} cm from it (tolerance {:.1} cm)",
                cm(error_m),
                cm(tolerance_m)
            ),
            Why::ShortOfTarget { .. } => {
                "the hand's final distance from the target was not measured".into()
            }
            Why::AbortedTracking => "aborted: the arm did not follow the trajectory".into(),
            Why::AbortedTorque => "aborted: the interaction torque stayed too high".into(),
            Why::Estop => "the e-stop was pressed".into(),
            Why::Fault => {
                "a fault of the device or the link, not counted against the patient".into()
            }
            Why::Rejected => "the trajectory was rejected: nothing moved".into(),
            Why::Cancelled => "stopped by the operator or a shutdown".into(),
        }
    }
}

/// Eq. 11 / Eq. 12 from one outcome, with its cause; `tolerance` is the largest final hand
/// error that counts as having reached the target, m.
pub fn judge(
    result: ExerciseOutcomeResult,
    behaviour: ExerciseOutcomePatient,
    final_hand_error: f64,
    tolerance: f64,
) -> Why {
    match result {
        ExerciseOutcomeResult::Completed => {
            // NaN (not measured) does not count as reached.
            let reached = final_hand_error.is_finite() && final_hand_error <= tolerance;
            if behaviour == ExerciseOutcomePatient::Resisted {
                Why::Resisted
            } else if !reached {
                Why::ShortOfTarget {
                    error_m: final_hand_error,
                    tolerance_m: tolerance,
                }
            } else {
                Why::Reached {
                    error_m: final_hand_error,
                    tolerance_m: tolerance,
                }
            }
        }
        ExerciseOutcomeResult::AbortedTracking => Why::AbortedTracking,
        ExerciseOutcomeResult::AbortedTorque => Why::AbortedTorque,
        ExerciseOutcomeResult::Estop => Why::Estop,
        // A fault of the device or the link is not the patient's failure.
        ExerciseOutcomeResult::Fault => Why::Fault,
        // Nothing moved, or the operator or a shutdown stopped it.
        ExerciseOutcomeResult::Rejected => Why::Rejected,
        ExerciseOutcomeResult::Cancelled => Why::Cancelled,
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryEntry {
    /// Seconds since the Unix epoch (ROS time of the outcome).
    pub time_s: f64,
    pub stage: u32,
    pub target_id: u32,
    pub level_before: usize,
    pub level_after: usize,
    pub result: u8,
    pub patient_behaviour: u8,
    pub verdict: Verdict,
    /// The player's words.
    pub reason: String,
    /// Why the ladder moved so (`Why::words`); empty in files written before it was kept.
    #[serde(default)]
    pub why: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PatientState {
    pub format: String,
    pub version: u32,
    pub patient_id: String,
    /// The limits of the current stage (the last assessment).
    pub profile: Profile,
    pub stage: u32,
    pub level: usize,
    pub level_count: usize,
    /// The lattice id of the current target: a replanned ladder keeps the patient on it.
    #[serde(default)]
    pub target_id: Option<u32>,
    /// Success at the top level: re-assess before going on.
    pub stage_complete: bool,
    /// The profile file as last read: an edited file is a re-assessment, an unchanged one
    /// leaves a later assessment (received as a message) in force.
    #[serde(default)]
    pub file_profile: Option<Profile>,
    pub history: Vec<HistoryEntry>,
}

#[derive(Debug, Error)]
pub enum StateError {
    #[error("{path}: {message}")]
    File { path: String, message: String },
}

/// The outcome as the ladder sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    pub verdict: Verdict,
    pub why: Why,
    pub level_before: usize,
    pub level: usize,
    pub stage_complete: bool,
}

impl PatientState {
    pub fn new(profile: Profile, level_count: usize) -> PatientState {
        PatientState {
            format: STATE_FORMAT.into(),
            version: STATE_VERSION,
            patient_id: profile.patient_id.clone(),
            profile,
            stage: 1,
            level: 0,
            level_count,
            target_id: None,
            stage_complete: false,
            file_profile: None,
            history: Vec::new(),
        }
    }

    /// Applies one outcome for the target at the current level.
    #[allow(clippy::too_many_arguments)]
    pub fn apply(
        &mut self,
        time_s: f64,
        target_id: u32,
        result: ExerciseOutcomeResult,
        behaviour: ExerciseOutcomePatient,
        final_hand_error: f64,
        tolerance: f64,
        reason: &str,
    ) -> Applied {
        let why = judge(result, behaviour, final_hand_error, tolerance);
        let v = why.verdict();
        let before = self.level;
        let top = self.level_count.saturating_sub(1);
        match v {
            Verdict::Up if self.level >= top => self.stage_complete = true,
            Verdict::Up => self.level += 1,
            Verdict::Down => {
                self.level = self.level.saturating_sub(1);
                self.stage_complete = false;
            }
            Verdict::Stay => {}
        }
        self.history.push(HistoryEntry {
            time_s,
            stage: self.stage,
            target_id,
            level_before: before,
            level_after: self.level,
            result: result.into(),
            patient_behaviour: behaviour.into(),
            verdict: v,
            reason: reason.to_string(),
            why: why.words(),
        });
        Applied {
            verdict: v,
            why,
            level_before: before,
            level: self.level,
            stage_complete: self.stage_complete,
        }
    }

    /// A re-assessment: new limits, a new ladder, a new stage from its easiest level.
    pub fn reassess(&mut self, profile: Profile, level_count: usize) {
        self.profile = profile;
        self.level_count = level_count;
        self.stage += 1;
        self.level = 0;
        self.target_id = None;
        self.stage_complete = false;
    }

    /// A replanned ladder for the same stage (its targets as lattice ids, in order): the patient
    /// stays on their target if it is still there, else at the same level inside the ladder.
    pub fn fit_to(&mut self, ids: &[u32]) {
        self.level_count = ids.len();
        if let Some(k) = self
            .target_id
            .and_then(|id| ids.iter().position(|&x| x == id))
        {
            self.level = k;
        }
        self.level = self.level.min(ids.len().saturating_sub(1));
        self.target_id = ids.get(self.level).copied();
    }

    pub fn path(dir: &Path, patient_id: &str) -> PathBuf {
        dir.join(format!("{patient_id}.json"))
    }

    /// Loads the patient's state, `None` when there is none yet.
    pub fn load(dir: &Path, patient_id: &str) -> Result<Option<PatientState>, StateError> {
        let path = PatientState::path(dir, patient_id);
        let err = |message: String| StateError::File {
            path: path.display().to_string(),
            message,
        };
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(err(e.to_string())),
        };
        let state: PatientState = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        if state.format != STATE_FORMAT || state.version != STATE_VERSION {
            return Err(err(format!(
                "format {:?} version {}; expected {STATE_FORMAT:?} version {STATE_VERSION}",
                state.format, state.version
            )));
        }
        if state.patient_id != patient_id {
            return Err(err(format!("holds patient {:?}", state.patient_id)));
        }
        Ok(Some(state))
    }

    /// Writes atomically (temporary file, then rename): a crash never leaves half a state.
    pub fn save(&self, dir: &Path) -> Result<(), StateError> {
        let path = PatientState::path(dir, &self.patient_id);
        let err = |message: String| StateError::File {
            path: path.display().to_string(),
            message,
        };
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string_pretty(self).expect("a state serializes");
        std::fs::write(&tmp, text).map_err(|e| err(e.to_string()))?;
        std::fs::rename(&tmp, &path).map_err(|e| err(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::case_study;
    use ExerciseOutcomePatient as P;
    use ExerciseOutcomeResult as R;

    const TOL: f64 = 0.03;

    fn state(levels: usize) -> PatientState {
        PatientState::new(case_study(), levels)
    }

    fn ok(s: &mut PatientState) -> Applied {
        s.apply(0.0, 0, R::Completed, P::Followed, 0.01, TOL, "")
    }

    fn resisted(s: &mut PatientState) -> Applied {
        s.apply(0.0, 0, R::Completed, P::Resisted, 0.01, TOL, "")
    }

    #[test]
    fn verdicts_of_every_result() {
        let v = |r, b, e| judge(r, b, e, TOL).verdict();
        assert_eq!(v(R::Completed, P::Passive, 0.0), Verdict::Up);
        assert_eq!(v(R::Completed, P::Followed, TOL), Verdict::Up);
        assert_eq!(v(R::Completed, P::Followed, TOL + 1e-6), Verdict::Down);
        assert_eq!(v(R::Completed, P::Followed, f64::NAN), Verdict::Down);
        assert_eq!(v(R::Completed, P::Resisted, 0.0), Verdict::Down);
        assert_eq!(v(R::AbortedTracking, P::Passive, 0.0), Verdict::Down);
        assert_eq!(v(R::AbortedTorque, P::Passive, 0.0), Verdict::Down);
        // However the patient behaved before it, a fault does not move them.
        assert_eq!(v(R::Fault, P::Resisted, 0.5), Verdict::Stay);
        assert_eq!(v(R::Estop, P::Passive, 0.0), Verdict::Down);
        assert_eq!(v(R::Rejected, P::Passive, 0.0), Verdict::Stay);
        assert_eq!(v(R::Cancelled, P::Passive, 0.0), Verdict::Stay);
    }

    #[test]
    fn every_verdict_says_why_in_words() {
        let w = |r, b, e| judge(r, b, e, TOL).words();
        assert_eq!(
            w(R::Completed, P::Followed, 0.012),
            "reached the target: the hand ended 1.2 cm from it (tolerance 3.0 cm)"
        );
        assert_eq!(
            w(R::Completed, P::Passive, 0.045),
            "short of the target: the hand ended 4.5 cm from it (tolerance 3.0 cm)"
        );
        // Resisting is the cause even when the hand also ended short.
        assert_eq!(
            w(R::Completed, P::Resisted, 0.2),
            "the patient resisted the motion"
        );
        assert!(w(R::Completed, P::Passive, f64::NAN).contains("not measured"));
        assert!(w(R::AbortedTorque, P::Passive, 0.0).contains("torque"));
        assert!(w(R::Fault, P::Resisted, 0.5).contains("not counted against the patient"));
        let mut s = state(3);
        let a = resisted(&mut s);
        assert_eq!(a.why, Why::Resisted);
        assert_eq!(s.history[0].why, "the patient resisted the motion");
    }

    #[test]
    fn up_and_down_at_the_ends_of_the_ladder() {
        let mut s = state(3);
        // Down at the bottom stays at the bottom.
        let a = resisted(&mut s);
        assert_eq!((a.verdict, a.level_before, a.level), (Verdict::Down, 0, 0));
        assert_eq!((ok(&mut s).level, ok(&mut s).level), (1, 2));
        assert!(!s.stage_complete);
        // Success at the top completes the stage without leaving the ladder.
        let a = ok(&mut s);
        assert_eq!(
            (a.verdict, a.level, a.stage_complete),
            (Verdict::Up, 2, true)
        );
        assert_eq!(resisted(&mut s).level, 1);
        assert!(!s.stage_complete, "a step down reopens the stage");
        assert_eq!(s.history.len(), 5);
        // A replanned ladder keeps the patient on their target.
        s.target_id = Some(7);
        s.fit_to(&[3, 5, 7, 9]);
        assert_eq!((s.level, s.level_count), (2, 4));
        s.fit_to(&[3]);
        assert_eq!((s.level, s.target_id), (0, Some(3)));
        s.reassess(case_study(), 10);
        assert_eq!(
            (s.stage, s.level, s.level_count, s.stage_complete),
            (2, 0, 10, false)
        );
        // A one-level ladder: never moves, completes on success.
        let mut one = state(1);
        assert_eq!(ok(&mut one).level, 0);
        assert!(one.stage_complete);
    }

    #[test]
    fn state_survives_a_save_and_load() {
        let dir = std::env::temp_dir().join(format!("agree_state_{}", std::process::id()));
        let mut s = state(5);
        ok(&mut s);
        s.save(&dir).unwrap();
        let back = PatientState::load(&dir, "case_study").unwrap().unwrap();
        assert_eq!(back, s);
        assert!(PatientState::load(&dir, "nobody").unwrap().is_none());
        std::fs::write(PatientState::path(&dir, "case_study"), "{").unwrap();
        let e = PatientState::load(&dir, "case_study")
            .unwrap_err()
            .to_string();
        assert!(e.contains("case_study.json"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
