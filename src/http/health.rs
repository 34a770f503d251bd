//! `GET /healthz` (the process answers) and `GET /readyz` (the store answers, the pool is up
//! and the server is not shutting down).

use axum::Json;
use axum::extract::State;
use serde_json::{Value, json};

use super::error::ApiError;
use super::state::AppState;

pub(crate) async fn healthz() -> Json<Value> {
    Json(json!({ "status": "ok" }))
}

pub(crate) async fn readyz(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    if !state.jobs.accepting() || state.shutdown.is_cancelled() {
        return Err(ApiError::NotReady {
            detail: "the server is shutting down".to_owned(),
        });
    }
    state
        .jobs
        .store()
        .ping()
        .await
        .map_err(|err| ApiError::NotReady {
            detail: format!("the store does not answer: {err}"),
        })?;
    Ok(Json(json!({
        "status": "ready",
        "workers": state.jobs.config().workers,
        "parallel_jobs": state.jobs.parallel_jobs(),
        "queue_depth": state.jobs.queue_depth(),
        "queue_capacity": state.jobs.config().queue_capacity,
    })))
}
