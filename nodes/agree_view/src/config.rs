//! Parameters of agree_view (defaults: `config/view.yaml`).

use agree_runtime::{NodeInfo, NodeParams, ParamError};
use serde::Deserialize;

pub const NODE_INFO: NodeInfo = NodeInfo {
    name: "agree_view",
    defaults: &[(
        "config/view.yaml",
        include_str!("../../../config/view.yaml"),
    )],
};

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewParams {
    pub host: String,
    pub port: u32,
    pub joint_states_hz: f64,
    pub message_backlog: u32,
    pub estop_service: bool,
    pub parameter_nodes: Vec<String>,
    pub max_clients: u32,
}

/// Where the view listens, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Bind {
    pub host: String,
    pub port: u16,
    /// Reachable only from this computer.
    pub local: bool,
}

impl NodeParams for ViewParams {
    type Built = Bind;

    fn validate(&self) -> Result<Bind, ParamError> {
        let host = self.host.trim();
        if host.is_empty() || host.contains(char::is_whitespace) {
            return Err(ParamError::invalid(
                "host",
                format!("{:?} is no address", self.host),
            ));
        }
        // The range (0..65535) is declared in config/view.yaml and checked before this.
        let port = u16::try_from(self.port)
            .map_err(|_| ParamError::invalid("port", format!("{} is no port", self.port)))?;
        if let Some(bad) = self
            .parameter_nodes
            .iter()
            .find(|n| !n.starts_with('/') || n.len() < 2 || n.contains(['.', ' ']))
        {
            return Err(ParamError::invalid(
                "parameter_nodes",
                format!("{bad:?} is no fully qualified node name (/name or /namespace/name)"),
            ));
        }
        Ok(Bind {
            host: host.to_string(),
            port,
            local: is_loopback(host),
        })
    }
}

/// Loopback only: `localhost`, 127.0.0.0/8 or ::1.
pub fn is_loopback(host: &str) -> bool {
    host.eq_ignore_ascii_case("localhost")
        || host
            .trim_start_matches('[')
            .trim_end_matches(']')
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    agree_runtime::every_number_declares_its_range!(NODE_INFO);

    #[test]
    fn the_view_listens_on_localhost_unless_told_otherwise() {
        let c = NODE_INFO.resolve::<ViewParams>(["agree_view"]).unwrap();
        assert_eq!(
            c.built,
            Bind {
                host: "127.0.0.1".into(),
                port: 8765,
                local: true
            }
        );
        assert_eq!(c.params.joint_states_hz, 50.0);
        for (host, local) in [
            ("localhost", true),
            ("127.0.0.2", true),
            ("[::1]", true),
            ("0.0.0.0", false),
            ("192.0.2.7", false),
            ("clinic-pc", false),
        ] {
            assert_eq!(is_loopback(host), local, "{host}");
        }
        let bad = ViewParams {
            host: " ".into(),
            ..c.params.clone()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("host"));
        assert!(c
            .params
            .parameter_nodes
            .contains(&"/agree_impedance_player".into()));
        let relative = ViewParams {
            parameter_nodes: vec!["agree_exo_sim".into()],
            ..c.params.clone()
        };
        let e = relative.validate().unwrap_err().to_string();
        assert!(
            e.contains("parameter_nodes") && e.contains("agree_exo_sim"),
            "{e}"
        );
    }
}
