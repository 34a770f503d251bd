//! Exports of a plan for the tools that fly and draw it: GeoJSON for maps and dashboards,
//! QGroundControl `.plan` and `QGC WPL 110` `.waypoints` per UAV for ground stations, and an
//! SVG picture.
//!
//! Every export starts from the plan JSON ([`PlanView`], so the service can export a stored
//! plan) and the [`Grid`] it was planned on; the geographic ones also need the mission's
//! [`GeoRef`] and answer [`ExportError::GeoMissing`] without it.
//! Pure functions from values to text; the only I/O is [`write::write_all`], for the CLI.
//!
//! # From epochs to waypoints
//!
//! A path lists one cell per epoch. Ground stations fly straight lines between waypoints, so a
//! UAV's route keeps only its start, its turns, the cells where it waits, and its end
//! ([`route`]). When flown at `speed_m_s`, one epoch lasts `cell_size_m / speed_m_s` seconds
//! ([`GeoRef::epoch_s`]); a UAV that waits `w` epochs in a cell gets a waypoint there with a
//! hold time of `w` epochs, so it leaves when the plan says and the swarm stays in step
//! (up to the time each vehicle loses in its turns, which [`drift`] estimates).
//! The ground-station files are whole missions, firmware by firmware ([`mission`]): take-off,
//! the UAV's own speed, the waypoints, the end action and a geofence, each UAV on its own
//! altitude layer by default.

//!
//! # Serving them
//!
//! | route | function | `Content-Type` |
//! |---|---|---|
//! | `GET /v1/jobs/{id}/plan.geojson` | [`geojson::feature_collection`] | [`GEOJSON_CONTENT_TYPE`] |
//! | `GET /v1/jobs/{id}/uavs/{uav}/mission.plan` | [`qgc::mission_plan`] | [`QGC_PLAN_CONTENT_TYPE`] |
//! | `GET /v1/jobs/{id}/uavs/{uav}/mission.waypoints` | [`wpl::waypoints`] | [`WPL_CONTENT_TYPE`] |
//! | `GET /v1/jobs/{id}/plan.svg` | [`svg::plan_svg`] | [`SVG_CONTENT_TYPE`] |
//! | `GET /v1/jobs/{id}/plan.kml` | [`kml::plan_kml`] | [`kml::KML_CONTENT_TYPE`] |
//! | `GET /v1/jobs/{id}/missions.zip` | [`bundle::missions_zip`] | [`bundle::ZIP_CONTENT_TYPE`] |
//!
//! Each takes the stored plan JSON, the job's grid and its `Option<&GeoRef>` (from the
//! mission's `wire::GeoView` with `TryFrom`); the ground-station files also take the
//! mission's [`crate::flight::Flight`], all in a [`mission::FlownPlan`].
//! Each returns the document as a `String` or an [`ExportError`] (its documentation suggests
//! the HTTP status of each variant).
//! [`write::plan_file`] and [`write::waypoints_file`] give file names for
//! `Content-Disposition`.

pub mod bundle;
pub mod drift;
pub mod geojson;
pub mod kml;
pub mod mission;
pub mod qgc;
pub mod svg;
pub mod wpl;
pub mod write;

use crate::geo::GeoRef;
use crate::plan::{Cell, Grid};
use crate::wire::{PlanView, UavPathView, cell_from_view};

/// `Content-Type` of [`geojson::feature_collection`] (RFC 7946 §12).
pub const GEOJSON_CONTENT_TYPE: &str = "application/geo+json";
/// `Content-Type` of [`qgc::mission_plan`]: a QGroundControl plan is JSON.
pub const QGC_PLAN_CONTENT_TYPE: &str = "application/json";
/// `Content-Type` of [`wpl::waypoints`].
pub const WPL_CONTENT_TYPE: &str = "text/plain; charset=utf-8";
/// `Content-Type` of [`svg::plan_svg`].
pub const SVG_CONTENT_TYPE: &str = "image/svg+xml";

/// Why an export cannot be made.
///
/// For HTTP: `GeoMissing` is the client's (the job exists but was submitted without `geo`:
/// 409 Conflict suits, with a problem saying that `geo` is needed); `UnknownUav` is a missing
/// resource (404); `EmptyPath` and `OutsideGrid` mean a stored plan does not fit its stored
/// grid, a server bug (500).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ExportError {
    /// The mission has no georeference; only the grid-cell JSON and the SVG can be made.
    #[error(
        "geo is needed for this export: the mission has no \"geo\" (origin, cell_size_m, ...) to place the grid on Earth"
    )]
    GeoMissing,
    /// A per-UAV export asked for a UAV the plan does not have.
    #[error("the plan has no UAV {uav}: it has {uavs} UAVs, numbered from 0")]
    UnknownUav { uav: usize, uavs: usize },
    /// The plan gives a UAV no cell at all: it was not made by the planner.
    #[error("UAV {uav} has no cell in the plan")]
    EmptyPath { uav: usize },
    /// The plan does not fit the grid: it was not planned on it (a bug or a mismatched store).
    #[error(
        "UAV {uav} is at cell [{row}, {col}] at epoch {epoch}, outside the {height} x {width} grid"
    )]
    OutsideGrid {
        uav: usize,
        epoch: usize,
        row: usize,
        col: usize,
        height: usize,
        width: usize,
    },
}

/// Returns the georeference or [`ExportError::GeoMissing`].
pub fn require_geo(geo: Option<&GeoRef>) -> Result<&GeoRef, ExportError> {
    geo.ok_or(ExportError::GeoMissing)
}

/// One UAV's path, checked against the grid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UavCells {
    pub uav: usize,
    /// `cells[t]` is the cell at epoch `t`; never empty, every cell inside the grid.
    pub cells: Vec<Cell>,
}

/// The paths of `plan`, in plan order, each checked to be non-empty and inside `grid`.
///
/// # Errors
/// [`ExportError::EmptyPath`] or [`ExportError::OutsideGrid`] for the first bad path.
pub fn uav_paths(plan: &PlanView, grid: &Grid) -> Result<Vec<UavCells>, ExportError> {
    plan.paths
        .iter()
        .map(|path| checked_path(path, grid))
        .collect()
}

/// The path of UAV `uav` (as numbered in the plan JSON), checked against the grid.
///
/// # Errors
/// [`ExportError::UnknownUav`] when the plan has no such UAV, else as [`uav_paths`].
pub fn uav_path(plan: &PlanView, grid: &Grid, uav: usize) -> Result<UavCells, ExportError> {
    let path = plan
        .paths
        .iter()
        .find(|path| path.uav == uav)
        .ok_or(ExportError::UnknownUav {
            uav,
            uavs: plan.paths.len(),
        })?;
    checked_path(path, grid)
}

fn checked_path(path: &UavPathView, grid: &Grid) -> Result<UavCells, ExportError> {
    if path.cells.is_empty() {
        return Err(ExportError::EmptyPath { uav: path.uav });
    }
    let cells: Vec<Cell> = path.cells.iter().copied().map(cell_from_view).collect();
    if let Some((epoch, cell)) = cells
        .iter()
        .enumerate()
        .find(|(_, cell)| !grid.contains(**cell))
    {
        return Err(ExportError::OutsideGrid {
            uav: path.uav,
            epoch,
            row: cell.row,
            col: cell.col,
            height: grid.height(),
            width: grid.width(),
        });
    }
    Ok(UavCells {
        uav: path.uav,
        cells,
    })
}

/// A point of a UAV's route: where it starts, turns, waits or ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Waypoint {
    pub cell: Cell,
    /// The epoch at which the UAV reaches the cell.
    pub epoch: usize,
    /// Epochs to wait there before going on; 0 at the last waypoint, where the UAV's part of
    /// the mission ends and nobody waits for it any more.
    pub hold_epochs: usize,
}

impl Waypoint {
    /// The hold time when flown, in seconds: `hold_epochs` epochs of `epoch_s` seconds.
    pub fn hold_s(&self, geo: &GeoRef) -> f64 {
        self.hold_epochs as f64 * geo.epoch_s()
    }
}

/// Collapses a path (one cell per epoch) into its route: the start, every turn, every cell
/// where the UAV waits, and the end. A straight run of moves becomes one leg, flown in as many
/// epochs as it has cells. [`timed_route`] with a period of 1.
///
/// # Panics
/// When `cells` is empty (checked paths never are).
pub fn route(cells: &[Cell]) -> Vec<Waypoint> {
    timed_route(cells, 1)
}

/// The route of a UAV of period `period`: its start, every turn, every cell where it waits
/// beyond its `period` epochs per cell, and its end; trailing repeats of the last cell are not
/// held (they pad the path to the makespan).
///
/// # Panics
/// When `cells` is empty (checked paths never are).
pub fn timed_route(cells: &[Cell], period: u32) -> Vec<Waypoint> {
    assert!(!cells.is_empty(), "a path has at least its start cell");
    let period = period.max(1) as usize;
    let mut runs: Vec<(Cell, usize, usize)> = Vec::new();
    for (epoch, &cell) in cells.iter().enumerate() {
        match runs.last_mut() {
            Some((last, _, len)) if *last == cell => *len += 1,
            _ => runs.push((cell, epoch, 1)),
        }
    }
    let delta = |from: Cell, to: Cell| {
        (
            to.row as isize - from.row as isize,
            to.col as isize - from.col as isize,
        )
    };
    let last = runs.len() - 1;
    runs.iter()
        .enumerate()
        .filter(|&(idx, &(cell, _, len))| {
            idx == 0
                || idx == last
                || len > period
                || delta(runs[idx - 1].0, cell) != delta(cell, runs[idx + 1].0)
        })
        .map(|(idx, &(cell, epoch, len))| Waypoint {
            cell,
            epoch,
            hold_epochs: if idx == last {
                0
            } else {
                len.saturating_sub(period)
            },
        })
        .collect()
}

/// The distance flown along a path, in cells (moves between cell centres).
pub fn length_cells(cells: &[Cell]) -> f64 {
    cells
        .windows(2)
        .map(|pair| {
            let rows = pair[0].row.abs_diff(pair[1].row) as f64;
            let cols = pair[0].col.abs_diff(pair[1].col) as f64;
            rows.hypot(cols)
        })
        .sum()
}

/// The colour of UAV `uav`: Tableau 10, which stays apart for colour-blind readers, then
/// repeats.
pub fn uav_colour(uav: usize) -> &'static str {
    const PALETTE: [&str; 10] = [
        "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7",
        "#9c755f", "#bab0ac",
    ];
    PALETTE[uav % PALETTE.len()]
}

/// Rounds degrees to 1e-7 (about 1 cm), the precision of MAVLink's integer coordinates,
/// so files stay short and diff cleanly.
pub(crate) fn round_deg(degrees: f64) -> f64 {
    (degrees * 1e7).round() / 1e7
}

#[cfg(test)]
mod tests;
