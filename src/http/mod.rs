//! The HTTP API: `app` builds the router; one file per resource; `error` holds the one
//! error-to-HTTP mapping; `views` turns stored jobs into their JSON. Handlers validate, call
//! `jobs::Jobs`, and answer JSON through `wire`; they never plan.

// Outside the crate, only the route table and the JSON decoder (with its error) are seen.
pub(crate) mod auth;
pub mod error;
pub(crate) mod events;
pub(crate) mod export_cache;
pub(crate) mod exports;
pub(crate) mod fields;
pub(crate) mod health;
pub(crate) mod jobs;
pub(crate) mod maps;
pub(crate) mod metrics;
pub(crate) mod rate;
pub(crate) mod state;
pub(crate) mod views;
pub(crate) mod web;

use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderName, Method, Request, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tower::ServiceBuilder;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::sensitive_headers::SetSensitiveRequestHeadersLayer;
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::{Level, Span, info_span};

pub use error::ApiError;
pub(crate) use state::AppState;

/// Every route as (method, path template), as `openapi.yaml` must list them; a test checks
/// both ways.
pub const ROUTES: [(&str, &str); 20] = [
    ("POST", "/v1/jobs"),
    ("GET", "/v1/jobs"),
    ("GET", "/v1/jobs/{id}"),
    ("POST", "/v1/jobs/{id}/cancel"),
    ("GET", "/v1/jobs/{id}/events"),
    ("GET", "/v1/maps"),
    ("GET", "/v1/maps/{name}"),
    ("GET", "/healthz"),
    ("GET", "/readyz"),
    ("GET", "/metrics"),
    ("GET", "/v1/jobs/{id}/plan.geojson"),
    ("GET", "/v1/jobs/{id}/uavs/{uav}/mission.plan"),
    ("GET", "/v1/jobs/{id}/uavs/{uav}/mission.waypoints"),
    ("GET", "/v1/jobs/{id}/plan.svg"),
    ("GET", "/v1/jobs/{id}/plan.kml"),
    ("GET", "/v1/jobs/{id}/missions.zip"),
    ("POST", "/v1/fields/preview"),
    ("GET", "/"),
    ("GET", "/app.js"),
    ("GET", "/style.css"),
];

/// The router with its middleware: request ids (kept from a safe `x-request-id` or made), a
/// tracing span per request carrying that id, panics answered as 500 problems, request
/// timing, the body limit, and CORS when origins are configured.
pub(crate) fn app(state: AppState) -> Router {
    let mut router = Router::new()
        .route("/v1/jobs", post(jobs::create_job).get(jobs::list_jobs))
        .route("/v1/jobs/{id}", get(jobs::get_job))
        .route("/v1/jobs/{id}/cancel", post(jobs::cancel_job))
        .route("/v1/jobs/{id}/events", get(events::job_events))
        .route("/v1/maps", get(maps::list_maps))
        .route("/v1/maps/{name}", get(maps::get_map))
        .route("/healthz", get(health::healthz))
        .route("/readyz", get(health::readyz))
        .route("/metrics", get(metrics::metrics))
        .route("/v1/jobs/{id}/plan.geojson", get(exports::plan_geojson))
        .route(
            "/v1/jobs/{id}/uavs/{uav}/mission.plan",
            get(exports::mission_plan),
        )
        .route(
            "/v1/jobs/{id}/uavs/{uav}/mission.waypoints",
            get(exports::mission_waypoints),
        )
        .route("/v1/jobs/{id}/plan.svg", get(exports::plan_svg))
        .route("/v1/jobs/{id}/plan.kml", get(exports::plan_kml))
        .route("/v1/jobs/{id}/missions.zip", get(exports::missions_zip))
        .route("/v1/fields/preview", post(fields::preview))
        .route("/", get(web::index))
        .route("/app.js", get(web::app_js))
        .route("/style.css", get(web::style_css))
        .fallback(no_route)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            metrics::track,
        ))
        .layer(DefaultBodyLimit::max(state.body_limit))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            refuse_declared_large_body,
        ));
    if !state.cors_origins.is_empty() {
        router = router.layer(
            CorsLayer::new()
                .allow_origin(AllowOrigin::list(state.cors_origins.clone()))
                .allow_methods([Method::GET, Method::POST])
                .allow_headers([
                    header::CONTENT_TYPE,
                    header::AUTHORIZATION,
                    HeaderName::from_static("idempotency-key"),
                    HeaderName::from_static("last-event-id"),
                    HeaderName::from_static("x-request-id"),
                ])
                .expose_headers([
                    header::LOCATION,
                    header::WWW_AUTHENTICATE,
                    header::RETRY_AFTER,
                    HeaderName::from_static("x-request-id"),
                ])
                .max_age(Duration::from_secs(600)),
        );
    }
    router
        .layer(
            ServiceBuilder::new()
                .layer(SetSensitiveRequestHeadersLayer::new([
                    header::AUTHORIZATION,
                ]))
                .map_request(drop_unsafe_request_id)
                .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
                .layer(
                    TraceLayer::new_for_http()
                        .make_span_with(request_span)
                        .on_response(DefaultOnResponse::new().level(Level::INFO))
                        // `ApiError` logs a real 5xx once, with its cause; expected 503s
                        // (a full queue) are no errors at all.
                        .on_failure(DefaultOnFailure::new().level(Level::DEBUG)),
                )
                .layer(PropagateRequestIdLayer::x_request_id())
                .layer(CatchPanicLayer::custom(panic_response)),
        )
        .with_state(state)
}

/// The most bytes of a refused body read (and dropped) so the client sees the 413.
const DRAIN_BYTES: u64 = 4 * 1024 * 1024;

/// Answers 413 from the head alone when `Content-Length` is past the limit: before any
/// `100 Continue`, so a client that asked first sends nothing. A client that sends the whole
/// body before it reads (as many do) would meet a closed socket and never see the answer, so
/// up to [`DRAIN_BYTES`] of the body are read and dropped beside the answer, within the body
/// deadline, as a server's lingering close does. A chunked body is wrapped in
/// [`DrainOnDrop`], so the same holds when it runs past the limit.
async fn refuse_declared_large_body(
    axum::extract::State(state): axum::extract::State<AppState>,
    request: Request<Body>,
    next: axum::middleware::Next,
) -> Response {
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|value| value.to_str().ok())
        .and_then(|value| value.parse::<u64>().ok());
    let limit = state.body_limit as u64;
    let Some(declared) = declared.filter(|&declared| declared > limit) else {
        // A body the handler does not read to its end (a chunked body past the limit, or one
        // refused before it is read) is drained the same way once the handler drops it.
        let chunked = request.headers().contains_key(header::TRANSFER_ENCODING);
        if !chunked {
            return next.run(request).await;
        }
        let (parts, body) = request.into_parts();
        let body = Body::from_stream(DrainOnDrop {
            inner: Some(body.into_data_stream()),
            ended: false,
        });
        return next.run(Request::from_parts(parts, body)).await;
    };
    let asked_first = request.headers().contains_key(header::EXPECT);
    if !asked_first && declared <= limit.saturating_add(DRAIN_BYTES) {
        let mut body = request.into_body().into_data_stream();
        tokio::spawn(async move {
            use futures_util::StreamExt as _;
            while let Some(Ok(_)) = body.next().await {}
        });
    }
    ApiError::BodyTooLarge.into_response()
}

/// A chunked request body that, when dropped before its end, reads and drops up to
/// [`DRAIN_BYTES`] more of it in a task of its own (within the body deadline), so a client
/// that sends its whole body before it reads sees the answer rather than a reset connection.
struct DrainOnDrop {
    inner: Option<axum::body::BodyDataStream>,
    ended: bool,
}

impl futures_util::Stream for DrainOnDrop {
    type Item = Result<axum::body::Bytes, axum::Error>;

    fn poll_next(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Self::Item>> {
        let Some(inner) = self.inner.as_mut() else {
            return std::task::Poll::Ready(None);
        };
        let polled = std::pin::Pin::new(inner).poll_next(cx);
        if matches!(polled, std::task::Poll::Ready(None | Some(Err(_)))) {
            self.ended = true;
        }
        polled
    }
}

impl Drop for DrainOnDrop {
    fn drop(&mut self) {
        let (Some(mut body), false) = (self.inner.take(), self.ended) else {
            return;
        };
        let Ok(runtime) = tokio::runtime::Handle::try_current() else {
            return;
        };
        runtime.spawn(async move {
            use futures_util::StreamExt as _;
            let mut read = 0u64;
            while let Some(Ok(chunk)) = body.next().await {
                read += chunk.len() as u64;
                if read > DRAIN_BYTES {
                    break;
                }
            }
        });
    }
}

/// The longest `x-request-id` kept as sent.
const MAX_REQUEST_ID_LEN: usize = 64;

/// Whether a client's request id is kept: 1 to 64 of `A-Z a-z 0-9 . _ -`, so that it can
/// neither bloat every log line of its request nor forge a log field.
fn is_safe_request_id(id: &[u8]) -> bool {
    (1..=MAX_REQUEST_ID_LEN).contains(&id.len())
        && id
            .iter()
            .all(|&b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
}

/// Removes an `x-request-id` that is not safe (or sent twice), so a fresh one is made.
fn drop_unsafe_request_id(mut request: Request<Body>) -> Request<Body> {
    let headers = request.headers_mut();
    let mut ids = headers.get_all("x-request-id").iter();
    let keep = match (ids.next(), ids.next()) {
        (Some(id), None) => is_safe_request_id(id.as_bytes()),
        _ => false,
    };
    if !keep {
        headers.remove("x-request-id");
    }
    request
}

fn request_span(request: &Request<Body>) -> Span {
    let request_id = request
        .headers()
        .get("x-request-id")
        .and_then(|value| value.to_str().ok())
        .unwrap_or("-");
    info_span!(
        "request",
        request_id = %request_id,
        method = %request.method(),
        path = %request.uri().path(),
    )
}

fn panic_response(_panic: Box<dyn std::any::Any + Send + 'static>) -> Response {
    ApiError::Internal("a handler panicked".to_owned()).into_response()
}

async fn no_route(uri: Uri) -> ApiError {
    ApiError::NoRoute {
        path: uri.path().to_owned(),
    }
}

async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

#[cfg(test)]
mod tests {
    use super::is_safe_request_id;

    #[test]
    fn only_short_plain_request_ids_are_kept() {
        for kept in ["a", "ground-station-42", "0198.abc_DEF-9", &"x".repeat(64)] {
            assert!(is_safe_request_id(kept.as_bytes()), "{kept:?}");
        }
        let long = "x".repeat(65);
        for made in ["", &long, "a b", "id\"x", "a=b", "a\nb", "é", "a/b", "a:b"] {
            assert!(!is_safe_request_id(made.as_bytes()), "{made:?}");
        }
    }
}
