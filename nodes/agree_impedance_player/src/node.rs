//! The DDS side of agree_impedance_player. Trajectories arrive on `/agree/learned_trajectory` and
//! `/agree/planned_trajectory` (or from `trajectory_file`); each is validated against the device
//! and the latest `/agree/patient_profile`, then played at `rate_hz` from a steady clock on its own
//! thread: impedance mode, setpoints on `/agree/impedance_command`, hold at the end or on an
//! abort, and an ExerciseOutcome on `/agree/exercise_outcome`. FollowJointTrajectory goals
//! ([`crate::follow`]) are jobs of the same thread.

use crate::config::PlayerParams;
use crate::cycle::{Cycle, Decision, Device, Ending, STALE_STATE_S};
use crate::follow::{GoalEvent, GoalLink, Progress};
use crate::goal::outside_goal;
use crate::job::{begin, command, measured, refuse, start_refusal, Job, Prepared, Run};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::{
    ExerciseOutcome, ExerciseTarget, ExoStatus, ImpedanceCommand, LearnedTrajectory, ModeCommand,
    PatientProfile,
};
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::ros2_client::Publisher;
use agree_runtime::topics::{
    EXERCISE_OUTCOME, EXERCISE_TARGET, IMPEDANCE_COMMAND, JOINT_STATES, LEARNED_TRAJECTORY, MODE,
    PATIENT_PROFILE, PLANNED_TRAJECTORY, STATUS,
};
use agree_runtime::{on_each, spawn_worker, Clock, NodeConfig, PeriodicLoop, RosNode, Shutdown};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// Joint states older than this are not a view of the arm (the execution's own limit).
const STALE_STATE: Duration = Duration::from_millis((STALE_STATE_S * 1e3) as u64);

/// What the subscriptions last saw.
#[derive(Default)]
struct Latest {
    /// When the latest joint states arrived, how long after the device stamped them (s, ROS
    /// clock), and the states.
    joints: Option<(Instant, f64, JointState)>,
    profile: Option<PatientProfile>,
    target: Option<ExerciseTarget>,
    status: Option<ExoStatus>,
    /// Counts the statuses received, so that a confirmation is one sent after a request.
    statuses: u64,
}

/// A job for the execution thread, with the action goal it serves if it came as one.
pub struct Work {
    pub job: Job,
    /// A FollowJointTrajectory goal's tolerances, cancel and reports.
    pub goal: Option<GoalLink>,
}

impl From<Job> for Work {
    fn from(job: Job) -> Work {
        Work { job, goal: None }
    }
}

/// How a job went: its outcome (also published), and the execution's ending unless it was
/// refused before anything moved.
pub struct Played {
    pub outcome: ExerciseOutcome,
    pub ending: Option<Ending>,
}

struct Io {
    mode: Publisher<ModeCommand>,
    command: Publisher<ImpedanceCommand>,
    outcome: Publisher<ExerciseOutcome>,
    clock: Clock,
    name: String,
}

/// Plays one job to its end.
fn play(
    p: &PlayerParams,
    model: &ArmModel,
    work: &Work,
    latest: &Arc<Mutex<Latest>>,
    io: &Io,
    shutdown: &Shutdown,
    last: bool,
) -> Played {
    let job = &work.job;
    let names = &model.joint_names;
    let header = |io: &Io| Header {
        stamp: io.clock.now(),
        frame_id: String::new(),
    };
    let finish = |mut o: ExerciseOutcome| {
        o.header = header(io);
        if let Err(e) = io.outcome.publish(o.clone()) {
            tracing::error!("exercise outcome: publish failed: {e:?}");
        }
        o
    };
    let reject = |mut o: ExerciseOutcome, why: String| {
        tracing::warn!("{}: rejected, nothing moved: {why}", job.origin);
        if let Some(g) = &work.goal {
            g.send(GoalEvent::Refused(why.clone()));
        }
        refuse(&mut o, &why);
        Played {
            outcome: finish(o),
            ending: None,
        }
    };
    let fresh_state = |within: Duration| {
        let l = latest.lock().expect("not poisoned");
        l.joints
            .as_ref()
            .filter(|(at, _, _)| at.elapsed() < within)
            .and_then(|(_, _, js)| measured(js, names))
    };
    let profile = latest.lock().expect("not poisoned").profile.clone();
    let now = fresh_state(Duration::from_millis(200));
    let (out, prepared) = begin(
        p,
        model,
        &job.trajectory,
        &job.exercise,
        job.target_id,
        profile.as_ref(),
        now.as_ref(),
    );
    let prepared = match prepared {
        Ok(prepared) => prepared,
        Err(why) => return reject(out, why),
    };
    if prepared.slowed_by > 1.0 {
        tracing::info!(
            "{}: too fast, slowed down by {:.2}x",
            job.origin,
            prepared.slowed_by
        );
    }
    let Prepared {
        mut exec,
        mode,
        start_q,
        final_q,
        ..
    } = prepared;
    if let Some(g) = &work.goal {
        exec.set_path_tolerance(g.tolerances.path.clone());
    }
    let set_mode = |mode: u8| {
        let msg = ModeCommand {
            header: header(io),
            mode,
            requested_by: io.name.clone(),
        };
        if let Err(e) = io.mode.publish(msg) {
            tracing::error!("mode: publish failed: {e:?}");
        }
    };
    tracing::info!(
        "{}: playing {:.2} s ({:.2} s soft start) in {:?}",
        job.origin,
        exec.duration(),
        exec.trajectory_start,
        mode
    );
    if let Some(lowered) = exec.damping.describe(&model.drive) {
        tracing::info!("{}: {lowered}", job.origin);
    }
    // Preparing took time: the arm must still be where the soft start begins, and at rest.
    let status_seen = latest.lock().expect("not poisoned").status.is_some();
    if let Some(why) = start_refusal(
        names,
        &start_q,
        fresh_state(STALE_STATE).as_ref(),
        status_seen,
    ) {
        return reject(out, why);
    }
    set_mode(ModeCommand::MODE_IMPEDANCE);
    if let Some(g) = &work.goal {
        g.send(GoalEvent::Started);
    }
    let cancel = || {
        work.goal
            .as_ref()
            .is_some_and(|g| g.cancel.load(Ordering::SeqCst))
    };
    let mut run = Run::new(exec, final_q.clone(), out);
    let mut clock = PeriodicLoop::new(Duration::from_secs_f64(1.0 / p.rate_hz));
    let start = Instant::now();
    let mut last_woke: Option<Instant> = None;
    let ending = loop {
        let woke = clock.wait();
        let since_last_cycle_s = last_woke.map(|l| (woke - l).as_secs_f64());
        last_woke = Some(woke);
        let t = start.elapsed().as_secs_f64();
        let decision = {
            let l = latest.lock().expect("not poisoned");
            let m = l.joints.as_ref().and_then(|(_, _, js)| measured(js, names));
            let cycle = Cycle {
                t,
                since_last_cycle_s,
                measured: m.as_ref(),
                state_age_s: l
                    .joints
                    .as_ref()
                    .map(|(at, _, _)| at.elapsed().as_secs_f64()),
                state_delay_s: l.joints.as_ref().map(|(_, delay, _)| *delay),
                device: l.status.as_ref().map(|s| Device {
                    mode: s.mode,
                    requested_by: &s.mode_requested_by,
                    message: &s.message,
                }),
                shutdown: shutdown.is_requested(),
                cancel: cancel(),
            };
            let d = run.decide(model, &cycle);
            if let (Some(g), Decision::Send(s), Some(m)) = (&work.goal, &d, &m) {
                *g.progress.lock().expect("not poisoned") = Progress {
                    t,
                    desired_q: s.q.clone(),
                    desired_qd: s.qd.clone(),
                    actual_q: m.q.clone(),
                    actual_qd: m.qd.clone(),
                };
            }
            d
        };
        match decision {
            Decision::Send(s) => {
                if let Err(e) = io.command.publish(command(names, s, header(io))) {
                    tracing::error!("impedance command: publish failed: {e:?}");
                }
            }
            Decision::End(e) => break e,
        }
    };
    // The one place the arm is held: whatever ended the execution, except an e-stop, where the
    // device has stopped the motors already and only the operator releases it.
    if !matches!(ending, Ending::Estop { .. }) {
        set_mode(ModeCommand::MODE_HOLD);
        // The process lets go after this job: a request still queued in the writer would be
        // lost with it, so the device must be seen holding first.
        if last || shutdown.is_requested() {
            let sent = latest.lock().expect("not poisoned").statuses;
            confirm_hold(latest, &io.name, sent, &|| set_mode(ModeCommand::MODE_HOLD));
        }
    }
    let out = run.finish(&ending, start.elapsed().as_secs_f64());
    let (result, reason) = (out.result, out.reason.clone());
    let rms_deg: Vec<String> = out
        .rms_tracking_error
        .iter()
        .map(|e| format!("{:.2}", e.to_degrees()))
        .collect();
    tracing::info!(
        "{}: {} in {:.2} s; RMS tracking error [{}] deg, peak interaction torque {:.2} N m, \
         late cycles {} of {}: {reason}",
        job.origin,
        ExerciseOutcome::result_name(result),
        start.elapsed().as_secs_f64(),
        rms_deg.join(", "),
        out.peak_interaction_torque,
        clock.late_cycles,
        clock.cycles,
    );
    if let Some(ps) = clock.run_period_stats() {
        tracing::info!(
            "setpoint period over the exercise: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} \
             periods, {} late)",
            ps.p50 * 1e3,
            ps.p99 * 1e3,
            ps.max * 1e3,
            ps.count,
            clock.late_cycles
        );
    }
    if let Some(g) = &work.goal {
        let outside_goal = match ending {
            Ending::Completed => settle_into_goal(g, &final_q, names, latest),
            _ => None,
        };
        g.send(GoalEvent::Done {
            ending: ending.clone(),
            reason,
            outside_goal,
        });
    }
    Played {
        outcome: finish(out),
        ending: Some(ending),
    }
}

/// Within the goal's tolerances at the end, waiting at most its goal time for the arm to get
/// there (the device holds it meanwhile): which one it stayed outside of, if any.
fn settle_into_goal(
    goal: &GoalLink,
    final_q: &[f64],
    names: &[String],
    latest: &Arc<Mutex<Latest>>,
) -> Option<String> {
    let deadline = Instant::now() + Duration::from_secs_f64(goal.tolerances.goal_time);
    loop {
        let m = {
            let l = latest.lock().expect("not poisoned");
            l.joints.as_ref().and_then(|(_, _, js)| measured(js, names))
        };
        let outside = match &m {
            None => Some("no joint states at the end".to_string()),
            Some(m) => outside_goal(&goal.tolerances, names, final_q, &m.q, &m.qd),
        };
        if outside.is_none() || Instant::now() >= deadline {
            return outside;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Waits (at most 1 s) for a status received after the `sent`-th one that shows the device
/// holding at this node's request, sending the request again every 200 ms meanwhile.
fn confirm_hold(latest: &Mutex<Latest>, name: &str, sent: u64, resend: &dyn Fn()) {
    let t0 = Instant::now();
    let mut resent = t0;
    while t0.elapsed() < Duration::from_secs(1) {
        {
            let l = latest.lock().expect("not poisoned");
            if l.statuses > sent
                && l.status
                    .as_ref()
                    .is_some_and(|s| s.mode == ExoStatus::MODE_HOLD && s.mode_requested_by == name)
            {
                return;
            }
        }
        if resent.elapsed() >= Duration::from_millis(200) {
            resend();
            resent = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    tracing::warn!("the device did not report holding for this node within 1 s of the request");
}

/// Runs the node; with `one_job`, plays it once (after the first joint state) and returns its
/// outcome instead of waiting for trajectories.
pub async fn run_node(
    config: NodeConfig<PlayerParams>,
    one_job: Option<Job>,
) -> anyhow::Result<Option<ExerciseOutcome>> {
    let mut node = RosNode::new(&config)?;
    let p = config.params.clone();
    let model = config.built.clone();
    let io = Io {
        mode: node.publisher(MODE)?,
        command: node.publisher(IMPEDANCE_COMMAND)?,
        outcome: node.publisher(EXERCISE_OUTCOME)?,
        clock: node.clock(),
        name: node.fully_qualified_name(),
    };
    let shutdown = node.shutdown();
    let latest = Arc::new(Mutex::new(Latest::default()));
    let (tx, rx) = mpsc::channel::<Work>();
    // Latched trajectories from before this start are not played on their own.
    let started = io.clock.now().to_nanos();
    let l = latest.clone();
    let clock = io.clock.clone();
    on_each(
        node.subscription(JOINT_STATES)?,
        node.resolve(JOINT_STATES.name)?,
        shutdown.clone(),
        move |m: JointState, _| {
            let delay_s = (clock.now().to_nanos() - m.header.stamp.to_nanos()) as f64 * 1e-9;
            l.lock().expect("not poisoned").joints = Some((Instant::now(), delay_s, m));
            true
        },
    );
    let l = latest.clone();
    on_each(
        node.subscription(STATUS)?,
        node.resolve(STATUS.name)?,
        shutdown.clone(),
        move |m, _| {
            let mut l = l.lock().expect("not poisoned");
            l.status = Some(m);
            l.statuses += 1;
            true
        },
    );
    let l = latest.clone();
    on_each(
        node.subscription(PATIENT_PROFILE)?,
        node.resolve(PATIENT_PROFILE.name)?,
        shutdown.clone(),
        move |m, _| {
            l.lock().expect("not poisoned").profile = Some(m);
            true
        },
    );
    let l = latest.clone();
    on_each(
        node.subscription(EXERCISE_TARGET)?,
        node.resolve(EXERCISE_TARGET.name)?,
        shutdown.clone(),
        move |m, _| {
            l.lock().expect("not poisoned").target = Some(m);
            true
        },
    );
    if one_job.is_none() {
        if p.play_learned {
            let tx = tx.clone();
            on_each(
                node.subscription(LEARNED_TRAJECTORY)?,
                node.resolve(LEARNED_TRAJECTORY.name)?,
                shutdown.clone(),
                move |m: LearnedTrajectory, _| {
                    if m.header.stamp.to_nanos() < started {
                        tracing::info!(
                            "learned {} ({}): stored before this player started: not played",
                            m.exercise,
                            m.method
                        );
                        return true;
                    }
                    match Job::learned(&m) {
                        Ok(job) => tx.send(job.into()).is_ok(),
                        Err(e) => {
                            tracing::warn!("{e}");
                            true
                        }
                    }
                },
            );
        }
        if p.play_planned {
            let tx = tx.clone();
            let l = latest.clone();
            on_each(
                node.subscription(PLANNED_TRAJECTORY)?,
                node.resolve(PLANNED_TRAJECTORY.name)?,
                shutdown.clone(),
                move |m, _| {
                    if m.points.is_empty() {
                        return true;
                    }
                    if m.header.stamp.to_nanos() < started {
                        tracing::info!(
                            "planned trajectory stored before this player started: not played"
                        );
                        return true;
                    }
                    let target = l.lock().expect("not poisoned").target.clone();
                    match Job::planned(&m, target.as_ref()) {
                        Ok(job) => tx.send(job.into()).is_ok(),
                        Err(e) => {
                            tracing::warn!("{e}");
                            true
                        }
                    }
                },
            );
        }
    }
    if let Some(job) = one_job {
        tx.send(job.into()).ok();
    }
    let node_mode = config.params.trajectory_file.is_none();
    // Gains, thresholds, modes and the soft start may change between exercises; a change is
    // validated as at start-up and taken by the next job.
    let live = if node_mode {
        Some(node.serve_parameters(&config, crate::config::DYNAMIC)?)
    } else {
        None
    };
    let busy = Arc::new(AtomicBool::new(false));
    let goals = if node_mode {
        Some(node.action_server(crate::follow::ACTION)?)
    } else {
        None
    };
    let worker_busy = busy.clone();
    let joints = model.joint_names.clone();
    let goal_clock = node.clock();
    let worker_shutdown = shutdown.clone();
    let mut worker = spawn_worker("player", move || {
        if p.realtime {
            agree_runtime::realtime::enter("setpoint", p.realtime_priority);
        }
        let mut last = None;
        while !worker_shutdown.is_requested() {
            let Ok(work) = rx.recv_timeout(Duration::from_millis(100)) else {
                continue;
            };
            if !node_mode {
                // One-shot: wait for the device's state and status, and the profile when
                // one is required (up to 30 s).
                let t0 = Instant::now();
                let ready = |l: &Latest| {
                    l.joints.is_some()
                        && l.status.is_some()
                        && (l.profile.is_some() || !p.require_profile)
                };
                while !ready(&latest.lock().expect("not poisoned"))
                    && t0.elapsed() < Duration::from_secs(30)
                    && !worker_shutdown.is_requested()
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
            worker_busy.store(true, Ordering::SeqCst);
            let now = live.as_ref().map(|l| l.borrow().clone());
            let p = now.as_ref().unwrap_or(&p);
            last = Some(play(p, &model, &work, &latest, &io, &worker_shutdown, !node_mode).outcome);
            if !node_mode {
                break;
            }
            // What arrived during the execution (or before an abort) is not played after
            // it: the sender gets the outcome and sends again.
            while let Ok(j) = rx.try_recv() {
                tracing::warn!("{}: arrived during an execution: not played", j.job.origin);
                if let Some(g) = &j.goal {
                    g.send(GoalEvent::Refused("another motion was playing".into()));
                }
            }
            worker_busy.store(false, Ordering::SeqCst);
        }
        last
    })?;
    if let Some(goals) = goals {
        crate::follow::serve(goals, tx, busy, joints, goal_clock, shutdown.clone()).await;
        shutdown.wait().await;
        // Let a motion in progress end with a hold and its outcome.
        let _ = tokio::time::timeout(Duration::from_secs(2), worker).await;
        return Ok(None);
    }
    tokio::select! {
        _ = shutdown.wait() => {
            // The motion in progress ends with a hold and its outcome.
            let r = tokio::time::timeout(Duration::from_secs(2), &mut worker).await;
            Ok(r.ok().and_then(|r| r.ok()).flatten())
        }
        r = &mut worker => Ok(r?),
    }
}
