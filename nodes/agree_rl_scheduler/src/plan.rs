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

/// What a plan achieved, checked on a 10x finer sampling of every segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanChecks {
    /// Hand to target at the end, m.
    pub final_error: f64,
    /// Where the policy alone left the hand, m (before the final approach).
    pub policy_final_error: f64,
    pub max_hand_speed: f64,
    pub max_joint_speed: f64,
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

pub fn plan(env: &ReachEnv, actor: &Mlp, target: &Target) -> Result<Plan, PlanError> {
    let p = env.params;
    let goal = Vector3::from(target.position);
    let mut s = env.reset(&env.profile.start_posture, goal);
    let mut points = vec![point(
        env,
        &goal,
        0.0,
        &s.q,
        &vec![0.0; s.q.len()],
        s.start_distance,
    )];
    let mut fine_speed: f64 = 0.0;
    loop {
        let prev_hand = s.hand;
        let action = agent::act(actor, &env.observe(&s));
        let step = env.step(&mut s, &action);
        fine_speed = fine_speed.max((s.hand - prev_hand).norm() / p.dt);
        points.push(point(
            env,
            &goal,
            s.steps as f64 * p.dt,
            &s.q,
            &s.joint_rates,
            s.start_distance,
        ));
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
    let policy_final_error = (goal - s.hand).norm();
    let margin = p.limit_margin_deg.to_radians();
    let q_goal = kin::inverse(env.model, env.profile, &goal, &s.q, margin, 1e-5)
        .ok_or(PlanError::NoPosture { id: target.id })?;
    let (approach, approach_speed) = final_approach(env, &s.q, &s.joint_rates, &q_goal)
        .ok_or(PlanError::NoApproach { id: target.id })?;
    fine_speed = fine_speed.max(approach_speed);
    let t0 = s.steps as f64 * p.dt;
    for (t, q, qd) in approach {
        points.push(point(env, &goal, t0 + t, &q, &qd, s.start_distance));
    }
    let last = points.last().expect("at least the start");
    let checks = PlanChecks {
        final_error: (Vector3::from(last.hand) - goal).norm(),
        policy_final_error,
        max_hand_speed: points
            .iter()
            .map(|x| x.hand_speed)
            .fold(fine_speed, f64::max),
        max_joint_speed: points
            .iter()
            .flat_map(|x| x.qd.iter().map(|v| v.abs()))
            .fold(0.0, f64::max),
        min_limit_margin: points
            .iter()
            .flat_map(|x| {
                x.q.iter()
                    .enumerate()
                    .map(|(i, &q)| (q - env.profile.min[i]).min(env.profile.max[i] - q))
            })
            .fold(f64::INFINITY, f64::min),
        duration: last.t,
        policy_steps: s.steps,
        ends_at_rest: last.qd.iter().all(|v| *v == 0.0),
    };
    let fail = |what: String| PlanError::Check {
        id: target.id,
        what,
    };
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

/// Quintic per joint from (q0, qd0, 0) to (q1, 0, 0), sampled at the control period; the
/// shortest duration (from 0.3 s in 0.1 s steps) whose hand speed, joint speed and posture stay
/// within the limits on a 10x finer grid. Returns the samples after t = 0 and the finest speed.
#[allow(clippy::type_complexity)]
fn final_approach(
    env: &ReachEnv,
    q0: &[f64],
    qd0: &[f64],
    q1: &[f64],
) -> Option<(Vec<(f64, Vec<f64>, Vec<f64>)>, f64)> {
    let p = env.params;
    let v_cap = p.speed_fraction * env.profile.max_hand_speed;
    let n = q0.len();
    for k in 0..40 {
        let duration = 0.3 + 0.1 * k as f64;
        let eval = |t: f64| -> (Vec<f64>, Vec<f64>) {
            let mut q = vec![0.0; n];
            let mut qd = vec![0.0; n];
            for i in 0..n {
                let (x, v) = quintic(q0[i], qd0[i], q1[i], duration, t);
                q[i] = x;
                qd[i] = v;
            }
            (q, qd)
        };
        let steps = (duration / p.dt).ceil() as usize;
        let fine = steps * 10;
        let mut ok = true;
        let mut peak: f64 = 0.0;
        let mut prev = env.model.hand_position(q0);
        for j in 1..=fine {
            let t = duration * j as f64 / fine as f64;
            let (q, qd) = eval(t);
            let hand = env.model.hand_position(&q);
            let speed = env
                .model
                .hand_speed(&q, &qd)
                .max((hand - prev).norm() / (duration / fine as f64));
            prev = hand;
            peak = peak.max(speed);
            if speed > v_cap
                || qd.iter().any(|v| v.abs() > p.max_joint_speed)
                || !env.profile.within_limits(&q, 0.0)
            {
                ok = false;
                break;
            }
        }
        if ok {
            let samples = (1..=steps)
                .map(|j| {
                    let t = (j as f64 * p.dt).min(duration);
                    let (q, mut qd) = eval(t);
                    if j == steps {
                        // The quintic ends with zero rate; make the last sample exactly so.
                        qd.iter_mut().for_each(|v| *v = 0.0);
                    }
                    (t, q, qd)
                })
                .collect();
            return Some((samples, peak));
        }
    }
    None
}

/// Position and velocity at `t` of the quintic with x(0) = a, x'(0) = v, x''(0) = 0,
/// x(T) = b, x'(T) = x''(T) = 0.
fn quintic(a: f64, v: f64, b: f64, duration: f64, t: f64) -> (f64, f64) {
    let tt = duration;
    let s = (t / tt).clamp(0.0, 1.0);
    let h = b - a;
    // x = a + v t + c3 t^3 + c4 t^4 + c5 t^5 with the end conditions solved for c3..c5.
    let c3 = (10.0 * h - 6.0 * v * tt) / tt.powi(3);
    let c4 = (-15.0 * h + 8.0 * v * tt) / tt.powi(4);
    let c5 = (6.0 * h - 3.0 * v * tt) / tt.powi(5);
    let t = s * tt;
    let x = a + v * t + c3 * t.powi(3) + c4 * t.powi(4) + c5 * t.powi(5);
    let xd = v + 3.0 * c3 * t * t + 4.0 * c4 * t.powi(3) + 5.0 * c5 * t.powi(4);
    (x, xd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_study, model, params, trained};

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
        let (x0, v0) = quintic(a, v, b, tt, 0.0);
        assert!((x0 - a).abs() < 1e-12 && (v0 - v).abs() < 1e-12);
        let (x1, v1) = quintic(a, v, b, tt, tt);
        assert!((x1 - b).abs() < 1e-12 && v1.abs() < 1e-12);
        // Zero end acceleration: the velocity is flat at T.
        let h = 1e-5;
        let (_, vh) = quintic(a, v, b, tt, tt - h);
        assert!(vh.abs() < 1e-6);
    }
}
