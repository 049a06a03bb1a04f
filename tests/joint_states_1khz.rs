//! Two nodes in separate processes exchange JointState at 1 kHz for 10 s over reliable QoS:
//! every sample arrives, at 1000 +- 10 Hz, with the four AGREE joint names.

use agree_system_tests::{node_command, Proc};
use std::time::Duration;

const DOMAIN: u16 = 11;

#[test]
fn ten_thousand_of_ten_thousand_at_1khz() {
    let mut hz = node_command("agree_topic", DOMAIN);
    hz.args([
        "hz",
        "/joint_states",
        "--count",
        "10000",
        "--timeout",
        "60",
        "--json",
        "--last",
    ]);
    let hz = Proc::spawn("agree_topic", hz);
    let mut exo = node_command("agree_exo_sim", DOMAIN);
    exo.args([
        "--ros-args",
        "-p",
        "max_cycles:=10000",
        "-p",
        "wait_for_subscribers:=1",
    ]);
    let exo = Proc::spawn("agree_exo_sim", exo);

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
