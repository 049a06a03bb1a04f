//! `agree_recorder --ros-args -p output:=BAG -p topics:="['/joint_states', '/agree/status']"`

use agree_recorder::config::{RecorderParams, NODE_INFO};
use agree_runtime::NodeConfig;
use std::process::ExitCode;

fn main() -> ExitCode {
    agree_runtime::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let config = NodeConfig::<RecorderParams>::from_args(&NODE_INFO, std::env::args())?;
    let _log = agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    if config.args.user_args.len() > 1 {
        anyhow::bail!(
            "unexpected arguments {:?}: the recorder takes ROS parameters (--ros-args -p ...)",
            &config.args.user_args[1..]
        );
    }
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?
        .block_on(agree_recorder::node::run(config))
}
