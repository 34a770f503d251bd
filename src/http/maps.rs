//! `GET /v1/maps` and `GET /v1/maps/{name}`: the built-in maps.

use axum::Json;

use super::error::{ApiError, ApiPath};
use crate::maps::{BUILTIN, builtin};
use crate::wire::{MapListView, MapView};

pub(crate) async fn list_maps() -> Result<Json<MapListView>, ApiError> {
    let items = BUILTIN
        .iter()
        .map(|map| MapView::new(map).map(MapView::summary))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|err| ApiError::Internal(format!("a built-in map does not parse: {err}")))?;
    Ok(Json(MapListView { items }))
}

pub(crate) async fn get_map(ApiPath(name): ApiPath<String>) -> Result<Json<MapView>, ApiError> {
    let map = builtin(&name).ok_or_else(|| ApiError::NotFound {
        detail: format!(
            "no built-in map {name:?}; choose one of {}",
            BUILTIN
                .iter()
                .map(|m| m.name)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })?;
    let view = MapView::new(&map)
        .map_err(|err| ApiError::Internal(format!("a built-in map does not parse: {err}")))?;
    Ok(Json(view))
}
