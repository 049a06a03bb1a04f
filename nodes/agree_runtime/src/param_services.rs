//! rclcpp's parameter services (`~/list_parameters`, `~/get_parameters`,
//! `~/get_parameter_types`, `~/describe_parameters`, `~/set_parameters`,
//! `~/set_parameters_atomically`) and `/parameter_events` over ros2-client; the decisions are
//! [`crate::param_server`]'s. ros2-client's own parameter services are off: they are fixed to the
//! rmw_fastrtps mapping, know no descriptions, ranges or read-only parameters, and publish
//! `/parameter_events` latched, where rclcpp's readers are volatile.

use crate::actions::Wire;
use crate::node::{NodeConfig, RosNode, RuntimeError};
use crate::param_server::{LiveParams, RuntimeParam};
use crate::params::NodeParams;
use crate::qos::{DdsQos, QosSpec};
use agree_msgs::rcl_interfaces::msg::{
    ListParametersResult, Parameter, ParameterDescriptor, ParameterEvent, ParameterValue,
    SetParametersResult,
};
use agree_msgs::rcl_interfaces::srv::*;
use agree_msgs::RosMessage;
use ros2_client::{Name, ServiceTypeName};
use std::sync::{Arc, Mutex};
use tokio::sync::watch;

/// A server of the suite's messages.
type WireServer<Req, Resp> = ros2_client::Server<Wire<Req>, Wire<Resp>>;

/// Writes `reply` once the requester's reply reader is matched, or after
/// [`crate::reply::REPLY_WAIT`].
async fn reply_when_matched<Req: RosMessage, Resp: RosMessage>(
    server: &WireServer<Req, Resp>,
    id: ros2_client::RmwRequestId,
    reply: Wire<Resp>,
    resolved: &str,
) {
    match crate::reply::until_not(|| server.reply_reader_pending(id)).await {
        Some(waited) if waited > std::time::Duration::ZERO => {
            tracing::debug!("{resolved}: waited {waited:?} for the requester's reply reader")
        }
        Some(_) => {}
        None => tracing::warn!(
            "{resolved}: the requester's reply reader is not matched after {:?}; replying \
             anyway (the reply may be lost)",
            crate::reply::REPLY_WAIT
        ),
    }
    match server.async_send_response(id, reply).await {
        Ok(()) => tracing::debug!("{resolved}: replied to {id:?}"),
        Err(e) => tracing::warn!("{resolved}: response not sent: {e:?}"),
    }
}

/// rmw_qos_profile_parameters: reliable, volatile, keep last 1000 (services and events alike).
pub const PARAMETERS_QOS: QosSpec = QosSpec::reliable_stream(1000);

/// `log_level`, which every node serves: the level of its log from now on (rcl's names).
fn log_level(start: Option<&str>) -> RuntimeParam {
    RuntimeParam {
        value: serde_yaml_ng::Value::String(start.unwrap_or("info").to_string()),
        check: |v| match v.as_str().map(crate::log::parse_level) {
            Some(Some(_)) => Ok(()),
            _ => Err(format!(
                "log_level {}: expected debug, info, warn, error or fatal",
                serde_yaml_ng::to_string(v).unwrap_or_default().trim()
            )),
        },
        apply: |v| {
            let level = v.as_str().unwrap_or("info");
            match crate::log::set_level(level) {
                // Seen only when the new level lets it through: the change is in effect.
                Ok(()) => tracing::debug!("log_level: now {level}"),
                Err(e) => tracing::warn!("log_level: {e}"),
            }
        },
    }
}

impl RosNode {
    /// The resolved name of service `name` (of type `package/srv/type_name`, which the node
    /// then describes) and the request format of the suite's own clients.
    pub(crate) fn service_name(
        &mut self,
        name: &str,
        package: &str,
        type_name: &str,
    ) -> Result<(String, Name, ros2_client::ServiceMapping), RuntimeError> {
        let resolved = self.resolve(name)?;
        let service = Name::parse(&resolved).map_err(|e| RuntimeError::Dds(format!("{e:?}")))?;
        self.uses_type(&format!("{package}/srv/{type_name}"), true);
        Ok((resolved, service, self.rpc().mapping()))
    }

    fn server<Req: RosMessage, Resp: RosMessage>(
        &mut self,
        name: &str,
        package: &str,
        type_name: &str,
        qos: QosSpec,
    ) -> Result<(String, WireServer<Req, Resp>), RuntimeError> {
        let (resolved, service, mapping) = self.service_name(name, package, type_name)?;
        let server = self
            .inner()
            .create_server::<Wire<Req>, Wire<Resp>>(
                mapping,
                &service,
                &ServiceTypeName::new(package, type_name),
                qos.profile(),
                qos.profile(),
            )
            .map_err(|e| RuntimeError::Dds(format!("{resolved}: {e:?}")))?;
        Ok((resolved, server))
    }

    /// Serves `srv` (`~/name` resolves under the node) of type `package/srv/type_name`, calling
    /// `answer` for each request, until shutdown.
    pub fn serve<Req: RosMessage, Resp: RosMessage>(
        &mut self,
        name: &str,
        package: &str,
        type_name: &str,
        qos: QosSpec,
        mut answer: impl FnMut(Req) -> Resp + Send + 'static,
    ) -> Result<(), RuntimeError> {
        let (resolved, server) = self.server::<Req, Resp>(name, package, type_name, qos)?;
        let shutdown = self.shutdown();
        tokio::spawn(async move {
            loop {
                let request = tokio::select! {
                    r = server.async_receive_request() => r,
                    _ = shutdown.wait() => return,
                };
                match request {
                    Ok((id, Wire(req))) => {
                        tracing::debug!("{resolved}: request {id:?}");
                        let reply = Wire(answer(req));
                        reply_when_matched(&server, id, reply, &resolved).await;
                    }
                    Err(e) => tracing::warn!("{resolved}: request not read: {e:?}"),
                }
            }
        });
        Ok(())
    }

    /// As [`RosNode::serve`], but each request is answered by a task of its own: a request
    /// that comes while another is being answered (a lifecycle transition running its hook) is
    /// answered at once.
    pub fn serve_async<Req, Resp, F, Fut>(
        &mut self,
        name: &str,
        package: &str,
        type_name: &str,
        qos: QosSpec,
        answer: F,
    ) -> Result<(), RuntimeError>
    where
        Req: RosMessage,
        Resp: RosMessage,
        F: Fn(Req) -> Fut + Send + 'static,
        Fut: std::future::Future<Output = Resp> + Send + 'static,
    {
        let (resolved, server) = self.server::<Req, Resp>(name, package, type_name, qos)?;
        let server = Arc::new(server);
        let shutdown = self.shutdown();
        tokio::spawn(async move {
            loop {
                let request = tokio::select! {
                    r = server.async_receive_request() => r,
                    _ = shutdown.wait() => return,
                };
                match request {
                    Ok((id, Wire(req))) => {
                        tracing::debug!("{resolved}: request {id:?}");
                        let reply = answer(req);
                        let server = server.clone();
                        let resolved = resolved.clone();
                        tokio::spawn(async move {
                            let reply = Wire(reply.await);
                            reply_when_matched(&server, id, reply, &resolved).await;
                        });
                    }
                    Err(e) => tracing::warn!("{resolved}: request not read: {e:?}"),
                }
            }
        });
        Ok(())
    }

    /// The parameter services of this node over `config`'s parameters, of which `dynamic`
    /// (names, or groups ending in `.`) may change at run time. The receiver always holds the
    /// parameters in effect.
    pub fn serve_parameters<P>(
        &mut self,
        config: &NodeConfig<P>,
        dynamic: &[&str],
    ) -> Result<watch::Receiver<P>, RuntimeError>
    where
        P: NodeParams + Clone + Send + Sync + 'static,
    {
        let live = LiveParams::new(
            config.param_set.clone(),
            config.info.docs(),
            dynamic,
            config.params.clone(),
        )
        .with_fixed(
            crate::params::USE_SIM_TIME,
            serde_yaml_ng::Value::Bool(config.use_sim_time),
        )
        .with_runtime("log_level", log_level(config.args.log_level.as_deref()));
        let (tx, rx) = watch::channel(config.params.clone());
        self.serve_parameter_services(Arc::new(Mutex::new(Live { live, tx })))?;
        Ok(rx)
    }

    /// The six services and the events over any node's parameters. Not generic, so compiled
    /// once, here: generic over the node's struct, they were a fifth of the player's binary.
    fn serve_parameter_services(&mut self, live: Shared) -> Result<(), RuntimeError> {
        let events = self.publisher_on::<ParameterEvent>("/parameter_events", PARAMETERS_QOS)?;
        let clock = self.clock();
        let node = self.fully_qualified_name();
        let lock = |l: &Shared| l.clone();
        let l = lock(&live);
        self.serve(
            "~/list_parameters",
            "rcl_interfaces",
            "ListParameters",
            PARAMETERS_QOS,
            move |r: ListParametersRequest| ListParametersResponse {
                result: l.lock().expect("not poisoned").list(&r.prefixes, r.depth),
            },
        )?;
        let l = lock(&live);
        self.serve(
            "~/get_parameters",
            "rcl_interfaces",
            "GetParameters",
            PARAMETERS_QOS,
            move |r: GetParametersRequest| GetParametersResponse {
                values: l.lock().expect("not poisoned").get(&r.names),
            },
        )?;
        let l = lock(&live);
        self.serve(
            "~/get_parameter_types",
            "rcl_interfaces",
            "GetParameterTypes",
            PARAMETERS_QOS,
            move |r: GetParameterTypesRequest| GetParameterTypesResponse {
                types: l.lock().expect("not poisoned").types(&r.names),
            },
        )?;
        let l = lock(&live);
        self.serve(
            "~/describe_parameters",
            "rcl_interfaces",
            "DescribeParameters",
            PARAMETERS_QOS,
            move |r: DescribeParametersRequest| DescribeParametersResponse {
                descriptors: l.lock().expect("not poisoned").describe(&r.names),
            },
        )?;
        // A change takes effect (the receiver) under the lock, so that concurrent sets take
        // effect in the order they were applied; it is announced on /parameter_events after
        // the lock is released, as a reliable publish may wait for a reader.
        let effect = move |live: &dyn Served, changed: Vec<Parameter>| {
            if changed.is_empty() {
                return None;
            }
            for p in &changed {
                tracing::info!("parameter {} set by a set_parameters request", p.name);
            }
            live.take_effect();
            Some(ParameterEvent {
                stamp: clock.now(),
                node: node.clone(),
                changed_parameters: changed,
                ..Default::default()
            })
        };
        let announce = move |event: Option<ParameterEvent>| {
            if let Some(e) = event {
                if let Err(e) = events.publish(e) {
                    tracing::warn!("/parameter_events: publish failed: {e:?}");
                }
            }
        };
        let (effect, announce) = (Arc::new(effect), Arc::new(announce));
        let (l, e, a) = (lock(&live), effect.clone(), announce.clone());
        self.serve(
            "~/set_parameters",
            "rcl_interfaces",
            "SetParameters",
            PARAMETERS_QOS,
            move |r: SetParametersRequest| {
                let (results, event) = {
                    let mut live = l.lock().expect("not poisoned");
                    let (results, changed) = live.set(&r.parameters);
                    (results, e(&*live, changed))
                };
                a(event);
                SetParametersResponse { results }
            },
        )?;
        let (l, e, a) = (lock(&live), effect, announce);
        self.serve(
            "~/set_parameters_atomically",
            "rcl_interfaces",
            "SetParametersAtomically",
            PARAMETERS_QOS,
            move |r: SetParametersAtomicallyRequest| {
                let (result, event) = {
                    let mut live = l.lock().expect("not poisoned");
                    let result = live.set_atomically(&r.parameters);
                    let changed = if result.successful {
                        r.parameters.clone()
                    } else {
                        Vec::new()
                    };
                    (result, e(&*live, changed))
                };
                a(event);
                SetParametersAtomicallyResponse { result }
            },
        )?;
        Ok(())
    }
}

/// What the services ask of a node's live parameters, whatever the node's struct.
trait Served: Send {
    fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult;
    fn get(&self, names: &[String]) -> Vec<ParameterValue>;
    fn types(&self, names: &[String]) -> Vec<u8>;
    fn describe(&self, names: &[String]) -> Vec<ParameterDescriptor>;
    /// Each parameter on its own; the results, and those that took effect.
    fn set(&mut self, params: &[Parameter]) -> (Vec<SetParametersResult>, Vec<Parameter>);
    fn set_atomically(&mut self, params: &[Parameter]) -> SetParametersResult;
    /// Hands the parameters now in effect to the node (its receiver).
    fn take_effect(&self);
}

type Shared = Arc<Mutex<dyn Served>>;

/// A node's live parameters and the sender of its receiver.
struct Live<P> {
    live: LiveParams<P>,
    tx: watch::Sender<P>,
}

impl<P: NodeParams + Clone + Send + Sync + 'static> Served for Live<P> {
    fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        self.live.list(prefixes, depth)
    }
    fn get(&self, names: &[String]) -> Vec<ParameterValue> {
        self.live.get(names)
    }
    fn types(&self, names: &[String]) -> Vec<u8> {
        self.live.types(names)
    }
    fn describe(&self, names: &[String]) -> Vec<ParameterDescriptor> {
        self.live.describe(names)
    }
    fn set(&mut self, params: &[Parameter]) -> (Vec<SetParametersResult>, Vec<Parameter>) {
        self.live.set(params)
    }
    fn set_atomically(&mut self, params: &[Parameter]) -> SetParametersResult {
        self.live.set_atomically(params)
    }
    fn take_effect(&self) {
        self.tx.send_replace(self.live.current().clone());
    }
}
