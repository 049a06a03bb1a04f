//! Where the scheduler's policy comes from: the one given in `policy_dir`, the one trained
//! earlier for exactly this profile and task (kept in the state directory), or one trained now.
//! No DDS: the node and the in-process course obtain their policies here.

use crate::config::SchedulerParams;
use crate::env::EnvParams;
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::policy::Policy;
use crate::profile::Profile;
use crate::train::{train, Trained};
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

/// The policy to plan with: `policy_dir` when given; else the one trained earlier for exactly
/// this profile and task (kept in the state directory); else one trained now and kept there.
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
    if let Ok(policy) = Policy::load(&cached) {
        if &policy.file.profile == profile && policy.file.env == p.env {
            tracing::info!("policy from {} ({})", cached.display(), policy.file.algo);
            return Ok((policy.actor, policy.file.env));
        }
    }
    let trained = train_policy(p, model, profile)?;
    let policy = Policy::from_trained(&trained, p.train.seed, &p.env, profile);
    if let Err(e) = policy.save(&cached) {
        tracing::warn!("policy not kept: {e}");
    }
    Ok((trained.actor, p.env.clone()))
}

/// A policy trained now for `profile` on the arm `model` with `p`'s task and training parameters
/// (deterministic for `p.train.seed`), on a thread of its own at the lowest priority.
pub fn train_policy(
    p: &SchedulerParams,
    model: &ArmModel,
    profile: &Profile,
) -> anyhow::Result<Trained> {
    let ladder = Ladder::build(model, profile, &p.lattice);
    tracing::info!(
        "training a {} policy for {} ({} targets)",
        p.train.algo,
        profile.patient_id,
        ladder.targets.len()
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
                train(model, profile, &ladder, &p.env, &p.train, |e| {
                    if let Some(r) = e.eval_reached {
                        tracing::debug!("episode {}: greedy reaches {:.0} %", e.episode, 100.0 * r);
                    }
                })
            })
            .map(|h| h.join())
    });
    let trained = match trained {
        Ok(Ok(t)) => t,
        Ok(Err(_)) => anyhow::bail!("the training thread panicked"),
        Err(e) => anyhow::bail!("no training thread: {e}"),
    };
    tracing::info!(
        "trained in {:.1} s ({} episodes): reaches {} of {} targets",
        t0.elapsed().as_secs_f64(),
        trained.episodes_run,
        trained.best.reached,
        trained.best.targets
    );
    Ok(trained)
}
