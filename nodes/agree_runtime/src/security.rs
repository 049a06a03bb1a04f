//! SROS2's environment, as rcl reads it: `ROS_SECURITY_ENABLE=true` turns DDS-Security on,
//! `ROS_SECURITY_KEYSTORE` is the keystore, the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`, else
//! `--ros-args --enclave`, else `/`, and `ROS_SECURITY_STRATEGY=Enforce` makes any problem with
//! the enclave's files fatal, where the default (`Permissive`) warns and runs unsecured.
//!
//! The decision is pure: the check of the enclave's files is handed in, so the rules are
//! tested without a keystore and the node adapter supplies the real check and the time.

use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    Enforce,
    Permissive,
}

/// Where the node's identity and permissions are, once they checked out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    pub name: String,
    pub dir: PathBuf,
    pub strategy: Strategy,
}

/// What the node does about security.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// `ROS_SECURITY_ENABLE` is not `true`.
    Off,
    /// Secured with this enclave.
    On(Enclave),
    /// Permissive, and the enclave did not check out: unsecured, with this warning.
    Unsecured { warning: String },
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SecurityError {
    #[error("ROS_SECURITY_STRATEGY=Enforce: {0}")]
    Enforced(String),
    #[error("enclave `{0}`: {1}")]
    BadEnclave(String, String),
}

impl Security {
    pub fn enclave(&self) -> Option<&Enclave> {
        match self {
            Security::On(e) => Some(e),
            _ => None,
        }
    }
}

/// Decide from the variables `var`, the `--enclave` argument and `check`, which inspects an
/// enclave directory and says what is wrong with it.
pub fn resolve(
    var: impl Fn(&str) -> Option<String>,
    enclave_arg: Option<&str>,
    check: impl FnOnce(&Path) -> Result<(), String>,
) -> Result<Security, SecurityError> {
    // rcl compares exactly: only `true` enables, only `Enforce` enforces.
    if var("ROS_SECURITY_ENABLE").as_deref() != Some("true") {
        return Ok(Security::Off);
    }
    let strategy = match var("ROS_SECURITY_STRATEGY").as_deref() {
        Some("Enforce") => Strategy::Enforce,
        _ => Strategy::Permissive,
    };
    let name = var("ROS_SECURITY_ENCLAVE_OVERRIDE")
        .filter(|s| !s.is_empty())
        .or_else(|| enclave_arg.map(str::to_string))
        .unwrap_or_else(|| "/".to_string());
    if !name.starts_with('/') {
        return Err(SecurityError::BadEnclave(
            name,
            "an enclave name is absolute (starts with `/`)".into(),
        ));
    }
    let problem = match var("ROS_SECURITY_KEYSTORE").filter(|s| !s.is_empty()) {
        None => Err("ROS_SECURITY_KEYSTORE is not set".to_string()),
        Some(root) => {
            let dir = Path::new(&root)
                .join("enclaves")
                .join(name.trim_start_matches('/'));
            if !dir.is_dir() {
                Err(format!("enclave {name}: {} does not exist", dir.display()))
            } else {
                check(&dir)
                    .map(|()| dir)
                    .map_err(|e| format!("enclave {name}: {e}"))
            }
        }
    };
    match (problem, strategy) {
        (Ok(dir), _) => Ok(Security::On(Enclave {
            name,
            dir,
            strategy,
        })),
        (Err(e), Strategy::Enforce) => Err(SecurityError::Enforced(e)),
        (Err(e), Strategy::Permissive) => Ok(Security::Unsecured {
            warning: format!("{e}; running unsecured (ROS_SECURITY_STRATEGY is not Enforce)"),
        }),
    }
}

/// The check this build can do: the full enclave check (for `domain`) with DDS-Security
/// compiled in, and a refusal without it (so `Enforce` never runs a node unsecured by accident).
pub fn check_enclave_now(dir: &Path, domain: u16) -> Result<(), String> {
    #[cfg(feature = "security")]
    {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs() as i64)
            .unwrap_or(0);
        agree_security::check_enclave(dir, now)
            .and_then(|_| agree_security::check_domain(dir, domain))
            .map_err(|e| e.to_string())
    }
    #[cfg(not(feature = "security"))]
    {
        let _ = (dir, domain);
        Err("this build has no DDS-Security (build with `--features security`)".to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn resolve_with(
        vars: &[(&str, &str)],
        arg: Option<&str>,
        check: Result<(), String>,
    ) -> Result<Security, SecurityError> {
        let m: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        resolve(|k| m.get(k).cloned(), arg, |_| check)
    }

    fn keystore() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        for e in ["enclaves/agree/player", "enclaves/operator"] {
            std::fs::create_dir_all(d.path().join(e)).unwrap();
        }
        d
    }

    #[test]
    fn off_unless_exactly_true() {
        for v in ["", "1", "TRUE", "false"] {
            assert_eq!(
                resolve_with(&[("ROS_SECURITY_ENABLE", v)], Some("/x"), Err("x".into())),
                Ok(Security::Off),
                "{v}"
            );
        }
    }

    #[test]
    fn the_override_wins_over_the_argument() {
        let ks = keystore();
        let root = ks.path().to_str().unwrap();
        let base = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", root),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ];
        let on = resolve_with(&base, Some("/agree/player"), Ok(())).unwrap();
        let e = on.enclave().unwrap();
        assert_eq!(
            (e.name.as_str(), e.strategy),
            ("/agree/player", Strategy::Enforce)
        );
        assert_eq!(e.dir, ks.path().join("enclaves/agree/player"));
        let mut over = base.to_vec();
        over.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/operator"));
        assert_eq!(
            resolve_with(&over, Some("/agree/player"), Ok(()))
                .unwrap()
                .enclave()
                .unwrap()
                .name,
            "/operator"
        );
    }

    #[test]
    fn enforce_refuses_and_permissive_warns() {
        let ks = keystore();
        let root = ks.path().to_str().unwrap();
        let enforce = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", root),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
        ];
        let e = resolve_with(
            &enforce,
            Some("/agree/player"),
            Err("cert.pem: expired".into()),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "ROS_SECURITY_STRATEGY=Enforce: enclave /agree/player: cert.pem: expired"
        );
        let e = resolve_with(&enforce, Some("/agree/sim"), Ok(()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("enclave /agree/sim:") && e.ends_with("enclaves/agree/sim does not exist"),
            "{e}"
        );
        let e = resolve_with(&enforce[..1], None, Ok(())).unwrap();
        assert!(
            matches!(e, Security::Unsecured { ref warning } if warning.starts_with("ROS_SECURITY_KEYSTORE is not set; running unsecured")),
            "{e:?}"
        );
        let mut permissive = enforce.to_vec();
        permissive[2].1 = "Permissive";
        let s = resolve_with(
            &permissive,
            Some("/agree/player"),
            Err("key.pem: missing".into()),
        )
        .unwrap();
        assert!(
            matches!(s, Security::Unsecured { ref warning } if warning.contains("key.pem: missing")),
            "{s:?}"
        );
        // Permissive with good files is secured, as in rcl.
        assert!(resolve_with(&permissive, Some("/agree/player"), Ok(()))
            .unwrap()
            .enclave()
            .is_some());
        assert!(resolve_with(&enforce, Some("agree"), Ok(())).is_err());
    }

    #[cfg(not(feature = "security"))]
    #[test]
    fn a_build_without_security_cannot_be_enforced() {
        assert!(check_enclave_now(Path::new("/"), 0)
            .unwrap_err()
            .contains("--features security"));
    }
}
