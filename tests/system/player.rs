//! agree_impedance_player on the simulated exoskeleton: a learned trajectory with a passive
//! patient, trajectories refused before any motion or slowed down, a killed player (the device
//! holds; every command it sent was inside the limits), and a resisting patient.

use agree_bag::{BagReader, Filter};
use agree_msgs::agree_msgs::msg::{ExerciseOutcome, ExoStatus, ImpedanceCommand};
use agree_system_tests::{
    assert_inside_device_limits, bin, domain, node_command, outcome, player_once, project_root,
    reach_csv, recorded, recorder, run, Proc,
};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The HMM trajectory learned from the repository's simulated demonstrations.
fn learned(dir: &Path) -> PathBuf {
    let mut c = Command::new(bin("agree_hmm_learner"));
    c.current_dir(project_root()).args([
        "learn",
        "--input",
        "bags/sim_reach_table",
        "--out",
        dir.to_str().unwrap(),
    ]);
    run(c, Duration::from_secs(120)).expect_success();
    dir.join("trajectory.csv")
}

fn exo(domain: u16, args: &[&str]) -> Proc {
    let mut c = node_command("agree_exo_sim", domain);
    c.args(["--ros-args"]).args(args);
    let p = Proc::spawn("agree_exo_sim", c);
    std::thread::sleep(Duration::from_millis(1500));
    p
}

fn player(domain: u16, file: &Path, extra: &[&str]) -> agree_system_tests::ProcOutput {
    let mut c = player_once(domain, file);
    c.args(extra);
    run(c, Duration::from_secs(60))
}

/// The next outcome on `s`, within 30 s.
async fn next_outcome<S, I, E>(s: &mut S) -> ExerciseOutcome
where
    S: futures::Stream<Item = Result<(ExerciseOutcome, I), E>> + Unpin,
    E: std::fmt::Debug,
{
    use futures::StreamExt;
    tokio::time::timeout(Duration::from_secs(30), s.next())
        .await
        .expect("an outcome in time")
        .expect("the stream goes on")
        .expect("an outcome reads")
        .0
}

#[test]
fn a_learned_trajectory_is_tracked_within_a_degree_and_ends_at_its_final_point() {
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("learned");
    let file = learned(&dir);
    let sim = exo(domain, &[]);
    let o = player(domain, &file, &[]);
    sim.signal(libc::SIGINT);
    sim.wait(Duration::from_secs(10));
    o.expect_success();
    let out = outcome(&o);
    assert_eq!(out["result"], "completed");
    for e in out["rms_tracking_error_deg"].as_array().unwrap() {
        assert!(e.as_f64().unwrap() < 1.0, "{out}");
    }
    assert!(out["final_hand_error_m"].as_f64().unwrap() < 0.005, "{out}");
    assert_eq!(out["patient_behaviour"], 0, "passive: {out}");
}

#[test]
fn out_of_range_is_refused_before_any_motion_and_too_fast_is_slowed_down() {
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("refuse");
    let sim = exo(domain, &[]);
    // The elbow to 140 deg: past the device's 125 deg.
    let far = reach_csv(&dir.join("far.csv"), [-30.0, -40.0, 0.0, 140.0], 3.0);
    let o = player(domain, &far, &[]);
    assert!(!o.status.success());
    assert!(o.stderr.contains("rejected, nothing moved"), "{}", o.stderr);
    assert!(o.stderr.contains("elbow_flexion at"), "{}", o.stderr);
    assert!(!o.stderr.contains("playing"), "{}", o.stderr);
    // 60 deg of flexion in 0.4 s: too fast for the player's share of the device limits.
    let fast = reach_csv(&dir.join("fast.csv"), [-30.0, -68.0, -13.0, 60.0], 0.4);
    let o = player(domain, &fast, &["-p", "retime:=false"]);
    assert!(!o.status.success());
    assert!(
        o.stderr.contains("speed") || o.stderr.contains("acceleration"),
        "{}",
        o.stderr
    );
    assert!(!o.stderr.contains("playing"), "{}", o.stderr);
    let o = player(domain, &fast, &[]);
    sim.signal(libc::SIGINT);
    sim.wait(Duration::from_secs(10));
    o.expect_success();
    assert!(o.stderr.contains("slowed down by"), "{}", o.stderr);
    assert_eq!(outcome(&o)["result"], "completed");
}

#[test]
fn a_killed_player_leaves_the_device_holding_and_never_sent_a_command_out_of_limits() {
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("kill");
    let bag = dir.join("bag");
    let rec = recorder(
        domain,
        &bag,
        "['/agree/impedance_command', '/agree/status']",
    );
    let sim = exo(domain, &[]);
    let file = reach_csv(&dir.join("slow.csv"), [-40.0, -60.0, -30.0, 70.0], 6.0);
    let p = Proc::spawn("agree_impedance_player", player_once(domain, &file));
    // Mid-motion: past the 1 s soft start, before the end.
    std::thread::sleep(Duration::from_secs(4));
    p.signal(libc::SIGKILL);
    p.wait(Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(1500));
    rec.signal(libc::SIGINT);
    sim.signal(libc::SIGINT);
    rec.wait(Duration::from_secs(20)).expect_success();
    sim.wait(Duration::from_secs(10));

    let r = BagReader::open(&bag).unwrap();
    let commands = r
        .messages(&Filter {
            topics: vec!["/agree/impedance_command".into()],
            ..Filter::default()
        })
        .unwrap();
    assert!(commands.len() > 1000, "{} commands", commands.len());
    let decoded: Vec<ImpedanceCommand> = recorded(&bag, "/agree/impedance_command");
    assert_inside_device_limits(&decoded);
    let last = commands.last().unwrap().log_time;
    let statuses = r
        .messages(&Filter {
            topics: vec!["/agree/status".into()],
            ..Filter::default()
        })
        .unwrap();
    let hold = statuses
        .iter()
        .filter(|s| s.log_time > last)
        .find(|s| {
            let st: ExoStatus = agree_msgs::decode(&s.data).unwrap();
            st.mode == ExoStatus::MODE_HOLD
                && st.fault_history & ExoStatus::FAULT_COMMAND_TIMEOUT != 0
        })
        .expect("the device reports the watchdog hold");
    let delay_ms = (hold.log_time - last) as f64 * 1e-6;
    eprintln!("last command to watchdog hold: {delay_ms:.1} ms");
    assert!(delay_ms < 100.0, "{delay_ms} ms");
}

#[test]
fn a_resisting_patient_aborts_to_hold_and_the_outcome_says_so() {
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("resist");
    let file = learned(&dir);
    let sim = exo(domain, &["-p", "patient.voluntary_effort:=-1.0"]);
    let o = player(domain, &file, &[]);
    sim.signal(libc::SIGINT);
    let s = sim.wait(Duration::from_secs(10));
    assert!(!o.status.success());
    let out = outcome(&o);
    assert!(
        out["result"].as_str().unwrap().starts_with("aborted"),
        "{out}"
    );
    assert_eq!(out["patient_behaviour"], 2, "resisted: {out}");
    // The device was put in hold by the player.
    assert!(
        s.stderr
            .contains("mode hold requested by /agree_impedance_player"),
        "{}",
        s.stderr
    );
}

const INFO: agree_runtime::NodeInfo = agree_runtime::NodeInfo {
    name: "test_operator",
    defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
};

/// The operator's e-stop during playback: the device stops (the e-stop passes through the
/// player, which reports it and sends nothing more), and how long the device took to report it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_estop_during_playback_stops_the_device_and_the_outcome_says_so() {
    use agree_msgs::std_msgs::msg::Bool;
    use agree_runtime::topics::{ESTOP, STATUS};
    use futures::StreamExt;
    let domain = domain();
    let dir = agree_system_tests::scratch_dir("estop");
    let file = reach_csv(&dir.join("slow.csv"), [-40.0, -60.0, -30.0, 70.0], 6.0);
    let mut config =
        agree_runtime::NodeConfig::<agree_runtime::NoParams>::from_args(&INFO, ["test_operator"])
            .unwrap();
    config.dds.domain_id = domain;
    let mut node = agree_runtime::RosNode::new(&config).unwrap();
    let estop = node.publisher(ESTOP).unwrap();
    let status = node.subscription(STATUS).unwrap();
    let sim = exo(domain, &["-p", "controller.estop_behaviour:=off"]);
    let p = Proc::spawn("agree_impedance_player", player_once(domain, &file));
    tokio::time::sleep(Duration::from_secs(3)).await;
    let sent = std::time::Instant::now();
    estop.publish(Bool { data: true }).unwrap();
    let mut s = Box::pin(status.async_stream());
    let latency = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            let (st, _) = s.next().await.unwrap().unwrap();
            if st.mode == ExoStatus::MODE_ESTOP {
                return sent.elapsed();
            }
        }
    })
    .await
    .expect("the device reports the e-stop");
    eprintln!(
        "e-stop published -> device in e-stop (motors off) reported: {:.1} ms",
        latency.as_secs_f64() * 1e3
    );
    let o = p.wait(Duration::from_secs(20));
    sim.signal(libc::SIGINT);
    sim.wait(Duration::from_secs(10));
    assert!(!o.status.success());
    assert_eq!(outcome(&o)["result"], "e-stop", "{}", o.stderr);
    assert!(latency < Duration::from_millis(100), "{latency:?}");
}

/// The node as the scheduler drives it: a profile and a target arrive, then the planned
/// trajectory; the player plays it within the patient's range and reports the outcome for that
/// target. A trajectory beyond the patient's range is rejected with the reason.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_node_plays_a_planned_trajectory_and_reports_for_its_target() {
    use agree_msgs::agree_msgs::msg::{ExerciseOutcome, ExerciseTarget, PatientProfile};
    use agree_msgs::builtin_interfaces::msg::Duration as RosDuration;
    use agree_msgs::trajectory_msgs::msg::{JointTrajectory, JointTrajectoryPoint};
    use agree_runtime::topics::{
        EXERCISE_OUTCOME, EXERCISE_TARGET, PATIENT_PROFILE, PLANNED_TRAJECTORY,
    };
    let domain = domain();
    let mut config =
        agree_runtime::NodeConfig::<agree_runtime::NoParams>::from_args(&INFO, ["test_scheduler"])
            .unwrap();
    config.dds.domain_id = domain;
    let mut node = agree_runtime::RosNode::new(&config).unwrap();
    let profiles = node.publisher(PATIENT_PROFILE).unwrap();
    let targets = node.publisher(EXERCISE_TARGET).unwrap();
    let plans = node.publisher(PLANNED_TRAJECTORY).unwrap();
    let outcomes = node.subscription(EXERCISE_OUTCOME).unwrap();
    let sim = exo(domain, &[]);
    let player = Proc::spawn(
        "agree_impedance_player",
        node_command("agree_impedance_player", domain),
    );
    tokio::time::sleep(Duration::from_secs(2)).await;
    let names: Vec<String> = agree_msgs::JOINT_NAMES
        .iter()
        .map(|s| s.to_string())
        .collect();
    let deg = |v: [f64; 4]| v.iter().map(|d: &f64| d.to_radians()).collect::<Vec<f64>>();
    profiles
        .publish(PatientProfile {
            patient_id: "p1".into(),
            joint_names: names.clone(),
            min_position: deg([-90.0, -90.0, -50.0, 5.0]),
            max_position: deg([5.0, 5.0, 40.0, 100.0]),
            limiting_posture: deg([-20.0, -70.0, 0.0, 70.0]),
            max_hand_speed: 0.45,
            healthy_hand_speed: 0.6,
            limb_length: 0.65,
            ..Default::default()
        })
        .unwrap();
    let clock = node.clock();
    let plan = |elbow_end: f64| {
        let from = [-18.0, -8.0, -13.0, 35.0];
        let to = [-30.0, -50.0, -13.0, elbow_end];
        JointTrajectory {
            // Stamped now: the player does not play what was stored before it started.
            header: agree_msgs::std_msgs::msg::Header {
                stamp: clock.now(),
                frame_id: String::new(),
            },
            joint_names: names.clone(),
            points: (0..=60)
                .map(|k| {
                    let u = k as f64 / 60.0;
                    let mj = agree_model::spline::min_jerk(u);
                    JointTrajectoryPoint {
                        positions: (0..4)
                            .map(|i| (from[i] + (to[i] - from[i]) * mj).to_radians())
                            .collect(),
                        time_from_start: RosDuration::from_secs_f64(3.0 * u),
                        ..Default::default()
                    }
                })
                .collect(),
        }
    };
    let target = |id: u32| ExerciseTarget {
        patient_id: "p1".into(),
        exercise: "reach_target".into(),
        target_id: id,
        ..Default::default()
    };
    let mut s = Box::pin(outcomes.async_stream());
    targets.publish(target(7)).unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    plans.publish(plan(80.0)).unwrap();
    let o = next_outcome(&mut s).await;
    assert_eq!(o.result, ExerciseOutcome::RESULT_COMPLETED, "{o:?}");
    assert_eq!(
        (o.target_id, o.patient_id.as_str(), o.exercise.as_str()),
        (7, "p1", "reach_target")
    );
    assert!(
        o.rms_tracking_error.iter().all(|e| e.to_degrees() < 1.0),
        "{o:?}"
    );
    assert!(o.final_hand_error < 0.005, "{o:?}");
    // The elbow to 110 deg: inside the device, past this patient's 100 deg.
    targets.publish(target(8)).unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    plans.publish(plan(110.0)).unwrap();
    let o = next_outcome(&mut s).await;
    assert_eq!(o.result, ExerciseOutcome::RESULT_REJECTED, "{o:?}");
    assert_eq!(o.target_id, 8);
    assert!(o.reason.contains("elbow_flexion"), "{}", o.reason);
    tokio::task::block_in_place(|| follow_joint_trajectory_from_an_independent_client(domain));
    // A gain set through the parameter services is the next exercise's (without the client,
    // config/impedance_player.yaml's stays).
    let commands = node
        .subscription(agree_runtime::topics::IMPEDANCE_COMMAND)
        .unwrap();
    let stiffness = tokio::task::block_in_place(|| parameters_from_an_independent_client(domain))
        .unwrap_or_else(|| vec![250.0, 250.0, 120.0, 120.0]);
    while let Ok(Some(_)) = commands.take() {}
    targets.publish(target(9)).unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    plans.publish(plan(80.0)).unwrap();
    // The goals' outcomes came first.
    let o = loop {
        let o = next_outcome(&mut s).await;
        if o.exercise != "follow_joint_trajectory" {
            break o;
        }
    };
    assert_eq!(
        (o.result, o.target_id),
        (ExerciseOutcome::RESULT_COMPLETED, 9),
        "{o:?}"
    );
    let mut last = Vec::new();
    while let Ok(Some((c, _))) = commands.take() {
        last.push(c);
    }
    assert!(last.len() > 10, "{} commands", last.len());
    for c in &last {
        assert_eq!(c.stiffness, stiffness);
    }
    player.signal(libc::SIGINT);
    let p = player.wait(Duration::from_secs(10));
    sim.signal(libc::SIGINT);
    sim.wait(Duration::from_secs(10));
    p.expect_success();
    // The log level set through the parameter services took effect in the running node.
    if agree_system_tests::python_with("cyclonedds").is_ok() {
        assert!(
            p.stderr.contains("[DEBUG]") && p.stderr.contains("log_level: now debug"),
            "{}",
            p.stderr
        );
    }
}

/// The same player and simulator, driven as MoveIt or rqt would: FollowJointTrajectory goals
/// from Cyclone DDS speaking rmw_cyclonedds's wire protocol (tests/python/fjt_client.py). The
/// patient's elbow range ends at 100 deg; the arm starts at rest where the plan above ended.
fn follow_joint_trajectory_from_an_independent_client(domain: u16) {
    let test = "follow_joint_trajectory_from_an_independent_client";
    let py = match agree_system_tests::python_with("cyclonedds") {
        Ok(py) => py,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let mut c = std::process::Command::new(py);
    c.arg(agree_system_tests::project_root().join("tests/python/fjt_client.py"))
        .args(["--domain", &domain.to_string()])
        .args([
            "--action",
            "/agree_impedance_player/follow_joint_trajectory",
        ])
        .args(["--beyond-elbow-deg", "110"]);
    let out = agree_system_tests::run(c, Duration::from_secs(90));
    let r = out.expect_success().json();
    println!("{test}: {r}");
    const SUCCEEDED: i64 = 4;
    const CANCELED: i64 = 5;
    const ABORTED: i64 = 6;
    let far = &r["beyond_range"];
    // Refused with the code and the validation's words, before anything moved.
    assert_eq!(far["status"], ABORTED, "{far}");
    assert_eq!(far["error_code"], -1, "{far}");
    let why = far["error_string"].as_str().unwrap();
    assert!(why.contains("elbow_flexion"), "{why}");
    assert!(far["moved_deg"].as_f64().unwrap() < 0.2, "{far}");
    let reach = &r["reach"];
    assert_eq!(reach["accepted"], true, "{reach}");
    assert_eq!(reach["status"], SUCCEEDED, "{reach}");
    assert_eq!(reach["error_code"], 0, "{reach}");
    assert_eq!(
        reach["second_goal_accepted"], false,
        "one goal at a time: {reach}"
    );
    // Feedback at about 50 Hz over a 3 s reach, in the device's joint order.
    assert!(reach["feedback"].as_u64().unwrap() > 100, "{reach}");
    let hz = reach["feedback_hz"].as_f64().unwrap();
    assert!((40.0..=60.0).contains(&hz), "{reach}");
    assert_eq!(
        reach["feedback_joint_names"],
        serde_json::json!(agree_msgs::JOINT_NAMES)
    );
    // Tracked inside the goal's 0.1 rad path tolerance and ended inside its 0.02 rad.
    assert!(
        reach["max_feedback_error_deg"].as_f64().unwrap() < 2.0,
        "{reach}"
    );
    assert!(
        reach["final_error_deg"].as_f64().unwrap() < 0.02f64.to_degrees(),
        "{reach}"
    );
    let cancel = &r["cancel"];
    assert_eq!(cancel["accepted"], true, "{cancel}");
    assert_eq!(cancel["cancel_return_code"], 0, "{cancel}");
    assert_eq!(cancel["goals_canceling"], 1, "{cancel}");
    assert_eq!(cancel["status"], CANCELED, "{cancel}");
    assert!(
        cancel["speed_when_cancelled"].as_f64().unwrap() > 0.05,
        "mid-motion: {cancel}"
    );
    assert!(cancel["speed_after"].as_f64().unwrap() < 0.05, "{cancel}");
    assert_eq!(
        cancel["device_mode_after"],
        agree_msgs::agree_msgs::msg::ExoStatus::MODE_HOLD as i64,
        "{cancel}"
    );
    // As joint_trajectory_controller: both arrive at their point's time (2 s), plus the
    // player's settling at the end (it holds the final point until the arm is there), not
    // after a soft start of 1 s (3 s and more before) nor early (the one point in 1 s before).
    for shape in ["moveit_shaped", "one_point"] {
        let g = &r[shape];
        assert_eq!(g["status"], SUCCEEDED, "{shape}: {g}");
        let s = g["seconds"].as_f64().unwrap();
        assert!((1.95..2.9).contains(&s), "{shape} took {s} s: {g}");
        // No goal tolerance given: the impedance-held arm ends near, not at, the point.
        assert!(g["final_error_deg"].as_f64().unwrap() < 1.5, "{shape}: {g}");
        assert!(
            g["moved_deg"].as_f64().unwrap() > 8.0,
            "{shape} did not move: {g}"
        );
    }
}

/// rclcpp's parameter services on the running player, through Cyclone DDS
/// (tests/python/param_client.py): describe, get, a gain set, refusals with their reasons.
/// The passive-assisted stiffness it set; None when the client is not installed.
fn parameters_from_an_independent_client(domain: u16) -> Option<Vec<f64>> {
    let test = "parameters_from_an_independent_client";
    let py = match agree_system_tests::python_with("cyclonedds") {
        Ok(py) => py,
        Err(why) => {
            agree_system_tests::skip(test, &why);
            return None;
        }
    };
    let stiffness = "gains.passive_assisted.stiffness";
    let steps = serde_json::json!([
        {"describe": [stiffness, "rate_hz", "motion.transition_share"]},
        {"get": [stiffness]},
        {"set": {stiffness: [200.0, 200.0, 100.0, 100.0]}},
        {"set": {"motion.transition_share": 5.0}},
        {"set": {"rate_hz": 500.0}},
        {"set": {"mode": "fast"}},
        {"get": [stiffness]},
        {"list": []},
        {"set": {"log_level": "debug"}},
        {"set": {"log_level": "loud"}},
    ]);
    let r =
        agree_system_tests::cyclone_parameter_steps(&py, domain, "/agree_impedance_player", &steps);
    println!("{test}: {r}");
    let a = &r["answers"];
    let d = &a[0];
    assert_eq!(d[0]["read_only"], false, "{d}");
    assert_eq!(d[0]["type"], 8, "double array: {d}");
    assert!(
        d[0]["description"]
            .as_str()
            .unwrap()
            .contains("Impedance per mode"),
        "{d}"
    );
    assert_eq!(d[1]["read_only"], true, "{d}");
    assert_eq!(d[1]["range"], serde_json::json!([[100.0, 5000.0]]), "{d}");
    assert_eq!(d[2]["range"], serde_json::json!([[0.05, 1.0]]), "{d}");
    assert_eq!(a[1], serde_json::json!([[250.0, 250.0, 120.0, 120.0]]));
    assert_eq!(a[2][0]["successful"], true, "{a}");
    let refused = |k: usize, part: &str| {
        let x = &a[k][0];
        assert_eq!(x["successful"], false, "{x}");
        assert!(x["reason"].as_str().unwrap().contains(part), "{x}");
    };
    refused(3, "floating point range");
    refused(
        4,
        "parameter 'rate_hz' cannot be set because it is read-only",
    );
    refused(5, "passive_assisted");
    assert_eq!(a[6], serde_json::json!([[200.0, 200.0, 100.0, 100.0]]));
    let names = a[7]["names"].as_array().unwrap();
    assert!(
        names.len() > 20 && names.contains(&serde_json::json!(stiffness)),
        "{}",
        a[7]
    );
    // The runtime's own: the log level changes at once; a level rcl does not know is refused.
    assert_eq!(a[8][0]["successful"], true, "{a}");
    refused(9, "expected debug, info, warn, error or fatal");
    assert_eq!(
        r["events"],
        serde_json::json!([
            {"node": "/agree_impedance_player", "changed": [stiffness]},
            {"node": "/agree_impedance_player", "changed": ["log_level"]}
        ])
    );
    Some(vec![200.0, 200.0, 100.0, 100.0])
}
