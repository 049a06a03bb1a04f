//! What the player may command: the device's software limits, narrowed by the patient's range and
//! hand speed when a profile is known. Everything the player sends is checked against these.

use agree_model::spline::Envelope;
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::PatientProfile;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq)]
pub struct SafetyLimits {
    pub joint_names: Vec<String>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    /// rad/s per joint.
    pub max_velocity: Vec<f64>,
    /// rad/s^2 per joint.
    pub max_acceleration: Vec<f64>,
    /// V_m, m/s, when a patient profile is known.
    pub max_hand_speed: Option<f64>,
    pub patient_id: Option<String>,
}

#[derive(Debug, Error, PartialEq)]
pub enum LimitsError {
    #[error("patient profile: {0}")]
    Profile(String),
}

impl SafetyLimits {
    /// The device's limits, speed and acceleration at the model's `trajectory_share` (a margin
    /// below what the device itself faults on, the same share the scheduler plans within).
    pub fn device(model: &ArmModel) -> SafetyLimits {
        let l = &model.limits;
        SafetyLimits {
            joint_names: model.joint_names.clone(),
            min: l.min.clone(),
            max: l.max.clone(),
            max_velocity: l.trajectory_velocity(),
            max_acceleration: l.trajectory_acceleration(),
            max_hand_speed: None,
            patient_id: None,
        }
    }

    /// Narrowed to a patient's range (matched by joint name) and hand speed.
    pub fn with_patient(&self, p: &PatientProfile) -> Result<SafetyLimits, LimitsError> {
        let bad = |m: String| LimitsError::Profile(m);
        let n = p.joint_names.len();
        if p.min_position.len() != n || p.max_position.len() != n {
            return Err(bad(format!(
                "{} joint names, {} minima, {} maxima",
                n,
                p.min_position.len(),
                p.max_position.len()
            )));
        }
        if !(p.max_hand_speed.is_finite() && p.max_hand_speed > 0.0) {
            return Err(bad(format!(
                "max_hand_speed {} must be > 0",
                p.max_hand_speed
            )));
        }
        let mut out = self.clone();
        for (i, name) in self.joint_names.iter().enumerate() {
            let k = p
                .joint_names
                .iter()
                .position(|x| x == name)
                .ok_or_else(|| bad(format!("no range for joint {name:?}")))?;
            let (lo, hi) = (p.min_position[k], p.max_position[k]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad(format!("{name}: range {lo}..{hi} rad")));
            }
            out.min[i] = self.min[i].max(lo);
            out.max[i] = self.max[i].min(hi);
            if out.min[i] >= out.max[i] {
                return Err(bad(format!(
                    "{name}: the patient's range {:.1}..{:.1} deg lies outside the device's",
                    lo.to_degrees(),
                    hi.to_degrees()
                )));
            }
        }
        out.max_hand_speed = Some(p.max_hand_speed);
        out.patient_id = Some(p.patient_id.clone());
        Ok(out)
    }

    /// These limits as the shared dense check takes them.
    pub fn envelope(&self) -> Envelope<'_> {
        Envelope {
            min: &self.min,
            max: &self.max,
            max_velocity: &self.max_velocity,
            max_acceleration: &self.max_acceleration,
            max_hand_speed: self.max_hand_speed,
        }
    }

    pub fn contains(&self, q: &[f64]) -> bool {
        q.iter()
            .enumerate()
            .all(|(i, &x)| x >= self.min[i] && x <= self.max[i])
    }
}
