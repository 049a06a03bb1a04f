//! agree_view: the therapy session live in Foxglove, on the Foxglove WebSocket protocol, with no
//! ROS installation on the viewing computer. The core ([`config`], [`throttle`]) decides what a
//! view is sent and where it listens; the node ([`node`]) subscribes to the suite's topics and
//! serves them as channels with their ROS 2 schemas (`ros2msg`, CDR).

pub mod config;
#[cfg(feature = "node")]
pub mod node;
pub mod throttle;
