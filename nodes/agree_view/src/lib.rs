//! agree_view: the therapy session live in Foxglove, on the Foxglove WebSocket protocol, with no
//! ROS installation on the viewing computer. The core ([`config`], [`throttle`], [`panel`],
//! [`clients`]) decides what a view is sent, where it listens, how the parameter panel's names
//! and values map to ROS 2's and how many clients it serves; the node ([`node`]) subscribes to
//! the suite's topics and serves them as channels with their ROS 2 schemas (`ros2msg`, CDR),
//! the panel over the nodes' own parameter services (`panel_node`) and the cap on clients in
//! front of the SDK's server (`front`).

pub mod clients;
pub mod config;
#[cfg(feature = "node")]
pub mod front;
#[cfg(feature = "node")]
pub mod node;
pub mod panel;
#[cfg(feature = "node")]
pub mod panel_node;
pub mod throttle;
