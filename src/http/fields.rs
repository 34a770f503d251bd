//! `POST /v1/fields/preview`: lays the grid over a field and answers it with the dropped
//! cells, the chosen rotation and the cell count, without planning.

use axum::Json;
use axum::extract::State;

use super::error::{ApiError, ApiJson};
use super::state::AppState;
use crate::wire::{FieldPreviewRequest, FieldPreviewView};

pub(crate) async fn preview(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<FieldPreviewRequest>,
) -> Result<Json<FieldPreviewView>, ApiError> {
    // Rasterising a large field takes a few tens of milliseconds: off the async threads.
    let limits = state.limits;
    let view = tokio::task::spawn_blocking(move || {
        let raster = request
            .field
            .rasterise(&request.launch, request.uavs)
            .map_err(ApiError::InvalidMission)?;
        limits
            .check_grid(&raster.grid, Some(raster.geo.cell_size_m()))
            .map_err(ApiError::InvalidMission)?;
        Ok::<_, ApiError>(FieldPreviewView::new(&raster))
    })
    .await
    .map_err(|err| ApiError::Internal(format!("field preview task: {err}")))??;
    Ok(Json(view))
}
