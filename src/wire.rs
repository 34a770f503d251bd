//! The JSON contract, mirroring `openapi.yaml`: the only place with serde derives for domain
//! data. The CLI, the store and HTTP all emit the same plan JSON through [`PlanView`].

use serde::{Deserialize, Serialize};

use crate::geo::{GeoError, GeoRef, LatLon};
use crate::plan::{Cell, Plan, StopReason};

/// A cell as `[row, col]`.
pub type CellView = [usize; 2];

pub fn cell_view(cell: Cell) -> CellView {
    [cell.row, cell.col]
}

pub fn cell_from_view(view: CellView) -> Cell {
    Cell::new(view[0], view[1])
}

/// The plan JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanView {
    pub planner: String,
    pub uavs: usize,
    pub covered: bool,
    /// The makespan: every path has `epochs + 1` cells.
    pub epochs: u32,
    /// The largest of the bounds below: no plan can cover the map in fewer epochs.
    pub lower_bound: u32,
    pub bounds: BoundsView,
    /// Covered in `lower_bound` epochs, hence provably optimal.
    pub optimal: bool,
    /// Share of free cells visited, in [0, 1].
    pub coverage: f64,
    /// `100 * (epochs - lower_bound) / lower_bound` for a covering plan, else null.
    pub gap_percent: Option<f64>,
    pub unvisited: Vec<CellView>,
    pub paths: Vec<UavPathView>,
    pub stats: StatsView,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsView {
    pub count: u32,
    pub distance: u32,
    pub parity: u32,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavPathView {
    pub uav: usize,
    pub start: CellView,
    /// `cells[t]` is the UAV's cell at epoch `t`; a wait repeats the cell.
    pub cells: Vec<CellView>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatsView {
    pub generations: u32,
    pub best_generation: u32,
    pub evaluations: u64,
    pub elapsed_ms: u64,
    pub seed: u64,
    pub stop_reason: StopReasonView,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReasonView {
    LowerBound,
    Generations,
    Cancelled,
}

impl From<StopReason> for StopReasonView {
    fn from(stop: StopReason) -> Self {
        match stop {
            StopReason::LowerBound => StopReasonView::LowerBound,
            StopReason::Generations => StopReasonView::Generations,
            StopReason::Cancelled => StopReasonView::Cancelled,
        }
    }
}

impl PlanView {
    /// The JSON view of a plan; `elapsed_ms` is measured by the caller (the core has no clock).
    pub fn new(plan: &Plan, elapsed_ms: u64) -> PlanView {
        PlanView {
            planner: plan.planner.name().to_owned(),
            uavs: plan.trajectories.len(),
            covered: plan.covered,
            epochs: plan.epochs,
            lower_bound: plan.bounds.lower,
            bounds: BoundsView {
                count: plan.bounds.count,
                distance: plan.bounds.distance,
                parity: plan.bounds.parity,
            },
            optimal: plan.optimal(),
            coverage: plan.coverage(),
            gap_percent: plan.gap_percent().map(|gap| (gap * 100.0).round() / 100.0),
            unvisited: plan.unvisited.iter().copied().map(cell_view).collect(),
            paths: plan
                .trajectories
                .iter()
                .map(|t| UavPathView {
                    uav: t.uav,
                    start: cell_view(t.cells[0]),
                    cells: t.cells.iter().copied().map(cell_view).collect(),
                })
                .collect(),
            stats: StatsView {
                generations: plan.stats.generations,
                best_generation: plan.stats.best_generation,
                evaluations: plan.stats.evaluations,
                elapsed_ms,
                seed: plan.stats.seed,
                stop_reason: plan.stats.stop.into(),
            },
            note: plan.note.clone(),
        }
    }
}

/// The mission's `"geo"` object: where the grid lies on Earth and how it is flown.
///
/// See [`crate::geo`] for the meaning of each field and the accepted ranges; the values are
/// checked when converting into a [`GeoRef`] with `TryFrom`, and a problem names the field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeoView {
    /// The outer north-west corner of cell `[0, 0]` (before rotation), WGS 84 degrees.
    pub origin: LatLonView,
    /// The side of a cell, in metres.
    pub cell_size_m: f64,
    /// The azimuth of the grid's "up" (decreasing rows), clockwise from true north, in degrees.
    /// Default 0: rows run south and columns east.
    #[serde(default)]
    pub rotation_deg: f64,
    /// Flight altitude above home, in metres. Default [`GeoView::DEFAULT_ALTITUDE_M`].
    #[serde(default = "GeoView::default_altitude_m")]
    pub altitude_m: f64,
    /// Ground speed, in metres per second; an epoch lasts `cell_size_m / speed_m_s` seconds.
    /// Default [`GeoView::DEFAULT_SPEED_M_S`].
    #[serde(default = "GeoView::default_speed_m_s")]
    pub speed_m_s: f64,
}

/// A WGS 84 position in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatLonView {
    pub lat: f64,
    pub lon: f64,
}

impl GeoView {
    /// The default flight altitude: 30 m above home, clear of trees and buildings of a few
    /// storeys and far below the usual 120 m ceiling.
    pub const DEFAULT_ALTITUDE_M: f64 = 30.0;
    /// The default ground speed: 5 m/s, a gentle survey speed for small multirotors.
    pub const DEFAULT_SPEED_M_S: f64 = 5.0;

    fn default_altitude_m() -> f64 {
        Self::DEFAULT_ALTITUDE_M
    }

    fn default_speed_m_s() -> f64 {
        Self::DEFAULT_SPEED_M_S
    }
}

impl TryFrom<&GeoView> for GeoRef {
    type Error = GeoError;

    fn try_from(view: &GeoView) -> Result<GeoRef, GeoError> {
        GeoRef::new(
            LatLon {
                lat: view.origin.lat,
                lon: view.origin.lon,
            },
            view.cell_size_m,
            view.rotation_deg,
            view.altitude_m,
            view.speed_m_s,
        )
    }
}

impl TryFrom<GeoView> for GeoRef {
    type Error = GeoError;

    fn try_from(view: GeoView) -> Result<GeoRef, GeoError> {
        GeoRef::try_from(&view)
    }
}

impl From<&GeoRef> for GeoView {
    /// The normalised form: `rotation_deg` in [0, 360).
    fn from(geo: &GeoRef) -> GeoView {
        GeoView {
            origin: LatLonView {
                lat: geo.origin().lat,
                lon: geo.origin().lon,
            },
            cell_size_m: geo.cell_size_m(),
            rotation_deg: geo.rotation_deg(),
            altitude_m: geo.altitude_m(),
            speed_m_s: geo.speed_m_s(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::GeoField;

    /// Parses a `"geo"` object and converts it; `Err` carries the field at fault, or `None`
    /// for JSON that does not deserialize.
    fn check(json: &str) -> Result<GeoRef, Option<GeoField>> {
        let view: GeoView = serde_json::from_str(json).map_err(|_| None)?;
        GeoRef::try_from(&view).map_err(|err| Some(err.field()))
    }

    #[test]
    fn geo_view_defaults_and_round_trip() {
        let geo = check(r#"{"origin": {"lat": 47.39, "lon": 8.54}, "cell_size_m": 10}"#).unwrap();
        assert_eq!(geo.rotation_deg(), 0.0);
        assert_eq!(geo.altitude_m(), GeoView::DEFAULT_ALTITUDE_M);
        assert_eq!(geo.speed_m_s(), GeoView::DEFAULT_SPEED_M_S);
        let view = GeoView::from(&geo);
        let json = serde_json::to_string(&view).unwrap();
        assert_eq!(
            json,
            r#"{"origin":{"lat":47.39,"lon":8.54},"cell_size_m":10.0,"rotation_deg":0.0,"altitude_m":30.0,"speed_m_s":5.0}"#
        );
        assert_eq!(GeoRef::try_from(view).unwrap(), geo);
    }

    #[test]
    fn geo_view_rejects_unknown_fields_and_bad_values() {
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "alt": 3}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2, "h": 0}, "cell_size_m": 10}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}}"#).err(),
            Some(None)
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 100, "lon": 2}, "cell_size_m": 10}"#).err(),
            Some(Some(GeoField::OriginLat))
        );
        assert_eq!(
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "speed_m_s": -1}"#).err(),
            Some(Some(GeoField::Speed))
        );
        let rotated =
            check(r#"{"origin": {"lat": 1, "lon": 2}, "cell_size_m": 10, "rotation_deg": -45}"#)
                .unwrap();
        assert_eq!(rotated.rotation_deg(), 315.0);
    }
}
