//! A ready-to-play joint trajectory: positions, velocities and accelerations at a fixed rate, from
//! rest to rest.

use agree_model::spline::{differentiate_at_rate as differentiate, Quintic};
use serde::Serialize;

/// `position[j][i]` = joint j at t = i / fs (rad); velocity in rad/s, acceleration in rad/s^2.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub joint_names: Vec<String>,
    pub fs: f64,
    pub position: Vec<Vec<f64>>,
    pub velocity: Vec<Vec<f64>>,
    pub acceleration: Vec<Vec<f64>>,
}

/// Shortest lead-in or lead-out, s.
const MIN_SETTLE_S: f64 = 0.05;

/// Limits of [`Trajectory::settle`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleParams {
    /// Longest lead-in or lead-out, s.
    pub max_s: f64,
    /// Deceleration (rad/s^2) and jerk (rad/s^3) that set a lead-out's length.
    pub acceleration: f64,
    pub jerk: f64,
    /// An end is at rest below these (rad/s, rad/s^2).
    pub rest_velocity: f64,
    pub rest_acceleration: f64,
}

/// How the ends were brought to rest (see [`Trajectory::settle`]), s added at each end.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Settling {
    pub lead_in_s: f64,
    pub lead_out_s: f64,
}

impl Trajectory {
    /// Samples per joint.
    pub fn len(&self) -> usize {
        self.position.first().map_or(0, |x| x.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn duration(&self) -> f64 {
        self.len().saturating_sub(1) as f64 / self.fs
    }

    pub fn time(&self) -> Vec<f64> {
        (0..self.len()).map(|i| i as f64 / self.fs).collect()
    }

    /// Joint positions of sample i, in joint order.
    pub fn point(&self, i: usize) -> Vec<f64> {
        self.position.iter().map(|x| x[i]).collect()
    }

    /// Velocities and accelerations by finite differences.
    pub fn from_positions(joint_names: Vec<String>, fs: f64, position: Vec<Vec<f64>>) -> Self {
        let velocity: Vec<Vec<f64>> = position.iter().map(|x| differentiate(x, fs)).collect();
        let acceleration = velocity.iter().map(|v| differentiate(v, fs)).collect();
        Trajectory {
            joint_names,
            fs,
            position,
            velocity,
            acceleration,
        }
    }

    /// Largest |velocity| and |acceleration| over the joints at sample i.
    fn motion_at(&self, i: usize) -> (f64, f64) {
        let v = self.velocity.iter().fold(0.0f64, |m, x| m.max(x[i].abs()));
        let a = self
            .acceleration
            .iter()
            .fold(0.0f64, |m, x| m.max(x[i].abs()));
        (v, a)
    }

    /// True when the first and last samples have |velocity| <= v_tol and |acceleration| <= a_tol.
    pub fn starts_and_ends_at_rest(&self, v_tol: f64, a_tol: f64) -> bool {
        let ok = |(v, a): (f64, f64)| v <= v_tol && a <= a_tol;
        !self.is_empty() && ok(self.motion_at(0)) && ok(self.motion_at(self.len() - 1))
    }

    /// Bring a trajectory that starts or ends in motion to rest: a quintic lead-in from rest and a
    /// lead-out to rest, matching position, velocity and acceleration where they join. Each lasts
    /// as long as the motion at its end needs within the limits of `p` (a small residual gets a
    /// short blend, so a near-still end does not gain a long pause). The lead-out stops where a
    /// smooth deceleration takes it (q + v T/2 + a T^2/12) rather than turning back to the last
    /// sample, so the end point moves by about v T / 2.
    pub fn settle(&mut self, p: &SettleParams) -> Settling {
        let mut out = Settling::default();
        if self.is_empty() {
            return out;
        }
        let duration = |(v, a): (f64, f64)| -> Option<usize> {
            if v <= p.rest_velocity && a <= p.rest_acceleration {
                return None;
            }
            // Peak deceleration of the lead-out is 1.5 v / T; its jerk is of the order of 3 a / T.
            let t = (1.5 * v / p.acceleration)
                .max(3.0 * a / p.jerk)
                .clamp(MIN_SETTLE_S, p.max_s);
            Some(((t * self.fs).round() as usize).max(2))
        };
        if let Some(n) = duration(self.motion_at(0)) {
            let t = n as f64 / self.fs;
            for j in 0..self.position.len() {
                let (p0, v0, a0) = (
                    self.position[j][0],
                    self.velocity[j][0],
                    self.acceleration[j][0],
                );
                let rest = p0 - v0 * t / 2.0 + a0 * t * t / 12.0;
                let c = Quintic::between([rest, 0.0, 0.0], [p0, v0, a0], t);
                let seg: Vec<[f64; 3]> = (0..n).map(|i| c.at(i as f64 / self.fs)).collect();
                self.position[j].splice(0..0, seg.iter().map(|s| s[0]));
                self.velocity[j].splice(0..0, seg.iter().map(|s| s[1]));
                self.acceleration[j].splice(0..0, seg.iter().map(|s| s[2]));
            }
            out.lead_in_s = t;
        }
        let last = self.len() - 1;
        if let Some(n) = duration(self.motion_at(last)) {
            let t = n as f64 / self.fs;
            for j in 0..self.position.len() {
                let (p0, v0, a0) = (
                    self.position[j][last],
                    self.velocity[j][last],
                    self.acceleration[j][last],
                );
                let rest = p0 + v0 * t / 2.0 + a0 * t * t / 12.0;
                let c = Quintic::between([p0, v0, a0], [rest, 0.0, 0.0], t);
                let seg: Vec<[f64; 3]> = (1..=n).map(|i| c.at(i as f64 / self.fs)).collect();
                self.position[j].extend(seg.iter().map(|s| s[0]));
                self.velocity[j].extend(seg.iter().map(|s| s[1]));
                self.acceleration[j].extend(seg.iter().map(|s| s[2]));
            }
            out.lead_out_s = t;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settling_brings_a_moving_ramp_to_rest_without_reversing() {
        let fs = 100.0;
        let ramp: Vec<f64> = (0..100).map(|i| 0.2 + 0.5 * i as f64 / fs).collect();
        let mut t = Trajectory::from_positions(vec!["a".into()], fs, vec![ramp]);
        assert!(!t.starts_and_ends_at_rest(1e-3, 1e-2));
        // 0.5 rad/s at 1.875 rad/s^2: 1.5 * 0.5 / 1.875 = 0.4 s each.
        let s = t.settle(&SettleParams {
            max_s: 1.0,
            acceleration: 1.875,
            jerk: 100.0,
            rest_velocity: 1e-3,
            rest_acceleration: 1e-2,
        });
        assert!((s.lead_in_s - 0.4).abs() < 1e-9, "{s:?}");
        assert!((s.lead_out_s - 0.4).abs() < 1e-9);
        assert_eq!(t.len(), 180);
        assert!(t.starts_and_ends_at_rest(1e-9, 1e-9));
        // Velocity keeps its sign: the joint never turns back.
        assert!(t.velocity[0].iter().all(|v| *v >= -1e-12));
        // The lead-out travels v T / 2 = 0.1 rad beyond the last ramp sample.
        let end = *t.position[0].last().unwrap();
        assert!((end - (0.2 + 0.5 * 0.99 + 0.1)).abs() < 1e-6, "{end}");
    }

    #[test]
    fn a_small_residual_gets_a_short_blend() {
        let fs = 1000.0;
        let x: Vec<f64> = (0..1000).map(|i| 0.3 + 0.002 * i as f64 / fs).collect();
        let mut t = Trajectory::from_positions(vec!["a".into()], fs, vec![x]);
        let s = t.settle(&SettleParams {
            max_s: 0.5,
            acceleration: 2.0,
            jerk: 20.0,
            rest_velocity: 1e-4,
            rest_acceleration: 1e-3,
        });
        assert_eq!(s.lead_out_s, MIN_SETTLE_S);
        assert!(t.starts_and_ends_at_rest(1e-9, 1e-6));
    }

    #[test]
    fn a_trajectory_at_rest_is_left_alone() {
        let fs = 100.0;
        let x: Vec<f64> = (0..=100)
            .map(|i| agree_model::spline::min_jerk(i as f64 / 100.0))
            .collect();
        let mut t = Trajectory::from_positions(vec!["a".into()], fs, vec![x]);
        let p = SettleParams {
            max_s: 0.5,
            acceleration: 2.0,
            jerk: 20.0,
            rest_velocity: 0.05,
            rest_acceleration: 1.0,
        };
        assert_eq!(t.settle(&p), Settling::default());
        assert_eq!(t.len(), 101);
    }
}
