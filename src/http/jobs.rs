//! `/v1/jobs`: submit, list, look up and cancel jobs.

use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, HeaderName, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use tracing::info;

use sha2::{Digest, Sha256};

use super::auth::Client;
use super::error::{ApiError, ApiJson, ApiPath, ApiQuery};
use super::rate::Admitted;
use super::state::AppState;
use super::views::{job_summary_view, job_view};
use crate::jobs::{CancelOutcome, IdempotencyKey, JobId, JobStatus};
use crate::wire::{CreateJobRequest, JobListView};

/// The default and largest page size of `GET /v1/jobs`.
pub(crate) const DEFAULT_LIMIT: u32 = 20;
pub(crate) const MAX_LIMIT: u32 = 100;

/// Parses a job id path parameter.
///
/// # Errors
/// [`ApiError::InvalidRequest`] naming `id`.
pub(crate) fn job_id(text: &str) -> Result<JobId, ApiError> {
    JobId::parse(text).ok_or_else(|| ApiError::InvalidRequest {
        detail: format!(
            "id: {text:?} is not a job id (a UUID like 0190b6d2-9c4e-7a11-8f00-3c1d2e4f5a6b)"
        ),
        field: Some("id".to_owned()),
    })
}

fn not_found(id: JobId) -> ApiError {
    ApiError::NotFound {
        detail: format!("no job {id}"),
    }
}

/// The longest accepted `Idempotency-Key` (Stripe's limit).
pub(crate) const MAX_IDEMPOTENCY_KEY_CHARS: usize = 255;

/// Reads `Idempotency-Key`: a Structured-Field string (`"abc"`, as the draft says) or a
/// bare token (`abc`, as many clients send); 1 to 255 visible ASCII characters.
///
/// # Errors
/// [`ApiError::InvalidRequest`] naming `Idempotency-Key`.
pub(crate) fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let bad = |detail: &str| ApiError::InvalidRequest {
        detail: format!("Idempotency-Key: {detail}"),
        field: Some("Idempotency-Key".to_owned()),
    };
    let mut values = headers.get_all("idempotency-key").iter();
    let Some(value) = values.next() else {
        return Ok(None);
    };
    if values.next().is_some() {
        return Err(bad("send the header once"));
    }
    let text = value
        .to_str()
        .map_err(|_| bad("only visible ASCII characters are accepted"))?
        .trim();
    let key = match text.strip_prefix('"') {
        Some(quoted) => {
            let inner = quoted
                .strip_suffix('"')
                .ok_or_else(|| bad("a quoted key must end with a quote"))?;
            let mut key = String::new();
            let mut chars = inner.chars();
            while let Some(c) = chars.next() {
                match c {
                    '\\' => match chars.next() {
                        Some(escaped @ ('"' | '\\')) => key.push(escaped),
                        _ => return Err(bad("only \\\" and \\\\ may be escaped")),
                    },
                    '"' => return Err(bad("a quote inside the key must be escaped")),
                    c => key.push(c),
                }
            }
            key
        }
        None => text.to_owned(),
    };
    if key.is_empty() || key.len() > MAX_IDEMPOTENCY_KEY_CHARS {
        return Err(bad(&format!(
            "a key has 1 to {MAX_IDEMPOTENCY_KEY_CHARS} characters"
        )));
    }
    if !key.bytes().all(|b| (0x20..0x7f).contains(&b)) {
        return Err(bad("only visible ASCII characters are accepted"));
    }
    Ok(Some(key))
}

pub(crate) async fn create_job(
    State(state): State<AppState>,
    headers: HeaderMap,
    client: Client,
    _admitted: Admitted,
    ApiJson(request): ApiJson<CreateJobRequest>,
) -> Result<Response, ApiError> {
    let key = idempotency_key(&headers)?;
    // Validate now, so a bad mission is answered here and never queued. Parsing a large map
    // or rasterising a field takes milliseconds to a second: off the async threads.
    let limits = state.limits;
    let (request, input) = tokio::task::spawn_blocking(move || {
        let input = request.to_input().map_err(ApiError::InvalidMission)?;
        limits.check(&input).map_err(ApiError::InvalidMission)?;
        Ok::<_, ApiError>((request, input))
    })
    .await
    .map_err(|err| ApiError::Internal(format!("mission validation task: {err}")))??;
    if let Some(url) = &request.callback_url {
        state
            .webhooks
            .check_submission(url)
            .await
            .map_err(ApiError::InvalidMission)?;
    }
    // The fingerprint is of the request as parsed, so spacing and key order do not matter.
    let key = key.map(|key| IdempotencyKey {
        client: client.id.clone(),
        key,
        body_sha256: Sha256::digest(serde_json::to_vec(&request).expect("a request serialises"))
            .iter()
            .map(|byte| format!("{byte:02x}"))
            .collect(),
    });
    let request_id = headers
        .get("x-request-id")
        .and_then(|value| value.to_str().ok())
        .unwrap_or("")
        .to_owned();
    // A mission with a field is stored with its derived grid, georeference and starts.
    let stored = request.with_derived(&input);
    let submitted = state
        .jobs
        .submit(&stored, client.id.clone(), request_id, key)
        .await
        .map_err(|err| ApiError::from_submit(err, state.retry_after_secs))?;
    let record = submitted.record;
    let location = format!("/v1/jobs/{}", record.id);
    if submitted.replayed {
        // The same key and body again: the earlier job, as it is now; nothing new queued.
        info!(job_id = %record.id, "idempotent retry: the existing job");
        let progress = state
            .jobs
            .get(record.id, &client.scope())
            .await?
            .and_then(|(_, p)| p);
        let view = job_view(record, progress)?;
        return Ok((
            StatusCode::OK,
            [
                (header::LOCATION, location),
                (
                    HeaderName::from_static("idempotent-replayed"),
                    "true".to_owned(),
                ),
            ],
            Json(view),
        )
            .into_response());
    }
    info!(job_id = %record.id, "job accepted");
    let view = job_view(record, None)?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response())
}

pub(crate) async fn get_job(
    State(state): State<AppState>,
    client: Client,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let id = job_id(&id)?;
    let (record, progress) = state
        .jobs
        .get(id, &client.scope())
        .await?
        .ok_or_else(|| not_found(id))?;
    Ok(Json(job_view(record, progress)?).into_response())
}

pub(crate) async fn cancel_job(
    State(state): State<AppState>,
    client: Client,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let id = job_id(&id)?;
    let scope = client.scope();
    match state.jobs.cancel(id, &scope).await? {
        CancelOutcome::NotFound => Err(not_found(id)),
        CancelOutcome::Cancelled(record) => Ok(Json(job_view(record, None)?).into_response()),
        CancelOutcome::Stopping(record) => {
            let progress = state
                .jobs
                .get(id, &scope)
                .await?
                .and_then(|(_, progress)| progress);
            Ok((StatusCode::ACCEPTED, Json(job_view(record, progress)?)).into_response())
        }
        CancelOutcome::Finished(record) => Err(ApiError::JobFinished {
            detail: format!(
                "job {id} already {}; only queued or running jobs can be cancelled",
                record.status.as_str()
            ),
        }),
    }
}

/// The query of `GET /v1/jobs`; parsed by hand so each fault names its parameter.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ListParams {
    status: Option<String>,
    limit: Option<String>,
    cursor: Option<String>,
}

fn bad_param(field: &str, detail: String) -> ApiError {
    ApiError::InvalidRequest {
        detail: format!("{field}: {detail}"),
        field: Some(field.to_owned()),
    }
}

pub(crate) async fn list_jobs(
    State(state): State<AppState>,
    client: Client,
    ApiQuery(params): ApiQuery<ListParams>,
) -> Result<Json<JobListView>, ApiError> {
    let status = params
        .status
        .as_deref()
        .map(|text| {
            JobStatus::parse(text).ok_or_else(|| {
                bad_param(
                    "status",
                    format!("{text:?} is not one of queued, running, succeeded, failed, cancelled"),
                )
            })
        })
        .transpose()?;
    let limit = match params.limit.as_deref() {
        None => DEFAULT_LIMIT,
        Some(text) => text
            .parse::<u32>()
            .ok()
            .filter(|limit| (1..=MAX_LIMIT).contains(limit))
            .ok_or_else(|| {
                bad_param(
                    "limit",
                    format!("{text:?} is not a whole number from 1 to {MAX_LIMIT}"),
                )
            })?,
    };
    let before = params
        .cursor
        .as_deref()
        .map(|text| {
            JobId::from_cursor(text).ok_or_else(|| {
                bad_param(
                    "cursor",
                    format!("{text:?} is not a cursor from an earlier page"),
                )
            })
        })
        .transpose()?;
    // One more than asked tells whether a next page exists.
    let mut jobs = state
        .jobs
        .list(&client.scope(), status, before, limit + 1)
        .await?;
    let next_cursor = if jobs.len() > limit as usize {
        jobs.truncate(limit as usize);
        jobs.last().map(|(record, _)| record.id.cursor())
    } else {
        None
    };
    let items = jobs
        .into_iter()
        .map(|(record, progress)| job_summary_view(record, progress))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Json(JobListView { items, next_cursor }))
}
