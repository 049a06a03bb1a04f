//! The DDS side of agree_hmm_learner: every DemonstrationSet on `/agree/demonstrations` is learned
//! on a worker thread (learning must not stall the DDS callbacks) and the result is published on
//! `/agree/learned_trajectory` with its method and metrics. A set that cannot be learned is logged
//! with the reason and nothing is published: the player keeps the last good trajectory.

use crate::config::LearnerNodeParams;
use crate::online::{demos_of, learn_set, learned_message, write_outputs};
use agree_msgs::agree_msgs::msg::DemonstrationSet;
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::health_node::TaskCell;
use agree_runtime::topics::{DEMONSTRATIONS, LEARNED_TRAJECTORY};
use agree_runtime::{spawn_worker, NodeConfig, RosNode};

pub use crate::CHECK;
use std::sync::mpsc;

/// The threads that compare every method once the learned trajectory is published, at the
/// lowest priority (niceness 19): the comparison is for the report, while the learned exercise
/// plays meanwhile. On the two shared cores of a session, rayon's default pool at normal
/// priority stalled the player's setpoint loop for 100-112 ms during that exercise (CI at
/// 9efd4a1: its tracking 0.17 deg RMS worse than the course's replay of it).
fn comparison_pool() -> anyhow::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("compare_{i}"))
        .start_handler(|_| {
            if let Err(e) = agree_runtime::realtime::background_current_thread(19) {
                tracing::warn!("the comparison thread keeps its priority: {e}");
            }
        })
        .build()
        .map_err(|e| anyhow::anyhow!("the comparison threads: {e}"))
}

pub async fn run_node(config: NodeConfig<LearnerNodeParams>) -> anyhow::Result<()> {
    let mut node = RosNode::new(&config)?;
    // Read-only here, for ROS 2 tools (`ros2 param get/describe`).
    node.serve_parameters(&config, &[])?;
    let publisher = node.publisher(LEARNED_TRAJECTORY)?;
    let shutdown = node.shutdown();
    let clock = node.clock();
    let topic = node.resolve(DEMONSTRATIONS.name)?;
    let (tx, rx) = mpsc::channel::<DemonstrationSet>();
    node.forward(DEMONSTRATIONS, &tx, |set| set)?;
    drop(tx);
    let p = config.params.clone();
    let model = config.built.clone();
    let out_topic = node.resolve(LEARNED_TRAJECTORY.name)?;
    tracing::info!(
        "learning {} from {topic}, publishing on {out_topic}",
        p.method
    );
    let task = TaskCell::new(format!("a DemonstrationSet on {topic}"));
    let report = task.clone();
    let loss = p.diagnostics;
    node.report_diagnostics(move || loss, move || vec![(CHECK, report.check())])?;
    let background = comparison_pool()?;
    let worker_shutdown = shutdown.clone();
    let worker = spawn_worker("learner", move || {
        while !worker_shutdown.is_requested() {
            let Ok(set) = rx.recv_timeout(std::time::Duration::from_millis(100)) else {
                continue;
            };
            let n = set.demonstrations.len();
            task.running(format!(
                "learning {} from {n} demonstrations ({})",
                set.exercise, p.method
            ));
            let learned = demos_of(&p, &set)
                .and_then(|demos| learn_set(&p, &model, &demos, p.method).map(|o| (demos, o)));
            match learned {
                Ok((demos, o)) => {
                    let header = Header {
                        stamp: clock.now(),
                        frame_id: String::new(),
                    };
                    let msg = learned_message(&set.exercise, &o, header);
                    tracing::info!(
                        "{}: {} from {n} demonstrations in {:.0} ms ({:.1} s, {})",
                        set.exercise,
                        p.method,
                        o.computation_time_s * 1e3,
                        o.learned.trajectory.duration(),
                        crate::report::summary_line(&o)
                    );
                    // Said where the operator sees it, not only in report.json.
                    for e in &o.excluded {
                        tracing::warn!(
                            "{}: demonstration {} left out: {}",
                            set.exercise,
                            e.demo,
                            e.reason
                        );
                    }
                    if let Err(e) = publisher.publish(msg) {
                        tracing::error!("{out_topic}: publish failed: {e:?}");
                    }
                    let learned = format!(
                        "{}: {} learned from {n} demonstrations, published on {out_topic}",
                        set.exercise, p.method
                    );
                    if p.output_dir.is_some() {
                        task.running(format!("{learned}; comparing every method"));
                    }
                    if let Some(out) = &p.output_dir {
                        let dir = out.join(&set.exercise);
                        let written =
                            background.install(|| write_outputs(&p, &model, &set, &demos, o, &dir));
                        match written {
                            Ok(()) => tracing::info!(
                                "{}: every method compared in {}",
                                set.exercise,
                                dir.display()
                            ),
                            Err(e) => tracing::error!("{}: {e}", dir.display()),
                        }
                    }
                    task.done(learned);
                }
                Err(e) => {
                    tracing::error!("{}: {n} demonstrations not learned: {e}", set.exercise);
                    task.failed(format!(
                        "{}: {n} demonstrations not learned: {e}",
                        set.exercise
                    ));
                }
            }
        }
    })?;
    shutdown.wait().await;
    worker.await?;
    Ok(())
}
