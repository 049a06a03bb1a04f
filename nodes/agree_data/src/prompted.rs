//! An assessment as it arrives: `/joint_states` and the protocol's prompts
//! (`/agree/assessment/prompt`), cut into [`Trial`]s by the prompts' stamps. No DDS and no
//! clock: the live recorder and `agree_recorder assess` on a bag cut the same trials.
//!
//! Samples are kept whole and cut when the trials are asked for, by stamp: a prompt that
//! arrives a little before or after the samples around it cuts the same trial.

use crate::assess::{Effort, End, Trial};
use crate::Repetition;
use agree_msgs::agree_msgs::msg::AssessmentPrompt;

/// The words of a prompt, for a joint of AGREE (signs of `config/agree_model.yaml`) or any other.
pub fn prompt_text(joint_name: &str, toward: End, effort: Effort) -> String {
    let movement = match (joint_name, toward) {
        ("shoulder_abduction", End::Min) => "raise your arm out to the side",
        ("shoulder_abduction", End::Max) => "bring your arm in across your body",
        ("shoulder_flexion", End::Min) => "raise your arm forward",
        ("shoulder_flexion", End::Max) => "swing your arm back",
        ("shoulder_rotation", End::Min) => "turn your forearm in toward your body",
        ("shoulder_rotation", End::Max) => "turn your forearm out, away from your body",
        ("elbow_flexion", End::Max) => "bend your elbow",
        ("elbow_flexion", End::Min) => "straighten your elbow",
        (_, End::Min) => "move toward the lower end of the range",
        (_, End::Max) => "move toward the upper end of the range",
    };
    match effort {
        Effort::Far => format!("{movement} as far as is comfortable, hold it, then rest"),
        Effort::Fast => format!("{movement} as fast as is comfortable, then back to rest"),
    }
}

pub fn end_name(toward: End) -> &'static str {
    match toward {
        End::Min => "min",
        End::Max => "max",
    }
}

pub fn effort_name(effort: Effort) -> &'static str {
    match effort {
        Effort::Far => "far",
        Effort::Fast => "fast",
    }
}

/// Where the protocol stands after a prompt.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    Running,
    Finished,
    Abandoned(String),
}

#[derive(Debug, Clone)]
struct Window {
    trial: u32,
    joint: usize,
    toward: End,
    effort: Effort,
    start: f64,
    end: Option<f64>,
}

/// The trials of one assessment, and what went wrong with the protocol itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Collected {
    pub joint_names: Vec<String>,
    pub trials: Vec<Trial>,
    /// Per joint, the median of the trials' first samples: where the patient rested at the
    /// prompts.
    pub rest: Vec<f64>,
    /// In words: trials cut short, prompts that could not be used, a protocol that did not end.
    pub gaps: Vec<String>,
}

/// Joint states and prompts in, trials out.
#[derive(Debug, Clone, Default)]
pub struct PromptedRecording {
    joint_names: Vec<String>,
    samples: Vec<(f64, Vec<f64>)>,
    windows: Vec<Window>,
    trial_count: u32,
    progress: Option<Progress>,
    gaps: Vec<String>,
}

impl PromptedRecording {
    pub fn new() -> PromptedRecording {
        PromptedRecording::default()
    }

    /// One joint state (stamp in s). The first one's names fix the joint order; a sample with
    /// other names or a length that does not match them is refused, not reordered silently.
    pub fn on_joint_state(
        &mut self,
        stamp: f64,
        names: &[String],
        q: &[f64],
    ) -> Result<(), String> {
        if self.joint_names.is_empty() {
            self.joint_names = names.to_vec();
        }
        if names != self.joint_names.as_slice() || q.len() != names.len() {
            return Err(format!(
                "joint state at {stamp:.3} s: names {names:?} with {} positions, expected {:?}",
                q.len(),
                self.joint_names
            ));
        }
        self.samples.push((stamp, q.to_vec()));
        Ok(())
    }

    pub fn on_prompt(&mut self, p: &AssessmentPrompt) -> Result<Progress, String> {
        let stamp = p.header.stamp.to_secs_f64();
        self.trial_count = self.trial_count.max(p.trial_count);
        match p.event {
            AssessmentPrompt::START => {
                let toward = match p.toward.as_str() {
                    "min" => End::Min,
                    "max" => End::Max,
                    other => {
                        return Err(format!(
                            "prompt {}: toward {other:?}: expected min or max",
                            p.trial
                        ))
                    }
                };
                let effort = match p.effort.as_str() {
                    "far" => Effort::Far,
                    "fast" => Effort::Fast,
                    other => {
                        return Err(format!(
                            "prompt {}: effort {other:?}: expected far or fast",
                            p.trial
                        ))
                    }
                };
                let Some(joint) = self.joint_names.iter().position(|n| *n == p.joint_name) else {
                    return Err(format!(
                        "prompt {}: joint {:?} is not among the joint states' {:?}",
                        p.trial, p.joint_name, self.joint_names
                    ));
                };
                self.close_open(stamp, "the next trial began");
                self.windows.push(Window {
                    trial: p.trial,
                    joint,
                    toward,
                    effort,
                    start: stamp,
                    end: None,
                });
            }
            AssessmentPrompt::END => match self.windows.last_mut() {
                Some(w) if w.trial == p.trial && w.end.is_none() => w.end = Some(stamp),
                _ => self.gaps.push(format!(
                    "trial {}: an END without its START, ignored",
                    p.trial + 1
                )),
            },
            AssessmentPrompt::FINISHED => {
                self.close_open(stamp, "the protocol finished");
                self.progress = Some(Progress::Finished);
            }
            AssessmentPrompt::ABANDONED => {
                self.close_open(stamp, "the protocol was abandoned");
                self.gaps.push(format!(
                    "the protocol was abandoned after {} of {} trials: {}",
                    self.windows.len(),
                    self.trial_count,
                    p.text
                ));
                self.progress = Some(Progress::Abandoned(p.text.clone()));
            }
            other => {
                return Err(format!(
                    "prompt {}: event {other} is not a prompt event",
                    p.trial
                ))
            }
        }
        Ok(self.progress.clone().unwrap_or(Progress::Running))
    }

    fn close_open(&mut self, stamp: f64, why: &str) {
        if let Some(w) = self.windows.last_mut().filter(|w| w.end.is_none()) {
            self.gaps.push(format!(
                "trial {}: no END prompt, cut short where {why}",
                w.trial + 1
            ));
            w.end = Some(stamp);
        }
    }

    /// Every trial so far, cut by stamp (t from its START).
    pub fn collect(&self) -> Collected {
        let mut samples: Vec<&(f64, Vec<f64>)> = self.samples.iter().collect();
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut gaps = self.gaps.clone();
        if self.progress.is_none() {
            gaps.push(format!(
                "the protocol did not finish: {} of {} trials prompted",
                self.windows.len(),
                self.trial_count
            ));
        }
        let last_stamp = samples.last().map_or(f64::NAN, |s| s.0);
        let mut trials = Vec::new();
        for w in &self.windows {
            let end = w.end.unwrap_or(last_stamp);
            let a = samples.partition_point(|s| s.0 < w.start);
            let b = samples.partition_point(|s| s.0 <= end);
            if b <= a {
                gaps.push(format!(
                    "trial {}: no joint state between its prompts",
                    w.trial + 1
                ));
                continue;
            }
            trials.push(Trial {
                joint: w.joint,
                toward: w.toward,
                effort: w.effort,
                samples: Repetition {
                    rep: w.trial + 1,
                    time: samples[a..b].iter().map(|s| s.0 - w.start).collect(),
                    position: samples[a..b].iter().map(|s| s.1.clone()).collect(),
                },
            });
        }
        let rest = (0..self.joint_names.len())
            .map(|j| {
                let mut first: Vec<f64> = trials.iter().map(|t| t.samples.position[0][j]).collect();
                first.sort_by(f64::total_cmp);
                first.get(first.len() / 2).copied().unwrap_or(f64::NAN)
            })
            .collect();
        Collected {
            joint_names: self.joint_names.clone(),
            trials,
            rest,
            gaps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_msgs::builtin_interfaces::msg::Time;

    fn names() -> Vec<String> {
        ["a", "b"].map(String::from).to_vec()
    }

    fn prompt(event: u8, trial: u32, at: f64) -> AssessmentPrompt {
        let mut p = AssessmentPrompt {
            event,
            trial,
            trial_count: 3,
            joint_name: "b".into(),
            toward: "max".into(),
            effort: "far".into(),
            ..Default::default()
        };
        p.header.stamp = Time::from_nanos((at * 1e9).round() as i64);
        p
    }

    /// Samples every 10 ms over [0, 3) s: joint b's value is the time.
    fn recording() -> PromptedRecording {
        let mut r = PromptedRecording::new();
        for i in 0..300 {
            let t = i as f64 * 0.01;
            r.on_joint_state(t, &names(), &[0.5, t]).unwrap();
        }
        r
    }

    #[test]
    fn trials_are_cut_by_the_prompts_stamps_whatever_the_arrival_order() {
        let mut r = PromptedRecording::new();
        // The END and FINISHED prompts arrive before the samples they follow.
        r.on_joint_state(0.0, &names(), &[0.5, 0.0]).unwrap();
        r.on_prompt(&prompt(AssessmentPrompt::START, 0, 0.5))
            .unwrap();
        r.on_prompt(&prompt(AssessmentPrompt::END, 0, 1.0)).unwrap();
        let done = r
            .on_prompt(&prompt(AssessmentPrompt::FINISHED, 1, 2.0))
            .unwrap();
        assert_eq!(done, Progress::Finished);
        for i in (1..300).rev() {
            let t = i as f64 * 0.01;
            r.on_joint_state(t, &names(), &[0.5, t]).unwrap();
        }
        let c = r.collect();
        assert_eq!(c.trials.len(), 1);
        let t = &c.trials[0];
        assert_eq!((t.joint, t.toward, t.effort), (1, End::Max, Effort::Far));
        assert_eq!(t.samples.time.len(), 51);
        assert!((t.samples.position[0][1] - 0.5).abs() < 1e-12 && t.samples.time[0].abs() < 1e-12);
        assert!((t.samples.time[50] - 0.5).abs() < 1e-9);
        assert!((c.rest[0] - 0.5).abs() < 1e-12);
        assert!(c.gaps.is_empty(), "{:?}", c.gaps);
    }

    #[test]
    fn a_protocol_cut_short_says_what_is_missing() {
        let mut r = recording();
        r.on_prompt(&prompt(AssessmentPrompt::START, 0, 0.2))
            .unwrap();
        // No END: the next START closes it.
        r.on_prompt(&prompt(AssessmentPrompt::START, 1, 1.0))
            .unwrap();
        r.on_prompt(&prompt(AssessmentPrompt::END, 1, 1.5)).unwrap();
        let mut abandoned = prompt(AssessmentPrompt::ABANDONED, 1, 2.0);
        abandoned.text = "the device left transparent mode".into();
        let progress = r.on_prompt(&abandoned).unwrap();
        assert!(matches!(progress, Progress::Abandoned(_)));
        let c = r.collect();
        assert_eq!(c.trials.len(), 2);
        assert!((c.trials[0].samples.duration() - 0.8).abs() < 1e-9);
        assert_eq!(
            c.gaps,
            vec![
                "trial 1: no END prompt, cut short where the next trial began".to_string(),
                "the protocol was abandoned after 2 of 3 trials: the device left transparent mode"
                    .to_string(),
            ]
        );
        // Never finished nor abandoned: said so.
        let mut r = recording();
        r.on_prompt(&prompt(AssessmentPrompt::START, 0, 0.2))
            .unwrap();
        let c = r.collect();
        assert_eq!(c.trials[0].samples.time.len(), 280);
        assert!(c
            .gaps
            .iter()
            .any(|g| g == "the protocol did not finish: 1 of 3 trials prompted"));
    }

    #[test]
    fn bad_prompts_and_joint_states_are_refused_by_name() {
        let mut r = recording();
        let mut p = prompt(AssessmentPrompt::START, 0, 0.2);
        p.toward = "up".into();
        assert_eq!(
            r.on_prompt(&p).unwrap_err(),
            "prompt 0: toward \"up\": expected min or max"
        );
        p.toward = "min".into();
        p.joint_name = "elbow".into();
        assert!(r
            .on_prompt(&p)
            .unwrap_err()
            .contains("joint \"elbow\" is not among"));
        let other = ["b", "a"].map(String::from);
        assert!(r.on_joint_state(3.0, &other, &[0.0, 0.0]).is_err());
        assert!(r.on_joint_state(3.0, &names(), &[0.0]).is_err());
    }
}
