//! `agree_bag play`: publish a bag's messages with their recorded timing (scaled by --rate) and
//! the QoS their publishers offered, optionally with /clock.

use agree_bag::{BagMessage, BagReader, Filter};
use agree_msgs::rosgraph_msgs::msg::Clock;
use agree_msgs::testgen::Random;
use agree_msgs::{RosMessage, TypeVisitor};
use agree_runtime::topics::CLOCK;
use agree_runtime::{NoParams, NodeConfig, QosSpec, RosNode};
use ros2_client::Publisher;
use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};

pub struct PlayOptions {
    pub rate: f64,
    pub looping: bool,
    pub topics: Vec<String>,
    pub start_offset: f64,
    pub clock: bool,
    pub delay: f64,
}

/// A publisher for one topic that takes CDR bytes.
trait RawPublisher {
    fn publish(&self, data: &[u8]) -> anyhow::Result<()>;
}

struct Typed<M: RosMessage>(Publisher<M>);

impl<M: RosMessage> RawPublisher for Typed<M> {
    fn publish(&self, data: &[u8]) -> anyhow::Result<()> {
        let m: M = agree_msgs::decode(data)?;
        self.0.publish(m).map_err(|e| anyhow::anyhow!("{e:?}"))
    }
}

/// Creates the publisher of the type whose ROS name matches.
struct MakePublisher<'a> {
    node: &'a mut RosNode,
    ros_type: &'a str,
    topic: &'a str,
    qos: QosSpec,
    made: Option<anyhow::Result<Box<dyn RawPublisher>>>,
}

impl TypeVisitor for MakePublisher<'_> {
    fn visit<T: RosMessage + Random>(&mut self) {
        if self.made.is_none() && T::ROS_TYPE == self.ros_type {
            self.made = Some(
                self.node
                    .publisher_on::<T>(self.topic, self.qos)
                    .map(|p| Box::new(Typed(p)) as Box<dyn RawPublisher>)
                    .map_err(anyhow::Error::from),
            );
        }
    }
}

pub async fn play(
    config: NodeConfig<NoParams>,
    bag: &Path,
    opts: PlayOptions,
) -> anyhow::Result<()> {
    let reader = BagReader::open(bag)?;
    let info = reader.info();
    let mut node = RosNode::new(&config)?;
    let shutdown = node.shutdown();
    let mut publishers: HashMap<String, Box<dyn RawPublisher>> = HashMap::new();
    for t in &info.topics {
        if !opts.topics.is_empty() && !opts.topics.contains(&t.name) {
            continue;
        }
        let qos = t.offered_qos.first().copied().unwrap_or(QosSpec::DEFAULT);
        let mut make = MakePublisher {
            node: &mut node,
            ros_type: &t.ros_type,
            topic: &t.name,
            qos,
            made: None,
        };
        agree_msgs::visit_all_types(&mut make);
        match make.made {
            Some(Ok(p)) => {
                publishers.insert(t.name.clone(), p);
            }
            Some(Err(e)) => return Err(e.context(format!("cannot publish {}", t.name))),
            None => tracing::warn!(
                "{} has type {}, which this build does not know: skipped",
                t.name,
                t.ros_type
            ),
        }
    }
    let clock_pub = if opts.clock {
        Some(node.publisher(CLOCK)?)
    } else {
        None
    };
    let start_ns = info.starting_time_ns + (opts.start_offset * 1e9) as u64;
    let filter = Filter {
        topics: publishers.keys().cloned().collect(),
        start_ns: Some(start_ns),
        end_ns: None,
    };
    let messages: Vec<BagMessage> = reader.messages(&filter)?;
    tracing::info!(
        "playing {} messages of {} topics from {}",
        messages.len(),
        publishers.len(),
        bag.display()
    );
    // Give subscribers time to match, as `ros2 bag play --delay` does.
    tokio::time::sleep(Duration::from_secs_f64(opts.delay.max(0.0))).await;
    loop {
        let wall0 = Instant::now();
        let mut last_clock = None::<Instant>;
        for m in &messages {
            let due =
                wall0 + Duration::from_secs_f64((m.log_time - start_ns) as f64 * 1e-9 / opts.rate);
            let now = Instant::now();
            if due > now {
                tokio::select! {
                    _ = tokio::time::sleep(due - now) => {}
                    _ = shutdown.wait() => return Ok(()),
                }
            }
            if shutdown.is_requested() {
                return Ok(());
            }
            if let Some(cp) = &clock_pub {
                if last_clock.is_none_or(|t| t.elapsed() >= Duration::from_millis(10)) {
                    let t =
                        agree_msgs::builtin_interfaces::msg::Time::from_nanos(m.log_time as i64);
                    let _ = cp.publish(Clock { clock: t });
                    last_clock = Some(Instant::now());
                }
            }
            if let Some(p) = publishers.get(&*m.topic) {
                if let Err(e) = p.publish(&m.data) {
                    tracing::warn!("{}: {e:#}", m.topic);
                }
            }
        }
        if !opts.looping || shutdown.is_requested() {
            break;
        }
    }
    // Let reliable retransmissions of the last messages finish.
    tokio::time::sleep(Duration::from_millis(300)).await;
    tracing::info!("played {} messages", messages.len());
    Ok(())
}
