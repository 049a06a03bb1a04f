//! Subscribe to a topic of a known type and report its statistics.

use crate::stats::{Summary, TopicStats};
use agree_msgs::RosMessage;
use agree_runtime::{NoParams, NodeConfig, QosSpec, RosNode};
use futures::StreamExt;
use std::time::{Duration, Instant};

/// What to measure and when to stop.
#[derive(Debug, Clone)]
pub struct HzOptions {
    pub topic: String,
    pub qos: QosSpec,
    /// Leave this many first samples out: a secured reader that just joined gets what it
    /// missed while its keys were exchanged in one late burst, which is not the stream's rate.
    pub skip: u64,
    /// Stop after this many samples (0 = no limit), not counting the skipped ones.
    pub count: u64,
    /// Stop this long after the first sample (None = no limit).
    pub duration: Option<Duration>,
    /// Give up this long after start if `count` was not reached.
    pub timeout: Option<Duration>,
    /// Print a rate line every second.
    pub progress: bool,
    /// Keep the last sample for the summary.
    pub keep_last: bool,
}

pub async fn hz<M: RosMessage>(
    config: NodeConfig<NoParams>,
    opts: HzOptions,
) -> anyhow::Result<Summary> {
    let mut node = RosNode::new(&config)?;
    let topic = node.resolve(&opts.topic)?;
    let sub = node.subscription_on::<M>(&topic, opts.qos)?;
    let shutdown = node.shutdown();
    let mut stats = TopicStats::default();
    let start = Instant::now();
    let mut first: Option<Instant> = None;
    let mut window = (Instant::now(), 0u64);
    let mut last: Option<M> = None;
    let mut skipped = 0u64;
    let mut stream = Box::pin(sub.async_stream());
    loop {
        let deadline = match (first, opts.duration, opts.timeout) {
            (Some(f), Some(d), _) => Some(f + d),
            (_, _, Some(t)) => Some(start + t),
            _ => None,
        };
        let sleep = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d.into()).await,
                None => futures::future::pending().await,
            }
        };
        let item = tokio::select! {
            item = stream.next() => item,
            _ = sleep => break,
            _ = shutdown.wait() => break,
        };
        let Some(item) = item else { break };
        let (msg, info) = match item {
            Ok(x) => x,
            Err(e) => {
                tracing::warn!("{topic}: {e:?}");
                continue;
            }
        };
        if skipped < opts.skip {
            skipped += 1;
            continue;
        }
        let recv = agree_msgs::builtin_interfaces::msg::Time::now_system().to_nanos();
        first.get_or_insert_with(Instant::now);
        let source = info.source_timestamp().map(|t| t.to_nanos());
        let publisher = format!("{:?}", info.publisher_gid());
        stats.record(recv, source, &publisher, info.sequence_number());
        if opts.keep_last {
            last = Some(msg);
        }
        if opts.progress && window.0.elapsed() >= Duration::from_secs(1) {
            let n = stats.received() - window.1;
            println!(
                "{topic}: {:.1} Hz",
                n as f64 / window.0.elapsed().as_secs_f64()
            );
            window = (Instant::now(), stats.received());
        }
        if opts.count > 0 && stats.received() >= opts.count {
            break;
        }
    }
    let cpu = agree_runtime::cpu::process_cpu_seconds().unwrap_or(f64::NAN);
    let mut summary = stats.summary(&topic, cpu);
    summary.last = last.map(|m| serde_json::to_value(m)).transpose()?;
    Ok(summary)
}
