//! Nothing leaves the player that was not checked: a trajectory is rejected, naming its first
//! offending point, when its joints do not match the device, its times do not increase, it has a
//! NaN, or the spline that would be played leaves the patient's range or exceeds a joint's speed
//! or acceleration or the hand speed V_m. A trajectory that is only too fast can be retimed
//! (slowed uniformly) instead.

use crate::limits::SafetyLimits;
use crate::trajectory::Trajectory;
use agree_model::spline::{check, Spline, Violation};
use agree_model::ArmModel;
use std::fmt;

pub use agree_model::spline::CHECK_RATE_HZ;

/// Why a trajectory cannot be played, at its first offending point.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// Index of the first offending point of the input (the segment's start for a violation
    /// between points).
    pub point: usize,
    pub t: f64,
    /// Which part of what would be played breaks the check.
    pub part: Part,
    pub problem: Problem,
}

/// The parts of an execution: the trajectory given, and what the player adds around it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Trajectory,
    /// The transition from where the arm is to the trajectory's first point.
    SoftStart,
    /// The gradual stop after a trajectory that ends in motion.
    Stop,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    NoPoints,
    /// The joints are not the device's (names in the order given, and the device's).
    Joints {
        given: Vec<String>,
        device: Vec<String>,
    },
    TimeNotIncreasing,
    /// Closer to the previous point than the checks' grid.
    TooDense,
    NotFinite,
    /// The spline breaks a limit of the patient or the device.
    Limit {
        violation: Violation,
        joint_names: Vec<String>,
        /// How far past its range the trajectory goes at its farthest, rad, when it leaves the
        /// range anywhere: the first violation is where it crosses, barely past the bound.
        farthest_past_range: Option<f64>,
    },
    /// Not even a tenth of the mode's damping is stable at this posture on the device's drive
    /// (`agree_model::drive`): the arm would oscillate.
    Unrenderable {
        q: Vec<f64>,
        joint_names: Vec<String>,
        velocity_cutoff_hz: f64,
    },
    /// The arm is outside the patient's range before anything moves.
    StartOutsideRange {
        joint: String,
        q: f64,
        min: f64,
        max: f64,
    },
}

impl Rejection {
    /// Only too fast: slowing the trajectory down uniformly would fix it.
    pub fn retimable(&self) -> bool {
        matches!(&self.problem, Problem::Limit { violation, .. } if violation.retimable())
    }

    /// The same problem, found in another part of the execution.
    pub fn in_part(self, part: Part) -> Rejection {
        Rejection { part, ..self }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::NoPoints => write!(f, "the trajectory has no points"),
            Problem::Joints { given, device } => {
                write!(f, "joints {given:?} do not match the device's {device:?}")
            }
            Problem::TimeNotIncreasing => {
                write!(f, "time does not increase from the previous point")
            }
            Problem::TooDense => write!(
                f,
                "less than {:.0} ms after the previous point",
                1e3 / CHECK_RATE_HZ
            ),
            Problem::NotFinite => write!(f, "a position or velocity is NaN or infinite"),
            Problem::Limit {
                violation,
                joint_names,
                farthest_past_range,
            } => {
                write!(f, "{}", violation.describe(joint_names))?;
                match farthest_past_range {
                    Some(past) => write!(
                        f,
                        "; at its farthest {:.2} deg past the range",
                        past.to_degrees()
                    ),
                    None => Ok(()),
                }
            }
            Problem::Unrenderable {
                q,
                joint_names,
                velocity_cutoff_hz,
            } => {
                let posture: Vec<String> = joint_names
                    .iter()
                    .zip(q)
                    .map(|(n, q)| format!("{n} {:.1}", q.to_degrees()))
                    .collect();
                write!(
                    f,
                    "at {} deg the device cannot damp the arm stably with this mode's gains, \
                     not even with a tenth of its damping: the arm's inertia is too small there \
                     for the drive's {velocity_cutoff_hz:.0} Hz velocity estimate",
                    posture.join(", ")
                )
            }
            Problem::StartOutsideRange { joint, q, min, max } => write!(
                f,
                "the arm is at {:.1} deg on {joint}, outside {:.1}..{:.1} deg: bring it into the \
                 range first",
                q.to_degrees(),
                min.to_degrees(),
                max.to_degrees()
            ),
        }
    }
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let part = match self.part {
            Part::Trajectory => "",
            Part::SoftStart => "soft start: ",
            Part::Stop => "the trajectory ends in motion and cannot stop: ",
        };
        write!(
            f,
            "point {} (t = {:.3} s): {part}{}",
            self.point, self.t, self.problem
        )
    }
}

impl std::error::Error for Rejection {}

/// A trajectory fit to play: in the device's joint order, with the spline that will be played.
#[derive(Debug, Clone)]
pub struct Validated {
    pub trajectory: Trajectory,
    pub spline: Spline,
    /// 1 when played as given; > 1 when slowed down by this factor.
    pub slowed_by: f64,
}

fn reject(point: usize, t: f64, problem: Problem) -> Rejection {
    Rejection {
        point,
        t,
        part: Part::Trajectory,
        problem,
    }
}

/// The input's structure: joint names (reordered to the device's), times, finite values.
pub fn conform(tr: &Trajectory, limits: &SafetyLimits) -> Result<Trajectory, Rejection> {
    let names = &limits.joint_names;
    if tr.is_empty() {
        return Err(reject(0, 0.0, Problem::NoPoints));
    }
    let same_set =
        tr.joint_names.len() == names.len() && names.iter().all(|n| tr.joint_names.contains(n));
    if !same_set {
        return Err(reject(
            0,
            tr.t[0],
            Problem::Joints {
                given: tr.joint_names.clone(),
                device: names.clone(),
            },
        ));
    }
    let order: Vec<usize> = names
        .iter()
        .map(|n| {
            tr.joint_names
                .iter()
                .position(|x| x == n)
                .expect("same set")
        })
        .collect();
    let pick = |v: &Vec<f64>| order.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    for k in 0..tr.len() {
        if !tr.t[k].is_finite() || (k > 0 && tr.t[k] <= tr.t[k - 1]) {
            return Err(reject(k, tr.t[k], Problem::TimeNotIncreasing));
        }
        // Points closer than the checks' grid could hide a knot between two checks.
        // A 1 kHz trajectory is fine: its times, through nanosecond Durations, may come out a
        // rounding error under 1 ms apart.
        if k > 0 && tr.t[k] - tr.t[k - 1] < 1.0 / CHECK_RATE_HZ - 1e-6 {
            return Err(reject(k, tr.t[k], Problem::TooDense));
        }
        let finite = tr.q[k].iter().all(|x| x.is_finite())
            && tr
                .qd
                .as_ref()
                .is_none_or(|v| v[k].iter().all(|x| x.is_finite()));
        if !finite {
            return Err(reject(k, tr.t[k], Problem::NotFinite));
        }
    }
    Ok(Trajectory {
        joint_names: names.clone(),
        t: tr.t.iter().map(|t| t - tr.t[0]).collect(),
        q: tr.q.iter().map(pick).collect(),
        qd: tr.qd.as_ref().map(|v| v.iter().map(pick).collect()),
    })
}

/// Checks the spline as played (the shared dense check at `CHECK_RATE_HZ`): the first
/// violation, and the factor by which slowing down would remove every speed and acceleration
/// violation.
pub fn check_spline(
    spline: &Spline,
    limits: &SafetyLimits,
    model: &ArmModel,
) -> (Option<Rejection>, f64) {
    let c = check(spline, &limits.envelope(), model);
    let first = c.first.map(|b| Rejection {
        point: b.knot,
        t: b.t,
        part: Part::Trajectory,
        problem: Problem::Limit {
            violation: b.violation,
            joint_names: limits.joint_names.clone(),
            farthest_past_range: (c.min_margin < 0.0).then_some(-c.min_margin),
        },
    });
    (first, c.slowdown)
}

/// Validates a trajectory; with `retime`, a trajectory that is only too fast is slowed down
/// uniformly (time stretched by the needed factor plus 2 %) and checked again.
pub fn validate(
    tr: &Trajectory,
    limits: &SafetyLimits,
    model: &ArmModel,
    retime: bool,
) -> Result<Validated, Rejection> {
    let mut trajectory = conform(tr, limits)?;
    let mut slowed_by = 1.0;
    for _ in 0..4 {
        let spline = trajectory.spline();
        let (first, factor) = check_spline(&spline, limits, model);
        match first {
            None => {
                return Ok(Validated {
                    trajectory,
                    spline,
                    slowed_by,
                })
            }
            Some(r) if r.retimable() && retime => {
                let f = factor * 1.02;
                slowed_by *= f;
                trajectory.t.iter_mut().for_each(|t| *t *= f);
                if let Some(v) = &mut trajectory.qd {
                    v.iter_mut().flatten().for_each(|x| *x /= f);
                }
            }
            Some(r) => return Err(r),
        }
    }
    let spline = trajectory.spline();
    match check_spline(&spline, limits, model).0 {
        None => Ok(Validated {
            trajectory,
            spline,
            slowed_by,
        }),
        Some(r) => Err(r),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::reach;

    fn model() -> ArmModel {
        ArmModel::from_defaults()
    }

    fn patient_limits(m: &ArmModel) -> SafetyLimits {
        let mut p = agree_msgs::agree_msgs::msg::PatientProfile {
            patient_id: "p".into(),
            joint_names: m.joint_names.clone(),
            min_position: vec![-1.5, -1.5, -0.9, 0.1],
            max_position: vec![0.1, 0.1, 0.7, 1.6],
            max_hand_speed: 0.45,
            ..Default::default()
        };
        p.limiting_posture = vec![0.0; 4];
        SafetyLimits::device(m).with_patient(&p).unwrap()
    }

    const FROM: [f64; 4] = [-0.3, -0.3, 0.0, 0.6];
    const TO: [f64; 4] = [-0.5, -1.0, 0.2, 1.2];

    #[test]
    fn a_reach_inside_the_limits_is_accepted_in_device_order() {
        let m = model();
        let limits = patient_limits(&m);
        let mut tr = reach(&m, FROM, TO, 3.0);
        // Another joint order on input is put into the device's.
        tr.joint_names.swap(0, 1);
        for q in &mut tr.q {
            q.swap(0, 1);
        }
        let v = validate(&tr, &limits, &m, false).unwrap();
        assert_eq!(v.trajectory.joint_names, m.joint_names);
        assert_eq!(v.trajectory.q[0], FROM.to_vec());
        assert_eq!(v.slowed_by, 1.0);
    }

    #[test]
    fn out_of_range_bad_time_nan_and_wrong_joints_name_the_first_offending_point() {
        let m = model();
        let limits = patient_limits(&m);
        let mut far = TO;
        far[3] = 1.8; // the patient's elbow stops at 1.6 rad
        let e = validate(&reach(&m, FROM, far, 3.0), &limits, &m, true).unwrap_err();
        assert!(
            e.to_string().contains("elbow_flexion at") && !e.retimable(),
            "{e}"
        );
        assert!(e.point > 100 && e.point < 300, "{e}");
        // Where it crosses the bound it is barely past: how far it goes is said too.
        assert!(
            e.to_string()
                .ends_with("; at its farthest 11.46 deg past the range"),
            "{e}"
        );
        let mut tr = reach(&m, FROM, TO, 3.0);
        tr.t[57] = tr.t[56];
        assert_eq!(validate(&tr, &limits, &m, true).unwrap_err().point, 57);
        let mut tr = reach(&m, FROM, TO, 3.0);
        tr.q[12][2] = f64::NAN;
        let e = validate(&tr, &limits, &m, true).unwrap_err();
        assert_eq!(e.point, 12);
        assert!(
            e.to_string()
                .starts_with("point 12 (t = 0.120 s): a position"),
            "{e}"
        );
        let mut tr = reach(&m, FROM, TO, 3.0);
        tr.joint_names[3] = "elbow".into();
        assert!(validate(&tr, &limits, &m, true)
            .unwrap_err()
            .to_string()
            .contains("do not match the device"));
    }

    #[test]
    fn a_1khz_trajectory_is_accepted_and_denser_points_are_not() {
        let m = model();
        let limits = patient_limits(&m);
        // The learner's layout: one point per millisecond, times through ROS Durations.
        let mut tr = reach(&m, FROM, TO, 30.0);
        for (k, t) in tr.t.iter_mut().enumerate() {
            *t = agree_msgs::builtin_interfaces::msg::Duration::from_secs_f64(k as f64 / 1e3)
                .to_secs_f64();
        }
        assert!(
            tr.t.windows(2).any(|w| w[1] - w[0] < 1e-3),
            "the rounding is exercised"
        );
        validate(&tr, &limits, &m, false).unwrap();
        tr.t[40] = tr.t[39] + 0.9e-3;
        let e = validate(&tr, &limits, &m, false).unwrap_err();
        assert!(e.point == 40 && e.problem == Problem::TooDense, "{e}");
    }

    #[test]
    fn a_too_fast_reach_is_rejected_or_slowed_down_to_fit() {
        let m = model();
        let limits = patient_limits(&m);
        let fast = reach(&m, FROM, TO, 0.4);
        let e = validate(&fast, &limits, &m, false).unwrap_err();
        assert!(e.retimable(), "{e}");
        let v = validate(&fast, &limits, &m, true).unwrap();
        assert!(v.slowed_by > 1.5, "{}", v.slowed_by);
        // What is played now keeps every limit.
        assert!(check_spline(&v.spline, &limits, &m).0.is_none());
        assert!(v.spline.end_time() > 0.4 * v.slowed_by * 0.99);
    }
}
