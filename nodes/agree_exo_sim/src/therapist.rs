//! The virtual therapist: in transparent mode, guides the arm through an exercise the way a person
//! does, with the variability of real demonstrations (HuG-MP): each repetition differs in duration
//! and amplitude, pauses briefly at the via postures, the elbow starts before the shoulder, a
//! physiological tremor rides on top, and sometimes a small corrective sub-movement follows.
//!
//! The plan is made once per demonstration from a seeded RNG, so the same seed gives the same
//! demonstration. The therapist's hand acts like a stiff spring-damper around the planned path with
//! a feed-forward of the arm's inertia, as a person anticipates the arm they move.

use crate::config::{ExerciseParams, PathKind, TherapistParams};
use agree_model::dynamics::JointTrig;
use agree_model::spline::Quintic;
use agree_model::{ArmModel, DOF};
use rand::rngs::StdRng;
use rand::Rng;
use rand_distr::{Distribution, Normal};

/// One movement between two postures; joint j runs from `start + delay[j]` for `duration`.
#[derive(Debug, Clone, PartialEq)]
struct Segment {
    from: Vec<f64>,
    to: Vec<f64>,
    start: f64,
    duration: f64,
    delay: Vec<f64>,
    /// A closed loop instead of a straight segment: (amplitude, phase) per joint around `from`.
    lap: Option<(Vec<f64>, Vec<f64>)>,
}

impl Segment {
    fn end(&self) -> f64 {
        self.start + self.duration + self.delay.iter().cloned().fold(0.0, f64::max)
    }

    /// Reference (q, qd, qdd) of joint j at time t.
    fn sample(&self, j: usize, t: f64) -> (f64, f64, f64) {
        let tau = t - self.start - self.delay[j];
        let s = tau / self.duration;
        match &self.lap {
            None => {
                let d = self.to[j] - self.from[j];
                let [p, v, a] = Quintic::min_jerk().at(s);
                (
                    self.from[j] + d * p,
                    d * v / self.duration,
                    d * a / self.duration.powi(2),
                )
            }
            Some((amp, phase)) => {
                // Angle along the loop follows a minimum-jerk time law: starts and ends at rest.
                let [p, v, a] = Quintic::min_jerk().at(s);
                let w = std::f64::consts::TAU;
                let th = w * p + phase[j];
                let thd = w * v / self.duration;
                let thdd = w * a / self.duration.powi(2);
                // q = centre + amp (sin(th) - sin(phase)): starts at `from` and returns to it.
                let q = self.from[j] + amp[j] * (th.sin() - phase[j].sin());
                (
                    q,
                    amp[j] * th.cos() * thd,
                    amp[j] * (th.cos() * thdd - th.sin() * thd * thd),
                )
            }
        }
    }
}

/// A whole demonstration: the approach to rest, then `reps` repetitions with rests between.
#[derive(Debug, Clone)]
pub struct Demonstration {
    pub exercise: String,
    segments: Vec<Segment>,
    /// (start, end) of each repetition, s from the demonstration's start.
    pub repetitions: Vec<(f64, f64)>,
    pub duration: f64,
    /// (sin, cos) of each joint's tremor phase.
    tremor_phase: Vec<(f64, f64)>,
    params: TherapistParams,
}

impl Demonstration {
    /// Plan `reps` repetitions of `exercise` starting from posture `q0` (rad). `within` is the
    /// range the patient tolerates today (rad, per joint): a therapist leads the arm to the
    /// exercise's postures only as far as the patient's range allows, `range_margin_deg`
    /// inside it.
    pub fn plan(
        params: &TherapistParams,
        exercise: &str,
        reps: usize,
        rest: &[f64],
        q0: &[f64],
        within: Option<(&[f64], &[f64])>,
        rng: &mut StdRng,
    ) -> Result<Demonstration, String> {
        let e: &ExerciseParams = params.exercises.get(exercise).ok_or_else(|| {
            format!(
                "unknown exercise `{exercise}` (known: {})",
                params
                    .exercises
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        let n = rest.len();
        let zero = vec![0.0; n];
        let mut segments = Vec::new();
        let mut t = 0.0;
        // Bring the arm to rest first (not a repetition).
        segments.push(Segment {
            from: q0.to_vec(),
            to: rest.to_vec(),
            start: t,
            duration: 1.5,
            delay: zero.clone(),
            lap: None,
        });
        t = segments[0].end() + params.rest_between_s;
        let unit = Normal::new(0.0, 1.0).expect("unit normal");
        let vias: Vec<Vec<f64>> = e
            .via_deg
            .chunks(n)
            .map(|c| c.iter().map(|d| d.to_radians()).collect())
            .collect();
        let mut repetitions = Vec::new();
        for _ in 0..reps {
            let scale = (1.0 + params.duration_std * unit.sample(rng)).clamp(0.6, 1.6);
            let rep_start = t;
            let mut posture = rest.to_vec();
            // Each via posture's distance from rest varies a little, per joint.
            let mut targets: Vec<Vec<f64>> = vias
                .iter()
                .map(|v| {
                    (0..n)
                        .map(|j| {
                            rest[j]
                                + (v[j] - rest[j]) * (1.0 + params.amplitude_std * unit.sample(rng))
                        })
                        .collect()
                })
                .collect();
            if e.kind == PathKind::Via && rng.random::<f64>() < params.correction_probability {
                // Overshoot the last via a little, then correct: one extra sub-movement.
                let last = targets.last().cloned().unwrap_or_else(|| rest.to_vec());
                let j = rng.random_range(0..n);
                let mut over = last.clone();
                over[j] += params.correction_deg.to_radians()
                    * if rng.random::<bool>() { 1.0 } else { -1.0 };
                let k = targets.len() - 1;
                targets.insert(k, over);
            }
            if let Some((lo, hi)) = within {
                let m = params.range_margin_deg.to_radians();
                for t in &mut targets {
                    for j in 0..n {
                        let (a, b) = (lo[j] + m, hi[j] - m);
                        if a < b {
                            t[j] = t[j].clamp(a, b);
                        }
                    }
                }
            }
            let mut path: Vec<(Vec<f64>, f64, bool)> = Vec::new(); // (target, nominal duration, is loop)
            match e.kind {
                PathKind::Via => {
                    for (i, tgt) in targets.iter().enumerate() {
                        let correction = e.kind == PathKind::Via
                            && targets.len() > vias.len()
                            && i == targets.len() - 1;
                        path.push((
                            tgt.clone(),
                            if correction { 0.35 } else { e.segment_s },
                            false,
                        ));
                    }
                }
                PathKind::Loop => {
                    path.push((targets[0].clone(), e.segment_s * 0.6, false));
                    path.push((targets[0].clone(), e.segment_s, true));
                }
            }
            path.push((rest.to_vec(), e.segment_s, false));
            for (target, nominal, is_loop) in path {
                let duration = nominal * scale * (1.0 + 0.05 * unit.sample(rng)).clamp(0.8, 1.2);
                let delay: Vec<f64> = (0..n)
                    .map(|j| {
                        let lead = if j == n - 1 { 0.0 } else { params.elbow_lead_s };
                        (lead + params.start_spread_s * rng.random::<f64>()).max(0.0)
                    })
                    .collect();
                let lap = is_loop.then(|| {
                    let amp = (0..n)
                        .map(|j| {
                            e.amplitude_deg[j].to_radians()
                                * (1.0 + params.amplitude_std * unit.sample(rng))
                        })
                        .collect();
                    let phase = e.phase_deg.iter().map(|d| d.to_radians()).collect();
                    (amp, phase)
                });
                let seg = Segment {
                    from: posture.clone(),
                    to: target.clone(),
                    start: t,
                    duration,
                    delay,
                    lap,
                };
                t = seg.end() + params.pause_max_s * rng.random::<f64>();
                posture = target;
                segments.push(seg);
            }
            repetitions.push((rep_start, segments.last().map(Segment::end).unwrap_or(t)));
            t = segments.last().map(Segment::end).unwrap_or(t) + params.rest_between_s;
        }
        Ok(Demonstration {
            exercise: exercise.to_string(),
            segments,
            repetitions,
            duration: t,
            tremor_phase: (0..n)
                .map(|_| (rng.random::<f64>() * std::f64::consts::TAU).sin_cos())
                .collect(),
            params: params.clone(),
        })
    }

    /// Reference (q, qd, qdd) for every joint at demonstration time t.
    pub fn reference(&self, t: f64) -> ([f64; DOF], [f64; DOF], [f64; DOF]) {
        let (mut q, mut qd, mut qdd) = ([0.0; DOF], [0.0; DOF], [0.0; DOF]);
        for j in 0..DOF {
            // The active segment of joint j: the last one it has started.
            let seg = self
                .segments
                .iter()
                .rev()
                .find(|s| t >= s.start + s.delay[j])
                .unwrap_or(&self.segments[0]);
            (q[j], qd[j], qdd[j]) = seg.sample(j, t);
        }
        (q, qd, qdd)
    }

    /// The therapist's torque on the arm at time t for the true state (q, qd).
    pub fn torque(
        &self,
        model: &ArmModel,
        t: f64,
        q: &[f64; DOF],
        trig: &JointTrig<DOF>,
        qd: &[f64; DOF],
    ) -> [f64; DOF] {
        let (qr, qdr, qddr) = self.reference(t);
        let ff = model.dynamics.mass_times_trig(trig, &qddr);
        // sin(w + phase) by the angle-addition formula: one sine and cosine for all joints.
        let (sw, cw) = (std::f64::consts::TAU * self.params.tremor_hz * t).sin_cos();
        std::array::from_fn(|j| {
            let (sp, cp) = self.tremor_phase[j];
            ff[j] * self.params.feedforward
                + self.params.stiffness[j] * (qr[j] - q[j])
                + self.params.damping[j] * (qdr[j] - qd[j])
                + self.params.tremor_torque * (sw * cp + cw * sp)
        })
    }

    /// Which repetition (1-based) is under way at time t, if any.
    pub fn repetition_at(&self, t: f64) -> Option<usize> {
        self.repetitions
            .iter()
            .position(|(a, b)| t >= *a && t <= *b)
            .map(|i| i + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_segment_closes_and_derivatives_agree() {
        let seg = Segment {
            from: vec![0.1, 0.2],
            to: vec![0.1, 0.2],
            start: 0.0,
            duration: 2.0,
            delay: vec![0.0, 0.0],
            lap: Some((vec![0.2, 0.3], vec![0.0, std::f64::consts::FRAC_PI_2])),
        };
        for j in 0..2 {
            assert!((seg.sample(j, 0.0).0 - seg.from[j]).abs() < 1e-9);
            assert!((seg.sample(j, 2.0).0 - seg.from[j]).abs() < 1e-9);
            let h = 1e-6;
            let t = 0.7;
            let fd = (seg.sample(j, t + h).0 - seg.sample(j, t - h).0) / (2.0 * h);
            assert!((fd - seg.sample(j, t).1).abs() < 1e-6);
        }
    }
}
