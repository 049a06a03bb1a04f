//! The therapy session end to end: the README's main command (`agree_launch` with no file runs
//! launch_scripts/therapy_session.launch.yaml), shortened to two scheduled exercises. Everything
//! is checked from the session bag, not from what the session node says about itself: five
//! demonstrations, the learned trajectory within 1 s of the last one's end, a step on the ladder,
//! and every impedance command inside the patient's range and the device's limits. The bag also
//! opens in rosbags and mcap_ros2 (skipped without them).
//!
//! The second scheduled exercise meets a fault: the player is stopped (SIGSTOP) for 200 ms in the
//! middle of it. The device holds on its watchdog, the outcome is a fault that says what
//! happened, the ladder does not move on it, and the session completes saying so.

use agree_bag::{BagReader, Filter};
use agree_model::ArmModel;
use agree_msgs::agree_msgs::msg::ExoStatus;
use agree_msgs::agree_msgs::msg::{
    DemonstrationSet, ExerciseOutcome, ExerciseTarget, ImpedanceCommand, LearnedTrajectory,
    PatientProfile,
};
use agree_msgs::diagnostic_msgs::msg::DiagnosticArray;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::trajectory_msgs::msg::JointTrajectory;
use agree_system_tests::{
    bin, decode_all, domain, node_command, project_root, python_with, skip, Proc,
};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

/// The stamp of the last impedance command sent at or before `t_ns`.
fn commands_before(bag: &BagReader, t_ns: i64) -> i64 {
    decode_all::<ImpedanceCommand>(bag, "/agree/impedance_command")
        .iter()
        .map(|(_, c)| c.header.stamp.to_nanos())
        .filter(|s| *s <= t_ns)
        .max()
        .expect("commands before the fault")
}

/// Stops the player for 200 ms in the middle of the `nth` exercise it plays. Returns when the
/// stop began, ns since the epoch.
fn stop_the_player_during(run: &Proc, nth: usize) -> i64 {
    let line = run
        .wait_for_line(
            &["[agree_impedance_player]", ": playing "],
            nth,
            Duration::from_secs(170),
        )
        .unwrap_or_else(|| {
            panic!(
                "the player never played exercise {nth}:\n{}",
                run.output_so_far()
            )
        });
    // "...: playing 3.12 s (1.00 s soft start) in ...": past the soft start, before the end.
    let soft: f64 = line
        .rsplit(": playing ")
        .next()
        .and_then(|r| r.split('(').nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no soft start in {line:?}"));
    std::thread::sleep(Duration::from_secs_f64(soft + 0.6));
    let players = run.children_named("agree_impedance_player");
    assert_eq!(
        players.len(),
        1,
        "one player under the launcher: {players:?}"
    );
    let stopped_at = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64;
    // SAFETY: kill(2) on the launcher's child, found above by its parent pid.
    unsafe { libc::kill(players[0] as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(200));
    unsafe { libc::kill(players[0] as i32, libc::SIGCONT) };
    stopped_at
}

/// Cyclone DDS joining the running session late, as a ROS 2 subscriber with depth 1000 to every
/// latched topic and `ros_discovery_info` (None, with a printed reason, without cyclonedds).
fn spawn_late_joiner(domain: u16) -> Option<Proc> {
    let python = match python_with("cyclonedds") {
        Ok(py) => py,
        Err(reason) => {
            skip("late-joining latched reader", &reason);
            return None;
        }
    };
    let mut c = Command::new(python);
    c.arg(project_root().join("tests/python/cyclone_peer.py"))
        .args(["latched", "--domain", &domain.to_string(), "--seconds", "5"]);
    // Latched: transient local, keep last 1 (not /rosout's history of 1000 lines).
    let latched = agree_runtime::topics::contract()
        .into_iter()
        .filter(|(_, _, qos)| qos.transient_local && qos.depth == Some(1));
    for (name, ros_type, _) in latched {
        // ROS 2's DDS names: "rt" + topic; "pkg/msg/Type" -> the peer's "pkg/Type".
        c.arg("--topic")
            .arg(format!("rt{name}={}", ros_type.replace("/msg/", "/")));
    }
    c.args([
        "--topic",
        "ros_discovery_info=rmw_dds_common/ParticipantEntitiesInfo",
    ]);
    // Watched: its pipes are read while it runs, so its log can never block it.
    Some(Proc::spawn_watched("cyclone late joiner", c))
}

/// A latched topic (reliable, transient local, keep last 1) gives a late joiner its last
/// sample only, whatever the joiner's depth: as Fast DDS and Cyclone DDS writers do
/// (vendor/rustdds/AGREE_PATCHES.md, 9). By now every one of them has been written, most of
/// them many times. The joiner counts distinct writes: a second copy of one write (Cyclone's
/// reader has returned one, see cyclone_peer.py) is reported, not counted as a stale sample.
fn assert_latched_topics_deliver_their_last_sample(joiner: Proc) {
    let out = joiner.wait(Duration::from_secs(30));
    let got = out.json();
    let topics = got.as_object().expect("one JSON object");
    let latched = agree_runtime::topics::contract()
        .iter()
        .filter(|(_, _, qos)| qos.transient_local && qos.depth == Some(1))
        .count();
    assert_eq!(topics.len(), latched + 1, "{got}");
    for (topic, g) in topics {
        let (writers, before, after) = (
            g["writers"].as_u64().unwrap_or(0),
            g["before_join"].as_u64().unwrap_or(0),
            g["after_join"].as_u64().unwrap_or(0),
        );
        assert!(writers >= 1, "{topic}: {got}");
        if after == 0 {
            // Each writer (one per node on ros_discovery_info) gives exactly its last sample.
            assert_eq!(before, writers, "{topic}: {got}");
        } else {
            // Written again while the joiner matched (the status, at 10 Hz): the newer sample
            // may replace the last one before it is delivered, never add stale ones.
            assert!(before <= writers, "{topic}: {got}");
        }
    }
    let copies: Vec<_> = topics
        .iter()
        .filter(|(_, g)| g["duplicates"].as_u64().unwrap_or(0) > 0)
        .map(|(t, g)| format!("{t} x{}", g["duplicates"]))
        .collect();
    if !copies.is_empty() {
        eprintln!("late joiner: Cyclone returned a write twice on {copies:?}");
    }
    eprintln!("late joiner: {got}");
}

#[test]
fn a_shortened_therapy_session_runs_end_to_end_through_a_fault() {
    // One domain: the late joiner joins this session.
    let domain = domain();
    // The two tests of this file take turns with the other timed tests. The session's 1 s from
    // the last demonstration to the learned trajectory is its own latency on 2 cores; a test
    // beside it took a core from it (CI: 1.09 s, learning 0.35 s instead of about 0.2 s).
    let _turn = agree_system_tests::timed_turn();
    let out = agree_system_tests::scratch("session");
    let mut c = node_command("agree_launch", domain);
    // The device's loops on SCHED_FIFO, as on a device host: in CI at 3fb2385, beside the
    // course tests and the late joiner's start, the player's loop once stalled 101 ms on its
    // own, a second fault (named, not the patient's) where the test injects one.
    c.current_dir(project_root())
        .arg(format!("output:={}", out.display()))
        .arg("scheduled_exercises:=2")
        .arg("realtime:=true");
    let run = Proc::spawn_watched("agree_launch", c);
    // The learned exercise, the first scheduled one, then the fault in the second.
    // A late subscriber while the first scheduled exercise plays: every latched topic written.
    if run
        .wait_for_line(
            &["[agree_impedance_player]", ": playing "],
            2,
            Duration::from_secs(170),
        )
        .is_none()
    {
        panic!(
            "the player never played the first scheduled exercise:\n{}",
            run.output_so_far()
        );
    }
    let late_joiner = spawn_late_joiner(domain);
    let stopped_at = stop_the_player_during(&run, 3);
    // Longer than the session's own timeout (170 s), so a stuck session reports itself.
    let run = run.wait(Duration::from_secs(200));
    run.expect_success();
    // The managed device, recorder and player, brought up by the launcher in that order.
    assert!(
        run.stderr.contains(
            "lifecycle bring-up: /agree_exo_sim, /agree_recorder, /agree_impedance_player active"
        ),
        "{}",
        run.stderr
    );
    if let Some(joiner) = late_joiner {
        assert_latched_topics_deliver_their_last_sample(joiner);
    }
    let bag_dir = out.join("bag");
    let report = out.join("report/report.md");
    assert!(
        run.stdout
            .contains("therapy session completed with 1 fault(s)")
            && run.stdout.contains("  fault:  reach_target target ")
            && run
                .stdout
                .contains(&format!("bag:    {}", bag_dir.display()))
            && run
                .stdout
                .contains(&format!("report: {}", report.display())),
        "{}",
        run.stdout
    );

    // The report: every part the user reads.
    let md = std::fs::read_to_string(&report).unwrap();
    assert!(
        md.contains("1 exercise(s) ended by a fault of the device or the communication"),
        "{md}"
    );
    // /diagnostics in the report: the player's 200 ms stop, a WARN or ERROR of its setpoint
    // loop, listed with its time.
    let health = md
        .split("## Health (/diagnostics)")
        .nth(1)
        .unwrap_or_else(|| panic!("no health section:\n{md}"));
    let health = health.split("\n## ").next().unwrap();
    assert!(
        health.lines().any(|l| {
            l.contains("| agree_impedance_player: setpoint loop |")
                && (l.contains("| WARN |") || l.contains("| ERROR |"))
                && l.contains("did not run for")
        }),
        "{health}"
    );
    // Every plan was played as the scheduler validated it: the player slowed none down. (The
    // learned trajectory is the therapist's speed, which the player may slow to the patient's.)
    assert!(
        !run.stdout
            .lines()
            .any(|l| l.contains("planned target") && l.contains("slowed down")),
        "a plan was retimed by the player:\n{}",
        run.stdout
    );
    for row in [
        "| hmm |",
        "| tep |",
        "| poly |",
        "| promp |",
        "| dmp |",
        "| gmr |",
    ] {
        assert!(md.contains(row), "{row} missing from the comparison:\n{md}");
    }
    for svg in ["demonstrations.svg", "ladder.svg", "tracking.svg"] {
        let text = std::fs::read_to_string(out.join("report").join(svg)).unwrap();
        assert!(text.contains("<svg") && text.contains("polyline"), "{svg}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report/session.json")).unwrap())
            .unwrap();
    assert!(summary["failure"].is_null(), "{summary}");

    let bag = BagReader::open(&bag_dir).unwrap();
    // Every node's /diagnostics in the bag.
    let reporting: std::collections::BTreeSet<String> =
        decode_all::<DiagnosticArray>(&bag, "/diagnostics")
            .into_iter()
            .flat_map(|(_, d)| d.status)
            .filter_map(|s| s.name.split(": ").next().map(String::from))
            .collect();
    assert_eq!(
        reporting.into_iter().collect::<Vec<_>>(),
        [
            "agree_exo_sim",
            "agree_hmm_learner",
            "agree_impedance_player",
            "agree_recorder",
            "agree_rl_scheduler",
            "agree_state_publisher",
            "lifecycle_manager",
            "therapy_session"
        ]
    );
    // 1. Five demonstrations, recorded once.
    let sets = decode_all::<DemonstrationSet>(&bag, "/agree/demonstrations");
    assert_eq!(sets.len(), 1);
    let set = &sets[0].1;
    assert_eq!(set.demonstrations.len(), 5);
    assert!(set
        .demonstrations
        .iter()
        .all(|d| d.sample_time.len() > 1000));
    let last_end_ns = set
        .demonstrations
        .iter()
        .map(|d| d.header.stamp.to_nanos() + (d.sample_time.last().unwrap() * 1e9).round() as i64)
        .max()
        .unwrap();

    // 2. The learned trajectory, published (and received) within 1 s of that end.
    let learned = decode_all::<LearnedTrajectory>(&bag, "/agree/learned_trajectory");
    assert_eq!(learned.len(), 1);
    let (received, l) = &learned[0];
    let published_after = (l.header.stamp.to_nanos() - last_end_ns) as f64 * 1e-9;
    let received_after = (*received as i64 - last_end_ns) as f64 * 1e-9;
    eprintln!(
        "learned {published_after:.3} s (received {received_after:.3} s) after the last \
         demonstration; learning took {:.3} s",
        l.metrics.computation_time
    );
    assert!(
        published_after > 0.0 && published_after < 1.0 && received_after < 1.0,
        "learned {published_after:.3} s (received {received_after:.3} s) after the last demonstration"
    );
    assert_eq!(l.method, "hmm");

    // 3. The ladder moved: the targets offered after outcomes change level.
    let levels: Vec<u32> = decode_all::<ExerciseTarget>(&bag, "/agree/exercise_target")
        .iter()
        .map(|(_, t)| t.level)
        .collect();
    let steps = levels.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(steps >= 1, "levels over the session: {levels:?}");
    // The player played the learned exercise, then only what the session approved, each for
    // the target offered before its approval; the easy first levels complete.
    let outcomes = decode_all::<ExerciseOutcome>(&bag, "/agree/exercise_outcome");
    let approved = decode_all::<JointTrajectory>(&bag, "/agree/session/approved_trajectory");
    assert_eq!(approved.len(), 2);
    assert_eq!(
        outcomes.len(),
        3,
        "the learned exercise and two scheduled ones"
    );
    assert_eq!(outcomes[0].1.exercise, set.exercise);
    let targets = decode_all::<ExerciseTarget>(&bag, "/agree/exercise_target");
    for (k, (t_approved, _)) in approved.iter().enumerate() {
        let (_, offered) = targets
            .iter()
            .rev()
            .find(|(t, _)| t <= t_approved)
            .expect("a target before the approval");
        let o = &outcomes[k + 1].1;
        assert_eq!(
            (o.exercise.as_str(), o.target_id),
            (offered.exercise.as_str(), offered.target_id)
        );
        assert!(outcomes[k + 1].0 > *t_approved);
    }
    assert!(outcomes[..2]
        .iter()
        .all(|(_, o)| o.result == ExerciseOutcome::RESULT_COMPLETED));
    // The fault: named, on the device's side a watchdog hold within 50 ms of the last setpoint
    // (plus scheduling slack), and the ladder did not move on it.
    let (fault_at, fault) = &outcomes[2];
    assert_eq!(fault.result, ExerciseOutcome::RESULT_FAULT, "{fault:?}");
    assert!(
        fault
            .reason
            .starts_with("fault: the player did not run for"),
        "{}",
        fault.reason
    );
    let last_before = commands_before(&bag, stopped_at + 50_000_000);
    let hold = decode_all::<ExoStatus>(&bag, "/agree/status")
        .into_iter()
        .map(|(_, s)| s)
        .find(|s| {
            s.header.stamp.to_nanos() > last_before
                && s.mode == ExoStatus::MODE_HOLD
                && s.mode_requested_by == "watchdog"
        })
        .expect("the device holds on its watchdog");
    let hold_ms = (hold.header.stamp.to_nanos() - last_before) as f64 * 1e-6;
    eprintln!(
        "session fault: {}; watchdog hold {hold_ms:.1} ms after the last setpoint",
        fault.reason
    );
    assert!(hold_ms <= 51.0 + 20.0, "hold after {hold_ms} ms");
    let faulted_level = targets
        .iter()
        .rev()
        .find(|(t, _)| *t <= approved[1].0)
        .map(|(_, t)| t.level)
        .unwrap();
    let after: Vec<u32> = targets
        .iter()
        .filter(|(t, _)| t > fault_at)
        .map(|(_, t)| t.level)
        .collect();
    assert!(
        after.iter().all(|l| *l == faulted_level),
        "a fault moved the ladder from level {faulted_level}: {after:?}"
    );

    // 4. Every impedance command inside the patient's range (the profile in force when it was
    // sent) and the device's software limits.
    let device = ArmModel::from_defaults().limits;
    let mut profiles = decode_all::<PatientProfile>(&bag, "/agree/patient_profile").into_iter();
    let mut profile: Option<(u64, PatientProfile)> = profiles.next();
    let mut next_profile = profiles.next();
    let commands = decode_all::<ImpedanceCommand>(&bag, "/agree/impedance_command");
    assert!(commands.len() > 5000, "{} commands", commands.len());
    // The session's own check saw (nearly) all of them, none outside, none unchecked.
    let checked = &summary["commands"];
    assert_eq!(
        (checked["outside"].as_u64(), checked["unchecked"].as_u64()),
        (Some(0), Some(0))
    );
    assert!(
        checked["commands"].as_u64().unwrap() as f64 >= 0.99 * commands.len() as f64,
        "{checked}"
    );
    for (k, (t, cmd)) in commands.iter().enumerate() {
        while next_profile.as_ref().is_some_and(|(tp, _)| tp <= t) {
            profile = next_profile.take();
            next_profile = profiles.next();
        }
        let (tp, p) = profile
            .as_ref()
            .expect("a profile before the first command");
        assert!(tp <= t, "command {k} before any profile");
        assert_eq!(cmd.joint_names, p.joint_names);
        for j in 0..cmd.position.len() {
            let q = cmd.position[j];
            assert!(
                q >= p.min_position[j] && q <= p.max_position[j],
                "command {k}: {} at {:.2} deg outside the patient's [{:.2}, {:.2}]",
                cmd.joint_names[j],
                q.to_degrees(),
                p.min_position[j].to_degrees(),
                p.max_position[j].to_degrees()
            );
            assert!(
                q >= device.min[j] && q <= device.max[j],
                "command {k}: device limits"
            );
            assert!(
                cmd.velocity[j].abs() <= device.max_velocity[j],
                "command {k}"
            );
        }
    }

    let mut plans: Vec<JointTrajectory> =
        decode_all::<JointTrajectory>(&bag, "/agree/planned_trajectory")
            .into_iter()
            .map(|(_, t)| t)
            .collect();
    plans.extend(approved.iter().map(|(_, t)| t.clone()));
    the_urdf_puts_the_hand_where_the_suite_does(&out, &plans);
    the_bag_shows_the_arm_and_the_exercise(&bag, &targets);
    // The windows of the two exercises the course replays: from the trajectory the player was
    // given to its outcome.
    let windows = [
        (learned[0].0, outcomes[0].0),
        (approved[0].0, outcomes[1].0),
    ];
    let stalls: Vec<f64> = windows
        .iter()
        .map(|w| worst_delivery_ms(&bag, *w))
        .collect();
    the_course_agrees_with_the_live_session(&summary, &out, &stalls);

    // The independent readers see the same bag.
    match python_with("rosbags, mcap_ros2") {
        Err(reason) => skip("session bag readers", &reason),
        Ok(py) => {
            let o = Command::new(py)
                .arg(project_root().join("tests/python/check_bag.py"))
                .args(["session", bag_dir.to_str().unwrap()])
                .output()
                .unwrap();
            let stdout = String::from_utf8_lossy(&o.stdout);
            assert!(
                o.status.success(),
                "{stdout}\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
            let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
            let mut ours = BTreeMap::new();
            for m in bag.messages(&Filter::default()).unwrap() {
                *ours.entry(m.topic.to_string()).or_insert(0u64) += 1;
            }
            let theirs: BTreeMap<String, u64> =
                serde_json::from_value(v["rosbags_counts"].clone()).unwrap();
            assert_eq!(theirs, ours, "rosbags and agree_bag disagree");
            let f = &v["facts"];
            let ends: Vec<i64> = set
                .demonstrations
                .iter()
                .map(|d| {
                    d.header.stamp.to_nanos() + (d.sample_time.last().unwrap() * 1e9).round() as i64
                })
                .collect();
            assert_eq!(f["demonstrations"][0], serde_json::json!(ends));
            assert_eq!(f["levels"], serde_json::json!(levels));
            let ours: Vec<serde_json::Value> = outcomes
                .iter()
                .map(|(_, o)| serde_json::json!([o.exercise, o.target_id, o.result]))
                .collect();
            assert_eq!(f["outcomes"], serde_json::json!(ours));
            assert_eq!(f["commands"].as_u64(), Some(commands.len() as u64));
            assert_eq!(f["commands_outside"].as_u64(), Some(0));
            assert_eq!(
                f["learned_stamps"][0].as_i64(),
                Some(l.header.stamp.to_nanos())
            );
        }
    }
    std::fs::remove_dir_all(&out).ok();
}

/// A live exercise may track more than 0.1 deg worse than the course only when a joint state or
/// a command of it reached the recorder later than this after its stamp. Here (debug build, 2
/// cores) the slowest was 6-14 ms in most runs, 29-69 ms in some; in 2 of 11 runs the live
/// tracking was 0.12-0.17 deg worse than the course's on one joint.
const DELIVERY_STALL_MS: f64 = 20.0;

/// The longest a /joint_states sample or an impedance command took from its stamp to the
/// recorder (the bag's receive time) within `window` (receive times, ns), ms.
fn worst_delivery_ms(bag: &BagReader, (from, to): (u64, u64)) -> f64 {
    let late = |received: u64, stamp: i64| (received as i64 - stamp) as f64 * 1e-6;
    let inside = |t: &u64| (from..=to).contains(t);
    let states = decode_all::<JointState>(bag, "/joint_states")
        .into_iter()
        .filter(|(t, _)| inside(t))
        .map(|(t, m)| late(t, m.header.stamp.to_nanos()));
    let commands = decode_all::<ImpedanceCommand>(bag, "/agree/impedance_command")
        .into_iter()
        .filter(|(t, _)| inside(t))
        .map(|(t, m)| late(t, m.header.stamp.to_nanos()));
    states.chain(commands).fold(0.0, f64::max)
}

/// The in-process course's first session on the same seed and profile plays what the live
/// session played, as far as this test lets the live session run undisturbed: the same targets
/// with the same results, tracking within 0.1 deg RMS per joint unless a sample of the live
/// exercise was held up in delivery ([`DELIVERY_STALL_MS`]). The live session's third
/// exercise ends in the fault this test causes (the player stopped); the course has none. The
/// course plans with the policy the live scheduler trained and kept: training is deterministic
/// for a seed (the scheduler's unit test), and the course's own training is its unit test's.
fn the_course_agrees_with_the_live_session(
    live: &serde_json::Value,
    out: &std::path::Path,
    stalls_ms: &[f64],
) {
    let dir = out.join("course");
    let o = Command::new(bin("agree_session"))
        // The live session's patient and profile (the case study), not the course's cohort
        // and assessment.
        .args([
            "course",
            "--cohort",
            "none",
            "--case-study",
            "--patients",
            "1",
            "--sessions",
            "1",
        ])
        .args(["--scheduled-exercises", "2", "--policy-dir"])
        .arg(out.join("scheduler/case_study_policy"))
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("course.json")).unwrap()).unwrap();
    assert!(
        summary["policy_dir"]
            .as_str()
            .is_some_and(|d| d.ends_with("scheduler/case_study_policy")),
        "the course did not say which policy it used: {}",
        summary["policy_dir"]
    );
    let path = dir.join("case_study_01/session_01/report/session.json");
    let course: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let ids = |v: &serde_json::Value| -> Vec<u64> {
        v["ladder"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["target_id"].as_u64().unwrap())
            .collect()
    };
    let (live_ids, course_ids) = (ids(live), ids(&course));
    eprintln!("targets offered: live {live_ids:?}, course {course_ids:?}");
    assert_eq!(live_ids[..2], course_ids[..2]);
    let exercises = |v: &serde_json::Value| v["exercises"].as_array().unwrap().clone();
    let (live_ex, course_ex) = (exercises(live), exercises(&course));
    assert_eq!((live_ex.len(), course_ex.len()), (3, 3));
    for (k, (l, c)) in live_ex.iter().zip(&course_ex).take(2).enumerate() {
        for field in ["kind", "exercise", "result"] {
            assert_eq!(l[field], c[field], "exercise {k}: {field}");
        }
        assert_eq!(
            l["target"]["target_id"], c["target"]["target_id"],
            "exercise {k}"
        );
        let rms = |v: &serde_json::Value| -> Vec<f64> {
            v["rms_tracking_error"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap().to_degrees())
                .collect()
        };
        let (lr, cr) = (rms(l), rms(c));
        eprintln!(
            "exercise {k}: RMS tracking live {lr:.3?} deg, course {cr:.3?} deg; slowest \
             delivery to the recorder {:.1} ms",
            stalls_ms[k]
        );
        let apart = (0..lr.len()).find(|&j| (lr[j] - cr[j]).abs() >= 0.1);
        let Some(j) = apart else { continue };
        // A live exercise whose joint states or commands were held up in delivery may be
        // tracked worse than the course's, which has no network; only then is it excused.
        assert!(
            lr[j] > cr[j] && stalls_ms[k] > DELIVERY_STALL_MS,
            "exercise {k} joint {j}: {lr:?} vs {cr:?}, slowest delivery {:.1} ms",
            stalls_ms[k]
        );
        eprintln!(
            "exercise {k}: joint {j} tracked {:.3} deg worse than in the course, with a sample \
             {:.1} ms late (over {DELIVERY_STALL_MS} ms)",
            lr[j] - cr[j],
            stalls_ms[k]
        );
    }
    assert_eq!(
        course_ex[2]["result"].as_u64(),
        Some(u64::from(ExerciseOutcome::RESULT_COMPLETED))
    );
}

/// The session's safety check: the first impedance command outside the patient's range raises
/// the e-stop, sent until the device's status shows it. Here the device starts only after the
/// check fired, so a single e-stop sample would have reached nobody.
#[test]
fn a_command_outside_the_patients_range_e_stops_the_device_until_it_shows_it() {
    let domain = domain();
    let _turn = agree_system_tests::timed_turn();
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a tokio runtime")
        .block_on(estop_until_the_device_shows_it(domain));
}

async fn estop_until_the_device_shows_it(domain: u16) {
    use agree_runtime::topics::{IMPEDANCE_COMMAND, PATIENT_PROFILE, STATUS};
    use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
    use futures::StreamExt;
    const INFO: NodeInfo = NodeInfo {
        name: "player_stand_in",
        defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
    };
    let tmp = tempfile::tempdir().unwrap();
    let mut session = node_command("agree_session", domain);
    session.args([
        "--ros-args".to_string(),
        "-p".into(),
        format!("report_dir:={}", tmp.path().display()),
    ]);
    let session = Proc::spawn_watched("agree_session", session);
    session
        .wait_for_line(&[" up (domain"], 1, Duration::from_secs(20))
        .expect("the session is up");

    // A stand-in for a faulty player: a profile, then a command far outside it.
    let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["player_stand_in"]).unwrap();
    config.dds.domain_id = domain;
    let mut peer = RosNode::new(&config).unwrap();
    let profile = peer.publisher(PATIENT_PROFILE).unwrap();
    let command = peer.publisher(IMPEDANCE_COMMAND).unwrap();
    let status = peer.subscription(STATUS).unwrap();
    let range = vec![-1.0; 4];
    profile
        .publish(PatientProfile {
            patient_id: "p".into(),
            joint_names: agree_msgs::JOINT_NAMES.map(String::from).to_vec(),
            min_position: range.clone(),
            max_position: range.iter().map(|r| -r).collect(),
            limiting_posture: vec![0.0; 4],
            ..Default::default()
        })
        .unwrap();
    let fired = async {
        for _ in 0..100 {
            let _ = command.publish(ImpedanceCommand {
                joint_names: agree_msgs::JOINT_NAMES.map(String::from).to_vec(),
                position: vec![0.0, 0.0, 0.0, 3.0],
                velocity: vec![0.0; 4],
                stiffness: vec![10.0; 4],
                damping: vec![1.0; 4],
                feedforward_torque: vec![0.0; 4],
                ..Default::default()
            });
            if session
                .output_so_far()
                .contains("outside the patient's range")
            {
                return true;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        false
    };
    assert!(
        fired.await,
        "the session did not see the command:\n{}",
        session.output_so_far()
    );

    // The device comes up now, in its startup hold, and must end in e-stop.
    let mut sim = node_command("agree_exo_sim", domain);
    sim.args(["--ros-args", "-p", "rate_hz:=200.0"]);
    let _sim = Proc::spawn("agree_exo_sim", sim);
    let mut statuses = Box::pin(status.async_stream());
    let estopped = tokio::time::timeout(Duration::from_secs(10), async {
        while let Some(Ok((s, _))) = statuses.next().await {
            if s.mode == ExoStatus::MODE_ESTOP {
                return s;
            }
        }
        panic!("the status stream ended");
    })
    .await
    .unwrap_or_else(|_| panic!("no e-stop in 10 s:\n{}", session.output_so_far()));
    assert!(
        estopped.message.contains("e-stop engaged by /agree/estop"),
        "{estopped:?}"
    );
    let line = session
        .wait_for_line(
            &["e-stop (", "the device shows it after"],
            1,
            Duration::from_secs(5),
        )
        .unwrap_or_else(|| panic!("{}", session.output_so_far()));
    // The first publication went out before the device existed: one alone would not have done.
    let sent: u32 = line
        .split("after ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {line:?}"));
    assert!(sent >= 2, "{line}");
}

/// The URDF the simulator prints (`agree_exo_sim urdf`, from agree_model's parameters) parsed by
/// an independent parser, yourdfpy: its `hand` link is where agree_model puts the hand, to 1 mm,
/// at every point of the trajectories the scheduler planned in the session.
fn the_urdf_puts_the_hand_where_the_suite_does(dir: &std::path::Path, plans: &[JointTrajectory]) {
    let test = "the URDF's forward kinematics";
    let py = match python_with("yourdfpy") {
        Ok(py) => py,
        Err(reason) => return skip(test, &reason),
    };
    let urdf = dir.join("agree.urdf");
    let printed = Command::new(agree_system_tests::bin("agree_exo_sim"))
        .arg("urdf")
        .output()
        .unwrap();
    assert!(printed.status.success(), "{printed:?}");
    std::fs::write(&urdf, &printed.stdout).unwrap();
    // The session's nodes run on agree_model's defaults, as this model does.
    let model = ArmModel::from_defaults();
    let names = agree_msgs::JOINT_NAMES;
    let mut csv = format!("{},hand_x,hand_y,hand_z\n", names.join(","));
    let mut postures = 0;
    for plan in plans {
        let idx: Vec<usize> = names
            .iter()
            .map(|n| plan.joint_names.iter().position(|j| j == n).unwrap())
            .collect();
        for p in &plan.points {
            let q: Vec<f64> = idx.iter().map(|&k| p.positions[k]).collect();
            let h = model.hand_position(&q);
            let row: Vec<String> = q
                .iter()
                .chain([h.x, h.y, h.z].iter())
                .map(|v| format!("{v:.17e}"))
                .collect();
            csv += &(row.join(",") + "\n");
            postures += 1;
        }
    }
    assert!(postures > 50, "{postures} planned points");
    let points = dir.join("planned_postures.csv");
    std::fs::write(&points, csv).unwrap();
    let mut c = Command::new(py);
    c.arg(project_root().join("tests/python/urdf_fk.py"))
        .args([&urdf, &points]);
    let v = agree_system_tests::run(c, Duration::from_secs(60))
        .expect_success()
        .json();
    println!("{test}: {v}");
    assert_eq!(v["postures"], postures);
    assert!(v["max_mm"].as_f64().unwrap() < 1.0, "{v}");
}

/// What Foxglove's 3D panel draws from the session bag: the URDF, the hand on /tf_static, /tf at
/// the state publisher's 20 Hz from the 1 kHz joint states, and a sphere per offered target.
fn the_bag_shows_the_arm_and_the_exercise(bag: &BagReader, targets: &[(u64, ExerciseTarget)]) {
    use agree_msgs::std_msgs::msg::String as StringMsg;
    use agree_msgs::tf2_msgs::msg::TFMessage;
    use agree_msgs::visualization_msgs::msg::{Marker, MarkerArray};
    let description = decode_all::<StringMsg>(bag, "/robot_description");
    assert_eq!(description.len(), 1);
    assert!(description[0].1.data.contains(r#"<robot name="agree">"#));
    let fixed = decode_all::<TFMessage>(bag, "/tf_static");
    assert_eq!(fixed.len(), 1);
    assert_eq!(fixed[0].1.transforms[0].child_frame_id, "hand");
    let tf = decode_all::<TFMessage>(bag, "/tf");
    let span = |v: &[(u64, TFMessage)]| {
        let stamp = |m: &TFMessage| m.transforms[0].header.stamp.to_nanos() as f64 * 1e-9;
        stamp(&v.last().unwrap().1) - stamp(&v[0].1)
    };
    let rate = (tf.len() - 1) as f64 / span(&tf);
    assert!((15.0..=20.5).contains(&rate), "/tf at {rate:.1} Hz");
    assert!(tf.iter().all(|(_, m)| m.transforms.len() == 4));
    let spheres: Vec<Marker> = decode_all::<MarkerArray>(bag, "/agree/markers")
        .into_iter()
        .flat_map(|(_, a)| a.markers)
        .filter(|m| m.r#type == Marker::SPHERE)
        .collect();
    for (_, t) in targets {
        assert!(
            spheres.iter().any(|m| m.pose.position == t.position),
            "no sphere at target {}",
            t.target_id
        );
    }
    println!(
        "the bag for Foxglove: /tf {} at {rate:.1} Hz, {} target spheres",
        tf.len(),
        spheres.len()
    );
}
