//! `GET /`, `/app.js` and `/style.css`: the built-in mission page for the dashboard operator.
//!
//! Plain HTML, JavaScript and CSS compiled into the binary with `include_str!`, so the page
//! works offline and needs no build step. It uses only the public API: the maps, a job's
//! submission, its event stream (read with `fetch`, so it can send a bearer token), cancel,
//! and the exports.

use axum::http::header;
use axum::response::{IntoResponse, Response};

const INDEX_HTML: &str = include_str!("web/index.html");
const APP_JS: &str = include_str!("web/app.js");
const STYLE_CSS: &str = include_str!("web/style.css");

/// Everything the page loads comes from this server; the plan picture is inline SVG and the
/// downloads are `blob:` URLs.
const CSP: &str = "default-src 'self'; img-src 'self' data: blob:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CONTENT_SECURITY_POLICY, CSP),
            (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            // Small, and changes with the binary: revalidate rather than serve a stale page.
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

pub(crate) async fn index() -> Response {
    asset("text/html; charset=utf-8", INDEX_HTML)
}

pub(crate) async fn app_js() -> Response {
    asset("text/javascript; charset=utf-8", APP_JS)
}

pub(crate) async fn style_css() -> Response {
    asset("text/css; charset=utf-8", STYLE_CSS)
}
