//! `GET /metrics` in the Prometheus text format, and the middleware that times requests.
//!
//! The figures are kept here, per server, rather than in a process-wide recorder, so several
//! servers in one test process do not mix their counts.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderValue, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::state::AppState;
use crate::jobs::JobStatus;

/// Upper bounds of the latency histogram, in seconds.
const BUCKETS: [f64; 12] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5,
];

#[derive(Debug, Default)]
struct RouteStats {
    /// `counts[i]`: requests at most `BUCKETS[i]`; the last slot counts the rest.
    counts: [u64; BUCKETS.len() + 1],
    sum_seconds: f64,
    by_status: BTreeMap<u16, u64>,
}

#[derive(Debug)]
struct Rate {
    at: Instant,
    evaluations: u64,
    per_second: f64,
}

/// Request figures of one server.
#[derive(Debug)]
pub(crate) struct HttpMetrics {
    /// Keyed by (method, route template). A `std` mutex: short updates, never across an `.await`.
    routes: Mutex<BTreeMap<(String, String), RouteStats>>,
    rate: Mutex<Rate>,
}

impl Default for HttpMetrics {
    fn default() -> Self {
        HttpMetrics {
            routes: Mutex::new(BTreeMap::new()),
            rate: Mutex::new(Rate {
                at: Instant::now(),
                evaluations: 0,
                per_second: 0.0,
            }),
        }
    }
}

impl HttpMetrics {
    fn record(&self, method: String, route: String, status: u16, elapsed: Duration) {
        let seconds = elapsed.as_secs_f64();
        let mut routes = self.routes.lock().unwrap_or_else(|p| p.into_inner());
        let stats = routes.entry((method, route)).or_default();
        let slot = BUCKETS
            .iter()
            .position(|&bound| seconds <= bound)
            .unwrap_or(BUCKETS.len());
        stats.counts[slot] += 1;
        stats.sum_seconds += seconds;
        *stats.by_status.entry(status).or_default() += 1;
    }

    /// Evaluations per second since the previous scrape (at least a second ago; a quicker
    /// scrape repeats the last figure).
    fn evaluations_per_second(&self, evaluations: u64) -> f64 {
        let mut rate = self.rate.lock().unwrap_or_else(|p| p.into_inner());
        let elapsed = rate.at.elapsed().as_secs_f64();
        if elapsed >= 1.0 {
            rate.per_second = evaluations.saturating_sub(rate.evaluations) as f64 / elapsed;
            rate.at = Instant::now();
            rate.evaluations = evaluations;
        }
        rate.per_second
    }
}

/// The method as a label: one of the nine standard methods, or `other`, so that invented
/// methods cannot make one series each.
fn method_label(method: &Method) -> &'static str {
    match *method {
        Method::GET => "GET",
        Method::HEAD => "HEAD",
        Method::POST => "POST",
        Method::PUT => "PUT",
        Method::DELETE => "DELETE",
        Method::OPTIONS => "OPTIONS",
        Method::PATCH => "PATCH",
        Method::TRACE => "TRACE",
        Method::CONNECT => "CONNECT",
        _ => "other",
    }
}

/// Times every request, labelled by its route template (not its raw path, which would make
/// one series per job id) or `unmatched`, and its method label: every label is bounded, by
/// the route table, the nine methods and the status codes.
pub(crate) async fn track(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_owned(), |path| path.as_str().to_owned());
    let method = method_label(request.method()).to_owned();
    let started = Instant::now();
    let response = next.run(request).await;
    state
        .metrics
        .record(method, route, response.status().as_u16(), started.elapsed());
    response
}

pub(crate) async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    let counts = state.jobs.store().counts().await?;
    let queued = counts
        .iter()
        .find(|(status, _)| *status == JobStatus::Queued)
        .map_or(0, |(_, count)| *count);
    let jobs = &state.jobs;
    let mut out = String::new();
    out.push_str("# HELP gaswarm_jobs Jobs in the store, by status.\n# TYPE gaswarm_jobs gauge\n");
    for status in JobStatus::ALL {
        let count = counts
            .iter()
            .find(|(s, _)| *s == status)
            .map_or(0, |(_, count)| *count);
        let _ = writeln!(
            out,
            "gaswarm_jobs{{status=\"{}\"}} {count}",
            status.as_str()
        );
    }
    let gauges = [
        (
            "gaswarm_queue_depth",
            "Jobs waiting for a worker (queued in the store, on every replica).",
            queued as f64,
        ),
        (
            "gaswarm_queue_capacity",
            "Jobs that may wait for a worker.",
            jobs.config().queue_capacity as f64,
        ),
        (
            "gaswarm_workers",
            "Worker threads.",
            jobs.config().workers as f64,
        ),
        (
            "gaswarm_workers_busy",
            "Jobs being planned now.",
            jobs.running() as f64,
        ),
    ];
    for (name, help, value) in gauges {
        let _ = writeln!(
            out,
            "# HELP {name} {help}\n# TYPE {name} gauge\n{name} {value}"
        );
    }
    let evaluations = jobs.counters.evaluations.load(Ordering::Relaxed);
    let _ = writeln!(
        out,
        "# HELP gaswarm_evaluations_total Fitness evaluations of all jobs since start.\n\
         # TYPE gaswarm_evaluations_total counter\ngaswarm_evaluations_total {evaluations}"
    );
    let _ = writeln!(
        out,
        "# HELP gaswarm_evaluations_per_second Fitness evaluations per second since the previous scrape.\n\
         # TYPE gaswarm_evaluations_per_second gauge\ngaswarm_evaluations_per_second {:.3}",
        state.metrics.evaluations_per_second(evaluations)
    );
    out.push_str(
        "# HELP gaswarm_jobs_finished_total Jobs finished since start, by status.\n\
         # TYPE gaswarm_jobs_finished_total counter\n",
    );
    for status in JobStatus::ALL.into_iter().filter(|s| s.is_terminal()) {
        let _ = writeln!(
            out,
            "gaswarm_jobs_finished_total{{status=\"{}\"}} {}",
            status.as_str(),
            jobs.counters.finished(status)
        );
    }
    let routes = state
        .metrics
        .routes
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    out.push_str(
        "# HELP gaswarm_http_requests_total HTTP requests, by method, route and status.\n\
         # TYPE gaswarm_http_requests_total counter\n",
    );
    for ((method, route), stats) in routes.iter() {
        for (status, count) in &stats.by_status {
            let _ = writeln!(
                out,
                "gaswarm_http_requests_total{{method=\"{method}\",route=\"{route}\",status=\"{status}\"}} {count}"
            );
        }
    }
    out.push_str(
        "# HELP gaswarm_http_request_duration_seconds Time to the response head, by method and route.\n\
         # TYPE gaswarm_http_request_duration_seconds histogram\n",
    );
    for ((method, route), stats) in routes.iter() {
        let labels = format!("method=\"{method}\",route=\"{route}\"");
        let mut cumulative = 0;
        for (idx, bound) in BUCKETS.iter().enumerate() {
            cumulative += stats.counts[idx];
            let _ = writeln!(
                out,
                "gaswarm_http_request_duration_seconds_bucket{{{labels},le=\"{bound}\"}} {cumulative}"
            );
        }
        cumulative += stats.counts[BUCKETS.len()];
        let _ = writeln!(
            out,
            "gaswarm_http_request_duration_seconds_bucket{{{labels},le=\"+Inf\"}} {cumulative}\n\
             gaswarm_http_request_duration_seconds_sum{{{labels}}} {}\n\
             gaswarm_http_request_duration_seconds_count{{{labels}}} {cumulative}",
            stats.sum_seconds
        );
    }
    drop(routes);
    Ok((
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
        )],
        out,
    )
        .into_response())
}
