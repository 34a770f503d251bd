//! `serve`: opens the store, starts the jobs and the pool, runs the router until the
//! `shutdown` future completes, then drains.
//!
//! Shutdown order, each wait bounded by the grace period: stop accepting connections and end
//! event streams; refuse new jobs and stop the dispatcher; tell running jobs to stop at their
//! next generation and requeue them; let open requests finish; checkpoint and close the store.

use std::future::Future;
use std::sync::Arc;

use axum::http::HeaderValue;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use crate::config::Settings;
use crate::http::{self, AppState, metrics::HttpMetrics};
use crate::jobs::{Jobs, StartError, Store, StoreError};

/// Why the server could not start or stop cleanly.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Start(#[from] StartError),
    #[error("invalid CORS origin {0:?}")]
    CorsOrigin(String),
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
    let cors_origins = settings
        .cors_origins
        .iter()
        .map(|origin| {
            HeaderValue::from_str(origin).map_err(|_| ServeError::CorsOrigin(origin.clone()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let store = Store::open(&settings.data_dir).await?;
    let (jobs, dispatcher) = Jobs::start(store.clone(), settings.jobs.clone()).await?;
    let stop = CancellationToken::new();
    let state = AppState {
        jobs: Arc::clone(&jobs),
        metrics: Arc::new(HttpMetrics::default()),
        shutdown: stop.clone(),
        cors_origins,
        body_limit: settings.body_limit,
        retry_after_secs: settings.retry_after_secs,
        tokens: http::auth::ApiTokens::new(settings.api_tokens.iter().map(|t| t.0.as_str())),
        metrics_public: settings.metrics_public,
        limits: settings.limits,
        event_streams: Arc::new(tokio::sync::Semaphore::new(settings.max_event_streams)),
        max_event_streams: settings.max_event_streams,
    };
    info!(
        data_dir = %settings.data_dir.display(),
        workers = settings.jobs.workers,
        queue_capacity = settings.jobs.queue_capacity,
        api_tokens = state.tokens.len(),
        "gaswarm serving"
    );
    let server = {
        let stop = stop.clone();
        axum::serve(listener, http::app(state))
            .with_graceful_shutdown(async move { stop.cancelled().await })
    };
    let mut server = tokio::spawn(async move { server.await });
    let server_failed = tokio::select! {
        () = shutdown => None,
        ended = &mut server => Some(ended),
    };
    info!("shutting down");
    stop.cancel();
    jobs.shutdown(dispatcher, settings.shutdown_grace).await;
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
