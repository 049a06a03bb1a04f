//! The DDS side of agree_exo_sim: a fixed-rate loop on its own thread publishing `/joint_states`.

use crate::motion;
use crate::params::ExoSimParams;
use agree_msgs::sensor_msgs::msg::JointState;
use agree_msgs::std_msgs::msg::Header;
use agree_runtime::topics::JOINT_STATES;
use agree_runtime::{NodeConfig, PeriodicLoop, RosNode};
use std::time::{Duration, Instant};

pub async fn run(config: NodeConfig<ExoSimParams>) -> anyhow::Result<()> {
    let p = config.params.clone();
    let mut node = RosNode::new(&config)?;
    let publisher = node.publisher(JOINT_STATES)?;
    let shutdown = node.shutdown();
    let clock = node.clock();

    if p.wait_for_subscribers > 0 {
        let deadline = Instant::now() + Duration::from_secs_f64(p.wait_timeout_s);
        tracing::info!(
            "waiting for {} /joint_states subscriber(s)",
            p.wait_for_subscribers
        );
        let topic = node.resolve(JOINT_STATES.name)?;
        while node.inner().subscription_count(&topic) < p.wait_for_subscribers as usize {
            if shutdown.is_requested() {
                return Ok(());
            }
            if Instant::now() > deadline {
                anyhow::bail!(
                    "no {} /joint_states subscriber(s) matched within {} s (wait_timeout_s)",
                    p.wait_for_subscribers,
                    p.wait_timeout_s
                );
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    // The 1 kHz loop runs on its own thread so the async runtime's scheduling cannot delay it.
    let loop_thread = std::thread::Builder::new().name("exo_loop".into()).spawn(
        move || -> anyhow::Result<(u64, u64)> {
            let n = p.joint_names.len();
            let mut msg = JointState {
                header: Header {
                    stamp: clock.now(),
                    frame_id: p.frame_id.clone(),
                },
                name: p.joint_names.clone(),
                position: vec![0.0; n],
                velocity: vec![0.0; n],
                effort: vec![0.0; n],
            };
            let period = Duration::from_secs_f64(1.0 / p.rate_hz);
            let mut rate = PeriodicLoop::new(period);
            let start = Instant::now();
            let mut last_report = start;
            while !shutdown.is_requested() && (p.max_cycles == 0 || rate.cycles < p.max_cycles) {
                let now = rate.wait();
                let t = (now - start).as_secs_f64();
                motion::sample(&p.motion, t, &mut msg.position, &mut msg.velocity);
                msg.header.stamp = clock.now();
                if let Err(e) = publisher.publish(msg.clone()) {
                    tracing::warn!("publishing /joint_states failed: {e:?}");
                }
                if now - last_report >= Duration::from_secs(5) {
                    last_report = now;
                    if let Some(s) = rate.take_period_stats() {
                        tracing::info!(
                            "loop period p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms; late cycles {}",
                            s.p50 * 1e3,
                            s.p99 * 1e3,
                            s.max * 1e3,
                            rate.late_cycles
                        );
                    }
                }
            }
            // Let reliable retransmissions of the last samples finish before the writer goes.
            std::thread::sleep(Duration::from_millis(300));
            Ok((rate.cycles, rate.late_cycles))
        },
    )?;
    let (cycles, late) = tokio::task::spawn_blocking(move || loop_thread.join())
        .await?
        .map_err(|_| anyhow::anyhow!("the control loop thread panicked"))??;
    let cpu = agree_runtime::cpu::process_cpu_seconds();
    tracing::info!(
        "stopped after {cycles} cycles ({late} late); cpu {:.3} s",
        cpu.unwrap_or(f64::NAN)
    );
    Ok(())
}
