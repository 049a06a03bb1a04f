//! Wire compatibility with an independent DDS implementation: Eclipse Cyclone DDS (the Python
//! binding, `cyclonedds` on PyPI, the DDS under rmw_cyclonedds), using ROS 2's DDS topic and type
//! names. JointState both ways at 1 kHz, and the CDR bytes of one message compared directly.
//! Skips with a printed reason where Python or the package is missing (`.ci/run` installs it).

use agree_system_tests::{
    domain, project_root, python_with, skip, spawn_exo_for_cycles, spawn_hz, Proc,
};
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

const COUNT: u64 = 2000;

fn peer() -> Option<(PathBuf, PathBuf)> {
    match python_with("cyclonedds") {
        Ok(py) => Some((py, project_root().join("tests/python/cyclone_peer.py"))),
        Err(reason) => {
            skip("cyclone_interop", &reason);
            None
        }
    }
}

#[test]
fn rust_publisher_to_cyclone_subscriber() {
    let domain = domain();
    let Some((py, script)) = peer() else { return };
    let mut sub = Command::new(&py);
    sub.arg(&script)
        .args(["sub", "--domain", &domain.to_string()]);
    sub.args(["--count", &COUNT.to_string(), "--timeout", "60"]);
    let sub = Proc::spawn("cyclone sub", sub);
    let exo = spawn_exo_for_cycles(domain, COUNT, &["-p", "frame_id:=rust"]);

    let exo_out = exo.wait(Duration::from_secs(60));
    let sub_out = sub.wait(Duration::from_secs(70));
    exo_out.expect_success();
    sub_out.expect_success();
    let r = sub_out.json();
    assert_eq!(r["received"], COUNT, "{r}");
    assert_eq!(r["names_ok"], true, "{r}");
    assert_eq!(r["last"]["header"]["frame_id"], "rust", "{r}");
    assert_eq!(r["last"]["position"].as_array().unwrap().len(), 4, "{r}");
}

#[test]
fn cyclone_publisher_to_rust_subscriber() {
    let domain = domain();
    let Some((py, script)) = peer() else { return };
    let hz = spawn_hz(domain, "/joint_states", COUNT, 60);
    let mut publisher = Command::new(&py);
    publisher
        .arg(&script)
        .args(["pub", "--domain", &domain.to_string()]);
    publisher.args([
        "--count",
        &COUNT.to_string(),
        "--rate",
        "1000",
        "--wait-match",
        "30",
    ]);
    let publisher = Proc::spawn("cyclone pub", publisher);

    let pub_out = publisher.wait(Duration::from_secs(60));
    let hz_out = hz.wait(Duration::from_secs(70));
    pub_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    assert_eq!(s["received"], COUNT, "{s}");
    assert_eq!(s["lost"], 0, "{s}");
    // The last sample decodes to exactly what Cyclone wrote (i = COUNT - 1).
    let i = (COUNT - 1) as f64;
    let last = &s["last"];
    assert_eq!(last["header"]["frame_id"], "cyclone", "{s}");
    assert_eq!(
        last["header"]["stamp"]["sec"],
        1_700_000_000 + (COUNT - 1) / 1000
    );
    assert_eq!(
        last["header"]["stamp"]["nanosec"],
        ((COUNT - 1) % 1000) * 1_000_000
    );
    assert_eq!(last["name"], serde_json::json!(agree_msgs::JOINT_NAMES));
    assert_eq!(
        last["position"],
        serde_json::json!([i * 0.001, -i * 0.001, 0.5, 1.0 + i * 1e-6])
    );
    assert_eq!(last["velocity"], serde_json::json!([0.1, 0.2, 0.3, 0.4]));
    assert_eq!(last["effort"], serde_json::json!([]));
}

#[test]
fn cdr_bytes_equal_cyclone_serialization() {
    let Some((py, _)) = peer() else { return };
    let code = "import sys; sys.path.insert(0, 'tests/python'); \
        from cyclone_peer import JointState, Header, Time; \
        m = JointState(header=Header(stamp=Time(sec=1700000000, nanosec=500), frame_id='base'), \
        name=['j1', 'j2'], position=[1.0, 2.0], velocity=[0.5, -0.5], effort=[]); \
        print(m.serialize().hex())";
    let out = Command::new(&py)
        .current_dir(project_root())
        .args(["-c", code])
        .output()
        .expect("python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs = String::from_utf8(out.stdout).unwrap().trim().to_string();
    let msg = agree_msgs::testgen::wire_example_joint_state();
    let ours: String = agree_msgs::encode(&msg)
        .unwrap()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(ours, theirs);
}

/// Every participant announces its enclave in USER_DATA as rmw does (`enclave=<name>;`, the
/// `--enclave` argument or `/`, secured or not): ROS 2's graph tools read it from there.
#[test]
fn participants_announce_their_enclave_as_rmw_does() {
    let domain = domain();
    let Some((py, script)) = peer() else { return };
    let mut watch = Command::new(&py);
    watch
        .arg(&script)
        .args(["participants", "--domain", &domain.to_string()])
        .args(["--seconds", "5"]);
    let watch = Proc::spawn("cyclone participants", watch);
    let hz = spawn_hz(domain, "/joint_states", 3000, 30);
    let exo = spawn_exo_for_cycles(domain, 3000, &["--enclave", "/agree/exo_sim"]);
    let seen = watch.wait(Duration::from_secs(30));
    exo.wait(Duration::from_secs(30)).expect_success();
    hz.wait(Duration::from_secs(30)).expect_success();
    seen.expect_success();
    let s = seen.json();
    assert_eq!(
        s["user_data"],
        serde_json::json!(["enclave=/;", "enclave=/agree/exo_sim;"]),
        "{s}"
    );
}

/// The nodes on `ros_discovery_info`, as a Cyclone graph tool with `gid_bytes`-long Gids reads
/// them while `node` runs (started with `distro` as `ROS_DISTRO`, none when `None`).
fn discovered(domain: u16, distro: Option<&str>, gid_bytes: u8) -> Option<serde_json::Value> {
    let (py, script) = peer()?;
    let mut c = agree_system_tests::node_command("agree_impedance_player", domain);
    c.env_remove("ROS_DISTRO");
    if let Some(d) = distro {
        c.env("ROS_DISTRO", d);
    }
    let node = Proc::spawn_up("agree_impedance_player", c);
    let mut watch = Command::new(&py);
    watch
        .arg(&script)
        .args(["discovery", "--domain", &domain.to_string()])
        .args(["--seconds", "3", "--gid-bytes", &gid_bytes.to_string()]);
    let seen = agree_system_tests::run(watch, Duration::from_secs(30))
        .expect_success()
        .json();
    drop(node);
    Some(seen)
}

/// Humble's graph tools read `ros_discovery_info` with 24-byte Gids (rmw_dds_common's Humble
/// layout), Iron's and later with 16-byte ones: `ROS_DISTRO=humble` gives them the nodes in
/// theirs (vendor/ros2-client/AGREE_PATCHES.md, 3). No Humble wheels exist here; the Cyclone
/// DDS peer reads the topic in each layout.
#[test]
fn ros_distro_humble_announces_nodes_in_humbles_gid_layout() {
    let player = serde_json::json!(["/agree_impedance_player"]);
    let Some(humble) = discovered(domain(), Some("humble"), 24) else {
        return;
    };
    assert_eq!(humble["nodes"], player, "{humble}");
    assert_eq!(humble["gid_lengths"], serde_json::json!([24]), "{humble}");
    let jazzy = discovered(domain(), None, 16).unwrap();
    assert_eq!(jazzy["nodes"], player, "{jazzy}");
    assert_eq!(jazzy["gid_lengths"], serde_json::json!([16]), "{jazzy}");
    // Read in the other layout, the Jazzy node's announcement gives no node.
    let mixed = discovered(domain(), None, 24).unwrap();
    assert_ne!(mixed["nodes"], player, "{mixed}");
}
