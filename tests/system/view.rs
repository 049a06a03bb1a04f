//! The live view (issue 39) read by Foxglove's own client code: @foxglove/ws-protocol's
//! FoxgloveClient and @foxglove/rosmsg2-serialization (tests/node/view_client.mjs, installed by
//! `.ci/run` with `npm ci`). With the simulator and the state publisher running, the view lists
//! the session's topics with their ROS 2 schemas, sends /joint_states at its throttled rate,
//! decodable to the joints' names, and /tf, /tf_static and the URDF; latched topics reach a
//! client that subscribes after they were published; the view's e-stop service puts the device in
//! ESTOP; and the therapy session's launch file starts it with `view:=true`. Skips with its reason without Node.js or the npm packages.

use agree_system_tests::{domain, node_command, project_root, Proc};
use std::process::Command;
use std::time::Duration;

/// Node.js with the client packages, or why not.
fn client() -> Result<Command, String> {
    let dir = project_root().join("tests/node");
    if !dir.join("node_modules/@foxglove/ws-protocol").exists() {
        return Err("no Foxglove client packages (npm ci --prefix tests/node)".into());
    }
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => return Err("no Node.js (node) on PATH".into()),
    }
    let mut c = Command::new("node");
    c.arg(dir.join("view_client.mjs"));
    Ok(c)
}

/// The view's address from its log line ("Foxglove view on ws://HOST:PORT ...").
fn address(view: &Proc) -> String {
    let line = view
        .wait_for_line(&["Foxglove view on ws://"], 1, Duration::from_secs(20))
        .unwrap_or_else(|| panic!("no view address in 20 s:\n{}", view.output_so_far()));
    line.split_whitespace()
        .find(|w| w.starts_with("ws://"))
        .expect("the address")
        .to_string()
}

#[test]
fn foxglove_clients_see_the_session_live() {
    let test = "foxglove_clients_see_the_session_live";
    let mut node_js = match client() {
        Ok(c) => c,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let domain = domain();
    let _sim = Proc::spawn_up("agree_exo_sim", node_command("agree_exo_sim", domain));
    let _publisher = Proc::spawn_up(
        "agree_state_publisher",
        node_command("agree_state_publisher", domain),
    );
    let mut view = node_command("agree_view", domain);
    // Any free port: tests run side by side.
    view.args(["--ros-args", "-p", "port:=0"]);
    let view = Proc::spawn_up("agree_view", view);
    let url = address(&view);
    // The latched topics were published before this client subscribes.
    std::thread::sleep(Duration::from_secs(1));
    node_js.args([
        url.as_str(),
        "4",
        "/joint_states",
        "/tf",
        "/tf_static",
        "/robot_description",
        "/agree/status",
        "call:/agree/estop",
    ]);
    let out = agree_system_tests::run(node_js, Duration::from_secs(30));
    let r = out.expect_success().json();
    println!("{test}: {r}");
    assert_eq!(r["subprotocol"], "foxglove.sdk.v1");
    assert_eq!(r["errors"].as_array().map(Vec::len), Some(0), "{r}");
    let channels = r["channels"].as_array().expect("channels");
    for (topic, schema) in [
        ("/joint_states", "sensor_msgs/msg/JointState"),
        ("/tf", "tf2_msgs/msg/TFMessage"),
        ("/tf_static", "tf2_msgs/msg/TFMessage"),
        ("/robot_description", "std_msgs/msg/String"),
        ("/agree/markers", "visualization_msgs/msg/MarkerArray"),
        ("/agree/exercise_outcome", "agree_msgs/msg/ExerciseOutcome"),
        ("/agree/exercise_target", "agree_msgs/msg/ExerciseTarget"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ("/rosout", "rcl_interfaces/msg/Log"),
    ] {
        let c = channels
            .iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("no channel {topic}: {channels:?}"));
        assert_eq!(
            (&c["schemaName"], &c["schemaEncoding"], &c["encoding"]),
            (
                &serde_json::json!(schema),
                &serde_json::json!("ros2msg"),
                &serde_json::json!("cdr")
            ),
            "{topic}"
        );
    }
    let topics = &r["topics"];
    // 1 kHz from the device, 50 Hz to the view (config/view.yaml).
    let rate = topics["/joint_states"]["rate_hz"].as_f64().unwrap_or(0.0);
    assert!((40.0..=52.0).contains(&rate), "/joint_states at {rate} Hz");
    let names = &topics["/joint_states"]["first"]["name"];
    assert_eq!(
        names,
        &serde_json::json!(agree_msgs::JOINT_NAMES),
        "decoded /joint_states"
    );
    let tf_rate = topics["/tf"]["rate_hz"].as_f64().unwrap_or(0.0);
    assert!((15.0..=22.0).contains(&tf_rate), "/tf at {tf_rate} Hz");
    let urdf = topics["/robot_description"]["first"]["data"]
        .as_str()
        .unwrap_or_default();
    assert!(urdf.contains("<robot name=\"agree\">"), "URDF: {urdf:.200}");
    assert_eq!(topics["/robot_description"]["count"], 1);
    let statics = topics["/tf_static"]["first"]["transforms"]
        .as_array()
        .map(Vec::len)
        .unwrap_or(0);
    assert!(statics > 0, "/tf_static: {}", topics["/tf_static"]);
    // The e-stop as a Foxglove service: the device in ESTOP, engaged by /agree/estop.
    assert_eq!(
        r["calls"]["/agree/estop"]["success"], true,
        "{}",
        r["calls"]
    );
    let status = &topics["/agree/status"]["last"];
    assert_eq!(
        status["mode"],
        agree_msgs::agree_msgs::msg::ExoStatus::MODE_ESTOP,
        "{status}"
    );
    assert_eq!(status["message"], "e-stop engaged by /agree/estop");
}

/// `agree_launch view:=true`: the session's launch file starts the view beside the device (its
/// clinic's nodes left out here), and a client reads the device's state through it.
#[test]
fn the_session_launch_starts_the_view_with_view_true() {
    let test = "the_session_launch_starts_the_view_with_view_true";
    let mut node_js = match client() {
        Ok(c) => c,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let domain = domain();
    let mut c = node_command("agree_launch", domain);
    c.args(["view:=true", "view_port:=0", "clinic:=false"]);
    let launch = Proc::spawn_watched("agree_launch", c);
    let url = address(&launch);
    node_js.args([url.as_str(), "2", "/joint_states", "/agree/status"]);
    let r = agree_system_tests::run(node_js, Duration::from_secs(30))
        .expect_success()
        .json();
    launch.signal(libc::SIGINT);
    let out = launch.wait(Duration::from_secs(30));
    println!("{test}: {r}");
    let topics = &r["topics"];
    let rate = topics["/joint_states"]["rate_hz"].as_f64().unwrap_or(0.0);
    assert!((40.0..=52.0).contains(&rate), "/joint_states at {rate} Hz");
    // The device's latched status, to a client that came after it.
    assert!(
        topics["/agree/status"]["count"].as_u64().unwrap_or(0) >= 1,
        "{r}"
    );
    assert!(
        out.stderr
            .contains("process has finished cleanly [agree_view]"),
        "{}",
        out.stderr
    );
}
