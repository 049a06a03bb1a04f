//! `use_sim_time:=true`: a node stamps its messages with the time published on `/clock`
//! (rosgraph_msgs/Clock), not with the system clock.

use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::rosgraph_msgs::msg::Clock;
use agree_runtime::topics::CLOCK;
use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
use agree_system_tests::{domain, spawn_exo_for_cycles, spawn_hz};
use std::time::Duration;

const INFO: NodeInfo = NodeInfo {
    name: "test_clock",
    defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn node_follows_clock_topic() {
    let domain = domain();
    let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["test_clock"]).unwrap();
    config.dds.domain_id = domain;
    let mut node = RosNode::new(&config).unwrap();
    let clock_pub = node.publisher(CLOCK).unwrap();

    let hz = spawn_hz(domain, "/joint_states", 300, 40);
    let exo = spawn_exo_for_cycles(domain, 300, &["-p", "use_sim_time:=true"]);

    // Publish simulation time 1000.5 s, ticking, until the nodes are done.
    let ticker = tokio::spawn(async move {
        for i in 0..4000u32 {
            let t = Time {
                sec: 1000,
                nanosec: 500_000_000 + i * 100_000,
            };
            let _ = clock_pub.publish(Clock { clock: t });
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    });
    let hz_out = tokio::task::spawn_blocking(move || hz.wait(Duration::from_secs(60)))
        .await
        .unwrap();
    let exo_out = tokio::task::spawn_blocking(move || exo.wait(Duration::from_secs(30)))
        .await
        .unwrap();
    ticker.abort();
    exo_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    assert_eq!(s["last"]["header"]["stamp"]["sec"], 1000, "{s}");
    assert!(exo_out.stderr.contains("sim time"), "{}", exo_out.stderr);
}
