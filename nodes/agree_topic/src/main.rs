//! `agree_topic hz TOPIC`: like `ros2 topic hz`, plus lost samples, latency and CPU.

use agree_msgs::testgen::Random;
use agree_msgs::{RosMessage, TypeVisitor};
use agree_runtime::{NoParams, NodeConfig, NodeInfo, QosSpec};
use agree_topic::node::{hz, HzOptions};
use agree_topic::stats::Summary;
use clap::{Parser, Subcommand, ValueEnum};
use futures::future::BoxFuture;
use std::time::Duration;

const NODE_INFO: NodeInfo = NodeInfo {
    name: "agree_topic",
    defaults: &[(
        "config/topic.yaml",
        include_str!("../../../config/topic.yaml"),
    )],
};

#[derive(Parser)]
#[command(
    version,
    about = "Topic tools for the AGREE suite (no ROS installation needed)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Reliability {
    Reliable,
    BestEffort,
}

#[derive(Subcommand)]
enum Command {
    /// Receive rate, lost samples (sequence gaps), latency and CPU of a topic.
    Hz {
        topic: String,
        /// ROS type of the topic.
        #[arg(long = "type", default_value = "sensor_msgs/msg/JointState")]
        ty: String,
        /// Leave the first this many samples out of the figures (a joining reader's catch-up).
        #[arg(long, default_value_t = 0)]
        skip: u64,
        /// Stop after this many samples (0 = until SIGINT or --duration), not counting skipped.
        #[arg(long, default_value_t = 0)]
        count: u64,
        /// Stop this many seconds after the first sample.
        #[arg(long)]
        duration: Option<f64>,
        /// Give up after this many seconds.
        #[arg(long)]
        timeout: Option<f64>,
        /// Subscription reliability.
        #[arg(long, value_enum, default_value = "reliable")]
        qos: Reliability,
        /// History depth of the subscription.
        #[arg(long, default_value_t = 100)]
        depth: u32,
        /// Print the summary as one JSON line.
        #[arg(long)]
        json: bool,
        /// Include the last sample in the summary.
        #[arg(long)]
        last: bool,
    },
}

/// Runs `hz` for the message type whose ROS name matches.
struct Dispatch {
    ros_type: String,
    config: Option<NodeConfig<NoParams>>,
    opts: HzOptions,
    future: Option<BoxFuture<'static, anyhow::Result<Summary>>>,
}

impl TypeVisitor for Dispatch {
    fn visit<T: RosMessage + Random>(&mut self) {
        if T::ROS_TYPE == self.ros_type {
            if let Some(config) = self.config.take() {
                self.future = Some(Box::pin(hz::<T>(config, self.opts.clone())));
            }
        }
    }
}

fn main() -> std::process::ExitCode {
    agree_runtime::exit_code(run())
}

fn run() -> anyhow::Result<()> {
    let config = NodeConfig::<NoParams>::from_args(&NODE_INFO, std::env::args())?;
    let _log = agree_runtime::log::init(&config.name, config.args.log_level.as_deref());
    let cli = Cli::parse_from(&config.args.user_args);
    let Command::Hz {
        topic,
        ty,
        skip,
        count,
        duration,
        timeout,
        qos,
        depth,
        json,
        last,
    } = cli.command;
    let spec = match qos {
        Reliability::Reliable => QosSpec::reliable_stream(depth),
        Reliability::BestEffort => QosSpec {
            reliable: false,
            transient_local: false,
            depth: Some(depth),
        },
    };
    let opts = HzOptions {
        topic,
        qos: spec,
        skip,
        count,
        duration: duration.map(Duration::from_secs_f64),
        timeout: timeout.map(Duration::from_secs_f64),
        progress: !json,
        keep_last: last,
    };
    let mut d = Dispatch {
        ros_type: ty.clone(),
        config: Some(config),
        opts,
        future: None,
    };
    agree_msgs::visit_all_types(&mut d);
    let future = d.future.ok_or_else(|| {
        anyhow::anyhow!(
            "unknown message type `{ty}` (see agree_msgs::ALL_TYPES for the known ones)"
        )
    })?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let summary = rt.block_on(future)?;
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "{}: {} received, {} lost, {:.1} Hz over {:.2} s; latency p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; cpu {:.2} s",
            summary.topic, summary.received, summary.lost, summary.rate_hz, summary.duration_s,
            summary.latency_p50_ms, summary.latency_p99_ms, summary.latency_max_ms, summary.cpu_s
        );
    }
    if count > 0 && summary.received < count {
        anyhow::bail!(
            "received {} of {count} samples on {}",
            summary.received,
            summary.topic
        );
    }
    Ok(())
}
