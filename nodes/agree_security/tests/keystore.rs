//! Keystores end to end: the layout `ros2 security` writes, the enclave check a node runs, the
//! faults it must name, and the OpenSSL command line as an independent reader and writer.

use agree_security::keystore::wildcard_enclave;
use agree_security::{check_enclave, generate_artifacts, Governance, Keystore, Period, Policy};
use std::path::{Path, PathBuf};
use std::process::Command;

const NOW: i64 = 1_797_000_000;
const DAY: i64 = 86_400;

const POLICY: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="/agree/player">
      <profiles>
        <profile ns="/" node="agree_impedance_player">
          <topics publish="ALLOW"><topic>/agree/impedance_command</topic></topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>"#;

fn keystore(dir: &Path) -> Keystore {
    Keystore::create(&dir.join("ks"), &Governance::sros2_default(0), NOW).unwrap()
}

fn link_target(p: &Path) -> PathBuf {
    std::fs::read_link(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn the_layout_is_the_one_ros2_security_writes() {
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    let root = ks.root();
    for f in [
        "public/ca.cert.pem",
        "private/ca.key.pem",
        "enclaves/governance.xml",
        "enclaves/governance.p7s",
    ] {
        assert!(root.join(f).is_file(), "{f}");
    }
    for f in [
        "public/identity_ca.cert.pem",
        "public/permissions_ca.cert.pem",
    ] {
        assert_eq!(link_target(&root.join(f)), Path::new("ca.cert.pem"));
    }
    for f in [
        "private/identity_ca.key.pem",
        "private/permissions_ca.key.pem",
    ] {
        assert_eq!(link_target(&root.join(f)), Path::new("ca.key.pem"));
    }
    let dir = ks
        .create_enclave("/agree/player", Period::sros2_from(NOW))
        .unwrap();
    assert_eq!(dir, root.join("enclaves/agree/player"));
    assert_eq!(
        link_target(&dir.join("identity_ca.cert.pem")),
        Path::new("../../../public/identity_ca.cert.pem")
    );
    assert_eq!(
        link_target(&dir.join("permissions_ca.cert.pem")),
        Path::new("../../../public/permissions_ca.cert.pem")
    );
    assert_eq!(
        link_target(&dir.join("governance.p7s")),
        Path::new("../../governance.p7s")
    );
    for f in ["cert.pem", "key.pem", "permissions.xml", "permissions.p7s"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(dir.join("key.pem"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o077, 0, "key.pem is readable by others: {mode:o}");
    // A new enclave may do anything until a policy narrows it, as with sros2.
    let xml = std::fs::read_to_string(dir.join("permissions.xml")).unwrap();
    assert!(xml.contains("<topic>rt/*</topic>"), "{xml}");
    assert_eq!(check_enclave(&dir, NOW).unwrap().subject, "/agree/player");
    agree_security::check_domain(&dir, 0).unwrap();
    let e = agree_security::check_domain(&dir, 77).unwrap_err();
    assert!(e.file.ends_with("governance.p7s"), "{e}");
    assert!(
        e.problem
            .contains("no domain_rule for domain 77: make the keystore with ROS_DOMAIN_ID=77"),
        "{e}"
    );
    assert_eq!(ks.enclaves().unwrap(), ["/agree/player"]);
    assert!(Keystore::create(root, &Governance::sros2_default(0), NOW).is_err());
}

#[test]
fn a_policy_narrows_the_permissions_and_keeps_the_identity() {
    let tmp = tempfile::tempdir().unwrap();
    let policy = tmp.path().join("p.policy.xml");
    std::fs::write(&policy, POLICY).unwrap();
    let root = tmp.path().join("ks");
    let (ks, made) = generate_artifacts(
        &root,
        &policy,
        &["/operator".into()],
        &Governance::sros2_default(0),
        NOW,
    )
    .unwrap();
    assert_eq!(made, ["/operator", "/agree/player"]);
    let dir = ks.enclave_dir("/agree/player").unwrap();
    let cert = std::fs::read(dir.join("cert.pem")).unwrap();
    let xml = std::fs::read_to_string(dir.join("permissions.xml")).unwrap();
    assert!(
        xml.contains("<topic>rt/agree/impedance_command</topic>") && !xml.contains("rt/*"),
        "{xml}"
    );
    assert!(
        xml.contains("<not_before>2026-12-10T14:40:00</not_before>"),
        "{xml}"
    );
    // Running it again re-signs the permissions but keeps the key and certificate.
    generate_artifacts(&root, &policy, &[], &Governance::sros2_default(0), NOW).unwrap();
    assert_eq!(std::fs::read(dir.join("cert.pem")).unwrap(), cert);
    check_enclave(&dir, NOW).unwrap();
    let missing = Policy::parse(POLICY, &policy).unwrap();
    assert!(missing.enclave("/agree/sim", &policy).is_err());
}

fn problem(dir: &Path, now: i64) -> (String, String) {
    let e = check_enclave(dir, now).unwrap_err();
    (
        e.file.file_name().unwrap().to_string_lossy().into_owned(),
        e.problem,
    )
}

#[test]
fn each_bad_file_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    let dir = ks
        .create_enclave("/agree/sim", Period::sros2_from(NOW))
        .unwrap();

    let (file, why) = problem(&dir, NOW + 3651 * DAY);
    assert_eq!(file, "identity_ca.cert.pem", "{why}");
    assert!(why.starts_with("expired on 2036-12-"), "{why}");

    // An enclave certificate that expired yesterday, under a CA still in date.
    std::fs::remove_file(dir.join("cert.pem")).unwrap();
    ks.create_enclave(
        "/agree/sim",
        Period {
            not_before: NOW - 30 * DAY,
            not_after: NOW - DAY,
        },
    )
    .unwrap();
    let (file, why) = problem(&dir, NOW);
    assert_eq!(
        (file.as_str(), why.as_str()),
        ("cert.pem", "expired on 2026-12-10T14:40:00 UTC")
    );
    std::fs::remove_file(dir.join("cert.pem")).unwrap();
    ks.create_enclave("/agree/sim", Period::sros2_from(NOW))
        .unwrap();
    check_enclave(&dir, NOW).unwrap();

    let signed = std::fs::read_to_string(dir.join("permissions.p7s")).unwrap();
    std::fs::write(
        dir.join("permissions.p7s"),
        signed.replace("<default>DENY</default>", "<default>ALLOW</default>"),
    )
    .unwrap();
    let (file, why) = problem(&dir, NOW);
    assert_eq!(file, "permissions.p7s");
    assert!(
        why.contains("signature does not verify against the permissions CA"),
        "{why}"
    );
    std::fs::write(dir.join("permissions.p7s"), &signed).unwrap();

    let key = std::fs::read(dir.join("key.pem")).unwrap();
    let other = ks
        .create_enclave("/agree/other", Period::sros2_from(NOW))
        .unwrap();
    std::fs::copy(other.join("key.pem"), dir.join("key.pem")).unwrap();
    let (file, why) = problem(&dir, NOW);
    assert_eq!(file, "key.pem");
    assert!(why.contains("is not the key of"), "{why}");
    std::fs::write(dir.join("key.pem"), key).unwrap();

    // Another enclave's permissions, properly signed, grant nothing to this certificate.
    std::fs::copy(other.join("permissions.p7s"), dir.join("permissions.p7s")).unwrap();
    let (file, why) = problem(&dir, NOW);
    assert_eq!(file, "permissions.p7s");
    assert!(why.contains("no grant for CN=/agree/sim"), "{why}");
    std::fs::write(dir.join("permissions.p7s"), &signed).unwrap();

    for f in agree_security::ENCLAVE_FILES {
        let p = dir.join(f);
        let saved = tmp.path().join("saved");
        std::fs::rename(&p, &saved).unwrap();
        assert_eq!(problem(&dir, NOW), (f.to_string(), "missing".to_string()));
        std::fs::rename(&saved, &p).unwrap();
    }
    std::fs::remove_file(ks.root().join("enclaves/governance.p7s")).unwrap();
    assert_eq!(
        problem(&dir, NOW),
        (
            "governance.p7s".into(),
            "a link to a file that does not exist".into()
        )
    );
    assert!(Keystore::open(ks.root())
        .unwrap_err()
        .to_string()
        .contains("enclaves/governance.p7s is missing"));
}

fn openssl(args: &[&str]) -> Option<std::process::Output> {
    match Command::new("openssl").args(args).output() {
        Ok(o) => Some(o),
        Err(e) => {
            println!("skipped: the openssl command line is not available ({e})");
            None
        }
    }
}

/// The OpenSSL command line (what sros2's documents are made with) reads what we write.
#[test]
fn openssl_verifies_our_signatures_and_certificates() {
    let tmp = tempfile::tempdir().unwrap();
    let ks = keystore(tmp.path());
    let dir = ks
        .create_enclave("/agree/player", Period::sros2_from(NOW))
        .unwrap();
    let p = |f: &str| dir.join(f).to_string_lossy().into_owned();
    let Some(out) = openssl(&[
        "smime",
        "-verify",
        "-text",
        "-in",
        &p("permissions.p7s"),
        "-CAfile",
        &p("permissions_ca.cert.pem"),
    ]) else {
        return;
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let xml = std::fs::read_to_string(dir.join("permissions.xml")).unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).replace("\r\n", "\n"),
        xml
    );
    let out = openssl(&[
        "verify",
        "-attime",
        &NOW.to_string(),
        "-CAfile",
        &p("identity_ca.cert.pem"),
        &p("cert.pem"),
    ])
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = openssl(&["x509", "-noout", "-subject", "-in", &p("cert.pem")]).unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "subject=CN = /agree/player"
    );
    let out = openssl(&["pkey", "-noout", "-text", "-in", &p("key.pem")]).unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("prime256v1"));
}

/// An enclave made with the OpenSSL command line the way sros2 makes one (EC prime256v1,
/// `smime -sign -text`) passes the same check: a ROS 2 user's keystore works with the suite.
#[test]
fn an_enclave_signed_by_the_openssl_command_line_checks_out() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let p = |f: &str| d.join(f).to_string_lossy().into_owned();
    let run = |args: &[&str]| {
        let out = openssl(args)?;
        assert!(
            out.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Some(())
    };
    if run(&[
        "ecparam",
        "-name",
        "prime256v1",
        "-genkey",
        "-noout",
        "-out",
        &p("ca.sec1.pem"),
    ])
    .is_none()
    {
        return;
    }
    run(&[
        "pkcs8",
        "-topk8",
        "-nocrypt",
        "-in",
        &p("ca.sec1.pem"),
        "-out",
        &p("ca.key.pem"),
    ])
    .unwrap();
    run(&[
        "req",
        "-x509",
        "-new",
        "-key",
        &p("ca.key.pem"),
        "-subj",
        "/CN=sros2CA",
        "-days",
        "2",
        "-out",
        &p("identity_ca.cert.pem"),
    ])
    .unwrap();
    std::fs::copy(
        d.join("identity_ca.cert.pem"),
        d.join("permissions_ca.cert.pem"),
    )
    .unwrap();
    run(&[
        "ecparam",
        "-name",
        "prime256v1",
        "-genkey",
        "-noout",
        "-out",
        &p("sec1.pem"),
    ])
    .unwrap();
    run(&[
        "pkcs8",
        "-topk8",
        "-nocrypt",
        "-in",
        &p("sec1.pem"),
        "-out",
        &p("key.pem"),
    ])
    .unwrap();
    run(&[
        "req",
        "-new",
        "-key",
        &p("key.pem"),
        "-subj",
        "/CN=\\/agree\\/player",
        "-out",
        &p("req.csr"),
    ])
    .unwrap();
    run(&[
        "x509",
        "-req",
        "-in",
        &p("req.csr"),
        "-CA",
        &p("identity_ca.cert.pem"),
        "-CAkey",
        &p("ca.key.pem"),
        "-CAcreateserial",
        "-days",
        "1",
        "-out",
        &p("cert.pem"),
    ])
    .unwrap();
    std::fs::write(
        d.join("governance.xml"),
        Governance::sros2_default(0).to_xml(),
    )
    .unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs() as i64;
    let validity = agree_security::documents::Validity {
        not_before: agree_security::pki::iso8601(now - DAY),
        not_after: agree_security::pki::iso8601(now + DAY),
    };
    let xml = agree_security::documents::permissions_xml(
        &wildcard_enclave("/agree/player"),
        0,
        &validity,
    );
    std::fs::write(d.join("permissions.xml"), xml).unwrap();
    for doc in ["governance", "permissions"] {
        run(&[
            "smime",
            "-sign",
            "-text",
            "-in",
            &p(&format!("{doc}.xml")),
            "-signer",
            &p("permissions_ca.cert.pem"),
            "-inkey",
            &p("ca.key.pem"),
            "-out",
            &p(&format!("{doc}.p7s")),
        ])
        .unwrap();
    }
    assert_eq!(check_enclave(d, now).unwrap().subject, "/agree/player");
}
