//! SROS2 policy files (`<policy version="0.2.0">`): which enclave may publish, subscribe,
//! call and serve what, as `ros2 security create_permission` reads them.
//!
//! A policy names ROS names (`/agree/estop`, `~/get_parameters`, `joint_states`); [`Enclave`]
//! resolves them against each profile's namespace and node the way sros2's permissions
//! template does, so the DDS topic names in `permissions.xml` are the ones ROS 2 uses.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("{file}: {source}")]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: not XML: {source}")]
    Xml {
        file: PathBuf,
        source: roxmltree::Error,
    },
    #[error("{file}: {what}")]
    Invalid { file: PathBuf, what: String },
    #[error("{file}: no enclave `{enclave}` (it has: {known})")]
    NoSuchEnclave {
        file: PathBuf,
        enclave: String,
        known: String,
    },
}

/// `ALLOW` or `DENY`, as a policy's attributes spell them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    Allow,
    Deny,
}

/// One of a profile's `<topics>`, `<services>` or `<actions>` groups.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Grant {
    Topics {
        publish: Option<Rule>,
        subscribe: Option<Rule>,
        names: Vec<String>,
    },
    Services {
        request: Option<Rule>,
        reply: Option<Rule>,
        names: Vec<String>,
    },
    Actions {
        call: Option<Rule>,
        execute: Option<Rule>,
        names: Vec<String>,
    },
}

/// `<profile ns=".." node="..">`: one node's grants.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Profile {
    pub ns: String,
    pub node: String,
    pub grants: Vec<Grant>,
}

/// `<enclave path="/..">`: one security identity and what its nodes may do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    pub path: String,
    pub profiles: Vec<Profile>,
}

/// The DDS topics one enclave may (or may not) write and read.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TopicRules {
    pub publish: BTreeSet<String>,
    pub subscribe: BTreeSet<String>,
}

impl TopicRules {
    pub fn is_empty(&self) -> bool {
        self.publish.is_empty() && self.subscribe.is_empty()
    }
}

/// What an enclave's grants come to in DDS topic names.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DdsRules {
    pub allow: TopicRules,
    pub deny: TopicRules,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Policy {
    pub enclaves: Vec<Enclave>,
}

/// An enclave name as rcl accepts it: an absolute ROS namespace (`/`, `/agree/player`).
pub fn validate_enclave_name(name: &str) -> Result<(), String> {
    if !name.starts_with('/') {
        return Err(format!(
            "enclave `{name}` must be absolute (start with `/`)"
        ));
    }
    if name.len() > 1 && name.ends_with('/') {
        return Err(format!("enclave `{name}` must not end with `/`"));
    }
    for token in name
        .split('/')
        .skip(1)
        .filter(|t| !t.is_empty() || name != "/")
    {
        let mut chars = token.chars();
        let ok = matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(format!(
                "enclave `{name}`: `{token}` is not a name (letters, digits and `_`, not starting with a digit)"
            ));
        }
    }
    Ok(())
}

fn rule(file: &Path, node: roxmltree::Node, attr: &str) -> Result<Option<Rule>, PolicyError> {
    match node.attribute(attr) {
        None => Ok(None),
        Some("ALLOW") => Ok(Some(Rule::Allow)),
        Some("DENY") => Ok(Some(Rule::Deny)),
        Some(other) => Err(PolicyError::Invalid {
            file: file.to_path_buf(),
            what: format!(
                "line {}: {attr}=\"{other}\": expected ALLOW or DENY",
                node.document().text_pos_at(node.range().start).row
            ),
        }),
    }
}

fn names(group: roxmltree::Node, child: &str) -> Vec<String> {
    group
        .children()
        .filter(|n| n.has_tag_name(child))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .filter(|t| !t.is_empty())
        .collect()
}

impl Policy {
    pub fn load(file: &Path) -> Result<Policy, PolicyError> {
        let text = std::fs::read_to_string(file).map_err(|source| PolicyError::Read {
            file: file.to_path_buf(),
            source,
        })?;
        Policy::parse(&text, file)
    }

    /// Parse policy text; `file` only names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Policy, PolicyError> {
        let invalid = |what: String| PolicyError::Invalid {
            file: file.to_path_buf(),
            what,
        };
        let doc = roxmltree::Document::parse(text).map_err(|source| PolicyError::Xml {
            file: file.to_path_buf(),
            source,
        })?;
        let root = doc.root_element();
        if !root.has_tag_name("policy") {
            return Err(invalid(format!(
                "the root element is <{}>, expected <policy>",
                root.tag_name().name()
            )));
        }
        if root.descendants().any(|n| n.tag_name().name() == "include") {
            return Err(invalid(
                "<xi:include> is not supported: write the included profiles into the file".into(),
            ));
        }
        let mut enclaves = Vec::new();
        for group in root.children().filter(|n| n.has_tag_name("enclaves")) {
            for e in group.children().filter(|n| n.has_tag_name("enclave")) {
                let path = e
                    .attribute("path")
                    .ok_or_else(|| invalid("an <enclave> has no path attribute".into()))?;
                validate_enclave_name(path).map_err(invalid)?;
                let mut profiles = Vec::new();
                for p in e
                    .children()
                    .filter(|n| n.has_tag_name("profiles"))
                    .flat_map(|ps| ps.children().filter(|n| n.has_tag_name("profile")))
                {
                    let (Some(ns), Some(node)) = (p.attribute("ns"), p.attribute("node")) else {
                        return Err(invalid(format!(
                            "enclave {path}: a <profile> needs both ns and node attributes"
                        )));
                    };
                    let mut grants = Vec::new();
                    for g in p.children().filter(|n| n.is_element()) {
                        grants.push(match g.tag_name().name() {
                            "topics" => Grant::Topics {
                                publish: rule(file, g, "publish")?,
                                subscribe: rule(file, g, "subscribe")?,
                                names: names(g, "topic"),
                            },
                            "services" => Grant::Services {
                                request: rule(file, g, "request")?,
                                reply: rule(file, g, "reply")?,
                                names: names(g, "service"),
                            },
                            "actions" => Grant::Actions {
                                call: rule(file, g, "call")?,
                                execute: rule(file, g, "execute")?,
                                names: names(g, "action"),
                            },
                            other => {
                                return Err(invalid(format!(
                                    "enclave {path}, profile {ns} {node}: unknown <{other}> (expected topics, services or actions)"
                                )))
                            }
                        });
                    }
                    profiles.push(Profile {
                        ns: ns.to_string(),
                        node: node.to_string(),
                        grants,
                    });
                }
                if enclaves.iter().any(|x: &Enclave| x.path == path) {
                    return Err(invalid(format!("enclave {path} appears twice")));
                }
                enclaves.push(Enclave {
                    path: path.to_string(),
                    profiles,
                });
            }
        }
        if enclaves.is_empty() {
            return Err(invalid("no <enclaves><enclave> in the policy".into()));
        }
        Ok(Policy { enclaves })
    }

    pub fn enclave(&self, path: &str, file: &Path) -> Result<&Enclave, PolicyError> {
        self.enclaves
            .iter()
            .find(|e| e.path == path)
            .ok_or_else(|| PolicyError::NoSuchEnclave {
                file: file.to_path_buf(),
                enclave: path.to_string(),
                known: self
                    .enclaves
                    .iter()
                    .map(|e| e.path.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// A policy name made absolute against a profile: `/x` stays, `~/x` is the node's own, `x` is
/// in the profile's namespace (sros2's permissions template does the same).
pub fn resolve(ns: &str, node: &str, name: &str) -> String {
    let ns = if ns.ends_with('/') {
        ns.to_string()
    } else {
        format!("{ns}/")
    };
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix('~') {
        format!("{ns}{node}{rest}")
    } else {
        format!("{ns}{name}")
    }
}

fn add(rules: &mut DdsRules, rule: Option<Rule>, publish: bool, topics: &[String]) {
    let side = match rule {
        Some(Rule::Allow) => &mut rules.allow,
        Some(Rule::Deny) => &mut rules.deny,
        None => return,
    };
    let set = if publish {
        &mut side.publish
    } else {
        &mut side.subscribe
    };
    set.extend(topics.iter().cloned());
}

/// The DDS topic of a ROS topic (rmw's name mangling, as in rmw_dds_common).
fn dds_topic(fqn: &str) -> String {
    format!("rt{fqn}")
}

/// The DDS topic of a ROS service's requests.
fn dds_request(fqn: &str) -> String {
    format!("rq{fqn}Request")
}

/// The DDS topic of a ROS service's replies.
fn dds_reply(fqn: &str) -> String {
    format!("rr{fqn}Reply")
}

/// The five DDS topics behind a ROS action, split by who writes them.
fn action_topics(fqn: &str) -> (Vec<String>, Vec<String>) {
    let services = ["cancel_goal", "get_result", "send_goal"].map(|s| format!("{fqn}/_action/{s}"));
    let requests = services.iter().map(|s| dds_request(s)).collect();
    let mut replies: Vec<String> = services.iter().map(|s| dds_reply(s)).collect();
    replies.push(dds_topic(&format!("{fqn}/_action/feedback")));
    replies.push(dds_topic(&format!("{fqn}/_action/status")));
    (requests, replies)
}

impl Enclave {
    /// The DDS topic names this enclave's profiles allow and deny, with ROS 2's prefixes
    /// (`rt` topics, `rq`/`rr` service requests and replies).
    pub fn dds_rules(&self) -> DdsRules {
        let mut rules = DdsRules::default();
        for p in &self.profiles {
            for g in &p.grants {
                match g {
                    Grant::Topics {
                        publish,
                        subscribe,
                        names,
                    } => {
                        let t: Vec<String> = names
                            .iter()
                            .map(|n| dds_topic(&resolve(&p.ns, &p.node, n)))
                            .collect();
                        add(&mut rules, *publish, true, &t);
                        add(&mut rules, *subscribe, false, &t);
                    }
                    Grant::Services {
                        request,
                        reply,
                        names,
                    } => {
                        let fq: Vec<String> =
                            names.iter().map(|n| resolve(&p.ns, &p.node, n)).collect();
                        let rq: Vec<String> = fq.iter().map(|f| dds_request(f)).collect();
                        let rr: Vec<String> = fq.iter().map(|f| dds_reply(f)).collect();
                        // A client writes requests and reads replies; a server the reverse.
                        add(&mut rules, *request, true, &rq);
                        add(&mut rules, *request, false, &rr);
                        add(&mut rules, *reply, true, &rr);
                        add(&mut rules, *reply, false, &rq);
                    }
                    Grant::Actions {
                        call,
                        execute,
                        names,
                    } => {
                        for n in names {
                            let (requests, replies) = action_topics(&resolve(&p.ns, &p.node, n));
                            add(&mut rules, *call, true, &requests);
                            add(&mut rules, *call, false, &replies);
                            add(&mut rules, *execute, true, &replies);
                            add(&mut rules, *execute, false, &requests);
                        }
                    }
                }
            }
        }
        rules
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLICY: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="/agree/player">
      <profiles>
        <profile ns="/agree" node="player">
          <topics publish="ALLOW"><topic>impedance_command</topic><topic>/rosout</topic></topics>
          <topics subscribe="ALLOW"><topic>/joint_states</topic></topics>
          <topics publish="DENY"><topic>/agree/estop_release</topic></topics>
          <services reply="ALLOW"><service>~/get_parameters</service></services>
          <actions execute="ALLOW"><action>~/follow_joint_trajectory</action></actions>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/"><profiles/></enclave>
  </enclaves>
</policy>"#;

    fn parse(text: &str) -> Result<Policy, PolicyError> {
        Policy::parse(text, Path::new("test.policy.xml"))
    }

    #[test]
    fn names_resolve_as_sros2_does() {
        assert_eq!(resolve("/", "n", "/joint_states"), "/joint_states");
        assert_eq!(resolve("/", "n", "chatter"), "/chatter");
        assert_eq!(resolve("/agree", "n", "chatter"), "/agree/chatter");
        assert_eq!(resolve("/agree/", "n", "~/x"), "/agree/n/x");
    }

    #[test]
    fn grants_become_dds_topic_names() {
        let policy = parse(POLICY).unwrap();
        let r = policy
            .enclave("/agree/player", Path::new("p"))
            .unwrap()
            .dds_rules();
        let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        assert_eq!(
            r.allow.publish,
            set(&[
                "rr/agree/player/follow_joint_trajectory/_action/cancel_goalReply",
                "rr/agree/player/follow_joint_trajectory/_action/get_resultReply",
                "rr/agree/player/follow_joint_trajectory/_action/send_goalReply",
                "rr/agree/player/get_parametersReply",
                "rt/agree/impedance_command",
                "rt/agree/player/follow_joint_trajectory/_action/feedback",
                "rt/agree/player/follow_joint_trajectory/_action/status",
                "rt/rosout",
            ])
        );
        assert_eq!(
            r.allow.subscribe,
            set(&[
                "rq/agree/player/follow_joint_trajectory/_action/cancel_goalRequest",
                "rq/agree/player/follow_joint_trajectory/_action/get_resultRequest",
                "rq/agree/player/follow_joint_trajectory/_action/send_goalRequest",
                "rq/agree/player/get_parametersRequest",
                "rt/joint_states",
            ])
        );
        assert_eq!(r.deny.publish, set(&["rt/agree/estop_release"]));
        assert!(r.deny.subscribe.is_empty());
        let root = policy.enclave("/", Path::new("p")).unwrap();
        assert!(root.dds_rules().allow.is_empty());
    }

    #[test]
    fn bad_policies_say_what_is_wrong() {
        let e = parse(&POLICY.replace("publish=\"DENY\"", "publish=\"MAYBE\"")).unwrap_err();
        assert!(
            e.to_string()
                .contains("publish=\"MAYBE\": expected ALLOW or DENY"),
            "{e}"
        );
        let e = parse(&POLICY.replace("/agree/player\">", "agree/player\">")).unwrap_err();
        assert!(e.to_string().contains("must be absolute"), "{e}");
        let e = parse("<dds/>").unwrap_err();
        assert!(e.to_string().contains("expected <policy>"), "{e}");
        let e = parse("<policy").unwrap_err();
        assert!(e.to_string().starts_with("test.policy.xml: not XML"), "{e}");
        let e =
            parse(&POLICY.replace("<topics subscribe", "<params/><topics subscribe")).unwrap_err();
        assert!(e.to_string().contains("unknown <params>"), "{e}");
        let e = parse(POLICY)
            .unwrap()
            .enclave("/agree/sim", Path::new("test.policy.xml"))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.policy.xml: no enclave `/agree/sim` (it has: /agree/player, /)"
        );
    }

    #[test]
    fn enclave_names_are_ros_namespaces() {
        assert!(validate_enclave_name("/").is_ok());
        assert!(validate_enclave_name("/agree/player").is_ok());
        assert!(validate_enclave_name("agree").is_err());
        assert!(validate_enclave_name("/agree/").is_err());
        assert!(validate_enclave_name("/agree//x").is_err());
        assert!(validate_enclave_name("/9x").is_err());
        assert!(validate_enclave_name("/a-b").is_err());
    }
}
