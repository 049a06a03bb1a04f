//! The DDS side of the session: every message the script needs goes to the conductor on one
//! thread; approved plans go out on `/agree/session/approved_trajectory`; the impedance commands
//! are checked against the latest profile as they arrive. At the end the report is written and
//! the summary printed.

use crate::conductor::{Action, Conductor, Input, Phase};
use crate::config::SessionParams;
use crate::health_log::HealthLog;
use crate::report::{write_report, Sources};
use crate::session_log::{comparison_rows, rel, CommandCheck};
use crate::summary::summary;
use agree_hmm_learner::report::Comparison;
use agree_msgs::agree_msgs::msg::{ExoStatus, PatientProfile};
use agree_msgs::diagnostic_msgs::msg::DiagnosticArray;
use agree_msgs::std_msgs::msg::Bool;
use agree_runtime::confirm::{until_confirmed, ESTOP_REPEAT};
use agree_runtime::health_node::TaskCell;
use agree_runtime::ros2_client::{MessageInfo, Publisher, Subscription};
use agree_runtime::topics::{
    DEMONSTRATIONS, DIAGNOSTICS, ESTOP, EXERCISE_OUTCOME, EXERCISE_TARGET, IMPEDANCE_COMMAND,
    LEARNED_TRAJECTORY, PATIENT_PROFILE, PLANNED_TRAJECTORY, SESSION_APPROVED_TRAJECTORY, STATUS,
};
use agree_runtime::{spawn_worker, NodeConfig, RosNode};

/// The conductor's own check on /diagnostics, beside the common ones.
pub const CHECK: &str = "session";
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

/// The learner's comparison for `exercise`, once it has been written in this session: None
/// while there is none (or it is still being written), Err when it is not a comparison.
fn read_comparison(
    dir: &Path,
    exercise: &str,
    since_unix_ns: i64,
) -> Option<(PathBuf, Result<Comparison, String>)> {
    let path = dir.join(exercise).join("report.json");
    let modified = std::fs::metadata(&path).ok()?.modified().ok()?;
    let modified_ns = modified
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?
        .as_nanos() as i64;
    if modified_ns < since_unix_ns {
        return None;
    }
    let text = std::fs::read_to_string(&path).ok()?;
    match serde_json::from_str::<Comparison>(&text) {
        Ok(c) => Some((path, Ok(c))),
        // Cut short: the learner is still writing it.
        Err(e) if e.is_eof() || e.is_syntax() => None,
        Err(e) => Some((path, Err(e.to_string()))),
    }
}

/// Raise the e-stop for each reason that arrives, until the device shows it (a single sample
/// would be lost if the device's reader had not matched yet, e.g. a device just restarted).
fn spawn_estop(
    estop: Publisher<Bool>,
    status: Subscription<ExoStatus>,
    mut reasons: tokio::sync::mpsc::UnboundedReceiver<String>,
) {
    tokio::spawn(async move {
        let mut statuses = Box::pin(status.async_stream());
        while let Some(reason) = reasons.recv().await {
            let send = || {
                if let Err(e) = estop.publish(Bool { data: true }) {
                    tracing::error!("e-stop: publish failed: {e:?}");
                }
            };
            let shown = |m: &(ExoStatus, MessageInfo)| m.0.mode == ExoStatus::MODE_ESTOP;
            match until_confirmed(send, &mut statuses, shown, ESTOP_REPEAT).await {
                Some(n) => tracing::warn!(
                    "e-stop ({reason}): the device shows it after {n} publication(s)"
                ),
                None => tracing::error!(
                    "e-stop ({reason}): the device does not show it after {} publications in \
                     {:.0} s: stop the device by hand",
                    ESTOP_REPEAT.at_most,
                    ESTOP_REPEAT.every.as_secs_f64() * f64::from(ESTOP_REPEAT.at_most)
                ),
            }
        }
    });
}

pub async fn run_node(config: NodeConfig<SessionParams>) -> anyhow::Result<()> {
    let mut node = RosNode::new(&config)?;
    // Read-only here, for ROS 2 tools (`ros2 param get/describe`).
    node.serve_parameters(&config, &[])?;
    let p = config.params.clone();
    let approved = node.publisher(SESSION_APPROVED_TRAJECTORY)?;
    let (estop_tx, estop_rx) = tokio::sync::mpsc::unbounded_channel::<String>();
    spawn_estop(node.publisher(ESTOP)?, node.subscription(STATUS)?, estop_rx);
    let shutdown = node.shutdown();
    let clock = node.clock();
    // Its timeouts and the learner's file times are wall-clock.
    if clock.is_sim() {
        anyhow::bail!("use_sim_time: the therapy session runs on system time");
    }
    let (tx, rx) = mpsc::channel::<Input>();
    node.forward(DEMONSTRATIONS, &tx, Input::Demonstrations)?;
    node.forward(LEARNED_TRAJECTORY, &tx, Input::Learned)?;
    node.forward(EXERCISE_TARGET, &tx, Input::Target)?;
    node.forward(PLANNED_TRAJECTORY, &tx, Input::Planned)?;
    node.forward(EXERCISE_OUTCOME, &tx, Input::Outcome)?;
    // The profile is needed both by the conductor and, at 1 kHz, by the command check.
    let profile: Arc<Mutex<Option<PatientProfile>>> = Arc::default();
    let commands: Arc<Mutex<CommandCheck>> = Arc::default();
    {
        let tx = tx.clone();
        let latest = profile.clone();
        node.each(PATIENT_PROFILE, move |m, _| {
            *latest.lock().expect("not poisoned") = Some(m.clone());
            tx.send(Input::Profile(m)).is_ok()
        })?;
        let profile = profile.clone();
        let commands = commands.clone();
        let estop_on_violation = p.estop_on_violation;
        node.each(IMPEDANCE_COMMAND, move |m, _| {
            let p = profile.lock().expect("not poisoned");
            let mut c = commands.lock().expect("not poisoned");
            let before = c.outside;
            c.check(&m, p.as_ref());
            if before == 0 && c.outside > 0 {
                tracing::error!(
                    "impedance command outside the patient's range: {}{}",
                    c.first_violation.as_deref().unwrap_or("?"),
                    if estop_on_violation { ": e-stop" } else { "" }
                );
                if estop_on_violation {
                    let _ =
                        estop_tx.send("an impedance command outside the patient's range".into());
                }
            }
            true
        })?;
    }
    let learner_tx = tx.clone();
    drop(tx);
    let started_ns = clock.now().to_nanos();
    // Every node's /diagnostics, for the report's list of warnings and errors, and the
    // learner's word that it could not learn the demonstrations.
    let health: Arc<Mutex<HealthLog>> = Arc::default();
    {
        let health = health.clone();
        node.each(DIAGNOSTICS, move |m: DiagnosticArray, _| {
            let at_s = rel(m.header.stamp.to_nanos(), started_ns);
            for s in m
                .status
                .iter()
                .filter(|s| crate::conductor::learner_failed(s))
            {
                let message = s.message.clone();
                let _ = learner_tx.send(Input::LearnerFailed { message, at_s });
            }
            health
                .lock()
                .expect("not poisoned")
                .observe(at_s, &m.status);
            true
        })?;
    }
    let task = TaskCell::new("the session to start");
    {
        let (task, loss) = (task.clone(), p.diagnostics);
        node.report_diagnostics(move || loss, move || vec![(CHECK, task.check())])?;
    }
    tracing::info!(
        "therapy session: {} demonstrations, then {}{} scheduled exercise(s); approved plans on {}",
        p.demonstrations,
        if p.play_learned {
            "the learned exercise and "
        } else {
            ""
        },
        p.scheduled_exercises,
        node.resolve(SESSION_APPROVED_TRAJECTORY.name)?
    );
    let worker_shutdown = shutdown.clone();
    let worker = spawn_worker("session", move || {
        let mut c = Conductor::new(p.script(), started_ns);
        let since = |c: &Conductor| c.since_start(clock.now().to_nanos());
        let mut comparison_svg = None;
        let mut comparison_warned = false;
        let mut finished = false;
        let mut phase = "";
        while !finished && !worker_shutdown.is_requested() {
            if phase != c.phase.name() {
                phase = c.phase.name();
                task.running(phase);
            }
            let input = rx.recv_timeout(Duration::from_millis(50));
            let now = since(&c);
            let mut actions = match input {
                Ok(i) => c.on_input(i, now),
                Err(mpsc::RecvTimeoutError::Timeout) => c.tick(now),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            let learner_output = p.learner_output_dir.as_deref().filter(|_| {
                c.log.comparison.is_empty()
                    && matches!(
                        c.phase,
                        Phase::LearnedExercise { .. }
                            | Phase::Scheduled { .. }
                            | Phase::Closing { .. }
                    )
            });
            if let Some(learner_output) = learner_output {
                let found = read_comparison(learner_output, &c.log.exercise, started_ns);
                if let Some((path, comparison)) = found {
                    match comparison.and_then(|r| comparison_rows(&r)) {
                        Ok(rows) => {
                            c.log.comparison = rows;
                            comparison_svg = Some(path.with_file_name("comparison.svg"));
                            actions.extend(c.on_input(Input::ComparisonReady, now));
                        }
                        Err(e) if !comparison_warned => {
                            comparison_warned = true;
                            tracing::warn!("{}: {e}", path.display());
                        }
                        Err(_) => {}
                    }
                }
            }
            for a in actions {
                match a {
                    Action::Approve(mut plan) => {
                        // Stamped at approval: a player started after the scheduler
                        // published it would otherwise take it for an old one.
                        plan.header.stamp = clock.now();
                        if let Err(e) = approved.publish(plan) {
                            tracing::error!("approved trajectory: publish failed: {e:?}");
                        }
                    }
                    Action::Finish => finished = true,
                }
            }
        }
        // Stopped from outside (SIGINT) unless finished: the report says how far it got.
        let now = since(&c);
        c.close(commands.lock().expect("not poisoned").clone(), now);
        c.log.health = health.lock().expect("not poisoned").clone();
        match &c.log.failure {
            None => task.done("the session ran to its end"),
            Some(f) => task.failed(format!("the therapy session failed: {f}")),
        }
        let dir = p
            .report_dir
            .clone()
            .unwrap_or_else(|| PathBuf::from("therapy_session_report"));
        let sources = Sources {
            bag: p.bag.clone(),
            comparison_svg,
            assessment_profile: p.assessment_profile.clone(),
            previous_profile: p.previous_profile.clone(),
        };
        let result = write_report(&dir, &c.log, &sources)
            .map_err(anyhow::Error::from)
            .and_then(|path| {
                print!("{}", summary(&c.log, p.bag.as_deref(), &path));
                match &c.log.failure {
                    None => Ok(()),
                    Some(f) => Err(anyhow::anyhow!("the therapy session failed: {f}")),
                }
            });
        result
    })?;
    let result = worker.await?;
    shutdown.request();
    result
}
