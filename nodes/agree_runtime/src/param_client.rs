//! A client of another node's parameter services (`~/list_parameters`, `~/get_parameters`,
//! `~/set_parameters`), as `ros2 param` is one: what a set means stays the node's to decide.

use crate::client::ServiceClient;
use crate::node::{RosNode, RuntimeError};
use crate::param_services::PARAMETERS_QOS;
use agree_msgs::rcl_interfaces::msg::{Parameter, ParameterValue, SetParametersResult};
use agree_msgs::rcl_interfaces::srv::*;
use std::time::Duration;

pub struct ParamClient {
    node: String,
    list: ServiceClient<ListParametersRequest, ListParametersResponse>,
    get: ServiceClient<GetParametersRequest, GetParametersResponse>,
    set: Option<ServiceClient<SetParametersRequest, SetParametersResponse>>,
    set_refused: Option<String>,
}

impl ParamClient {
    /// The clients of `node`'s (a fully qualified name) parameter services. Reading is required;
    /// if this node may not set them (an SROS2 policy that grants reading only), sets are
    /// answered with that reason.
    pub fn new(me: &mut RosNode, node: &str) -> Result<ParamClient, RuntimeError> {
        let service = |s: &str| format!("{node}/{s}");
        let list = me.client(
            &service("list_parameters"),
            "rcl_interfaces",
            "ListParameters",
            PARAMETERS_QOS,
        )?;
        let get = me.client(
            &service("get_parameters"),
            "rcl_interfaces",
            "GetParameters",
            PARAMETERS_QOS,
        )?;
        let (set, set_refused) = match me.client(
            &service("set_parameters"),
            "rcl_interfaces",
            "SetParameters",
            PARAMETERS_QOS,
        ) {
            Ok(c) => (Some(c), None),
            Err(e) => (
                None,
                Some(format!("{node}'s parameters may not be set from here: {e}")),
            ),
        };
        Ok(ParamClient {
            node: node.to_string(),
            list,
            get,
            set,
            set_refused,
        })
    }

    pub fn node(&self) -> &str {
        &self.node
    }

    /// Whether `me` sees the node's parameter services within `timeout`.
    pub async fn ready(&self, me: &RosNode, timeout: Duration) -> bool {
        me.wait_for_service(&self.list, timeout).await
            && me.wait_for_service(&self.get, timeout).await
    }

    /// Every parameter's name.
    pub async fn names(&self, timeout: Duration) -> Result<Vec<String>, String> {
        let request = ListParametersRequest {
            prefixes: Vec::new(),
            depth: ListParametersRequest::DEPTH_RECURSIVE,
        };
        let call = || self.list.call(request.clone(), timeout);
        Ok(once_more(call).await?.result.names)
    }

    /// The values of `names`, in their order (unset for a name the node does not have).
    pub async fn values(
        &self,
        names: Vec<String>,
        timeout: Duration,
    ) -> Result<Vec<(String, ParameterValue)>, String> {
        let values = self
            .get
            .call(
                GetParametersRequest {
                    names: names.clone(),
                },
                timeout,
            )
            .await?
            .values;
        if values.len() != names.len() {
            return Err(format!(
                "{}: {} values for {} names",
                self.get.name(),
                values.len(),
                names.len()
            ));
        }
        Ok(names.into_iter().zip(values).collect())
    }

    /// Each parameter set on its own (not asked twice: the node said what it did, or the caller
    /// is told it is not known), as `ros2 param set` does: the node's result for each.
    pub async fn set(
        &self,
        parameters: Vec<Parameter>,
        timeout: Duration,
    ) -> Result<Vec<SetParametersResult>, String> {
        let Some(set) = &self.set else {
            return Err(self.set_refused.clone().unwrap_or_default());
        };
        let n = parameters.len();
        let results = set
            .call(SetParametersRequest { parameters }, timeout)
            .await?
            .results;
        if results.len() != n {
            return Err(format!(
                "{}: {} results for {n} parameters",
                set.name(),
                results.len()
            ));
        }
        Ok(results)
    }
}

/// A read asked again once when unanswered: a server seen as matched may not have matched the
/// request's writer yet (secure discovery, seen with the player's first `get_parameters`), and
/// the request is then lost; asking again changes nothing on the node.
async fn once_more<T, F: std::future::Future<Output = Result<T, String>>>(
    call: impl Fn() -> F,
) -> Result<T, String> {
    match call().await {
        Ok(t) => Ok(t),
        Err(_) => call().await,
    }
}
