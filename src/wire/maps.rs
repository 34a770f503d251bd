//! The built-in maps' JSON: `GET /v1/maps` and `GET /v1/maps/{name}`.

use serde::{Deserialize, Serialize};

/// `GET /v1/maps`: one built-in map.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct MapSummaryView {
    pub name: String,
    pub height: usize,
    pub width: usize,
    pub free_cells: usize,
    pub description: String,
}

/// `GET /v1/maps/{name}`: a built-in map with its rows.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct MapView {
    pub name: String,
    pub height: usize,
    pub width: usize,
    pub free_cells: usize,
    pub description: String,
    pub rows: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct MapListView {
    pub items: Vec<MapSummaryView>,
}

impl MapView {
    /// The view of a built-in map.
    ///
    /// # Errors
    /// Never for the shipped maps (a test parses them all).
    pub(crate) fn new(map: &crate::maps::BuiltinMap) -> Result<MapView, crate::plan::ParseError> {
        let grid = map.grid()?;
        Ok(MapView {
            name: map.name.to_owned(),
            height: grid.height(),
            width: grid.width(),
            free_cells: grid.n_free(),
            description: map.description(),
            rows: grid.rows(),
        })
    }

    pub(crate) fn summary(self) -> MapSummaryView {
        MapSummaryView {
            name: self.name,
            height: self.height,
            width: self.width,
            free_cells: self.free_cells,
            description: self.description,
        }
    }
}
