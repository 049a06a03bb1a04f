//! `agree_view`: the session live in Foxglove (ROS args after --ros-args).

use agree_runtime::NodeConfig;
use agree_view::config::{ViewParams, NODE_INFO};
use std::process::ExitCode;

fn main() -> ExitCode {
    agree_runtime::exit_code(run_main())
}

fn run_main() -> anyhow::Result<()> {
    let config = NodeConfig::<ViewParams>::from_args(&NODE_INFO, std::env::args())?;
    let _log = agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    agree_runtime::block_on(agree_view::node::run(config))?
}
