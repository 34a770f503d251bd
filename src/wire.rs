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
    /// Every UAV ends back at its start.
    #[serde(default)]
    pub return_to_start: bool,
    /// Each UAV's period: it moves only in epochs divisible by it (speed 1/period).
    #[serde(default)]
    pub periods: Vec<u32>,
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
    /// Absent from plans stored before the reach bound existed.
    #[serde(default)]
    pub reach: u32,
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
                reach: plan.bounds.reach,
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
            return_to_start: plan.options.return_to_start,
            periods: (0..plan.trajectories.len())
                .map(|uav| plan.options.period(uav))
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
    /// Default [`GeoView::DEFAULT_ROTATION_DEG`].
    #[serde(default = "GeoView::default_rotation_deg")]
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
    /// The default rotation: 0, so rows run south and columns east.
    pub const DEFAULT_ROTATION_DEG: f64 = 0.0;
    /// The default flight altitude: 30 m above home, clear of trees and buildings of a few
    /// storeys and far below the usual 120 m ceiling.
    pub const DEFAULT_ALTITUDE_M: f64 = 30.0;
    /// The default ground speed: 5 m/s, a gentle survey speed for small multirotors.
    pub const DEFAULT_SPEED_M_S: f64 = 5.0;

    fn default_rotation_deg() -> f64 {
        Self::DEFAULT_ROTATION_DEG
    }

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

    /// Validates a request with the given `"geo"` on map 6; `Err` is the field and pointer.
    fn check_request_geo(geo: &str) -> Result<Option<GeoRef>, (String, String)> {
        let json = format!(r#"{{"map": {{"name": "map6"}}, "uavs": 4, "geo": {geo}}}"#);
        let request: CreateJobRequest =
            serde_json::from_str(&json).map_err(|err| (err.to_string(), String::new()))?;
        request
            .to_input()
            .map(|input| input.geo)
            .map_err(|err| (err.field, err.pointer))
    }

    #[test]
    fn a_request_carries_its_geo_and_a_bad_one_names_the_field() {
        let geo =
            check_request_geo(r#"{"origin": {"lat": 47.39, "lon": 8.54}, "cell_size_m": 10}"#)
                .unwrap()
                .unwrap();
        assert_eq!(geo.cell_size_m(), 10.0);
        let err = |geo| check_request_geo(geo).unwrap_err();
        let field = |name: &str, pointer: &str| (name.to_owned(), pointer.to_owned());
        assert_eq!(
            err(r#"{"origin": {"lat": 91, "lon": 8}, "cell_size_m": 10}"#),
            field("geo.origin.lat", "/geo/origin/lat")
        );
        assert_eq!(
            err(r#"{"origin": {"lat": 47, "lon": 181}, "cell_size_m": 10}"#),
            field("geo.origin.lon", "/geo/origin/lon")
        );
        assert_eq!(
            err(r#"{"origin": {"lat": 47, "lon": 8}, "cell_size_m": 0}"#),
            field("geo.cell_size_m", "/geo/cell_size_m")
        );
        assert_eq!(
            err(r#"{"origin": {"lat": 47, "lon": 8}, "cell_size_m": 5, "altitude_m": 9000}"#),
            field("geo.altitude_m", "/geo/altitude_m")
        );
        // Absent is no geo; null is refused like every other optional field.
        let request: CreateJobRequest =
            serde_json::from_str(r#"{"map": {"name": "map6"}, "uavs": 4}"#).unwrap();
        assert!(request.to_input().unwrap().geo.is_none());
        assert!(!serde_json::to_string(&request).unwrap().contains("geo"));
        assert!(check_request_geo("null").is_err());
    }
}

// ---------------------------------------------------------------------------------------------
// The service's JSON: mission requests, jobs, problems. Mirrors `openapi.yaml`.
// ---------------------------------------------------------------------------------------------

use serde_json::value::RawValue;

use crate::plan::grid::ParseErrorKind;
use crate::plan::solution::MAX_PERIOD;
use crate::plan::{
    GaConfig, Grid, Mission, MissionError, OptionsError, PlanOptions, Planner, RevisitConfig,
    Settings,
};

/// The longest accepted `label`, in characters.
pub const MAX_LABEL_CHARS: usize = 200;

/// The largest accepted `population x uavs x free cells`: the bytes of one generation's
/// genomes (the GA holds two generations). Without it one request could exhaust the
/// server's memory; the configurable limits (`Limits`) come on top of it.
pub const MAX_GENOME_BYTES: u64 = 256 * 1024 * 1024;

/// Bytes the revisit planner holds per (UAV, free cell): a distance and an assignment pair.
const REVISIT_BYTES_PER_PAIR: u64 = 24;

/// `POST /v1/jobs`: a mission to plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateJobRequest {
    #[serde(deserialize_with = "object")]
    pub map: MapSpec,
    pub uavs: usize,
    /// Starts of the first UAVs, `[row, col]`; the others take the default starts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<CellView>,
    #[serde(default = "default_planner")]
    pub planner: String,
    #[serde(default, deserialize_with = "object")]
    pub ga: GaParams,
    /// The revisit planner's parameters.
    #[serde(
        default,
        deserialize_with = "object",
        skip_serializing_if = "is_default"
    )]
    pub revisit: RevisitParams,
    /// Every UAV flies back to its start; the makespan includes the flight back.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub return_to_start: Option<bool>,
    /// Speed of each of the first UAVs, `1/p` (it moves every p-th epoch); others fly at 1.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub speeds: Option<Vec<f64>>,
    /// Free text echoed back with the job.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub label: Option<String>,
    /// Where the grid lies on Earth and how it is flown; needed by the geographic exports.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub geo: Option<GeoView>,
}

/// A struct field that must be a JSON object: serde's derive also reads structs from arrays
/// (`[20, 2]` as a population and generations), which `openapi.yaml` does not allow.
fn object<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct ObjectOnly<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for ObjectOnly<T> {
        type Value = T;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("an object")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
            T::deserialize(serde::de::value::MapAccessDeserializer::new(map))
        }
    }
    deserializer.deserialize_map(ObjectOnly(std::marker::PhantomData))
}

/// An optional field that, when present, must not be null (`openapi.yaml` has no nullable
/// request fields): absent gives `None` through `#[serde(default)]`, `null` is an error.
fn present<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(deserializer).map(Some)
}

fn default_planner() -> String {
    DEFAULT_PLANNER.name().to_owned()
}

/// The planner of a mission that names none: the revisit planner, which covers every
/// connected map and matches or beats the paper planner's epochs on all the paper's maps.
pub const DEFAULT_PLANNER: Planner = Planner::Revisit;

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// The map of a mission: inline `rows` or a built-in map's `name`, exactly one of them.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub rows: Option<Vec<String>>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub name: Option<String>,
}

/// GA parameters of a request; each missing one takes its [`GaConfig::default`] value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaParams {
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub population: Option<usize>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub generations: Option<u32>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub crossover_rate: Option<f64>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub mutation_rate: Option<f64>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub tournament_size: Option<usize>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub elites: Option<usize>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub seed: Option<u64>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub max_epochs: Option<u32>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub local_search: Option<bool>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub repair: Option<bool>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub stagnation: Option<u32>,
}

/// Parameters of the revisit planner; each missing one takes its default.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RevisitParams {
    /// Starting partitions of the territory search.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub restarts: Option<u32>,
    /// Route evaluations per restart's local search.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub budget: Option<u64>,
    /// Population of the decoder GA (small maps).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub population: Option<usize>,
    /// Generations of the decoder GA (small maps).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub generations: Option<u32>,
}

/// The largest accepted revisit restarts.
pub const MAX_RESTARTS: u32 = 1024;

impl RevisitParams {
    /// The full configuration over the defaults.
    ///
    /// # Errors
    /// An [`InputError`] naming a parameter out of range.
    pub fn config(&self) -> Result<RevisitConfig, InputError> {
        let defaults = RevisitConfig::default();
        let config = RevisitConfig {
            restarts: self.restarts.unwrap_or(defaults.restarts),
            budget: self.budget.unwrap_or(defaults.budget),
            decoder_population: self.population.unwrap_or(defaults.decoder_population),
            decoder_generations: self.generations.unwrap_or(defaults.decoder_generations),
            ..defaults
        };
        if !(1..=MAX_RESTARTS).contains(&config.restarts) {
            return Err(InputError::new(
                "revisit.restarts",
                "/revisit/restarts",
                format!(
                    "revisit.restarts: must be between 1 and {MAX_RESTARTS}, got {}",
                    config.restarts
                ),
            ));
        }
        if config.budget > 10_000_000 {
            return Err(InputError::new(
                "revisit.budget",
                "/revisit/budget",
                format!(
                    "revisit.budget: must be at most 10000000, got {}",
                    config.budget
                ),
            ));
        }
        if !(2..=crate::plan::ga::MAX_POPULATION).contains(&config.decoder_population) {
            return Err(InputError::new(
                "revisit.population",
                "/revisit/population",
                format!(
                    "revisit.population: must be between 2 and {}, got {}",
                    crate::plan::ga::MAX_POPULATION,
                    config.decoder_population
                ),
            ));
        }
        if config.decoder_generations > crate::plan::ga::MAX_GENERATIONS {
            return Err(InputError::new(
                "revisit.generations",
                "/revisit/generations",
                format!(
                    "revisit.generations: must be at most {}, got {}",
                    crate::plan::ga::MAX_GENERATIONS,
                    config.decoder_generations
                ),
            ));
        }
        Ok(config)
    }
}

/// Periods from speeds: a speed must be `1/p` for a whole `p` in `1..=MAX_PERIOD`.
fn periods_of(speeds: &[f64]) -> Result<Vec<u32>, InputError> {
    speeds
        .iter()
        .enumerate()
        .map(|(uav, &speed)| {
            let period = if speed.is_finite() && speed > 0.0 { (1.0 / speed).round() } else { 0.0 };
            let exact = period >= 1.0 && (1.0 / period - speed).abs() < 1e-9;
            if exact && period <= f64::from(MAX_PERIOD) {
                Ok(period as u32)
            } else {
                Err(InputError::new(
                    format!("speeds[{uav}]"),
                    format!("/speeds/{uav}"),
                    format!(
                        "speeds[{uav}]: {speed} is not a speed 1/p for a whole p from 1 to {MAX_PERIOD} (e.g. 1, 0.5, 0.25)"
                    ),
                ))
            }
        })
        .collect()
}

impl GaParams {
    /// The full configuration: the given parameters over the defaults.
    pub fn config(&self) -> GaConfig {
        let defaults = GaConfig::default();
        GaConfig {
            population: self.population.unwrap_or(defaults.population),
            generations: self.generations.unwrap_or(defaults.generations),
            crossover_rate: self.crossover_rate.unwrap_or(defaults.crossover_rate),
            mutation_rate: self.mutation_rate.unwrap_or(defaults.mutation_rate),
            tournament_size: self.tournament_size.unwrap_or(defaults.tournament_size),
            elites: self.elites.unwrap_or(defaults.elites),
            seed: self.seed.unwrap_or(defaults.seed),
            max_epochs: self.max_epochs.or(defaults.max_epochs),
            local_search: self.local_search.unwrap_or(defaults.local_search),
            repair: self.repair.unwrap_or(defaults.repair),
            stagnation: self.stagnation.unwrap_or(defaults.stagnation),
        }
    }
}

/// A validated request: what a planner needs.
#[derive(Clone, Debug)]
pub struct PlanInput {
    pub mission: Mission,
    pub settings: Settings,
    /// The mission's georeference, if it has one.
    pub geo: Option<GeoRef>,
}

/// Why a request is not a valid mission: the field at fault (`ga.population`, `starts[1]`),
/// its JSON Pointer into the request (`/ga/population`, `/starts/1`) and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{detail}")]
pub struct InputError {
    pub field: String,
    pub pointer: String,
    pub detail: String,
}

impl InputError {
    fn new(
        field: impl Into<String>,
        pointer: impl Into<String>,
        detail: impl Into<String>,
    ) -> Self {
        InputError {
            field: field.into(),
            pointer: pointer.into(),
            detail: detail.into(),
        }
    }
}

impl CreateJobRequest {
    /// Validates the request into a mission, a GA configuration and a planner.
    ///
    /// # Errors
    /// An [`InputError`] naming the first field at fault (for a map, the row and column).
    pub fn to_input(&self) -> Result<PlanInput, InputError> {
        let planner = Planner::from_name(&self.planner).ok_or_else(|| {
            let names: Vec<&str> = Planner::ALL.iter().map(|p| p.name()).collect();
            InputError::new(
                "planner",
                "/planner",
                format!(
                    "planner: unknown planner {:?}; choose one of {}",
                    self.planner,
                    names.join(", ")
                ),
            )
        })?;
        if let Some(label) = &self.label
            && label.chars().count() > MAX_LABEL_CHARS
        {
            return Err(InputError::new(
                "label",
                "/label",
                format!("label: at most {MAX_LABEL_CHARS} characters are accepted"),
            ));
        }
        let grid = self.map.grid()?;
        let starts: Vec<Cell> = self.starts.iter().copied().map(cell_from_view).collect();
        let mission = Mission::new(grid, self.uavs, &starts).map_err(mission_error)?;
        let config = self.ga.config();
        config.validate().map_err(|err| {
            InputError::new(
                format!("ga.{}", err.field),
                format!("/ga/{}", err.field),
                format!("ga.{}: {}", err.field, err.problem),
            )
        })?;
        let n_uavs = mission.n_uavs() as u64;
        let n_free = mission.grid().n_free() as u64;
        let genome_bytes = (config.population as u64)
            .saturating_mul(n_uavs)
            .saturating_mul(n_free);
        if planner == Planner::Paper && genome_bytes > MAX_GENOME_BYTES {
            return Err(InputError::new(
                "ga.population",
                "/ga/population",
                format!(
                    "ga.population: population x uavs x free cells is {genome_bytes}; at most \
                     {MAX_GENOME_BYTES} is accepted (use a smaller population, fewer UAVs or a \
                     smaller map)"
                ),
            ));
        }
        let periods = periods_of(self.speeds.as_deref().unwrap_or(&[]))?;
        let options = PlanOptions {
            return_to_start: self.return_to_start.unwrap_or(false),
            periods,
        };
        options.validate(mission.n_uavs(), planner).map_err(|err| {
            let (field, pointer) = match err {
                OptionsError::TooManyPeriods { .. } | OptionsError::Period { .. } => {
                    ("speeds", "/speeds")
                }
                OptionsError::Unsupported { .. } if options.return_to_start => {
                    ("return_to_start", "/return_to_start")
                }
                OptionsError::Unsupported { .. } => ("speeds", "/speeds"),
            };
            InputError::new(field, pointer, format!("{field}: {err}"))
        })?;
        let revisit = self.revisit.config()?;
        if planner != Planner::Paper {
            // The territory search keeps a distance map and an assignment pair per (UAV,
            // free cell); the decoder GA, on small maps, a genome per individual.
            let pair_bytes = REVISIT_BYTES_PER_PAIR
                .saturating_mul(n_uavs)
                .saturating_mul(n_free);
            if pair_bytes > MAX_GENOME_BYTES {
                return Err(InputError::new(
                    "uavs",
                    "/uavs",
                    format!(
                        "uavs: uavs x free cells is {}; at most {} is accepted for this planner \
                         (use fewer UAVs or a smaller map)",
                        n_uavs * n_free,
                        MAX_GENOME_BYTES / REVISIT_BYTES_PER_PAIR
                    ),
                ));
            }
            let decoder_bytes = (revisit.decoder_population as u64)
                .saturating_mul(n_uavs)
                .saturating_mul(n_free.min(revisit.decoder_max_cells as u64));
            if decoder_bytes > MAX_GENOME_BYTES {
                return Err(InputError::new(
                    "revisit.population",
                    "/revisit/population",
                    format!(
                        "revisit.population: population x uavs x free cells is {decoder_bytes}; \
                         at most {MAX_GENOME_BYTES} is accepted"
                    ),
                ));
            }
        }
        let geo = self.geo.as_ref().map(geo_ref).transpose()?;
        Ok(PlanInput {
            mission,
            settings: Settings {
                planner,
                options,
                ga: config,
                revisit,
            },
            geo,
        })
    }
}

/// The service's work limits, checked on a valid request before it is queued (the CLI
/// does not use them). Each refusal names the field and the `gaswarm serve` flag that sets
/// the limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest map height and width, in cells (`--max-map-side`).
    pub max_side: usize,
    /// Most free cells of a map (`--max-free-cells`).
    pub max_free_cells: usize,
    /// Most UAVs (`--max-uavs`).
    pub max_uavs: usize,
    /// Largest GA population (`--max-population`), paper planner.
    pub max_population: usize,
    /// Most GA generations (`--max-generations`), paper planner.
    pub max_generations: u32,
    /// Largest population x generations x free cells (`--max-evaluations`), paper planner.
    pub max_evaluations: u64,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_side: crate::plan::grid::MAX_SIDE,
            max_free_cells: 250_000,
            max_uavs: crate::plan::mission::MAX_UAVS,
            max_population: 10_000,
            max_generations: 1_000_000,
            max_evaluations: 100_000_000_000,
        }
    }
}

impl Limits {
    /// Checks a validated request against the limits.
    ///
    /// # Errors
    /// An [`InputError`] naming the field and the limit's flag.
    pub fn check(&self, input: &PlanInput) -> Result<(), InputError> {
        let grid = input.mission.grid();
        let map_field = "map";
        if grid.height() > self.max_side || grid.width() > self.max_side {
            return Err(InputError::new(
                map_field,
                "/map",
                format!(
                    "map: the map is {} x {} cells; this server takes at most {} x {} \
                     (--max-map-side)",
                    grid.height(),
                    grid.width(),
                    self.max_side,
                    self.max_side
                ),
            ));
        }
        if grid.n_free() > self.max_free_cells {
            return Err(InputError::new(
                map_field,
                "/map",
                format!(
                    "map: the map has {} free cells; this server takes at most {} \
                     (--max-free-cells)",
                    grid.n_free(),
                    self.max_free_cells
                ),
            ));
        }
        if input.mission.n_uavs() > self.max_uavs {
            return Err(InputError::new(
                "uavs",
                "/uavs",
                format!(
                    "uavs: {} UAVs; this server takes at most {} (--max-uavs)",
                    input.mission.n_uavs(),
                    self.max_uavs
                ),
            ));
        }
        if input.settings.planner != Planner::Paper {
            return Ok(());
        }
        let ga = &input.settings.ga;
        if ga.population > self.max_population {
            return Err(InputError::new(
                "ga.population",
                "/ga/population",
                format!(
                    "ga.population: {}; this server takes at most {} (--max-population)",
                    ga.population, self.max_population
                ),
            ));
        }
        if ga.generations > self.max_generations {
            return Err(InputError::new(
                "ga.generations",
                "/ga/generations",
                format!(
                    "ga.generations: {}; this server takes at most {} (--max-generations)",
                    ga.generations, self.max_generations
                ),
            ));
        }
        let evaluations = (ga.population as u64)
            .saturating_mul(u64::from(ga.generations))
            .saturating_mul(grid.n_free() as u64);
        if evaluations > self.max_evaluations {
            return Err(InputError::new(
                "ga.generations",
                "/ga/generations",
                format!(
                    "ga.generations: population x generations x free cells is {evaluations}; \
                     this server takes at most {} (--max-evaluations)",
                    self.max_evaluations
                ),
            ));
        }
        Ok(())
    }
}

impl MapSpec {
    /// The grid of this map.
    ///
    /// # Errors
    /// An [`InputError`] for a map that is neither or both forms, an unknown built-in name, or
    /// rows that do not parse (naming the row and column).
    pub fn grid(&self) -> Result<Grid, InputError> {
        match (&self.rows, &self.name) {
            (Some(rows), None) => Grid::from_rows(rows).map_err(|err| {
                let whole = matches!(
                    err.kind,
                    ParseErrorKind::Empty
                        | ParseErrorKind::NoFreeCell
                        | ParseErrorKind::TooLarge { .. }
                );
                if whole {
                    InputError::new("map.rows", "/map/rows", format!("map.rows: {}", err.kind))
                } else {
                    let row = err.line - 1;
                    InputError::new(
                        format!("map.rows[{row}]"),
                        format!("/map/rows/{row}"),
                        format!("map.rows[{row}], column {}: {}", err.column, err.kind),
                    )
                }
            }),
            (None, Some(name)) => {
                let map = crate::maps::builtin(name).ok_or_else(|| {
                    let names: Vec<&str> = crate::maps::BUILTIN.iter().map(|m| m.name).collect();
                    InputError::new(
                        "map.name",
                        "/map/name",
                        format!(
                            "map.name: no built-in map {name:?}; choose one of {}",
                            names.join(", ")
                        ),
                    )
                })?;
                map.grid().map_err(|err| {
                    InputError::new("map.name", "/map/name", format!("map.name: {err}"))
                })
            }
            (Some(_), Some(_)) => Err(InputError::new(
                "map",
                "/map",
                "map: give either rows or name, not both",
            )),
            (None, None) => Err(InputError::new(
                "map",
                "/map",
                "map: give rows (an array of strings of '.' and '#') or the name of a built-in map",
            )),
        }
    }
}

/// The georeference of a request's `"geo"`, with a problem naming the field (`geo.origin.lat`,
/// pointer `/geo/origin/lat`).
fn geo_ref(view: &GeoView) -> Result<GeoRef, InputError> {
    GeoRef::try_from(view).map_err(|err| {
        let field = err.field();
        InputError::new(field.to_string(), field.pointer(), err.to_string())
    })
}

fn mission_error(err: MissionError) -> InputError {
    let detail = err.to_string();
    let (field, pointer) = match &err {
        MissionError::NoUavs
        | MissionError::TooManyUavs { .. }
        | MissionError::MoreUavsThanCells { .. } => ("uavs".to_owned(), "/uavs".to_owned()),
        MissionError::TooManyStarts { .. } | MissionError::DefaultStartOnObstacle { .. } => {
            ("starts".to_owned(), "/starts".to_owned())
        }
        MissionError::StartOutOfBounds { uav, .. }
        | MissionError::StartOnObstacle { uav, .. }
        | MissionError::SharedStart { uav, .. } => {
            (format!("starts[{uav}]"), format!("/starts/{uav}"))
        }
        MissionError::Unreachable { .. } => ("map".to_owned(), "/map".to_owned()),
    };
    let detail = format!("{field}: {detail}");
    InputError {
        field,
        pointer,
        detail,
    }
}

/// The state of a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatusView {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

/// Progress of a running or finished job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgressView {
    pub generation: u32,
    pub generations: u32,
    pub best_fitness: u32,
    pub evaluations: u64,
}

impl From<&crate::plan::Progress> for ProgressView {
    fn from(progress: &crate::plan::Progress) -> Self {
        ProgressView {
            generation: progress.generation,
            generations: progress.generations,
            best_fitness: progress.best_fitness,
            evaluations: progress.evaluations,
        }
    }
}

/// `GET /v1/jobs/{id}`: a job. `request`, `result` and `error` are stored JSON, served as
/// stored (byte for byte).
#[derive(Debug, Serialize, Deserialize)]
pub struct JobView {
    pub id: String,
    pub status: JobStatusView,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Times a worker started the job (a restart interrupting a run counts).
    pub attempts: u32,
    /// A cancel was asked for and the job has not stopped yet, or stopped because of it.
    pub cancel_requested: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub progress: Option<ProgressView>,
    pub request: Box<RawValue>,
    /// The plan: final for `succeeded`, the best so far for `cancelled` (null if it never ran).
    pub result: Option<Box<RawValue>>,
    /// Why a `failed` job failed.
    pub error: Option<Box<RawValue>>,
}

/// One job in a list: the job without its request, result and error.
#[derive(Debug, Serialize, Deserialize)]
pub struct JobSummaryView {
    pub id: String,
    pub status: JobStatusView,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub attempts: u32,
    pub cancel_requested: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub progress: Option<ProgressView>,
}

/// `GET /v1/jobs`: a page of jobs, newest first; `next_cursor` fetches the next page.
#[derive(Debug, Serialize, Deserialize)]
pub struct JobListView {
    pub items: Vec<JobSummaryView>,
    pub next_cursor: Option<String>,
}

/// An RFC 9457 problem: `type`, `title`, `status`, `detail`, and for input faults the
/// `field` and its JSON `pointer` into the request.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProblemView {
    #[serde(rename = "type")]
    pub problem_type: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
}

/// `GET /v1/maps`: one built-in map.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapSummaryView {
    pub name: String,
    pub height: usize,
    pub width: usize,
    pub free_cells: usize,
    pub description: String,
}

/// `GET /v1/maps/{name}`: a built-in map with its rows.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapView {
    pub name: String,
    pub height: usize,
    pub width: usize,
    pub free_cells: usize,
    pub description: String,
    pub rows: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapListView {
    pub items: Vec<MapSummaryView>,
}

impl MapView {
    /// The view of a built-in map.
    ///
    /// # Errors
    /// Never for the shipped maps (a test parses them all).
    pub fn new(map: &crate::maps::BuiltinMap) -> Result<MapView, crate::plan::ParseError> {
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

    pub fn summary(self) -> MapSummaryView {
        MapSummaryView {
            name: self.name,
            height: self.height,
            width: self.width,
            free_cells: self.free_cells,
            description: self.description,
        }
    }
}

/// The `type` URIs of the problems gaswarm answers and stores.
pub mod problem_types {
    pub const INVALID_JSON: &str = "urn:gaswarm:problem:invalid-json";
    pub const INVALID_REQUEST: &str = "urn:gaswarm:problem:invalid-request";
    pub const INVALID_MISSION: &str = "urn:gaswarm:problem:invalid-mission";
    pub const UNSUPPORTED_MEDIA_TYPE: &str = "urn:gaswarm:problem:unsupported-media-type";
    pub const BODY_TOO_LARGE: &str = "urn:gaswarm:problem:body-too-large";
    pub const NOT_FOUND: &str = "urn:gaswarm:problem:not-found";
    pub const NO_ROUTE: &str = "urn:gaswarm:problem:no-route";
    pub const METHOD_NOT_ALLOWED: &str = "urn:gaswarm:problem:method-not-allowed";
    pub const JOB_FINISHED: &str = "urn:gaswarm:problem:job-finished";
    pub const NO_PLAN: &str = "urn:gaswarm:problem:no-plan";
    pub const GEO_MISSING: &str = "urn:gaswarm:problem:geo-missing";
    pub const QUEUE_FULL: &str = "urn:gaswarm:problem:queue-full";
    pub const SHUTTING_DOWN: &str = "urn:gaswarm:problem:shutting-down";
    pub const NOT_READY: &str = "urn:gaswarm:problem:not-ready";
    pub const INTERNAL: &str = "urn:gaswarm:problem:internal";
    pub const PLANNER_FAILED: &str = "urn:gaswarm:problem:planner-failed";
    pub const ATTEMPTS_EXHAUSTED: &str = "urn:gaswarm:problem:attempts-exhausted";
    pub const JOB_TIMEOUT: &str = "urn:gaswarm:problem:job-timeout";
    pub const UNAUTHORIZED: &str = "urn:gaswarm:problem:unauthorized";
    pub const IDEMPOTENCY_CONFLICT: &str = "urn:gaswarm:problem:idempotency-conflict";
    pub const TOO_MANY_STREAMS: &str = "urn:gaswarm:problem:too-many-streams";
}

/// Rebuilds a core [`Plan`] from its JSON view, e.g. to re-check a served plan with
/// [`check_plan`](crate::plan::check::check_plan). `n_free` comes from the mission.
///
/// # Errors
/// When the planner name is unknown.
pub fn plan_from_view(view: &PlanView, n_free: usize) -> Result<Plan, String> {
    let planner = Planner::from_name(&view.planner)
        .ok_or_else(|| format!("unknown planner {:?}", view.planner))?;
    Ok(Plan {
        planner,
        covered: view.covered,
        epochs: view.epochs,
        bounds: crate::plan::Bounds {
            count: view.bounds.count,
            distance: view.bounds.distance,
            parity: view.bounds.parity,
            reach: view.bounds.reach,
            lower: view.lower_bound,
        },
        unvisited: view.unvisited.iter().copied().map(cell_from_view).collect(),
        n_free,
        trajectories: view
            .paths
            .iter()
            .map(|path| crate::plan::Trajectory {
                uav: path.uav,
                cells: path.cells.iter().copied().map(cell_from_view).collect(),
            })
            .collect(),
        options: PlanOptions {
            return_to_start: view.return_to_start,
            periods: view.periods.clone(),
        },
        stats: crate::plan::PlanStats {
            generations: view.stats.generations,
            best_generation: view.stats.best_generation,
            evaluations: view.stats.evaluations,
            seed: view.stats.seed,
            stop: match view.stats.stop_reason {
                StopReasonView::LowerBound => StopReason::LowerBound,
                StopReasonView::Generations => StopReason::Generations,
                StopReasonView::Cancelled => StopReason::Cancelled,
            },
        },
        note: view.note.clone(),
    })
}
