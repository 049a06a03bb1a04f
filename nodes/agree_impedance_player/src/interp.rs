//! Setpoints between a trajectory's points: a piecewise quintic Hermite per joint through
//! positions, velocities and accelerations (given, or estimated from the points), so position,
//! velocity and acceleration are continuous. The same spline is validated and played.

use crate::trajectory::Trajectory;

/// One segment of one joint: x(s) = sum c_k s^k with s = (t - t0) / h.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Poly {
    c: [f64; 6],
}

impl Poly {
    /// The quintic with the given position, velocity and acceleration at both ends of [0, h].
    fn hermite(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64, h: f64) -> Poly {
        let (hv0, hv1, ha0, ha1) = (h * v0, h * v1, h * h * a0, h * h * a1);
        Poly {
            c: [
                p0,
                hv0,
                0.5 * ha0,
                -10.0 * p0 - 6.0 * hv0 - 1.5 * ha0 + 0.5 * ha1 - 4.0 * hv1 + 10.0 * p1,
                15.0 * p0 + 8.0 * hv0 + 1.5 * ha0 - ha1 + 7.0 * hv1 - 15.0 * p1,
                -6.0 * p0 - 3.0 * hv0 - 0.5 * ha0 + 0.5 * ha1 - 3.0 * hv1 + 6.0 * p1,
            ],
        }
    }

    /// Position, d/ds and d2/ds2 at s.
    fn eval(&self, s: f64) -> (f64, f64, f64) {
        let c = &self.c;
        let x = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
        let d = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
        let dd = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        (x, d, dd)
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Segment {
    t0: f64,
    h: f64,
    joints: Vec<Poly>,
}

/// A point of the spline: positions, velocities, accelerations.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    segments: Vec<Segment>,
    /// The spline's knots: time and state.
    knots: Vec<(f64, Sample)>,
}

impl Spline {
    /// Through knots given with velocities and accelerations; times must increase.
    pub fn through(t: &[f64], q: &[Vec<f64>], qd: &[Vec<f64>], qdd: &[Vec<f64>]) -> Spline {
        let mut segments = Vec::with_capacity(t.len().saturating_sub(1));
        for k in 0..t.len().saturating_sub(1) {
            let h = t[k + 1] - t[k];
            let joints = (0..q[k].len())
                .map(|i| {
                    Poly::hermite(
                        q[k][i],
                        qd[k][i],
                        qdd[k][i],
                        q[k + 1][i],
                        qd[k + 1][i],
                        qdd[k + 1][i],
                        h,
                    )
                })
                .collect();
            segments.push(Segment {
                t0: t[k],
                h,
                joints,
            });
        }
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

    /// Through a trajectory's points (times must increase). Velocities are the trajectory's or
    /// central differences (one-sided at the ends); accelerations are central differences of the
    /// velocities, zero at an end that is at rest.
    pub fn from_trajectory(tr: &Trajectory) -> Spline {
        let n = tr.len();
        let j = tr.joint_names.len();
        let qd = match &tr.qd {
            Some(v) => v.clone(),
            None => differentiate(&tr.t, &tr.q, j),
        };
        let mut qdd = differentiate(&tr.t, &qd, j);
        for k in [0, n.saturating_sub(1)] {
            if n > 0 && qd[k].iter().all(|v| v.abs() < 1e-9) {
                qdd[k] = vec![0.0; j];
            }
        }
        Spline::through(&tr.t, &tr.q, &qd, &qdd)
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
        if self.segments.is_empty() {
            return self.knots.first().map(|k| k.1.clone()).unwrap_or(Sample {
                q: Vec::new(),
                qd: Vec::new(),
                qdd: Vec::new(),
            });
        }
        let t = t.clamp(self.start_time(), self.end_time());
        let k = self
            .segments
            .partition_point(|s| s.t0 <= t)
            .saturating_sub(1)
            .min(self.segments.len() - 1);
        let seg = &self.segments[k];
        let s = ((t - seg.t0) / seg.h).clamp(0.0, 1.0);
        let mut out = Sample {
            q: Vec::with_capacity(seg.joints.len()),
            qd: Vec::with_capacity(seg.joints.len()),
            qdd: Vec::with_capacity(seg.joints.len()),
        };
        for p in &seg.joints {
            let (x, d, dd) = p.eval(s);
            out.q.push(x);
            out.qd.push(d / seg.h);
            out.qdd.push(dd / (seg.h * seg.h));
        }
        out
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

    /// One quintic from a state to another over `duration`.
    pub fn transition(from: &Sample, to: &Sample, t0: f64, duration: f64) -> Spline {
        Spline::through(
            &[t0, t0 + duration],
            &[from.q.clone(), to.q.clone()],
            &[from.qd.clone(), to.qd.clone()],
            &[from.qdd.clone(), to.qdd.clone()],
        )
    }
}

/// Central differences inside, one-sided at the ends.
fn differentiate(t: &[f64], x: &[Vec<f64>], joints: usize) -> Vec<Vec<f64>> {
    let n = t.len();
    (0..n)
        .map(|k| {
            if n < 2 {
                return vec![0.0; joints];
            }
            let (a, b) = if k == 0 {
                (0, 1)
            } else if k == n - 1 {
                (n - 2, n - 1)
            } else {
                (k - 1, k + 1)
            };
            (0..joints)
                .map(|i| (x[b][i] - x[a][i]) / (t[b] - t[a]))
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quintic_hermite_meets_its_end_conditions() {
        let p = Poly::hermite(0.1, 0.5, -2.0, 0.4, -0.3, 1.0, 0.2);
        let h = 0.2;
        let (x0, d0, dd0) = p.eval(0.0);
        let (x1, d1, dd1) = p.eval(1.0);
        assert!((x0 - 0.1).abs() < 1e-12 && (d0 / h - 0.5).abs() < 1e-12);
        assert!((dd0 / (h * h) + 2.0).abs() < 1e-9);
        assert!((x1 - 0.4).abs() < 1e-12 && (d1 / h + 0.3).abs() < 1e-9);
        assert!((dd1 / (h * h) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn velocity_and_acceleration_are_continuous_across_knots() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.05).collect();
        let q: Vec<Vec<f64>> = t.iter().map(|&x| vec![(3.0 * x).sin(), x * x]).collect();
        let tr = Trajectory {
            joint_names: vec!["a".into(), "b".into()],
            t: t.clone(),
            q,
            qd: None,
        };
        let s = Spline::from_trajectory(&tr);
        for &tk in &t[1..t.len() - 1] {
            let (l, r) = (s.sample(tk - 1e-9), s.sample(tk + 1e-9));
            for i in 0..2 {
                assert!((l.q[i] - r.q[i]).abs() < 1e-7);
                assert!((l.qd[i] - r.qd[i]).abs() < 1e-5);
                assert!((l.qdd[i] - r.qdd[i]).abs() < 1e-3);
            }
        }
        // It follows the function it samples.
        let m = s.sample(0.52);
        assert!((m.q[0] - (3.0f64 * 0.52).sin()).abs() < 1e-3);
        assert!((m.qd[0] - 3.0 * (3.0f64 * 0.52).cos()).abs() < 0.05);
    }

    #[test]
    fn a_transition_appended_before_keeps_continuity() {
        let tr = Trajectory {
            joint_names: vec!["a".into()],
            t: vec![0.0, 1.0],
            q: vec![vec![0.2], vec![0.5]],
            qd: Some(vec![vec![0.0], vec![0.0]]),
        };
        let main = Spline::from_trajectory(&tr);
        let rest = Sample {
            q: vec![0.0],
            qd: vec![0.0],
            qdd: vec![0.0],
        };
        let lead = Spline::transition(&rest, &main.first(), 0.0, 0.8);
        let all = main.after(lead);
        assert!((all.end_time() - 1.8).abs() < 1e-12);
        assert_eq!(all.sample(0.0).q, vec![0.0]);
        assert!((all.sample(0.8).q[0] - 0.2).abs() < 1e-12);
        assert!((all.sample(1.8).q[0] - 0.5).abs() < 1e-12);
        assert_eq!(all.knot_before(0.9), 1);
    }
}
