//! agree_recorder against the simulated device: zero loss at 1 kHz for 60 s, a SIGKILL followed by
//! `agree_bag recover` keeps all but the last chunk interval, and a teaching session cuts the
//! virtual therapist's repetitions into a DemonstrationSet.

use agree_bag::{BagReader, Filter};
use agree_msgs::agree_msgs::msg::DemonstrationSet;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_system_tests::{domain, node_command, run, spawn_exo_for_cycles, Proc};
use std::time::{Duration, Instant};

fn recorder(domain: u16, out: &std::path::Path, extra: &[&str]) -> Proc {
    let mut c = node_command("agree_recorder", domain);
    c.args(["--ros-args", "-p", &format!("output:={}", out.display())]);
    c.args(extra);
    Proc::spawn_watched("agree_recorder", c)
}

#[test]
fn records_20_000_of_20_000_at_1khz() {
    let domain = domain();
    let bag = agree_system_tests::scratch("20s");
    let rec = recorder(domain, &bag, &[]);
    let exo = spawn_exo_for_cycles(domain, 20_000, &[]);
    exo.wait(Duration::from_secs(60)).expect_success();
    std::thread::sleep(Duration::from_millis(500));
    rec.signal(libc::SIGINT);
    let out = rec.wait(Duration::from_secs(30));
    out.expect_success();
    assert!(
        out.stderr.contains("/joint_states: 20000 received, 0 lost"),
        "{}",
        out.stderr
    );
    let r = BagReader::open(&bag).unwrap();
    let info = r.info();
    let js = info
        .topics
        .iter()
        .find(|t| t.name == "/joint_states")
        .unwrap();
    assert_eq!(js.message_count, 20_000);
    let y = r.metadata_yaml().unwrap();
    assert_eq!(y.custom_data["agree_recorder.lost./joint_states"], "0");
    assert_eq!(
        y.custom_data["agree_recorder.received./joint_states"],
        "20000"
    );
    // Receive time as log time, source time as publish time.
    let msgs = r
        .messages(&Filter {
            topics: vec!["/joint_states".into()],
            ..Filter::default()
        })
        .unwrap();
    assert!(msgs
        .iter()
        .all(|m| m.publish_time <= m.log_time + 1_000_000));
    std::fs::remove_dir_all(&bag).ok();
}

#[test]
fn sigkill_then_recover_keeps_all_but_the_last_chunk_interval() {
    let domain = domain();
    let bag = agree_system_tests::scratch("kill");
    let rec = recorder(domain, &bag, &[]);
    let exo = spawn_exo_for_cycles(domain, 8_000, &[]);
    std::thread::sleep(Duration::from_millis(5_000));
    let killed_at = agree_msgs::builtin_interfaces::msg::Time::now_system().to_nanos() as u64;
    let start = Instant::now();
    rec.signal(libc::SIGKILL);
    let _ = rec.wait(Duration::from_secs(10));
    let _ = exo.wait(Duration::from_secs(30));
    assert!(start.elapsed() < Duration::from_secs(30));
    assert!(
        BagReader::open(&bag).is_err(),
        "a killed recorder leaves no summary"
    );
    let mut c = node_command("agree_bag", domain);
    c.args(["recover", bag.to_str().unwrap()]);
    let out = run(c, Duration::from_secs(30));
    out.expect_success();
    let r = BagReader::open(&bag).unwrap();
    let msgs = r
        .messages(&Filter {
            topics: vec!["/joint_states".into()],
            ..Filter::default()
        })
        .unwrap();
    let last = msgs.last().expect("messages kept").log_time;
    // Everything up to at most one flush interval (1 s) before the kill is kept, without gaps.
    assert!(
        killed_at - last < 1_300_000_000,
        "last kept message {} ms before the kill",
        (killed_at - last) / 1_000_000
    );
    let stamps: Vec<i64> = msgs
        .iter()
        .map(|m| {
            agree_msgs::decode::<JointState>(&m.data)
                .unwrap()
                .header
                .stamp
                .to_nanos()
        })
        .collect();
    let gaps = stamps
        .windows(2)
        .filter(|w| w[1] - w[0] > 20_000_000)
        .count();
    assert_eq!(gaps, 0, "kept messages are contiguous");
    eprintln!(
        "kept {} messages; last {} ms before the kill",
        msgs.len(),
        (killed_at - last) / 1_000_000
    );
    std::fs::remove_dir_all(&bag).ok();
}

#[test]
fn teaching_session_segments_the_therapists_repetitions() {
    let domain = domain();
    let bag = agree_system_tests::scratch("session");
    let mut exo = node_command("agree_exo_sim", domain);
    exo.args(["--ros-args", "-p", "max_cycles:=40000"]);
    // Watched: its therapist's log says whether it demonstrated, if the recorder did not cut.
    let exo = Proc::spawn_watched("agree_exo_sim", exo);
    let rec = recorder(
        domain,
        &bag,
        &[
            "-p",
            "session.enabled:=true",
            "-p",
            "session.exercise:=hand_to_mouth",
            "-p",
            "session.repetitions:=2",
            "-p",
            "session.ask_simulator:=true",
        ],
    );
    // Approach, rests and two repetitions take about 12 s of simulated time; on a loaded
    // machine longer (a fixed 18 s wait failed in CI after the first repetition).
    rec.wait_for_line(&["repetition 2 recorded"], 1, Duration::from_secs(38));
    std::thread::sleep(Duration::from_millis(500));
    rec.signal(libc::SIGINT);
    let out = rec.wait(Duration::from_secs(30));
    exo.signal(libc::SIGINT);
    let sim = exo.wait(Duration::from_secs(10));
    out.expect_success();
    assert!(
        out.stderr.contains("DemonstrationSet published"),
        "{}\nthe simulator:\n{}",
        out.stderr,
        sim.stderr
    );
    let r = BagReader::open(&bag).unwrap();
    let m = r
        .messages(&Filter {
            topics: vec!["/agree/demonstrations".into()],
            ..Filter::default()
        })
        .unwrap();
    assert_eq!(m.len(), 1);
    let set: DemonstrationSet = agree_msgs::decode(&m[0].data).unwrap();
    assert_eq!(set.exercise, "hand_to_mouth");
    assert_eq!(set.demonstrations.len(), 2);
    for d in &set.demonstrations {
        let dur = d.sample_time.last().unwrap() - d.sample_time[0];
        assert!((2.5..7.0).contains(&dur), "repetition of {dur} s");
        // The elbow reaches the mouth posture (about 118 deg) in every repetition.
        let elbow_max = d.position.chunks(4).map(|q| q[3]).fold(f64::MIN, f64::max);
        assert!(
            elbow_max.to_degrees() > 100.0,
            "elbow only to {}",
            elbow_max.to_degrees()
        );
    }
    std::fs::remove_dir_all(&bag).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn explicit_markers_cut_repetitions() {
    use agree_msgs::std_msgs::msg::String as StringMsg;
    use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
    const INFO: NodeInfo = NodeInfo {
        name: "test_marker",
        defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
    };
    let domain = domain();
    let bag = agree_system_tests::scratch("markers");
    let mut exo = node_command("agree_exo_sim", domain);
    exo.args(["--ros-args", "-p", "max_cycles:=20000"]);
    let _exo = Proc::spawn("agree_exo_sim", exo);
    let rec = recorder(
        domain,
        &bag,
        &[
            "-p",
            "session.enabled:=true",
            "-p",
            "session.repetitions:=2",
            "-p",
            "session.exercise:=marked",
        ],
    );
    let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["test_marker"]).unwrap();
    config.dds.domain_id = domain;
    let mut node = RosNode::new(&config).unwrap();
    let marker = node
        .publisher(agree_runtime::topics::RECORDER_MARKER)
        .unwrap();
    tokio::time::sleep(Duration::from_secs(3)).await;
    for _ in 0..2 {
        marker
            .publish(StringMsg {
                data: "start".into(),
            })
            .unwrap();
        tokio::time::sleep(Duration::from_millis(1200)).await;
        marker
            .publish(StringMsg {
                data: "stop".into(),
            })
            .unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    tokio::time::sleep(Duration::from_millis(500)).await;
    rec.signal(libc::SIGINT);
    let out = tokio::task::spawn_blocking(move || rec.wait(Duration::from_secs(30)))
        .await
        .unwrap();
    out.expect_success();
    let r = BagReader::open(&bag).unwrap();
    let m = r
        .messages(&Filter {
            topics: vec!["/agree/demonstrations".into()],
            ..Filter::default()
        })
        .unwrap();
    assert_eq!(m.len(), 1, "{}", out.stderr);
    let set: DemonstrationSet = agree_msgs::decode(&m[0].data).unwrap();
    assert_eq!(set.demonstrations.len(), 2);
    for d in &set.demonstrations {
        let dur = d.sample_time.last().unwrap() - d.sample_time[0];
        assert!((1.0..1.5).contains(&dur), "a marked repetition of {dur} s");
    }
    std::fs::remove_dir_all(&bag).ok();
}
