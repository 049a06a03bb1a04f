//! The DDS side of agree_view: a Foxglove SDK WebSocket server, and a subscription per topic of
//! the session whose samples go out, CDR-encoded as they came, on a channel with the type's
//! `ros2msg` schema (what Foxglove decodes ROS 2 data with). /joint_states is throttled
//! ([`Throttle`]); a client that stops reading loses its oldest messages, the loops nothing. A
//! latched topic's last sample (the URDF, /tf_static, the status, the profile) goes to each client
//! as it subscribes, as a transient-local reader would get it. The e-stop is a Foxglove service
//! (`/agree/estop`, std_srvs/srv/Trigger) that publishes `true` on /agree/estop, as any node of
//! the session may, until the device shows it; releasing it stays the operator's.

use crate::config::ViewParams;
use crate::panel_node::{changed, Handler, Panel, EVENTS_QOS};
use crate::throttle::Throttle;
use agree_msgs::agree_msgs::msg::ExoStatus;
use agree_msgs::rcl_interfaces::msg::ParameterEvent;
use agree_msgs::std_msgs::msg::Bool;
use agree_msgs::std_srvs::srv::{TriggerRequest, TriggerResponse};
use agree_msgs::RosMessage;
use agree_runtime::confirm::{until_confirmed, ESTOP_REPEAT};
use agree_runtime::ros2_client::Publisher;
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
use tokio::sync::broadcast::error::RecvError;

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
    // The device's modes as the status channel reads them, for the e-stop's confirmation: one
    // reader of /agree/status (a second in the same participant got nothing under SROS2).
    let (modes, _) = tokio::sync::broadcast::channel::<u8>(64);
    let mut services = Vec::new();
    if p.estop_service {
        // Under SROS2 the enclave's permissions decide: without them, no e-stop is offered.
        match node.publisher(ESTOP) {
            Ok(estop) => services.push(estop_service(
                estop,
                modes.clone(),
                node.resolve(ESTOP.name)?,
            )),
            Err(e) => tracing::warn!("the view offers no e-stop: {e}"),
        }
    }
    let (handler, mut jobs) = Handler::new();
    let mut server = WebSocketServer::new()
        .name("agree_view")
        .listener(latched.clone())
        .services(services)
        .supported_encodings(["cdr"])
        // Clients reach it through the front (crate::front), which keeps the cap.
        .bind("127.0.0.1", 0)
        .message_backlog_size(p.message_backlog as usize);
    if !p.parameter_nodes.is_empty() {
        server = server.parameter_handler(handler);
    }
    let server = server
        .start()
        .await
        .map_err(|e| anyhow::anyhow!("the view's server: {e}"))?;
    let front = crate::front::bind(&bind.host, bind.port).await?;
    let port = front.local_addr()?.port();
    let sdk = std::net::SocketAddr::from(([127, 0, 0, 1], server.port()));
    let front = tokio::spawn(crate::front::serve(front, sdk, p.max_clients));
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
    let tap = modes.clone();
    view.serve_tapped(STATUS, None, move |s: &ExoStatus| {
        let _ = tap.send(s.mode);
    })?;
    view.serve(PATIENT_PROFILE, None)?;
    view.serve(EXERCISE_TARGET, None)?;
    view.serve(PLANNED_TRAJECTORY, None)?;
    view.serve(EXERCISE_OUTCOME, None)?;
    view.serve(DIAGNOSTICS, None)?;
    view.serve(ROSOUT, None)?;
    tracing::info!(
        "Foxglove view on ws://{}:{} (/joint_states at most {} Hz, at most {} clients)",
        bind.host,
        port,
        p.joint_states_hz,
        p.max_clients
    );
    let (events_tx, mut events) = tokio::sync::mpsc::channel(64);
    if !p.parameter_nodes.is_empty() {
        node.each_on(
            "/parameter_events",
            EVENTS_QOS,
            move |e: ParameterEvent, _| {
                // A full queue drops an event: the panel then shows it on its next read.
                let _ = events_tx.try_send(e);
                true
            },
        )?;
    }
    let mut panel = Panel::new(p.parameter_nodes.clone());
    let shutdown = node.shutdown();
    loop {
        tokio::select! {
            _ = shutdown.wait() => break,
            Some(e) = events.recv() => {
                let values = changed(&e, &p.parameter_nodes);
                if !values.is_empty() {
                    server.publish_parameter_values(values);
                }
            }
            Some(job) = jobs.recv() => tokio::select! {
                _ = shutdown.wait() => break,
                _ = panel.answer(&mut node, job) => {}
            },
        }
    }
    // No new clients; those connected are told the server is going away, and closed.
    front.abort();
    server.stop().wait().await;
    Ok(())
}

/// `/agree/estop` as a Foxglove service: `true` on the topic until the device's status shows
/// ESTOP (a sample written before the writer matched the device's reader is lost, and a secured
/// match takes a second or more), the outcome in words in a Trigger response. Any call raises
/// it, whatever its payload: a malformed request to stop the arm still stops it.
fn estop_service(
    estop: Publisher<Bool>,
    modes: tokio::sync::broadcast::Sender<u8>,
    topic: String,
) -> Service {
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
    let shared = Arc::new((estop, modes, topic.clone()));
    Service::builder(topic, schema).async_handler_fn(move |request: Request| {
        let shared = shared.clone();
        async move {
            let (estop, modes, topic) = &*shared;
            // The modes from now on (a lagging reader sees an error, not a confirmation).
            let mut statuses = Box::pin(futures::stream::unfold(
                modes.subscribe(),
                |mut rx| async move {
                    match rx.recv().await {
                        Ok(mode) => Some((Ok(mode), rx)),
                        Err(RecvError::Lagged(_)) => Some((Err(()), rx)),
                        Err(RecvError::Closed) => None,
                    }
                },
            ));
            let send = || {
                if let Err(e) = estop.publish(Bool { data: true }) {
                    tracing::error!("e-stop from the live view: publish on {topic} failed: {e:?}");
                }
            };
            let shown = |mode: &u8| *mode == ExoStatus::MODE_ESTOP;
            let client = request.client_id();
            let response = match until_confirmed(send, &mut statuses, shown, ESTOP_REPEAT).await {
                Some(n) => {
                    tracing::warn!(
                        "e-stop raised from the live view (client {client:?}): the device shows \
                         it after {n} publication(s) on {topic}"
                    );
                    TriggerResponse {
                        success: true,
                        message: format!("e-stop raised: the device shows ESTOP ({topic})"),
                    }
                }
                None => {
                    let message = format!(
                        "the device does not show the e-stop after {} publications on {topic} \
                         in {:.0} s: stop the device by hand",
                        ESTOP_REPEAT.at_most,
                        ESTOP_REPEAT.every.as_secs_f64() * f64::from(ESTOP_REPEAT.at_most)
                    );
                    tracing::error!("e-stop from the live view (client {client:?}): {message}");
                    TriggerResponse {
                        success: false,
                        message,
                    }
                }
            };
            agree_msgs::encode(&response).map_err(|e| e.to_string())
        }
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
        throttle: Option<Throttle>,
    ) -> anyhow::Result<()> {
        self.serve_tapped(spec, throttle, |_: &M| {})
    }

    /// As [`View::serve`], with `tap` shown every sample as it comes.
    fn serve_tapped<M: RosMessage>(
        &mut self,
        spec: TopicSpec<M>,
        mut throttle: Option<Throttle>,
        mut tap: impl FnMut(&M) + Send + 'static,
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
            tap(&m);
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
