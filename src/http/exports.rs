//! `GET /v1/jobs/{id}/plan.geojson`, `.../uavs/{uav}/mission.plan`,
//! `.../uavs/{uav}/mission.waypoints`, `.../plan.svg`, `.../plan.kml` and `.../missions.zip`:
//! a job's plan in the formats that ground stations and dashboards load, made from the stored
//! request and result by [`crate::export`].
//!
//! A job without a plan (queued, running, failed) answers 409; the geographic exports of a
//! job submitted without `geo` answer 409 saying `geo` is needed; an unknown UAV answers 404.

use axum::extract::State;
use axum::http::{Method, header};
use axum::response::{IntoResponse, Response};

use super::auth::Client;
use super::error::{ApiError, ApiPath};
use super::jobs::job_id;
use super::state::AppState;
use crate::export::mission::FlownPlan;
use crate::export::{self, bundle, geojson, kml, qgc, svg, wpl};
use crate::flight::Flight;
use crate::geo::GeoRef;
use crate::jobs::JobId;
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

async fn stored(state: &AppState, client: &Client, id: &str) -> Result<Stored, ApiError> {
    let id = job_id(id)?;
    let (record, _) =
        state
            .jobs
            .get(id, &client.scope())
            .await?
            .ok_or_else(|| ApiError::NotFound {
                detail: format!("no job {id}"),
            })?;
    let Some(result) = record.result.as_deref() else {
        return Err(ApiError::NoPlan {
            detail: format!(
                "job {id} is {} and has no plan to export; exports are made once it has succeeded (or was cancelled after it ran)",
                record.status.as_str()
            ),
        });
    };
    let corrupt = |what: &str, err: &dyn std::fmt::Display| {
        ApiError::Internal(format!("the stored {what} of job {id}: {err}"))
    };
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

/// Makes the document off the async threads (a large map makes a large SVG) and answers it
/// with its content type and a file name.
/// How long an export waits for a free rendering slot before it answers 503.
const EXPORT_WAIT: std::time::Duration = std::time::Duration::from_secs(30);

/// Renders an export on the blocking pool, at most `export_slots` at once (a large plan's
/// picture takes memory in proportion to its grid), and answers `HEAD` from the headers
/// alone, without rendering.
async fn document(
    state: &AppState,
    method: &Method,
    stored: Stored,
    content_type: &'static str,
    disposition: &'static str,
    file_name: String,
    make: impl FnOnce(&Stored) -> Result<Vec<u8>, export::ExportError> + Send + 'static,
) -> Result<Response, ApiError> {
    let headers = [
        (header::CONTENT_TYPE, content_type.to_owned()),
        (
            header::CONTENT_DISPOSITION,
            format!("{disposition}; filename=\"{file_name}\""),
        ),
    ];
    if method == Method::HEAD {
        return Ok(headers.into_response());
    }
    let slot = tokio::time::timeout(
        EXPORT_WAIT,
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
    let body = tokio::task::spawn_blocking(move || {
        let _slot = slot;
        make(&stored)
    })
    .await
    .map_err(|err| ApiError::Internal(format!("export task: {err}")))??;
    Ok((headers, body).into_response())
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
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(stored.id, export::write::GEOJSON_FILE);
    document(
        &state,
        &method,
        stored,
        export::GEOJSON_CONTENT_TYPE,
        "attachment",
        name,
        |s| geojson::feature_collection(&s.flown(&s.id.to_string())).map(String::into_bytes),
    )
    .await
}

pub(crate) async fn mission_plan(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath((id, uav)): ApiPath<(String, String)>,
) -> Result<Response, ApiError> {
    let uav = uav_param(&uav)?;
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(stored.id, &export::write::plan_file(&stored.flight, uav));
    document(
        &state,
        &method,
        stored,
        export::QGC_PLAN_CONTENT_TYPE,
        "attachment",
        name,
        move |s| qgc::mission_plan(&s.flown(&s.id.to_string()), uav).map(String::into_bytes),
    )
    .await
}

pub(crate) async fn mission_waypoints(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath((id, uav)): ApiPath<(String, String)>,
) -> Result<Response, ApiError> {
    let uav = uav_param(&uav)?;
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(
        stored.id,
        &export::write::waypoints_file(&stored.flight, uav),
    );
    document(
        &state,
        &method,
        stored,
        export::WPL_CONTENT_TYPE,
        "attachment",
        name,
        move |s| wpl::waypoints(&s.flown(&s.id.to_string()), uav).map(String::into_bytes),
    )
    .await
}

pub(crate) async fn plan_svg(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(stored.id, export::write::SVG_FILE);
    // Inline: a browser shows the picture rather than saving it.
    document(
        &state,
        &method,
        stored,
        export::SVG_CONTENT_TYPE,
        "inline",
        name,
        |s| svg::plan_svg(&s.plan, &s.grid, s.geo.as_ref()).map(String::into_bytes),
    )
    .await
}

pub(crate) async fn plan_kml(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(stored.id, export::write::KML_FILE);
    document(
        &state,
        &method,
        stored,
        kml::KML_CONTENT_TYPE,
        "attachment",
        name,
        |s| kml::plan_kml(&s.flown(&s.id.to_string())).map(String::into_bytes),
    )
    .await
}

pub(crate) async fn missions_zip(
    State(state): State<AppState>,
    client: Client,
    method: Method,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let stored = stored(&state, &client, &id).await?;
    let name = file_name(stored.id, bundle::MISSIONS_ZIP_FILE);
    document(
        &state,
        &method,
        stored,
        bundle::ZIP_CONTENT_TYPE,
        "attachment",
        name,
        |s| bundle::missions_zip(&s.flown(&s.id.to_string())),
    )
    .await
}
