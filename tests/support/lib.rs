//! Helpers for the system tests in `tests/system/`: find the suite's binaries, run nodes as
//! separate processes on a test's own DDS domain, and clean them up whatever happens.
//!
//! Run these tests through `scripts/netns-run` (the README's test command does) so DDS traffic
//! cannot leave the machine; outside it they still only use loopback (the suite's default).

mod hog;
pub mod hosts;
mod scratch;
pub mod slurm;
pub use hog::Hog;
pub use scratch::{scratch, scratch_dir, Scratch};

use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// `target/<profile>/` of the running test binary (which lives in `target/<profile>/deps/`).
pub fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let deps = exe.parent().expect("test binary has a directory");
    deps.parent().expect("deps/ has a parent").to_path_buf()
}

/// Path of one of the suite's executables, built by `cargo build --workspace --bins`
/// (the test script does that before the tests).
pub fn bin(name: &str) -> PathBuf {
    let p = target_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: build the binaries first (`cargo build --workspace --bins`, or scripts/test)",
        p.display()
    );
    p
}

/// Are we inside the isolated network namespace of `scripts/netns-run`?
pub fn in_netns() -> bool {
    std::env::var("AGREE_IN_NETNS").as_deref() == Ok("1")
}

/// The first domain [`domain`] hands out; the ones below are left to a person's own nodes.
const FIRST_DOMAIN: u16 = 20;
/// The last domain whose ports fit (7400 + 250 x domain + 249 <= 65535).
const LAST_DOMAIN: u16 = 232;

/// Domains each test process may take under cargo-nextest (the most a test asks for is 4).
const DOMAINS_PER_NEXTEST_SLOT: u16 = 16;

/// One at a time: the tests that time their own nodes on these 2 cores (the whole sessions, the
/// faults held to a 50 ms watchdog). Under cargo-nextest each test is a process of its own and
/// the same tests form the test group `timed` (.config/nextest.toml); under `cargo test` they
/// are threads of one binary and take turns on this lock. A test that failed holding it
/// poisons it; the next still runs.
pub fn timed_turn() -> std::sync::MutexGuard<'static, ()> {
    static TIMED: Mutex<()> = Mutex::new(());
    TIMED.lock().unwrap_or_else(|e| e.into_inner())
}

/// A DDS domain of this test's own: a different one at every call, so no two tests running side
/// by side share a domain, its ports, or its discovery traffic. Under `cargo test` the tests are
/// threads of one binary and take the domains in turn. Under cargo-nextest each test is a
/// process of its own, numbered by a slot (`NEXTEST_TEST_GLOBAL_SLOT`) that no test running
/// beside it holds: the slot picks the process's block of domains.
pub fn domain() -> u16 {
    use std::sync::atomic::{AtomicU16, Ordering};
    static TAKEN: AtomicU16 = AtomicU16::new(0);
    let k = TAKEN.fetch_add(1, Ordering::Relaxed);
    let slot = std::env::var("NEXTEST_TEST_GLOBAL_SLOT")
        .ok()
        .and_then(|s| s.parse::<u16>().ok());
    let (first, count) = match slot {
        None => (FIRST_DOMAIN, LAST_DOMAIN - FIRST_DOMAIN + 1),
        Some(slot) => (
            FIRST_DOMAIN + slot * DOMAINS_PER_NEXTEST_SLOT,
            DOMAINS_PER_NEXTEST_SLOT,
        ),
    };
    assert!(
        k < count && first + k <= LAST_DOMAIN,
        "more than {count} DDS domains asked for (slot {slot:?}): a test takes one per rig, \
         not per step"
    );
    first + k
}

/// A command for a suite binary on a given DDS domain, localhost only.
pub fn node_command(name: &str, domain: u16) -> Command {
    let mut c = Command::new(bin(name));
    c.env("ROS_DOMAIN_ID", domain.to_string())
        // A launch whose bring-up times out prints the silent node's stacks (agree_launch).
        .env("AGREE_STACKS_ON_HANG", "1")
        .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .env_remove("ROS_LOCALHOST_ONLY")
        .stdin(Stdio::null());
    c
}

/// A running child process that is killed when dropped (a failing test leaves no node behind).
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    /// With [`Proc::spawn_watched`]: stdout and stderr so far.
    watched: Option<[Stream; 2]>,
}

impl Proc {
    /// Spawn with stdout and stderr captured.
    pub fn spawn(name: &str, mut cmd: Command) -> Proc {
        let child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        Proc {
            name: name.to_string(),
            child: Some(child),
            watched: None,
        }
    }

    /// As [`Proc::spawn`], with stdout and stderr readable while it runs
    /// ([`Proc::wait_for_line`]).
    pub fn spawn_watched(name: &str, cmd: Command) -> Proc {
        let mut p = Proc::spawn(name, cmd);
        let child = p.child.as_mut().expect("running");
        let out = Stream::read(child.stdout.take().expect("piped"));
        let err = Stream::read(child.stderr.take().expect("piped"));
        p.watched = Some([out, err]);
        p
    }

    /// As [`Proc::spawn_watched`], once the node has said it is up (its runtime's `node ... up
    /// (domain ...)` line), for at most 30 s; a node that does not come up fails the test with
    /// what it printed.
    pub fn spawn_up(name: &str, cmd: Command) -> Proc {
        let p = Proc::spawn_watched(name, cmd);
        p.wait_for_line(&[" up (domain"], 1, Duration::from_secs(30))
            .unwrap_or_else(|| panic!("{name} is not up in 30 s:\n{}", p.output_so_far()));
        p
    }

    /// The `nth` (from 1) line of stdout or stderr containing every one of `parts`, waiting up
    /// to `timeout` (only for [`Proc::spawn_watched`]).
    pub fn wait_for_line(&self, parts: &[&str], nth: usize, timeout: Duration) -> Option<String> {
        let streams = self.watched.as_ref().expect("spawned watched");
        let deadline = Instant::now() + timeout;
        loop {
            let found = streams.iter().find_map(|s| {
                s.text
                    .lock()
                    .expect("not poisoned")
                    .lines()
                    .filter(|l| parts.iter().all(|p| l.contains(p)))
                    .nth(nth - 1)
                    .map(str::to_string)
            });
            if found.is_some() || Instant::now() > deadline {
                return found;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Everything it printed so far, stdout then stderr (only for [`Proc::spawn_watched`]).
    pub fn output_so_far(&self) -> String {
        let streams = self.watched.as_ref().expect("spawned watched");
        streams
            .iter()
            .map(|s| s.text.lock().expect("not poisoned").clone())
            .collect::<Vec<_>>()
            .join("")
    }

    /// The pids of this process's children whose command name starts with `comm` (Linux
    /// truncates it to 15 characters).
    pub fn children_named(&self, comm: &str) -> Vec<u32> {
        let parent = self.pid();
        let Ok(dir) = std::fs::read_dir("/proc") else {
            return Vec::new();
        };
        dir.flatten()
            .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
            .filter(|pid| {
                // /proc/<pid>/stat: "pid (comm) state ppid ..."; comm may hold spaces.
                let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
                    return false;
                };
                let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
                    return false;
                };
                let name = &stat[open + 1..close];
                let ppid = stat[close + 1..].split_whitespace().nth(1);
                (name == comm || (name.len() == 15 && comm.starts_with(name)))
                    && ppid == Some(&parent.to_string())
            })
            .collect()
    }

    /// Whether it has not exited yet.
    pub fn is_running(&mut self) -> bool {
        let child = self.child.as_mut().expect("not waited for");
        matches!(child.try_wait(), Ok(None))
    }

    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Send a signal (e.g. `libc::SIGTERM`).
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) with a pid we own; failure only means it already exited.
        unsafe {
            libc::kill(self.pid() as i32, sig);
        }
    }

    /// Wait for exit up to `timeout`, then return status and output; kills it on timeout.
    pub fn wait(mut self, timeout: Duration) -> ProcOutput {
        let mut child = self.child.take().expect("running");
        // Drain the pipes on threads so a chatty child never blocks on a full pipe.
        let [t_out, t_err] = match self.watched.take() {
            Some(streams) => streams.map(|s| std::thread::spawn(move || s.finish())),
            None => [
                Stream::drain(child.stdout.take().expect("piped")),
                Stream::drain(child.stderr.take().expect("piped")),
            ],
        };
        let deadline = Instant::now() + timeout;
        let (status, timed_out) = loop {
            if let Some(st) = child.try_wait().expect("try_wait") {
                break (st, false);
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                break (child.wait().expect("wait"), true);
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        ProcOutput {
            name: self.name.clone(),
            status,
            timed_out,
            stdout: t_out.join().unwrap_or_default(),
            stderr: t_err.join().unwrap_or_default(),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// One output stream of a watched child, read line by line on its own thread.
struct Stream {
    text: Arc<Mutex<String>>,
    reader: JoinHandle<()>,
}

impl Stream {
    fn read(pipe: impl Read + Send + 'static) -> Stream {
        let text = Arc::new(Mutex::new(String::new()));
        let sink = text.clone();
        let reader = std::thread::spawn(move || {
            for line in std::io::BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut b = sink.lock().expect("not poisoned");
                b.push_str(&line);
                b.push('\n');
            }
        });
        Stream { text, reader }
    }

    /// Everything, once the child closed the stream.
    fn finish(self) -> String {
        let _ = self.reader.join();
        std::mem::take(&mut *self.text.lock().expect("not poisoned"))
    }

    /// A thread that reads a pipe to its end.
    fn drain(mut pipe: impl Read + Send + 'static) -> JoinHandle<String> {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = pipe.read_to_string(&mut s);
            s
        })
    }
}

/// What a finished child left behind.
#[derive(Debug)]
pub struct ProcOutput {
    pub name: String,
    pub status: ExitStatus,
    pub timed_out: bool,
    pub stdout: String,
    pub stderr: String,
}

impl ProcOutput {
    /// Panic with both outputs unless it exited 0 in time.
    pub fn expect_success(&self) -> &Self {
        assert!(
            self.status.success() && !self.timed_out,
            "{} failed ({}{}):\n--- stdout\n{}\n--- stderr\n{}",
            self.name,
            self.status,
            if self.timed_out { ", timed out" } else { "" },
            self.stdout,
            self.stderr
        );
        self
    }

    /// The last line of stdout that parses as JSON.
    pub fn json(&self) -> serde_json::Value {
        self.stdout
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str(l).ok())
            .unwrap_or_else(|| {
                panic!(
                    "{} printed no JSON line:\n--- stdout\n{}\n--- stderr\n{}",
                    self.name, self.stdout, self.stderr
                )
            })
    }
}

/// Run a command to completion (for commands that fail before opening DDS, or short tools).
/// Every message of `topic` in `bag`, decoded, with its log time (ns).
pub fn decode_all<M: agree_msgs::RosMessage>(
    bag: &agree_bag::BagReader,
    topic: &str,
) -> Vec<(u64, M)> {
    bag.messages(&agree_bag::Filter {
        topics: vec![topic.to_string()],
        ..agree_bag::Filter::default()
    })
    .unwrap()
    .into_iter()
    .map(|m| {
        let msg = agree_msgs::decode::<M>(&m.data)
            .unwrap_or_else(|e| panic!("{topic}: a message does not decode: {e:?}"));
        (m.log_time, msg)
    })
    .collect()
}

pub fn run(mut cmd: Command, timeout: Duration) -> ProcOutput {
    let name = format!("{:?}", cmd.get_program());
    let _ = &mut cmd;
    Proc::spawn(&name, cmd).wait(timeout)
}

/// Output of a command, for quick checks.
pub fn output_of(cmd: &mut Command) -> Output {
    cmd.output().expect("run command")
}

/// The project's root directory (where the workspace Cargo.toml is).
pub fn project_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The case study's policy, as `agree_rl_scheduler train --profile config/patient_case_study.yaml`
/// writes it with the default parameters: trained once for every test and test run of a build
/// (20 s of CPU each time otherwise). It is kept in `target/<profile>/test_policies/`, named by a
/// hash of the scheduler's binary (its embedded defaults) and the profile file, so a rebuilt
/// scheduler or an edited profile trains afresh.
pub fn case_study_policy() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        use std::hash::{Hash, Hasher};
        let scheduler = bin("agree_rl_scheduler");
        let profile = "config/patient_case_study.yaml";
        let mut h = std::collections::hash_map::DefaultHasher::new();
        let meta = std::fs::metadata(&scheduler).expect("the scheduler's binary");
        (meta.len(), meta.modified().ok()).hash(&mut h);
        std::fs::read(project_root().join(profile))
            .expect("the case study's profile")
            .hash(&mut h);
        let dir = target_dir()
            .join("test_policies")
            .join(format!("case_study_{:016x}", h.finish()));
        if dir.join("policy.json").exists() {
            return dir;
        }
        // Trained beside it and renamed: a test process never sees half a policy.
        let partial = dir.with_extension(format!("partial{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&partial);
        let mut train = Command::new(&scheduler);
        train
            .args(["train", "--profile", profile, "--out"])
            .arg(&partial)
            .current_dir(project_root());
        run(train, Duration::from_secs(300)).expect_success();
        if std::fs::rename(&partial, &dir).is_err() {
            // Another test process trained it meanwhile: the same policy (training is
            // deterministic).
            let _ = std::fs::remove_dir_all(&partial);
        }
        dir
    })
}

/// A Python interpreter that has `module`, preferring the project's `.venv` (set up by `.ci/run`),
/// or the reason there is none (printed by tests that then skip).
pub fn python_with(module: &str) -> Result<PathBuf, String> {
    let mut candidates = vec![project_root().join(".venv/bin/python")];
    if let Ok(p) = std::env::var("AGREE_PYTHON") {
        candidates.insert(0, PathBuf::from(p));
    }
    candidates.push(PathBuf::from("python3"));
    for py in &candidates {
        let ok = Command::new(py)
            .args(["-c", &format!("import {module}")])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if ok {
            return Ok(py.clone());
        }
    }
    Err(format!(
        "no Python with `{module}` (tried {}); `.ci/run` installs it into .venv",
        candidates
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

/// The answers of tests/python/param_client.py (rclcpp's parameter services through Cyclone
/// DDS, speaking rmw_cyclonedds' request header) to `steps` on `node`, with the
/// /parameter_events it saw: `{"answers": [...], "events": [...]}`.
pub fn cyclone_parameter_steps(
    py: &Path,
    domain: u16,
    node: &str,
    steps: &serde_json::Value,
) -> serde_json::Value {
    let mut c = Command::new(py);
    c.arg(project_root().join("tests/python/param_client.py"))
        .args(["--domain", &domain.to_string()])
        .args(["--node", node])
        .args(["--script", &steps.to_string()]);
    run(c, Duration::from_secs(60)).expect_success().json()
}

/// Where tests/python/build_interfaces.py put the interface packages that have no wheel
/// (control_msgs, tf2_msgs, agree_msgs), built for `py`'s rclpy by rosidl's generators.
pub struct RosInterfaces {
    pub python_path: PathBuf,
    pub library_path: PathBuf,
    /// Whether an earlier run of the same tree had built them already.
    pub cached: bool,
    pub seconds: f64,
}

impl RosInterfaces {
    /// `cmd` (a Python peer) importing them: their modules on PYTHONPATH, their libraries on
    /// LD_LIBRARY_PATH (the type support dispatch opens them by name).
    pub fn env(&self, cmd: &mut Command) {
        let prepend = |var: &str, dir: &Path| match std::env::var_os(var) {
            Some(old) if !old.is_empty() => {
                let mut v = dir.as_os_str().to_owned();
                v.push(":");
                v.push(old);
                v
            }
            _ => dir.as_os_str().to_owned(),
        };
        cmd.env("PYTHONPATH", prepend("PYTHONPATH", &self.python_path))
            .env(
                "LD_LIBRARY_PATH",
                prepend("LD_LIBRARY_PATH", &self.library_path),
            );
    }
}

/// The suite's interface packages for `py`'s rclpy: built once per tree (in the user's cache,
/// where `.ci/run` builds them before the tests), then found. An error says why not.
pub fn ros_interfaces(py: &Path) -> Result<RosInterfaces, String> {
    let mut c = Command::new(py);
    c.arg(project_root().join("tests/python/build_interfaces.py"));
    let out = output_of(&mut c);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(8).collect();
        return Err(format!(
            "tests/python/build_interfaces.py failed ({}): {}",
            out.status,
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("tests/python/build_interfaces.py printed no JSON: {e}"))?;
    let path = |k: &str| {
        v[k].as_str()
            .map(PathBuf::from)
            .ok_or_else(|| format!("tests/python/build_interfaces.py: no `{k}` in {v}"))
    };
    Ok(RosInterfaces {
        python_path: path("python_path")?,
        library_path: path("library_path")?,
        cached: v["cached"].as_bool().unwrap_or(false),
        seconds: v["seconds"].as_f64().unwrap_or(0.0),
    })
}

/// rclpy's Python with the suite's interfaces built for it (Err: why the test skips).
pub fn rclpy_with_interfaces() -> Result<(PathBuf, RosInterfaces), String> {
    let py = python_with("rclpy")?;
    let interfaces = ros_interfaces(&py)?;
    Ok((py, interfaces))
}

/// A suite node started as a user starts it beside stock ROS 2 peers: without
/// `RMW_IMPLEMENTATION`, `--ros-args` then `ros_args` when given; up when this returns.
pub fn spawn_plain(name: &str, domain: u16, ros_args: &[&str]) -> Proc {
    let mut c = node_command(name, domain);
    c.env_remove("RMW_IMPLEMENTATION");
    if !ros_args.is_empty() {
        c.arg("--ros-args").args(ros_args);
    }
    Proc::spawn_up(name, c)
}

/// Print why a test is skipped, so a skip is never silent.
pub fn skip(test: &str, reason: &str) {
    eprintln!("SKIPPED {test}: {reason}");
    println!("SKIPPED {test}: {reason}");
}

/// Run `cmd` secured under `Enforce`, in `enclave` of `keystore` (SROS2's variables).
pub fn secured(cmd: &mut Command, keystore: &Path, enclave: &str) {
    cmd.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", keystore)
        .args(["--ros-args", "--enclave", enclave]);
}

/// The node's log with secure discovery at `level` (`info`: its decisions on each remote
/// participant; `warn`: only what went wrong), the rest of rustdds quiet.
pub fn log_secure_discovery(cmd: &mut Command, level: &str) {
    cmd.env(
        "RUST_LOG",
        format!(
            "info,rustdds=warn,rustdds::discovery::secure_discovery={level},ros2_client=warn,\
             rustdds::dds::pubsub=off,rustdds::network::udp_sender=error"
        ),
    );
}

/// A keystore in `dir` for `domain`, with an enclave for each of the therapy session's policy
/// (config/therapy_session.policy.xml), as `agree_security generate_artifacts` makes it.
#[cfg(feature = "security")]
pub fn session_keystore(dir: &Path, domain: u16) -> PathBuf {
    let root = dir.join("keystore");
    let policy = project_root().join("config/therapy_session.policy.xml");
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("after 1970")
        .as_secs() as i64;
    agree_security::generate_artifacts(
        &root,
        &policy,
        &[],
        &agree_security::Governance::sros2_default(domain),
        now,
    )
    .expect("the session's keystore");
    root
}

/// `agree_topic hz TOPIC` on `domain`: counts `count` samples (or gives up after `timeout_s`) and
/// prints one JSON summary with the last sample.
pub fn spawn_hz(domain: u16, topic: &str, count: u64, timeout_s: u64) -> Proc {
    let mut c = node_command("agree_topic", domain);
    c.args([
        "hz",
        topic,
        "--count",
        &count.to_string(),
        "--timeout",
        &timeout_s.to_string(),
    ]);
    c.args(["--json", "--last"]);
    Proc::spawn("agree_topic", c)
}

/// `agree_exo_sim` on `domain` that starts when one `/joint_states` reader matched and stops after
/// `cycles` control cycles; `ros_args` go after `--ros-args` (e.g. `-p`, `-r`).
pub fn spawn_exo_for_cycles(domain: u16, cycles: u64, ros_args: &[&str]) -> Proc {
    let mut c = node_command("agree_exo_sim", domain);
    c.args([
        "--ros-args",
        "-p",
        &format!("max_cycles:={cycles}"),
        "-p",
        "wait_for_subscribers:=1",
    ]);
    c.args(ros_args);
    Proc::spawn("agree_exo_sim", c)
}

/// A minimum-jerk reach from the simulator's rest posture, as a CSV.
pub fn reach_csv(path: &Path, to_deg: [f64; 4], duration: f64) -> PathBuf {
    let from = [-18.0, -8.0, -13.0, 35.0];
    let mut s = String::from(
        "t_s,shoulder_abduction_rad,shoulder_flexion_rad,shoulder_rotation_rad,elbow_flexion_rad\n",
    );
    let n = (duration * 100.0) as usize;
    for k in 0..=n {
        let u = k as f64 / n as f64;
        let mj = agree_model::spline::min_jerk(u);
        s += &format!("{:.3}", k as f64 / 100.0);
        for i in 0..4 {
            s += &format!(
                ",{:.6}",
                (from[i] + (to_deg[i] - from[i]) * mj).to_radians()
            );
        }
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
    path.to_path_buf()
}

/// agree_impedance_player playing `file` once on `domain`, without a patient profile.
pub fn player_once(domain: u16, file: &Path) -> Command {
    let mut c = node_command("agree_impedance_player", domain);
    c.args([
        "--ros-args",
        "-p",
        &format!("trajectory_file:={}", file.display()),
        "-p",
        "require_profile:=false",
    ]);
    c
}

/// agree_recorder on `domain` recording `topics` (a YAML list) into `bag`.
pub fn recorder(domain: u16, bag: &Path, topics: &str) -> Proc {
    let mut c = node_command("agree_recorder", domain);
    c.args([
        "--ros-args",
        "-p",
        &format!("output:={}", bag.display()),
        "-p",
        &format!("topics:={topics}"),
    ]);
    Proc::spawn("agree_recorder", c)
}

/// Every message of `topic` in the bag, decoded.
pub fn recorded<T: serde::de::DeserializeOwned>(bag: &Path, topic: &str) -> Vec<T> {
    let r = agree_bag::BagReader::open(bag).unwrap_or_else(|e| panic!("{}: {e}", bag.display()));
    r.messages(&agree_bag::Filter {
        topics: vec![topic.into()],
        ..agree_bag::Filter::default()
    })
    .unwrap_or_else(|e| panic!("{}: {topic}: {e}", bag.display()))
    .iter()
    .map(|m| agree_msgs::decode(&m.data).unwrap_or_else(|e| panic!("{topic}: {e}")))
    .collect()
}

/// No impedance command outside the device's software limits (the model's defaults).
pub fn assert_inside_device_limits(commands: &[agree_msgs::agree_msgs::msg::ImpedanceCommand]) {
    let model = agree_model::ArmModel::from_defaults();
    for m in commands {
        for (i, q) in m.position.iter().enumerate() {
            assert!(
                *q >= model.limits.min[i] && *q <= model.limits.max[i],
                "joint {i} commanded outside the device's limits: {m:?}"
            );
        }
    }
}

/// The outcome JSON line a one-shot player prints.
pub fn outcome(o: &ProcOutput) -> serde_json::Value {
    let line = o
        .stdout
        .lines()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no outcome:\n{}\n{}", o.stdout, o.stderr));
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{line}: {e}"))
}

/// An impedance command holding the arm at `q` (device joint order) with these gains.
pub fn impedance_command(
    q: &[f64],
    stiffness: [f64; 4],
    damping: [f64; 4],
) -> agree_msgs::agree_msgs::msg::ImpedanceCommand {
    agree_msgs::agree_msgs::msg::ImpedanceCommand {
        joint_names: agree_msgs::JOINT_NAMES.map(String::from).to_vec(),
        position: q.to_vec(),
        velocity: vec![0.0; 4],
        stiffness: stiffness.to_vec(),
        damping: damping.to_vec(),
        feedforward_torque: vec![0.0; 4],
        ..Default::default()
    }
}
