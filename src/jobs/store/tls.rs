//! TLS to PostgreSQL, as the database URL's `sslmode` asks (rustls, through
//! tokio-postgres-rustls):
//!
//! - none, or `disable`: plain TCP (a private network or a Unix socket);
//! - `require` (or `prefer`, which may fall back to plain TCP): encrypted, the server's
//!   certificate not verified, as libpq does without a root certificate;
//! - `verify-full`: encrypted, the certificate verified against `sslrootcert` (a PEM file,
//!   for a private CA or a self-signed server) or else the web's roots, and the host name
//!   checked.
//!
//! `verify-ca` (a chain checked without the host name) is refused: use `verify-full`.

use std::path::PathBuf;
use std::sync::Arc;

use rustls::client::danger::{HandshakeSignatureValid, ServerCertVerified, ServerCertVerifier};
use rustls::crypto::CryptoProvider;
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, ServerName, UnixTime};
use tokio_postgres::config::SslMode;
use tokio_postgres_rustls::MakeRustlsConnect;

/// What the URL's `sslmode` asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum PgTls {
    Off,
    /// `require` (`fallback: false`) or `prefer` (`true`).
    Unverified {
        fallback: bool,
    },
    VerifyFull {
        root_cert: Option<PathBuf>,
    },
}

/// Takes `sslmode` and `sslrootcert` out of a `postgres://` URL (tokio-postgres reads
/// neither `verify-full` nor `sslrootcert`); returns the rest of the URL and the mode.
///
/// # Errors
/// An unknown or refused `sslmode`, or `sslrootcert` without `verify-full`.
pub(crate) fn split(url: &str) -> Result<(String, PgTls), String> {
    let (base, query) = match url.split_once('?') {
        Some((base, query)) => (base, query),
        None => (url, ""),
    };
    let mut mode = None;
    let mut root_cert = None;
    let mut rest = Vec::new();
    for pair in query.split('&').filter(|pair| !pair.is_empty()) {
        match pair.split_once('=') {
            Some(("sslmode", value)) => mode = Some(value.to_owned()),
            Some(("sslrootcert", value)) => root_cert = Some(PathBuf::from(value)),
            _ => rest.push(pair),
        }
    }
    let tls = match mode.as_deref() {
        None | Some("disable") => PgTls::Off,
        Some("prefer") => PgTls::Unverified { fallback: true },
        Some("require") => PgTls::Unverified { fallback: false },
        Some("verify-full") => PgTls::VerifyFull {
            root_cert: root_cert.take(),
        },
        Some("verify-ca") => {
            return Err(
                "sslmode=verify-ca is not supported; use sslmode=verify-full (with \
                        sslrootcert=FILE for a private CA)"
                    .to_owned(),
            );
        }
        Some(other) => {
            return Err(format!(
                "sslmode={other} is not one of disable, prefer, require, verify-full"
            ));
        }
    };
    if root_cert.is_some() {
        return Err("sslrootcert is used with sslmode=verify-full only".to_owned());
    }
    let url = if rest.is_empty() {
        base.to_owned()
    } else {
        format!("{base}?{}", rest.join("&"))
    };
    Ok((url, tls))
}

impl PgTls {
    /// The mode tokio-postgres negotiates with.
    pub(crate) fn ssl_mode(&self) -> SslMode {
        match self {
            PgTls::Off => SslMode::Disable,
            PgTls::Unverified { fallback: true } => SslMode::Prefer,
            PgTls::Unverified { fallback: false } | PgTls::VerifyFull { .. } => SslMode::Require,
        }
    }

    /// The connector for every connection of the store (unused when `Off`).
    ///
    /// # Errors
    /// When `sslrootcert` cannot be read or holds no certificate.
    pub(crate) fn connector(&self) -> Result<MakeRustlsConnect, String> {
        let provider = Arc::new(provider());
        let builder = rustls::ClientConfig::builder_with_provider(Arc::clone(&provider))
            .with_safe_default_protocol_versions()
            .map_err(|err| format!("TLS: {err}"))?;
        let config = match self {
            PgTls::Off | PgTls::Unverified { .. } => builder
                .dangerous()
                .with_custom_certificate_verifier(Arc::new(Unverified(provider)))
                .with_no_client_auth(),
            PgTls::VerifyFull { root_cert } => {
                let mut roots = rustls::RootCertStore::empty();
                match root_cert {
                    Some(path) => {
                        let certs = CertificateDer::pem_file_iter(path)
                            .and_then(Iterator::collect::<Result<Vec<_>, _>>)
                            .map_err(|err| {
                                format!("cannot read sslrootcert {}: {err}", path.display())
                            })?;
                        let (added, _) = roots.add_parsable_certificates(certs);
                        if added == 0 {
                            return Err(format!(
                                "sslrootcert {} holds no certificate",
                                path.display()
                            ));
                        }
                    }
                    None => roots.extend(webpki_roots::TLS_SERVER_ROOTS.iter().cloned()),
                }
                builder.with_root_certificates(roots).with_no_client_auth()
            }
        };
        Ok(MakeRustlsConnect::new(config))
    }
}

/// ring, as for the webhooks (it builds with a C compiler alone).
#[allow(deprecated)]
fn provider() -> CryptoProvider {
    rustls::crypto::ring::default_provider()
}

/// `require`: any certificate, as libpq does without a root certificate; the handshake's
/// signatures are still checked, so the session is encrypted to whoever holds the key.
#[derive(Debug)]
struct Unverified(Arc<CryptoProvider>);

impl ServerCertVerifier for Unverified {
    fn verify_server_cert(
        &self,
        _end_entity: &CertificateDer<'_>,
        _intermediates: &[CertificateDer<'_>],
        _server_name: &ServerName<'_>,
        _ocsp_response: &[u8],
        _now: UnixTime,
    ) -> Result<ServerCertVerified, rustls::Error> {
        Ok(ServerCertVerified::assertion())
    }

    fn verify_tls12_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls12_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn verify_tls13_signature(
        &self,
        message: &[u8],
        cert: &CertificateDer<'_>,
        dss: &rustls::DigitallySignedStruct,
    ) -> Result<HandshakeSignatureValid, rustls::Error> {
        rustls::crypto::verify_tls13_signature(
            message,
            cert,
            dss,
            &self.0.signature_verification_algorithms,
        )
    }

    fn supported_verify_schemes(&self) -> Vec<rustls::SignatureScheme> {
        self.0.signature_verification_algorithms.supported_schemes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(url: &str) -> Result<(String, PgTls), String> {
        split(url)
    }

    #[test]
    fn the_mode_comes_from_the_url() {
        let base = "postgres://u:p@db:5432/gaswarm";
        assert_eq!(check(base).unwrap(), (base.to_owned(), PgTls::Off));
        assert_eq!(
            check(&format!("{base}?sslmode=disable&connect_timeout=3")).unwrap(),
            (format!("{base}?connect_timeout=3"), PgTls::Off)
        );
        assert_eq!(
            check(&format!("{base}?sslmode=require")).unwrap().1,
            PgTls::Unverified { fallback: false }
        );
        assert_eq!(
            check(&format!("{base}?sslmode=prefer")).unwrap().1,
            PgTls::Unverified { fallback: true }
        );
        assert_eq!(
            check(&format!(
                "{base}?sslrootcert=/etc/ca.pem&sslmode=verify-full"
            ))
            .unwrap(),
            (
                base.to_owned(),
                PgTls::VerifyFull {
                    root_cert: Some(PathBuf::from("/etc/ca.pem"))
                }
            )
        );
        assert_eq!(
            PgTls::VerifyFull { root_cert: None }.ssl_mode(),
            SslMode::Require
        );
        assert_eq!(PgTls::Off.ssl_mode(), SslMode::Disable);
        for bad in [
            "sslmode=verify-ca",
            "sslmode=allow",
            "sslrootcert=/x&sslmode=require",
        ] {
            assert!(check(&format!("{base}?{bad}")).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_root_certificate_file_must_hold_a_certificate() {
        let dir = tempfile::tempdir().unwrap();
        let empty = dir.path().join("empty.pem");
        std::fs::write(&empty, "").unwrap();
        let missing = dir.path().join("missing.pem");
        for path in [empty, missing] {
            let tls = PgTls::VerifyFull {
                root_cert: Some(path),
            };
            assert!(tls.connector().is_err());
        }
        assert!(PgTls::VerifyFull { root_cert: None }.connector().is_ok());
        assert!(PgTls::Unverified { fallback: false }.connector().is_ok());
    }
}
