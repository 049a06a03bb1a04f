//! The simulated device over DDS, as a player or operator sees it: e-stop, the 50 ms command
//! watchdog, and rejection of a NaN and of an out-of-range impedance command (never applied).

use agree_msgs::agree_msgs::msg::{ExoStatus, ImpedanceCommand, ModeCommand};
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Bool;
use agree_runtime::topics::{ESTOP, ESTOP_RELEASE, IMPEDANCE_COMMAND, JOINT_STATES, MODE, STATUS};
use agree_runtime::{NoParams, NodeConfig, NodeInfo, RosNode};
use agree_system_tests::{domain, impedance_command, node_command, Proc};
use futures::StreamExt;
use ros2_client::{Publisher, Subscription};
use std::time::{Duration, Instant};

const INFO: NodeInfo = NodeInfo {
    name: "test_operator",
    defaults: &[("inline", "/**:\n  ros__parameters: {}\n")],
};

struct Operator {
    _node: RosNode,
    mode: Publisher<ModeCommand>,
    command: Publisher<ImpedanceCommand>,
    estop: Publisher<Bool>,
    estop_release: Publisher<Bool>,
    status: Subscription<ExoStatus>,
    joints: Subscription<JointState>,
    _exo: Proc,
}

impl Operator {
    async fn start(domain: u16) -> Operator {
        let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["test_operator"]).unwrap();
        // Not via the environment: tests of this file run in parallel threads of one process.
        config.dds.domain_id = domain;
        let mut node = RosNode::new(&config).unwrap();
        let op = Operator {
            mode: node.publisher(MODE).unwrap(),
            command: node.publisher(IMPEDANCE_COMMAND).unwrap(),
            estop: node.publisher(ESTOP).unwrap(),
            estop_release: node.publisher(ESTOP_RELEASE).unwrap(),
            status: node.subscription(STATUS).unwrap(),
            joints: node.subscription(JOINT_STATES).unwrap(),
            _exo: Proc::spawn("agree_exo_sim", node_command("agree_exo_sim", domain)),
            _node: node,
        };
        // The device is up once it streams state and our publishers are matched.
        op.joint_state().await;
        op.wait_status("startup hold", |s| s.mode == ExoStatus::MODE_HOLD)
            .await;
        tokio::time::sleep(Duration::from_millis(500)).await;
        op
    }

    async fn joint_state(&self) -> JointState {
        let mut s = Box::pin(self.joints.async_stream());
        tokio::time::timeout(Duration::from_secs(30), s.next())
            .await
            .expect("joint state in time")
            .unwrap()
            .unwrap()
            .0
    }

    /// Wait for a status that satisfies `pred` (the latest one counts).
    async fn wait_status(
        &self,
        what: &str,
        pred: impl Fn(&ExoStatus) -> bool,
    ) -> (ExoStatus, Instant) {
        let mut s = Box::pin(self.status.async_stream());
        let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
        loop {
            match tokio::time::timeout_at(deadline, s.next()).await {
                Ok(Some(Ok((st, _)))) if pred(&st) => return (st, Instant::now()),
                Ok(Some(_)) => {}
                _ => panic!("no status with {what} within 20 s"),
            }
        }
    }

    fn set_mode(&self, mode: u8) {
        self.mode
            .publish(ModeCommand {
                mode,
                requested_by: "test_operator".into(),
                ..Default::default()
            })
            .unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn estop_latches_and_releases_into_hold() {
    let domain = domain();
    let op = Operator::start(domain).await;
    op.set_mode(ModeCommand::MODE_TRANSPARENT);
    op.wait_status("transparent", |s| s.mode == ExoStatus::MODE_TRANSPARENT)
        .await;
    op.estop.publish(Bool { data: true }).unwrap();
    let (st, _) = op
        .wait_status("e-stop", |s| s.mode == ExoStatus::MODE_ESTOP)
        .await;
    assert!(st.faults & ExoStatus::FAULT_ESTOP != 0, "{st:?}");
    // Latched: a mode request is refused.
    op.set_mode(ModeCommand::MODE_TRANSPARENT);
    let (st, _) = op
        .wait_status("refusal", |s| s.message.contains("e-stop latched"))
        .await;
    assert_eq!(st.mode, ExoStatus::MODE_ESTOP);
    // False on /agree/estop is no release: only /agree/estop_release (the operator's) releases.
    op.estop.publish(Bool { data: false }).unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    op.mode
        .publish(ModeCommand {
            mode: ModeCommand::MODE_TRANSPARENT,
            requested_by: "after_false".into(),
            ..Default::default()
        })
        .unwrap();
    let (st, _) = op
        .wait_status("still latched", |s| {
            s.message
                .contains("from after_false refused: e-stop latched")
        })
        .await;
    assert_eq!(st.mode, ExoStatus::MODE_ESTOP);
    op.estop_release.publish(Bool { data: true }).unwrap();
    let (st, _) = op
        .wait_status("release", |s| s.mode == ExoStatus::MODE_HOLD)
        .await;
    assert_eq!(st.faults & ExoStatus::FAULT_ESTOP, 0, "{st:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn watchdog_holds_when_commands_stop() {
    let domain = domain();
    let op = Operator::start(domain).await;
    let q = op.joint_state().await.position;
    op.set_mode(ModeCommand::MODE_IMPEDANCE);
    // Stream setpoints at 1 kHz for a second, then stop.
    let cmd = impedance_command(&q, [100.0, 100.0, 50.0, 50.0], [5.0, 5.0, 2.5, 2.5]);
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    let mut seen_impedance = false;
    let mut s = Box::pin(op.status.async_stream());
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(1) {
        tick.tick().await;
        op.command.publish(cmd.clone()).unwrap();
        if let Ok(Some(Ok((st, _)))) = tokio::time::timeout(Duration::ZERO, s.next()).await {
            seen_impedance |= st.mode == ExoStatus::MODE_IMPEDANCE;
        }
    }
    drop(s);
    let stopped = Instant::now();
    let (st, at) = op
        .wait_status("watchdog hold", |s| {
            s.mode == ExoStatus::MODE_HOLD && s.watchdog_trips > 0
        })
        .await;
    assert!(seen_impedance, "the device never reported impedance mode");
    assert_eq!(st.watchdog_trips, 1);
    assert!(st.fault_history & ExoStatus::FAULT_COMMAND_TIMEOUT != 0);
    let latency = at - stopped;
    eprintln!(
        "hold reported {:.1} ms after the last command",
        latency.as_secs_f64() * 1e3
    );
    assert!(latency < Duration::from_millis(500), "{latency:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn nan_and_out_of_range_commands_are_rejected_and_not_applied() {
    let domain = domain();
    let op = Operator::start(domain).await;
    let q = op.joint_state().await.position;
    op.set_mode(ModeCommand::MODE_IMPEDANCE);
    let good = impedance_command(&q, [100.0, 100.0, 50.0, 50.0], [5.0, 5.0, 2.5, 2.5]);
    let mut nan = good.clone();
    nan.position[1] = f64::NAN;
    let mut far = good.clone();
    far.position[3] = 2.6; // 149 deg: beyond the elbow's limits
    let mut tick = tokio::time::interval(Duration::from_millis(1));
    // Valid setpoints keep the watchdog fed; bad ones are mixed in.
    for i in 0..1500 {
        tick.tick().await;
        let c = match i {
            300 => nan.clone(),
            600 => far.clone(),
            _ => good.clone(),
        };
        op.command.publish(c).unwrap();
    }
    let (st, _) = op
        .wait_status("two rejections", |s| s.rejected_commands >= 2)
        .await;
    assert_eq!(st.rejected_commands, 2, "{st:?}");
    assert!(st.fault_history & ExoStatus::FAULT_COMMAND_REJECTED != 0);
    assert_eq!(
        st.mode,
        ExoStatus::MODE_IMPEDANCE,
        "valid commands kept it in impedance: {st:?}"
    );
    let now = op.joint_state().await.position;
    for j in 0..4 {
        assert!(
            (now[j] - q[j]).abs() < 2f64.to_radians(),
            "joint {j} moved from {} to {}",
            q[j],
            now[j]
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_demonstration_request_moves_the_arm_in_transparent_mode() {
    // One domain: the request comes from this node, to the simulator of the operator below.
    let domain = domain();
    let mut config = NodeConfig::<NoParams>::from_args(&INFO, ["test_operator"]).unwrap();
    config.dds.domain_id = domain;
    let mut node = RosNode::new(&config).unwrap();
    let request = node
        .publisher(agree_runtime::topics::SIM_DEMONSTRATE)
        .unwrap();
    let op = Operator::start(domain).await;
    op.set_mode(ModeCommand::MODE_TRANSPARENT);
    op.wait_status("transparent", |s| s.mode == ExoStatus::MODE_TRANSPARENT)
        .await;
    let start = op.joint_state().await.position;
    request
        .publish(agree_msgs::agree_msgs::msg::DemonstrationRequest {
            exercise: "reach_table".into(),
            repetitions: 1,
            ..Default::default()
        })
        .unwrap();
    // reach_table raises the arm forward by about 47 deg of flexion (negative in HuG-MP signs).
    let mut s = Box::pin(op.joints.async_stream());
    let deadline = tokio::time::Instant::now() + Duration::from_secs(15);
    let mut lowest = start[1];
    while let Ok(Some(Ok((js, _)))) = tokio::time::timeout_at(deadline, s.next()).await {
        lowest = lowest.min(js.position[1]);
        if start[1] - lowest > 35f64.to_radians() {
            return;
        }
    }
    panic!(
        "flexion went only from {:.1} to {:.1} deg",
        start[1].to_degrees(),
        lowest.to_degrees()
    );
}
