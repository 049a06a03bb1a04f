//! The two DDS-Security XML documents a keystore signs: the domain's governance and each
//! enclave's permissions, laid out as sros2 writes them (`governance.xml`, `permissions.xml`).

use crate::policy::{Enclave, TopicRules};
use std::fmt::Write;

const GOVERNANCE_SCHEMA: &str =
    "http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd";
const PERMISSIONS_SCHEMA: &str =
    "http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd";

/// DDS-Security protection kinds, as the governance document spells them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protection {
    None,
    Sign,
    Encrypt,
}

impl Protection {
    fn as_str(self) -> &'static str {
        match self {
            Protection::None => "NONE",
            Protection::Sign => "SIGN",
            Protection::Encrypt => "ENCRYPT",
        }
    }
}

/// The domain rule of a governance document; the default is sros2's: no unauthenticated
/// participants, access control on joining, reading and writing, and everything encrypted
/// except the RTPS message level, which is signed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Governance {
    pub domain_id: u16,
    pub discovery: Protection,
    pub liveliness: Protection,
    pub rtps: Protection,
    pub metadata: Protection,
    pub data: Protection,
}

impl Governance {
    pub fn sros2_default(domain_id: u16) -> Governance {
        Governance {
            domain_id,
            discovery: Protection::Encrypt,
            liveliness: Protection::Encrypt,
            rtps: Protection::Sign,
            metadata: Protection::Encrypt,
            data: Protection::Encrypt,
        }
    }

    pub fn to_xml(&self) -> String {
        format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="{GOVERNANCE_SCHEMA}">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id>{domain}</id>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>{discovery}</discovery_protection_kind>
      <liveliness_protection_kind>{liveliness}</liveliness_protection_kind>
      <rtps_protection_kind>{rtps}</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>{metadata}</metadata_protection_kind>
          <data_protection_kind>{data}</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#,
            domain = self.domain_id,
            discovery = self.discovery.as_str(),
            liveliness = self.liveliness.as_str(),
            rtps = self.rtps.as_str(),
            metadata = self.metadata.as_str(),
            data = self.data.as_str(),
        )
    }
}

/// A grant's validity: the enclave certificate's own dates (`YYYY-MM-DDTHH:MM:SS`, UTC), as
/// sros2 copies them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Validity {
    pub not_before: String,
    pub not_after: String,
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn rule_xml(out: &mut String, tag: &str, domain_id: u16, rules: &TopicRules) {
    let _ = writeln!(out, "      <{tag}>");
    let _ = writeln!(
        out,
        "        <domains>\n          <id>{domain_id}</id>\n        </domains>"
    );
    for (side, topics) in [("publish", &rules.publish), ("subscribe", &rules.subscribe)] {
        if topics.is_empty() {
            continue;
        }
        let _ = writeln!(out, "        <{side}>\n          <topics>");
        for t in topics {
            let _ = writeln!(out, "            <topic>{}</topic>", escape(t));
        }
        let _ = writeln!(out, "          </topics>\n        </{side}>");
    }
    let _ = writeln!(out, "      </{tag}>");
}

/// `permissions.xml` for one enclave: its deny rules, then its allow rules, then (for ROS 2's
/// graph, which every rmw with a `ros_discovery_info` topic needs) that topic, default DENY.
pub fn permissions_xml(enclave: &Enclave, domain_id: u16, validity: &Validity) -> String {
    let rules = enclave.dds_rules();
    let name = escape(&enclave.path);
    let mut out = String::new();
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="{PERMISSIONS_SCHEMA}">"#
    );
    let _ = writeln!(out, "  <permissions>\n    <grant name=\"{name}\">");
    let _ = writeln!(out, "      <subject_name>CN={name}</subject_name>");
    let _ = writeln!(
        out,
        "      <validity>\n        <not_before>{}</not_before>\n        <not_after>{}</not_after>\n      </validity>",
        validity.not_before, validity.not_after
    );
    if !rules.deny.is_empty() {
        rule_xml(&mut out, "deny_rule", domain_id, &rules.deny);
    }
    if !rules.allow.is_empty() {
        rule_xml(&mut out, "allow_rule", domain_id, &rules.allow);
    }
    let graph = TopicRules {
        publish: ["ros_discovery_info".to_string()].into(),
        subscribe: ["ros_discovery_info".to_string()].into(),
    };
    rule_xml(&mut out, "allow_rule", domain_id, &graph);
    let _ = writeln!(
        out,
        "      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>"
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Policy;
    use std::path::Path;

    #[test]
    fn permissions_follow_the_policy() {
        let policy = Policy::parse(
            r#"<policy version="0.2.0"><enclaves><enclave path="/agree/sim"><profiles>
                 <profile ns="/" node="agree_exo_sim">
                   <topics publish="ALLOW"><topic>joint_states</topic></topics>
                   <topics subscribe="DENY"><topic>/agree/x&amp;y</topic></topics>
                 </profile></profiles></enclave></enclaves></policy>"#,
            Path::new("p.xml"),
        )
        .unwrap();
        let validity = Validity {
            not_before: "2026-12-15T09:00:00".into(),
            not_after: "2036-12-13T09:00:00".into(),
        };
        let xml = permissions_xml(&policy.enclaves[0], 7, &validity);
        let doc = roxmltree::Document::parse(&xml).unwrap();
        let grant = doc.descendants().find(|n| n.has_tag_name("grant")).unwrap();
        assert_eq!(grant.attribute("name"), Some("/agree/sim"));
        let text = |tag: &str| {
            grant
                .descendants()
                .find(|n| n.has_tag_name(tag))
                .and_then(|n| n.text())
                .unwrap()
                .to_string()
        };
        assert_eq!(text("subject_name"), "CN=/agree/sim");
        assert_eq!(text("not_after"), "2036-12-13T09:00:00");
        assert_eq!(text("default"), "DENY");
        let rules: Vec<_> = grant.children().filter(|n| n.is_element()).collect();
        let tags: Vec<_> = rules.iter().map(|n| n.tag_name().name()).collect();
        assert_eq!(
            tags,
            [
                "subject_name",
                "validity",
                "deny_rule",
                "allow_rule",
                "allow_rule",
                "default"
            ]
        );
        let topics = |rule: &roxmltree::Node, side: &str| -> Vec<String> {
            rule.children()
                .filter(|n| n.has_tag_name(side))
                .flat_map(|n| n.descendants().filter(|t| t.has_tag_name("topic")))
                .map(|t| t.text().unwrap().to_string())
                .collect()
        };
        assert_eq!(topics(&rules[2], "subscribe"), ["rt/agree/x&y"]);
        assert_eq!(topics(&rules[3], "publish"), ["rt/joint_states"]);
        assert!(topics(&rules[3], "subscribe").is_empty());
        assert_eq!(topics(&rules[4], "publish"), ["ros_discovery_info"]);
        let ids: Vec<_> = grant
            .descendants()
            .filter(|n| n.has_tag_name("id"))
            .map(|n| n.text().unwrap())
            .collect();
        assert_eq!(ids, ["7", "7", "7"]);
    }

    #[test]
    fn governance_is_sros2s_for_the_domain() {
        let xml = Governance::sros2_default(3).to_xml();
        let doc = roxmltree::Document::parse(&xml).unwrap();
        let text = |tag: &str| {
            doc.descendants()
                .find(|n| n.has_tag_name(tag))
                .and_then(|n| n.text())
                .unwrap()
        };
        assert_eq!(text("id"), "3");
        assert_eq!(text("allow_unauthenticated_participants"), "false");
        assert_eq!(text("rtps_protection_kind"), "SIGN");
        assert_eq!(text("data_protection_kind"), "ENCRYPT");
        assert_eq!(text("topic_expression"), "*");
    }
}
