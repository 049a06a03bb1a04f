//! The DDS side of agree_view: a Foxglove SDK WebSocket server, and a subscription per topic of
//! the session whose samples go out, CDR-encoded as they came, on a channel with the type's
//! `ros2msg` schema (what Foxglove decodes ROS 2 data with). /joint_states is throttled
//! ([`Throttle`]); a client that stops reading loses its oldest messages, the loops nothing. A
//! latched topic's last sample (the URDF, /tf_static, the status, the profile) goes to each client
//! as it subscribes, as a transient-local reader would get it. The e-stop is a Foxglove service
//! (`/agree/estop`, std_srvs/srv/Trigger) that publishes `true` on /agree/estop, as any node of
//! the session may; releasing it stays the operator's.

use crate::config::ViewParams;
use crate::throttle::Throttle;
use agree_msgs::std_msgs::msg::Bool;
use agree_msgs::std_srvs::srv::{TriggerRequest, TriggerResponse};
use agree_msgs::RosMessage;
use agree_runtime::topics::TopicSpec;
use agree_runtime::topics::{
    DIAGNOSTICS, ESTOP, EXERCISE_OUTCOME, EXERCISE_TARGET, JOINT_STATES, MARKERS, PATIENT_PROFILE,
    PLANNED_TRAJECTORY, ROBOT_DESCRIPTION, ROSOUT, STATUS, TF, TF_STATIC,
};
use agree_runtime::{NodeConfig, RosNode};
use foxglove::websocket::service::{Request, Service, ServiceSchema};
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, ChannelId, RawChannel, Schema, WebSocketServer};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A latched channel and its last sample, CDR.
type LastSample = (Arc<RawChannel>, Vec<u8>);

/// The last sample of each latched channel.
#[derive(Default)]
struct Latched(Mutex<HashMap<ChannelId, LastSample>>);

impl ServerListener for Latched {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let latest = self
            .0
            .lock()
            .expect("not poisoned")
            .get(&channel.id())
            .cloned();
        if let Some((channel, bytes)) = latest {
            channel.log_to_sink(&bytes, client.sink_id());
        }
    }
}

pub async fn run(config: NodeConfig<ViewParams>) -> anyhow::Result<()> {
    let mut node = RosNode::new(&config)?;
    node.serve_parameters(&config, &[])?;
    let (p, bind) = (&config.params, &config.built);
    if !bind.local {
        tracing::warn!(
            "the view listens on {}: reachable from other computers, not only this one",
            bind.host
        );
    }
    let latched = Arc::new(Latched::default());
    let services = if p.estop_service {
        vec![estop_service(
            node.publisher(ESTOP)?,
            node.resolve(ESTOP.name)?,
        )]
    } else {
        Vec::new()
    };
    let server = WebSocketServer::new()
        .name("agree_view")
        .listener(latched.clone())
        .services(services)
        .supported_encodings(["cdr"])
        .bind(&bind.host, bind.port)
        .message_backlog_size(p.message_backlog as usize)
        .start()
        .await
        .map_err(|e| anyhow::anyhow!("the view on {}:{}: {e}", bind.host, bind.port))?;
    let epoch = Instant::now();
    let clock = move || epoch.elapsed().as_nanos() as u64;
    let mut view = View {
        node: &mut node,
        latched,
        clock,
    };
    view.serve(JOINT_STATES, Some(Throttle::hz(p.joint_states_hz)))?;
    view.serve(TF, None)?;
    view.serve(TF_STATIC, None)?;
    view.serve(ROBOT_DESCRIPTION, None)?;
    view.serve(MARKERS, None)?;
    view.serve(STATUS, None)?;
    view.serve(PATIENT_PROFILE, None)?;
    view.serve(EXERCISE_TARGET, None)?;
    view.serve(PLANNED_TRAJECTORY, None)?;
    view.serve(EXERCISE_OUTCOME, None)?;
    view.serve(DIAGNOSTICS, None)?;
    view.serve(ROSOUT, None)?;
    tracing::info!(
        "Foxglove view on ws://{}:{} (/joint_states at most {} Hz)",
        bind.host,
        server.port(),
        p.joint_states_hz
    );
    node.shutdown().wait().await;
    // Clients are told the server is going away, and their connections closed.
    server.stop().wait().await;
    Ok(())
}

/// `/agree/estop` as a Foxglove service: `true` on the topic, the outcome in a Trigger response.
/// Any call raises it, whatever its payload: a malformed request to stop the arm still stops it.
fn estop_service(estop: agree_runtime::ros2_client::Publisher<Bool>, topic: String) -> Service {
    let schema = ServiceSchema::new("std_srvs/srv/Trigger")
        .with_request(
            "cdr",
            Schema::new(
                TriggerRequest::ROS_TYPE,
                "ros2msg",
                TriggerRequest::SCHEMA.as_bytes(),
            ),
        )
        .with_response(
            "cdr",
            Schema::new(
                TriggerResponse::ROS_TYPE,
                "ros2msg",
                TriggerResponse::SCHEMA.as_bytes(),
            ),
        );
    Service::builder(topic.clone(), schema).handler_fn(move |request: Request| {
        let response = match estop.publish(Bool { data: true }) {
            Ok(()) => {
                tracing::warn!(
                    "e-stop raised from the live view (client {:?}): true on {topic}",
                    request.client_id()
                );
                TriggerResponse {
                    success: true,
                    message: format!("e-stop raised: true published on {topic}"),
                }
            }
            Err(e) => {
                tracing::error!("e-stop from the live view not published on {topic}: {e:?}");
                TriggerResponse {
                    success: false,
                    message: format!("the e-stop could not be published on {topic}: {e:?}"),
                }
            }
        };
        agree_msgs::encode(&response).map_err(|e| e.to_string())
    })
}

struct View<'a, C> {
    node: &'a mut RosNode,
    latched: Arc<Latched>,
    clock: C,
}

impl<C: Fn() -> u64 + Copy + Send + 'static> View<'_, C> {
    /// One topic as a channel of the view: its resolved name, CDR, the type's schema.
    fn serve<M: RosMessage>(
        &mut self,
        spec: TopicSpec<M>,
        mut throttle: Option<Throttle>,
    ) -> anyhow::Result<()> {
        let topic = self.node.resolve(spec.name)?;
        let channel = ChannelBuilder::new(&topic)
            .message_encoding("cdr")
            .schema(Schema::new(M::ROS_TYPE, "ros2msg", M::SCHEMA.as_bytes()))
            .build_raw()
            .map_err(|e| anyhow::anyhow!("channel {topic}: {e}"))?;
        let latched = spec.qos.transient_local.then(|| self.latched.clone());
        let clock = self.clock;
        let mut warned = false;
        self.node.each(spec, move |m, _| {
            let wanted = channel.has_sinks() || latched.is_some();
            if !wanted || throttle.as_mut().is_some_and(|t| !t.admit(clock())) {
                return true;
            }
            match agree_msgs::encode(&m) {
                Ok(bytes) => {
                    channel.log(&bytes);
                    if let Some(l) = &latched {
                        let mut last = l.0.lock().expect("not poisoned");
                        last.insert(channel.id(), (channel.clone(), bytes));
                    }
                }
                // Once: a stream of them would flood the log at 1 kHz.
                Err(e) if !warned => {
                    tracing::warn!("{topic}: not sent to the view: {e} (reported once)");
                    warned = true;
                }
                Err(_) => {}
            }
            true
        })?;
        Ok(())
    }
}
