//! The HTTP API: `app` builds the router; one file per resource; `error` holds the one
//! error-to-HTTP mapping; `views` turns stored jobs into their JSON. Handlers validate, call
//! `jobs::Jobs`, and answer JSON through `wire`; they never plan.

// Outside the crate, only the route table and the JSON decoder (with its error) are seen.
pub(crate) mod auth;
pub mod error;
pub(crate) mod events;
pub(crate) mod exports;
pub(crate) mod fields;
pub(crate) mod health;
pub(crate) mod jobs;
pub(crate) mod maps;
pub(crate) mod metrics;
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
pub const ROUTES: [(&str, &str); 18] = [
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
    ("POST", "/v1/fields/preview"),
    ("GET", "/"),
    ("GET", "/app.js"),
    ("GET", "/style.css"),
];

/// The router with its middleware: request ids (kept from `x-request-id` or made), a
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
