//! The active assessment, measured: joint states and prompts in (live or from a bag), the
//! patient's profile out, in the profile YAML layout with how each value was derived and what
//! could not be measured. No DDS and no clock.

use crate::config::AssessmentParams;
use agree_bag::{BagReader, Filter};
use agree_data::assess::{assess, Assessment};
use agree_data::profile::{measured, ProfileFile, ProfileRules};
use agree_data::prompted::{Collected, Progress, PromptedRecording};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::AssessmentPrompt;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::topics::{ASSESSMENT_PROMPT, JOINT_STATES};
use agree_msgs::RosMessage;
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum AssessError {
    #[error("{bag}: {message}")]
    Bag { bag: String, message: String },
    #[error("the joint states name {names:?}, not the arm model's joints {model:?}")]
    Joints {
        names: Vec<String>,
        model: Vec<String>,
    },
}

/// What an assessment gave.
#[derive(Debug, Clone)]
pub struct Measured {
    pub profile: ProfileFile,
    pub assessment: Assessment,
    pub trials: usize,
}

/// The rules a measured profile takes from the parameters.
pub fn rules(p: &AssessmentParams) -> ProfileRules {
    ProfileRules {
        limiting_share: p.limiting_share.clone(),
        healthy_hand_speed: p.healthy_hand_speed,
    }
}

/// Assess the trials of `c` with the arm model's hand speed.
pub fn measure(
    c: &Collected,
    model: &ArmModel,
    patient_id: &str,
    p: &AssessmentParams,
) -> Result<Measured, AssessError> {
    // The joint states' order to the model's, for the hand speed.
    let order: Option<Vec<usize>> = model
        .joint_names
        .iter()
        .map(|n| c.joint_names.iter().position(|k| k == n))
        .collect();
    let order = match order {
        Some(o) if c.joint_names.len() == model.joint_names.len() => o,
        _ => {
            return Err(AssessError::Joints {
                names: c.joint_names.clone(),
                model: model.joint_names.clone(),
            })
        }
    };
    let hand_speed = |q: &[f64], qd: &[f64]| {
        let q: Vec<f64> = order.iter().map(|&k| q[k]).collect();
        let qd: Vec<f64> = order.iter().map(|&k| qd[k]).collect();
        model.hand_speed(&q, &qd)
    };
    let mut assessment = assess(&c.trials, &c.joint_names, &hand_speed);
    // The protocol's own problems first: they explain the measurements' gaps.
    let mut gaps = c.gaps.clone();
    gaps.append(&mut assessment.gaps);
    assessment.gaps = gaps;
    let profile = measured(patient_id, &assessment, &c.joint_names, &c.rest, &rules(p));
    Ok(Measured {
        profile,
        assessment,
        trials: c.trials.len(),
    })
}

/// The joint states and prompts of a bag, in log-time order, as the live recorder gets them.
pub fn collect_bag(bag: &Path) -> Result<Collected, AssessError> {
    let err = |message: String| AssessError::Bag {
        bag: bag.display().to_string(),
        message,
    };
    let reader = BagReader::open(bag).map_err(|e| err(e.to_string()))?;
    let (js, pr) = (
        format!("/{}", JOINT_STATES.name),
        format!("/{}", ASSESSMENT_PROMPT.name),
    );
    let msgs = reader
        .messages(&Filter {
            topics: vec![js.clone(), pr.clone()],
            ..Filter::default()
        })
        .map_err(|e| err(e.to_string()))?;
    let mut rec = PromptedRecording::new();
    let (mut states, mut prompts) = (0usize, 0usize);
    for m in &msgs {
        if *m.topic == *js && *m.ros_type == *JointState::ROS_TYPE {
            let s: JointState =
                agree_msgs::decode(&m.data).map_err(|e| err(format!("{js}: {e}")))?;
            rec.on_joint_state(s.header.stamp.to_secs_f64(), &s.name, &s.position)
                .map_err(|e| err(format!("{js}: {e}")))?;
            states += 1;
        } else if *m.topic == *pr {
            let p: AssessmentPrompt =
                agree_msgs::decode(&m.data).map_err(|e| err(format!("{pr}: {e}")))?;
            rec.on_prompt(&p).map_err(|e| err(format!("{pr}: {e}")))?;
            prompts += 1;
        }
    }
    if states == 0 || prompts == 0 {
        return Err(err(format!(
            "{states} messages on {js} and {prompts} on {pr}: an assessment needs both"
        )));
    }
    Ok(rec.collect())
}

/// An assessment recorded live: the recorder's writer thread feeds it what arrives, and it
/// measures once the protocol ends (or the wait for it does).
#[derive(Debug, Clone)]
pub struct LiveAssessment {
    rec: PromptedRecording,
    model: ArmModel,
    params: AssessmentParams,
    done: bool,
}

impl LiveAssessment {
    pub fn new(model: ArmModel, params: AssessmentParams) -> LiveAssessment {
        LiveAssessment {
            rec: PromptedRecording::new(),
            model,
            params,
            done: false,
        }
    }

    pub fn on_joint_state(
        &mut self,
        stamp: f64,
        names: &[String],
        q: &[f64],
    ) -> Result<(), String> {
        if self.done {
            return Ok(());
        }
        self.rec.on_joint_state(stamp, names, q)
    }

    /// The measurement, once this prompt ended the protocol.
    pub fn on_prompt(&mut self, p: &AssessmentPrompt) -> Result<Option<Measured>, String> {
        if self.done {
            return Ok(None);
        }
        match self.rec.on_prompt(p)? {
            Progress::Running => Ok(None),
            Progress::Finished | Progress::Abandoned(_) => self.measure_now().map(Some),
        }
    }

    /// Measures what arrived so far (the protocol's end never came: that is among its gaps).
    pub fn measure_now(&mut self) -> Result<Measured, String> {
        self.done = true;
        let id = self.params.patient_id.clone();
        measure(&self.rec.collect(), &self.model, &id, &self.params).map_err(|e| e.to_string())
    }
}
