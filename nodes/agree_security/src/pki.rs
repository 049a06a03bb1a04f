//! Keys, certificates and S/MIME signatures, as sros2 makes them: ECDSA on prime256v1
//! (DDS-Security 9.3.1), SHA-256, PKCS#8 keys without a password, and documents signed as
//! detached `text/plain` S/MIME (what `openssl smime -sign -text` writes).

use openssl::asn1::Asn1Time;
use openssl::bn::{BigNum, MsbOption};
use openssl::ec::{EcGroup, EcKey};
use openssl::error::ErrorStack;
use openssl::hash::MessageDigest;
use openssl::nid::Nid;
use openssl::pkcs7::{Pkcs7, Pkcs7Flags};
use openssl::pkey::{PKey, Private};
use openssl::stack::Stack;
use openssl::x509::extension::BasicConstraints;
use openssl::x509::store::X509StoreBuilder;
use openssl::x509::{X509Builder, X509NameBuilder, X509};

/// A certificate's validity, seconds since the Unix epoch (UTC).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Period {
    pub not_before: i64,
    pub not_after: i64,
}

const DAY: i64 = 86_400;

impl Period {
    /// sros2's choice: from a day before `now` (so a peer with a clock slightly behind accepts
    /// it) for ten years.
    pub fn sros2_from(now: i64) -> Period {
        Period {
            not_before: now - DAY,
            not_after: now + 3650 * DAY,
        }
    }

    pub fn contains(&self, t: i64) -> bool {
        self.not_before <= t && t <= self.not_after
    }
}

/// `YYYY-MM-DDTHH:MM:SS` in UTC, the form permissions documents carry.
pub fn iso8601(unix: i64) -> String {
    chrono::DateTime::from_timestamp(unix, 0)
        .map(|t| t.format("%Y-%m-%dT%H:%M:%S").to_string())
        .unwrap_or_else(|| format!("@{unix}"))
}

pub fn generate_key() -> Result<PKey<Private>, ErrorStack> {
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1)?;
    PKey::from_ec_key(EcKey::generate(&group)?)
}

/// Who signs a new certificate: a CA's certificate and key, or nobody (self-signed CA).
pub enum Issuer<'a> {
    SelfSigned,
    Ca {
        cert: &'a X509,
        key: &'a PKey<Private>,
    },
}

/// A certificate for `key` with the subject `CN=<common_name>`.
pub fn certificate(
    common_name: &str,
    key: &PKey<Private>,
    issuer: Issuer,
    period: Period,
) -> Result<X509, ErrorStack> {
    let mut name = X509NameBuilder::new()?;
    name.append_entry_by_nid(Nid::COMMONNAME, common_name)?;
    let name = name.build();
    let mut b = X509Builder::new()?;
    b.set_version(2)?;
    let mut serial = BigNum::new()?;
    serial.rand(159, MsbOption::MAYBE_ZERO, false)?;
    let serial = serial.to_asn1_integer()?;
    b.set_serial_number(&serial)?;
    b.set_subject_name(&name)?;
    b.set_pubkey(key)?;
    let (not_before, not_after) = (
        Asn1Time::from_unix(period.not_before)?,
        Asn1Time::from_unix(period.not_after)?,
    );
    b.set_not_before(&not_before)?;
    b.set_not_after(&not_after)?;
    match issuer {
        Issuer::SelfSigned => {
            b.set_issuer_name(&name)?;
            b.append_extension(BasicConstraints::new().critical().ca().pathlen(1).build()?)?;
            b.sign(key, MessageDigest::sha256())?;
        }
        Issuer::Ca { cert, key: ca_key } => {
            b.set_issuer_name(cert.subject_name())?;
            b.append_extension(BasicConstraints::new().build()?)?;
            b.sign(ca_key, MessageDigest::sha256())?;
        }
    }
    Ok(b.build())
}

/// A certificate's validity in Unix seconds.
pub fn period_of(cert: &X509) -> Result<Period, ErrorStack> {
    let epoch = Asn1Time::from_unix(0)?;
    let secs = |t: &openssl::asn1::Asn1TimeRef| -> Result<i64, ErrorStack> {
        let d = epoch.diff(t)?;
        Ok(i64::from(d.days) * DAY + i64::from(d.secs))
    };
    Ok(Period {
        not_before: secs(cert.not_before())?,
        not_after: secs(cert.not_after())?,
    })
}

/// The subject's common name (`/agree/player` for an enclave's certificate).
pub fn common_name(cert: &X509) -> Option<String> {
    cert.subject_name()
        .entries_by_nid(Nid::COMMONNAME)
        .next()
        .and_then(|e| e.data().to_string().ok())
}

fn smime_flags() -> Pkcs7Flags {
    Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT
}

/// `content` signed by `cert`/`key` as a detached text/plain S/MIME message (a `.p7s` file).
pub fn sign_smime(cert: &X509, key: &PKey<Private>, content: &[u8]) -> Result<Vec<u8>, ErrorStack> {
    let no_extra_certs = Stack::new()?;
    let p7 = Pkcs7::sign(cert, key, &no_extra_certs, content, smime_flags())?;
    p7.to_smime(content, smime_flags())
}

/// The signed content of an S/MIME `.p7s`, if its signature holds and its signer's certificate
/// chains to `ca`.
pub fn verify_smime(ca: &X509, smime: &[u8]) -> Result<Vec<u8>, ErrorStack> {
    let (p7, content) = Pkcs7::from_smime(smime)?;
    let mut store = X509StoreBuilder::new()?;
    store.add_cert(ca.clone())?;
    let store = store.build();
    let mut out = Vec::new();
    let no_extra_certs: Stack<X509> = Stack::new()?;
    p7.verify(
        &no_extra_certs,
        &store,
        content.as_deref(),
        Some(&mut out),
        Pkcs7Flags::TEXT,
    )?;
    Ok(out)
}

/// Whether `cert` was signed by `ca`'s key.
pub fn issued_by(cert: &X509, ca: &X509) -> Result<bool, ErrorStack> {
    let key = ca.public_key()?;
    cert.verify(&key)
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: i64 = 1_797_000_000; // 2026-12-11T14:40:00

    #[test]
    fn iso_dates_are_utc() {
        assert_eq!(iso8601(0), "1970-01-01T00:00:00");
        assert_eq!(iso8601(1_797_000_000), "2026-12-11T14:40:00");
    }

    #[test]
    fn a_signed_document_verifies_and_a_changed_one_does_not() {
        let ca_key = generate_key().unwrap();
        let ca = certificate(
            "sros2CA",
            &ca_key,
            Issuer::SelfSigned,
            Period::sros2_from(NOW),
        )
        .unwrap();
        let doc = b"<dds>\n  <permissions/>\n</dds>\n";
        let p7s = sign_smime(&ca, &ca_key, doc).unwrap();
        let text = String::from_utf8(p7s.clone()).unwrap();
        assert!(text.starts_with("MIME-Version: 1.0"), "{text}");
        assert!(
            text.contains("application/x-pkcs7-signature")
                || text.contains("application/pkcs7-signature")
        );
        assert!(text.contains("<permissions/>"));
        let back = verify_smime(&ca, &p7s).unwrap();
        assert_eq!(
            String::from_utf8(back).unwrap().replace("\r\n", "\n"),
            String::from_utf8_lossy(doc)
        );
        let tampered = text.replace("<permissions/>", "<permissions></permissions>");
        assert!(verify_smime(&ca, tampered.as_bytes()).is_err());
        let other_key = generate_key().unwrap();
        let other = certificate(
            "other",
            &other_key,
            Issuer::SelfSigned,
            Period::sros2_from(NOW),
        )
        .unwrap();
        assert!(verify_smime(&other, &p7s).is_err());
    }

    #[test]
    fn an_enclave_certificate_names_its_enclave_and_its_ca() {
        let ca_key = generate_key().unwrap();
        let period = Period::sros2_from(NOW);
        let ca = certificate("sros2CA", &ca_key, Issuer::SelfSigned, period).unwrap();
        let key = generate_key().unwrap();
        let cert = certificate(
            "/agree/player",
            &key,
            Issuer::Ca {
                cert: &ca,
                key: &ca_key,
            },
            period,
        )
        .unwrap();
        assert_eq!(common_name(&cert).as_deref(), Some("/agree/player"));
        assert!(issued_by(&cert, &ca).unwrap());
        assert!(!issued_by(&ca, &cert).unwrap());
        assert_eq!(period_of(&cert).unwrap(), period);
        assert!(period.contains(NOW) && !period.contains(NOW + 3651 * DAY));
    }
}
