//! A patient's assessed limits (seed 000 §3.1): per-joint range, maximum and healthy hand speed,
//! limb length, the limiting posture the target lattice is built around, and the start posture
//! the exercises begin from. Read from a YAML file (degrees, for people) or a PatientProfile
//! message (radians).

use agree_msgs::agree_msgs::msg::PatientProfile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum ProfileError {
    #[error("{origin}: {field}: {message}")]
    Invalid {
        origin: String,
        field: String,
        message: String,
    },
    #[error("{origin}: {message}")]
    Parse { origin: String, message: String },
}

pub use agree_data::profile::{ProfileFile, RangeDeg};

/// A checked profile in radians, joints in the device's order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    pub patient_id: String,
    pub joint_names: Vec<String>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub limiting_posture: Vec<f64>,
    pub start_posture: Vec<f64>,
    /// V_m, m/s.
    pub max_hand_speed: f64,
    /// V_a, m/s.
    pub healthy_hand_speed: f64,
    /// l, m.
    pub limb_length: f64,
}

impl Profile {
    /// The same patient limits, whoever they belong to: what a policy is trained for.
    pub fn same_limits(&self, other: &Profile) -> bool {
        let renamed = Profile {
            patient_id: other.patient_id.clone(),
            ..self.clone()
        };
        renamed == *other
    }

    /// Reads a profile file; `joint_names` is the device's order, `model_limb_length` is used
    /// when the file gives none.
    pub fn load(
        path: &Path,
        joint_names: &[String],
        model_limb_length: f64,
    ) -> Result<Profile, ProfileError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ProfileError::Parse {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        Profile::from_yaml(&text, &origin, joint_names, model_limb_length)
    }

    pub fn from_yaml(
        text: &str,
        origin: &str,
        joint_names: &[String],
        model_limb_length: f64,
    ) -> Result<Profile, ProfileError> {
        let file: ProfileFile = serde_yaml_ng::from_str(text).map_err(|e| ProfileError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let invalid = |field: &str, message: String| ProfileError::Invalid {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        let per_joint = |field: &str, map: &BTreeMap<String, f64>| -> Result<Vec<f64>, _> {
            check_names(field, map.keys(), joint_names).map_err(|m| invalid(field, m))?;
            Ok(joint_names
                .iter()
                .map(|n| map[n].to_radians())
                .collect::<Vec<_>>())
        };
        check_names("joints", file.joints.keys(), joint_names).map_err(|m| {
            // A measured profile says why a joint is missing: the assessment's own words.
            let why: Vec<&str> = joint_names
                .iter()
                .filter(|n| !file.joints.contains_key(*n))
                .flat_map(|n| {
                    file.assessment_gaps
                        .iter()
                        .filter(move |g| g.starts_with(n.as_str()))
                })
                .map(String::as_str)
                .collect();
            if why.is_empty() {
                invalid("joints", m)
            } else {
                invalid(
                    "joints",
                    format!("{m} (the assessment: {})", why.join("; ")),
                )
            }
        })?;
        let profile = Profile {
            patient_id: file.patient_id,
            joint_names: joint_names.to_vec(),
            min: joint_names
                .iter()
                .map(|n| file.joints[n].min_deg.to_radians())
                .collect(),
            max: joint_names
                .iter()
                .map(|n| file.joints[n].max_deg.to_radians())
                .collect(),
            limiting_posture: per_joint("limiting_posture_deg", &file.limiting_posture_deg)?,
            start_posture: per_joint("start_posture_deg", &file.start_posture_deg)?,
            max_hand_speed: file.max_hand_speed,
            healthy_hand_speed: file.healthy_hand_speed,
            limb_length: file.limb_length.unwrap_or(model_limb_length),
        };
        profile.check().map_err(|(f, m)| invalid(&f, m))?;
        Ok(profile)
    }

    /// From the message, its joints put in the device's order (`joint_names`); a message without
    /// a start posture keeps the caller's `start_posture` (the posture exercises start from).
    pub fn from_msg(
        msg: &PatientProfile,
        joint_names: &[String],
        start_posture: &[f64],
    ) -> Result<Profile, ProfileError> {
        let invalid = |field: &str, message: String| ProfileError::Invalid {
            origin: "PatientProfile message".into(),
            field: field.into(),
            message,
        };
        let n = msg.joint_names.len();
        let given_start = !msg.start_posture.is_empty();
        for (field, v) in [
            ("min_position", &msg.min_position),
            ("max_position", &msg.max_position),
            ("limiting_posture", &msg.limiting_posture),
            ("start_posture", &msg.start_posture),
        ] {
            if v.len() != n && (field != "start_posture" || given_start) {
                return Err(invalid(
                    field,
                    format!("{} values for {n} joint names", v.len()),
                ));
            }
        }
        let keys: Vec<String> = msg.joint_names.clone();
        check_names("joint_names", keys.iter(), joint_names)
            .map_err(|m| invalid("joint_names", m))?;
        if n != joint_names.len() {
            return Err(invalid(
                "joint_names",
                format!("{n} names for {} joints", joint_names.len()),
            ));
        }
        let order: Vec<usize> = joint_names
            .iter()
            .map(|name| {
                msg.joint_names
                    .iter()
                    .position(|k| k == name)
                    .expect("checked")
            })
            .collect();
        let pick = |v: &[f64]| order.iter().map(|&k| v[k]).collect::<Vec<f64>>();
        let profile = Profile {
            patient_id: msg.patient_id.clone(),
            joint_names: joint_names.to_vec(),
            min: pick(&msg.min_position),
            max: pick(&msg.max_position),
            limiting_posture: pick(&msg.limiting_posture),
            start_posture: if given_start {
                pick(&msg.start_posture)
            } else {
                start_posture.to_vec()
            },
            max_hand_speed: msg.max_hand_speed,
            healthy_hand_speed: msg.healthy_hand_speed,
            limb_length: msg.limb_length,
        };
        profile
            .check()
            .map_err(|(field, message)| ProfileError::Invalid {
                origin: "PatientProfile message".into(),
                field,
                message,
            })?;
        Ok(profile)
    }

    pub fn to_msg(&self) -> PatientProfile {
        PatientProfile {
            patient_id: self.patient_id.clone(),
            joint_names: self.joint_names.clone(),
            min_position: self.min.clone(),
            max_position: self.max.clone(),
            limiting_posture: self.limiting_posture.clone(),
            start_posture: self.start_posture.clone(),
            max_hand_speed: self.max_hand_speed,
            healthy_hand_speed: self.healthy_hand_speed,
            limb_length: self.limb_length,
            ..Default::default()
        }
    }

    /// The range the device can move the patient in: the patient's range cut to the device's
    /// software limits. Returns what was cut, for the log; an error when the limiting or start
    /// posture lies outside what remains.
    pub fn within_device(
        &self,
        device: &agree_model::JointLimits,
    ) -> Result<(Profile, Vec<String>), ProfileError> {
        let mut p = self.clone();
        let mut cut = Vec::new();
        for i in 0..p.joint_names.len() {
            let name = &p.joint_names[i];
            if p.min[i] < device.min[i] {
                cut.push(format!(
                    "{name}: patient min {:.1} deg is past the device's {:.1} deg",
                    p.min[i].to_degrees(),
                    device.min[i].to_degrees()
                ));
                p.min[i] = device.min[i];
            }
            if p.max[i] > device.max[i] {
                cut.push(format!(
                    "{name}: patient max {:.1} deg is past the device's {:.1} deg",
                    p.max[i].to_degrees(),
                    device.max[i].to_degrees()
                ));
                p.max[i] = device.max[i];
            }
        }
        p.check()
            .map_err(|(field, message)| ProfileError::Invalid {
                origin: "the patient's range within the device's limits".into(),
                field,
                message,
            })?;
        Ok((p, cut))
    }

    /// The joint limit on the side `q` lies (seed 000's theta_max as an excursion from the
    /// neutral posture q = 0).
    pub fn limit_toward(&self, joint: usize, q: f64) -> f64 {
        if q >= 0.0 {
            self.max[joint]
        } else {
            -self.min[joint]
        }
    }

    /// Seed 000 Eq. 5 for every joint at posture `q`.
    pub fn azimuth_rewards(&self, q: &[f64]) -> Vec<f64> {
        q.iter()
            .enumerate()
            .map(|(i, &qi)| {
                let limit = self.limit_toward(i, qi);
                if limit > 1e-9 {
                    crate::reward::azimuth(qi, limit)
                } else {
                    // A range that ends at the neutral posture: any excursion to that side is
                    // past the limit.
                    -qi.abs() / (self.max[i] - self.min[i])
                }
            })
            .collect()
    }

    pub fn within_limits(&self, q: &[f64], tolerance: f64) -> bool {
        q.iter()
            .enumerate()
            .all(|(i, &x)| x >= self.min[i] - tolerance && x <= self.max[i] + tolerance)
    }

    fn check(&self) -> Result<(), (String, String)> {
        let n = self.joint_names.len();
        for (field, v) in [
            ("min_position", &self.min),
            ("max_position", &self.max),
            ("limiting_posture", &self.limiting_posture),
            ("start_posture", &self.start_posture),
        ] {
            if v.len() != n {
                return Err((field.into(), format!("{} values for {n} joints", v.len())));
            }
            // NaN is how a message carries a value an assessment could not measure: a ladder
            // is never built around a joint whose range is unknown.
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err((
                    format!("{field}.{}", self.joint_names[i]),
                    format!("{} is not a measured value: no ladder without it", v[i]),
                ));
            }
        }
        for i in 0..n {
            let name = &self.joint_names[i];
            if self.max[i] <= self.min[i] {
                return Err((
                    format!("joints.{name}"),
                    format!(
                        "range {:.1}..{:.1} deg: min must be below max",
                        self.min[i].to_degrees(),
                        self.max[i].to_degrees()
                    ),
                ));
            }
            for (field, v) in [
                ("limiting_posture", &self.limiting_posture),
                ("start_posture", &self.start_posture),
            ] {
                if v[i] < self.min[i] || v[i] > self.max[i] {
                    return Err((
                        format!("{field}.{name}"),
                        format!(
                            "{:.1} deg is outside the patient's range {:.1}..{:.1} deg",
                            v[i].to_degrees(),
                            self.min[i].to_degrees(),
                            self.max[i].to_degrees()
                        ),
                    ));
                }
            }
        }
        for (field, v) in [
            ("max_hand_speed", self.max_hand_speed),
            ("healthy_hand_speed", self.healthy_hand_speed),
        ] {
            if !v.is_finite() {
                return Err((
                    field.into(),
                    format!("{v} is not a measured value: no ladder without it"),
                ));
            }
            if !(v > 0.0 && v < 5.0) {
                return Err((field.into(), format!("{v} m/s: expected 0 to 5 m/s")));
            }
        }
        if !(self.limb_length > 0.1 && self.limb_length < 1.5) {
            return Err((
                "limb_length".into(),
                format!("{} m: expected 0.1 to 1.5 m", self.limb_length),
            ));
        }
        if self.patient_id.is_empty()
            || !self
                .patient_id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            // It names the persisted state file.
            return Err((
                "patient_id".into(),
                format!("{:?}: use letters, digits, _ and -", self.patient_id),
            ));
        }
        Ok(())
    }
}

fn check_names<'a>(
    field: &str,
    keys: impl Iterator<Item = &'a String>,
    joint_names: &[String],
) -> Result<(), String> {
    let keys: Vec<&String> = keys.collect();
    if let Some(k) = keys.iter().find(|k| !joint_names.contains(k)) {
        return Err(format!(
            "{k:?} is not a joint of the device {joint_names:?}"
        ));
    }
    if let Some(n) = joint_names.iter().find(|n| !keys.contains(n)) {
        return Err(format!("{field} has no entry for {n:?}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn names() -> Vec<String> {
        agree_msgs::JOINT_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    const CASE: &str = include_str!("../../../config/patient_case_study.yaml");

    #[test]
    fn limits_are_the_same_whoever_the_patient_is() {
        let p = Profile::from_yaml(CASE, "case", &names(), 0.65).unwrap();
        let renamed = Profile {
            patient_id: "another".into(),
            ..p.clone()
        };
        assert!(p.same_limits(&renamed) && renamed.same_limits(&p));
        let mut narrower = p.clone();
        narrower.max[3] -= 0.1;
        assert!(!p.same_limits(&narrower));
    }

    #[test]
    fn the_case_study_loads_with_seed_000s_limits() {
        let p = Profile::from_yaml(CASE, "case", &names(), 0.65).unwrap();
        let deg = |v: f64| v.to_degrees().round();
        // Flexion 90 deg, abduction 120 deg (negative raises the arm), elbow 90 deg.
        assert_eq!(deg(-p.min[1]), 90.0);
        assert_eq!(deg(-p.min[0]), 120.0);
        assert_eq!(deg(p.max[3]), 90.0);
        assert_eq!((p.max_hand_speed, p.healthy_hand_speed), (0.45, 0.6));
        let back = Profile::from_msg(&p.to_msg(), &names(), &p.start_posture).unwrap();
        assert_eq!(back, p);
        // Another joint order on the wire is put back in the device's order.
        let mut msg = p.to_msg();
        msg.joint_names.swap(0, 3);
        msg.min_position.swap(0, 3);
        msg.max_position.swap(0, 3);
        msg.limiting_posture.swap(0, 3);
        msg.start_posture.swap(0, 3);
        assert_eq!(Profile::from_msg(&msg, &names(), &[0.0; 4]).unwrap(), p);
        // Without a start posture the receiver's is kept.
        let mut without = p.to_msg();
        without.start_posture.clear();
        let kept = Profile::from_msg(&without, &names(), &p.limiting_posture).unwrap();
        assert_eq!(kept.start_posture, p.limiting_posture);
        msg.joint_names.pop();
        assert!(Profile::from_msg(&msg, &names(), &p.start_posture).is_err());
    }

    #[test]
    fn bad_profiles_name_the_field() {
        let bad = CASE.replace("max_hand_speed: 0.45", "max_hand_speed: -1");
        let e = Profile::from_yaml(&bad, "f.yaml", &names(), 0.65).unwrap_err();
        assert!(e.to_string().contains("f.yaml: max_hand_speed"), "{e}");
        let bad = CASE.replace("elbow_flexion:      {", "elbow: {");
        let e = Profile::from_yaml(&bad, "f.yaml", &names(), 0.65).unwrap_err();
        assert!(e.to_string().contains("\"elbow\""), "{e}");
        let mut msg = Profile::from_yaml(CASE, "c", &names(), 0.65)
            .unwrap()
            .to_msg();
        msg.limiting_posture[3] = 3.0;
        let e = Profile::from_msg(&msg, &names(), &[0.0; 4]).unwrap_err();
        assert!(
            e.to_string().contains("limiting_posture.elbow_flexion"),
            "{e}"
        );
    }

    /// Every way a profile can be unplannable is refused by its field before anything trains.
    #[test]
    fn unplannable_profiles_are_refused_naming_the_field() {
        let p = Profile::from_yaml(CASE, "c", &names(), 0.65).unwrap();
        let refused = |edit: &dyn Fn(&mut PatientProfile), field: &str| {
            let mut msg = p.to_msg();
            edit(&mut msg);
            let e = Profile::from_msg(&msg, &names(), &p.start_posture).unwrap_err();
            assert!(e.to_string().contains(field), "{field}: {e}");
        };
        // Zero-width and inverted ranges.
        refused(
            &|m| m.max_position[3] = m.min_position[3],
            "joints.elbow_flexion",
        );
        // Inverted: flexion's min past its max (30 deg).
        refused(&|m| m.min_position[1] = 0.6, "joints.shoulder_flexion");
        // V_m not a positive finite number.
        for v in [0.0, -0.3, f64::NAN, f64::INFINITY] {
            refused(&|m| m.max_hand_speed = v, "max_hand_speed");
        }
        // Postures outside the range.
        refused(
            &|m| m.start_posture[3] = -0.2,
            "start_posture.elbow_flexion",
        );
        refused(
            &|m| m.limiting_posture[0] = 0.5,
            "limiting_posture.shoulder_abduction",
        );
        // The same from a file.
        let bad = CASE.replace(
            "{min_deg: 0.0,    max_deg: 90.0}",
            "{min_deg: 90.0, max_deg: 0.0}",
        );
        let e = Profile::from_yaml(&bad, "f.yaml", &names(), 0.65).unwrap_err();
        assert!(
            e.to_string().starts_with("f.yaml: joints.elbow_flexion"),
            "{e}"
        );
        let bad = CASE.replace("max_hand_speed: 0.45", "max_hand_speed: .inf");
        let e = Profile::from_yaml(&bad, "f.yaml", &names(), 0.65).unwrap_err();
        assert!(e.to_string().starts_with("f.yaml: max_hand_speed"), "{e}");
    }

    #[test]
    fn a_joint_without_a_range_is_refused_by_name() {
        // In a file: the joint left out of `joints`.
        let without = CASE
            .lines()
            .filter(|l| !l.trim_start().starts_with("shoulder_rotation:  {"))
            .collect::<Vec<_>>()
            .join("\n");
        let e = Profile::from_yaml(&without, "f.yaml", &names(), 0.65).unwrap_err();
        assert!(
            e.to_string()
                .contains("joints has no entry for \"shoulder_rotation\""),
            "{e}"
        );
        // An assessment without a fast movement: V_m is NaN in the file.
        let nan = CASE.replace("max_hand_speed: 0.45", "max_hand_speed: .nan");
        let e = Profile::from_yaml(&nan, "f.yaml", &names(), 0.65).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.yaml: max_hand_speed: NaN is not a measured value: no ladder without it"
        );
        // In a message: NaN where nothing was measured.
        let mut msg = Profile::from_yaml(CASE, "c", &names(), 0.65)
            .unwrap()
            .to_msg();
        msg.max_position[2] = f64::NAN;
        let e = Profile::from_msg(&msg, &names(), &[0.0; 4]).unwrap_err();
        assert!(
            e.to_string().contains("max_position.shoulder_rotation")
                && e.to_string().contains("no ladder without it"),
            "{e}"
        );
    }

    #[test]
    fn the_range_is_cut_to_the_device() {
        let p = Profile::from_yaml(CASE, "case", &names(), 0.65).unwrap();
        let device = crate::testing::model().limits;
        let (cut, notes) = p.within_device(&device).unwrap();
        // Abduction 120 deg and rotation 79 deg are beyond AGREE's software limits.
        assert!(notes
            .iter()
            .any(|n| n.starts_with("shoulder_abduction: patient min")));
        assert!(notes
            .iter()
            .any(|n| n.starts_with("shoulder_rotation: patient max")));
        for i in 0..4 {
            assert!(cut.min[i] >= device.min[i] && cut.max[i] <= device.max[i]);
            assert!(cut.min[i] >= p.min[i] && cut.max[i] <= p.max[i]);
        }
        let mut narrow = p.clone();
        narrow.start_posture[1] = 0.15; // flexion +8.6 deg: past the device's +7 deg
        assert!(narrow.within_device(&device).is_err());
    }

    #[test]
    fn azimuth_uses_the_limit_on_the_joints_side() {
        let p = Profile::from_yaml(CASE, "case", &names(), 0.65).unwrap();
        // 80 % of the 90 deg flexion limit (negative side) earns the full reward.
        let mut q = vec![0.0; 4];
        q[1] = -(0.8 * 90f64).to_radians();
        assert!((p.azimuth_rewards(&q)[1] - 1.0).abs() < 1e-9);
        q[1] = -(95f64).to_radians();
        assert!(p.azimuth_rewards(&q)[1] < 0.0);
        // The elbow cannot hyperextend: any negative angle is past its limit.
        q[3] = -0.1;
        assert!(p.azimuth_rewards(&q)[3] < 0.0);
    }
}
