//! Planning with a trained policy: a greedy rollout from the start posture until the target is
//! reached, then a quintic final approach that stops on the target (seed 000 §3.2: "a gradual
//! stop at the end"), and the checks every planned trajectory must pass before anyone plays it.

use crate::agent;
use crate::env::ReachEnv;
use crate::kin;
use crate::lattice::{Ladder, Target};
use crate::nn::Mlp;
use crate::reward::Reward;
use nalgebra::Vector3;
use serde::Serialize;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannedPoint {
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub hand: [f64; 3],
    pub hand_speed: f64,
    #[serde(skip)]
    pub reward: Reward,
}

/// What a plan achieved, measured on the trajectory a player interpolates from its points (cubic
/// Hermite through positions and velocities, 10 samples per interval), not only at the points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanChecks {
    /// Hand to target at the end, m.
    pub final_error: f64,
    /// Where the policy alone left the hand, m (before the final approach).
    pub policy_final_error: f64,
    pub max_hand_speed: f64,
    pub max_joint_speed: f64,
    pub max_joint_accel: f64,
    /// Smallest distance of any joint to its limit over the trajectory, rad (> 0: inside).
    pub min_limit_margin: f64,
    pub duration: f64,
    pub policy_steps: usize,
    pub ends_at_rest: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub target: Target,
    pub points: Vec<PlannedPoint>,
    pub checks: PlanChecks,
}

#[derive(Debug, Error, PartialEq)]
pub enum PlanError {
    #[error(
        "target {id}: the policy did not reach it in {steps} steps (left {distance:.3} m away)"
    )]
    NotReached {
        id: u32,
        steps: usize,
        distance: f64,
    },
    #[error("target {id}: no posture inside the range puts the hand on it")]
    NoPosture { id: u32 },
    #[error("target {id}: the final approach cannot stay within the limits")]
    NoApproach { id: u32 },
    #[error("target {id}: {what}")]
    Check { id: u32, what: String },
}

/// Largest hand to target distance at the end of a plan, m.
pub const END_TOLERANCE: f64 = 0.01;
/// Interpolated samples per interval of the checks.
const CHECK_SUBSTEPS: usize = 10;

pub fn plan(env: &ReachEnv, actor: &Mlp, target: &Target) -> Result<Plan, PlanError> {
    let p = env.params;
    let goal = Vector3::from(target.position);
    let mut s = env.reset(&env.profile.start_posture, goal);
    // Positions and the rates the environment ramps between them (linear within a step): the
    // cubic a player interpolates through them has exactly the ramp's acceleration.
    let mut qs = vec![s.q.clone()];
    let mut qds = vec![s.joint_rates.clone()];
    loop {
        let action = agent::act(actor, &env.observe(&s));
        let step = env.step(&mut s, &action);
        qs.push(s.q.clone());
        qds.push(s.joint_rates.clone());
        if step.captured {
            break;
        }
        if step.truncated {
            return Err(PlanError::NotReached {
                id: target.id,
                steps: s.steps,
                distance: (goal - s.hand).norm(),
            });
        }
    }
    let n = qs.len();
    let policy_final_error = (goal - s.hand).norm();
    let margin = p.limit_margin_deg.to_radians();
    let q_goal = kin::inverse(env.model, env.profile, &goal, &s.q, margin, 1e-5)
        .ok_or(PlanError::NoPosture { id: target.id })?;
    let approach = final_approach(env, &s.q, &s.joint_rates, &q_goal)
        .ok_or(PlanError::NoApproach { id: target.id })?;
    let mut points: Vec<PlannedPoint> = (0..n)
        .map(|k| {
            point(
                env,
                &goal,
                k as f64 * p.dt,
                &qs[k],
                &qds[k],
                s.start_distance,
            )
        })
        .collect();
    let t0 = (n - 1) as f64 * p.dt;
    for (t, q, qd) in approach {
        points.push(point(env, &goal, t0 + t, &q, &qd, s.start_distance));
    }
    let dense = dense_check(env, &points);
    let last = points.last().expect("at least the start");
    let checks = PlanChecks {
        final_error: (Vector3::from(last.hand) - goal).norm(),
        policy_final_error,
        max_hand_speed: dense.max_hand_speed,
        max_joint_speed: dense.max_joint_speed,
        max_joint_accel: dense.max_joint_accel,
        min_limit_margin: dense.min_limit_margin,
        duration: last.t,
        policy_steps: s.steps,
        ends_at_rest: last.qd.iter().all(|v| *v == 0.0),
    };
    let fail = |what: String| PlanError::Check {
        id: target.id,
        what,
    };
    let device = &env.model.limits;
    if checks.final_error > END_TOLERANCE {
        return Err(fail(format!(
            "ends {:.4} m from the target",
            checks.final_error
        )));
    }
    if checks.max_hand_speed > env.profile.max_hand_speed {
        return Err(fail(format!(
            "hand speed {:.3} m/s above V_m {:.3} m/s",
            checks.max_hand_speed, env.profile.max_hand_speed
        )));
    }
    if checks.min_limit_margin < 0.0 {
        return Err(fail(format!(
            "a joint passes its limit by {:.2} deg",
            -checks.min_limit_margin.to_degrees()
        )));
    }
    if dense.speed_over_device {
        return Err(fail(format!(
            "joint speed {:.2} rad/s above the device's limit",
            checks.max_joint_speed
        )));
    }
    if dense.accel_over_device {
        return Err(fail(format!(
            "joint acceleration {:.1} rad/s^2 above the device's {:?}",
            checks.max_joint_accel, device.max_acceleration
        )));
    }
    if !checks.ends_at_rest {
        return Err(fail("does not end at rest".into()));
    }
    Ok(Plan {
        target: target.clone(),
        points,
        checks,
    })
}

/// Plans every target of a ladder, in its order.
pub fn plan_ladder(env: &ReachEnv, actor: &Mlp, ladder: &Ladder) -> Vec<Result<Plan, PlanError>> {
    ladder.targets.iter().map(|t| plan(env, actor, t)).collect()
}

/// Figures over the plans of a ladder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanSummary {
    pub targets: usize,
    pub planned: usize,
    pub max_final_error: f64,
    pub max_policy_final_error: f64,
    pub max_hand_speed: f64,
    pub max_joint_speed: f64,
    pub max_joint_accel: f64,
    pub min_limit_margin: f64,
    pub all_end_at_rest: bool,
    pub mean_duration: f64,
}

pub fn summarize(plans: &[Result<Plan, PlanError>]) -> PlanSummary {
    let ok: Vec<&PlanChecks> = plans.iter().flatten().map(|p| &p.checks).collect();
    let max = |f: fn(&PlanChecks) -> f64| ok.iter().map(|c| f(c)).fold(0.0, f64::max);
    PlanSummary {
        targets: plans.len(),
        planned: ok.len(),
        max_final_error: max(|c| c.final_error),
        max_policy_final_error: max(|c| c.policy_final_error),
        max_hand_speed: max(|c| c.max_hand_speed),
        max_joint_speed: max(|c| c.max_joint_speed),
        max_joint_accel: max(|c| c.max_joint_accel),
        min_limit_margin: ok
            .iter()
            .map(|c| c.min_limit_margin)
            .fold(f64::INFINITY, f64::min),
        all_end_at_rest: ok.iter().all(|c| c.ends_at_rest),
        mean_duration: ok.iter().map(|c| c.duration).sum::<f64>() / ok.len().max(1) as f64,
    }
}

fn point(
    env: &ReachEnv,
    goal: &Vector3<f64>,
    t: f64,
    q: &[f64],
    qd: &[f64],
    d_max: f64,
) -> PlannedPoint {
    let hand = env.model.hand_position(q);
    let hand_speed = env.model.hand_speed(q, qd);
    let d = (goal - hand).norm();
    PlannedPoint {
        t,
        q: q.to_vec(),
        qd: qd.to_vec(),
        hand: [hand.x, hand.y, hand.z],
        hand_speed,
        reward: env.reward(q, hand_speed, d, d_max),
    }
}

struct Dense {
    max_hand_speed: f64,
    max_joint_speed: f64,
    max_joint_accel: f64,
    min_limit_margin: f64,
    speed_over_device: bool,
    accel_over_device: bool,
}

/// The trajectory between its points as a player interpolates it (cubic Hermite per joint),
/// sampled `CHECK_SUBSTEPS` times per interval: hand speed from the Jacobian and from the hand's
/// displacement, joint speed and acceleration, distance to the patient's limits.
fn dense_check(env: &ReachEnv, points: &[PlannedPoint]) -> Dense {
    let device = &env.model.limits;
    let mut d = Dense {
        max_hand_speed: 0.0,
        max_joint_speed: 0.0,
        max_joint_accel: 0.0,
        min_limit_margin: f64::INFINITY,
        speed_over_device: false,
        accel_over_device: false,
    };
    let mut prev_hand = Vector3::from(points[0].hand);
    for w in points.windows(2) {
        let h = w[1].t - w[0].t;
        if h <= 0.0 {
            d.accel_over_device = true;
            continue;
        }
        for k in 0..=CHECK_SUBSTEPS {
            let u = k as f64 / CHECK_SUBSTEPS as f64;
            let mut q = [0.0; 4];
            let mut qd = [0.0; 4];
            for i in 0..4 {
                let (x, v, a) = hermite(w[0].q[i], w[0].qd[i], w[1].q[i], w[1].qd[i], h, u);
                q[i] = x;
                qd[i] = v;
                d.max_joint_speed = d.max_joint_speed.max(v.abs());
                d.max_joint_accel = d.max_joint_accel.max(a.abs());
                d.speed_over_device |= v.abs() > device.max_velocity[i];
                d.accel_over_device |= a.abs() > device.max_acceleration[i];
                let margin = (x - env.profile.min[i]).min(env.profile.max[i] - x);
                d.min_limit_margin = d.min_limit_margin.min(margin);
            }
            let hand = env.model.hand_position(&q);
            let moved = if k > 0 {
                (hand - prev_hand).norm() / (h / CHECK_SUBSTEPS as f64)
            } else {
                0.0
            };
            prev_hand = hand;
            d.max_hand_speed = d
                .max_hand_speed
                .max(env.model.hand_speed(&q, &qd))
                .max(moved);
        }
    }
    d
}

/// Cubic Hermite on [0, h] at u = t / h: position, velocity, acceleration.
fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, h: f64, u: f64) -> (f64, f64, f64) {
    let (u2, u3) = (u * u, u * u * u);
    let x = (2.0 * u3 - 3.0 * u2 + 1.0) * p0
        + (u3 - 2.0 * u2 + u) * h * v0
        + (-2.0 * u3 + 3.0 * u2) * p1
        + (u3 - u2) * h * v1;
    let v = (6.0 * u2 - 6.0 * u) / h * p0
        + (3.0 * u2 - 4.0 * u + 1.0) * v0
        + (-6.0 * u2 + 6.0 * u) / h * p1
        + (3.0 * u2 - 2.0 * u) * v1;
    let a = (12.0 * u - 6.0) / (h * h) * p0
        + (6.0 * u - 4.0) / h * v0
        + (-12.0 * u + 6.0) / (h * h) * p1
        + (6.0 * u - 2.0) / h * v1;
    (x, v, a)
}

/// Quintic per joint from (q0, qd0, 0) to (q1, 0, 0) over a whole number of control periods:
/// the shortest (from 0.3 s) whose hand speed, joint speed, joint acceleration and posture stay
/// within the limits on a 10x finer grid. Returns the samples after t = 0.
#[allow(clippy::type_complexity)]
fn final_approach(
    env: &ReachEnv,
    q0: &[f64],
    qd0: &[f64],
    q1: &[f64],
) -> Option<Vec<(f64, Vec<f64>, Vec<f64>)>> {
    let p = env.params;
    let v_cap = p.speed_fraction * env.profile.max_hand_speed;
    let n = q0.len();
    let first = (0.3 / p.dt).ceil() as usize;
    let last = (3.0 / p.dt).ceil() as usize;
    for steps in first..=last {
        let duration = steps as f64 * p.dt;
        let eval = |t: f64| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
            let mut out = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for i in 0..n {
                let (x, v, a) = quintic(q0[i], qd0[i], q1[i], duration, t);
                out.0[i] = x;
                out.1[i] = v;
                out.2[i] = a;
            }
            out
        };
        let fine = steps * CHECK_SUBSTEPS;
        let ok = (1..=fine).all(|j| {
            let (q, qd, qdd) = eval(duration * j as f64 / fine as f64);
            env.model.hand_speed(&q, &qd) <= v_cap
                && qd.iter().all(|v| v.abs() <= p.max_joint_speed)
                && qdd.iter().all(|a| a.abs() <= p.max_joint_accel)
                && env.profile.within_limits(&q, 0.0)
        });
        if ok {
            return Some(
                (1..=steps)
                    .map(|j| {
                        let t = j as f64 * p.dt;
                        let (q, mut qd, _) = eval(t);
                        if j == steps {
                            // The quintic's end rate is zero up to rounding: make it exactly so,
                            // and only then.
                            qd.iter_mut()
                                .filter(|v| v.abs() < 1e-9)
                                .for_each(|v| *v = 0.0);
                        }
                        (t, q, qd)
                    })
                    .collect(),
            );
        }
    }
    None
}

/// Position, velocity and acceleration at `t` of the quintic with x(0) = a, x'(0) = v,
/// x''(0) = 0, x(T) = b, x'(T) = x''(T) = 0.
fn quintic(a: f64, v: f64, b: f64, duration: f64, t: f64) -> (f64, f64, f64) {
    let tt = duration;
    let t = t.clamp(0.0, tt);
    let h = b - a;
    // x = a + v t + c3 t^3 + c4 t^4 + c5 t^5 with the end conditions solved for c3..c5.
    let c3 = (10.0 * h - 6.0 * v * tt) / tt.powi(3);
    let c4 = (-15.0 * h + 8.0 * v * tt) / tt.powi(4);
    let c5 = (6.0 * h - 3.0 * v * tt) / tt.powi(5);
    let x = a + v * t + c3 * t.powi(3) + c4 * t.powi(4) + c5 * t.powi(5);
    let xd = v + 3.0 * c3 * t * t + 4.0 * c4 * t.powi(3) + 5.0 * c5 * t.powi(4);
    let xdd = 6.0 * c3 * t + 12.0 * c4 * t * t + 20.0 * c5 * t.powi(3);
    (x, xd, xdd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{effective_case_study as case_study, model, params, trained};

    #[test]
    fn every_case_study_plan_is_safe_reaches_and_rests() {
        let (m, p, sp) = (model(), case_study(), params());
        let (actor, env_params) = trained();
        let ladder = Ladder::build(&m, &p, &sp.lattice);
        let env = ReachEnv {
            model: &m,
            profile: &p,
            params: env_params,
            gamma: 0.98,
        };
        let plans = plan_ladder(&env, actor, &ladder);
        assert_eq!(plans.len(), ladder.targets.len());
        for r in &plans {
            let plan = r.as_ref().unwrap();
            let first = &plan.points[0];
            assert_eq!(first.q, p.start_posture);
            assert!(first.qd.iter().all(|v| *v == 0.0));
            for w in plan.points.windows(2) {
                assert!(w[1].t > w[0].t);
            }
            for x in &plan.points {
                assert!(p.within_limits(&x.q, 0.0), "target {}", plan.target.id);
                assert!(x.hand_speed <= p.max_hand_speed);
                assert!(x.reward.total <= 1.0);
            }
            let c = &plan.checks;
            assert!(c.final_error <= END_TOLERANCE && c.ends_at_rest && c.min_limit_margin > 0.0);
            assert!(c.max_hand_speed <= p.max_hand_speed);
            // The final approach covers only what the capture radius leaves.
            assert!(c.policy_final_error <= env_params.capture_radius);
            let last = plan.points.last().unwrap();
            assert!((last.reward.position - 1.0).abs() < 1e-3);
        }
        let s = summarize(&plans);
        assert_eq!(s.planned, s.targets);
    }

    #[test]
    fn a_policy_that_does_not_move_is_reported_not_planned() {
        let (m, p, sp) = (model(), case_study(), params());
        let ladder = Ladder::build(&m, &p, &sp.lattice);
        let (actor, env_params) = trained();
        let mut still = actor.clone();
        for l in &mut still.layers {
            l.w.fill(0.0);
            l.b.fill(0.0);
        }
        let env = ReachEnv {
            model: &m,
            profile: &p,
            params: env_params,
            gamma: 0.98,
        };
        let e = plan(&env, &still, &ladder.targets[0]).unwrap_err();
        assert!(matches!(e, PlanError::NotReached { .. }), "{e}");
    }

    #[test]
    fn the_quintic_meets_its_end_conditions() {
        let (a, v, b, tt) = (0.2, 0.3, -0.1, 0.7);
        let (x0, v0, a0) = quintic(a, v, b, tt, 0.0);
        assert!((x0 - a).abs() < 1e-12 && (v0 - v).abs() < 1e-12 && a0.abs() < 1e-12);
        let (x1, v1, a1) = quintic(a, v, b, tt, tt);
        assert!((x1 - b).abs() < 1e-12 && v1.abs() < 1e-12 && a1.abs() < 1e-9);
        // The derivatives are those of the position.
        let h = 1e-6;
        let (xp, vp, _) = quintic(a, v, b, tt, 0.3 + h);
        let (xm, vm, _) = quintic(a, v, b, tt, 0.3 - h);
        let (_, vc, ac) = quintic(a, v, b, tt, 0.3);
        assert!(((xp - xm) / (2.0 * h) - vc).abs() < 1e-6);
        assert!(((vp - vm) / (2.0 * h) - ac).abs() < 1e-5);
    }

    #[test]
    fn the_hermite_interpolant_meets_its_points_and_derivatives() {
        let (p0, v0, p1, v1, h) = (0.1, -0.4, 0.3, 0.8, 0.05);
        let (x, v, _) = hermite(p0, v0, p1, v1, h, 0.0);
        assert!((x - p0).abs() < 1e-15 && (v - v0).abs() < 1e-12);
        let (x, v, _) = hermite(p0, v0, p1, v1, h, 1.0);
        assert!((x - p1).abs() < 1e-15 && (v - v1).abs() < 1e-12);
        let du = 1e-6;
        let (xp, vp, _) = hermite(p0, v0, p1, v1, h, 0.4 + du);
        let (xm, vm, _) = hermite(p0, v0, p1, v1, h, 0.4 - du);
        let (_, vc, ac) = hermite(p0, v0, p1, v1, h, 0.4);
        assert!(((xp - xm) / (2.0 * du * h) - vc).abs() < 1e-6);
        assert!(((vp - vm) / (2.0 * du * h) - ac).abs() < 1e-3);
    }
}
