//! Whether a target can be planned at all, decided without any policy: a minimum-jerk reference
//! plan (a quintic per joint, rest to rest, from the start posture to the target's posture)
//! slowed until it passes every check a policy's plan must pass as played (range, joint speed and
//! acceleration, hand speed). A target with such a plan is reachable; one the policy misses is
//! then the training's failure, never called unreachable.

use crate::env::ReachEnv;
use crate::lattice::{Ladder, Target};
use crate::plan::{played, point, PlanLimits, PlannedPoint, END_TOLERANCE};
use agree_model::spline::{check, Quintic};
use nalgebra::Vector3;
use thiserror::Error;

/// Why no plan from the start posture to a target can pass the checks.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("target {id}: unreachable, no plan from the start posture passes the checks: {why}")]
pub struct Unreachable {
    pub id: u32,
    pub why: String,
}

/// Shortest reference plan considered, s (the final approach's shortest).
const MIN_DURATION_S: f64 = 0.3;
/// Longest: a reach slower than this is no exercise.
const MAX_DURATION_S: f64 = 20.0;

/// The reference plan to `target`, at the control period, as the player would play it.
pub fn reference_plan(env: &ReachEnv, target: &Target) -> Result<Vec<PlannedPoint>, Unreachable> {
    let unreachable = |why: String| Unreachable { id: target.id, why };
    let (p, profile) = (env.params, env.profile);
    let margin = p.limit_margin_deg.to_radians();
    let q1 = &target.posture;
    for (i, name) in profile.joint_names.iter().enumerate() {
        if q1[i] < profile.min[i] + margin || q1[i] > profile.max[i] - margin {
            return Err(unreachable(format!(
                "its posture puts {name} at {:.1} deg, within {:.1} deg of the range's end",
                q1[i].to_degrees(),
                p.limit_margin_deg
            )));
        }
    }
    let goal = Vector3::from(target.position);
    let q0 = &profile.start_posture;
    let limits = PlanLimits::new(env);
    let envelope = limits.envelope();
    let device = &env.model.limits;
    let (v_max, a_max) = (
        device.trajectory_velocity(),
        device.trajectory_acceleration(),
    );
    // The quintic's peaks: speed 1.875 d / T, acceleration 5.774 d / T^2.
    let mut duration = (0..q0.len())
        .map(|i| {
            let d = (q1[i] - q0[i]).abs();
            (1.875 * d / v_max[i]).max((5.774 * d / a_max[i]).sqrt())
        })
        .fold(MIN_DURATION_S, f64::max);
    let start_distance = (goal - env.model.hand_position(q0)).norm();
    let mut last_breach = String::new();
    for _ in 0..30 {
        let steps = (duration / env.dt()).ceil().max(1.0) as usize;
        let points = sample(env, &goal, q0, q1, steps, start_distance);
        let dense = check(&played(&points), &envelope, env.model);
        let end = points.last().expect("at least the start");
        let error = (Vector3::from(end.hand) - goal).norm();
        if error > END_TOLERANCE {
            return Err(unreachable(format!(
                "its posture puts the hand {error:.4} m from it"
            )));
        }
        let Some(breach) = dense.first else {
            return Ok(points);
        };
        last_breach = format!(
            "at {:.3} s of {:.2} s: {}",
            breach.t,
            steps as f64 * env.dt(),
            breach.violation.describe(&env.model.joint_names)
        );
        if !breach.violation.retimable() {
            return Err(unreachable(last_breach));
        }
        let longer = steps as f64 * env.dt() * dense.slowdown.max(1.0) * 1.02 + env.dt();
        if longer > MAX_DURATION_S {
            break;
        }
        duration = longer;
    }
    Err(unreachable(format!(
        "not within the limits even over {MAX_DURATION_S} s ({last_breach})"
    )))
}

/// The quintics sampled every control period, at rest at both ends.
fn sample(
    env: &ReachEnv,
    goal: &Vector3<f64>,
    q0: &[f64],
    q1: &[f64],
    steps: usize,
    start_distance: f64,
) -> Vec<PlannedPoint> {
    let dt = env.dt();
    let h = steps as f64 * dt;
    let quintics: Vec<Quintic> = q0
        .iter()
        .zip(q1)
        .map(|(a, b)| Quintic::between([*a, 0.0, 0.0], [*b, 0.0, 0.0], h))
        .collect();
    (0..=steps)
        .map(|k| {
            let t = k as f64 * dt;
            let (mut q, mut qd) = (Vec::new(), Vec::new());
            for c in &quintics {
                let [x, v, _] = c.at(t);
                q.push(x);
                qd.push(if k == 0 || k == steps { 0.0 } else { v });
            }
            if k == steps {
                q = q1.to_vec();
            }
            point(env, goal, t, &q, &qd, start_distance)
        })
        .collect()
}

/// The ladder's targets split into the reachable (a ladder of its own, in the same order) and
/// why each other one is not.
pub fn split(env: &ReachEnv, ladder: &Ladder) -> (Ladder, Vec<Unreachable>) {
    let mut reachable = Ladder {
        targets: Vec::with_capacity(ladder.targets.len()),
        ..ladder.clone()
    };
    let mut unreachable = Vec::new();
    for t in &ladder.targets {
        match reference_plan(env, t) {
            Ok(_) => reachable.targets.push(t.clone()),
            Err(e) => unreachable.push(e),
        }
    }
    (reachable, unreachable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::Profile;
    use crate::testing::{effective_case_study, model, params};

    #[test]
    fn every_case_study_target_has_a_reference_plan_that_passes_the_checks() {
        let (m, p, sp) = (model(), effective_case_study(), params());
        let env = ReachEnv {
            model: &m,
            profile: &p,
            params: &sp.env,
            gamma: 0.98,
        };
        let ladder = Ladder::build(&m, &p, &sp.lattice);
        let (reachable, unreachable) = split(&env, &ladder);
        assert!(unreachable.is_empty(), "{unreachable:?}");
        assert_eq!(reachable, ladder);
        for t in &ladder.targets {
            let points = reference_plan(&env, t).unwrap();
            assert_eq!(points[0].q, p.start_posture);
            assert!(points.last().unwrap().qd.iter().all(|v| *v == 0.0));
            // As played, checked as the player checks it.
            let limits = PlanLimits::new(&env);
            let dense = check(&played(&points), &limits.envelope(), &m);
            assert!(dense.first.is_none(), "target {}: {dense:?}", t.id);
            assert!(dense.max_hand_speed <= p.max_hand_speed);
        }
    }

    #[test]
    fn a_slow_patient_gets_a_slower_plan_and_a_posture_at_the_edge_is_unreachable() {
        let (m, sp) = (model(), params());
        let p = effective_case_study();
        let slow_patient = Profile {
            max_hand_speed: 0.1,
            ..p.clone()
        };
        let ladder = Ladder::build(&m, &p, &sp.lattice);
        let env = |p| ReachEnv {
            model: &m,
            profile: p,
            params: &sp.env,
            gamma: 0.98,
        };
        let far = ladder.targets.last().unwrap();
        let fast = reference_plan(&env(&p), far).unwrap();
        let slow = reference_plan(&env(&slow_patient), far).unwrap();
        let duration = |x: &[PlannedPoint]| x.last().unwrap().t;
        assert!(duration(&slow) > 2.0 * duration(&fast));
        assert!(slow.iter().all(|x| x.hand_speed <= 0.1));
        // A target whose posture lies on the range's end cannot be moved to with the margin.
        let mut edge = far.clone();
        edge.posture[3] = p.max[3];
        let e = reference_plan(&env(&p), &edge).unwrap_err();
        assert!(e.to_string().contains("elbow_flexion"), "{e}");
    }
}
