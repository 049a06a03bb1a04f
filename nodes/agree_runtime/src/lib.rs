//! ROS 2 conventions shared by every node of the AGREE suite: command line and parameters,
//! DDS context (domain, localhost-only discovery), QoS profiles, the topic contract, name
//! resolution, ROS time, logging and shutdown.
//!
//! Without its default feature `dds` the crate is the part the nodes' cores use: arguments,
//! typed parameters and their documentation, names, the clock, logging. A core that reached
//! for DDS would not compile that way, and the cores' unit tests are built that way.

pub mod args;
pub mod clock;
pub mod cpu;
pub mod diagnostics;
pub mod health;
pub mod info;
pub mod lifecycle;
pub mod log;
pub mod names;
pub mod param_server;
pub mod params;
pub mod realtime;
pub mod rosout;
pub mod security;
pub mod topics;
pub mod type_description;

#[cfg(feature = "dds")]
pub mod actions;
#[cfg(feature = "dds")]
pub mod client;
#[cfg(feature = "dds")]
pub mod confirm;
#[cfg(feature = "dds")]
pub mod context;
#[cfg(feature = "dds")]
pub mod health_node;
#[cfg(feature = "dds")]
pub mod lifecycle_node;
#[cfg(feature = "dds")]
pub mod node;
#[cfg(feature = "dds")]
pub mod param_client;
#[cfg(feature = "dds")]
pub mod param_services;
#[cfg(feature = "dds")]
pub mod qos;
#[cfg(feature = "dds")]
pub mod reply;
#[cfg(feature = "dds")]
pub mod shutdown;
#[cfg(feature = "dds")]
pub mod worker;

pub use agree_msgs::qos::QosSpec;
pub use args::RosArgs;
pub use clock::{Clock, PeriodStats, PeriodicLoop};
pub use info::{ConfigError, NodeInfo};
pub use params::{check_range, NoParams, NodeParams, ParamError};

#[cfg(feature = "dds")]
pub use context::{DdsConfig, DiscoveryRange, RpcPeers};
#[cfg(feature = "dds")]
pub use node::{on_each, NodeConfig, RosNode, RuntimeError};
#[cfg(feature = "dds")]
pub use qos::DdsQos;
#[cfg(feature = "dds")]
pub use shutdown::Shutdown;
#[cfg(feature = "dds")]
pub use worker::{spawn_worker, Worker};

/// Re-exported so node crates use the same versions.
#[cfg(feature = "dds")]
pub use ros2_client;
#[cfg(feature = "dds")]
pub use rustdds;

/// Run a node's async body on the suite's runtime: two worker threads (a node's DDS and
/// control tasks on a 2-core machine), timers and I/O enabled. The error is the runtime's
/// failing to start; the body's own result is returned as it is.
#[cfg(feature = "dds")]
pub fn block_on<F: std::future::Future>(body: F) -> std::io::Result<F::Output> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?
        .block_on(body))
}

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
