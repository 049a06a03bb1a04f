//! The scheduling node (filled in below).
use crate::config::SchedulerParams;
use agree_runtime::NodeConfig;

pub async fn run_node(_config: NodeConfig<SchedulerParams>) -> anyhow::Result<()> {
    anyhow::bail!("the node is not written yet")
}
