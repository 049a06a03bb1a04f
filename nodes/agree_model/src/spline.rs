//! Trajectory maths shared by every node that makes or plays a trajectory: the quintic between
//! two states, differentiation of sampled motion, the piecewise quintic Hermite spline a player
//! plays through a trajectory's points, and the dense check of that spline against a patient's
//! range, the joints' speed and acceleration limits and the hand speed V_m.
//!
//! The scheduler validates its plans with [`Spline::from_points`] and [`check`], the player
//! validates and plays with the same two, so what is validated is what is played.

use crate::ArmModel;
use std::fmt;

/// Rate at which [`check`] samples a spline, Hz: the rate a player sends setpoints at.
pub const CHECK_RATE_HZ: f64 = 1000.0;

/// x(t) on [0, h] with given position, velocity and acceleration at both ends, kept in the
/// normalized variable s = t / h (better conditioned for short segments).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    c: [f64; 6],
    h: f64,
}

impl Quintic {
    /// From `[position, velocity, acceleration]` at t = 0 to `end` at t = `h` (> 0).
    pub fn between(start: [f64; 3], end: [f64; 3], h: f64) -> Quintic {
        let ([p0, v0, a0], [p1, v1, a1]) = (start, end);
        let (hv0, hv1, ha0, ha1) = (h * v0, h * v1, h * h * a0, h * h * a1);
        Quintic {
            c: [
                p0,
                hv0,
                0.5 * ha0,
                -10.0 * p0 - 6.0 * hv0 - 1.5 * ha0 + 0.5 * ha1 - 4.0 * hv1 + 10.0 * p1,
                15.0 * p0 + 8.0 * hv0 + 1.5 * ha0 - ha1 + 7.0 * hv1 - 15.0 * p1,
                -6.0 * p0 - 3.0 * hv0 - 0.5 * ha0 + 0.5 * ha1 - 3.0 * hv1 + 6.0 * p1,
            ],
            h,
        }
    }

    /// Rest to rest from 0 to 1 over [0, 1]: the minimum-jerk profile.
    pub fn min_jerk() -> Quintic {
        Quintic::between([0.0; 3], [1.0, 0.0, 0.0], 1.0)
    }

    pub fn duration(&self) -> f64 {
        self.h
    }

    /// `[position, velocity, acceleration]` at `t`, clamped to [0, h].
    pub fn at(&self, t: f64) -> [f64; 3] {
        let s = (t / self.h).clamp(0.0, 1.0);
        let c = &self.c;
        let x = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
        let d = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
        let dd = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        [x, d / self.h, dd / (self.h * self.h)]
    }
}

/// The minimum-jerk position at normalized time `s` (clamped to [0, 1]): 10 s^3 - 15 s^4 + 6 s^5,
/// from 0 to 1, at rest at both ends. The test fixtures' reach.
pub fn min_jerk(s: f64) -> f64 {
    Quintic::min_jerk().at(s)[0]
}

/// d/dt of `x` sampled at times `t`: central differences inside, one-sided at the ends.
pub fn differentiate(t: &[f64], x: &[f64]) -> Vec<f64> {
    derivative(x, |a, b| t[b] - t[a])
}

/// d/dt of `x` sampled at the rate `fs`: as [`differentiate`] on a uniform grid.
pub fn differentiate_at_rate(x: &[f64], fs: f64) -> Vec<f64> {
    derivative(x, |a, b| (b - a) as f64 / fs)
}

fn derivative(x: &[f64], span: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|k| {
            let (a, b) = match k {
                0 => (0, 1),
                k if k == n - 1 => (n - 2, n - 1),
                k => (k - 1, k + 1),
            };
            (x[b] - x[a]) / span(a, b)
        })
        .collect()
}

/// A point of a spline: positions, velocities, accelerations, one per joint.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sample {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
}

impl Sample {
    /// At rest at `q`.
    pub fn rest(q: &[f64]) -> Sample {
        Sample {
            q: q.to_vec(),
            qd: vec![0.0; q.len()],
            qdd: vec![0.0; q.len()],
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Segment {
    t0: f64,
    joints: Vec<Quintic>,
}

/// Piecewise quintic Hermite per joint: position, velocity and acceleration are continuous.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    segments: Vec<Segment>,
    knots: Vec<(f64, Sample)>,
}

impl Spline {
    /// Through knots with their velocities and accelerations (`[knot][joint]`); times increase.
    pub fn through(t: &[f64], q: &[Vec<f64>], qd: &[Vec<f64>], qdd: &[Vec<f64>]) -> Spline {
        let segments = (0..t.len().saturating_sub(1))
            .map(|k| Segment {
                t0: t[k],
                joints: (0..q[k].len())
                    .map(|i| {
                        Quintic::between(
                            [q[k][i], qd[k][i], qdd[k][i]],
                            [q[k + 1][i], qd[k + 1][i], qdd[k + 1][i]],
                            t[k + 1] - t[k],
                        )
                    })
                    .collect(),
            })
            .collect();
        let knots = (0..t.len())
            .map(|k| {
                let s = Sample {
                    q: q[k].clone(),
                    qd: qd[k].clone(),
                    qdd: qdd[k].clone(),
                };
                (t[k], s)
            })
            .collect();
        Spline { segments, knots }
    }

    /// Through a trajectory's points (`[point][joint]`, times increasing), as a player plays
    /// them: velocities as given, or central differences of the positions; accelerations are
    /// central differences of the velocities, zero at an end that is at rest.
    pub fn from_points(t: &[f64], q: &[Vec<f64>], qd: Option<&[Vec<f64>]>) -> Spline {
        let n = t.len();
        let joints = q.first().map_or(0, Vec::len);
        let qd = match qd {
            Some(v) => v.to_vec(),
            None => by_point(t, q, joints),
        };
        let mut qdd = by_point(t, &qd, joints);
        for k in [0, n.saturating_sub(1)] {
            if n > 0 && qd[k].iter().all(|v| v.abs() < 1e-9) {
                qdd[k] = vec![0.0; joints];
            }
        }
        Spline::through(t, q, &qd, &qdd)
    }

    /// One quintic from a state to another over `duration`, starting at `t0`.
    pub fn transition(from: &Sample, to: &Sample, t0: f64, duration: f64) -> Spline {
        Spline::through(
            &[t0, t0 + duration],
            &[from.q.clone(), to.q.clone()],
            &[from.qd.clone(), to.qd.clone()],
            &[from.qdd.clone(), to.qdd.clone()],
        )
    }

    pub fn start_time(&self) -> f64 {
        self.knots.first().map_or(0.0, |k| k.0)
    }

    pub fn end_time(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k.0)
    }

    pub fn knot_count(&self) -> usize {
        self.knots.len()
    }

    /// Index of the last knot at or before `t`.
    pub fn knot_before(&self, t: f64) -> usize {
        self.knots.partition_point(|k| k.0 <= t).saturating_sub(1)
    }

    pub fn first(&self) -> Sample {
        self.sample(self.start_time())
    }

    pub fn last(&self) -> Sample {
        self.sample(self.end_time())
    }

    /// The spline at `t`, held at its ends outside [start, end].
    pub fn sample(&self, t: f64) -> Sample {
        let mut out = Sample::default();
        self.sample_into(t, &mut out);
        out
    }

    /// [`Spline::sample`] into `out`, reusing its buffers: a check samples a trajectory every
    /// few milliseconds, and three allocations per sample showed in the course's profile.
    pub fn sample_into(&self, t: f64, out: &mut Sample) {
        out.q.clear();
        out.qd.clear();
        out.qdd.clear();
        let Some(last) = self.segments.len().checked_sub(1) else {
            if let Some((_, k)) = self.knots.first() {
                out.q.extend_from_slice(&k.q);
                out.qd.extend_from_slice(&k.qd);
                out.qdd.extend_from_slice(&k.qdd);
            }
            return;
        };
        let t = t.clamp(self.start_time(), self.end_time());
        let k = self
            .segments
            .partition_point(|s| s.t0 <= t)
            .saturating_sub(1)
            .min(last);
        let seg = &self.segments[k];
        for p in &seg.joints {
            let [x, v, a] = p.at(t - seg.t0);
            out.q.push(x);
            out.qd.push(v);
            out.qdd.push(a);
        }
    }

    /// This spline after `other`, which must end where this one starts (times are shifted so
    /// `other` keeps its own and this one follows it).
    pub fn after(self, other: Spline) -> Spline {
        let shift = other.end_time() - self.start_time();
        let mut knots = other.knots;
        knots.extend(self.knots.into_iter().skip(1).map(|(t, s)| (t + shift, s)));
        let t: Vec<f64> = knots.iter().map(|k| k.0).collect();
        let q: Vec<Vec<f64>> = knots.iter().map(|k| k.1.q.clone()).collect();
        let qd: Vec<Vec<f64>> = knots.iter().map(|k| k.1.qd.clone()).collect();
        let qdd: Vec<Vec<f64>> = knots.iter().map(|k| k.1.qdd.clone()).collect();
        Spline::through(&t, &q, &qd, &qdd)
    }
}

/// [`differentiate`] of point-major data (`[point][joint]`).
fn by_point(t: &[f64], x: &[Vec<f64>], joints: usize) -> Vec<Vec<f64>> {
    let columns: Vec<Vec<f64>> = (0..joints)
        .map(|i| differentiate(t, &x.iter().map(|p| p[i]).collect::<Vec<f64>>()))
        .collect();
    (0..t.len())
        .map(|k| columns.iter().map(|c| c[k]).collect())
        .collect()
}

/// What a spline may do, per joint in the spline's joint order.
#[derive(Debug, Clone, Copy)]
pub struct Envelope<'a> {
    pub min: &'a [f64],
    pub max: &'a [f64],
    /// rad/s.
    pub max_velocity: &'a [f64],
    /// rad/s^2.
    pub max_acceleration: &'a [f64],
    /// V_m, m/s, when known.
    pub max_hand_speed: Option<f64>,
}

/// The first limit a spline breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    Range {
        joint: usize,
        q: f64,
        min: f64,
        max: f64,
    },
    Speed {
        joint: usize,
        value: f64,
        limit: f64,
    },
    Acceleration {
        joint: usize,
        value: f64,
        limit: f64,
    },
    HandSpeed {
        value: f64,
        limit: f64,
    },
}

impl Violation {
    /// Only too fast: slowing the spline down uniformly would remove it.
    pub fn retimable(&self) -> bool {
        !matches!(self, Violation::Range { .. })
    }

    /// In words, with the joints named.
    pub fn describe<'a>(&'a self, joint_names: &'a [String]) -> impl fmt::Display + 'a {
        Described {
            v: self,
            names: joint_names,
        }
    }
}

struct Described<'a> {
    v: &'a Violation,
    names: &'a [String],
}

impl fmt::Display for Described<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |j: usize| self.names.get(j).map_or("?", String::as_str);
        match *self.v {
            Violation::Range { joint, q, min, max } => {
                let (q, min, max) = (q.to_degrees(), min.to_degrees(), max.to_degrees());
                // Two decimals, more where the angle would print as the bound it passed.
                let edge = if q < min { min } else { max };
                let d = (2..=6)
                    .find(|&d| format!("{q:.d$}") != format!("{edge:.d$}"))
                    .unwrap_or(6);
                write!(
                    f,
                    "{} at {q:.d$} deg is outside {min:.d$}..{max:.d$} deg",
                    name(joint)
                )
            }
            Violation::Speed {
                joint,
                value,
                limit,
            } => write!(
                f,
                "{} speed {value:.2} rad/s above {limit:.2} rad/s",
                name(joint)
            ),
            Violation::Acceleration {
                joint,
                value,
                limit,
            } => write!(
                f,
                "{} acceleration {value:.1} rad/s^2 above {limit:.1} rad/s^2",
                name(joint)
            ),
            Violation::HandSpeed { value, limit } => {
                write!(f, "hand speed {value:.3} m/s above V_m {limit:.3} m/s")
            }
        }
    }
}

/// Where a spline first breaks a limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    pub t: f64,
    /// The knot at or before `t`.
    pub knot: usize,
    pub violation: Violation,
}

/// What [`check`] measured over a spline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checked {
    pub first: Option<Breach>,
    /// Slowing down by this factor would remove every speed and acceleration violation.
    pub slowdown: f64,
    pub max_joint_speed: f64,
    pub max_joint_accel: f64,
    pub max_hand_speed: f64,
    /// Smallest distance of any joint to its range's ends, rad (> 0: inside).
    pub min_margin: f64,
}

/// The spline sampled at [`CHECK_RATE_HZ`] from its start to its end (both included).
pub fn check(spline: &Spline, envelope: &Envelope, model: &ArmModel) -> Checked {
    let (t0, t1) = (spline.start_time(), spline.end_time());
    let n = ((t1 - t0) * CHECK_RATE_HZ).ceil() as usize;
    let mut out = Checked {
        first: None,
        slowdown: 1.0,
        max_joint_speed: 0.0,
        max_joint_accel: 0.0,
        max_hand_speed: 0.0,
        min_margin: f64::INFINITY,
    };
    let e = envelope;
    let mut s = Sample::default();
    for k in 0..=n {
        let t = (t0 + k as f64 / CHECK_RATE_HZ).min(t1);
        spline.sample_into(t, &mut s);
        let mut note = |violation: Violation| {
            out.first.get_or_insert(Breach {
                t,
                knot: spline.knot_before(t),
                violation,
            });
        };
        for joint in 0..s.q.len() {
            let (q, v, a) = (s.q[joint], s.qd[joint].abs(), s.qdd[joint].abs());
            let margin = (q - e.min[joint]).min(e.max[joint] - q);
            // NaN fails every comparison: it counts as outside.
            if margin.is_nan() || margin < 0.0 {
                note(Violation::Range {
                    joint,
                    q,
                    min: e.min[joint],
                    max: e.max[joint],
                });
            }
            out.min_margin = out.min_margin.min(margin);
            out.max_joint_speed = out.max_joint_speed.max(v);
            out.max_joint_accel = out.max_joint_accel.max(a);
            let (v_share, a_share) = (
                v / e.max_velocity[joint],
                (a / e.max_acceleration[joint]).sqrt(),
            );
            out.slowdown = out.slowdown.max(v_share).max(a_share);
            if v_share > 1.0 {
                note(Violation::Speed {
                    joint,
                    value: v,
                    limit: e.max_velocity[joint],
                });
            }
            if a_share > 1.0 {
                note(Violation::Acceleration {
                    joint,
                    value: a,
                    limit: e.max_acceleration[joint],
                });
            }
        }
        let hand = model.hand_speed(&s.q, &s.qd);
        out.max_hand_speed = out.max_hand_speed.max(hand);
        if let Some(limit) = e.max_hand_speed {
            out.slowdown = out.slowdown.max(hand / limit);
            if hand > limit {
                note(Violation::HandSpeed { value: hand, limit });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quintic_meets_its_end_conditions_and_its_derivatives_are_exact() {
        let (s, e, h) = ([0.1, 0.5, -2.0], [0.4, -0.3, 1.0], 0.2);
        let p = Quintic::between(s, e, h);
        let (a, b) = (p.at(0.0), p.at(h));
        for k in 0..3 {
            assert!((a[k] - s[k]).abs() < 1e-9, "start {k}: {a:?}");
            assert!((b[k] - e[k]).abs() < 1e-9, "end {k}: {b:?}");
        }
        let d = 1e-6;
        let (xp, xm, xc) = (p.at(0.07 + d), p.at(0.07 - d), p.at(0.07));
        assert!(((xp[0] - xm[0]) / (2.0 * d) - xc[1]).abs() < 1e-6);
        assert!(((xp[1] - xm[1]) / (2.0 * d) - xc[2]).abs() < 1e-4);
    }

    #[test]
    fn the_minimum_jerk_profile_is_10s3_minus_15s4_plus_6s5() {
        let m = Quintic::min_jerk();
        for s in [0.0f64, 0.25, 0.5, 0.8, 1.0] {
            let x = 10.0 * s * s * s - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            assert!((m.at(s)[0] - x).abs() < 1e-12, "{s}");
            assert_eq!(min_jerk(s), m.at(s)[0]);
        }
        assert_eq!((min_jerk(-0.5), min_jerk(1.5)), (0.0, 1.0));
        // Peak speed 1.875, at the middle.
        assert!((m.at(0.5)[1] - 1.875).abs() < 1e-12);
    }

    #[test]
    fn differences_are_central_inside_and_one_sided_at_the_ends() {
        let t = [0.0, 0.1, 0.3, 0.6];
        let x = [0.0, 1.0, 2.0, 5.0];
        assert_eq!(
            differentiate(&t, &x),
            vec![10.0, 2.0 / 0.3, 4.0 / 0.5, 10.0]
        );
        let u = differentiate_at_rate(&[0.0, 1.0, 4.0, 9.0], 10.0);
        assert_eq!(u, vec![10.0, 20.0, 40.0, 50.0]);
        assert_eq!(differentiate(&[0.0], &[3.0]), vec![0.0]);
    }

    #[test]
    fn velocity_and_acceleration_are_continuous_across_knots() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.05).collect();
        let q: Vec<Vec<f64>> = t.iter().map(|&x| vec![(3.0 * x).sin(), x * x]).collect();
        let s = Spline::from_points(&t, &q, None);
        for &tk in &t[1..t.len() - 1] {
            let (l, r) = (s.sample(tk - 1e-9), s.sample(tk + 1e-9));
            for i in 0..2 {
                assert!((l.q[i] - r.q[i]).abs() < 1e-7);
                assert!((l.qd[i] - r.qd[i]).abs() < 1e-5);
                assert!((l.qdd[i] - r.qdd[i]).abs() < 1e-3);
            }
        }
        let m = s.sample(0.52);
        assert!((m.q[0] - (3.0f64 * 0.52).sin()).abs() < 1e-3);
        assert!((m.qd[0] - 3.0 * (3.0f64 * 0.52).cos()).abs() < 0.05);
    }

    #[test]
    fn an_end_at_rest_gets_zero_acceleration() {
        let t = [0.0, 0.5, 1.0];
        let q = [vec![0.0], vec![0.5], vec![1.0]];
        let qd = [vec![0.0], vec![1.5], vec![0.0]];
        let s = Spline::from_points(&t, &q, Some(&qd));
        assert_eq!(s.first(), Sample::rest(&[0.0]));
        assert_eq!(s.last(), Sample::rest(&[1.0]));
    }

    #[test]
    fn a_transition_appended_before_keeps_continuity() {
        let main = Spline::from_points(&[0.0, 1.0], &[vec![0.2], vec![0.5]], None);
        let lead = Spline::transition(&Sample::rest(&[0.0]), &main.first(), 0.0, 0.8);
        let all = main.after(lead);
        assert!((all.end_time() - 1.8).abs() < 1e-12);
        assert_eq!(all.sample(0.0).q, vec![0.0]);
        assert!((all.sample(0.8).q[0] - 0.2).abs() < 1e-12);
        assert!((all.sample(1.8).q[0] - 0.5).abs() < 1e-12);
        assert_eq!(all.knot_before(0.9), 1);
    }

    fn one_joint_model() -> ArmModel {
        ArmModel::from_defaults()
    }

    #[test]
    fn the_check_finds_the_first_breach_and_the_slowdown_that_removes_it() {
        let m = one_joint_model();
        let from = Sample::rest(&[0.0, 0.0, 0.0, 0.5]);
        let mut to = from.clone();
        to.q[3] = 1.5;
        // 1 rad in 0.5 s rest to rest: peak 3.75 rad/s, 23.1 rad/s^2.
        let s = Spline::transition(&from, &to, 0.0, 0.5);
        let (lo, hi) = (vec![-3.0; 4], vec![3.0; 4]);
        let (v, a) = (vec![2.0; 4], vec![40.0; 4]);
        let e = Envelope {
            min: &lo,
            max: &hi,
            max_velocity: &v,
            max_acceleration: &a,
            max_hand_speed: None,
        };
        let c = check(&s, &e, &m);
        let b = c.first.unwrap();
        assert!(
            matches!(b.violation, Violation::Speed { joint: 3, .. }),
            "{b:?}"
        );
        assert!(b.violation.retimable());
        assert!((c.max_joint_speed - 3.75).abs() < 1e-3);
        assert!((c.slowdown - 3.75 / 2.0).abs() < 1e-3, "{}", c.slowdown);
        let slow = Spline::transition(&from, &to, 0.0, 0.5 * c.slowdown * 1.001);
        assert!(check(&slow, &e, &m).first.is_none());
        // A range it leaves is not retimable, and is named.
        let narrow = vec![1.2; 4];
        let e = Envelope { max: &narrow, ..e };
        let c = check(&slow, &e, &m);
        let v = c.first.unwrap().violation;
        assert!(!v.retimable() && c.min_margin < 0.0);
        let names: Vec<String> = m.joint_names.clone();
        assert!(v
            .describe(&names)
            .to_string()
            .starts_with("elbow_flexion at"));
    }

    /// An angle a hair past its bound is printed with the decimals that tell them apart.
    #[test]
    fn a_range_violation_shows_the_angle_apart_from_its_bound() {
        let names = vec!["a".to_string()];
        let v = |q: f64| Violation::Range {
            joint: 0,
            q: q.to_radians(),
            min: (-22.15f64).to_radians(),
            max: 2.64f64.to_radians(),
        };
        assert_eq!(
            v(-22.153).describe(&names).to_string(),
            "a at -22.153 deg is outside -22.150..2.640 deg"
        );
        assert_eq!(
            v(-25.0).describe(&names).to_string(),
            "a at -25.00 deg is outside -22.15..2.64 deg"
        );
    }
}
