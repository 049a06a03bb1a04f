//! ROS 2 actions on ros2-client with the suite's message types.
//!
//! ros2-client's action server takes its own `Message` trait; [`Wire`] carries a suite type
//! through it unchanged (serde-transparent, so the CDR is the type's own).

use crate::qos::{DdsQos, QosSpec};
use agree_msgs::RosMessage;
use ros2_client::action::ActionServerQosPolicies;
use serde::{Deserialize, Serialize};

/// A suite message as ros2-client's action and service types want it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Wire<T>(pub T);

impl<T: RosMessage> ros2_client::Message for Wire<T> {}

/// The action server of goal `G`, result `R` and feedback `F`.
pub type ActionServer<G, R, F> = ros2_client::action::AsyncActionServer<Wire<G>, Wire<R>, Wire<F>>;

/// rcl_action's defaults (include/rcl_action/default_qos.h): services as
/// rmw_qos_profile_services_default, feedback reliable keep-last 10, status latched.
pub fn server_qos() -> ActionServerQosPolicies {
    let services = QosSpec::DEFAULT.profile();
    ActionServerQosPolicies {
        goal_service: services.clone(),
        result_service: services.clone(),
        cancel_service: services,
        feedback_publisher: QosSpec::DEFAULT.profile(),
        status_publisher: QosSpec::LATCHED.profile(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_msgs::control_msgs::action::FollowJointTrajectoryResult;

    #[test]
    fn a_wrapped_message_encodes_as_the_message_itself() {
        let r = FollowJointTrajectoryResult {
            error_code: -5,
            error_string: "goal tolerance".into(),
        };
        assert_eq!(
            agree_msgs::encode(&Wire(r.clone())).unwrap(),
            agree_msgs::encode(&r).unwrap()
        );
        let back: Wire<FollowJointTrajectoryResult> =
            agree_msgs::decode(&agree_msgs::encode(&r).unwrap()).unwrap();
        assert_eq!(back.0, r);
    }
}
