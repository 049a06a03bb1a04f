//! ROS 2 name resolution and remapping (as rcl does it), always producing absolute names.
//!
//! ros2-client turns a relative name in the root namespace into `rt//name`, which no ROS 2 node
//! matches, so every name the suite hands it goes through [`resolve_topic`] first.

use crate::args::Remap;

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum NameError {
    #[error("invalid topic name `{name}`: {reason}")]
    Invalid { name: String, reason: &'static str },
}

fn invalid(name: &str, reason: &'static str) -> NameError {
    NameError::Invalid {
        name: name.to_string(),
        reason,
    }
}

/// Expand `name` against the node's namespace (absolute, e.g. `/` or `/left`) and node name.
pub fn expand(name: &str, namespace: &str, node: &str) -> Result<String, NameError> {
    if name.is_empty() {
        return Err(invalid(name, "empty"));
    }
    let ns = namespace.trim_end_matches('/');
    let full = if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        format!("{ns}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name.starts_with('~') {
        return Err(invalid(name, "`~` must be followed by `/`"));
    } else {
        format!("{ns}/{name}")
    };
    validate(&full)?;
    Ok(full)
}

/// Check an absolute name: tokens of letters, digits and `_`, not starting with a digit.
pub fn validate(full: &str) -> Result<(), NameError> {
    if !full.starts_with('/') {
        return Err(invalid(full, "must be absolute"));
    }
    if full.len() > 1 && full.ends_with('/') {
        return Err(invalid(full, "must not end with `/`"));
    }
    if full.contains("//") {
        return Err(invalid(full, "must not contain `//`"));
    }
    for token in full.split('/').skip(1) {
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(invalid(full, "a token must not start with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(invalid(
                full,
                "only letters, digits, `_` and `/` are allowed",
            ));
        }
        if token.contains("__") {
            return Err(invalid(full, "must not contain `__`"));
        }
    }
    Ok(())
}

/// Resolve a topic name: expand it, then apply the first matching remap rule (rcl semantics:
/// rules are compared after expanding their `from` side the same way).
pub fn resolve_topic(
    name: &str,
    namespace: &str,
    node: &str,
    remaps: &[Remap],
) -> Result<String, NameError> {
    let expanded = expand(name, namespace, node)?;
    for rule in remaps {
        if rule.node.as_deref().is_some_and(|n| n != node) {
            continue;
        }
        if expand(&rule.from, namespace, node)? == expanded {
            return expand(&rule.to, namespace, node);
        }
    }
    Ok(expanded)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(node: Option<&str>, from: &str, to: &str) -> Remap {
        Remap {
            node: node.map(str::to_string),
            from: from.into(),
            to: to.into(),
        }
    }

    #[test]
    fn expansion() {
        assert_eq!(expand("/joint_states", "/", "n").unwrap(), "/joint_states");
        assert_eq!(expand("joint_states", "/", "n").unwrap(), "/joint_states");
        assert_eq!(
            expand("joint_states", "/left", "n").unwrap(),
            "/left/joint_states"
        );
        assert_eq!(
            expand("~/status", "/left", "exo").unwrap(),
            "/left/exo/status"
        );
        assert!(expand("~status", "/", "n").is_err());
        assert!(expand("a//b", "/", "n").is_err());
        assert!(expand("/1abc", "/", "n").is_err());
        assert!(expand("/a-b", "/", "n").is_err());
        assert!(expand("/a/", "/", "n").is_err());
    }

    #[test]
    fn remapping() {
        let rules = [
            remap(Some("other"), "/joint_states", "/nope"),
            remap(None, "joint_states", "/exo/joint_states"),
            remap(None, "/agree/mode", "mode_in"),
        ];
        assert_eq!(
            resolve_topic("/joint_states", "/", "rec", &rules).unwrap(),
            "/exo/joint_states"
        );
        assert_eq!(
            resolve_topic("/agree/mode", "/left", "rec", &rules).unwrap(),
            "/left/mode_in"
        );
        assert_eq!(
            resolve_topic("/agree/mode", "/", "rec", &rules).unwrap(),
            "/mode_in"
        );
        assert_eq!(
            resolve_topic("/joint_states", "/", "other", &rules[..1]).unwrap(),
            "/nope"
        );
    }
}
