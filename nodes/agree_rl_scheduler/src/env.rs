//! The reaching task the agent learns (seed 000 §3.2, Fig. 2): the state is where the hand is
//! relative to the target, the action moves the device, the reward is Eq. 9.
//!
//! One step of `dt`:
//! - the action's first three components ask for a hand velocity (a unit cube scaled to
//!   `speed_fraction * V_m`, norm clipped), the fourth for a rate along the arm's redundant
//!   direction (the elbow swivel, which changes the posture but not the hand);
//! - the hand velocity may change by at most `max_hand_accel * dt` (a gradual start, no jolt);
//! - joint rates come from damped least squares; each is limited in speed and acceleration and
//!   braked so the joint stops `limit_margin_deg` inside the patient's range (the safety shield:
//!   the agent cannot command a posture past a limit, the reward still penalizes approaching it);
//! - the step is shortened if the hand would exceed the speed cap.
//!
//! The episode ends when the hand is within `capture_radius` of the target and slower than
//! `capture_speed`. Seed 000's reward has no terminal term, and alone it pays more for moving
//! on (R_s rises with speed) than for stopping at the target; so capture is an absorbing state
//! worth the largest per-step reward (1) for ever after: arriving early beats any motion.

use crate::kin;
use crate::profile::Profile;
use crate::reward::{self, Reward};
use agree_model::ArmModel;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvParams {
    /// Control period, s.
    pub dt: f64,
    /// Longest episode, steps, unless [`reach_time_slack`](Self::reach_time_slack) asks for
    /// more.
    pub max_steps: usize,
    /// An episode lasts at least this many times the shortest rest-to-rest reach to its target
    /// at the patient's speed cap (0: `max_steps` only). A slow patient's far targets need
    /// longer than `max_steps`: at V_m 0.13 m/s a 0.45 m reach takes 3.8 s at the cap, and
    /// training never ended, missing them in every episode. Absent from policy files written
    /// before it, which were trained with `max_steps` only.
    #[serde(default)]
    pub reach_time_slack: f64,
    /// m/s. For a speed cap below this, each step lasts `dt` x this / cap ([`ReachEnv::dt`]),
    /// so that a slow patient's reach takes the steps it takes at this speed (0: always `dt`).
    /// At `dt` a reach at 0.12 m/s took over 100 steps, the capture's value reached the start
    /// discounted to a tenth (gamma^steps), and a training learnt no arrival in 1500 episodes.
    /// Absent from policy files written before it.
    #[serde(default)]
    pub stretch_below_speed: f64,
    /// Fastest hand speed the agent may ask for, as a fraction of V_m.
    pub speed_fraction: f64,
    /// m/s^2.
    pub max_hand_accel: f64,
    /// Largest swivel rate, rad/s.
    pub max_swivel_rate: f64,
    /// Joint speed limit, rad/s (at most what the device lets a trajectory use).
    pub max_joint_speed: f64,
    /// Joint acceleration limit, rad/s^2 (at most what the device lets a trajectory use, with
    /// room for the played spline's smoothing of the steps' ramps).
    pub max_joint_accel: f64,
    /// Posture kept this far inside each limit, deg.
    pub limit_margin_deg: f64,
    /// m.
    pub capture_radius: f64,
    /// m/s.
    pub capture_speed: f64,
    /// Random start offset per joint in training, deg (robustness to where the arm really is).
    pub start_jitter_deg: f64,
}

impl EnvParams {
    /// Checks the values (also those read back from a policy file): inside the ranges
    /// `config/rl_scheduler.yaml` declares for `env`, and within what the device allows.
    pub fn check(&self, device: &agree_model::JointLimits) -> Result<(), (String, String)> {
        let bad = |f: &str, m: String| Err((format!("env.{f}"), m));
        crate::config::NODE_INFO
            .check_ranges_of("env", self, "the reaching task's parameters")
            .map_err(|e| match e {
                agree_runtime::ParamError::Invalid { name, message, .. } => (name, message),
                other => ("env".to_string(), other.to_string()),
            })?;
        let slowest = device
            .trajectory_velocity()
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        if self.max_joint_speed > slowest {
            return bad(
                "max_joint_speed",
                format!(
                    "{} rad/s is above the device's {slowest} rad/s",
                    self.max_joint_speed
                ),
            );
        }
        let weakest = device
            .trajectory_acceleration()
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        if self.max_joint_accel > weakest {
            return bad(
                "max_joint_accel",
                format!(
                    "{} rad/s^2 is above the device's {weakest} rad/s^2",
                    self.max_joint_accel
                ),
            );
        }
        Ok(())
    }
}

pub const STATE_DIM: usize = 18;
pub const ACTION_DIM: usize = 4;
/// Distance scale of the state, m (about the longest reach of a ladder).
const DISTANCE_SCALE: f64 = 0.3;
/// Scale of the fine error features, m: they resolve the last centimetres.
const FINE_SCALE: f64 = 0.03;

/// Where an episode is: posture, hand velocity, target, and the start distance (Eq. 8's max d).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvState {
    pub q: Vec<f64>,
    pub hand: Vector3<f64>,
    pub hand_velocity: Vector3<f64>,
    pub joint_rates: Vec<f64>,
    pub target: Vector3<f64>,
    pub start_distance: f64,
    pub steps: usize,
    /// The episode ends after this many steps ([`ReachEnv::step_budget`]).
    pub max_steps: usize,
}

/// Result of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub reward: Reward,
    /// Reward used for learning: Eq. 9, plus the absorbing value at capture, times (1 - gamma).
    pub learning_reward: f64,
    pub captured: bool,
    /// The episode ran out of steps (not a terminal state: the critic bootstraps).
    pub truncated: bool,
}

pub struct ReachEnv<'a> {
    pub model: &'a ArmModel,
    pub profile: &'a Profile,
    pub params: &'a EnvParams,
    pub gamma: f64,
}

impl ReachEnv<'_> {
    /// The fastest hand speed the agent may ask for, m/s: what one unit of the action's hand
    /// components stands for.
    pub fn hand_speed_cap(&self) -> f64 {
        self.params.speed_fraction * self.profile.max_hand_speed
    }

    pub fn reset(&self, start: &[f64], target: Vector3<f64>) -> EnvState {
        let q = start.to_vec();
        let hand = self.model.hand_position(&q);
        let start_distance = (target - hand).norm();
        EnvState {
            start_distance,
            max_steps: self.step_budget(start_distance),
            joint_rates: vec![0.0; q.len()],
            q,
            hand,
            hand_velocity: Vector3::zeros(),
            target,
            steps: 0,
        }
    }

    /// The control period, s: `dt`, longer for a speed cap below `stretch_below_speed`.
    pub fn dt(&self) -> f64 {
        let (p, cap) = (self.params, self.hand_speed_cap());
        if cap < p.stretch_below_speed {
            p.dt * p.stretch_below_speed / cap
        } else {
            p.dt
        }
    }

    /// Steps an episode over `distance` may take: `max_steps`, or `reach_time_slack` times the
    /// shortest rest-to-rest reach at the speed cap under the hand's acceleration bound, if
    /// longer.
    pub fn step_budget(&self, distance: f64) -> usize {
        let p = self.params;
        let (cap, accel) = (self.hand_speed_cap(), p.max_hand_accel);
        // Accelerate to the cap, cruise, brake; or, short of the cap, accelerate half way.
        let shortest = if distance * accel >= cap * cap {
            distance / cap + cap / accel
        } else {
            2.0 * (distance / accel).sqrt()
        };
        let needed = (p.reach_time_slack * shortest / self.dt()).ceil();
        // The range check bounds the slack, so `needed` is finite and small.
        p.max_steps.max(needed as usize)
    }

    /// The agent's view: error to the target (coarse and fine), hand velocity, posture in range,
    /// the episode's start distance, joint rates.
    pub fn observe(&self, s: &EnvState) -> [f64; STATE_DIM] {
        let e = s.target - s.hand;
        let v = s.hand_velocity / self.profile.max_hand_speed;
        let mut o = [0.0; STATE_DIM];
        for k in 0..3 {
            o[k] = e[k] / DISTANCE_SCALE;
            o[3 + k] = (e[k] / FINE_SCALE).tanh();
            o[6 + k] = v[k];
        }
        for i in 0..4 {
            let (lo, hi) = (self.profile.min[i], self.profile.max[i]);
            o[9 + i] = 2.0 * (s.q[i] - lo) / (hi - lo) - 1.0;
        }
        // Eq. 8 normalizes by the start distance: the reward depends on it, so the state holds it.
        o[13] = s.start_distance / DISTANCE_SCALE;
        // The joints' rates carry over between steps (bounded acceleration): part of the state.
        for i in 0..4 {
            o[14 + i] = s.joint_rates[i] / self.params.max_joint_speed;
        }
        o
    }

    pub fn step(&self, s: &mut EnvState, action: &[f64]) -> Step {
        let p = self.params;
        let v_cap = self.hand_speed_cap();
        let mut ask = Vector3::new(action[0], action[1], action[2]);
        if ask.norm() > 1.0 {
            ask /= ask.norm();
        }
        let ask = ask * v_cap;
        let mut dv = ask - s.hand_velocity;
        let dv_max = p.max_hand_accel * self.dt();
        if dv.norm() > dv_max {
            dv *= dv_max / dv.norm();
        }
        let v = s.hand_velocity + dv;
        let j = self.model.hand_jacobian(&s.q);
        let swivel = action[3].clamp(-1.0, 1.0) * p.max_swivel_rate;
        // A joint the shield brakes at its band's edge no longer moves as the hand asks: the
        // other joints are solved again for the rest of the hand velocity with its rate fixed
        // (the clamping loop of limit-aware inverse kinematics), so the hand still goes where
        // it is asked when the remaining joints can take it there. Without it, the hand slid
        // off to the side of a target whose way passed a limit, and the policy never
        // reached targets near two limits.
        let mut fixed: [Option<f64>; 4] = [None; 4];
        let mut rates = vec![0.0; 4];
        for _ in 0..4 {
            let qd = if fixed.iter().all(Option::is_none) {
                kin::dls_rates(&j, &v, 0.02) + kin::null_direction(&j) * swivel
            } else {
                kin::dls_rates_with_fixed(&j, &v, &fixed, 0.02)
            };
            let mut braked_more = false;
            for i in 0..4 {
                let (w, braked) = self.shield(s, i, qd[i]);
                rates[i] = w;
                if braked && fixed[i].is_none() {
                    fixed[i] = Some(w);
                    braked_more = true;
                }
            }
            if !braked_more {
                break;
            }
        }
        let (dt, margin) = (self.dt(), p.limit_margin_deg.to_radians());
        let step_to = |k: f64| -> Vec<f64> {
            (0..4)
                .map(|i| s.q[i] + 0.5 * (s.joint_rates[i] + k * rates[i]) * dt)
                .collect()
        };
        // The hand stays under the cap over the step (mean) and at its end (the new rates at the
        // new posture, where the Jacobian has turned): lower the new rates in small steps until
        // it does (small, so the acceleration bound still nearly holds).
        let too_fast = |k: f64| {
            let q = step_to(k);
            let hand = self.model.hand_position(&q);
            let w: Vec<f64> = rates.iter().map(|r| r * k).collect();
            (hand - s.hand).norm() / dt > v_cap || self.model.hand_speed(&q, &w) > v_cap
        };
        let mut k: f64 = 1.0;
        while k > 0.0 && too_fast(k) {
            k = (k - 0.05).max(0.0);
        }
        let mut q_next = step_to(k);
        for r in rates.iter_mut() {
            *r *= k;
        }
        for i in 0..4 {
            // Last guard; the braking above keeps the joint inside already.
            let lo = (self.profile.min[i] + margin).min(s.q[i]);
            let hi = (self.profile.max[i] - margin).max(s.q[i]);
            q_next[i] = q_next[i].clamp(lo, hi);
        }
        let hand = self.model.hand_position(&q_next);
        s.hand_velocity = (hand - s.hand) / dt;
        s.joint_rates = rates;
        s.q = q_next;
        s.hand = hand;
        s.steps += 1;
        let d = (s.target - s.hand).norm();
        let speed = s.hand_velocity.norm();
        let r = self.reward(&s.q, speed, d, s.start_distance);
        let captured = d < p.capture_radius && speed < p.capture_speed;
        // Scaled by (1 - gamma) so values stay within about [-1, 1] for the critic.
        let learning_reward = if captured {
            (1.0 - self.gamma) * r.total + self.gamma
        } else {
            (1.0 - self.gamma) * r.total
        };
        Step {
            reward: r,
            learning_reward,
            captured,
            truncated: !captured && s.steps >= s.max_steps,
        }
    }

    /// Joint `i`'s rate for this step from the asked `qd`: within the speed and acceleration
    /// limits, and braked so the joint can always stop at its band's edge (`limit_margin_deg`
    /// inside the range). Also whether the braking changed it.
    fn shield(&self, s: &EnvState, i: usize, qd: f64) -> (f64, bool) {
        let p = self.params;
        let margin = p.limit_margin_deg.to_radians();
        let (a_max, dt) = (p.max_joint_accel, self.dt());
        // The band the joint may move in; a start inside the margin is not snapped out of it.
        let lo = (self.profile.min[i] + margin).min(s.q[i]);
        let hi = (self.profile.max[i] - margin).max(s.q[i]);
        // Each joint's rate changes linearly over the step (bounded acceleration), so the step
        // moves it by the mean of the old and new rate: the positions and rates stay consistent
        // for a player interpolating between them.
        let prev = s.joint_rates[i];
        let w = qd
            .clamp(-p.max_joint_speed, p.max_joint_speed)
            .clamp(prev - a_max * dt, prev + a_max * dt);
        // Brake so the joint can always stop at the band's edge: after this step (moving
        // (prev + w) dt / 2) it must still be able to stop from w at a_max. The fastest
        // such w solves w^2 / (2 a) + w dt / 2 + prev dt / 2 = room.
        let fastest = |room: f64, prev: f64| {
            let (qa, qb, qc) = (0.5 / a_max, 0.5 * dt, 0.5 * prev * dt - room);
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                (-qb + disc.sqrt()) / (2.0 * qa)
            } else {
                f64::NEG_INFINITY
            }
        };
        let (up, down) = (hi - s.q[i], s.q[i] - lo);
        // Braking wins over the other limits except the acceleration bound.
        let braked = w
            .min(fastest(up, prev).max(prev - a_max * dt))
            .max((-fastest(down, -prev)).min(prev + a_max * dt));
        (braked, braked != w)
    }

    /// Eq. 9 at a posture, hand speed and distance.
    pub fn reward(&self, q: &[f64], speed: f64, d: f64, d_max: f64) -> Reward {
        let azimuth = self.profile.azimuth_rewards(q);
        let mean_a = azimuth.iter().sum::<f64>() / azimuth.len() as f64;
        let r_s = reward::speed(
            speed,
            self.profile.max_hand_speed,
            self.profile.healthy_hand_speed,
        );
        let r_p = reward::position(d, d_max);
        Reward {
            total: (mean_a + r_s + r_p) / 3.0,
            azimuth,
            speed: r_s,
            position: r_p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_study, model};

    /// The case study's reaching task with the default parameters.
    fn case_env<'a>(m: &'a ArmModel, p: &'a Profile, params: &'a EnvParams) -> ReachEnv<'a> {
        ReachEnv {
            model: m,
            profile: p,
            params,
            gamma: 0.98,
        }
    }

    #[test]
    fn the_shield_keeps_speed_acceleration_and_range_whatever_the_action() {
        let (m, p, params) = (model(), case_study(), crate::testing::params().env);
        let env = case_env(&m, &p, &params);
        let target = m.hand_position(&p.limiting_posture);
        let mut s = env.reset(&p.start_posture, target);
        let v_cap = params.speed_fraction * p.max_hand_speed;
        let mut prev_v = Vector3::zeros();
        let mut prev_rates = vec![0.0; 4];
        // Full speed upward and full swivel: the arm runs into its limits.
        for k in 0..200 {
            env.step(&mut s, &[0.0, 0.0, 1.0, 1.0]);
            assert!(s.hand_velocity.norm() <= v_cap + 1e-9);
            assert!(p.within_limits(&s.q, 0.0), "{:?}", s.q);
            assert!(s
                .joint_rates
                .iter()
                .all(|r| r.abs() <= params.max_joint_speed + 1e-9));
            // The hand's acceleration bound holds in free motion; the joints' always (braking
            // at a limit included).
            let dv = (s.hand_velocity - prev_v).norm() / params.dt;
            if k < 5 {
                assert!(dv <= params.max_hand_accel + 1e-6, "step {k}: {dv} m/s^2");
            }
            for i in 0..4 {
                let a = (s.joint_rates[i] - prev_rates[i]).abs() / params.dt;
                assert!(
                    a <= params.max_joint_accel + 1e-6,
                    "step {k}, joint {i}: {a} rad/s^2"
                );
            }
            prev_rates = s.joint_rates.clone();
            prev_v = s.hand_velocity;
        }
    }

    #[test]
    fn at_a_limit_the_other_joints_still_move_the_hand_as_asked() {
        let (m, p, params) = (model(), case_study(), crate::testing::params().env);
        let env = case_env(&m, &p, &params);
        // Rotation at its band's lower edge, the rest mid-range.
        let band_edge = p.min[2] + params.limit_margin_deg.to_radians();
        let q = vec![-0.3, -0.9, band_edge, 1.0];
        // The hand velocity that rotating further inward would give: the three other joints can
        // give it too.
        let j = m.hand_jacobian(&q);
        let asked = Vector3::new(-j[(0, 2)], -j[(1, 2)], -j[(2, 2)]).normalize() * 0.05;
        let mut s = env.reset(&q, Vector3::zeros());
        let start = s.hand;
        let a = asked / env.hand_speed_cap();
        for _ in 0..6 {
            env.step(&mut s, &[a.x, a.y, a.z, 0.0]);
            assert!(s.q[2] >= band_edge - 1e-12, "{}", s.q[2]);
        }
        let moved = s.hand - start;
        assert!(
            moved.normalize().dot(&asked.normalize()) > 0.99,
            "moved {moved:?}, asked {asked:?}"
        );
        // Six steps of 50 ms toward 0.05 m/s, from rest under the acceleration bound.
        assert!(moved.norm() > 0.6 * 0.05 * 0.3, "{}", moved.norm());
    }

    /// The case study keeps `dt` and `max_steps` (its figures unchanged). A slow patient's
    /// steps are longer, so a far reach takes the steps it takes at `stretch_below_speed`; with
    /// the stretch off, the far reach gets twice its shortest time at the cap instead.
    #[test]
    fn a_slow_patients_reach_takes_the_steps_of_a_faster_one() {
        let (m, mut p, mut params) = (model(), case_study(), crate::testing::params().env);
        assert_eq!((params.max_steps, params.dt), (80, 0.05));
        let env = case_env(&m, &p, &params);
        assert_eq!((env.dt(), env.step_budget(0.45)), (0.05, 80));
        p.max_hand_speed = 0.133;
        let cap = 0.9 * 0.133;
        let slow = case_env(&m, &p, &params);
        assert!(
            (slow.dt() - 0.05 * 0.4 / cap).abs() < 1e-12,
            "{}",
            slow.dt()
        );
        assert_eq!(slow.step_budget(0.45), 80);
        params.stretch_below_speed = 0.0;
        let unstretched = case_env(&m, &p, &params);
        let shortest = 0.45 / cap + cap / params.max_hand_accel;
        assert!((3.8..3.9).contains(&shortest), "{shortest}");
        assert_eq!(
            unstretched.step_budget(0.45),
            (2.0 * shortest / 0.05).ceil() as usize
        );
        assert_eq!(unstretched.step_budget(0.1), 80);
        let s = unstretched.reset(&p.start_posture, m.hand_position(&p.limiting_posture));
        assert_eq!(s.max_steps, unstretched.step_budget(s.start_distance));
    }

    #[test]
    fn a_proportional_controller_captures_and_is_paid_the_absorbing_value() {
        let (m, p, params) = (model(), case_study(), crate::testing::params().env);
        let env = case_env(&m, &p, &params);
        let target = m.hand_position(&p.limiting_posture);
        let mut s = env.reset(&p.start_posture, target);
        let mut last = None;
        for _ in 0..params.max_steps {
            let e = (s.target - s.hand) * 4.0;
            let step = env.step(&mut s, &[e.x, e.y, e.z, 0.0]);
            if step.captured || step.truncated {
                last = Some(step);
                break;
            }
        }
        let step = last.unwrap();
        assert!(step.captured, "{:?}", s.hand - s.target);
        assert!(step.learning_reward > 0.98);
    }
}
