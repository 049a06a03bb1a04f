//! The contract's QoS profiles ([`QosSpec`], agree_msgs) as RustDDS policies.

pub use agree_msgs::qos::QosSpec;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::QosProfile;
use rustdds::QosPolicies;

/// A [`QosSpec`] as DDS sees it.
pub trait DdsQos {
    /// As a ros2-client profile (automatic liveliness, infinite deadline and lifespan, as rclcpp).
    fn profile(&self) -> QosProfile;
    /// As RustDDS policies.
    fn policies(&self) -> QosPolicies;
}

impl DdsQos for QosSpec {
    fn profile(&self) -> QosProfile {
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

    fn policies(&self) -> QosPolicies {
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
