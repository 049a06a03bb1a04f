//! The therapy session across two hosts, as a clinic would run it: the simulator (the device)
//! and the impedance player on a device host, the recorder, learner, scheduler and session on a
//! clinic host, discovery with `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`. The hosts are network
//! namespaces joined by a veth pair (`support::hosts`), so everything between them crosses it.
//!
//! The session runs secured under Enforce with every node in its enclave. The 1 kHz
//! `/joint_states` stream is measured on the clinic host while it runs (loss, latency, rate), and
//! a capture of every interface of both hosts must not show a joint name. The unsecured control
//! streams without a session and must show them. The two tests take turns: two at once would
//! share two cores.

use agree_system_tests::hosts::{Host, TwoHosts};
use agree_system_tests::{domain, node_command, project_root, skip, Proc};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The suite's nodes of one host, started by the therapy session's launch file, at `nice`.
fn launch(host: &Host, domain: u16, args: &[String], keystore: Option<&Path>, nice: i32) -> Proc {
    let mut c = node_command("agree_launch", domain);
    // SAFETY: setpriority(2) in the forked child before exec; the nodes inherit it.
    unsafe {
        c.pre_exec(move || {
            if libc::setpriority(libc::PRIO_PROCESS, 0, nice) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    c.current_dir(project_root())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
        .args(args);
    if let Some(ks) = keystore {
        c.args([
            "secure:=true".to_string(),
            format!("keystore:={}", ks.display()),
        ]);
    }
    host.enter(&mut c);
    Proc::spawn_watched(&format!("agree_launch ({} host)", host.name), c)
}

/// tcpdump on every interface of each host (loopback and the veth), into `dir`.
struct Wire {
    caps: Vec<(Proc, PathBuf)>,
}

impl Wire {
    fn capture(hosts: &TwoHosts, dir: &Path) -> Option<Wire> {
        if Command::new("tcpdump").arg("--version").output().is_err() {
            skip("wire capture", "tcpdump is not installed");
            return None;
        }
        let caps = [&hosts.device, &hosts.clinic]
            .into_iter()
            .map(|host| {
                let pcap = dir.join(format!("{}.pcap", host.name));
                // Niced and buffered: it must not take the cycles the 1 kHz loops need.
                let mut c = Command::new("nice");
                c.args(["-n", "19", "tcpdump", "-i", "any", "-w"])
                    .arg(&pcap)
                    .arg("udp");
                host.enter(&mut c);
                let p = Proc::spawn_watched("tcpdump", c);
                p.wait_for_line(&["listening on any"], 1, Duration::from_secs(10))
                    .expect("tcpdump listens");
                (p, pcap)
            })
            .collect();
        Some(Wire { caps })
    }

    /// The device host's capture and the clinic host's.
    fn stop(self) -> (Vec<u8>, Vec<u8>) {
        let mut bytes = self.caps.into_iter().map(|(cap, pcap)| {
            cap.signal(libc::SIGINT);
            cap.wait(Duration::from_secs(10));
            std::fs::read(pcap).expect("the capture")
        });
        (bytes.next().unwrap(), bytes.next().unwrap())
    }
}

/// The two hosts, for one test at a time (None: skipped, with the reason printed).
fn take_hosts(domain: u16, what: &str) -> Option<(std::sync::MutexGuard<'static, ()>, TwoHosts)> {
    // The two hosts are one pair of namespaces; and the device host's loops run on SCHED_FIFO.
    let turn = agree_system_tests::timed_turn();
    match TwoHosts::new(domain) {
        Ok(h) => Some((turn, h)),
        Err(why) => {
            skip(what, &why);
            None
        }
    }
}

fn shows(haystack: &[u8], needle: &str) -> bool {
    haystack
        .windows(needle.len())
        .any(|w| w == needle.as_bytes())
}

/// `agree_topic hz` of the simulator's /joint_states on the clinic host: 5000 samples after the
/// reader's join.
fn read_stream(hosts: &TwoHosts, domain: u16, keystore: Option<&Path>) -> serde_json::Value {
    let mut hz = node_command("agree_topic", domain);
    hz.env("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET").args([
        "hz",
        "/joint_states",
        // Secured, what the reader missed while its keys were exchanged comes late, repaired
        // (rustdds patch 7): up to 300 ms late 1.3 s after the join; the first 3 s are that
        // reader's join, not the stream.
        "--skip",
        "3000",
        "--count",
        "5000",
        "--timeout",
        "60",
        "--json",
    ]);
    if let Some(ks) = keystore {
        // The recorder's enclave: it may read /joint_states.
        agree_system_tests::secured(&mut hz, ks, "/agree/recorder");
    }
    hosts.clinic.enter(&mut hz);
    let stream = Proc::spawn("agree_topic", hz).wait(Duration::from_secs(90));
    stream.expect_success();
    stream.json()
}

#[cfg(feature = "security")]
/// What one session across the hosts left behind.
struct Crossed {
    clinic: agree_system_tests::ProcOutput,
    device: agree_system_tests::ProcOutput,
    /// `agree_topic hz` of /joint_states on the clinic host, as JSON.
    stream: serde_json::Value,
    /// Bytes the clinic's veth received and sent.
    clinic_link: (u64, u64),
    /// The captures of the device host and the clinic host (None: no tcpdump).
    wire: Option<(Vec<u8>, Vec<u8>)>,
}

#[cfg(feature = "security")]
fn session_across(domain: u16, keystore: Option<&Path>) -> Option<Crossed> {
    let (_turn, hosts) = take_hosts(domain, "the session across two hosts")?;
    let tmp = tempfile::tempdir().unwrap();
    // The case study's policy, trained before the session and found by the scheduler in its
    // patient state. Trained in the session, the clinic's scheduler spends 55-110 s of the two
    // shared cores while the device host plays the learned exercise: a load no real device host
    // shares with its clinic. The session test trains at start.
    let state = tmp.path().join("scheduler");
    let kept = state.join("case_study_policy");
    std::fs::create_dir_all(&kept).unwrap();
    for f in std::fs::read_dir(agree_system_tests::case_study_policy()).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, kept.join(f.file_name().unwrap())).unwrap();
    }
    let wire = Wire::capture(&hosts, tmp.path());
    let out = tmp.path().join("session");

    // Two real hosts do not share their CPUs; these share two cores. As on a device host the
    // control loops run on SCHED_FIFO, and the clinic's nodes run niced, so its bursts (the
    // learner comparing every method as the learned exercise starts) cannot starve the device's
    // DDS threads either (a 94 ms stall of the player's loop without this).
    let device = launch(
        &hosts.device,
        domain,
        &["clinic:=false".into(), "realtime:=true".into()],
        keystore,
        0,
    );
    for node in ["agree_exo_sim", "agree_impedance_player"] {
        device
            .wait_for_line(&[node, " up (domain"], 1, Duration::from_secs(60))
            .unwrap_or_else(|| panic!("{node} is not up:\n{}", device.output_so_far()));
    }
    let clinic = launch(
        &hosts.clinic,
        domain,
        &[
            "device:=false".into(),
            format!("output:={}", out.display()),
            format!("state_dir:={}", state.display()),
            "scheduled_exercises:=1".into(),
            // A second 1 kHz reader on the clinic's two cores, for pictures nobody looks at
            // here: the session test covers the state publisher.
            "visualize:=false".into(),
        ],
        keystore,
        10,
    );
    // The stream while the session runs: 5 s of the simulator's 1 kHz, read on the clinic host
    // during the demonstrations (past the start-up's handshakes).
    clinic
        .wait_for_line(&["repetition 1 recorded"], 1, Duration::from_secs(90))
        .unwrap_or_else(|| panic!("no demonstration recorded:\n{}", clinic.output_so_far()));
    let stream = read_stream(&hosts, domain, keystore);

    // Longer than the session's own timeout (170 s), so a stuck session reports itself.
    let clinic = clinic.wait(Duration::from_secs(240));
    device.signal(libc::SIGINT);
    let device = device.wait(Duration::from_secs(30));
    let clinic_link = hosts.clinic.link_bytes();
    let wire = wire.map(Wire::stop);
    Some(Crossed {
        stream,
        clinic,
        device,
        clinic_link,
        wire,
    })
}

#[cfg(feature = "security")]
/// The session completed, each node on its host, the stream crossed the veth whole.
///
/// Secured, a delivery fault is allowed when it is named as one and not counted against the
/// patient: on these two shared cores the secured simulator still missed the player's
/// impedance commands for 50 ms in 1 of 3 runs after rustdds patch 12 (in 5 of 5 before it),
/// an open problem.
fn check(c: &Crossed, secured: &str) {
    c.clinic.expect_success();
    c.device.expect_success();
    let out = &c.clinic.stdout;
    let faults: Vec<&str> = out.lines().filter(|l| l.contains("fault: ")).collect();
    let completed = out.contains("therapy session completed in")
        || (out.contains("therapy session completed with")
            && faults
                .iter()
                .all(|f| f.contains("(not counted against the patient)")));
    assert!(
        completed,
        "the session did not complete ({secured}):\n{out}\n-- the device host:\n{}{}",
        c.device.stdout, c.device.stderr
    );
    for f in &faults {
        eprintln!("{secured}: {}", f.trim());
    }
    let said = |o: &agree_system_tests::ProcOutput| format!("{}{}", o.stdout, o.stderr);
    let (device, clinic) = (said(&c.device), said(&c.clinic));
    for node in ["agree_exo_sim", "impedance_player"] {
        assert!(
            device.contains(&format!("{node} up (domain"))
                && device.contains(&format!("discovery Subnet, system time, {secured}")),
            "{node} on the device host, {secured}:\n{device}"
        );
    }
    for node in [
        "agree_recorder",
        "agree_hmm_learner",
        "agree_rl_scheduler",
        "therapy_session",
    ] {
        assert!(
            clinic.contains(&format!("{node} up (domain"))
                && !device.contains(&format!("[{node}]")),
            "{node} on the clinic host only:\n{clinic}"
        );
    }
    assert!(
        clinic.contains("policy from") && !clinic.contains("training a"),
        "the scheduler did not use the trained policy in its state_dir:\n{clinic}"
    );
    let realtime = device.matches("thread on SCHED_FIFO").count();
    eprintln!("{secured}: {realtime} of the device's 2 loops on SCHED_FIFO");
    // A minute of 1 kHz joint states alone is several MB; all of it came over the veth.
    check_stream(&c.stream, c.clinic_link, secured, 5_000_000);
}

/// The 1 kHz stream crossed the veth whole: every sample, at the simulator's rate.
fn check_stream(s: &serde_json::Value, clinic_link: (u64, u64), secured: &str, min_rx: u64) {
    eprintln!(
        "/joint_states across the veth ({secured}): {s}; clinic veth rx {} B, tx {} B",
        clinic_link.0, clinic_link.1
    );
    assert_eq!(s["received"], 5000, "{s}");
    assert_eq!(s["lost"], 0, "{s}");
    assert_eq!(s["publishers"], 1, "{s}");
    let rate = s["rate_hz"].as_f64().unwrap();
    assert!((rate - 1000.0).abs() <= 20.0, "rate {rate} Hz: {s}");
    assert!(clinic_link.0 > min_rx, "rx {clinic_link:?}");
}

/// The unsecured control of the secured session's wire check: the device host alone, its
/// stream read on the clinic host and its joint names in plaintext on both hosts' wires. (The
/// unsecured session itself runs on one host in `tests/system/session.rs`; a second session
/// across the hosts cost CI 70 s.)
#[test]
fn the_unsecured_stream_crosses_two_hosts_in_plaintext() {
    let domain = domain();
    let Some((_turn, hosts)) = take_hosts(domain, "the stream across two hosts") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let wire = Wire::capture(&hosts, tmp.path());
    let device = launch(&hosts.device, domain, &["clinic:=false".into()], None, 0);
    device
        .wait_for_line(
            &["agree_exo_sim", " up (domain"],
            1,
            Duration::from_secs(60),
        )
        .unwrap_or_else(|| panic!("the simulator is not up:\n{}", device.output_so_far()));
    let stream = read_stream(&hosts, domain, None);
    device.signal(libc::SIGINT);
    device.wait(Duration::from_secs(30)).expect_success();
    // 8 s of 1 kHz joint states: about 1.5 MB.
    check_stream(&stream, hosts.clinic.link_bytes(), "unsecured", 1_000_000);
    if let Some((device, clinic)) = wire.map(Wire::stop) {
        assert!(
            shows(&device, "shoulder_abduction") && shows(&clinic, "shoulder_abduction"),
            "an unsecured stream shows its joint names on both hosts' wires"
        );
    }
}

/// Secured and enforced: every node in its enclave of a keystore made from the repository's
/// policy, and no joint name readable on either host's loopback or the veth.
#[cfg(feature = "security")]
#[test]
fn the_secured_session_completes_across_two_hosts_and_hides_its_data() {
    let domain = domain();
    let tmp = tempfile::tempdir().unwrap();
    let ks = agree_system_tests::session_keystore(tmp.path(), domain);
    let Some(c) = session_across(domain, Some(&ks)) else {
        return;
    };
    check(&c, "secured, enclave /agree/");
    let said = format!(
        "{}{}{}{}",
        c.device.stdout, c.device.stderr, c.clinic.stdout, c.clinic.stderr
    );
    for enclave in [
        "exo_sim",
        "recorder",
        "hmm_learner",
        "rl_scheduler",
        "impedance_player",
        "session",
    ] {
        assert!(
            said.contains(&format!("secured, enclave /agree/{enclave})")),
            "/agree/{enclave} did not run secured:\n{said}"
        );
    }
    // A participant joining must not stall anyone's sends (rustdds patch 7).
    let stalled = said.matches("Encoding failed").count();
    assert_eq!(
        stalled,
        0,
        "{stalled} sends failed to encode; the first: {}",
        said.lines()
            .find(|l| l.contains("Encoding failed"))
            .unwrap_or_default()
    );
    if let Some((device, clinic)) = &c.wire {
        for (host, bytes) in [("device", device), ("clinic", clinic)] {
            assert!(
                bytes.len() > 1_000_000,
                "the {host} capture holds only {} bytes",
                bytes.len()
            );
            for name in agree_msgs::JOINT_NAMES {
                assert!(
                    !shows(bytes, name),
                    "{name} in plaintext on the {host} host's wire"
                );
            }
        }
    }
}
