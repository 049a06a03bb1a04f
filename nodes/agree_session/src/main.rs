//! `agree_session`: the therapy session's conductor node (ROS args after --ros-args). Started by
//! `launch_scripts/therapy_session.launch.yaml`; it ends the launch when the session is over.

use agree_runtime::NodeConfig;
use agree_session::config::{SessionParams, NODE_INFO};
use std::process::ExitCode;

fn main() -> ExitCode {
    agree_runtime::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let config = NodeConfig::<SessionParams>::from_args(&NODE_INFO, std::env::args())?;
    let _log = agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    if let Some(a) = config.args.user_args.get(1) {
        anyhow::bail!("unexpected argument `{a}` (agree_session takes only ROS arguments)");
    }
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?
        .block_on(agree_session::node::run_node(config))
}
