//! `/rosout` as ROS 2 tools read it: a node's log lines with its logger name, level, source and
//! stamp, to a reader that joins late (transient local), and none from a node started with
//! `--disable-rosout-logs`; read by the suite's own reader and by stock rclpy.

use agree_msgs::rcl_interfaces::msg::Log;
use agree_runtime::topics::ROSOUT;
use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
use agree_system_tests::{domain, node_command, Proc};
use futures::StreamExt;
use std::time::{Duration, Instant};

const INFO: NodeInfo = NodeInfo {
    name: "rosout_reader",
    defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
};

fn player(domain: u16, extra: &[&str]) -> Proc {
    let mut c = node_command("agree_impedance_player", domain);
    c.arg("--ros-args").args(extra);
    Proc::spawn_up("agree_impedance_player", c)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn log_lines_reach_rosout_with_the_nodes_name_and_level() {
    let domain = domain();
    let _loud = player(domain, &[]);
    let _quiet = player(
        domain,
        &["-r", "__node:=quiet_player", "--disable-rosout-logs"],
    );
    // Joins after both are up: the lines logged before come from the writers' history.
    let mut config = NodeConfig::<NoParams>::from_args(
        &INFO,
        ["rosout_reader", "--ros-args", "--disable-rosout-logs"],
    )
    .unwrap();
    config.dds.domain_id = domain;
    let mut node = RosNode::new(&config).unwrap();
    let sub = node.subscription(ROSOUT).unwrap();
    let mut stream = Box::pin(sub.async_stream());
    let mut lines: Vec<Log> = Vec::new();
    let up = |l: &Log| l.msg.contains("node /agree_impedance_player up (domain");
    // Until the player's start-up line, then 2 s more for any line of the quiet one.
    let deadline = Instant::now() + Duration::from_secs(15);
    let mut settle: Option<Instant> = None;
    while Instant::now() < deadline && settle.is_none_or(|s| Instant::now() < s) {
        if let Ok(Some(Ok((log, _)))) =
            tokio::time::timeout(Duration::from_millis(200), stream.next()).await
        {
            lines.push(log);
        }
        if settle.is_none() && lines.iter().any(up) {
            settle = Some(Instant::now() + Duration::from_secs(2));
        }
    }
    let names: Vec<&str> = lines.iter().map(|l| l.name.as_str()).collect();
    let line = lines
        .iter()
        .find(|l| up(l))
        .unwrap_or_else(|| panic!("no start-up line on /rosout in 15 s; loggers: {names:?}"));
    assert_eq!(line.name, "agree_impedance_player");
    assert_eq!(line.level, Log::INFO);
    assert!(line.file.ends_with("node.rs"), "{line:?}");
    assert_eq!(line.function, "agree_runtime::node", "{line:?}");
    assert!(line.line > 0, "{line:?}");
    let age = agree_msgs::builtin_interfaces::msg::Time::now_system().sec - line.stamp.sec;
    assert!((0..60).contains(&age), "stamped {age} s ago: {line:?}");
    assert!(
        !names.contains(&"quiet_player"),
        "a node with --disable-rosout-logs logged to /rosout: {names:?}"
    );

    // The same line to stock rclpy on rmw_fastrtps_cpp, with rcl's rosout QoS.
    let test = "log_lines_reach_rosout_with_the_nodes_name_and_level (rclpy)";
    match agree_system_tests::python_with("rclpy") {
        Err(why) => agree_system_tests::skip(test, &why),
        Ok(py) => {
            let mut c = std::process::Command::new(py);
            c.arg(agree_system_tests::project_root().join("tests/python/rclpy_rosout.py"))
                .env("ROS_DOMAIN_ID", domain.to_string())
                .env_remove("RMW_IMPLEMENTATION")
                .args(["--name", "agree_impedance_player"])
                .args(["--contains", "node /agree_impedance_player up (domain"]);
            let r = tokio::task::spawn_blocking(move || {
                agree_system_tests::run(c, Duration::from_secs(60))
                    .expect_success()
                    .json()
            })
            .await
            .unwrap();
            println!("{test}: {r}");
            assert_eq!(r["rmw"], "rmw_fastrtps_cpp", "{r}");
            assert_eq!(r["found"]["level"], 20, "{r}");
            assert_eq!(r["found"]["function"], "agree_runtime::node", "{r}");
            assert!(r["counts"].get("quiet_player").is_none(), "{r}");
        }
    }
}
