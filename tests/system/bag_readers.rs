//! Bags written by the suite open in the tools ROS 2 users have: Python `rosbags` (directory) and
//! `mcap_ros2` (file), every message decoded and equal to what was written. A bag written by
//! `rosbags`' own Writer reads back through `agree_bag info` and `play`. Skips with a printed reason
//! where Python or the packages are missing (`.ci/run` installs them).

use agree_bag::{BagWriter, WriterOptions};
use agree_msgs::agree_msgs::msg::{ExoStatus, LearnedTrajectory};
use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_msgs::testgen::{Gen, Random};
use agree_runtime::topics::{JOINT_STATES, LEARNED_TRAJECTORY, STATUS};
use agree_system_tests::{domain, node_command, project_root, python_with, run, skip, spawn_hz};
use std::process::Command;
use std::time::Duration;

fn python() -> Option<std::path::PathBuf> {
    match python_with("rosbags, mcap_ros2") {
        Ok(p) => Some(p),
        Err(reason) => {
            skip("bag_readers", &reason);
            None
        }
    }
}

#[test]
fn suite_bags_open_in_rosbags_and_mcap_ros2() {
    let Some(py) = python() else { return };
    let dir = agree_system_tests::scratch("ours");
    let mut w = BagWriter::create(
        &dir,
        WriterOptions {
            max_file_duration_ns: Some(2_000_000_000),
            ..WriterOptions::default()
        },
    )
    .unwrap();
    let js = w
        .add_typed_topic::<JointState>("/joint_states", vec![JOINT_STATES.qos])
        .unwrap();
    let st = w
        .add_typed_topic::<ExoStatus>("/agree/status", vec![STATUS.qos])
        .unwrap();
    let lt = w
        .add_typed_topic::<LearnedTrajectory>(
            "/agree/learned_trajectory",
            vec![LEARNED_TRAJECTORY.qos],
        )
        .unwrap();
    let mut g = Gen::new(3);
    let mut expected = Vec::new();
    let t0: i64 = 1_700_000_000_000_000_000;
    for i in 0..3000i64 {
        let t = t0 + i * 1_000_000;
        let m = JointState {
            header: Header {
                stamp: Time::from_nanos(t),
                frame_id: "agree_base".into(),
            },
            name: agree_msgs::JOINT_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
            position: vec![i as f64 * 1e-3, -0.5, 0.25 + i as f64 * 1e-6, 1.0],
            velocity: vec![0.1, -0.2, 0.3, -0.4],
            effort: vec![0.01 * i as f64, 0.0, -1.5, 2.25],
        };
        w.write(js, t as u64, t as u64, &agree_msgs::encode(&m).unwrap())
            .unwrap();
        expected.push(serde_json::json!({
            "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec, "frame_id": m.header.frame_id,
            "name": m.name, "position": m.position, "velocity": m.velocity, "effort": m.effort,
        }));
        if i % 100 == 0 {
            let mut s = ExoStatus::random(&mut g);
            s.message = format!("status {i}");
            s.loop_period_p50 = 0.001;
            s.loop_period_p99 = 0.0012;
            s.loop_period_max = 0.002;
            w.write(st, t as u64, t as u64, &agree_msgs::encode(&s).unwrap())
                .unwrap();
        }
    }
    let mut learned = LearnedTrajectory {
        method: "hmm".into(),
        ..Default::default()
    };
    learned.trajectory.joint_names = vec!["a".into()];
    learned.metrics.njs = vec![18.97];
    w.write(
        lt,
        (t0 + 3_000_000_000) as u64,
        (t0 + 3_000_000_000) as u64,
        &agree_msgs::encode(&learned).unwrap(),
    )
    .unwrap();
    w.finish().unwrap();
    let exp = dir.with_extension("expected.json");
    let counts = serde_json::json!({"/joint_states": 3000, "/agree/status": 30, "/agree/learned_trajectory": 1});
    std::fs::write(
        &exp,
        serde_json::json!({"counts": counts, "joint_states": expected}).to_string(),
    )
    .unwrap();

    let out = Command::new(&py)
        .arg(project_root().join("tests/python/check_bag.py"))
        .args(["verify", dir.to_str().unwrap(), exp.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("\"ok\": true"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_file(&exp).ok();
}

#[test]
fn a_rosbags_bag_reads_back_and_plays() {
    let domain = domain();
    let Some(py) = python() else { return };
    let dir = agree_system_tests::scratch("theirs");
    let out = Command::new(&py)
        .arg(project_root().join("tests/python/check_bag.py"))
        .args(["write", dir.to_str().unwrap(), "300"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let mut info = node_command("agree_bag", domain);
    info.args(["info", dir.to_str().unwrap()]);
    let info = run(info, Duration::from_secs(30));
    info.expect_success();
    assert!(
        info.stdout
            .contains("Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 300"),
        "{}",
        info.stdout
    );
    assert!(
        info.stdout.contains("Duration:          2.990000000s"),
        "{}",
        info.stdout
    );

    let r = agree_bag::BagReader::open(&dir).unwrap();
    let msgs = r.messages(&agree_bag::Filter::default()).unwrap();
    let last: JointState = agree_msgs::decode(&msgs[299].data).unwrap();
    assert_eq!(last.position, vec![0.299, -0.299, 0.25, 1.0]);
    assert_eq!(last.header.frame_id, "rosbags");

    // Played onto DDS at 3x: a subscriber gets every message.
    let hz = spawn_hz(domain, "/joint_states", 300, 40);
    let mut play = node_command("agree_bag", domain);
    play.args([
        "play",
        dir.to_str().unwrap(),
        "--rate",
        "3",
        "--delay",
        "1.5",
    ]);
    let play = run(play, Duration::from_secs(40));
    play.expect_success();
    let s = hz.wait(Duration::from_secs(40));
    s.expect_success();
    let j = s.json();
    assert_eq!(j["received"], 300, "{j}");
    assert_eq!(j["last"]["header"]["frame_id"], "rosbags", "{j}");
    let rate = j["rate_hz"].as_f64().unwrap();
    assert!(
        (rate - 300.0).abs() < 30.0,
        "played at {rate} Hz, expected 3 x 100 Hz"
    );
    std::fs::remove_dir_all(&dir).ok();
}
