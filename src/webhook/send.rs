//! One webhook attempt over the wire: resolve the host, check every address, connect to a
//! checked one (TLS with the web's roots for `https`), POST once over HTTP/1.1, and read the
//! answer's status and at most [`MAX_RESPONSE_BYTES`] of its body. Redirects are not
//! followed (a 3xx is a failed attempt). The caller bounds the whole attempt by a timeout.

use std::net::SocketAddr;
use std::sync::{Arc, OnceLock};

use bytes::Bytes;
use http_body_util::{BodyExt, Full};
use hyper::Request;
use hyper::header::{CONTENT_TYPE, HOST, USER_AGENT};
use hyper_util::rt::TokioIo;
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpStream;

use super::target::{self, Target};

/// The most bytes of a receiver's answer that are read; the rest is left unread.
pub(crate) const MAX_RESPONSE_BYTES: usize = 64 * 1024;

/// The headers of one signed message.
pub(crate) struct Signed {
    pub id: String,
    pub timestamp: i64,
    pub signature: String,
}

/// What the receiver answered: its status (the body read up to the cap, and dropped).
pub(crate) type Answer = u16;

/// Sends `body` to `target`.
///
/// # Errors
/// A short sentence: the name does not resolve or resolves to a refused address, no address
/// connects, the TLS handshake or the HTTP exchange fails.
pub(crate) async fn post(target: &Target, signed: &Signed, body: Bytes) -> Result<Answer, String> {
    let addrs = target::checked(target, target::resolve(target).await?)?;
    let stream = connect(&addrs).await?;
    if target.https {
        let name = rustls::pki_types::ServerName::try_from(target.host.clone())
            .map_err(|err| format!("{} is not a TLS server name: {err}", target.host))?;
        let stream = tokio_rustls::TlsConnector::from(tls_config())
            .connect(name, stream)
            .await
            .map_err(|err| format!("TLS handshake failed: {err}"))?;
        exchange(stream, target, signed, body).await
    } else {
        exchange(stream, target, signed, body).await
    }
}

/// Connects to the first address that answers.
async fn connect(addrs: &[SocketAddr]) -> Result<TcpStream, String> {
    let mut last = String::new();
    for addr in addrs {
        match TcpStream::connect(addr).await {
            Ok(stream) => {
                let _ = stream.set_nodelay(true);
                return Ok(stream);
            }
            Err(err) => last = format!("cannot connect to {addr}: {err}"),
        }
    }
    Err(last)
}

/// The client TLS settings: the web's root certificates (webpki-roots, so an image without
/// a CA bundle verifies too), built once.
fn tls_config() -> Arc<rustls::ClientConfig> {
    static CONFIG: OnceLock<Arc<rustls::ClientConfig>> = OnceLock::new();
    Arc::clone(CONFIG.get_or_init(|| {
        let roots = rustls::RootCertStore {
            roots: webpki_roots::TLS_SERVER_ROOTS.to_vec(),
        };
        // ring, not aws-lc-rs: it builds with a C compiler alone. Its provider lacks the
        // post-quantum key exchange (hence the deprecation), which a signed webhook body
        // does not need.
        #[allow(deprecated)]
        let provider = Arc::new(rustls::crypto::ring::default_provider());
        let config = rustls::ClientConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()
            .expect("ring supports the default TLS versions")
            .with_root_certificates(roots)
            .with_no_client_auth();
        Arc::new(config)
    }))
}

/// One POST over an open connection.
async fn exchange<S>(
    stream: S,
    target: &Target,
    signed: &Signed,
    body: Bytes,
) -> Result<Answer, String>
where
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    let (mut sender, connection) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
        .await
        .map_err(|err| format!("HTTP handshake failed: {err}"))?;
    // The connection runs beside the request; dropping the attempt (its timeout) drops both.
    let driver = tokio::spawn(async move {
        let _ = connection.await;
    });
    let _abort = AbortOnDrop(driver);
    let path = match target.url.query() {
        Some(query) => format!("{}?{query}", target.url.path()),
        None => target.url.path().to_owned(),
    };
    let authority = match target.url.port() {
        Some(port) => format!("{}:{port}", target.url.host_str().unwrap_or_default()),
        None => target.url.host_str().unwrap_or_default().to_owned(),
    };
    let request = Request::post(path)
        .header(HOST, authority)
        .header(CONTENT_TYPE, "application/json")
        .header(USER_AGENT, concat!("gaswarm/", env!("CARGO_PKG_VERSION")))
        .header("webhook-id", &signed.id)
        .header("webhook-timestamp", signed.timestamp.to_string())
        .header("webhook-signature", &signed.signature)
        .body(Full::new(body))
        .map_err(|err| format!("cannot build the request: {err}"))?;
    let response = sender
        .send_request(request)
        .await
        .map_err(|err| format!("the exchange failed: {err}"))?;
    let status = response.status().as_u16();
    // Read what the receiver says, up to the cap, so a well-behaved answer completes.
    let mut body = response.into_body();
    let mut read = 0usize;
    while read < MAX_RESPONSE_BYTES {
        match body.frame().await {
            Some(Ok(frame)) => read += frame.data_ref().map_or(0, Bytes::len),
            Some(Err(_)) | None => break,
        }
    }
    Ok(status)
}

/// Aborts the connection's task when the attempt ends.
struct AbortOnDrop(tokio::task::JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}
