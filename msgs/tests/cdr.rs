//! CDR wire format: golden bytes, round trips of every type, malformed input.

use agree_msgs::builtin_interfaces::msg::Time;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::testgen::{Gen, Random};
use agree_msgs::{decode, encode, CdrError, RosMessage, TypeVisitor};
use proptest::prelude::*;

fn hex(s: &str) -> Vec<u8> {
    let s: String = s.split_whitespace().collect();
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

/// The 96-byte worked example of ../shared/docs/ros2-wire.md.
fn golden_joint_state() -> (JointState, Vec<u8>) {
    let msg = agree_msgs::testgen::wire_example_joint_state();
    let bytes = hex(
        "00010000 00f15365 f4010000 05000000 62617365 00 000000 02000000 03000000 6a3100 00 03000000 6a3200 00
         02000000 00000000 000000000000f03f 0000000000000040 02000000 00000000 000000000000e03f 000000000000e0bf 00000000",
    );
    (msg, bytes)
}

#[test]
fn joint_state_golden_bytes() {
    let (msg, bytes) = golden_joint_state();
    assert_eq!(bytes.len(), 96);
    assert_eq!(encode(&msg).unwrap(), bytes);
    assert_eq!(decode::<JointState>(&bytes).unwrap(), msg);
}

#[test]
fn option_bytes_and_trailing_padding_are_ignored() {
    // Cyclone DDS may send `00 01 00 0N` with N padding bytes at the end.
    let (msg, mut bytes) = golden_joint_state();
    bytes[3] = 0x03;
    bytes.extend_from_slice(&[0, 0, 0]);
    assert_eq!(decode::<JointState>(&bytes).unwrap(), msg);
}

#[test]
fn big_endian_payloads_decode() {
    let msg = Time {
        sec: -2,
        nanosec: 7,
    };
    let bytes = hex("00000000 fffffffe 00000007");
    assert_eq!(decode::<Time>(&bytes).unwrap(), msg);
}

#[test]
fn empty_service_request_is_one_byte() {
    let req = agree_msgs::std_srvs::srv::TriggerRequest::default();
    assert_eq!(encode(&req).unwrap(), hex("00010000 00"));
}

#[test]
fn unknown_encapsulation_is_an_error() {
    let (_, mut bytes) = golden_joint_state();
    bytes[1] = 0x03; // PL_CDR_LE: not a plain message
    assert!(matches!(
        decode::<JointState>(&bytes),
        Err(CdrError::UnknownEncapsulation([0x00, 0x03]))
    ));
    assert!(matches!(
        decode::<JointState>(&[0, 1]),
        Err(CdrError::MissingHeader { len: 2 })
    ));
}

#[test]
fn every_truncation_is_an_error() {
    let (_, bytes) = golden_joint_state();
    for len in 0..bytes.len() {
        assert!(
            decode::<JointState>(&bytes[..len]).is_err(),
            "a prefix of {len} bytes decoded"
        );
    }
}

#[test]
fn impossible_lengths_are_errors_without_huge_allocations() {
    let (_, bytes) = golden_joint_state();
    // Offsets (including the 4-byte header): frame_id length at 12, name count at 24,
    // first name length at 28, position count at 44.
    for offset in [12usize, 24, 28, 44] {
        for count in [u32::MAX, 0x7fff_ffff, 1 << 28, 97] {
            let mut b = bytes.clone();
            b[offset..offset + 4].copy_from_slice(&count.to_le_bytes());
            assert!(
                decode::<JointState>(&b).is_err(),
                "count {count:#x} at offset {offset} decoded"
            );
        }
    }
}

#[test]
fn names_come_from_the_msg_files() {
    assert_eq!(JointState::ROS_TYPE, "sensor_msgs/msg/JointState");
    assert_eq!(JointState::DDS_TYPE, "sensor_msgs::msg::dds_::JointState_");
    assert_eq!(
        agree_msgs::std_srvs::srv::TriggerResponse::DDS_TYPE,
        "std_srvs::srv::dds_::Trigger_Response_"
    );
    assert_eq!(
        agree_msgs::agree_msgs::msg::ImpedanceCommand::ROS_TYPE,
        "agree_msgs/msg/ImpedanceCommand"
    );
    assert_eq!(agree_msgs::agree_msgs::msg::ModeCommand::MODE_ESTOP, 3);
    assert_eq!(
        agree_msgs::agree_msgs::msg::LearnedTrajectory::METHOD_HMM,
        "hmm"
    );
    assert!(agree_msgs::type_info("trajectory_msgs/msg/JointTrajectory").is_some());
}

/// Encodes a random value of every type and checks it decodes to the same value, and that no
/// strict prefix or single-byte corruption of it makes the decoder panic.
struct RoundTrip {
    seed: u64,
    checked: usize,
}

impl TypeVisitor for RoundTrip {
    fn visit<T: RosMessage + Random>(&mut self) {
        let mut g = Gen::new(self.seed);
        let value = T::random(&mut g);
        let bytes = encode(&value).unwrap();
        let back: T = decode(&bytes).unwrap_or_else(|e| panic!("{}: {e}", T::ROS_TYPE));
        assert_eq!(back, value, "{} did not round-trip", T::ROS_TYPE);
        // Every prefix of a short message; of a long one (a MarkerArray of random markers runs
        // to kilobytes, and each decode is linear) 200 spread over it and the last 32.
        let n = bytes.len();
        let step = (n / 200).max(1);
        let lens = (4..n).step_by(step).chain(n.saturating_sub(32).max(4)..n);
        for len in lens {
            assert!(
                decode::<T>(&bytes[..len]).is_err(),
                "{}: a prefix of {len} of {} bytes decoded",
                T::ROS_TYPE,
                bytes.len()
            );
        }
        let mut corrupt = bytes.clone();
        let i = 4 + (g.next_u64() as usize) % (bytes.len() - 4).max(1);
        if i < corrupt.len() {
            corrupt[i] ^= 0xff;
            let _ = decode::<T>(&corrupt); // Ok or Err, never a panic
        }
        self.checked += 1;
    }
}

proptest! {
    // 100 seeds, each over every type (about 110): 11 000 round trips.
    #![proptest_config(ProptestConfig::with_cases(100))]
    #[test]
    fn every_type_round_trips(seed in any::<u64>()) {
        let mut v = RoundTrip { seed, checked: 0 };
        agree_msgs::visit_all_types(&mut v);
        prop_assert_eq!(v.checked, agree_msgs::ALL_TYPES.len());
        prop_assert!(v.checked >= 23);
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let mut b = bytes;
        if b.len() >= 2 { b[0] = 0; b[1] = 1; }
        let _ = decode::<JointState>(&b);
        let _ = decode::<agree_msgs::agree_msgs::msg::DemonstrationSet>(&b);
        let _ = decode::<agree_msgs::trajectory_msgs::msg::JointTrajectory>(&b);
    }
}
