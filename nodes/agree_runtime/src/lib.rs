//! ROS 2 conventions shared by every node of the AGREE suite: command line and parameters,
//! DDS context (domain, localhost-only discovery), QoS profiles, the topic contract, name
//! resolution, ROS time, logging and shutdown.

pub mod actions;
pub mod args;
pub mod clock;
pub mod confirm;
pub mod context;
pub mod cpu;
pub mod log;
pub mod names;
pub mod node;
pub mod param_server;
pub mod param_services;
pub mod params;
pub mod qos;
pub mod realtime;
pub mod security;
pub mod shutdown;
pub mod topics;

pub use args::RosArgs;
pub use clock::{Clock, PeriodStats, PeriodicLoop};
pub use context::{DdsConfig, DiscoveryRange, RpcPeers};
pub use node::{on_each, NodeConfig, NodeInfo, RosNode, RuntimeError};
pub use params::{check_range, NoParams, NodeParams, ParamError};
pub use qos::{DdsQos, QosSpec};
pub use shutdown::Shutdown;

/// Re-exported so node crates use the same versions.
pub use ros2_client;
pub use rustdds;

/// The end of every node's `main`: print an error with its causes as one readable message
/// (no backtrace dump for a bad parameter) and exit non-zero.
pub fn exit_code(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
