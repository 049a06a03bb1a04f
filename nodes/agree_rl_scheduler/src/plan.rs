//! Planning with a trained policy: a greedy rollout from the start posture until the target is
//! reached, then a quintic final approach that stops on the target (seed 000 §3.2: "a gradual
//! stop at the end"), and the checks every planned trajectory must pass before anyone plays it.

use crate::agent;
use crate::env::ReachEnv;
use crate::kin;
use crate::lattice::{Ladder, Target};
use crate::nn::Mlp;
use crate::reward::Reward;
use agree_model::spline::{check, Envelope, Quintic, Spline};
use agree_msgs::builtin_interfaces::msg::Duration as RosDuration;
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

/// What a plan achieved, measured on the spline the player plays through its points (the shared
/// `agree_model::spline`, checked at 1 kHz), not only at the points.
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
    /// > 1 when the plan was slowed down by this factor to fit the limits as played.
    pub slowed_by: f64,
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
/// Largest slowdown a plan gets to fit the limits as played; beyond it the plan is refused.
const MAX_SLOWDOWN: f64 = 1.25;
/// Samples per control period of the final approach's search.
const APPROACH_SUBSTEPS: usize = 10;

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
    // From where the policy left the arm; else from the target's own posture (the lattice's,
    // inside the range), where the search from the arm's posture stalls against a limit.
    let q_goal = kin::inverse(env.model, env.profile, &goal, &s.q, margin, 1e-5)
        .or_else(|| kin::inverse(env.model, env.profile, &goal, &target.posture, margin, 1e-5))
        .ok_or(PlanError::NoPosture { id: target.id })?;
    let approach = final_approach(env, &s.q, &s.joint_rates, &q_goal)
        .ok_or(PlanError::NoApproach { id: target.id })?;
    let mut points: Vec<PlannedPoint> = (0..n)
        .map(|k| {
            point(
                env,
                &goal,
                k as f64 * env.dt(),
                &qs[k],
                &qds[k],
                s.start_distance,
            )
        })
        .collect();
    let t0 = (n - 1) as f64 * env.dt();
    for (t, q, qd) in approach {
        points.push(point(env, &goal, t0 + t, &q, &qd, s.start_distance));
    }
    let limits = PlanLimits::new(env);
    let mut dense = check(&played(&points), &limits.envelope(), env.model);
    // The steps ramp joint rates linearly; the played spline is smooth, so its acceleration can
    // peak a little above a step's (most where it leaves rest). A plan only that little too fast
    // is slowed down here, so the player plays it as sent and validated.
    let mut slowed_by = 1.0;
    if dense.first.is_some_and(|b| b.violation.retimable()) && dense.slowdown <= MAX_SLOWDOWN {
        slowed_by = dense.slowdown * 1.01;
        for x in &mut points {
            let qd: Vec<f64> = x.qd.iter().map(|v| v / slowed_by).collect();
            *x = point(env, &goal, x.t * slowed_by, &x.q, &qd, s.start_distance);
        }
        dense = check(&played(&points), &limits.envelope(), env.model);
    }
    let last = points.last().expect("at least the start");
    let checks = PlanChecks {
        final_error: (Vector3::from(last.hand) - goal).norm(),
        policy_final_error,
        max_hand_speed: dense.max_hand_speed,
        max_joint_speed: dense.max_joint_speed,
        max_joint_accel: dense.max_joint_accel,
        min_limit_margin: dense.min_margin,
        duration: last.t,
        policy_steps: s.steps,
        ends_at_rest: last.qd.iter().all(|v| *v == 0.0),
        slowed_by,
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
    if let Some(b) = dense.first {
        return Err(fail(format!(
            "at {:.3} s: {}",
            b.t,
            b.violation.describe(&env.model.joint_names)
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
    /// Largest slowdown a plan got to fit the limits as played.
    pub max_slowed_by: f64,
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
        max_slowed_by: ok.iter().map(|c| c.slowed_by).fold(1.0, f64::max),
    }
}

/// A point of a plan with its hand position, speed and reward.
pub(crate) fn point(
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

/// The spline a player plays through a plan's points: times as they travel in a JointTrajectory
/// (whole nanoseconds), velocities as planned, accelerations estimated as the player does.
pub fn played(points: &[PlannedPoint]) -> Spline {
    let t: Vec<f64> = points
        .iter()
        .map(|p| RosDuration::from_secs_f64(p.t).to_secs_f64())
        .collect();
    let q: Vec<Vec<f64>> = points.iter().map(|p| p.q.clone()).collect();
    let qd: Vec<Vec<f64>> = points.iter().map(|p| p.qd.clone()).collect();
    Spline::from_points(&t, &q, Some(&qd))
}

/// What a plan may do, exactly what the player lets a trajectory do: the patient's range and V_m,
/// the device's joint speed and acceleration at its `trajectory_share`.
pub struct PlanLimits<'a> {
    profile: &'a crate::profile::Profile,
    max_velocity: Vec<f64>,
    max_acceleration: Vec<f64>,
}

impl<'a> PlanLimits<'a> {
    pub fn new(env: &ReachEnv<'a>) -> PlanLimits<'a> {
        let device = &env.model.limits;
        PlanLimits {
            profile: env.profile,
            max_velocity: device.trajectory_velocity(),
            max_acceleration: device.trajectory_acceleration(),
        }
    }

    pub fn envelope(&self) -> Envelope<'_> {
        Envelope {
            min: &self.profile.min,
            max: &self.profile.max,
            max_velocity: &self.max_velocity,
            max_acceleration: &self.max_acceleration,
            max_hand_speed: Some(self.profile.max_hand_speed),
        }
    }
}

/// Quintic per joint from (q0, qd0, 0) to (q1, 0, 0) over a whole number of control periods:
/// the shortest (from 0.3 s) whose hand speed, joint speed, joint acceleration and posture stay
/// within the limits on a 10x finer grid (the whole plan is then checked as played). Returns
/// the samples after t = 0.
#[allow(clippy::type_complexity)]
fn final_approach(
    env: &ReachEnv,
    q0: &[f64],
    qd0: &[f64],
    q1: &[f64],
) -> Option<Vec<(f64, Vec<f64>, Vec<f64>)>> {
    let p = env.params;
    let v_cap = env.hand_speed_cap();
    let n = q0.len();
    let first = (0.3 / env.dt()).ceil() as usize;
    let last = (3.0 / env.dt()).ceil() as usize;
    for steps in first..=last {
        let duration = steps as f64 * env.dt();
        let eval = |t: f64| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
            let mut out = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for i in 0..n {
                let [x, v, a] =
                    Quintic::between([q0[i], qd0[i], 0.0], [q1[i], 0.0, 0.0], duration).at(t);
                out.0[i] = x;
                out.1[i] = v;
                out.2[i] = a;
            }
            out
        };
        let fine = steps * APPROACH_SUBSTEPS;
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
                        let t = j as f64 * env.dt();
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
            // What the player will play, checked as the player checks it, passes untouched.
            let limits = PlanLimits::new(&env);
            let played = check(&played(&plan.points), &limits.envelope(), &m);
            assert!(
                played.first.is_none() && played.slowdown <= 1.0,
                "{played:?}"
            );
            assert!((1.0..=MAX_SLOWDOWN * 1.01).contains(&c.slowed_by));
            assert!(c.max_joint_accel <= m.limits.trajectory_acceleration()[0]);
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
}
