//! One node's services as both rmws' clients reach them, byte for byte: a request as
//! rmw_fastrtps_cpp writes it (the plain body, its identity as a related_sample_identity in
//! inline QoS) and as rmw_cyclonedds_cpp writes it (a 16-byte client id and sequence number
//! before the body), each answered in kind; a malformed one dropped without stopping the server.
//! And no participant of the suite announces a `/clock` reader of a type other than
//! rosgraph_msgs/msg/Clock (vendor/ros2-client/AGREE_PATCHES.md, patches 1 and 2).

use agree_runtime::rustdds::{
    self, no_key, policy, DomainParticipant, QosPolicyBuilder, RepresentationIdentifier,
    SequenceNumber, TopicKind,
};
use agree_runtime::DdsConfig;
use agree_system_tests::{domain, node_command, Proc};
use std::time::{Duration, Instant};

/// A sample's serialized payload after its encapsulation header, as it is on the wire.
#[derive(Debug, Clone, PartialEq)]
struct Raw(Vec<u8>);

struct RawAdapter;

#[derive(Clone)]
struct RawDecoder;

impl no_key::DeserializerAdapter<Raw> for RawAdapter {
    type Error = std::io::Error;
    type Decoded = Raw;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[RepresentationIdentifier::CDR_LE]
    }
    fn transform_decoded(decoded: Raw) -> Raw {
        decoded
    }
}

impl no_key::DefaultDecoder<Raw> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl<'de> no_key::Decode<'de, Raw> for RawDecoder {
    type Error = std::io::Error;
    fn decode_bytes(self, bytes: &'de [u8], _: RepresentationIdentifier) -> std::io::Result<Raw> {
        Ok(Raw(bytes.to_vec()))
    }
}

impl no_key::SerializerAdapter<Raw> for RawAdapter {
    type Error = std::io::Error;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &Raw) -> std::io::Result<rustdds::bytes::Bytes> {
        Ok(rustdds::bytes::Bytes::from(value.0.clone()))
    }
}

/// rcl_interfaces/srv/GetParameters_Request {string[] names}, CDR little-endian, from `at` bytes
/// into the payload (alignment counts from the payload's start, as rmw_cyclonedds counts it).
fn get_parameters_body(at: usize, names: &[&str]) -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(&(names.len() as u32).to_le_bytes());
    for n in names {
        while !(at + b.len()).is_multiple_of(4) {
            b.push(0);
        }
        b.extend_from_slice(&(n.len() as u32 + 1).to_le_bytes());
        b.extend_from_slice(n.as_bytes());
        b.push(0);
    }
    b
}

/// The one double of a GetParameters_Response {ParameterValue[] values} whose body starts at
/// `at`: count, then type (u8), bool, integer (i64, 8-aligned), double.
fn only_double(reply: &[u8], at: usize) -> Option<(u8, f64)> {
    let count = u32::from_le_bytes(reply.get(at..at + 4)?.try_into().ok()?);
    if count != 1 {
        return None;
    }
    let kind = *reply.get(at + 4)?;
    let double = f64::from_le_bytes(reply.get(at + 16..at + 24)?.try_into().ok()?);
    Some((kind, double))
}

const CYCLONE_CLIENT: u64 = 0x1122_3344_5566_7788;
const DOUBLE: u8 = 3;

/// The player with a rate of its own, and a raw writer and reader on its get_parameters service.
struct Rig {
    player: Proc,
    _participant: DomainParticipant,
    requests: no_key::DataWriter<Raw, RawAdapter>,
    replies: no_key::SimpleDataReader<Raw, RawAdapter>,
}

impl Rig {
    fn new(domain: u16) -> Rig {
        let mut c = node_command("agree_impedance_player", domain);
        c.args(["--ros-args", "-p", "rate_hz:=500.0"]);
        let player = Proc::spawn_up("agree_impedance_player", c);
        let config =
            DdsConfig::from_vars(|k| (k == "ROS_DOMAIN_ID").then(|| domain.to_string()), None)
                .unwrap();
        let participant = config.participant_builder().build().expect("participant");
        // rmw_qos_profile_parameters: reliable, volatile, keep last 1000.
        let qos = QosPolicyBuilder::new()
            .reliability(policy::Reliability::Reliable {
                max_blocking_time: rustdds::Duration::from_millis(100),
            })
            .history(policy::History::KeepLast { depth: 1000 })
            .durability(policy::Durability::Volatile)
            .build();
        let topic = |name: &str, ty: &str| {
            participant
                .create_topic(name.into(), ty.into(), &qos, TopicKind::NoKey)
                .expect("topic")
        };
        let rq = topic(
            "rq/agree_impedance_player/get_parametersRequest",
            "rcl_interfaces::srv::dds_::GetParameters_Request_",
        );
        let rr = topic(
            "rr/agree_impedance_player/get_parametersReply",
            "rcl_interfaces::srv::dds_::GetParameters_Response_",
        );
        let requests = participant
            .create_publisher(&qos)
            .unwrap()
            .create_datawriter_no_key::<Raw, RawAdapter>(&rq, None)
            .unwrap();
        let replies = participant
            .create_subscriber(&qos)
            .unwrap()
            .create_simple_datareader_no_key::<Raw, RawAdapter>(&rr, None)
            .unwrap();
        Rig {
            player,
            _participant: participant,
            requests,
            replies,
        }
    }

    /// Writes `payload` (with `rsi` in inline QoS when given) every 300 ms until a reply that
    /// `accept` takes arrives, for at most 10 s: a request written before the node's reply
    /// reader matched ours is lost (volatile), as a real client's would be before it waited for
    /// the service. The replies `accept` refused, and the one it took.
    fn ask(
        &self,
        payload: &[u8],
        rsi: impl Fn(&Self) -> Option<rustdds::rpc::SampleIdentity>,
        accept: impl Fn(&Raw, Option<rustdds::rpc::SampleIdentity>, &[SequenceNumber]) -> bool,
    ) -> Option<(Raw, Option<rustdds::rpc::SampleIdentity>)> {
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut sent = Vec::new();
        while Instant::now() < deadline {
            let opts = rustdds::WriteOptionsBuilder::new()
                .related_sample_identity_opt(rsi(self))
                .build();
            let id = self
                .requests
                .write_with_options(Raw(payload.to_vec()), opts)
                .expect("request written");
            sent.push(id.sequence_number);
            let until = Instant::now() + Duration::from_millis(300);
            while Instant::now() < until {
                while let Ok(Some(r)) = self.replies.try_take_one() {
                    let rsi = r.write_options.related_sample_identity();
                    let raw = r.sample.clone();
                    if accept(&raw, rsi, &sent) {
                        return Some((raw, rsi));
                    }
                }
                std::thread::sleep(Duration::from_millis(10));
            }
        }
        None
    }
}

impl Rig {
    /// A request in rmw_cyclonedds' format, numbered `seq`, answered in its format with the
    /// player's rate.
    fn ask_as_cyclone(&self, seq: i64, what: &str) {
        let (reply, _) = self
            .ask(&cyclone_request(seq), |_| None, is_cyclone_reply(seq))
            .unwrap_or_else(|| {
                panic!(
                    "no reply to {what} in 10 s:\n{}",
                    self.player.output_so_far()
                )
            });
        assert_eq!(
            only_double(&reply.0, 16),
            Some((DOUBLE, 500.0)),
            "the reply to {what} is not rmw_cyclonedds' header and GetParameters_Response: \
             {:02x?}",
            reply.0
        );
    }
}

fn cyclone_request(seq: i64) -> Vec<u8> {
    let mut p = CYCLONE_CLIENT.to_le_bytes().to_vec();
    p.extend_from_slice(&seq.to_le_bytes());
    p.extend(get_parameters_body(16, &["rate_hz"]));
    p
}

fn is_cyclone_reply(
    seq: i64,
) -> impl Fn(&Raw, Option<rustdds::rpc::SampleIdentity>, &[SequenceNumber]) -> bool {
    move |r, _, _| {
        r.0.len() >= 16
            && r.0[0..8] == CYCLONE_CLIENT.to_le_bytes()
            && r.0[8..16] == seq.to_le_bytes()
    }
}

#[test]
fn one_server_answers_fastrtps_and_cyclone_requests_in_kind() {
    let rig = Rig::new(domain());

    // rmw_fastrtps_cpp: the body alone; related_sample_identity {the client's reply reader,
    // sequence number unknown}; the reply carries {that reader, the request's sequence number}.
    let body = get_parameters_body(0, &["rate_hz"]);
    let reader = rig.replies.guid();
    let (reply, rsi) = rig
        .ask(
            &body,
            |rig| {
                Some(rustdds::rpc::SampleIdentity {
                    writer_guid: rig.replies.guid(),
                    sequence_number: SequenceNumber::UNKNOWN,
                })
            },
            |_, rsi, sent| {
                rsi.is_some_and(|i| i.writer_guid == reader && sent.contains(&i.sequence_number))
            },
        )
        .unwrap_or_else(|| {
            panic!(
                "no reply to rmw_fastrtps' request format in 10 s:\n{}",
                rig.player.output_so_far()
            )
        });
    assert!(rsi.is_some());
    assert_eq!(
        only_double(&reply.0, 0),
        Some((DOUBLE, 500.0)),
        "the reply is not rmw_fastrtps' plain GetParameters_Response: {:02x?}",
        reply.0
    );

    // rmw_cyclonedds_cpp: the 16-byte header before the body, echoed before the reply's body.
    rig.ask_as_cyclone(7, "rmw_cyclonedds' request format");

    // Neither format (5 bytes: no header, no body): logged and dropped; the server still serves.
    rig.requests
        .write(Raw(vec![1, 2, 3, 4, 5]), None)
        .expect("request written");
    rig.ask_as_cyclone(8, "a request after a malformed one");
    let said = rig.player.output_so_far();
    assert!(
        said.contains("get_parameters: request not read"),
        "the malformed request was not reported:\n{said}"
    );
}

#[test]
fn no_participant_announces_a_clock_reader_of_another_type() {
    let domain = domain();
    let rig = Rig::new(domain);
    // The player's participant has announced its readers once ours has seen its parameter
    // service's request reader.
    let deadline = Instant::now() + Duration::from_secs(10);
    let participant = &rig._participant;
    let seen = |topic: &str| {
        participant
            .discovered_readers()
            .into_iter()
            .filter(|r| r.subscription_topic_data.topic_name == topic)
            .map(|r| r.subscription_topic_data.type_name().clone())
            .collect::<Vec<String>>()
    };
    while seen("rq/agree_impedance_player/get_parametersRequest").is_empty() {
        assert!(
            Instant::now() < deadline,
            "the player's readers were not discovered in 10 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let clock: Vec<String> = seen("rt/clock");
    assert!(
        clock
            .iter()
            .all(|t| t == "rosgraph_msgs::msg::dds_::Clock_"),
        "/clock read as {clock:?}"
    );
    // Without use_sim_time no node reads /clock at all.
    assert!(
        clock.is_empty(),
        "/clock read without use_sim_time: {clock:?}"
    );
    drop(rig);
}

/// ROS 2's own clients on one running node, started plainly (no `RMW_IMPLEMENTATION`): rclpy on
/// its default middleware rmw_fastrtps_cpp gets, describes and sets as `ros2 param` does
/// (tests/python/rclpy_params.py), then the Cyclone DDS peer, speaking rmw_cyclonedds' request
/// header, reads rclpy's set and sets again (tests/python/param_client.py). Each peer skips with
/// its reason when it is not installed (`.ci/run` installs both).
#[test]
fn stock_rclpy_and_a_cyclone_client_set_parameters_on_one_node() {
    let test = "stock_rclpy_and_a_cyclone_client_set_parameters_on_one_node";
    let rclpy = agree_system_tests::python_with("rclpy");
    let cyclone = agree_system_tests::python_with("cyclonedds");
    if let (Err(a), Err(b)) = (&rclpy, &cyclone) {
        agree_system_tests::skip(test, &format!("{a}; {b}"));
        return;
    }
    let domain = domain();
    let mut c = node_command("agree_impedance_player", domain);
    c.env_remove("RMW_IMPLEMENTATION")
        .args(["--ros-args", "-p", "rate_hz:=500.0"]);
    let player = Proc::spawn_up("agree_impedance_player", c);
    let stiffness = "gains.passive_assisted.stiffness";

    match &rclpy {
        Err(why) => agree_system_tests::skip(&format!("{test} (rclpy)"), why),
        Ok(py) => {
            let mut c = std::process::Command::new(py);
            c.arg(agree_system_tests::project_root().join("tests/python/rclpy_params.py"))
                .env("ROS_DOMAIN_ID", domain.to_string())
                .env_remove("RMW_IMPLEMENTATION")
                .args(["--node", "/agree_impedance_player", "--get", "rate_hz"])
                .args([
                    "--set",
                    &format!("{stiffness}=[200.0, 200.0, 100.0, 100.0]"),
                ]);
            let r = agree_system_tests::run(c, Duration::from_secs(60));
            let r = r.expect_success().json();
            println!("{test}: rclpy: {r}");
            assert_eq!(r["rmw"], "rmw_fastrtps_cpp", "{r}");
            assert_eq!(r["got"], serde_json::json!([500.0]), "{r}");
            assert_eq!(r["described"]["read_only"], true, "{r}");
            assert_eq!(
                r["described"]["range"],
                serde_json::json!([[100.0, 5000.0]]),
                "{r}"
            );
            assert_eq!(r["set"]["successful"], true, "{r}");
            assert_eq!(
                r["back"],
                serde_json::json!([[200.0, 200.0, 100.0, 100.0]]),
                "{r}"
            );
        }
    }

    match &cyclone {
        Err(why) => agree_system_tests::skip(&format!("{test} (Cyclone DDS)"), why),
        Ok(py) => {
            let before = if rclpy.is_ok() {
                serde_json::json!([[200.0, 200.0, 100.0, 100.0]])
            } else {
                serde_json::json!([[250.0, 250.0, 120.0, 120.0]])
            };
            let steps = serde_json::json!([
                {"get": [stiffness, "rate_hz"]},
                {"set": {stiffness: [300.0, 300.0, 150.0, 150.0]}},
                {"get": [stiffness]},
            ]);
            let r = agree_system_tests::cyclone_parameter_steps(
                py,
                domain,
                "/agree_impedance_player",
                &steps,
            );
            println!("{test}: Cyclone DDS: {r}");
            let a = &r["answers"];
            assert_eq!(a[0][0], before[0], "{r}");
            assert_eq!(a[0][1], 500.0, "{r}");
            assert_eq!(a[1][0]["successful"], true, "{r}");
            assert_eq!(
                a[2],
                serde_json::json!([[300.0, 300.0, 150.0, 150.0]]),
                "{r}"
            );
        }
    }
    drop(player);
}
