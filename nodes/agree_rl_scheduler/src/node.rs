//! The DDS side of agree_rl_scheduler. At start it loads the profile (or the patient's persisted
//! assessment), loads or trains the policy, plans the ladder, and publishes the current
//! ExerciseTarget and its JointTrajectory (both latched). Every ExerciseOutcome for the current
//! target moves the patient (Eq. 11-12) and publishes the next; a new PatientProfile is a
//! re-assessment. The work runs on one thread, so DDS callbacks never wait for planning.

use crate::config::SchedulerParams;
use crate::obtain::{obtain_policy, state_dir};
use crate::profile::Profile;
use crate::schedule::{Event, ScheduleError, Scheduler};
use agree_msgs::agree_msgs::msg::{ExerciseOutcome, PatientProfile};
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::health_node::TaskCell;
use agree_runtime::ros2_client::Gid;
use agree_runtime::topics::{
    EXERCISE_OUTCOME, EXERCISE_TARGET, PATIENT_PROFILE, PLANNED_TRAJECTORY,
};
use agree_runtime::{spawn_worker, NodeConfig, RosNode};

/// The scheduler's own check on /diagnostics, beside the common ones.
pub const CHECK: &str = "scheduler";
use anyhow::Context;
use std::sync::mpsc;
use std::time::Duration;

enum Input {
    Outcome(ExerciseOutcome),
    Profile(PatientProfile),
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
    node.forward(EXERCISE_OUTCOME, &tx, Input::Outcome)?;
    let tx2 = tx;
    node.each(PATIENT_PROFILE, move |m, info| {
        Some(info.publisher_gid()) == own_profile || tx2.send(Input::Profile(m)).is_ok()
    })?;
    let p = config.params.clone();
    let model = config.built.clone();
    let task = TaskCell::new("a PatientProfile (the patient's assessment)");
    let report = task.clone();
    let loss = p.diagnostics;
    node.report_diagnostics(move || loss, move || vec![(CHECK, report.check())])?;
    let worker_shutdown = shutdown.clone();
    let worker = spawn_worker("scheduler", move || {
        let run = || -> anyhow::Result<()> {
            let file_profile = if p.wait_for_assessment {
                match first_profile(&rx, &model, &worker_shutdown) {
                    Some(p) => p,
                    None => return Ok(()),
                }
            } else {
                Profile::load(&p.profile_file, &model.joint_names, model.limb_length())
                    .context("profile_file")?
            };
            let dir = state_dir(p.state_dir.as_deref());
            let mut source = |prof: &Profile| {
                task.running(format!(
                    "a policy for {}: loaded or trained",
                    prof.patient_id
                ));
                obtain_policy(&p, &model, prof, &dir).map_err(|e| format!("{e:#}"))
            };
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
            let opened = Scheduler::open(p.clone(), model.clone(), file_profile, dir.clone())?;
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
                    task.failed(format!(
                        "{}: no target could be planned",
                        sched.state.patient_id
                    ));
                    return;
                };
                task.done(format!(
                    "{}: level {} of {} (stage {}), target {}",
                    t.patient_id, t.level, t.level_count, sched.state.stage, t.target_id
                ));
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
                            "{:?}: level {} -> {}, {}{}",
                            a.verdict,
                            a.level_before,
                            a.level,
                            a.why.words(),
                            if a.stage_complete {
                                " (stage complete: re-assess the patient)"
                            } else {
                                ""
                            }
                        );
                        publish(&mut sched);
                    }
                    Event::Reassessed { levels } => {
                        tracing::info!("re-assessed: stage {}, {levels} levels", sched.state.stage);
                        publish(&mut sched);
                    }
                }
            }
            Ok(())
        };
        run()
    })?;
    tokio::select! {
        _ = shutdown.wait() => Ok(()),
        r = worker => r?,
    }
}

/// `wait_for_assessment`: the first PatientProfile that is a complete profile (an
/// assessment's, with its start posture); one that is not is refused by name, and the next
/// one is awaited. None on shutdown.
fn first_profile(
    rx: &mpsc::Receiver<Input>,
    model: &agree_model::ArmModel,
    shutdown: &agree_runtime::Shutdown,
) -> Option<Profile> {
    tracing::info!("waiting for a PatientProfile: the patient's assessment");
    while !shutdown.is_requested() {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(Input::Profile(m)) => {
                if m.start_posture.is_empty() {
                    tracing::warn!(
                        "profile {} refused: no start posture (an assessment gives one)",
                        m.patient_id
                    );
                    continue;
                }
                match Profile::from_msg(&m, &model.joint_names, &[]) {
                    Ok(p) => {
                        tracing::info!("profile {} received: starting from it", p.patient_id);
                        return Some(p);
                    }
                    Err(e) => tracing::warn!("profile refused: {e}"),
                }
            }
            Ok(Input::Outcome(o)) => {
                tracing::info!("outcome for target {} ignored: no profile yet", o.target_id)
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return None,
        }
    }
    None
}
