//! The DDS side of agree_exo_sim. Subscriptions forward what arrives to the control thread over a
//! channel; the control thread runs the simulation at the configured rate on the steady clock and
//! publishes `/joint_states` every cycle and `/agree/status` at its rate and on every change; while
//! the virtual patient assesses, each prompt on `/agree/assessment/prompt` with its cycle's stamp.

use crate::assessment::{prompt, AssessmentPlan};
use crate::config::ExoSimParams;
use crate::health::Snapshot;
use crate::sim::{SimEvent, Simulation};
use agree_msgs::agree_msgs::msg::{
    DemonstrationRequest, ImpedanceCommand, ModeCommand, ModeCommandMode,
};
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::{Bool, Header};
use agree_runtime::diagnostics::{Check, Level};
use agree_runtime::lifecycle::{Outcome, State};
use agree_runtime::lifecycle_node::{Hook, HookFuture, Managed};
use agree_runtime::topics::{
    ASSESSMENT_PROMPT, ESTOP, ESTOP_RELEASE, IMPEDANCE_COMMAND, JOINT_STATES, MODE, SIM_ASSESS,
    SIM_DEMONSTRATE, STATUS,
};
use agree_runtime::NodeParams;
use agree_runtime::{spawn_worker, NodeConfig, PeriodicLoop, RosNode};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// What the subscriptions hand to the control thread.
#[derive(Debug)]
enum Input {
    Mode(ModeCommand),
    Command(ImpedanceCommand),
    Estop(bool),
    EstopRelease(bool),
    Demonstrate(DemonstrationRequest),
    Assess(bool),
    /// A lifecycle transition's hook, run between two cycles; its outcome goes to `done` (the
    /// core decides what it means, [`crate::managed`]).
    Hook {
        through: State,
        from: State,
        done: tokio::sync::oneshot::Sender<Outcome>,
    },
}

pub async fn run(config: NodeConfig<ExoSimParams>) -> anyhow::Result<()> {
    let p = config.params.clone();
    let mut sim = Simulation::new(&p).map_err(anyhow::Error::msg)?;
    let mut node = RosNode::new(&config)?;
    // Read-only here, for ROS 2 tools (`ros2 param get/describe`).
    node.serve_parameters(&config, &[])?;
    let js_pub = node.publisher(JOINT_STATES)?;
    let status_pub = node.publisher(STATUS)?;
    let prompt_pub = node.publisher(ASSESSMENT_PROMPT)?;
    let shutdown = node.shutdown();
    let clock = node.clock();
    let (tx, rx) = mpsc::channel();
    node.forward(MODE, &tx, Input::Mode)?;
    node.forward(IMPEDANCE_COMMAND, &tx, Input::Command)?;
    node.forward(ESTOP, &tx, |b: Bool| Input::Estop(b.data))?;
    node.forward(ESTOP_RELEASE, &tx, |b: Bool| Input::EstopRelease(b.data))?;
    node.forward(SIM_DEMONSTRATE, &tx, Input::Demonstrate)?;
    node.forward(SIM_ASSESS, &tx, |b: Bool| Input::Assess(b.data))?;
    let managed = node.lifecycle(hook(tx.clone()))?;
    drop(tx);
    // The control thread's latest status, for /diagnostics.
    let latest: Arc<Mutex<Option<Snapshot>>> = Arc::default();
    report_health(&mut node, &p, latest.clone(), managed.clone())?;

    if p.wait_for_subscribers > 0 {
        let deadline = Instant::now() + Duration::from_secs_f64(p.wait_timeout_s);
        let topic = node.resolve(JOINT_STATES.name)?;
        tracing::info!(
            "waiting for {} {topic} subscriber(s)",
            p.wait_for_subscribers
        );
        while node.inner().subscription_count(&topic) < p.wait_for_subscribers as usize {
            if shutdown.is_requested() {
                return Ok(());
            }
            if Instant::now() > deadline {
                anyhow::bail!(
                    "no {} {topic} subscriber(s) matched within {} s (wait_timeout_s)",
                    p.wait_for_subscribers,
                    p.wait_timeout_s
                );
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    // The control loop runs on its own thread so the async runtime's scheduling cannot delay it.
    let loop_shutdown = shutdown.clone();
    let autostart = p.autostart;
    let control = spawn_worker("exo_control", move || {
        let shutdown = loop_shutdown;
        if p.realtime {
            agree_runtime::realtime::enter("control", p.realtime_priority);
        }
        if !p.autostart {
            // Managed from outside: the arm is held until a lifecycle client activates it.
            let q = sim.plant.q;
            sim.device.set_active(false, &q, 0.0);
        }
        let names = p.model.joint_names.clone();
        let mut rate = PeriodicLoop::new(Duration::from_secs_f64(1.0 / p.rate_hz));
        let status_every = Duration::from_secs_f64(1.0 / p.status_rate_hz);
        let mut last_status = Instant::now() - status_every;
        let mut published_revision = u64::MAX;
        let mut period_stats = None;
        let mut last_stats = Instant::now();
        let mut last_position = sim.plant.q;
        // The assessment under way: its prompts name its trials.
        let mut plan: Option<AssessmentPlan> = None;
        while !shutdown.is_requested() && (p.max_cycles == 0 || rate.cycles < p.max_cycles) {
            let woke = rate.wait();
            let now = sim.time();
            for input in rx.try_iter() {
                if let Some(started) = apply(&mut sim, &p, input, &last_position, now) {
                    plan = Some(started);
                }
            }
            let s = sim.step();
            // The prompts and the joint state of this cycle share its stamp.
            let stamp = clock.now();
            for e in sim.take_events() {
                log_event(&e);
                let prompt = plan
                    .as_ref()
                    .and_then(|a| prompt(&e, a, &names, stamp.clone(), &p.frame_id));
                if let Some(m) = prompt {
                    if let Err(e) = prompt_pub.publish(m) {
                        tracing::warn!("publishing an assessment prompt failed: {e:?}");
                    }
                }
            }
            last_position = s.position;
            let msg = JointState {
                header: Header {
                    stamp,
                    frame_id: p.frame_id.clone(),
                },
                name: names.clone(),
                position: s.position.to_vec(),
                velocity: s.velocity.to_vec(),
                effort: s.effort.to_vec(),
            };
            if let Err(e) = js_pub.publish(msg) {
                tracing::warn!("publishing /joint_states failed: {e:?}");
            }
            if woke - last_stats >= Duration::from_secs(1) {
                last_stats = woke;
                period_stats = rate.take_period_stats();
            }
            if woke - last_status >= status_every || sim.device.revision != published_revision {
                last_status = woke;
                published_revision = sim.device.revision;
                let mut st = sim.device.status();
                st.header = Header {
                    stamp: clock.now(),
                    frame_id: p.frame_id.clone(),
                };
                st.late_cycles = rate.late_cycles;
                if let Some(ps) = period_stats {
                    (st.loop_period_p50, st.loop_period_p99, st.loop_period_max) =
                        (ps.p50, ps.p99, ps.max);
                }
                *latest.lock().expect("not poisoned") = Some(Snapshot {
                    status: st.clone(),
                    command_age_s: sim.device.command_age(now),
                    command_timeout_s: sim.device.command_timeout_s(),
                });
                if let Err(e) = status_pub.publish(st) {
                    tracing::warn!("publishing /agree/status failed: {e:?}");
                }
            }
        }
        if let Some(ps) = rate.run_period_stats() {
            tracing::info!(
                    "loop period over the run: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} periods, {} late, {} skipped)",
                    ps.p50 * 1e3,
                    ps.p99 * 1e3,
                    ps.max * 1e3,
                    ps.count,
                    rate.late_cycles,
                    rate.skipped_cycles
                );
        }
        // Let reliable retransmissions of the last samples finish before the writers go.
        std::thread::sleep(Duration::from_millis(300));
        (rate.cycles, rate.late_cycles)
    })?;
    if autostart {
        let shutdown = shutdown.clone();
        tokio::spawn(async move {
            if let Err(why) = managed.autostart().await {
                tracing::error!("{why}");
                shutdown.request();
            }
        });
    }
    let (cycles, late) = control.await?;
    let cpu = agree_runtime::cpu::process_cpu_seconds();
    tracing::info!(
        "stopped after {cycles} cycles ({late} late); cpu {:.3} s",
        cpu.unwrap_or(f64::NAN)
    );
    Ok(())
}

/// The lifecycle's hook: handed to the control thread, which runs it between two cycles.
fn hook(tx: mpsc::Sender<Input>) -> Hook {
    let tx = Mutex::new(tx);
    Arc::new(move |through: State, from: State| -> HookFuture {
        let (done, outcome) = tokio::sync::oneshot::channel();
        let sent = tx.lock().expect("not poisoned").send(Input::Hook {
            through,
            from,
            done,
        });
        Box::pin(async move {
            let gone = || Outcome::Error("the simulator's control thread has stopped".into());
            match sent {
                Ok(()) => outcome.await.unwrap_or_else(|_| gone()),
                Err(_) => gone(),
            }
        })
    })
}

/// `/diagnostics` once a second from the control thread's latest status ([`crate::health`]).
fn report_health(
    node: &mut RosNode,
    p: &ExoSimParams,
    latest: Arc<Mutex<Option<Snapshot>>>,
    managed: Managed,
) -> anyhow::Result<()> {
    let (t, rate_hz) = (p.diagnostics, p.rate_hz);
    let mut late_before = 0;
    node.report_diagnostics(
        move || t.loss(),
        move || {
            let [control, device, lifecycle] = crate::health::CHECKS;
            let state = (lifecycle, crate::health::lifecycle(managed.state()));
            let Some(snap) = latest.lock().expect("not poisoned").clone() else {
                let starting = Check {
                    level: Level::Warn,
                    message: "the control loop has not started".into(),
                    values: Vec::new(),
                };
                return vec![(control, starting.clone()), (device, starting), state];
            };
            let checks = vec![
                (
                    control,
                    crate::health::control_loop(&snap.status, late_before, rate_hz, &t),
                ),
                (device, crate::health::device(&snap)),
                state,
            ];
            late_before = snap.status.late_cycles;
            checks
        },
    )?;
    Ok(())
}

/// Applies one input; returns the plan of an assessment it started.
fn apply(
    sim: &mut Simulation,
    p: &ExoSimParams,
    input: Input,
    q: &[f64],
    now: f64,
) -> Option<AssessmentPlan> {
    match input {
        Input::Hook {
            through,
            from,
            done,
        } => {
            let params = || p.validate().map_err(|e| e.to_string());
            let _ = done.send(crate::managed::hook(sim, through, from, params));
        }
        Input::Mode(m) => {
            let by = if m.requested_by.is_empty() {
                "unnamed"
            } else {
                m.requested_by.as_str()
            };
            // An unknown code is refused here, at the boundary, and shown in the status.
            let result = match ModeCommandMode::try_from(m.mode) {
                Ok(mode) => sim.device.request_mode(mode, by, q, now).map(|()| mode),
                Err(e) => Err(sim.device.refuse_mode(&e, by)),
            };
            match result {
                Ok(mode) => tracing::info!("mode {} requested by {by}", mode.name()),
                Err(e) => tracing::warn!("{e}"),
            }
        }
        Input::Command(c) => {
            if let Err(e) = sim.device.command(&c, now) {
                tracing::warn!("impedance command rejected: {e}");
            }
        }
        Input::Estop(true) => sim.device.set_estop(true, "/agree/estop", q, now),
        Input::Estop(false) => tracing::warn!(
            "false on /agree/estop changes nothing: publish true on /agree/estop_release to release"
        ),
        Input::EstopRelease(true) => sim.device.set_estop(false, "/agree/estop_release", q, now),
        Input::EstopRelease(false) => {}
        Input::Demonstrate(d) => {
            if let Err(e) = sim.start_demonstration(&d.exercise, d.repetitions as usize) {
                tracing::warn!("demonstration request refused: {e}");
            }
        }
        Input::Assess(true) => match sim.start_assessment() {
            Ok(plan) => return Some(plan.clone()),
            // A repeated request while the patient assesses (it is sent until confirmed).
            Err(e) => tracing::debug!("assessment request refused: {e}"),
        },
        Input::Assess(false) => {}
    }
    None
}

fn log_event(e: &SimEvent) {
    match e {
        SimEvent::DemonstrationStarted {
            exercise,
            repetitions,
        } => {
            tracing::info!("virtual therapist: demonstrating {exercise} x{repetitions}")
        }
        SimEvent::RepetitionStarted(r) => {
            tracing::info!("virtual therapist: repetition {r} started")
        }
        SimEvent::RepetitionEnded(r) => tracing::info!("virtual therapist: repetition {r} done"),
        SimEvent::DemonstrationFinished { exercise } => {
            tracing::info!("virtual therapist: {exercise} finished")
        }
        SimEvent::DemonstrationAbandoned {
            exercise,
            repetition,
        } => tracing::warn!(
            "virtual therapist: let go of {exercise}{}: the device left transparent mode",
            repetition.map_or(String::new(), |r| format!(" in repetition {r}"))
        ),
        SimEvent::AssessmentStarted { trials } => {
            tracing::info!("virtual patient: assessing, {trials} trials")
        }
        SimEvent::TrialStarted(i) => tracing::info!("virtual patient: trial {} started", i + 1),
        SimEvent::TrialEnded(i) => tracing::info!("virtual patient: trial {} done", i + 1),
        SimEvent::AssessmentFinished => tracing::info!("virtual patient: assessment finished"),
        SimEvent::AssessmentAbandoned { trial, device } => tracing::warn!(
            "virtual patient: stopped the assessment{}: the device left transparent mode ({device})",
            trial.map_or(String::new(), |i| format!(" in trial {}", i + 1))
        ),
    }
}
