//! What every handler shares.

use std::sync::Arc;

use axum::http::HeaderValue;
use tokio_util::sync::CancellationToken;

use super::metrics::HttpMetrics;
use crate::jobs::Jobs;

#[derive(Clone)]
pub(crate) struct AppState {
    pub jobs: Arc<Jobs>,
    pub metrics: Arc<HttpMetrics>,
    /// Cancelled when the server begins to shut down; event streams end on it.
    pub shutdown: CancellationToken,
    /// Origins allowed by CORS; empty turns CORS off.
    pub cors_origins: Vec<HeaderValue>,
    pub body_limit: usize,
    /// The `Retry-After` of a full queue, in seconds.
    pub retry_after_secs: u64,
    /// Bearer tokens; empty leaves the API open.
    pub tokens: super::auth::ApiTokens,
    /// `/metrics` needs no token even when tokens are set.
    pub metrics_public: bool,
    /// The work limits checked before a job is queued.
    pub limits: crate::wire::Limits,
    /// One permit per open event stream.
    pub event_streams: Arc<tokio::sync::Semaphore>,
    /// The most event streams open at once (the semaphore's size).
    pub max_event_streams: usize,
    /// One permit per export being rendered (a picture of a large plan takes memory).
    pub export_slots: Arc<tokio::sync::Semaphore>,
    /// The rendered exports of finished jobs.
    pub export_cache: Arc<super::export_cache::ExportCache>,
    /// Maps of more cells than this get a simplified `plan.svg`.
    pub max_svg_detail_cells: usize,
    /// `--max-submissions-per-minute`; `None`: no limit.
    pub submission_rate: Option<Arc<super::rate::SubmissionRate>>,
    /// The event streams each client holds open.
    pub client_streams: Arc<super::events::ClientStreams>,
    /// What a `callback_url` is checked against.
    pub webhooks: Arc<crate::webhook::WebhookConfig>,
}
