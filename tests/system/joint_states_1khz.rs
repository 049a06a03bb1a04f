//! Two nodes in separate processes exchange JointState at 1 kHz for 10 s over reliable QoS:
//! every sample arrives, in order, at 1000 Hz within 2.5 %, with the four AGREE joint names.
//! (The rate is the debug-build simulator's loop on a shared VM: what the DDS path must show is
//! that nothing is lost; the loop's own speed is a benchmark's, `benches/dds_latency.rs`.)

use agree_system_tests::{domain, spawn_exo_for_cycles, spawn_hz};
use std::time::Duration;

#[test]
fn ten_thousand_of_ten_thousand_at_1khz() {
    let domain = domain();
    let hz = spawn_hz(domain, "/joint_states", 10_000, 60);
    let exo = spawn_exo_for_cycles(domain, 10_000, &[]);

    let hz_out = hz.wait(Duration::from_secs(90));
    let exo_out = exo.wait(Duration::from_secs(30));
    exo_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    assert_eq!(s["received"], 10000, "{s}");
    assert_eq!(s["lost"], 0, "{s}");
    assert_eq!(s["publishers"], 1, "{s}");
    let rate = s["rate_hz"].as_f64().unwrap();
    // Two clean-clone CI runs after 15 minutes of full load measured 980 and 982 Hz (the VM
    // slowed: alone, right after, the same build passed at +-10 Hz twice).
    assert!((rate - 1000.0).abs() <= 25.0, "rate {rate} Hz: {s}");
    assert_eq!(s["reordered"], 0, "{s}");
    assert_eq!(
        s["last"]["name"],
        serde_json::json!(agree_msgs::JOINT_NAMES),
        "joint names on the wire: {s}"
    );
    eprintln!("{s}");
}
