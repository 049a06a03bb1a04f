//! The live view (issue 39) read by Foxglove's own client code: @foxglove/ws-protocol's
//! FoxgloveClient and @foxglove/rosmsg2-serialization (tests/node/view_client.mjs, installed by
//! `.ci/run` with `npm ci`). Beside the device, the view lists the session's topics with their
//! ROS 2 schemas (and every topic, field and service config/foxglove_layout.json names), sends
//! /joint_states at its throttled rate, decodable to the joints' names, /tf, /tf_static and the
//! URDF, latched topics to a client that subscribes after they were published, and its e-stop
//! service puts the device in ESTOP. A whole session launched with `view:=true` is watched from
//! start to end, with Foxglove's parameter panel's reads and sets; secured, the view offers what
//! its enclave allows; bad clients (tests/node/view_abuse.mjs) are answered or dropped and the
//! cap on clients holds. Each skips with its reason without Node.js or the npm packages.

use agree_system_tests::{domain, node_command, project_root, Proc};
use std::process::Command;
use std::time::Duration;

/// Node.js with the client packages, or why not.
fn client() -> Result<Command, String> {
    script("view_client.mjs")
}

/// Node.js running `name` of tests/node, or why not.
fn script(name: &str) -> Result<Command, String> {
    let dir = project_root().join("tests/node");
    if !dir.join("node_modules/@foxglove/ws-protocol").exists() {
        return Err("no Foxglove client packages (npm ci --prefix tests/node)".into());
    }
    match Command::new("node").arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => return Err("no Node.js (node) on PATH".into()),
    }
    let mut c = Command::new("node");
    c.arg(dir.join(name));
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
    // The layout (config/foxglove_layout.json) names only channels, fields and services the
    // view offers.
    let (paths, services) = layout_references();
    for (topic, field) in &paths {
        let c = channels
            .iter()
            .find(|c| c["topic"] == topic.as_str())
            .unwrap_or_else(|| panic!("the layout's {topic} is no channel"));
        if let Some(field) = field {
            let fields = c["fields"].as_array().expect("fields");
            assert!(
                fields.contains(&serde_json::json!(field)),
                "the layout's {topic}.{field}: {} has {fields:?}",
                c["schemaName"]
            );
        }
    }
    for service in &services {
        assert!(
            r["services"]
                .as_array()
                .is_some_and(|s| s.iter().any(|s| s["name"] == service.as_str())),
            "the layout's service {service}: {}",
            r["services"]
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
    assert_the_estop_call_stopped_the_device(&r);
}

/// The view's e-stop service answered success, and the device's last status is ESTOP, engaged
/// by /agree/estop.
fn assert_the_estop_call_stopped_the_device(r: &serde_json::Value) {
    assert_eq!(
        r["calls"]["/agree/estop"]["success"], true,
        "{}",
        r["calls"]
    );
    let status = &r["topics"]["/agree/status"]["last"];
    assert_eq!(
        status["mode"],
        agree_msgs::agree_msgs::msg::ExoStatus::MODE_ESTOP,
        "{status}"
    );
    assert_eq!(status["message"], "e-stop engaged by /agree/estop");
}

/// `agree_launch view:=true` on any free port with `args`, and the view's address.
fn launch_with_view(domain: u16, args: &[&str]) -> (Proc, String) {
    let mut c = node_command("agree_launch", domain);
    c.current_dir(project_root());
    c.args(["view:=true", "view_port:=0"]).args(args);
    let launch = Proc::spawn_watched("agree_launch", c);
    let url = address(&launch);
    (launch, url)
}

/// What config/foxglove_layout.json refers to: (topic, its first field) of every message path,
/// topic and 3D topic, and every service; each panel of its tree has a config.
fn layout_references() -> (Vec<(String, Option<String>)>, Vec<String>) {
    let text = std::fs::read_to_string(project_root().join("config/foxglove_layout.json"))
        .expect("config/foxglove_layout.json");
    let layout: serde_json::Value = serde_json::from_str(&text).expect("the layout is JSON");
    let configs = layout["configById"].as_object().expect("configById");
    fn panels(node: &serde_json::Value, out: &mut Vec<String>) {
        match node {
            serde_json::Value::String(id) => out.push(id.clone()),
            n => ["first", "second"].iter().for_each(|k| panels(&n[k], out)),
        }
    }
    let mut ids = Vec::new();
    panels(&layout["layout"], &mut ids);
    assert_eq!(ids.len(), configs.len(), "panels in the tree: {ids:?}");
    // "/agree/exercise_target.level" -> ("/agree/exercise_target", "level")
    let split = |path: &str| match path.split_once('.') {
        Some((topic, rest)) => {
            let field = rest.split(['[', '.', '{']).next().unwrap_or_default();
            (topic.to_string(), Some(field.to_string()))
        }
        None => (path.to_string(), None),
    };
    let (mut paths, mut services) = (Vec::new(), Vec::new());
    for id in &ids {
        let c = &configs[id];
        for p in c["paths"].as_array().into_iter().flatten() {
            paths.push(split(p["value"].as_str().expect("a path's value")));
        }
        if let Some(t) = c["topicPath"].as_str() {
            paths.push(split(t));
        }
        for t in c["topics"].as_object().into_iter().flat_map(|t| t.keys()) {
            paths.push((t.clone(), None));
        }
        if let Some(t) = c["topicToRender"].as_str() {
            paths.push((t.to_string(), None));
        }
        if let Some(s) = c["serviceName"].as_str() {
            services.push(s.to_string());
        }
    }
    assert!(paths.len() > 10 && !services.is_empty(), "{paths:?}");
    (paths, services)
}

/// `agree_launch view:=true`, the README's main command with the view: a whole (short) therapy
/// session, watched through the view from its start to its end by Foxglove's client. It sees
/// the arm (/joint_states at 50 Hz, /tf, the URDF), the targets, plans, markers and outcomes as
/// they come, /diagnostics and /rosout; it reads parameters and has an invalid set refused with
/// the player's own reason; and the session completes as it does without a view.
#[test]
fn a_session_launched_with_view_true_is_watched_live() {
    let test = "a_session_launched_with_view_true_is_watched_live";
    let mut node_js = match client() {
        Ok(c) => c,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let _turn = agree_system_tests::timed_turn();
    let domain = domain();
    let out = agree_system_tests::scratch("session");
    let output = format!("output:={}", out.display());
    let (launch, url) = launch_with_view(
        domain,
        &["repetitions:=3", "scheduled_exercises:=1", output.as_str()],
    );
    let hold = "/agree_impedance_player.monitor.tracking_hold_s";
    node_js.args([
        url.as_str(),
        // The session takes about 35 s here (debug build): the client stays to its end.
        "60",
        "/joint_states",
        "/tf",
        "/robot_description",
        "/agree/status",
        "/agree/markers",
        "/agree/exercise_target",
        "/agree/planned_trajectory",
        "/agree/exercise_outcome",
        "/diagnostics",
        "/rosout",
        // While the therapist demonstrates: every node is up by then.
        "paramsat:5",
        &format!("params:{hold},/agree_rl_scheduler.use_sim_time"),
        "params:",
        // Outside its declared range (0..10 s), then within it.
        &format!("set:{hold}=25@float64"),
        &format!("set:{hold}=0.5@float64"),
        "set:/agree_exo_sim.use_sim_time=true",
    ]);
    let client = Proc::spawn("view_client.mjs", node_js);
    let session = launch.wait(Duration::from_secs(200));
    let r = client.wait(Duration::from_secs(70)).expect_success().json();
    println!("{test}: {}", r["topics"]["/agree/exercise_outcome"]);
    session.expect_success();
    assert!(
        session.stdout.contains("therapy session completed"),
        "{}",
        session.stdout
    );
    assert!(
        session
            .stderr
            .contains("process has finished cleanly [agree_view]"),
        "{}",
        session.stderr
    );
    let topics = &r["topics"];
    let count = |t: &str| topics[t]["count"].as_u64().unwrap_or(0);
    // 1 kHz from the device, 50 Hz to the view, over the session.
    let rate = topics["/joint_states"]["rate_hz"].as_f64().unwrap_or(0.0);
    assert!((40.0..=52.0).contains(&rate), "/joint_states at {rate} Hz");
    assert_eq!(
        topics["/joint_states"]["first"]["name"],
        serde_json::json!(agree_msgs::JOINT_NAMES)
    );
    let urdf = topics["/robot_description"]["first"]["data"]
        .as_str()
        .unwrap_or_default();
    assert!(urdf.contains("<robot name=\"agree\">"), "URDF: {urdf:.200}");
    assert!(count("/tf") > 100, "/tf: {}", count("/tf"));
    // The session as it went: the learned exercise and the scheduled one.
    for t in ["/agree/exercise_target", "/agree/planned_trajectory"] {
        assert!(count(t) >= 1, "{t}: {}", topics[t]);
    }
    assert!(count("/agree/markers") >= 1, "{}", topics["/agree/markers"]);
    let outcomes = count("/agree/exercise_outcome");
    assert!(
        outcomes >= 2,
        "outcomes: {}",
        topics["/agree/exercise_outcome"]
    );
    let last = &topics["/agree/exercise_outcome"]["last"];
    assert_eq!(
        last["result"],
        agree_msgs::agree_msgs::msg::ExerciseOutcome::RESULT_COMPLETED,
        "{last}"
    );
    assert!(count("/diagnostics") >= 10 && count("/rosout") >= 10, "{r}");
    // Foxglove's parameter panel: read through the nodes' own services...
    let read = &r["parameters"][format!("{hold},/agree_rl_scheduler.use_sim_time")];
    assert_eq!(
        read,
        &serde_json::json!([
            {"name": hold, "value": 0.3, "type": "float64"},
            {"name": "/agree_rl_scheduler.use_sim_time", "value": false},
        ]),
        "{r}"
    );
    let all = r["parameters"]["*"].as_array().expect("every parameter");
    for node in [
        "/agree_recorder.",
        "/agree_hmm_learner.",
        "/therapy_session.",
    ] {
        assert!(
            all.iter()
                .any(|p| p["name"].as_str().is_some_and(|n| n.starts_with(node))),
            "no parameter of {node} among {}",
            all.len()
        );
    }
    // ...and set through them: a value out of range refused with the player's own reason, one
    // within taken, a parameter fixed at start-up refused by the simulator.
    let statuses = r["statuses"].to_string();
    assert!(
        statuses.contains(&format!("{hold}: not set")) && statuses.contains("outside 0..10"),
        "{statuses}"
    );
    assert!(
        statuses.contains("/agree_exo_sim.use_sim_time: not set") && statuses.contains("read-only"),
        "{statuses}"
    );
    assert_eq!(r["sets"][hold][0]["value"], 0.5, "{r}");
    assert_eq!(r["sets"]["/agree_exo_sim.use_sim_time"][0]["value"], false);
}

/// Bad clients (tests/node/view_abuse.mjs) are answered or dropped, and the device does not
/// notice: one that subscribes to everything and stops reading, one that sends malformed and
/// unknown messages, and one beyond the cap on clients, refused with the reason.
#[test]
fn bad_clients_are_answered_or_dropped_and_capped() {
    let test = "bad_clients_are_answered_or_dropped_and_capped";
    let mut abuse = match script("view_abuse.mjs") {
        Ok(c) => c,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let domain = domain();
    let mut sim = Proc::spawn_up("agree_exo_sim", node_command("agree_exo_sim", domain));
    let mut view = node_command("agree_view", domain);
    // A small backlog: the stalled client's queue overflows within the run.
    view.args(["--ros-args", "-p", "port:=0", "-p", "max_clients:=3"]);
    view.args(["-p", "message_backlog:=64"]);
    let mut view = Proc::spawn_up("agree_view", view);
    let url = address(&view);
    abuse.args([url.as_str(), "5", "2"]);
    let r = agree_system_tests::run(abuse, Duration::from_secs(30))
        .expect_success()
        .json();
    println!("{test}: {r}");
    let rude = &r["rude"];
    // Still connected, and served /joint_states at the throttled rate after the abuse.
    assert_eq!(rude["open"], true, "{r}");
    let rate = rude["rate_hz"].as_f64().unwrap_or(0.0);
    assert!(
        (40.0..=52.0).contains(&rate),
        "/joint_states at {rate} Hz: {r}"
    );
    // Each bad message answered in words (an unknown unsubscription is dropped).
    let told = rude["told"].to_string();
    for what in [
        "Invalid message: key must be",
        "no_such_op",
        "987654",
        "opcode 255",
    ] {
        assert!(told.contains(what), "no answer naming {what}: {told}");
    }
    assert_eq!(
        rude["failures"],
        serde_json::json!(["Unknown service"]),
        "{r}"
    );
    // The cap: stalled, rude and one more connected; the next refused in words.
    let extra = r["extra"].as_array().expect("extra clients");
    assert_eq!(extra[0]["connected"], true, "{r}");
    assert_eq!(extra[1]["connected"], false, "{r}");
    assert_eq!(extra[1]["status"], 503, "{r}");
    let body = extra[1]["body"].as_str().unwrap_or_default();
    assert!(body.contains("at most 3 clients"), "{body}");
    assert!(
        view.is_running(),
        "the view died:\n{}",
        view.output_so_far()
    );
    assert!(
        view.output_so_far()
            .contains("refused, 3 clients already connected"),
        "{}",
        view.output_so_far()
    );
    // The device kept its loop: not one watchdog trip, no fault.
    assert!(sim.is_running(), "{}", sim.output_so_far());
}

/// With SROS2 enforced the view runs in its enclave (`/agree/view`) and offers what the policy
/// grants it (config/therapy_session.policy.xml): it reads the topics and every node's
/// parameters, sets the player's (the player still judges the value) but not the simulator's,
/// and raises the e-stop.
#[cfg(feature = "security")]
#[test]
fn a_secured_view_offers_what_its_enclave_allows() {
    let test = "a_secured_view_offers_what_its_enclave_allows";
    let mut node_js = match client() {
        Ok(c) => c,
        Err(why) => return agree_system_tests::skip(test, &why),
    };
    let domain = domain();
    let tmp = agree_system_tests::scratch_dir("secured_view");
    let ks = agree_system_tests::session_keystore(&tmp, domain);
    let keystore = format!("keystore:={}", ks.display());
    let (launch, url) = launch_with_view(
        domain,
        &["clinic:=false", "secure:=true", keystore.as_str()],
    );
    let hold = "/agree_impedance_player.monitor.tracking_hold_s";
    let friction = "/agree_exo_sim.controller.friction_compensation";
    node_js.args([
        url.as_str(),
        "8",
        "/joint_states",
        "/agree/status",
        &format!("params:{hold},{friction}"),
        &format!("set:{hold}=25@float64"),
        &format!("set:{friction}=0.5@float64"),
        "call:/agree/estop",
    ]);
    let r = agree_system_tests::run(node_js, Duration::from_secs(30))
        .expect_success()
        .json();
    launch.signal(libc::SIGINT);
    let out = launch.wait(Duration::from_secs(30));
    println!(
        "{test}: {}",
        r.to_string().replace(&r["channels"].to_string(), "[..]")
    );
    let rate = r["topics"]["/joint_states"]["rate_hz"]
        .as_f64()
        .unwrap_or(0.0);
    assert!((40.0..=52.0).contains(&rate), "/joint_states at {rate} Hz");
    let read = r["parameters"][format!("{hold},{friction}")]
        .as_array()
        .map(Vec::len);
    assert_eq!(read, Some(2), "{r}");
    let statuses = r["statuses"].to_string();
    // The player's own reason; the simulator's parameters are not the view's to set.
    assert!(statuses.contains("outside 0..10"), "{statuses}");
    assert!(
        statuses.contains("/agree_exo_sim's parameters may not be set from here"),
        "{statuses}"
    );
    assert_eq!(r["sets"][friction][0]["value"], 0.9, "unchanged: {r}");
    assert_the_estop_call_stopped_the_device(&r);
    assert!(
        out.stderr
            .contains("process has finished cleanly [agree_view]"),
        "{}",
        out.stderr
    );
}
