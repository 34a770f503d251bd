//! `GET /v1/jobs/{id}/plan.geojson`, `.../uavs/{uav}/mission.plan`,
//! `.../uavs/{uav}/mission.waypoints`, `.../plan.svg`, `.../plan.kml` and `.../missions.zip`:
//! a job's plan in the formats that ground stations and dashboards load, made from the stored
//! request and result by [`crate::export`].
//!
//! A job without a plan (queued, running, failed) answers 409; the geographic exports of a
//! job submitted without `geo` answer 409 saying `geo` is needed; an unknown UAV answers 404.

use axum::body::Body;
use axum::extract::State;
use axum::http::{Method, header};
use axum::response::{IntoResponse, Response};
use tokio_util::io::ReaderStream;

use super::auth::Client;
use super::error::{ApiError, ApiPath};
use super::export_cache::{ExportKey, Headers, Lookup};
use super::jobs::job_id;
use super::state::AppState;
use crate::export::mission::FlownPlan;
use crate::export::{self, bundle, geojson, kml, qgc, svg, wpl};
use crate::flight::Flight;
use crate::geo::GeoRef;
use crate::jobs::{JobId, JobRecord, now_ms};
use crate::plan::Grid;
use crate::wire::{CreateJobRequest, PlanView};

/// What every export is made from: the job's stored plan, its map and its georeference.
struct Stored {
    id: JobId,
    plan: PlanView,
    grid: Grid,
    geo: Option<GeoRef>,
    flight: Flight,
    label: Option<String>,
}

impl Stored {
    fn flown<'a>(&'a self, job: &'a str) -> FlownPlan<'a> {
        FlownPlan {
            plan: &self.plan,
            grid: &self.grid,
            geo: self.geo.as_ref(),
            flight: &self.flight,
            job: Some(job),
            label: self.label.as_deref(),
        }
    }
}

/// A job's row, read once an export is not kept: a job that has a plan, in `client`'s scope.
async fn record(state: &AppState, client: &Client, id: JobId) -> Result<JobRecord, ApiError> {
    let (record, _) = state
        .jobs
        .get(id, &client.scope())
        .await?
        .ok_or_else(|| not_found(id))?;
    if record.result.is_none() {
        return Err(ApiError::NoPlan {
            detail: format!(
                "job {id} is {} and has no plan to export; exports are made once it has succeeded (or was cancelled after it ran)",
                record.status.as_str()
            ),
        });
    }
    Ok(record)
}

fn not_found(id: JobId) -> ApiError {
    ApiError::NotFound {
        detail: format!("no job {id}"),
    }
}

/// Parses what the exports are made from. Blocking (a large plan is megabytes of JSON).
fn stored(record: &JobRecord) -> Result<Stored, ApiError> {
    let id = record.id;
    let corrupt = |what: &str, err: &dyn std::fmt::Display| {
        ApiError::Internal(format!("the stored {what} of job {id}: {err}"))
    };
    let result = record.result.as_deref().unwrap_or_default();
    let plan: PlanView = serde_json::from_str(result).map_err(|err| corrupt("plan", &err))?;
    let request: CreateJobRequest =
        serde_json::from_str(&record.request).map_err(|err| corrupt("request", &err))?;
    let grid = request.map.grid().map_err(|err| corrupt("map", &err))?;
    let (flight, geo) = request.flown().map_err(|err| corrupt("flight", &err))?;
    Ok(Stored {
        id,
        plan,
        grid,
        geo,
        flight,
        label: request.label,
    })
}

fn uav_param(text: &str) -> Result<usize, ApiError> {
    text.parse().map_err(|_| ApiError::InvalidRequest {
        detail: format!("uav: {text:?} is not a UAV number (0, 1, ... as in the plan JSON)"),
        field: Some("uav".to_owned()),
    })
}

/// How long an export waits for a free rendering slot before it answers 503.
const EXPORT_WAIT: std::time::Duration = std::time::Duration::from_secs(30);

/// One export: how it is named, served and made.
struct Export<N, M> {
    /// Its route below the job (`plan.svg`, `uavs/3/mission.plan`): the cache's key.
    route: String,
    content_type: &'static str,
    /// `inline` or `attachment`.
    disposition: &'static str,
    /// The file name, from what the export is made of.
    file_name: N,
    make: M,
}

/// Answers an export: from the cache when it is kept (no store read, no render); else, in
/// the export's turn (so concurrent requests wait for one render) and under an export slot
/// (at most as many renders at once as workers), reads the job, renders on the blocking
/// pool, keeps the result when the job is finished, and streams it. `HEAD` never renders:
/// a kept export answers with its length, another with its headers alone.
async fn document<N, M>(
    state: &AppState,
    client: &Client,
    method: &Method,
    id: &str,
    export: Export<N, M>,
) -> Result<Response, ApiError>
where
    N: FnOnce(&Stored) -> String + Send + 'static,
    M: FnOnce(&Stored) -> Result<Vec<u8>, export::ExportError> + Send + 'static,
{
    let deadline = tokio::time::Instant::now() + EXPORT_WAIT;
    let id = job_id(id)?;
    let key = ExportKey {
        job: id,
        export: export.route.clone(),
    };
    let scope = client.scope();
    let cache = &state.export_cache;
    let lookup = cache.lookup(&key, &scope, now_ms()).await;
    if let Some(answer) = kept(lookup, method, id)? {
        return Ok(answer);
    }
    let _turn = cache.turn(&key).await;
    let lookup = cache.lookup(&key, &scope, now_ms()).await;
    if let Some(answer) = kept(lookup, method, id)? {
        return Ok(answer);
    }
    let slot = tokio::time::timeout_at(
        deadline,
        std::sync::Arc::clone(&state.export_slots).acquire_owned(),
    )
    .await
    .map_err(|_| ApiError::Busy {
        detail: format!(
            "every export slot has been busy for {} s; retry later",
            EXPORT_WAIT.as_secs()
        ),
        retry_after: state.retry_after_secs,
    })?
    .map_err(|_| ApiError::ShuttingDown)?;
    let record = record(state, client, id).await?;
    let cache = std::sync::Arc::clone(cache);
    let head = method == Method::HEAD;
    let made = tokio::task::spawn_blocking(move || {
        let _slot = slot;
        let stored = stored(&record)?;
        let headers = Headers {
            content_type: export.content_type,
            disposition: format!(
                "{}; filename=\"{}\"",
                export.disposition,
                (export.file_name)(&stored)
            ),
        };
        if head {
            return Ok::<_, ApiError>(Made::Head(headers));
        }
        let body = (export.make)(&stored)?;
        drop(stored);
        // A finished job's export never changes: keep it. One still running (a plan
        // served early) is rendered each time.
        let finished = record.finished_at.filter(|_| record.status.is_terminal());
        if let Some(finished_at) = finished
            && let Some(file) =
                cache.keep(&key, &record.client, finished_at, headers.clone(), &body)
        {
            let len = body.len() as u64;
            return Ok(Made::Kept(file, len, headers));
        }
        Ok(Made::Body(body, headers))
    })
    .await
    .map_err(|err| ApiError::Internal(format!("export task: {err}")))??;
    Ok(match made {
        Made::Head(headers) => header_lines(&headers).into_response(),
        Made::Kept(file, len, headers) => streamed(tokio::fs::File::from_std(file), len, &headers),
        Made::Body(body, headers) => (header_lines(&headers), body).into_response(),
    })
}

/// What a render gave.
enum Made {
    Head(Headers),
    Kept(std::fs::File, u64, Headers),
    Body(Vec<u8>, Headers),
}

/// The answer from a kept export, if it is kept.
fn kept(lookup: Lookup, method: &Method, id: JobId) -> Result<Option<Response>, ApiError> {
    match lookup {
        Lookup::Miss => Ok(None),
        Lookup::Foreign => Err(not_found(id)),
        Lookup::Hit { file, len, headers } => Ok(Some(if method == Method::HEAD {
            (
                header_lines(&headers),
                [(header::CONTENT_LENGTH, len.to_string())],
            )
                .into_response()
        } else {
            streamed(file, len, &headers)
        })),
    }
}

fn header_lines(headers: &Headers) -> [(header::HeaderName, String); 2] {
    [
        (header::CONTENT_TYPE, headers.content_type.to_owned()),
        (header::CONTENT_DISPOSITION, headers.disposition.clone()),
    ]
}

/// A file streamed in 64 KiB reads: an answer of any size holds one buffer.
fn streamed(file: tokio::fs::File, len: u64, headers: &Headers) -> Response {
    let body = Body::from_stream(ReaderStream::with_capacity(file, 64 * 1024));
    (
        header_lines(headers),
        [(header::CONTENT_LENGTH, len.to_string())],
        body,
    )
        .into_response()
}

/// `gaswarm-<job id>-<name>`: unique per job, and says where the file came from.
fn file_name(id: JobId, name: &str) -> String {
    format!("gaswarm-{id}-{name}")
}

pub(crate) async fn plan_geojson(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let export = Export {
        route: "plan.geojson".to_owned(),
        content_type: export::GEOJSON_CONTENT_TYPE,
        disposition: "attachment",
        file_name: |s: &Stored| file_name(s.id, export::write::GEOJSON_FILE),
        make: |s: &Stored| {
            geojson::feature_collection(&s.flown(&s.id.to_string())).map(String::into_bytes)
        },
    };
    document(&state, &client, &method, &id, export).await
}

pub(crate) async fn mission_plan(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath((id, uav)): ApiPath<(String, String)>,
) -> Result<Response, ApiError> {
    let uav = uav_param(&uav)?;
    let export = Export {
        route: format!("uavs/{uav}/mission.plan"),
        content_type: export::QGC_PLAN_CONTENT_TYPE,
        disposition: "attachment",
        file_name: move |s: &Stored| file_name(s.id, &export::write::plan_file(&s.flight, uav)),
        make: move |s: &Stored| {
            qgc::mission_plan(&s.flown(&s.id.to_string()), uav).map(String::into_bytes)
        },
    };
    document(&state, &client, &method, &id, export).await
}

pub(crate) async fn mission_waypoints(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath((id, uav)): ApiPath<(String, String)>,
) -> Result<Response, ApiError> {
    let uav = uav_param(&uav)?;
    let export = Export {
        route: format!("uavs/{uav}/mission.waypoints"),
        content_type: export::WPL_CONTENT_TYPE,
        disposition: "attachment",
        file_name: move |s: &Stored| {
            file_name(s.id, &export::write::waypoints_file(&s.flight, uav))
        },
        make: move |s: &Stored| {
            wpl::waypoints(&s.flown(&s.id.to_string()), uav).map(String::into_bytes)
        },
    };
    document(&state, &client, &method, &id, export).await
}

// Inline: a browser shows the picture rather than saving it.
pub(crate) async fn plan_svg(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let max_detailed_cells = state.max_svg_detail_cells;
    let export = Export {
        route: "plan.svg".to_owned(),
        content_type: export::SVG_CONTENT_TYPE,
        disposition: "inline",
        file_name: |s: &Stored| file_name(s.id, export::write::SVG_FILE),
        make: move |s: &Stored| {
            svg::plan_svg(&s.plan, &s.grid, s.geo.as_ref(), max_detailed_cells)
                .map(String::into_bytes)
        },
    };
    document(&state, &client, &method, &id, export).await
}

pub(crate) async fn plan_kml(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let export = Export {
        route: "plan.kml".to_owned(),
        content_type: kml::KML_CONTENT_TYPE,
        disposition: "attachment",
        file_name: |s: &Stored| file_name(s.id, export::write::KML_FILE),
        make: |s: &Stored| kml::plan_kml(&s.flown(&s.id.to_string())).map(String::into_bytes),
    };
    document(&state, &client, &method, &id, export).await
}

pub(crate) async fn missions_zip(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let export = Export {
        route: "missions.zip".to_owned(),
        content_type: bundle::ZIP_CONTENT_TYPE,
        disposition: "attachment",
        file_name: |s: &Stored| file_name(s.id, bundle::MISSIONS_ZIP_FILE),
        make: |s: &Stored| bundle::missions_zip(&s.flown(&s.id.to_string())),
    };
    document(&state, &client, &method, &id, export).await
}
