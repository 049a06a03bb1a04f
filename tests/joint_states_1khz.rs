//! Two nodes in separate processes exchange JointState at 1 kHz for 10 s over reliable QoS:
//! every sample arrives, at 1000 +- 10 Hz, with the four AGREE joint names.

use agree_system_tests::{spawn_exo_for_cycles, spawn_hz};
use std::time::Duration;

const DOMAIN: u16 = 11;

#[test]
fn ten_thousand_of_ten_thousand_at_1khz() {
    let hz = spawn_hz(DOMAIN, "/joint_states", 10_000, 60);
    let exo = spawn_exo_for_cycles(DOMAIN, 10_000, &[]);

    let hz_out = hz.wait(Duration::from_secs(90));
    let exo_out = exo.wait(Duration::from_secs(30));
    exo_out.expect_success();
    hz_out.expect_success();
    let s = hz_out.json();
    assert_eq!(s["received"], 10000, "{s}");
    assert_eq!(s["lost"], 0, "{s}");
    assert_eq!(s["publishers"], 1, "{s}");
    let rate = s["rate_hz"].as_f64().unwrap();
    assert!((rate - 1000.0).abs() <= 10.0, "rate {rate} Hz: {s}");
    assert_eq!(
        s["last"]["name"],
        serde_json::json!(agree_msgs::JOINT_NAMES),
        "joint names on the wire: {s}"
    );
    eprintln!("{s}");
}
