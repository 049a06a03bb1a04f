//! Where the scheduler's policy comes from: the one given in `policy_dir`, the one trained
//! earlier for this patient and task (kept in the state directory) when it was trained for
//! exactly this profile or still plans every target of its ladder, or one trained now.
//! No DDS: the node and the in-process course obtain their policies here.

use crate::config::SchedulerParams;
use crate::env::{EnvParams, ReachEnv};
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::policy::Policy;
use crate::profile::Profile;
use crate::train::{evaluate, train_reachable, Training};
use agree_model::ArmModel;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// `state_dir`, or $ROS_HOME/agree_rl_scheduler (ROS_HOME defaulting to ~/.ros, as in ROS 2).
pub fn state_dir(param: Option<&Path>) -> PathBuf {
    if let Some(dir) = param {
        return dir.to_path_buf();
    }
    let ros_home = std::env::var_os("ROS_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".ros")))
        .unwrap_or_else(|| PathBuf::from(".ros"));
    ros_home.join("agree_rl_scheduler")
}

/// The policy in `policy_dir`, when one is given (None: none is), for planning `profile`'s
/// ladder. One trained for other limits is used all the same, with a warning: every plan is
/// still checked against `profile`.
pub fn given_policy(
    p: &SchedulerParams,
    profile: &Profile,
) -> anyhow::Result<Option<(Mlp, EnvParams)>> {
    let Some(dir) = &p.policy_dir else {
        return Ok(None);
    };
    let policy = Policy::load(dir).context("policy_dir")?;
    tracing::info!("policy from {} ({})", dir.display(), policy.file.algo);
    if !policy.file.profile.same_limits(profile) {
        tracing::warn!(
            "policy_dir {} was trained for other limits ({}): every plan is still checked",
            dir.display(),
            policy.file.profile.patient_id
        );
    }
    Ok(Some((policy.actor, policy.file.env)))
}

/// Whether `actor` plans every reachable target of `profile`'s ladder, each plan passing every check a
/// freshly trained policy's must (the evaluation training stops on). A re-assessed patient keeps
/// the policy of an earlier assessment that does: a new one could not be told apart by any check,
/// and training it keeps the patient waiting (8 s of a core in a release build, 20 s in debug).
pub fn plans_every_target(
    p: &SchedulerParams,
    model: &ArmModel,
    profile: &Profile,
    (actor, env): (&Mlp, &EnvParams),
) -> bool {
    let ladder = Ladder::build(model, profile, &p.lattice);
    let env = ReachEnv {
        model,
        profile,
        params: env,
        gamma: p.train.agent.gamma,
    };
    // Only the reachable targets count: no policy plans the others.
    let (reachable, _) = crate::reach::split(&env, &ladder);
    let e = evaluate(&env, actor, &reachable);
    e.targets > 0 && e.reached == e.targets
}

/// Whether a policy kept for the patient (`actor` on the task `env`) serves their new
/// assessment `profile` instead of a new training: no `policy_dir` fixes the policy, it was
/// trained for this task, and it [`plans_every_target`] of the new ladder. The node applies it to
/// the policy in its state directory, the course to the patient's last one.
pub fn kept_policy_serves(
    p: &SchedulerParams,
    model: &ArmModel,
    profile: &Profile,
    (actor, env): (&Mlp, &EnvParams),
) -> bool {
    p.policy_dir.is_none() && *env == p.env && plans_every_target(p, model, profile, (actor, env))
}

/// The policy to plan with: `policy_dir` when given; else the one trained earlier for this
/// patient and task (kept in the state directory) when it was trained for exactly this profile
/// or plans every target of its ladder ([`plans_every_target`]); else one trained now and kept
/// there.
pub fn obtain_policy(
    p: &SchedulerParams,
    model: &ArmModel,
    profile: &Profile,
    state_dir: &Path,
) -> anyhow::Result<(Mlp, EnvParams)> {
    if let Some(given) = given_policy(p, profile)? {
        return Ok(given);
    }
    let cached = state_dir.join(format!("{}_policy", profile.patient_id));
    let mut earlier = None;
    if let Ok(policy) = Policy::load(&cached) {
        if policy.file.env == p.env && &policy.file.profile == profile {
            tracing::info!("policy from {} ({})", cached.display(), policy.file.algo);
            return Ok((policy.actor, policy.file.env));
        }
        if kept_policy_serves(p, model, profile, (&policy.actor, &policy.file.env)) {
            tracing::info!(
                "policy from {} ({}), trained for an earlier assessment: it plans every target \
                 of this one's ladder",
                cached.display(),
                policy.file.algo
            );
            return Ok((policy.actor, policy.file.env));
        }
        // As the course: the next training starts where the patient's last one ended.
        earlier = warm_start(p, &policy.file.env, policy.warm());
    }
    let training = train_policy(p, model, profile, earlier.as_ref())?;
    let policy = Policy::from_trained(&training.trained, training.seed, &p.env, profile);
    if let Err(e) = policy.save(&cached) {
        tracing::warn!("policy not kept: {e}");
    }
    Ok((training.trained.actor, p.env.clone()))
}

/// Where a patient's next training starts: their last one's actor and critics (`warm`), when
/// it was trained for this task (`env`, the scheduler's `p.env`); else `None`, afresh. The node
/// and the course both ask here.
pub fn warm_start(
    p: &SchedulerParams,
    env: &EnvParams,
    warm: Option<crate::train::Warm>,
) -> Option<crate::train::Warm> {
    warm.filter(|_| *env == p.env)
}

/// A policy trained now for `profile` on the arm `model` with `p`'s task and training parameters
/// (deterministic for `p.train.seed` and `earlier`; [`train_reachable`]: trained again from other
/// seeds while it misses a reachable target), on a thread of its own at the lowest priority.
/// `earlier`, the actor and critics of the patient's last training for the same task (before a
/// re-assessment), is where this one starts: the new ladder is mostly the old one's
/// neighbourhood, which the actor already plans and the critics already value. Started from the
/// actor alone (a fresh critic), the actor's first updates undid it: 94 % of the new ladder, then
/// 0 %, then relearnt as from scratch.
pub fn train_policy(
    p: &SchedulerParams,
    model: &ArmModel,
    profile: &Profile,
    earlier: Option<&crate::train::Warm>,
) -> anyhow::Result<Training> {
    let ladder = Ladder::build(model, profile, &p.lattice);
    tracing::info!(
        "training a {} policy for {} ({} targets{})",
        p.train.algo,
        profile.patient_id,
        ladder.targets.len(),
        if earlier.is_some() {
            ", from the patient's earlier policy"
        } else {
            ""
        }
    );
    let t0 = std::time::Instant::now();
    // On a thread of its own at the lowest priority: training takes a core for tens of seconds
    // while the session's simulator, recorder and learner run, and nothing waits for it before
    // the learned exercise has been played. At normal priority it took 0.8 of the 2 s in which
    // the learner answered a DemonstrationSet on two cores (the session asks < 1 s); niced, 0.2.
    let trained = std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("training".into())
            .spawn_scoped(s, || {
                if let Err(e) = agree_runtime::realtime::background_current_thread(19) {
                    tracing::warn!("training at normal priority: {e}");
                }
                train_reachable(
                    model,
                    profile,
                    &ladder,
                    &p.env,
                    &p.train,
                    earlier,
                    |k, e| {
                        if let Some(r) = e.eval_reached {
                            tracing::debug!(
                                "training {}, episode {}: greedy reaches {:.0} %",
                                k + 1,
                                e.episode,
                                100.0 * r
                            );
                        }
                    },
                )
            })
            .map(|h| h.join())
    });
    let trained = match trained {
        Ok(Ok(t)) => t,
        Ok(Err(_)) => anyhow::bail!("the training thread panicked"),
        Err(e) => anyhow::bail!("no training thread: {e}"),
    };
    for u in &trained.unreachable {
        tracing::warn!("{u}");
    }
    let attempts: Vec<String> = trained
        .attempts
        .iter()
        .map(|a| {
            format!(
                "seed {}: {} of {} in {} episodes",
                a.seed, a.best.reached, a.best.targets, a.episodes
            )
        })
        .collect();
    let best = &trained.trained.best;
    let message = format!(
        "trained in {:.1} s ({} episodes, {} training(s): {}): plans {} of {} reachable targets \
         ({} unreachable)",
        t0.elapsed().as_secs_f64(),
        trained.episodes(),
        trained.attempts.len(),
        attempts.join("; "),
        best.reached,
        best.targets,
        trained.unreachable.len()
    );
    if trained.complete() {
        tracing::info!("{message}");
    } else {
        tracing::warn!("{message}: the best training's misses are left off the ladder");
    }
    Ok(trained)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{effective_case_study, model, params, trained};
    use crate::train::Evaluation;

    #[test]
    fn a_reassessment_keeps_the_policy_that_plans_its_whole_ladder() {
        let (m, p) = (model(), params());
        let (actor, env) = trained();
        let first = effective_case_study();
        assert!(plans_every_target(&p, &m, &first, (actor, env)));
        // The elbow recovered 10 deg less than assessed: a narrower range, the same targets
        // or fewer.
        let mut narrower = first.clone();
        narrower.max[3] -= 10f64.to_radians();
        assert!(plans_every_target(&p, &m, &narrower, (actor, env)));
        // The lattice about another posture, arm raised sideways: hand positions the policy
        // never went to.
        let mut elsewhere = first.clone();
        for (j, deg) in [(0, -80.0), (1, -30.0), (3, 20.0)] {
            elsewhere.limiting_posture[j] = f64::to_radians(deg);
        }
        assert!(!Ladder::build(&m, &elsewhere, &p.lattice).targets.is_empty());
        assert!(!plans_every_target(&p, &m, &elsewhere, (actor, env)));

        // The node's path: the policy kept in the state directory for the first assessment
        // serves the narrower one as it is (one trained for it would be another).
        let dir = std::env::temp_dir().join(format!("agree_obtain_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let eval = Evaluation {
            reached: 1,
            targets: 1,
            mean_final_distance: 0.0,
        };
        let kept = Policy::new(actor.clone(), p.train.algo, 0, env, &first, 1, 1, 1, &eval);
        kept.save(&dir.join(format!("{}_policy", first.patient_id)))
            .unwrap();
        let (got, got_env) = obtain_policy(&p, &m, &narrower, &dir).unwrap();
        assert_eq!((&got, &got_env), (actor, env));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
