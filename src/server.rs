//! `serve`: opens the store, starts the jobs and the pool, runs the router until the
//! `shutdown` future completes, then drains.
//!
//! Shutdown order, each wait bounded by the grace period: stop accepting connections and end
//! event streams; refuse new jobs and stop the dispatcher; tell running jobs to stop (within
//! about one simulation's or one route's work) and requeue them; let open requests finish; checkpoint and close the store.
//!
//! Connections are accepted here rather than by `axum::serve`, so that each one is bounded:
//! a deadline for every request head (which also ends idle kept-alive connections), a
//! deadline for every request body, a cap on the head's size, and caps on the connections
//! open at once, in total and per peer address.

use std::collections::HashMap;
use std::future::Future;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::http::HeaderValue;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;
use tower_http::timeout::RequestBodyDeadlineLayer;
use tracing::{debug, info, warn};

use crate::config::{ConnectionLimits, MIN_MAX_HEADER_BYTES, Settings};
use crate::http::{self, AppState, metrics::HttpMetrics};
use crate::jobs::{Jobs, StartError, Store, StoreError};
use crate::webhook::Deliverer;

/// Why the server could not start or stop cleanly.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Start(#[from] StartError),
    #[error("invalid CORS origin {0:?}")]
    CorsOrigin(String),
    #[error("cannot make the export cache's directory: {0}")]
    ExportCache(std::io::Error),
    #[error("the HTTP server failed: {0}")]
    Io(#[from] std::io::Error),
}

/// Serves the API on `listener` until `shutdown` completes, then shuts down gracefully.
///
/// # Errors
/// When the store cannot be opened or closed, a CORS origin is invalid, or the listener fails.
pub async fn serve(
    listener: TcpListener,
    settings: Settings,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    serve_then(listener, settings, shutdown, || {}).await
}

/// Like [`serve`], and calls `on_serving` once the store is open and the jobs run, just
/// before the first connection is accepted: the moment to tell the world the server serves.
///
/// # Errors
/// As [`serve`]; `on_serving` is not called when the store cannot be opened.
pub async fn serve_then(
    listener: TcpListener,
    settings: Settings,
    shutdown: impl Future<Output = ()> + Send + 'static,
    on_serving: impl FnOnce(),
) -> Result<(), ServeError> {
    let cors_origins = settings
        .cors_origins
        .iter()
        .map(|origin| {
            HeaderValue::from_str(origin).map_err(|_| ServeError::CorsOrigin(origin.clone()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let store = Store::open(&settings.data_dir, settings.database.as_ref()).await?;
    let (jobs, dispatcher) = Jobs::start(store.clone(), settings.jobs.clone()).await?;
    let stop = CancellationToken::new();
    let export_cache = Arc::new(
        http::export_cache::ExportCache::open(
            &settings.data_dir,
            store.is_shared(),
            settings.export_cache_bytes,
            settings.jobs.min_free_disk_bytes,
            settings.jobs.retention,
        )
        .map_err(ServeError::ExportCache)?,
    );
    tokio::spawn(expire_exports(
        Arc::clone(&export_cache),
        settings.jobs.retention_interval,
        stop.clone(),
    ));
    let state = AppState {
        jobs: Arc::clone(&jobs),
        metrics: Arc::new(HttpMetrics::default()),
        shutdown: stop.clone(),
        cors_origins,
        body_limit: settings.body_limit,
        retry_after_secs: settings.retry_after_secs,
        tokens: http::auth::ApiTokens::new(&settings.api_tokens),
        metrics_public: settings.metrics_public,
        limits: settings.limits,
        event_streams: Arc::new(tokio::sync::Semaphore::new(settings.max_event_streams)),
        max_event_streams: settings.max_event_streams,
        // As many renders at once as workers: exports compete for the same cores.
        export_slots: Arc::new(tokio::sync::Semaphore::new(settings.jobs.workers.max(1))),
        export_cache,
        max_svg_detail_cells: settings.max_svg_detail_cells,
        submission_rate: settings
            .max_submissions_per_minute
            .map(|per_minute| Arc::new(http::rate::SubmissionRate::new(per_minute))),
        client_streams: Arc::new(http::events::ClientStreams::new(
            settings.max_event_streams_per_client,
        )),
        webhooks: Arc::new(settings.webhooks.clone()),
    };
    // Every replica delivers webhooks (each due one is claimed by one of them); a server
    // that sends none still delivers what an earlier setting accepted, and gives it up.
    let webhooks_stop = CancellationToken::new();
    let deliverer = tokio::spawn(
        Deliverer::new(
            store.clone(),
            settings.webhooks.clone(),
            http::views::webhook_body,
        )
        .run(webhooks_stop.clone()),
    );
    info!(
        store = if store.is_shared() { "postgres" } else { "sqlite" },
        data_dir = %settings.data_dir.display(),
        workers = settings.jobs.workers,
        queue_capacity = settings.jobs.queue_capacity,
        api_tokens = state.tokens.len(),
        "gaswarm serving"
    );
    on_serving();
    let server = accept(
        listener,
        http::app(state),
        settings.connections.clone(),
        stop.clone(),
    );
    let mut server = tokio::spawn(server);
    let server_failed = tokio::select! {
        () = shutdown => None,
        ended = &mut server => Some(ended),
    };
    info!("shutting down");
    stop.cancel();
    jobs.shutdown(dispatcher, settings.shutdown_grace).await;
    // An attempt cut short here is claimed again (by any replica) once its claim expires.
    webhooks_stop.cancel();
    let _ = tokio::time::timeout(settings.shutdown_grace, deliverer).await;
    let served = match server_failed {
        Some(ended) => ended,
        None => match tokio::time::timeout(settings.shutdown_grace, &mut server).await {
            Ok(ended) => ended,
            Err(_) => {
                warn!("connections still open after the grace period; closing them");
                server.abort();
                Ok(Ok(()))
            }
        },
    };
    store.close().await?;
    info!("stopped");
    match served {
        Ok(result) => result.map_err(ServeError::Io),
        Err(join) => Err(ServeError::Io(std::io::Error::other(join))),
    }
}

/// Drops the kept exports of jobs past the retention, every `interval` until `stop`.
async fn expire_exports(
    cache: Arc<http::export_cache::ExportCache>,
    interval: Duration,
    stop: CancellationToken,
) {
    loop {
        tokio::select! {
            () = stop.cancelled() => return,
            () = tokio::time::sleep(interval) => {}
        }
        let cache = Arc::clone(&cache);
        let now = crate::jobs::now_ms();
        let _ = tokio::task::spawn_blocking(move || cache.expire(now)).await;
    }
}

/// Serves connections from `listener` until `stop`, then lets the open ones finish.
///
/// Connections past a cap are answered 503 and closed at once, so a peer that floods the
/// server with idle sockets holds at most `max_connections_per_peer` of them, each for at
/// most `header_timeout`, and the others keep their share.
async fn accept(
    listener: TcpListener,
    router: Router,
    limits: ConnectionLimits,
    stop: CancellationToken,
) -> std::io::Result<()> {
    let service = tower::ServiceBuilder::new()
        .layer(RequestBodyDeadlineLayer::new(limits.body_timeout))
        .service(router);
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .max_buf_size(limits.max_header_bytes.max(MIN_MAX_HEADER_BYTES))
        .keep_alive(true);
    let slots = Arc::new(Slots::new(&limits));
    // Dropping the set (the grace period ran out and this task was aborted) aborts every
    // connection with it.
    let mut connections = JoinSet::new();
    loop {
        let (stream, peer) = tokio::select! {
            () = stop.cancelled() => break,
            Some(_) = connections.join_next(), if !connections.is_empty() => continue,
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                Err(err) => {
                    accept_failed(&err).await;
                    continue;
                }
            },
        };
        let Some(slot) = slots.take(peer.ip()) else {
            debug!(%peer, "connection refused: too many open");
            refuse(&stream);
            continue;
        };
        let _ = stream.set_nodelay(true);
        // Each request knows its peer (`ConnectInfo`), for the limits kept per address.
        let service = tower::ServiceExt::map_request(
            service.clone(),
            move |mut request: hyper::Request<hyper::body::Incoming>| {
                request
                    .extensions_mut()
                    .insert(axum::extract::ConnectInfo(peer));
                request
            },
        );
        let connection =
            http.serve_connection(TokioIo::new(stream), TowerToHyperService::new(service));
        let stop = stop.clone();
        connections.spawn(async move {
            let _slot = slot;
            let mut connection = std::pin::pin!(connection);
            let ended = tokio::select! {
                ended = connection.as_mut() => ended,
                () = stop.cancelled() => {
                    // Idle connections close now; a request in flight finishes first.
                    connection.as_mut().graceful_shutdown();
                    connection.await
                }
            };
            if let Err(err) = ended {
                debug!(%peer, error = %err, "connection ended");
            }
        });
    }
    drop(listener);
    while connections.join_next().await.is_some() {}
    Ok(())
}

/// What a refused connection is told before it is closed: a whole answer, so a client sees
/// why rather than a reset.
const REFUSAL: &[u8] = b"HTTP/1.1 503 Service Unavailable\r\n\
content-type: application/problem+json\r\n\
retry-after: 1\r\n\
connection: close\r\n\
content-length: 167\r\n\
\r\n\
{\"type\":\"about:blank\",\"title\":\"Service Unavailable\",\"status\":503,\"detail\":\"too many connections are open (--max-connections, --max-connections-per-peer); retry later\"}";

/// Writes [`REFUSAL`] if the socket takes it without waiting, and closes the socket.
fn refuse(stream: &TcpStream) {
    let _ = stream.try_write(REFUSAL);
}

/// A failed `accept`: a connection that died in the backlog is nothing; anything else (out
/// of file descriptors, above all) is logged and waited out briefly rather than spun on.
async fn accept_failed(err: &std::io::Error) {
    use std::io::ErrorKind;
    if matches!(
        err.kind(),
        ErrorKind::ConnectionAborted | ErrorKind::ConnectionReset | ErrorKind::ConnectionRefused
    ) {
        return;
    }
    warn!(error = %err, "cannot accept a connection");
    tokio::time::sleep(Duration::from_millis(50)).await;
}

/// The connections open now, in total and per peer address.
struct Slots {
    max_total: usize,
    max_per_peer: usize,
    /// A `std` mutex: a few arithmetic operations, never across an `.await`.
    open: Mutex<OpenConnections>,
}

#[derive(Default)]
struct OpenConnections {
    total: usize,
    /// Only peers with an open connection have an entry, so the map is bounded by
    /// `max_total`.
    per_peer: HashMap<IpAddr, usize>,
}

/// One open connection's place; giving it back (on drop) frees it.
struct Slot {
    slots: Arc<Slots>,
    peer: IpAddr,
}

impl Slots {
    fn new(limits: &ConnectionLimits) -> Slots {
        Slots {
            max_total: limits.max_connections.max(1),
            max_per_peer: limits.max_connections_per_peer.max(1),
            open: Mutex::new(OpenConnections::default()),
        }
    }

    /// A place for one more connection from `peer`, if both caps allow it.
    fn take(self: &Arc<Self>, peer: IpAddr) -> Option<Slot> {
        let mut open = self.open.lock().unwrap_or_else(|p| p.into_inner());
        let from_peer = open.per_peer.get(&peer).copied().unwrap_or(0);
        if open.total >= self.max_total || from_peer >= self.max_per_peer {
            return None;
        }
        open.total += 1;
        open.per_peer.insert(peer, from_peer + 1);
        Some(Slot {
            slots: Arc::clone(self),
            peer,
        })
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut open = self.slots.open.lock().unwrap_or_else(|p| p.into_inner());
        open.total -= 1;
        if let Some(count) = open.per_peer.get_mut(&self.peer) {
            *count -= 1;
            if *count == 0 {
                open.per_peer.remove(&self.peer);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_cap_the_total_and_each_peer_and_come_back() {
        let limits = ConnectionLimits {
            max_connections: 3,
            max_connections_per_peer: 2,
            ..ConnectionLimits::default()
        };
        let slots = Arc::new(Slots::new(&limits));
        let a: IpAddr = [10, 0, 0, 1].into();
        let b: IpAddr = [10, 0, 0, 2].into();
        let a1 = slots.take(a).unwrap();
        let _a2 = slots.take(a).unwrap();
        assert!(slots.take(a).is_none(), "per peer");
        let _b1 = slots.take(b).unwrap();
        assert!(slots.take(b).is_none(), "in total");
        drop(a1);
        assert!(slots.take(b).is_some());
        assert_eq!(REFUSAL.split(|&b| b == b'{').count(), 2);
        let body_at = REFUSAL.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
        assert_eq!(REFUSAL.len() - body_at, 167, "content-length");
    }
}
