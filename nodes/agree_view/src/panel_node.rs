//! Foxglove's parameter panel served over the session's own parameter services
//! ([`crate::panel`] maps names and values). The SDK's handler only queues a request; the
//! node's task answers it, one at a time, since the DDS clients belong to the node: a panel is
//! a person clicking, not a stream. A node's clients are made the first time the panel asks for
//! it, so a view nobody opens the panel of adds no endpoints to the session.

use crate::panel::{by_node, from_panel, panel_name, split_name, to_panel};
use agree_msgs::rcl_interfaces::msg::{Parameter, ParameterEvent, ParameterValue};
use agree_runtime::param_client::ParamClient;
use agree_runtime::RosNode;
use foxglove::websocket::{
    AnyClient, GetParametersResponder, Parameter as PanelParameter, ParameterHandler,
    SetParametersResponder,
};
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// One call to a node's parameter service.
const CALL: Duration = Duration::from_secs(2);
/// How long a node's services may take to appear the first time the panel asks for it; after
/// that, a node that did not appear (not running) is asked for only briefly.
const FIRST_WAIT: Duration = Duration::from_secs(2);
const NEXT_WAIT: Duration = Duration::from_millis(100);
/// Requests queued for the node's task; beyond, a request is answered "busy".
const QUEUE: usize = 32;

pub enum Job {
    Get(Vec<String>, GetParametersResponder),
    Set(Vec<PanelParameter>, SetParametersResponder),
}

/// The SDK's side: requests into the queue, never a wait on its poll loop.
pub struct Handler(mpsc::Sender<Job>);

impl Handler {
    pub fn new() -> (Arc<Handler>, mpsc::Receiver<Job>) {
        let (tx, rx) = mpsc::channel(QUEUE);
        (Arc::new(Handler(tx)), rx)
    }

    fn queue(&self, client: &AnyClient, job: Job) {
        if let Err(e) = self.0.try_send(job) {
            client.send_error("the view is busy with other parameter requests; try again");
            match e.into_inner() {
                Job::Get(_, r) => r.respond(Vec::new()),
                Job::Set(_, r) => r.respond(Vec::new()),
            }
        }
    }
}

impl ParameterHandler for Handler {
    fn get(
        &self,
        client: AnyClient,
        names: Vec<String>,
        _id: Option<String>,
        responder: GetParametersResponder,
    ) {
        self.queue(&client, Job::Get(names, responder));
    }

    fn set(
        &self,
        client: AnyClient,
        parameters: Vec<PanelParameter>,
        _id: Option<String>,
        responder: SetParametersResponder,
    ) {
        self.queue(&client, Job::Set(parameters, responder));
    }
}

/// The node's side: the clients of each node the panel has asked for.
pub struct Panel {
    nodes: Vec<String>,
    clients: HashMap<String, (ParamClient, bool)>,
    warned: Vec<String>,
}

impl Panel {
    pub fn new(nodes: Vec<String>) -> Panel {
        Panel {
            nodes,
            clients: HashMap::new(),
            warned: Vec::new(),
        }
    }

    pub async fn answer(&mut self, me: &mut RosNode, job: Job) {
        match job {
            Job::Get(names, responder) => {
                let client = responder.client();
                let values = self.get(me, &client, names).await;
                responder.respond(values);
            }
            Job::Set(parameters, responder) => {
                let client = responder.client();
                let values = self.set(me, &client, parameters).await;
                responder.respond(values);
            }
        }
    }

    /// The named parameters, or every parameter of every node when none is named.
    async fn get(
        &mut self,
        me: &mut RosNode,
        client: &AnyClient,
        names: Vec<String>,
    ) -> Vec<PanelParameter> {
        let wanted = if names.is_empty() {
            let mut all = Vec::new();
            let nodes = self.nodes.clone();
            self.await_ready(me, client, &nodes).await;
            for node in nodes {
                // Those not running were named once by await_ready.
                let Some((c, true)) = self.clients.get(&node) else {
                    continue;
                };
                match c.names(CALL).await {
                    Ok(names) => all.push((node, names)),
                    Err(e) => client.send_warning(e),
                }
            }
            all
        } else {
            by_node(&names)
        };
        let mut out = Vec::new();
        for (node, params) in wanted {
            let values = self.values(me, client, &node, params).await;
            out.extend(in_panel(&node, values));
        }
        out
    }

    /// Each parameter set by its node, which answers for it; the values in effect afterwards.
    async fn set(
        &mut self,
        me: &mut RosNode,
        client: &AnyClient,
        parameters: Vec<PanelParameter>,
    ) -> Vec<PanelParameter> {
        let names: Vec<String> = parameters.iter().map(|p| p.name.clone()).collect();
        let mut out = Vec::new();
        for (node, params) in by_node(&names) {
            let current: HashMap<String, ParameterValue> = self
                .values(me, client, &node, params.clone())
                .await
                .into_iter()
                .collect();
            let mut asked = Vec::new();
            for p in parameters
                .iter()
                .filter(|p| node_of(&p.name) == Some(&node))
            {
                let param = split_name(&p.name).map_or("", |(_, n)| n);
                let json = serde_json::to_value(p).unwrap_or_default();
                match from_panel(&json, current.get(param).map(|v| v.r#type)) {
                    Ok(ros) => asked.push(Parameter {
                        name: param.to_string(),
                        value: ros.value,
                    }),
                    Err(e) => client.send_error(format!("not set: {e}")),
                }
            }
            if asked.is_empty() {
                continue;
            }
            let Some(c) = self.ready(me, client, &node).await else {
                continue;
            };
            match c.set(asked.clone(), CALL).await {
                Ok(results) => {
                    for (p, r) in asked.iter().zip(results) {
                        if r.successful {
                            tracing::info!("{node}: {} set from the live view", p.name);
                        } else {
                            // The node's own reason, as `ros2 param set` prints it.
                            client.send_error(format!(
                                "{}: not set: {}",
                                panel_name(&node, &p.name),
                                r.reason
                            ));
                        }
                    }
                }
                Err(e) => client.send_error(format!("{node}: not set: {e}")),
            }
            let values = self.values(me, client, &node, params).await;
            out.extend(in_panel(&node, values));
        }
        out
    }

    async fn values(
        &mut self,
        me: &mut RosNode,
        client: &AnyClient,
        node: &str,
        params: Vec<String>,
    ) -> Vec<(String, ParameterValue)> {
        let Some(c) = self.ready(me, client, node).await else {
            return Vec::new();
        };
        match c.values(params, CALL).await {
            Ok(v) => v,
            Err(e) => {
                client.send_warning(e);
                Vec::new()
            }
        }
    }

    /// `node`'s clients once its services are seen; `None` (the client told once) if the node
    /// is not one of the panel's, or not running.
    async fn ready(
        &mut self,
        me: &mut RosNode,
        client: &AnyClient,
        node: &str,
    ) -> Option<&ParamClient> {
        if !self.nodes.iter().any(|n| n == node) {
            client.send_warning(format!(
                "{node} is not among the view's parameter_nodes ({})",
                self.nodes.join(", ")
            ));
            return None;
        }
        self.await_ready(me, client, &[node.to_string()]).await;
        match self.clients.get(node) {
            Some((c, true)) => Some(c),
            _ => None,
        }
    }

    /// Makes the clients of `nodes` not asked for before and waits for the services of those
    /// not seen yet, all at once: a node that is not running costs one wait, not one each.
    async fn await_ready(&mut self, me: &mut RosNode, client: &AnyClient, nodes: &[String]) {
        for node in nodes {
            if self.clients.contains_key(node) {
                continue;
            }
            match ParamClient::new(me, node) {
                Ok(c) => {
                    self.clients.insert(node.clone(), (c, false));
                }
                Err(e) => client.send_error(format!("{node}: its parameters cannot be read: {e}")),
            }
        }
        let me = &*me;
        let waits = self
            .clients
            .iter_mut()
            .filter(|(n, (_, seen))| !seen && nodes.contains(n))
            .map(|(node, (c, seen))| {
                let first = !self.warned.contains(node);
                async move {
                    let wait = if first { FIRST_WAIT } else { NEXT_WAIT };
                    *seen = c.ready(me, wait).await;
                    (!*seen && first).then(|| node.clone())
                }
            });
        for node in futures::future::join_all(waits).await.into_iter().flatten() {
            tracing::info!("{node}: no parameter services within {FIRST_WAIT:?}; not in the panel");
            client.send_warning(format!(
                "{node} is not running: its parameters are not shown"
            ));
            self.warned.push(node);
        }
    }
}

fn node_of(name: &str) -> Option<&str> {
    split_name(name).map(|(n, _)| n)
}

/// `node`'s parameters as the panel names them (unset ones left out).
fn in_panel(
    node: &str,
    values: Vec<(String, ParameterValue)>,
) -> impl Iterator<Item = PanelParameter> + '_ {
    values
        .into_iter()
        .filter_map(move |(name, value)| panel(&panel_name(node, &name), &value))
}

/// The protocol's parameter from the panel JSON ([`to_panel`]), `None` for an unset value.
fn panel(name: &str, value: &ParameterValue) -> Option<PanelParameter> {
    let json = to_panel(name, value)?;
    match serde_json::from_value(json) {
        Ok(p) => Some(p),
        Err(e) => {
            tracing::warn!("{name}: not shown in the panel: {e}");
            None
        }
    }
}

/// What /parameter_events says changed (a set from the panel, `ros2 param set` or any other
/// client alike), for the panels subscribed to those names.
pub fn changed(e: &ParameterEvent, nodes: &[String]) -> Vec<PanelParameter> {
    if !nodes.contains(&e.node) {
        return Vec::new();
    }
    e.new_parameters
        .iter()
        .chain(&e.changed_parameters)
        .filter_map(|p| panel(&panel_name(&e.node, &p.name), &p.value))
        .collect()
}

/// /parameter_events as rclcpp publishes it.
pub use agree_runtime::param_services::PARAMETERS_QOS as EVENTS_QOS;
