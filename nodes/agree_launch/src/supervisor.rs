//! Runs a launch description: one process per node, output prefixed with the node's name,
//! SIGINT/SIGTERM forwarded, children reaped, respawn, and the launch's exit status.

use crate::ament::AmentIndex;
use crate::bringup::{Answer, Bringup, Next};
use crate::launch_file::{LaunchDescription, NodeSpec, ParamEntry};
#[cfg(feature = "dds")]
use crate::manager::Manager;

/// Built without DDS, the launcher cannot bring lifecycle_nodes up: it says so.
#[cfg(not(feature = "dds"))]
struct Manager;

#[cfg(not(feature = "dds"))]
impl Manager {
    fn new(_: &[String], _: impl Fn(&str) -> Option<String>) -> Result<Manager, String> {
        Err("agree_launch was built without its `dds` feature".into())
    }

    async fn call(&self, _: usize, _: crate::bringup::Step) -> Answer {
        Answer::Unreachable("agree_launch was built without its `dds` feature".into())
    }

    fn show(&self, _: crate::bringup::Progress) {}
}
use serde_yaml_ng::{Mapping, Value};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::Command;
use tokio::sync::mpsc;

/// How long children get after SIGINT before SIGTERM, and again before SIGKILL (as ros2 launch).
const ESCALATION: Duration = Duration::from_secs(5);

/// Find a node's executable as `ros2 launch` does: `lib/<pkg>/<exec>` of the first prefix on
/// `AMENT_PREFIX_PATH` that registers `pkg`; for a package no prefix registers (a source tree),
/// next to `agree_launch` itself, then on PATH.
pub fn resolve_executable(
    pkg: &str,
    exec: &str,
    own_dir: Option<&Path>,
    index: &AmentIndex,
) -> Result<PathBuf, String> {
    if let Some(p) = index.executable(pkg, exec)? {
        return Ok(p);
    }
    if let Some(dir) = own_dir {
        let p = dir.join(exec);
        if p.is_file() {
            return Ok(p);
        }
    }
    if let Some(path) = std::env::var_os("PATH") {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(exec);
            if p.is_file() {
                return Ok(p);
            }
        }
    }
    Err(format!(
        "cannot find executable `{exec}` (package `{pkg}` is in no prefix of AMENT_PREFIX_PATH; \
         looked in {} and on PATH); build it with `cargo build --release` or install it with \
         scripts/install-ament",
        own_dir.map_or("-".into(), |d| d.display().to_string())
    ))
}

/// The node's command line after the executable: its own args, then `--ros-args` with name,
/// namespace, parameter files (inline values are written to `param_dir` in order) and remaps.
pub fn command_args(
    spec: &NodeSpec,
    index: usize,
    param_dir: &Path,
) -> std::io::Result<Vec<String>> {
    let mut out = spec.args.clone();
    let mut ros = Vec::new();
    if let Some(name) = &spec.name {
        ros.extend(["-r".to_string(), format!("__node:={name}")]);
    }
    if let Some(ns) = &spec.namespace {
        let ns = if ns.starts_with('/') {
            ns.clone()
        } else {
            format!("/{ns}")
        };
        ros.extend(["-r".to_string(), format!("__ns:={ns}")]);
    }
    // Consecutive inline values go into one file, so the order of files and values is kept.
    let mut pending = Mapping::new();
    let mut files = 0;
    let mut flush = |pending: &mut Mapping, ros: &mut Vec<String>| -> std::io::Result<()> {
        if pending.is_empty() {
            return Ok(());
        }
        files += 1;
        let path = param_dir.join(format!("{index}_{}_{files}.yaml", spec.label()));
        let mut body = Mapping::new();
        body.insert(
            "ros__parameters".into(),
            Value::Mapping(std::mem::take(pending)),
        );
        let mut doc = Mapping::new();
        doc.insert("/**".into(), Value::Mapping(body));
        let text = serde_yaml_ng::to_string(&doc).map_err(std::io::Error::other)?;
        std::fs::File::create(&path)?.write_all(text.as_bytes())?;
        ros.extend(["--params-file".to_string(), path.display().to_string()]);
        Ok(())
    };
    for p in &spec.params {
        match p {
            ParamEntry::Value { name, value } => {
                pending.insert(Value::String(name.clone()), value.clone());
            }
            ParamEntry::File(path) => {
                flush(&mut pending, &mut ros)?;
                ros.extend(["--params-file".to_string(), path.display().to_string()]);
            }
        }
    }
    flush(&mut pending, &mut ros)?;
    for (from, to) in &spec.remaps {
        ros.extend(["-r".to_string(), format!("{from}:={to}")]);
    }
    if spec.lifecycle.is_some() {
        // Last, over every file: the launcher (or the user) brings a lifecycle_node up.
        ros.extend(["-p".to_string(), "autostart:=false".to_string()]);
    }
    if !ros.is_empty() {
        out.push("--ros-args".into());
        out.extend(ros);
    }
    Ok(out)
}

fn log(msg: &str) {
    eprintln!("[agree_launch] {msg}");
}

struct Running {
    spec: NodeSpec,
    program: PathBuf,
    args: Vec<String>,
    pid: Option<u32>,
}

enum Event {
    Exited(usize, std::process::ExitStatus),
}

/// The latest lifecycle warning of each node, by index: the words a refused transition has.
type Reasons = Arc<Mutex<BTreeMap<usize, String>>>;

fn spawn(
    i: usize,
    r: &mut Running,
    tx: &mpsc::UnboundedSender<Event>,
    reasons: &Reasons,
) -> std::io::Result<()> {
    let mut cmd = Command::new(&r.program);
    cmd.args(&r.args)
        .envs(r.spec.env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        // Its own process group: a terminal's Ctrl-C reaches only the launcher, which forwards
        // it once (a node that got SIGINT twice would exit at once).
        .process_group(0)
        .kill_on_drop(true);
    let launcher = std::process::id();
    // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid, _exit).
    unsafe {
        cmd.pre_exec(move || {
            // If the launcher dies without its cleanup (SIGKILL, a crash), its nodes get SIGTERM
            // and shut down instead of running on as orphans. The signal follows the thread that
            // spawned the child: the runtime's main or worker threads, which live as long as the
            // launcher.
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            // The launcher may have died before the prctl took effect.
            if libc::getppid() as u32 != launcher {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn()?;
    let label = r.spec.label().to_string();
    for stream in [
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>),
    ]
    .into_iter()
    .flatten()
    {
        let label = label.clone();
        let reasons = reasons.clone();
        tokio::spawn(async move {
            let mut lines = BufReader::new(stream).lines();
            while let Ok(Some(line)) = lines.next_line().await {
                if let Some(why) = crate::bringup::reason_in_log(&line) {
                    reasons.lock().expect("not poisoned").insert(i, why);
                }
                println!("[{label}] {line}");
            }
        });
    }
    r.pid = child.id();
    log(&format!(
        "process started [{label}, pid {}]",
        r.pid.unwrap_or(0)
    ));
    let tx = tx.clone();
    // The wait runs in its own task; `Running` keeps only the pid for signals.
    tokio::spawn(async move {
        let status = child.wait().await;
        if let Ok(st) = status {
            let _ = tx.send(Event::Exited(i, st));
        }
    });
    Ok(())
}

/// The node's fully qualified name as it will announce it: its namespace and its name (the
/// executable's, as the suite's nodes name themselves, when the entry gives none).
fn fully_qualified(spec: &NodeSpec) -> String {
    let ns = spec.namespace.as_deref().unwrap_or("").trim_matches('/');
    let name = spec.name.as_deref().unwrap_or(&spec.exec);
    if ns.is_empty() {
        format!("/{name}")
    } else {
        format!("/{ns}/{name}")
    }
}

fn signal_all(procs: &[Running], sig: i32) {
    for r in procs {
        if let Some(pid) = r.pid {
            // SAFETY: kill(2) on a child we started; an exited child gives ESRCH, which is fine.
            unsafe {
                libc::kill(pid as i32, sig);
            }
        }
    }
}

/// Start every node and supervise until all have exited. Returns the launch's exit code:
/// 0 when every node that ended did so cleanly (or was asked to stop), 1 otherwise.
pub async fn run(desc: LaunchDescription, own_dir: Option<PathBuf>) -> anyhow::Result<i32> {
    let param_dir = std::env::temp_dir().join(format!("agree_launch_{}", std::process::id()));
    std::fs::create_dir_all(&param_dir)?;
    let index = AmentIndex::from_env();
    let mut procs = Vec::new();
    for (i, spec) in desc.nodes.iter().enumerate() {
        let program = resolve_executable(&spec.pkg, &spec.exec, own_dir.as_deref(), &index)
            .map_err(anyhow::Error::msg)?;
        let args = command_args(spec, i, &param_dir)?;
        procs.push(Running {
            spec: spec.clone(),
            program,
            args,
            pid: None,
        });
    }
    let (tx, mut rx) = mpsc::unbounded_channel();
    let reasons: Reasons = Arc::default();
    for (i, r) in procs.iter_mut().enumerate() {
        spawn(i, r, &tx, &reasons)?;
    }
    // The lifecycle_nodes to bring up, in the launch file's order.
    let managed: Vec<usize> = procs
        .iter()
        .enumerate()
        .filter(|(_, r)| r.spec.lifecycle.is_some_and(|l| l.autostart))
        .map(|(i, _)| i)
        .collect();
    let mut bringup = Bringup::new(
        managed
            .iter()
            .map(|&i| fully_qualified(&procs[i].spec))
            .collect(),
    );
    let manager = if managed.is_empty() {
        None
    } else {
        let env: BTreeMap<String, String> = procs[managed[0]].spec.env.iter().cloned().collect();
        match Manager::new(bringup.nodes(), |k| {
            env.get(k).cloned().or_else(|| std::env::var(k).ok())
        }) {
            Ok(m) => Some(m),
            Err(e) => {
                log(&format!(
                    "lifecycle bring-up: no node of its own: {e}; stopping all nodes"
                ));
                signal_all(&procs, libc::SIGINT);
                None
            }
        }
    };
    let mut next = match &manager {
        Some(m) => {
            let next = bringup.start();
            m.show(bringup.progress(&next));
            next
        }
        None if managed.is_empty() => Next::Done,
        None => Next::Stop(crate::bringup::Failure {
            node: bringup.nodes()[0].clone(),
            step: crate::bringup::Step::Configure,
            why: "the launcher could not join DDS".into(),
        }),
    };
    use tokio::signal::unix::{signal, SignalKind};
    let mut sigint = signal(SignalKind::interrupt())?;
    let mut sigterm = signal(SignalKind::terminate())?;
    let mut failed = false;
    let mut shutting_down = false;
    let mut escalation = 0u8;
    let mut next_escalation = tokio::time::Instant::now() + Duration::from_secs(3600 * 24 * 365);
    if let Next::Stop(f) = &next {
        log(&f.to_string());
        failed = true;
        shutting_down = true;
        next_escalation = tokio::time::Instant::now() + ESCALATION;
    }
    while procs.iter().any(|r| r.pid.is_some()) {
        let call = async {
            match (&next, &manager) {
                (Next::Call { node, step }, Some(m)) => (*node, m.call(*node, *step).await),
                _ => std::future::pending().await,
            }
        };
        tokio::select! {
            (n, answer) = call, if !shutting_down => {
                let i = managed[n];
                let answer = match answer {
                    // Its own words, from its log, when it refused.
                    Answer::Refused(None) => {
                        tokio::time::sleep(Duration::from_millis(200)).await;
                        Answer::Refused(reasons.lock().expect("not poisoned").get(&i).cloned())
                    }
                    Answer::Unreachable(why) if procs[i].pid.is_none() => Answer::Unreachable(
                        format!("its process ended ({why}); see its log above"),
                    ),
                    other => other,
                };
                let unanswered = matches!(answer, Answer::Unreachable(_));
                next = bringup.answered(answer);
                if let Some(m) = &manager {
                    m.show(bringup.progress(&next));
                }
                match &next {
                    Next::Done => log(&format!(
                        "lifecycle bring-up: {} active",
                        bringup.nodes().join(", ")
                    )),
                    Next::Stop(f) => {
                        log(&f.to_string());
                        // A node still running that did not answer: what its threads do.
                        if let (Some(pid), true) = (procs[i].pid, unanswered) {
                            if let Some(stacks) = crate::stacks::of(pid) {
                                log(&format!("{}'s threads, not answering:\n{stacks}", f.node));
                            }
                        }
                        failed = true;
                        shutting_down = true;
                        signal_all(&procs, libc::SIGINT);
                        next_escalation = tokio::time::Instant::now() + ESCALATION;
                    }
                    Next::Call { .. } => {}
                }
            }
            Some(Event::Exited(i, status)) = rx.recv() => {
                let r = &mut procs[i];
                r.pid = None;
                let label = r.spec.label().to_string();
                let clean = status.success();
                use std::os::unix::process::ExitStatusExt;
                let by_signal = matches!(status.signal(), Some(libc::SIGINT | libc::SIGTERM | libc::SIGKILL));
                if clean {
                    log(&format!("process has finished cleanly [{label}]"));
                } else if shutting_down && by_signal {
                    log(&format!("process stopped by signal [{label}, {status}]"));
                } else {
                    log(&format!("process has died [{label}, {status}, cmd '{} {}']",
                        r.program.display(), r.args.join(" ")));
                }
                if shutting_down {
                    // Ending by the signal we sent (a node still starting has no handler yet),
                    // or after an escalation, is what was asked for; an error exit is not.
                    if !clean && !by_signal && escalation == 0 {
                        failed = true;
                    }
                } else if r.spec.respawn {
                    tokio::time::sleep(Duration::from_secs_f64(r.spec.respawn_delay_s)).await;
                    log(&format!("respawning [{label}]"));
                    spawn(i, r, &tx, &reasons)?;
                } else if !clean || r.spec.shutdown_on_exit {
                    if clean {
                        log(&format!("[{label}] exited with on_exit: shutdown: stopping all nodes"));
                    } else {
                        failed = true;
                        log(&format!("[{label}] is not restartable: stopping all nodes"));
                    }
                    // A managed node that ended before the bring-up was done: which, and why.
                    let why = reasons.lock().expect("not poisoned").get(&i).cloned();
                    let ended = managed.iter().position(|&m| m == i).and_then(|n| {
                        bringup.process_ended(n, why.unwrap_or_else(|| format!("{status}; see its log above")))
                    });
                    if let Some(f) = ended {
                        log(&f.to_string());
                        next = Next::Stop(f);
                    }
                    shutting_down = true;
                    signal_all(&procs, libc::SIGINT);
                    next_escalation = tokio::time::Instant::now() + ESCALATION;
                }
            }
            name = async {
                tokio::select! {
                    _ = sigint.recv() => "SIGINT",
                    _ = sigterm.recv() => "SIGTERM",
                }
            } => {
                if shutting_down {
                    log(&format!("{name} again: killing all nodes"));
                    escalation = 2;
                    signal_all(&procs, libc::SIGKILL);
                } else {
                    log(&format!("{name}: stopping all nodes"));
                    shutting_down = true;
                    signal_all(&procs, libc::SIGINT);
                    next_escalation = tokio::time::Instant::now() + ESCALATION;
                }
            }
            _ = tokio::time::sleep_until(next_escalation), if shutting_down => {
                escalation += 1;
                let sig = if escalation == 1 { libc::SIGTERM } else { libc::SIGKILL };
                log(&format!("nodes still running after {} s: sending {}", ESCALATION.as_secs(),
                    if sig == libc::SIGTERM { "SIGTERM" } else { "SIGKILL" }));
                signal_all(&procs, sig);
                next_escalation = tokio::time::Instant::now() + ESCALATION;
            }
        }
    }
    let _ = std::fs::remove_dir_all(&param_dir);
    Ok(if failed { 1 } else { 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_line_carries_name_namespace_params_and_remaps() {
        let dir = std::env::temp_dir().join(format!("agree_launch_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let spec = NodeSpec {
            pkg: "p".into(),
            exec: "agree_exo_sim".into(),
            name: Some("exo".into()),
            namespace: Some("left".into()),
            args: vec!["simulate".into()],
            params: vec![
                ParamEntry::Value {
                    name: "rate_hz".into(),
                    value: Value::from(500.0),
                },
                ParamEntry::File("/cfg/a.yaml".into()),
                ParamEntry::Value {
                    name: "motion.center".into(),
                    value: Value::from(vec![1.0, 2.0]),
                },
            ],
            remaps: vec![("/joint_states".into(), "/js".into())],
            respawn: false,
            respawn_delay_s: 0.0,
            shutdown_on_exit: false,
            env: Vec::new(),
            lifecycle: None,
        };
        let a = command_args(&spec, 0, &dir).unwrap();
        assert_eq!(&a[..4], ["simulate", "--ros-args", "-r", "__node:=exo"]);
        assert_eq!(&a[4..6], ["-r", "__ns:=/left"]);
        assert_eq!(a[6], "--params-file");
        assert_eq!(&a[8..10], ["--params-file", "/cfg/a.yaml"]);
        assert_eq!(&a[12..], ["-r", "/joint_states:=/js"]);
        // The written files are ROS 2 parameter files the runtime reads back.
        let mut set = agree_runtime::params::ParamSet::new();
        set.add_file(Path::new(&a[7]), "/left/exo").unwrap();
        set.add_file(Path::new(&a[11]), "/left/exo").unwrap();
        assert_eq!(set.get("rate_hz"), Some(&Value::from(500.0)));
        assert_eq!(set.get("motion.center"), Some(&Value::from(vec![1.0, 2.0])));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn missing_executable_is_named() {
        let e = resolve_executable(
            "agree_no_such_node",
            "agree_no_such_node",
            Some(Path::new("/nonexistent")),
            &AmentIndex::default(),
        )
        .unwrap_err();
        assert!(
            e.contains("agree_no_such_node") && e.contains("/nonexistent"),
            "{e}"
        );
    }
}
