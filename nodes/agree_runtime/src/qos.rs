//! QoS profiles as rclcpp defines them (rmw_qos_profile_default, _sensor_data, and the usual
//! "latched" transient-local profile), as RustDDS policies.

use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;
use rustdds::QosPolicies;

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

    /// As a ros2-client profile (automatic liveliness, infinite deadline and lifespan, as rclcpp).
    pub fn profile(&self) -> QosProfile {
        let history = match self.depth {
            Some(d) => History::KeepLast { depth: d as usize },
            None => History::KeepAll,
        };
        let reliability = if self.reliable {
            // rclcpp's default: a full send window blocks publish for at most 100 ms.
            Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            }
        } else {
            Reliability::BestEffort
        };
        let durability = if self.transient_local {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        };
        QosProfile::subscription_default()
            .reliability(reliability)
            .durability(durability)
            .history(history)
    }

    /// As RustDDS policies.
    pub fn policies(&self) -> QosPolicies {
        QosPolicies::from(&self.profile())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rustdds::policy;

    #[test]
    fn profiles_match_rclcpp() {
        let d = QosSpec::DEFAULT.policies();
        assert!(d.is_reliable() && d.is_volatile());
        assert_eq!(d.history(), Some(policy::History::KeepLast { depth: 10 }));
        let s = QosSpec::SENSOR_DATA.policies();
        assert!(!s.is_reliable());
        assert_eq!(s.history(), Some(policy::History::KeepLast { depth: 5 }));
        let l = QosSpec::LATCHED.policies();
        assert!(l.is_reliable() && !l.is_volatile());
        assert_eq!(l.durability(), Some(policy::Durability::TransientLocal));
    }
}
