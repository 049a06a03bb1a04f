//! The DDS side of agree_rl_scheduler. At start it loads the profile (or the patient's persisted
//! assessment), loads or trains the policy, plans the ladder, and publishes the current
//! ExerciseTarget and its JointTrajectory (both latched). Every ExerciseOutcome for the current
//! target moves the patient (Eq. 11-12) and publishes the next; a new PatientProfile is a
//! re-assessment. The work runs on one thread, so DDS callbacks never wait for planning.

use crate::config::SchedulerParams;
use crate::env::EnvParams;
use crate::lattice::Ladder;
use crate::nn::Mlp;
use crate::policy::Policy;
use crate::profile::Profile;
use crate::schedule::{Event, ScheduleError, Scheduler};
use crate::train::{train, Trained};
use agree_msgs::agree_msgs::msg::{ExerciseOutcome, PatientProfile};
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::ros2_client::Gid;
use agree_runtime::topics::{
    EXERCISE_OUTCOME, EXERCISE_TARGET, PATIENT_PROFILE, PLANNED_TRAJECTORY,
};
use agree_runtime::{on_each, NodeConfig, RosNode};
use anyhow::{anyhow, Context};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

enum Input {
    Outcome(ExerciseOutcome),
    Profile(PatientProfile),
}

/// `state_dir`, or $ROS_HOME/agree_rl_scheduler (ROS_HOME defaulting to ~/.ros, as in ROS 2).
pub fn state_dir(param: &str) -> PathBuf {
    if !param.is_empty() {
        return PathBuf::from(param);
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
    if p.policy_dir.is_empty() {
        return Ok(None);
    }
    let policy = Policy::load(Path::new(&p.policy_dir)).context("policy_dir")?;
    tracing::info!("policy from {} ({})", p.policy_dir, policy.file.algo);
    if !policy.file.profile.same_limits(profile) {
        tracing::warn!(
            "policy_dir {} was trained for other limits ({}): every plan is still checked",
            p.policy_dir,
            policy.file.profile.patient_id
        );
    }
    Ok(Some((policy.actor, policy.file.env)))
}

/// The policy to plan with: `policy_dir` when given; else the one trained earlier for exactly
/// this profile and task (kept in the state directory); else one trained now and kept there.
pub fn obtain_policy(
    p: &SchedulerParams,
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
    let trained = train_policy(p, profile)?;
    let policy = Policy::from_trained(&trained, p.train.seed, &p.env, profile);
    if let Err(e) = policy.save(&cached) {
        tracing::warn!("policy not kept: {e}");
    }
    Ok((trained.actor, p.env.clone()))
}

/// A policy trained now for `profile` with `p`'s task and training parameters (deterministic
/// for `p.train.seed`), on a thread of its own at the lowest priority.
pub fn train_policy(p: &SchedulerParams, profile: &Profile) -> anyhow::Result<Trained> {
    let model = p.arm_model()?;
    let ladder = Ladder::build(&model, profile, &p.lattice);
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
                train(&model, profile, &ladder, &p.env, &p.train, |e| {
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

pub async fn run_node(config: NodeConfig<SchedulerParams>) -> anyhow::Result<()> {
    let mut node = RosNode::new(&config)?;
    // Read-only here, for ROS 2 tools (`ros2 param get/describe`).
    node.serve_parameters(&config, &[])?;
    let target_pub = node.publisher(EXERCISE_TARGET)?;
    let trajectory_pub = node.publisher(PLANNED_TRAJECTORY)?;
    let profile_pub = if config.params.publish_profile {
        Some(node.publisher(PATIENT_PROFILE)?)
    } else {
        None
    };
    // Our own latched profile comes back to our reader: it is not a re-assessment.
    let own_profile = profile_pub.as_ref().map(|p| Gid::from(p.guid()));
    let shutdown = node.shutdown();
    let clock = node.clock();
    let (tx, rx) = mpsc::channel::<Input>();
    let tx2 = tx.clone();
    on_each(
        node.subscription(EXERCISE_OUTCOME)?,
        node.resolve(EXERCISE_OUTCOME.name)?,
        shutdown.clone(),
        move |m, _| tx.send(Input::Outcome(m)).is_ok(),
    );
    on_each(
        node.subscription(PATIENT_PROFILE)?,
        node.resolve(PATIENT_PROFILE.name)?,
        shutdown.clone(),
        move |m, info| {
            Some(info.publisher_gid()) == own_profile || tx2.send(Input::Profile(m)).is_ok()
        },
    );
    let p = config.params.clone();
    let (done_tx, done_rx) = tokio::sync::oneshot::channel::<anyhow::Result<()>>();
    let worker_shutdown = shutdown.clone();
    std::thread::Builder::new()
        .name("scheduler".into())
        .spawn(move || {
            let run = || -> anyhow::Result<()> {
                let model = p.arm_model()?;
                let file_profile = Profile::load(
                    Path::new(&p.profile_file),
                    &model.joint_names,
                    model.limb_length(),
                )
                .context("profile_file")?;
                let dir = state_dir(&p.state_dir);
                let mut source =
                    |prof: &Profile| obtain_policy(&p, prof, &dir).map_err(|e| format!("{e:#}"));
                let publish_profile = |profile: &Profile, header: &Header| {
                    if let Some(pp) = &profile_pub {
                        let mut m = profile.to_msg();
                        m.header = header.clone();
                        if let Err(e) = pp.publish(m) {
                            tracing::error!("patient profile: publish failed: {e:?}");
                        }
                    }
                };
                // The player checks every exercise against the profile, and the learned
                // exercise comes before a policy trained from scratch is ready.
                let opened = Scheduler::open(p.clone(), file_profile, dir.clone())?;
                publish_profile(
                    opened.profile(),
                    &Header {
                        stamp: clock.now(),
                        frame_id: String::new(),
                    },
                );
                let mut sched = opened.start(&mut source)?;
                let publish = |sched: &mut Scheduler| {
                    let a = sched.announce(Header {
                        stamp: clock.now(),
                        frame_id: String::new(),
                    });
                    if let Some(pp) = &profile_pub {
                        if let Err(e) = pp.publish(a.profile) {
                            tracing::error!("patient profile: publish failed: {e:?}");
                        }
                    }
                    for c in &sched.cut {
                        tracing::info!("device limits: {c}");
                    }
                    for u in &sched.unplanned {
                        tracing::warn!("left off the ladder: {u}");
                    }
                    if let Some(t) = &a.target {
                        if let Err(e) = target_pub.publish(t.clone()) {
                            tracing::error!("exercise target: publish failed: {e:?}");
                        }
                    }
                    if let Err(e) = trajectory_pub.publish(a.trajectory) {
                        tracing::error!("planned trajectory: publish failed: {e:?}");
                    }
                    let Some(t) = a.target else {
                        tracing::error!("{}: no target could be planned", sched.state.patient_id);
                        return;
                    };
                    tracing::info!(
                        "{}: level {} of {} (stage {}): target {} at ({:.3}, {:.3}, {:.3}) m, \
                         difficulty {:.3} m, {:.2} s",
                        t.patient_id,
                        t.level,
                        t.level_count,
                        sched.state.stage,
                        t.target_id,
                        t.position.x,
                        t.position.y,
                        t.position.z,
                        t.difficulty,
                        sched.current().map_or(0.0, |c| c.checks.duration)
                    );
                };
                tracing::info!(
                    "{}: {} lattice points, {} levels planned, state in {}",
                    sched.state.patient_id,
                    sched.lattice_count,
                    sched.plans.len(),
                    dir.display()
                );
                publish(&mut sched);
                while !worker_shutdown.is_requested() {
                    let Ok(input) = rx.recv_timeout(Duration::from_millis(100)) else {
                        continue;
                    };
                    let event = match input {
                        Input::Outcome(m) => sched.on_outcome(&m, clock.now().to_secs_f64())?,
                        Input::Profile(m) => {
                            let start = sched.profile().start_posture.clone();
                            match Profile::from_msg(&m, &model.joint_names, &start) {
                                Ok(profile) => match sched.on_profile(profile, &mut source) {
                                    Ok(e) => e,
                                    // A profile the device cannot serve is refused; the
                                    // current assessment stays in force.
                                    Err(ScheduleError::Profile(e)) => {
                                        tracing::warn!("re-assessment refused: {e}");
                                        continue;
                                    }
                                    Err(e) => return Err(e.into()),
                                },
                                Err(e) => {
                                    tracing::warn!("re-assessment refused: {e}");
                                    continue;
                                }
                            }
                        }
                    };
                    match event {
                        Event::Ignored(why) => tracing::info!("ignored: {why}"),
                        Event::Progressed(a) => {
                            tracing::info!(
                                "{:?}: level {} -> {}{}",
                                a.verdict,
                                a.level_before,
                                a.level,
                                if a.stage_complete {
                                    " (stage complete: re-assess the patient)"
                                } else {
                                    ""
                                }
                            );
                            publish(&mut sched);
                        }
                        Event::Reassessed { levels } => {
                            tracing::info!(
                                "re-assessed: stage {}, {levels} levels",
                                sched.state.stage
                            );
                            publish(&mut sched);
                        }
                    }
                }
                Ok(())
            };
            let _ = done_tx.send(run());
        })?;
    tokio::select! {
        _ = shutdown.wait() => Ok(()),
        r = done_rx => r.map_err(|_| anyhow!("the scheduler thread panicked"))?,
    }
}
