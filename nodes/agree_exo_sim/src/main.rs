use agree_exo_sim::params::{ExoSimParams, NODE_INFO};
use agree_runtime::NodeConfig;
use std::process::ExitCode;

fn main() -> ExitCode {
    agree_runtime::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let config = NodeConfig::<ExoSimParams>::from_args(&NODE_INFO, std::env::args())?;
    agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?
        .block_on(agree_exo_sim::node::run(config))
}
