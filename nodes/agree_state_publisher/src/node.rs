//! The DDS side of agree_state_publisher: the URDF on `robot_description` and the hand on
//! `/tf_static` once (latched), then `/tf` and the markers as [`Frames`] decides.

use crate::config::StateParams;
use crate::frames::Frames;
use agree_msgs::std_msgs::msg::String as StringMsg;
use agree_runtime::topics::{
    EXERCISE_TARGET, JOINT_STATES, MARKERS, PLANNED_TRAJECTORY, ROBOT_DESCRIPTION, TF, TF_STATIC,
};
use agree_runtime::{NodeConfig, RosNode};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};

pub async fn run(config: NodeConfig<StateParams>) -> anyhow::Result<()> {
    let mut node = RosNode::new(&config)?;
    node.serve_parameters(&config, &[])?;
    let p = &config.params;
    let model = config.built.clone();
    let urdf = agree_model::urdf::urdf(&model, "agree", &p.max_effort);
    let frames = Arc::new(Mutex::new(Frames::new(
        model,
        p.publish_frequency,
        p.hand_path_s,
    )));
    let description = node.publisher(ROBOT_DESCRIPTION)?;
    description
        .publish(StringMsg { data: urdf })
        .map_err(|e| anyhow::anyhow!("robot_description: {e:?}"))?;
    let tf_static = node.publisher(TF_STATIC)?;
    let fixed = frames
        .lock()
        .expect("not poisoned")
        .static_transforms(node.clock().now());
    tf_static
        .publish(fixed)
        .map_err(|e| anyhow::anyhow!("/tf_static: {e:?}"))?;
    let tf = node.publisher(TF)?;
    let markers = Arc::new(node.publisher(MARKERS)?);
    let shutdown = node.shutdown();
    let (f, m) = (frames.clone(), markers.clone());
    let mut warned = false;
    // States in and transforms out since the last report.
    let counts: Arc<[AtomicU64; 2]> = Arc::default();
    {
        let (counts, loss, rate) = (counts.clone(), p.diagnostics, p.publish_frequency);
        node.report_diagnostics(
            move || loss,
            move || {
                let [states, sent] = &*counts;
                let (states, sent) = (states.swap(0, Relaxed), sent.swap(0, Relaxed));
                vec![(crate::health::CHECK, crate::health::tf(states, sent, rate))]
            },
        )?;
    }
    node.each(JOINT_STATES, move |js, _| {
        counts[0].fetch_add(1, Relaxed);
        // A statement of its own: the lock is released before the publishes, which may wait
        // for a reliable reader (a guard in a match's head lives to the match's end).
        let frames = f.lock().expect("not poisoned").on_joint_state(&js);
        match frames {
            Ok(Some((t, paths))) => {
                counts[1].fetch_add(1, Relaxed);
                if let Err(e) = tf.publish(t) {
                    tracing::warn!("/tf: publish failed: {e:?}");
                }
                if let Err(e) = m.publish(paths) {
                    tracing::warn!("markers: publish failed: {e:?}");
                }
            }
            Ok(None) => {}
            // Once: a stream of them would flood the log at 1 kHz.
            Err(why) if !warned => {
                tracing::warn!("/joint_states: {why} (reported once)");
                warned = true;
            }
            Err(_) => {}
        }
        true
    })?;
    let (f, m) = (frames.clone(), markers.clone());
    node.each(EXERCISE_TARGET, move |t, _| {
        let sphere = f.lock().expect("not poisoned").on_target(&t);
        if let Err(e) = m.publish(sphere) {
            tracing::warn!("markers: publish failed: {e:?}");
        }
        true
    })?;
    let (f, m) = (frames, markers);
    node.each(PLANNED_TRAJECTORY, move |plan, _| {
        let path = f.lock().expect("not poisoned").on_plan(&plan);
        match path {
            Some(path) => {
                if let Err(e) = m.publish(path) {
                    tracing::warn!("markers: publish failed: {e:?}");
                }
            }
            None => tracing::warn!("planned trajectory without the device's joints: no path"),
        }
        true
    })?;
    tracing::info!(
        "robot_description, /tf_static published; /tf at most {} Hz",
        p.publish_frequency
    );
    shutdown.wait().await;
    Ok(())
}
