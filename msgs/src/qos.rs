//! QoS profiles as rclcpp defines them (rmw_qos_profile_default, _sensor_data, and the usual
//! "latched" transient-local profile), as data: what a topic of the contract asks for and what a
//! bag's metadata records. agree_runtime turns them into DDS policies.

/// The reliability, durability and history of a profile, as data (also written into bags).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosSpec {
    pub reliable: bool,
    pub transient_local: bool,
    /// `None` = keep all.
    pub depth: Option<u32>,
}

impl QosSpec {
    /// rmw_qos_profile_default: reliable, volatile, keep last 10.
    pub const DEFAULT: QosSpec = QosSpec {
        reliable: true,
        transient_local: false,
        depth: Some(10),
    };
    /// rmw_qos_profile_sensor_data: best effort, volatile, keep last 5.
    pub const SENSOR_DATA: QosSpec = QosSpec {
        reliable: false,
        transient_local: false,
        depth: Some(5),
    };
    /// Latched: reliable, transient local, keep last 1 (late joiners get the last sample).
    pub const LATCHED: QosSpec = QosSpec {
        reliable: true,
        transient_local: true,
        depth: Some(1),
    };

    /// Reliable and volatile with a deeper history, for 1 kHz streams that must not lose samples
    /// when a reader is a few milliseconds late.
    pub const fn reliable_stream(depth: u32) -> QosSpec {
        QosSpec {
            reliable: true,
            transient_local: false,
            depth: Some(depth),
        }
    }
}
