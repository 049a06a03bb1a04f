//! Model parameters (`config/agree_model.yaml`, groups `model` and `human`) and the model they build.

use crate::drive::Drive;
use crate::dynamics::{Dynamics, Inertial};
use crate::kinematics::{Chain, DhRow};
use crate::DOF;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The documented defaults, for nodes to embed.
pub const DEFAULTS_YAML: &str = include_str!("../../../config/agree_model.yaml");
pub const DEFAULTS_FILE: &str = "config/agree_model.yaml";
/// The file and its text, as a node lists its defaults (`NodeInfo::defaults`).
pub const DEFAULTS: (&str, &str) = (DEFAULTS_FILE, DEFAULTS_YAML);

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhParams {
    pub alpha_deg: Vec<f64>,
    pub a: Vec<f64>,
    pub d: Vec<f64>,
    pub offset_deg: Vec<f64>,
    pub sign: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkParams {
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: [f64; 3],
}

/// What the device lets anyone command, per joint (`model.limits`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitParams {
    pub min_deg: Vec<f64>,
    pub max_deg: Vec<f64>,
    pub max_velocity: Vec<f64>,
    pub max_acceleration: Vec<f64>,
    pub trajectory_share: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelParams {
    pub joint_names: Vec<String>,
    pub gravity: f64,
    pub dh: DhParams,
    pub links: BTreeMap<String, LinkParams>,
    pub armature: Vec<f64>,
    pub viscous_friction: Vec<f64>,
    pub limits: LimitParams,
    pub drive: Drive,
}

/// The device's joint limits in SI units (rad, rad/s, rad/s^2).
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub max_velocity: Vec<f64>,
    pub max_acceleration: Vec<f64>,
    /// Share of `max_velocity` and `max_acceleration` a planned or played trajectory may use.
    pub trajectory_share: f64,
}

impl JointLimits {
    /// rad/s per joint a trajectory may reach.
    pub fn trajectory_velocity(&self) -> Vec<f64> {
        self.max_velocity
            .iter()
            .map(|v| v * self.trajectory_share)
            .collect()
    }

    /// rad/s^2 per joint a trajectory may reach.
    pub fn trajectory_acceleration(&self) -> Vec<f64> {
        self.max_acceleration
            .iter()
            .map(|a| a * self.trajectory_share)
            .collect()
    }
}

/// One body segment from Winter's tables, as fractions.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub length: f64,
    pub mass: f64,
    pub com: f64,
    pub rg: f64,
    pub axial_rg: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanParams {
    pub height_m: f64,
    pub mass_kg: f64,
    pub hand_offset_m: f64,
    pub upper_arm: Segment,
    pub forearm_hand: Segment,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error("model parameter `{name}`: {message}")]
    Invalid { name: String, message: String },
}

pub(crate) fn invalid(name: &str, message: impl Into<String>) -> ModelError {
    ModelError::Invalid {
        name: name.to_string(),
        message: message.into(),
    }
}

/// The `model` and `human` groups of a parameter file (`/**: ros__parameters:`).
#[derive(Deserialize)]
struct DefaultsFile {
    #[serde(rename = "/**")]
    all: DefaultsNode,
}
#[derive(Deserialize)]
struct DefaultsNode {
    #[serde(rename = "ros__parameters")]
    params: DefaultsGroups,
}
#[derive(Deserialize)]
struct DefaultsGroups {
    model: ModelParams,
    human: HumanParams,
}

impl ArmModel {
    /// The model of the embedded `config/agree_model.yaml` (tests and tools; nodes read their
    /// merged parameters instead, so a user's file applies).
    pub fn from_defaults() -> ArmModel {
        let f: DefaultsFile =
            serde_yaml_ng::from_str(DEFAULTS_YAML).expect("the embedded model file parses");
        ArmModel::new(&f.all.params.model, &f.all.params.human)
            .expect("the embedded model is valid")
    }
}

/// The robot with the patient's arm in it.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    pub joint_names: Vec<String>,
    /// The device's software limits: no planner or player may command beyond them.
    pub limits: JointLimits,
    pub dynamics: Dynamics<DOF>,
    /// Shoulder to elbow, m.
    pub upper_arm_length: f64,
    /// Elbow to the hand point, m.
    pub forearm_length: f64,
    /// The device's joint controller: the damping it renders stably depends on it.
    pub drive: Drive,
    /// Viscous friction per joint, N m s/rad.
    pub viscous_friction: [f64; DOF],
}

impl ArmModel {
    pub fn new(model: &ModelParams, human: &HumanParams) -> Result<ArmModel, ModelError> {
        let n = model.joint_names.len();
        if n != DOF {
            return Err(invalid(
                "model.joint_names",
                format!("AGREE has {DOF} joints, got {n}"),
            ));
        }
        for (name, v) in [
            ("model.dh.alpha_deg", &model.dh.alpha_deg),
            ("model.dh.a", &model.dh.a),
            ("model.dh.d", &model.dh.d),
            ("model.dh.offset_deg", &model.dh.offset_deg),
            ("model.dh.sign", &model.dh.sign),
            ("model.armature", &model.armature),
            ("model.viscous_friction", &model.viscous_friction),
        ] {
            if v.len() != n {
                return Err(invalid(
                    name,
                    format!("has {} values for {n} joints", v.len()),
                ));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(name, "values must be finite"));
            }
        }
        let l = &model.limits;
        for (name, v) in [
            ("model.limits.min_deg", &l.min_deg),
            ("model.limits.max_deg", &l.max_deg),
            ("model.limits.max_velocity", &l.max_velocity),
            ("model.limits.max_acceleration", &l.max_acceleration),
        ] {
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(invalid(name, format!("needs {n} finite values")));
            }
        }
        for i in 0..n {
            if l.min_deg[i] >= l.max_deg[i] {
                return Err(invalid(
                    "model.limits.min_deg",
                    format!("joint {i}: min must be below max"),
                ));
            }
        }
        // The ranges of the scalars are declared in config/agree_model.yaml and checked by each
        // node's start-up; what is left relates values or is not a range.
        let dr = &model.drive;
        if !(dr.velocity_cutoff_hz > 0.0 && dr.velocity_cutoff_hz < 0.25 * dr.control_rate_hz) {
            return Err(invalid(
                "model.drive.velocity_cutoff_hz",
                format!(
                    "{} must be below a quarter of control_rate_hz",
                    dr.velocity_cutoff_hz
                ),
            ));
        }
        if model.dh.sign.iter().any(|s| s.abs() != 1.0) {
            return Err(invalid("model.dh.sign", "each sign is 1.0 or -1.0"));
        }
        let lu = human.upper_arm.length * human.height_m;
        let lf_seg = human.forearm_hand.length * human.height_m;
        let lf = lf_seg + human.hand_offset_m;
        let mut rows = Vec::with_capacity(n);
        for i in 0..n {
            rows.push(DhRow {
                alpha: model.dh.alpha_deg[i].to_radians(),
                a: model.dh.a[i],
                d: model.dh.d[i] + if i == 2 { lu } else { 0.0 },
                offset: model.dh.offset_deg[i].to_radians(),
                sign: model.dh.sign[i],
            });
        }
        let mut links = Vec::with_capacity(n);
        for name in &model.joint_names {
            let l = model
                .links
                .get(name)
                .ok_or_else(|| invalid(&format!("model.links.{name}"), "missing"))?;
            let valid = |x: f64| x.is_finite() && x >= 0.0;
            if !valid(l.mass) || !l.inertia.iter().all(|x| valid(*x)) {
                return Err(invalid(
                    &format!("model.links.{name}"),
                    "mass and inertia must be >= 0",
                ));
            }
            links.push(Inertial {
                mass: l.mass,
                com: Vector3::from(l.com),
                inertia: Matrix3::from_diagonal(&Vector3::from(l.inertia)),
            });
        }
        for k in model.links.keys() {
            if !model.joint_names.contains(k) {
                return Err(invalid(
                    &format!("model.links.{k}"),
                    "not a joint of the model",
                ));
            }
        }
        // Upper arm rides on link 3 (frame at the elbow, z toward the hand): COM above the elbow.
        let ua = &human.upper_arm;
        let m_ua = ua.mass * human.mass_kg;
        let upper_arm = Inertial {
            mass: m_ua,
            com: Vector3::new(0.0, 0.0, -(1.0 - ua.com) * lu),
            inertia: segment_inertia(m_ua, lu, ua, 2),
        };
        links[2] = links[2].combine(&upper_arm);
        // Forearm and hand ride on link 4 (x along the forearm).
        let fa = &human.forearm_hand;
        let m_fa = fa.mass * human.mass_kg;
        let forearm = Inertial {
            mass: m_fa,
            com: Vector3::new(fa.com * lf_seg, 0.0, 0.0),
            inertia: segment_inertia(m_fa, lf_seg, fa, 0),
        };
        links[3] = links[3].combine(&forearm);
        Ok(ArmModel {
            joint_names: model.joint_names.clone(),
            limits: JointLimits {
                min: l.min_deg.iter().map(|d| d.to_radians()).collect(),
                max: l.max_deg.iter().map(|d| d.to_radians()).collect(),
                max_velocity: l.max_velocity.clone(),
                max_acceleration: l.max_acceleration.clone(),
                trajectory_share: l.trajectory_share,
            },
            dynamics: Dynamics::new(
                Chain {
                    rows,
                    tool: Vector3::new(lf, 0.0, 0.0),
                },
                links
                    .try_into()
                    .map_err(|_| invalid("model.links", format!("needs {DOF} links")))?,
                std::array::from_fn(|i| model.armature[i]),
                Vector3::new(0.0, 0.0, -model.gravity),
            )?,
            upper_arm_length: lu,
            forearm_length: lf,
            drive: *dr,
            viscous_friction: std::array::from_fn(|i| model.viscous_friction[i]),
        })
    }

    /// Shoulder to hand with the arm straight, m (seed 000's limb length l).
    pub fn limb_length(&self) -> f64 {
        self.upper_arm_length + self.forearm_length
    }

    pub fn hand_position(&self, q: &[f64]) -> Vector3<f64> {
        self.dynamics.chain().hand_position(q)
    }

    /// Hand position Jacobian, 3 x 4, m/rad.
    pub fn hand_jacobian(&self, q: &[f64]) -> nalgebra::DMatrix<f64> {
        self.dynamics.chain().hand_jacobian(q)
    }

    pub fn hand_speed(&self, q: &[f64], qd: &[f64]) -> f64 {
        match (<&[f64; DOF]>::try_from(q), <&[f64; DOF]>::try_from(qd)) {
            (Ok(q), Ok(qd)) => self.dynamics.hand_velocity(q, qd).norm(),
            _ => self.dynamics.chain().hand_velocity(q, qd).norm(),
        }
    }
}

/// Inertia about the segment's COM: transverse radius of gyration `rg`, axial `axial_rg`, the long
/// axis being link-frame axis `axis`. Winter's rg is about the COM as a fraction of length.
fn segment_inertia(m: f64, length: f64, s: &Segment, axis: usize) -> Matrix3<f64> {
    let transverse = m * (s.rg * length).powi(2);
    let axial = m * (s.axial_rg * length).powi(2);
    let mut d = Vector3::repeat(transverse);
    d[axis] = axial;
    Matrix3::from_diagonal(&d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_model() -> ArmModel {
        ArmModel::from_defaults()
    }

    fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn winter_example_lengths_and_masses() {
        let m = default_model();
        assert!((m.upper_arm_length - 0.3255).abs() < 1e-9);
        assert!((m.forearm_length - (0.2555 + 0.07)).abs() < 1e-9);
        let links = m.dynamics.links();
        assert!((links[2].mass - (0.9 + 2.1)).abs() < 1e-9);
        assert!((links[3].mass - (0.6 + 1.65)).abs() < 1e-9);
    }

    #[test]
    fn joint_directions_follow_the_hugmp_signs() {
        let m = default_model();
        let (lu, lf) = (m.upper_arm_length, m.forearm_length);
        let l = lu + lf;
        let d90 = std::f64::consts::FRAC_PI_2;
        // Hanging straight down.
        assert!(close(
            m.hand_position(&[0.0; 4]),
            Vector3::new(0.0, 0.0, -l)
        ));
        // Negative abduction: sideways, to the right of a right-arm patient (-x).
        assert!(close(
            m.hand_position(&[-d90, 0.0, 0.0, 0.0]),
            Vector3::new(-l, 0.0, 0.0)
        ));
        // Negative flexion: forward (anterior = -y).
        assert!(close(
            m.hand_position(&[0.0, -d90, 0.0, 0.0]),
            Vector3::new(0.0, -l, 0.0)
        ));
        // Elbow flexion: forearm forward.
        assert!(close(
            m.hand_position(&[0.0, 0.0, 0.0, d90]),
            Vector3::new(0.0, -lf, -lu)
        ));
        // With the elbow at 90 deg, negative rotation (internal) swings the hand medially (+x).
        assert!(close(
            m.hand_position(&[0.0, 0.0, -d90, d90]),
            Vector3::new(lf, 0.0, -lu)
        ));
    }

    #[test]
    fn hand_speed_matches_finite_difference_with_negative_signs() {
        let m = default_model();
        let q = [-0.4, -0.7, -0.2, 1.1];
        let qd = [0.3, -0.5, 0.8, -1.2];
        let h = 1e-7;
        let q2: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + b * h).collect();
        let fd = (m.hand_position(&q2) - m.hand_position(&q)) / h;
        assert!((fd - m.dynamics.chain().hand_velocity(&q, &qd)).norm() < 1e-5);
        assert!((fd.norm() - m.hand_speed(&q, &qd)).abs() < 1e-5);
    }

    #[test]
    fn bad_parameters_are_named() {
        let root: DefaultsFile = serde_yaml_ng::from_str(DEFAULTS_YAML).unwrap();
        let g = root.all.params;
        let mut model = g.model.clone();
        model.dh.sign[1] = 0.5;
        let e = ArmModel::new(&model, &g.human).unwrap_err().to_string();
        assert!(e.contains("model.dh.sign"), "{e}");
        let mut model = g.model.clone();
        model.links.remove("elbow_flexion");
        assert!(ArmModel::new(&model, &g.human)
            .unwrap_err()
            .to_string()
            .contains("elbow_flexion"));
        // What is left here relates values (the ranges are the config file's, checked by
        // every node's start-up).
        let mut model = g.model.clone();
        model.limits.min_deg[3] = model.limits.max_deg[3];
        let e = ArmModel::new(&model, &g.human).unwrap_err().to_string();
        assert!(
            e.contains("model.limits.min_deg") && e.contains("joint 3"),
            "{e}"
        );
        let mut model = g.model.clone();
        model.drive.velocity_cutoff_hz = model.drive.control_rate_hz / 4.0;
        let e = ArmModel::new(&model, &g.human).unwrap_err().to_string();
        assert!(e.contains("a quarter of control_rate_hz"), "{e}");
    }
}
