//! A keystore in the layout `ros2 security create_keystore` and `create_enclave` make, so a
//! ROS 2 user's keystore works with the suite and the suite's with ROS 2:
//!
//! ```text
//! public/ca.cert.pem            identity_ca.cert.pem, permissions_ca.cert.pem -> ca.cert.pem
//! private/ca.key.pem            identity_ca.key.pem, permissions_ca.key.pem -> ca.key.pem
//! enclaves/governance.xml|.p7s
//! enclaves/<enclave>/cert.pem key.pem permissions.xml permissions.p7s
//!                   identity_ca.cert.pem permissions_ca.cert.pem governance.p7s (links)
//! ```

use crate::documents::{permissions_xml, Governance, Validity};
use crate::pki::{self, Issuer, Period};
use crate::policy::{self, Enclave, Grant, Policy, PolicyError, Profile, Rule};
use openssl::error::ErrorStack;
use openssl::pkey::{PKey, Private};
use openssl::x509::X509;
use std::path::{Component, Path, PathBuf};

/// The common name of the keystore's CA, as sros2 names it.
pub const CA_COMMON_NAME: &str = "sros2CA";

#[derive(Debug, thiserror::Error)]
pub enum KeystoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {what}: {source}")]
    Crypto {
        path: PathBuf,
        what: &'static str,
        source: ErrorStack,
    },
    #[error("{root} is already a keystore")]
    Exists { root: PathBuf },
    #[error("{root} is not a keystore: {missing} is missing (create one with `agree_security create_keystore {root}`)")]
    NotAKeystore { root: PathBuf, missing: PathBuf },
    #[error("{0}")]
    BadEnclave(String),
    #[error("enclave {enclave} does not exist in {root} (create it with `agree_security create_enclave`)")]
    NoEnclave { root: PathBuf, enclave: String },
    #[error(transparent)]
    Policy(#[from] PolicyError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> KeystoreError + '_ {
    move |source| KeystoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn crypto<'a>(path: &'a Path, what: &'static str) -> impl FnOnce(ErrorStack) -> KeystoreError + 'a {
    move |source| KeystoreError::Crypto {
        path: path.to_path_buf(),
        what,
        source,
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), KeystoreError> {
    std::fs::write(path, bytes).map_err(io(path))
}

/// A private key file, readable by its owner only.
fn write_private(path: &Path, bytes: &[u8]) -> Result<(), KeystoreError> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(path)
        .map_err(io(path))?;
    f.write_all(bytes).map_err(io(path))
}

/// `dst` -> `target` (relative), replacing whatever `dst` was, as sros2's `create_symlink` does.
fn link(target: &Path, dst: &Path) -> Result<(), KeystoreError> {
    if dst.symlink_metadata().is_ok() {
        std::fs::remove_file(dst).map_err(io(dst))?;
    }
    std::os::unix::fs::symlink(target, dst).map_err(io(dst))
}

/// A new key and a certificate `CN=<common_name>` for it, written to `cert_path`/`key_path`.
fn new_identity(
    common_name: &str,
    issuer: Issuer,
    period: Period,
    cert_path: &Path,
    key_path: &Path,
) -> Result<(), KeystoreError> {
    let key = pki::generate_key().map_err(crypto(key_path, "cannot make a key"))?;
    let cert = pki::certificate(common_name, &key, issuer, period)
        .map_err(crypto(cert_path, "cannot make the certificate"))?;
    let key_pem = key
        .private_key_to_pem_pkcs8()
        .map_err(crypto(key_path, "cannot encode"))?;
    write_private(key_path, &key_pem)?;
    write(
        cert_path,
        &cert.to_pem().map_err(crypto(cert_path, "cannot encode"))?,
    )
}

pub fn read_cert(path: &Path) -> Result<X509, KeystoreError> {
    let pem = std::fs::read(path).map_err(io(path))?;
    X509::from_pem(&pem).map_err(crypto(path, "not a PEM certificate"))
}

pub fn read_key(path: &Path) -> Result<PKey<Private>, KeystoreError> {
    let pem = std::fs::read(path).map_err(io(path))?;
    PKey::private_key_from_pem(&pem).map_err(crypto(path, "not a PEM private key"))
}

/// The directory of an enclave below `enclaves/`, e.g. `/agree/player` -> `enclaves/agree/player`.
pub fn enclave_relative_dir(name: &str) -> Result<PathBuf, KeystoreError> {
    policy::validate_enclave_name(name).map_err(KeystoreError::BadEnclave)?;
    Ok(name.trim_start_matches('/').split('/').collect())
}

/// The relative path from `from_dir` to `to`, both below the same root.
fn relative(from_dir: &Path, to: &Path) -> PathBuf {
    let depth = from_dir
        .components()
        .filter(|c| matches!(c, Component::Normal(_)))
        .count();
    let mut p: PathBuf = std::iter::repeat_n("..", depth).collect();
    p.push(to);
    p
}

/// The permissions sros2 gives a new enclave until a policy replaces them: everything allowed.
pub fn wildcard_enclave(name: &str) -> Enclave {
    let all = vec!["/*".to_string()];
    Enclave {
        path: name.to_string(),
        profiles: vec![Profile {
            ns: "/".into(),
            node: "default".into(),
            grants: vec![
                Grant::Topics {
                    publish: Some(Rule::Allow),
                    subscribe: Some(Rule::Allow),
                    names: all.clone(),
                },
                Grant::Services {
                    request: Some(Rule::Allow),
                    reply: Some(Rule::Allow),
                    names: all.clone(),
                },
                Grant::Actions {
                    call: Some(Rule::Allow),
                    execute: Some(Rule::Allow),
                    names: all,
                },
            ],
        }],
    }
}

#[derive(Debug, Clone)]
pub struct Keystore {
    root: PathBuf,
}

impl Keystore {
    pub fn public(&self, file: &str) -> PathBuf {
        self.root.join("public").join(file)
    }

    pub fn private(&self, file: &str) -> PathBuf {
        self.root.join("private").join(file)
    }

    pub fn enclaves_dir(&self) -> PathBuf {
        self.root.join("enclaves")
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    fn required(root: &Path) -> [PathBuf; 5] {
        [
            root.join("public/permissions_ca.cert.pem"),
            root.join("public/identity_ca.cert.pem"),
            root.join("private/permissions_ca.key.pem"),
            root.join("private/identity_ca.key.pem"),
            root.join("enclaves/governance.p7s"),
        ]
    }

    /// An existing keystore; the error names the first file it lacks.
    pub fn open(root: &Path) -> Result<Keystore, KeystoreError> {
        for f in Self::required(root) {
            if !f.is_file() {
                return Err(KeystoreError::NotAKeystore {
                    root: root.to_path_buf(),
                    missing: f,
                });
            }
        }
        Ok(Keystore {
            root: root.to_path_buf(),
        })
    }

    /// `ros2 security create_keystore`: one CA for identities and permissions, and the
    /// domain's governance signed by it. `now` is Unix seconds.
    pub fn create(
        root: &Path,
        governance: &Governance,
        now: i64,
    ) -> Result<Keystore, KeystoreError> {
        if Self::open(root).is_ok() {
            return Err(KeystoreError::Exists {
                root: root.to_path_buf(),
            });
        }
        let ks = Keystore {
            root: root.to_path_buf(),
        };
        for d in [ks.public(""), ks.private(""), ks.enclaves_dir()] {
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        let (cert_path, key_path) = (ks.public("ca.cert.pem"), ks.private("ca.key.pem"));
        new_identity(
            CA_COMMON_NAME,
            Issuer::SelfSigned,
            Period::sros2_from(now),
            &cert_path,
            &key_path,
        )?;
        for role in ["identity_ca", "permissions_ca"] {
            link(
                Path::new("ca.cert.pem"),
                &ks.public(&format!("{role}.cert.pem")),
            )?;
            link(
                Path::new("ca.key.pem"),
                &ks.private(&format!("{role}.key.pem")),
            )?;
        }
        let gov_xml = ks.enclaves_dir().join("governance.xml");
        write(&gov_xml, governance.to_xml().as_bytes())?;
        ks.sign(&gov_xml, &ks.enclaves_dir().join("governance.p7s"))?;
        Ok(ks)
    }

    /// Sign `xml` with the permissions CA into `p7s`.
    fn sign(&self, xml: &Path, p7s: &Path) -> Result<(), KeystoreError> {
        let ca_cert = read_cert(&self.public("permissions_ca.cert.pem"))?;
        let ca_key = read_key(&self.private("permissions_ca.key.pem"))?;
        let content = std::fs::read(xml).map_err(io(xml))?;
        let signed =
            pki::sign_smime(&ca_cert, &ca_key, &content).map_err(crypto(p7s, "cannot sign"))?;
        write(p7s, &signed)
    }

    pub fn enclave_dir(&self, name: &str) -> Result<PathBuf, KeystoreError> {
        Ok(self.enclaves_dir().join(enclave_relative_dir(name)?))
    }

    /// `ros2 security create_enclave`: a key and a certificate `CN=<name>` from the identity
    /// CA, links to the CAs and the governance, and wildcard permissions until
    /// [`Keystore::create_permission`] applies a policy. An existing key and certificate are
    /// kept, as sros2 keeps them.
    pub fn create_enclave(&self, name: &str, period: Period) -> Result<PathBuf, KeystoreError> {
        let rel = enclave_relative_dir(name)?;
        let dir = self.enclaves_dir().join(&rel);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        for f in ["identity_ca.cert.pem", "permissions_ca.cert.pem"] {
            link(
                &relative(&rel, &Path::new("../public").join(f)),
                &dir.join(f),
            )?;
        }
        // The root enclave `/` lives in `enclaves/` itself, next to the governance it links to.
        if !rel.as_os_str().is_empty() {
            link(
                &relative(&rel, Path::new("governance.p7s")),
                &dir.join("governance.p7s"),
            )?;
        }
        let (cert_path, key_path) = (dir.join("cert.pem"), dir.join("key.pem"));
        if !cert_path.is_file() || !key_path.is_file() {
            let ca_cert = read_cert(&self.public("identity_ca.cert.pem"))?;
            let ca_key = read_key(&self.private("identity_ca.key.pem"))?;
            let issuer = Issuer::Ca {
                cert: &ca_cert,
                key: &ca_key,
            };
            new_identity(name, issuer, period, &cert_path, &key_path)?;
        }
        self.write_permissions(&wildcard_enclave(name), &dir)?;
        Ok(dir)
    }

    /// `ros2 security create_permission`: the enclave's `permissions.xml` from its entry in
    /// a policy, signed by the permissions CA.
    pub fn create_permission(&self, enclave: &Enclave) -> Result<(), KeystoreError> {
        let dir = self.enclave_dir(&enclave.path)?;
        if !dir.join("cert.pem").is_file() {
            return Err(KeystoreError::NoEnclave {
                root: self.root.clone(),
                enclave: enclave.path.clone(),
            });
        }
        self.write_permissions(enclave, &dir)
    }

    fn write_permissions(&self, enclave: &Enclave, dir: &Path) -> Result<(), KeystoreError> {
        let cert_path = dir.join("cert.pem");
        let cert = read_cert(&cert_path)?;
        let period = pki::period_of(&cert).map_err(crypto(&cert_path, "unreadable validity"))?;
        let validity = Validity {
            not_before: pki::iso8601(period.not_before),
            not_after: pki::iso8601(period.not_after),
        };
        let domain_id = self.governance_domain()?;
        let xml = dir.join("permissions.xml");
        write(
            &xml,
            permissions_xml(enclave, domain_id, &validity).as_bytes(),
        )?;
        self.sign(&xml, &dir.join("permissions.p7s"))
    }

    /// The domain id the keystore's governance was made for.
    fn governance_domain(&self) -> Result<u16, KeystoreError> {
        let path = self.enclaves_dir().join("governance.xml");
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let id = roxmltree::Document::parse(&text).ok().and_then(|d| {
            d.descendants()
                .find(|n| n.has_tag_name("id"))
                .and_then(|n| n.text().and_then(|t| t.trim().parse().ok()))
        });
        id.ok_or_else(|| KeystoreError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, "no domain <id>"),
        })
    }

    /// `ros2 security list_enclaves`: every directory below `enclaves/` with a key.
    pub fn enclaves(&self) -> Result<Vec<String>, KeystoreError> {
        let mut out = Vec::new();
        let mut stack = vec![self.enclaves_dir()];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).map_err(io(&dir))? {
                let path = entry.map_err(io(&dir))?.path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.file_name().is_some_and(|n| n == "key.pem") {
                    let rel = dir.strip_prefix(self.enclaves_dir()).unwrap_or(&dir);
                    out.push(format!("/{}", rel.display()));
                }
            }
        }
        out.sort();
        Ok(out)
    }
}

/// `ros2 security generate_artifacts`: the keystore if it is missing, then every enclave of
/// the policy with its permissions, and each of `extra` with wildcard permissions.
pub fn generate_artifacts(
    root: &Path,
    policy_file: &Path,
    extra: &[String],
    governance: &Governance,
    now: i64,
) -> Result<(Keystore, Vec<String>), KeystoreError> {
    let policy = Policy::load(policy_file)?;
    let ks = match Keystore::open(root) {
        Ok(ks) => ks,
        Err(KeystoreError::NotAKeystore { .. }) => Keystore::create(root, governance, now)?,
        Err(e) => return Err(e),
    };
    let mut made = Vec::new();
    for name in extra {
        ks.create_enclave(name, Period::sros2_from(now))?;
        made.push(name.clone());
    }
    for enclave in &policy.enclaves {
        ks.create_enclave(&enclave.path, Period::sros2_from(now))?;
        ks.create_permission(enclave)?;
        made.push(enclave.path.clone());
    }
    Ok((ks, made))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_links_climb_out_of_the_enclave() {
        assert_eq!(
            relative(Path::new("agree/player"), Path::new("governance.p7s")),
            Path::new("../../governance.p7s")
        );
        assert_eq!(
            enclave_relative_dir("/agree/player").unwrap(),
            Path::new("agree/player")
        );
        assert!(enclave_relative_dir("agree").is_err());
    }
}
