//! A clinic CA and site certificates for the link's mutual TLS (`telerehab link certs`),
//! generated locally with rcgen: for tests and first deployments. A production clinic may
//! use its own PKI instead; the bridge only needs PEM files.
//!
//! Files, in the output directory: `ca.pem` and `ca.key` (the CA; keep `ca.key` at the
//! clinic), and `<name>.pem`, `<name>.key` per certificate, `<name>` being its common name.
//! A directory that already holds `ca.pem` and `ca.key` keeps its CA and gets new site
//! certificates signed by it.

use std::net::IpAddr;
use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, Certificate, CertificateParams, DistinguishedName, DnType,
    ExtendedKeyUsagePurpose, IsCa, KeyPair, KeyUsagePurpose, SanType,
};

/// The CA's common name.
pub const CA_COMMON_NAME: &str = "telerehab clinic CA";

/// A certificate generation failure; names the file or the argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertError(pub String);

impl core::fmt::Display for CertError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}
impl core::error::Error for CertError {}

fn rc(what: &str) -> impl Fn(rcgen::Error) -> CertError + '_ {
    move |e| CertError(format!("{what}: {e}"))
}

/// The files written for one certificate.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// Common name.
    pub name: String,
    /// Certificate (PEM).
    pub cert: PathBuf,
    /// Private key (PEM, PKCS#8).
    pub key: PathBuf,
}

/// The current year (UTC), from the system clock.
fn this_year() -> i32 {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    1970 + (secs / 31_556_952) as i32
}

fn validity(p: &mut CertificateParams, years: i32) {
    let y = this_year();
    p.not_before = rcgen::date_time_ymd(y - 1, 1, 1);
    p.not_after = rcgen::date_time_ymd(y + years, 1, 1);
}

fn ca_params() -> CertificateParams {
    let mut p = CertificateParams::default();
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, CA_COMMON_NAME);
    p.distinguished_name = dn;
    p.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut p, 10);
    p
}

fn write(path: &Path, text: &str, private: bool) -> Result<(), CertError> {
    use std::io::Write;
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.mode(if private { 0o600 } else { 0o644 });
    }
    o.open(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|e| CertError(format!("writing `{}`: {e}", path.display())))
}

fn read(path: &Path) -> Result<String, CertError> {
    std::fs::read_to_string(path).map_err(|e| CertError(format!("`{}`: {e}", path.display())))
}

/// The CA of directory `dir`: loaded when `ca.key` exists there, otherwise created
/// (`ca.pem`, `ca.key`). Returns the CA (for signing) and its key.
pub fn ca(dir: &Path) -> Result<(Certificate, KeyPair), CertError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CertError(format!("--out `{}`: {e}", dir.display())))?;
    let key_path = dir.join("ca.key");
    if key_path.is_file() {
        let key = KeyPair::from_pem(&read(&key_path)?).map_err(rc("ca.key"))?;
        // The issuer's name and key are what signing needs; ca.pem on disk is kept as is.
        let ca = ca_params().self_signed(&key).map_err(rc("CA"))?;
        return Ok((ca, key));
    }
    let key = KeyPair::generate().map_err(rc("CA key"))?;
    let ca = ca_params().self_signed(&key).map_err(rc("CA"))?;
    write(&dir.join("ca.pem"), &ca.pem(), false)?;
    write(&key_path, &key.serialize_pem(), true)?;
    Ok((ca, key))
}

/// A site certificate for common name `name`, valid for the host names or IP addresses in
/// `sans` (what the peer's `--connect` names), for both TLS server and client use, signed
/// by `ca`. Written as `<dir>/<name>.pem` and `<dir>/<name>.key`.
pub fn site(
    dir: &Path,
    name: &str,
    sans: &[String],
    ca: &(Certificate, KeyPair),
) -> Result<Written, CertError> {
    if name.is_empty() || name.contains('/') || name.starts_with('.') {
        return Err(CertError(format!("--name `{name}`: not a file name")));
    }
    let mut p = CertificateParams::default();
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, name);
    p.distinguished_name = dn;
    p.is_ca = IsCa::ExplicitNoCa;
    p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
    p.extended_key_usages = vec![
        ExtendedKeyUsagePurpose::ServerAuth,
        ExtendedKeyUsagePurpose::ClientAuth,
    ];
    p.use_authority_key_identifier_extension = true;
    for s in sans {
        p.subject_alt_names.push(match s.parse::<IpAddr>() {
            Ok(ip) => SanType::IpAddress(ip),
            Err(_) => SanType::DnsName(
                s.clone()
                    .try_into()
                    .map_err(|e| CertError(format!("--san `{s}`: {e}")))?,
            ),
        });
    }
    validity(&mut p, 2);
    let key = KeyPair::generate().map_err(rc(name))?;
    let cert = p.signed_by(&key, &ca.0, &ca.1).map_err(rc(name))?;
    let w = Written {
        name: name.to_string(),
        cert: dir.join(format!("{name}.pem")),
        key: dir.join(format!("{name}.key")),
    };
    write(&w.cert, &cert.pem(), false)?;
    write(&w.key, &key.serialize_pem(), true)?;
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_run_keeps_the_ca_and_signs_with_it() {
        let d = std::env::temp_dir().join(format!("telerehab-certs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let a = ca(&d).unwrap();
        let pem1 = std::fs::read_to_string(d.join("ca.pem")).unwrap();
        let w = site(
            &d,
            "patient.s",
            &["10.0.0.2".into(), "localhost".into()],
            &a,
        )
        .unwrap();
        assert!(
            std::fs::read_to_string(&w.cert)
                .unwrap()
                .contains("BEGIN CERTIFICATE")
        );
        let b = ca(&d).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("ca.pem")).unwrap(), pem1);
        assert_eq!(a.1.public_key_der(), b.1.public_key_der(), "same CA key");
        assert!(site(&d, "../x", &[], &b).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
