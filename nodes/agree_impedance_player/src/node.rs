//! The DDS side of agree_impedance_player. Trajectories arrive on `/agree/learned_trajectory` and
//! `/agree/planned_trajectory` (or from `trajectory_file`), FollowJointTrajectory goals through
//! [`crate::follow`]; each is offered to the core ([`crate::playback`]), which decides everything
//! about it, on a thread of its own cycling at `rate_hz` on a steady clock. This adapter feeds
//! the core what the subscriptions last saw and publishes its effects: mode requests,
//! `/agree/impedance_command`, `/agree/exercise_outcome`, the goal's events.

use crate::config::PlayerParams;
use crate::cycle::Device;
use crate::follow::{GoalLink, Progress};
use crate::job::{command, measured, Job};
use crate::playback::{Effect, Inputs, Offer, Playback};
use crate::player::Measured;
use agree_msgs::agree_msgs::msg::{
    ExerciseOutcome, ExerciseTarget, ExoStatus, ExoStatusMode, ImpedanceCommand, LearnedTrajectory,
    ModeCommand, PatientProfile,
};
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::diagnostics::LoopWatch;
use agree_runtime::lifecycle::{Outcome, State};
use agree_runtime::lifecycle_node::{Hook, HookFuture, Managed};
use agree_runtime::ros2_client::Publisher;
use agree_runtime::topics::{
    EXERCISE_OUTCOME, EXERCISE_TARGET, IMPEDANCE_COMMAND, JOINT_STATES, LEARNED_TRAJECTORY, MODE,
    PATIENT_PROFILE, PLANNED_TRAJECTORY, STATUS,
};
use agree_runtime::{spawn_worker, Clock, NodeConfig, NodeParams, PeriodicLoop, RosNode, Shutdown};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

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

/// What the execution thread is given: work, or a lifecycle hook to run between cycles (the
/// core decides what it means, [`crate::managed`]).
pub enum Input {
    Work(Box<Work>),
    Hook {
        through: State,
        from: State,
        done: tokio::sync::oneshot::Sender<Outcome>,
    },
}

impl From<Job> for Input {
    fn from(job: Job) -> Input {
        Input::Work(Box::new(job.into()))
    }
}

impl From<Work> for Input {
    fn from(work: Work) -> Input {
        Input::Work(Box::new(work))
    }
}

struct Io {
    mode: Publisher<ModeCommand>,
    command: Publisher<ImpedanceCommand>,
    outcome: Publisher<ExerciseOutcome>,
    clock: Clock,
    name: String,
    names: Vec<String>,
}

impl Io {
    fn header(&self) -> Header {
        Header {
            stamp: self.clock.now(),
            frame_id: String::new(),
        }
    }

    /// Carries out the core's effects; the goal's link (if the job serves one) hears its events
    /// and sees the progress. The outcome published, if one was.
    fn apply(
        &self,
        effects: Vec<Effect>,
        goal: Option<&GoalLink>,
        m: Option<&Measured>,
    ) -> Option<ExerciseOutcome> {
        let mut outcome = None;
        for e in effects {
            match e {
                Effect::Mode(mode) => {
                    let msg = ModeCommand {
                        header: self.header(),
                        mode: mode.into(),
                        requested_by: self.name.clone(),
                    };
                    if let Err(e) = self.mode.publish(msg) {
                        tracing::error!("mode: publish failed: {e:?}");
                    }
                }
                Effect::Setpoint { t, setpoint } => {
                    if let (Some(g), Some(m)) = (goal, m) {
                        *g.progress.lock().expect("not poisoned") = Progress {
                            t,
                            desired_q: setpoint.q.clone(),
                            desired_qd: setpoint.qd.clone(),
                            actual_q: m.q.clone(),
                            actual_qd: m.qd.clone(),
                        };
                    }
                    let cmd = command(&self.names, setpoint, self.header());
                    if let Err(e) = self.command.publish(cmd) {
                        tracing::error!("impedance command: publish failed: {e:?}");
                    }
                }
                Effect::Goal(event) => {
                    if let Some(g) = goal {
                        g.send(event);
                    }
                }
                Effect::Outcome(mut o) => {
                    o.header = self.header();
                    if let Err(e) = self.outcome.publish(o.clone()) {
                        tracing::error!("exercise outcome: publish failed: {e:?}");
                    }
                    outcome = Some(o);
                }
            }
        }
        outcome
    }
}

/// What the core needs from the subscriptions, and the patient's profile; `origin` is the
/// worker's steady clock's zero. Copied out and the lock released before the core runs:
/// preparing a job (validation, the damping analysis) takes long, and the subscriptions must
/// go on storing meanwhile, or the states the job starts from are as old as the preparation.
fn with_inputs<R>(
    latest: &Mutex<Latest>,
    names: &[String],
    origin: Instant,
    shutdown: bool,
    cancel: bool,
    f: impl FnOnce(&Inputs) -> R,
) -> R {
    let (m, state_age_s, state_delay_s, status, statuses) = {
        let l = latest.lock().expect("not poisoned");
        (
            l.joints.as_ref().and_then(|(_, _, js)| measured(js, names)),
            l.joints
                .as_ref()
                .map(|(at, _, _)| at.elapsed().as_secs_f64()),
            l.joints.as_ref().map(|(_, delay, _)| *delay),
            l.status.clone(),
            l.statuses,
        )
    };
    let inputs = Inputs {
        now_s: origin.elapsed().as_secs_f64(),
        measured: m.as_ref(),
        state_age_s,
        state_delay_s,
        // A status with a mode this build does not know never gets here (see the subscription).
        device: status.as_ref().and_then(|s| {
            Some(Device {
                mode: ExoStatusMode::try_from(s.mode).ok()?,
                requested_by: &s.mode_requested_by,
                message: &s.message,
            })
        }),
        statuses,
        shutdown,
        cancel,
    };
    f(&inputs)
}

/// The patient's profile as last received.
fn profile(latest: &Mutex<Latest>) -> Option<PatientProfile> {
    latest.lock().expect("not poisoned").profile.clone()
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
        names: model.joint_names.clone(),
    };
    let shutdown = node.shutdown();
    let latest = Arc::new(Mutex::new(Latest::default()));
    let (tx, rx) = mpsc::channel::<Input>();
    // Latched trajectories from before this start are not played on their own.
    let started = io.clock.now().to_nanos();
    let l = latest.clone();
    let clock = io.clock.clone();
    node.each(JOINT_STATES, move |m: JointState, _| {
        let delay_s = (clock.now().to_nanos() - m.header.stamp.to_nanos()) as f64 * 1e-9;
        l.lock().expect("not poisoned").joints = Some((Instant::now(), delay_s, m));
        true
    })?;
    let l = latest.clone();
    node.each(STATUS, move |m: ExoStatus, _| {
        if let Err(e) = ExoStatusMode::try_from(m.mode) {
            tracing::warn!("/agree/status refused: {e}");
            return true;
        }
        let mut l = l.lock().expect("not poisoned");
        l.status = Some(m);
        l.statuses += 1;
        true
    })?;
    let l = latest.clone();
    node.each(PATIENT_PROFILE, move |m, _| {
        l.lock().expect("not poisoned").profile = Some(m);
        true
    })?;
    let l = latest.clone();
    node.each(EXERCISE_TARGET, move |m, _| {
        l.lock().expect("not poisoned").target = Some(m);
        true
    })?;
    if one_job.is_none() {
        if p.play_learned {
            let tx = tx.clone();
            node.each(LEARNED_TRAJECTORY, move |m: LearnedTrajectory, _| {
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
            })?;
        }
        if p.play_planned {
            let tx = tx.clone();
            let l = latest.clone();
            node.each(PLANNED_TRAJECTORY, move |m, _| {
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
            })?;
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
    let managed = if node_mode {
        let tx = tx.clone();
        let hook: Hook = Arc::new(move |through: State, from: State| -> HookFuture {
            let (done, outcome) = tokio::sync::oneshot::channel();
            let sent = tx.send(Input::Hook {
                through,
                from,
                done,
            });
            Box::pin(async move {
                match sent {
                    Ok(()) => outcome.await.unwrap_or_else(|_| gone()),
                    Err(_) => gone(),
                }
            })
        });
        Some(node.lifecycle(hook)?)
    } else {
        None
    };
    let autostart = p.autostart;
    let watch = Arc::new(LoopWatch::default());
    if node_mode {
        report_health(
            &mut node,
            watch.clone(),
            busy.clone(),
            latest.clone(),
            managed.clone(),
            live.clone(),
            p.clone(),
        )?;
    }
    let worker_watch = watch.clone();
    let worker_busy = busy.clone();
    let goal_joints = model.joint_names.clone();
    let joints = model.joint_names.clone();
    let goal_clock = node.clock();
    let worker_shutdown = shutdown.clone();
    let mut worker = spawn_worker("player", move || {
        if p.realtime {
            agree_runtime::realtime::enter("setpoint", p.realtime_priority);
        }
        let mut playback = Playback::new(&io.name, 1.0 / p.rate_hz);
        if node_mode && !p.autostart {
            // Managed from outside: nothing plays until a lifecycle client activates it. With
            // `autostart` it plays from the start, as before, while the state machine goes
            // through configure and activate within milliseconds.
            playback.deactivate();
        }
        let origin = Instant::now();
        let (mut goal, mut clock, mut last) = (None::<GoalLink>, None::<PeriodicLoop>, None);
        loop {
            worker_watch.wake();
            if playback.is_idle() {
                if let Some(c) = clock.take() {
                    log_periods(&c);
                }
                worker_busy.store(false, Ordering::SeqCst);
                if worker_shutdown.is_requested() || (!node_mode && last.is_some()) {
                    break;
                }
                worker_watch.idle();
                let work =
                    match rx.recv_timeout(Duration::from_secs_f64(crate::health::IDLE_WAKE_S)) {
                        Ok(Input::Work(work)) => *work,
                        Ok(Input::Hook {
                            through,
                            from,
                            done,
                        }) => {
                            let _ = done.send(run_hook(&mut playback, &live, &p, through, from));
                            continue;
                        }
                        Err(_) => continue,
                    };
                if !node_mode {
                    wait_until_ready(&latest, p.require_profile, &worker_shutdown);
                }
                worker_busy.store(true, Ordering::SeqCst);
                // Gains, thresholds, modes and the soft start as they are now.
                let now = live.as_ref().map(|l| l.borrow().clone());
                let p = now.as_ref().unwrap_or(&p);
                let Work { job, goal: link } = work;
                let offer = Offer {
                    job,
                    goal: link.as_ref().map(|g| g.tolerances.clone()),
                    last: !node_mode,
                };
                let shut = worker_shutdown.is_requested();
                let profile = profile(&latest);
                let effects = with_inputs(&latest, &joints, origin, shut, false, |inputs| {
                    playback.offer(p, &model, offer, profile.as_ref(), inputs)
                });
                last = io.apply(effects, link.as_ref(), None).or(last);
                goal = link;
                clock = Some(PeriodicLoop::new(Duration::from_secs_f64(1.0 / p.rate_hz)));
                continue;
            }
            if let Some(c) = clock.as_mut() {
                c.wait();
            }
            // What arrives during an execution is not played after it: the core refuses it.
            while let Ok(input) = rx.try_recv() {
                let w = match input {
                    Input::Work(w) => *w,
                    Input::Hook {
                        through,
                        from,
                        done,
                    } => {
                        let _ = done.send(run_hook(&mut playback, &live, &p, through, from));
                        continue;
                    }
                };
                let offer = Offer {
                    job: w.job,
                    goal: w.goal.as_ref().map(|g| g.tolerances.clone()),
                    last: false,
                };
                let profile = profile(&latest);
                let effects = with_inputs(&latest, &joints, origin, false, false, |inputs| {
                    playback.offer(&p, &model, offer, profile.as_ref(), inputs)
                });
                io.apply(effects, w.goal.as_ref(), None);
            }
            let cancel = goal
                .as_ref()
                .is_some_and(|g| g.cancel.load(Ordering::SeqCst));
            let shut = worker_shutdown.is_requested();
            let (effects, m) = with_inputs(&latest, &joints, origin, shut, cancel, |inputs| {
                (playback.cycle(&model, inputs), inputs.measured.cloned())
            });
            last = io.apply(effects, goal.as_ref(), m.as_ref()).or(last);
        }
        last
    })?;
    if let Some(m) = managed.as_ref().filter(|_| autostart) {
        let (m, shutdown) = (m.clone(), shutdown.clone());
        tokio::spawn(async move {
            if let Err(why) = m.autostart().await {
                tracing::error!("{why}");
                shutdown.request();
            }
        });
    }
    if let Some(goals) = goals {
        crate::follow::serve(goals, tx, busy, goal_joints, goal_clock, shutdown.clone()).await;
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

/// `/diagnostics` once a second ([`crate::health`] decides each status).
fn report_health(
    node: &mut RosNode,
    watch: Arc<LoopWatch>,
    busy: Arc<AtomicBool>,
    latest: Arc<Mutex<Latest>>,
    managed: Option<Managed>,
    live: Option<tokio::sync::watch::Receiver<PlayerParams>>,
    p: PlayerParams,
) -> anyhow::Result<()> {
    let thresholds = {
        let (live, fixed) = (live.clone(), p.diagnostics);
        move || live.as_ref().map_or(fixed, |l| l.borrow().diagnostics)
    };
    let now = thresholds.clone();
    let mut seen = 0;
    watch.take();
    node.report_diagnostics(
        move || thresholds().loss(),
        move || {
            let d = now();
            let window = watch.take();
            let playing = busy.load(Ordering::SeqCst);
            let (status, statuses) = {
                let l = latest.lock().expect("not poisoned");
                (l.status.clone(), l.statuses)
            };
            let [setpoint, device, lifecycle] = crate::health::CHECKS;
            let mut checks = vec![
                (
                    setpoint,
                    crate::health::setpoint_loop(&window, playing, 1.0 / p.rate_hz, &d),
                ),
                (
                    device,
                    crate::health::device(status.as_ref(), statuses - seen),
                ),
            ];
            seen = statuses;
            if let Some(m) = &managed {
                checks.push((lifecycle, crate::health::lifecycle(m.state())));
            }
            checks
        },
    )?;
    Ok(())
}

/// The core's hook for a lifecycle transition; configure checks the parameters as they are now.
fn run_hook(
    playback: &mut Playback,
    live: &Option<tokio::sync::watch::Receiver<PlayerParams>>,
    p: &PlayerParams,
    through: State,
    from: State,
) -> Outcome {
    let now = live.as_ref().map(|l| l.borrow().clone());
    let params = now.as_ref().unwrap_or(p);
    crate::managed::hook(playback, through, from, || {
        params.validate().map(|_| ()).map_err(|e| e.to_string())
    })
}

fn gone() -> Outcome {
    Outcome::Error("the player's execution thread has stopped".into())
}

/// A one-shot player starts when the device's state and status (and the profile, when one is
/// required) have arrived, or after 30 s: the core then says what is missing.
fn wait_until_ready(latest: &Mutex<Latest>, require_profile: bool, shutdown: &Shutdown) {
    let t0 = Instant::now();
    let ready = |l: &Latest| {
        l.joints.is_some() && l.status.is_some() && (l.profile.is_some() || !require_profile)
    };
    while !ready(&latest.lock().expect("not poisoned"))
        && t0.elapsed() < Duration::from_secs(30)
        && !shutdown.is_requested()
    {
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn log_periods(clock: &PeriodicLoop) {
    if let Some(ps) = clock.run_period_stats() {
        tracing::info!(
            "setpoint period over the exercise: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} \
             periods, {} late of {} cycles)",
            ps.p50 * 1e3,
            ps.p99 * 1e3,
            ps.max * 1e3,
            ps.count,
            clock.late_cycles,
            clock.cycles,
        );
    }
}
