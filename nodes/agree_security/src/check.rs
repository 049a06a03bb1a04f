//! What a node checks of its enclave before it joins a secured domain, so that a bad keystore
//! stops it with the name of the file at fault instead of a handshake that silently never
//! completes: every file present, certificates in date and issued by the identity CA, the key
//! matching the certificate, governance and permissions signed by the permissions CA, and a
//! grant for this certificate's subject that is in date.

use crate::keystore::{read_cert, read_key};
use crate::pki;
use std::path::{Path, PathBuf};

/// The files rmw_dds_common looks for in an enclave directory.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{file}: {problem}")]
pub struct EnclaveError {
    pub file: PathBuf,
    pub problem: String,
}

/// What the enclave's certificate says, once it checked out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    pub subject: String,
    pub period: pki::Period,
}

fn bad(file: &Path, problem: impl Into<String>) -> EnclaveError {
    EnclaveError {
        file: file.to_path_buf(),
        problem: problem.into(),
    }
}

fn in_date(file: &Path, period: pki::Period, now: i64) -> Result<(), EnclaveError> {
    if now > period.not_after {
        Err(bad(
            file,
            format!("expired on {} UTC", pki::iso8601(period.not_after)),
        ))
    } else if now < period.not_before {
        Err(bad(
            file,
            format!("not valid before {} UTC", pki::iso8601(period.not_before)),
        ))
    } else {
        Ok(())
    }
}

/// A grant's dates (`2026-12-15T09:00:00`, optionally with a zone suffix) as Unix seconds.
fn parse_date(text: &str) -> Option<i64> {
    let t = text.trim();
    chrono::DateTime::parse_from_rfc3339(t)
        .map(|d| d.timestamp())
        .ok()
        .or_else(|| {
            chrono::NaiveDateTime::parse_from_str(t.trim_end_matches('Z'), "%Y-%m-%dT%H:%M:%S")
                .ok()
                .map(|d| d.and_utc().timestamp())
        })
}

/// Check the enclave in `dir` at `now` (Unix seconds).
pub fn check_enclave(dir: &Path, now: i64) -> Result<Identity, EnclaveError> {
    for f in ENCLAVE_FILES {
        let p = dir.join(f);
        if !p.is_file() {
            let what = if p.symlink_metadata().is_ok() {
                "a link to a file that does not exist"
            } else {
                "missing"
            };
            return Err(bad(&p, what));
        }
    }
    let path = |f: &str| dir.join(f);
    let as_err = |p: &Path| {
        let p = p.to_path_buf();
        move |e: crate::KeystoreError| EnclaveError {
            file: p,
            problem: e.to_string(),
        }
    };
    let ca_path = path("identity_ca.cert.pem");
    let identity_ca = read_cert(&ca_path).map_err(as_err(&ca_path))?;
    let period_of = |p: &Path, c: &openssl::x509::X509| {
        pki::period_of(c).map_err(|e| bad(p, format!("unreadable validity: {e}")))
    };
    in_date(&ca_path, period_of(&ca_path, &identity_ca)?, now)?;
    let cert_path = path("cert.pem");
    let cert = read_cert(&cert_path).map_err(as_err(&cert_path))?;
    let period = period_of(&cert_path, &cert)?;
    in_date(&cert_path, period, now)?;
    if !pki::issued_by(&cert, &identity_ca).unwrap_or(false) {
        return Err(bad(
            &cert_path,
            format!("not issued by the identity CA {}", ca_path.display()),
        ));
    }
    let key_path = path("key.pem");
    let key = read_key(&key_path).map_err(as_err(&key_path))?;
    let matches = cert
        .public_key()
        .map(|p| p.public_eq(&key))
        .unwrap_or(false);
    if !matches {
        return Err(bad(
            &key_path,
            format!("is not the key of {}", cert_path.display()),
        ));
    }
    let subject =
        pki::common_name(&cert).ok_or_else(|| bad(&cert_path, "has no common name (CN)"))?;
    let perm_ca_path = path("permissions_ca.cert.pem");
    let permissions_ca = read_cert(&perm_ca_path).map_err(as_err(&perm_ca_path))?;
    in_date(
        &perm_ca_path,
        period_of(&perm_ca_path, &permissions_ca)?,
        now,
    )?;
    let verified = |f: &str| -> Result<String, EnclaveError> {
        let p = path(f);
        let bytes = std::fs::read(&p).map_err(|e| bad(&p, e.to_string()))?;
        let content = pki::verify_smime(&permissions_ca, &bytes).map_err(|e| {
            bad(
                &p,
                format!(
                    "signature does not verify against the permissions CA {} ({e})",
                    perm_ca_path.display()
                ),
            )
        })?;
        String::from_utf8(content).map_err(|_| bad(&p, "signed content is not UTF-8"))
    };
    verified("governance.p7s")?;
    let permissions = verified("permissions.p7s")?;
    let p7s = path("permissions.p7s");
    let doc = roxmltree::Document::parse(&permissions)
        .map_err(|e| bad(&p7s, format!("signed content is not XML: {e}")))?;
    let want = format!("CN={subject}");
    let grant = doc
        .descendants()
        .filter(|n| n.has_tag_name("grant"))
        .find(|g| {
            g.descendants()
                .find(|n| n.has_tag_name("subject_name"))
                .and_then(|n| n.text())
                .is_some_and(|t| t.trim() == want)
        })
        .ok_or_else(|| {
            bad(
                &p7s,
                format!(
                    "no grant for {want} (the subject of {})",
                    cert_path.display()
                ),
            )
        })?;
    let date = |tag: &str| {
        grant
            .descendants()
            .find(|n| n.has_tag_name(tag))
            .and_then(|n| n.text())
            .and_then(parse_date)
            .ok_or_else(|| {
                bad(
                    &p7s,
                    format!("the grant for {want} has no readable <{tag}>"),
                )
            })
    };
    let grant_period = pki::Period {
        not_before: date("not_before")?,
        not_after: date("not_after")?,
    };
    in_date(&p7s, grant_period, now)
        .map_err(|e| bad(&p7s, format!("the grant for {want}: {}", e.problem)))?;
    Ok(Identity { subject, period })
}

/// Whether `domain` is one of a document's `<domains>` (`<id>` or `<id_range>`).
fn covers(domains: roxmltree::Node, domain: u16) -> bool {
    let num = |n: Option<roxmltree::Node>| {
        n.and_then(|n| n.text())
            .and_then(|t| t.trim().parse::<u16>().ok())
    };
    domains.children().any(|d| match d.tag_name().name() {
        "id" => num(Some(d)) == Some(domain),
        "id_range" => {
            let min = num(d.children().find(|c| c.has_tag_name("min"))).unwrap_or(0);
            let max = num(d.children().find(|c| c.has_tag_name("max"))).unwrap_or(u16::MAX);
            (min..=max).contains(&domain)
        }
        _ => false,
    })
}

/// Check that the enclave's governance and permissions (checked by [`check_enclave`] first)
/// are made for `domain`: a keystore made for domain 0 refuses domain 7 with a rule no one
/// reads otherwise ("Domain rule not found").
pub fn check_domain(dir: &Path, domain: u16) -> Result<(), EnclaveError> {
    let ca_path = dir.join("permissions_ca.cert.pem");
    let ca = read_cert(&ca_path).map_err(|e| bad(&ca_path, e.to_string()))?;
    for (file, rule) in [
        ("governance.p7s", "domain_rule"),
        ("permissions.p7s", "allow_rule"),
    ] {
        let p = dir.join(file);
        let bytes = std::fs::read(&p).map_err(|e| bad(&p, e.to_string()))?;
        let content = pki::verify_smime(&ca, &bytes)
            .ok()
            .and_then(|c| String::from_utf8(c).ok())
            .ok_or_else(|| bad(&p, "signature does not verify against the permissions CA"))?;
        let doc = roxmltree::Document::parse(&content)
            .map_err(|e| bad(&p, format!("signed content is not XML: {e}")))?;
        let ok = doc
            .descendants()
            .filter(|n| n.has_tag_name(rule))
            .filter_map(|r| r.children().find(|c| c.has_tag_name("domains")))
            .any(|d| covers(d, domain));
        if !ok {
            return Err(bad(
                &p,
                format!("has no {rule} for domain {domain}: make the keystore with ROS_DOMAIN_ID={domain}"),
            ));
        }
    }
    Ok(())
}
