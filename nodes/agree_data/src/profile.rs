//! The profile YAML layout (`config/patient_case_study.yaml`), and a profile measured by an active
//! assessment ([`measured`]): each value with how it was derived, and what could not be measured.
//! What was not measured is left out (a joint's range) or NaN (the hand speed), never filled in:
//! the scheduler refuses a ladder without it.

use crate::assess::{Assessment, End};
use agree_msgs::agree_msgs::msg::PatientProfile;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One joint's range in the YAML file, degrees, signs as in `config/agree_model.yaml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeDeg {
    pub min_deg: f64,
    pub max_deg: f64,
}

/// The YAML layout of a patient profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileFile {
    pub patient_id: String,
    pub joints: BTreeMap<String, RangeDeg>,
    pub limiting_posture_deg: BTreeMap<String, f64>,
    pub start_posture_deg: BTreeMap<String, f64>,
    /// V_m, m/s; NaN (`.nan`) where it was not measured.
    pub max_hand_speed: f64,
    /// The same movement's mean hand speed while moving, m/s: measured, for the record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_hand_speed: Option<f64>,
    pub healthy_hand_speed: f64,
    /// Shoulder to hand, m; absent = the arm model's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limb_length: Option<f64>,
    /// How each value was derived, by its field (`joints.elbow_flexion.max_deg`, ...).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub derivation: BTreeMap<String, String>,
    /// What the assessment could not measure, or measured from too few repetitions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assessment_gaps: Vec<String>,
}

impl ProfileFile {
    pub fn from_yaml(text: &str) -> Result<ProfileFile, String> {
        serde_yaml_ng::from_str(text).map_err(|e| e.to_string())
    }

    pub fn to_yaml(&self) -> String {
        serde_yaml_ng::to_string(self).expect("a profile serializes")
    }

    /// The message in `joint_names`' order, radians; NaN for what was not measured.
    /// `limb_length` is used when the file gives none.
    pub fn to_msg(&self, joint_names: &[String], limb_length: f64) -> PatientProfile {
        let per_joint = |f: &dyn Fn(&str) -> Option<f64>| -> Vec<f64> {
            joint_names
                .iter()
                .map(|n| f(n).map_or(f64::NAN, f64::to_radians))
                .collect()
        };
        PatientProfile {
            patient_id: self.patient_id.clone(),
            joint_names: joint_names.to_vec(),
            min_position: per_joint(&|n| self.joints.get(n).map(|r| r.min_deg)),
            max_position: per_joint(&|n| self.joints.get(n).map(|r| r.max_deg)),
            limiting_posture: per_joint(&|n| self.limiting_posture_deg.get(n).copied()),
            start_posture: per_joint(&|n| self.start_posture_deg.get(n).copied()),
            max_hand_speed: self.max_hand_speed,
            healthy_hand_speed: self.healthy_hand_speed,
            limb_length: self.limb_length.unwrap_or(limb_length),
            ..Default::default()
        }
    }
}

/// What a measured profile takes from outside the assessment.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileRules {
    /// Per joint, where the limiting posture (seed 000 Eq. 1-2, the lattice's centre) lies as a
    /// share of the measured edge: +s is s x the max edge, -s is s x the min edge, 0 the neutral
    /// posture; kept inside the measured range. 0.8 is where seed 000's Eq. 5 rewards fully.
    pub limiting_share: BTreeMap<String, f64>,
    /// V_a, m/s: a healthy person's average hand speed, which an assessment does not measure.
    pub healthy_hand_speed: f64,
}

/// The profile of `a` for `patient_id`: its measured range, V_m, the limiting posture by
/// `rules`, and `rest` (rad, every joint: where the patient rested at the prompts) as the start
/// posture, both kept inside the range.
pub fn measured(
    patient_id: &str,
    a: &Assessment,
    joint_names: &[String],
    rest: &[f64],
    rules: &ProfileRules,
) -> ProfileFile {
    let mut derivation = BTreeMap::new();
    let mut gaps = a.gaps.clone();
    let mut joints = BTreeMap::new();
    let mut limiting = BTreeMap::new();
    let mut start = BTreeMap::new();
    for (j, name) in joint_names.iter().enumerate() {
        let rest_deg = deg(rest.get(j).copied().unwrap_or(f64::NAN));
        let range = match (a.edge(j, End::Min), a.edge(j, End::Max)) {
            (Some(lo), Some(hi)) if lo.value < hi.value => {
                derivation.insert(format!("joints.{name}.min_deg"), lo.derivation.clone());
                derivation.insert(format!("joints.{name}.max_deg"), hi.derivation.clone());
                let r = RangeDeg {
                    min_deg: deg(lo.value),
                    max_deg: deg(hi.value),
                };
                joints.insert(name.clone(), r.clone());
                Some(r)
            }
            (Some(lo), Some(hi)) => {
                gaps.push(format!(
                    "{name}: measured min {:.1} deg is not below max {:.1} deg: no range",
                    lo.value.to_degrees(),
                    hi.value.to_degrees()
                ));
                None
            }
            (lo, hi) => {
                let one = lo.map(|e| ("min", e)).or(hi.map(|e| ("max", e)));
                let why = match one {
                    Some((end, e)) => format!(
                        "no range: only its {end} was measured ({:.1} deg)",
                        e.value.to_degrees()
                    ),
                    None => "no range: neither end was measured".to_string(),
                };
                derivation.insert(format!("joints.{name}"), why);
                None
            }
        };
        let Some(r) = range else {
            // Without a range the joint is left out of `joints`: nothing is built on it.
            limiting.insert(name.clone(), rest_deg);
            start.insert(name.clone(), rest_deg);
            let why = format!("the rest posture: {name} has no measured range");
            derivation.insert(format!("limiting_posture_deg.{name}"), why.clone());
            derivation.insert(format!("start_posture_deg.{name}"), why);
            continue;
        };
        let inside = |v: f64| v.clamp(r.min_deg, r.max_deg);
        let share = rules.limiting_share.get(name).copied().unwrap_or(0.0);
        let (edge, end) = if share >= 0.0 {
            (r.max_deg, "max")
        } else {
            (r.min_deg, "min")
        };
        let aim = round(share.abs() * edge, 1e2);
        limiting.insert(name.clone(), inside(aim));
        derivation.insert(
            format!("limiting_posture_deg.{name}"),
            if share == 0.0 {
                "the neutral posture (limiting_share 0)".to_string()
            } else {
                format!(
                    "{:.2} x the measured {end} {edge:.1} deg (limiting_share {share})",
                    share.abs()
                )
            } + &clamped_note(aim, inside(aim)),
        );
        start.insert(name.clone(), inside(rest_deg));
        derivation.insert(
            format!("start_posture_deg.{name}"),
            "the rest posture: median of the trials' first samples (at each prompt)".to_string()
                + &clamped_note(rest_deg, inside(rest_deg)),
        );
    }
    let (max_hand_speed, mean_hand_speed) = match &a.speed {
        Some(s) => {
            derivation.insert("max_hand_speed".into(), s.derivation.clone());
            derivation.insert(
                "mean_hand_speed".into(),
                "that movement's mean hand speed while moving (above a tenth of its peak), over \
                 its fast repetitions"
                    .into(),
            );
            (round(s.peak, 1e3), Some(round(s.mean, 1e3)))
        }
        None => (f64::NAN, None),
    };
    derivation.insert(
        "healthy_hand_speed".into(),
        "not measured: a healthy person's average (seed 000), from the assessment's rules".into(),
    );
    derivation.insert(
        "limb_length".into(),
        "not measured: the arm model's shoulder to hand".into(),
    );
    ProfileFile {
        patient_id: patient_id.to_string(),
        joints,
        limiting_posture_deg: limiting,
        start_posture_deg: start,
        max_hand_speed,
        mean_hand_speed,
        healthy_hand_speed: rules.healthy_hand_speed,
        limb_length: None,
        derivation,
        assessment_gaps: gaps,
    }
}

/// Degrees to 0.01: finer than any encoder (AGREE's count is 0.18 deg), and readable.
fn deg(rad: f64) -> f64 {
    round(rad.to_degrees(), 1e2)
}

fn round(v: f64, per_unit: f64) -> f64 {
    (v * per_unit).round() / per_unit
}

fn clamped_note(wanted: f64, kept: f64) -> String {
    if (wanted - kept).abs() > 1e-9 {
        format!(", {wanted:.1} deg kept inside the range at {kept:.1} deg")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assess::{Edge, Speed};

    fn edge(deg: f64) -> Edge {
        Edge {
            value: deg.to_radians(),
            repetitions: 3,
            spread: 0.01,
            posture: Vec::new(),
            derivation: format!("median at {deg}"),
        }
    }

    fn names() -> Vec<String> {
        ["shoulder_flexion", "shoulder_rotation", "elbow_flexion"]
            .map(String::from)
            .to_vec()
    }

    fn rules() -> ProfileRules {
        ProfileRules {
            limiting_share: [("shoulder_flexion", -0.8), ("elbow_flexion", 0.8)]
                .map(|(n, s)| (n.to_string(), s))
                .into(),
            healthy_hand_speed: 0.6,
        }
    }

    #[test]
    fn a_measured_profile_leaves_out_what_was_not_measured() {
        let a = Assessment {
            edges: vec![
                [Some(edge(-85.0)), Some(edge(2.0))],
                [Some(edge(-50.0)), None],
                [Some(edge(10.0)), Some(edge(120.0))],
            ],
            speed: Some(Speed {
                peak: 0.7882,
                mean: 0.4712,
                repetitions: 3,
                derivation: "fastest".into(),
            }),
            gaps: vec!["shoulder_rotation max: not measured (no repetition)".into()],
        };
        let rest = [-8f64, -13.0, 35.0].map(f64::to_radians);
        let f = measured("p1", &a, &names(), &rest, &rules());
        assert_eq!(f.joints.len(), 2);
        assert!(!f.joints.contains_key("shoulder_rotation"));
        assert_eq!(f.joints["shoulder_flexion"].min_deg, -85.0);
        assert_eq!(f.limiting_posture_deg["shoulder_flexion"], -68.0);
        assert_eq!(f.limiting_posture_deg["elbow_flexion"], 96.0);
        // The rotation is left at rest, and says why.
        assert_eq!(f.start_posture_deg["shoulder_rotation"], -13.0);
        assert!(
            f.derivation["limiting_posture_deg.shoulder_rotation"].contains("no measured range")
        );
        // The start posture is kept inside the range: the elbow rested below its measured min.
        assert_eq!(f.start_posture_deg["elbow_flexion"], 35.0);
        assert_eq!((f.max_hand_speed, f.mean_hand_speed), (0.788, Some(0.471)));
        assert_eq!(f.assessment_gaps, a.gaps);
        // On the wire: NaN where nothing was measured.
        let m = f.to_msg(&names(), 0.65);
        assert!(m.max_position[1].is_nan() && m.min_position[1].is_nan());
        assert_eq!(
            f.derivation["joints.shoulder_rotation"],
            "no range: only its min was measured (-50.0 deg)"
        );
        assert_eq!(m.limb_length, 0.65);
        // Through YAML and back, the same values.
        let back: ProfileFile = serde_yaml_ng::from_str(&f.to_yaml()).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn postures_are_kept_inside_the_measured_range_and_no_speed_is_nan() {
        let a = Assessment {
            edges: vec![
                [Some(edge(-85.0)), Some(edge(2.0))],
                [Some(edge(-50.0)), Some(edge(20.0))],
                [Some(edge(10.0)), Some(edge(120.0))],
            ],
            speed: None,
            gaps: vec!["hand speed: not measured".into()],
        };
        let rest = [-8f64, -13.0, 5.0].map(f64::to_radians);
        let f = measured("p1", &a, &names(), &rest, &rules());
        assert_eq!(f.start_posture_deg["elbow_flexion"], 10.0);
        assert!(f.derivation["start_posture_deg.elbow_flexion"]
            .ends_with("5.0 deg kept inside the range at 10.0 deg"));
        assert!(f.max_hand_speed.is_nan() && f.mean_hand_speed.is_none());
        assert!(f.to_yaml().contains("max_hand_speed: .nan"));
        // A range measured inside out is no range.
        let mut inverted = a.clone();
        inverted.edges[1] = [Some(edge(10.0)), Some(edge(-10.0))];
        let f = measured("p1", &inverted, &names(), &rest, &rules());
        assert!(!f.joints.contains_key("shoulder_rotation"));
        assert!(f
            .assessment_gaps
            .iter()
            .any(|g| g.starts_with("shoulder_rotation: measured min")));
    }
}
