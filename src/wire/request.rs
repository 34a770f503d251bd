//! `POST /v1/jobs`: the mission request ([`CreateJobRequest`]) and its validation into what a
//! planner needs ([`PlanInput`]), with an [`InputError`] naming the field at fault.

use serde::{Deserialize, Serialize};

use super::area::{FieldReportView, FieldSpec};
use super::field::{FieldPath, InputError};
use super::flight::FlightView;
use super::geo::{GeoView, LatLonView};
use super::plan::CellView;
use crate::flight::Flight;
use crate::geo::GeoRef;
use crate::plan::MAX_PERIOD;
use crate::plan::grid::ParseErrorKind;
use crate::plan::{
    GaConfig, GaParameters, Grid, Mission, MissionError, OptionsError, PlanOptions, Planner,
    RevisitConfig, RevisitParameters, Settings, TargetGap,
};

/// The longest accepted `label`, in characters.
pub(super) const MAX_LABEL_CHARS: usize = 200;

/// The largest accepted `population x uavs x free cells`: the bytes of one generation's
/// genomes (the GA holds two generations). Without it one request could exhaust the
/// server's memory; the configurable limits (`Limits`) come on top of it.
pub(super) const MAX_GENOME_BYTES: u64 = 256 * 1024 * 1024;

/// Bytes the revisit planner holds per (UAV, free cell): a distance and an assignment pair.
const REVISIT_BYTES_PER_PAIR: u64 = 24;

/// `POST /v1/jobs`: a mission to plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateJobRequest {
    /// The grid: inline rows or a built-in map; absent when the mission has a `field`.
    #[serde(
        default,
        deserialize_with = "object",
        skip_serializing_if = "MapSpec::is_empty"
    )]
    pub map: MapSpec,
    pub uavs: usize,
    /// Starts of the first UAVs, `[row, col]`; the others take the default starts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<CellView>,
    #[serde(default)]
    pub planner: PlannerView,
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
    /// The separation `k` in epochs: no UAV enters a cell another UAV was in within the last
    /// `k` epochs (0, the default, is the paper's rule). The revisit and greedy planners.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub separation_epochs: Option<u32>,
    /// Battery limits: the most epochs one sortie may last, take-off to landing, for all
    /// UAVs (a number) or per UAV (a list). The revisit and greedy planners.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub sortie_epochs: Option<SortieEpochsView>,
    /// Battery limits: the fewest epochs on the ground between two sorties (default 0).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub swap_epochs: Option<u32>,
    /// `sortie_epochs` in seconds, for a georeferenced mission (`geo` or `field`): one
    /// epoch is one cell at the mission's speed; rounded down to whole epochs.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub endurance_s: Option<f64>,
    /// `swap_epochs` in seconds, for a georeferenced mission; rounded up to whole epochs.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub swap_s: Option<f64>,
    /// The search ends at this many seconds with the best plan found (stop reason
    /// `time_limit`); at most the server's `--max-time-limit`.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub time_limit_s: Option<f64>,
    /// The search ends as soon as the plan is within this many percent of the lower bound
    /// (stop reason `target_gap`).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub target_gap_pct: Option<f64>,
    /// Free text echoed back with the job.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub label: Option<String>,
    /// Where the finished job is POSTed (signed, per the Standard Webhooks convention) when
    /// it ends; its host must be one the server allows (`--webhook-allow-host`).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub callback_url: Option<String>,
    /// Where the grid lies on Earth and how it is flown; needed by the geographic exports.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub geo: Option<GeoView>,
    /// How the plan is flown: altitudes, speed, end action, firmware, start, camera, vehicles.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub flight: Option<FlightView>,
    /// The survey area on the Earth, in place of `map` and `geo`.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub field: Option<FieldSpec>,
    /// Launch points of the first UAVs (with a field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub launch: Vec<LatLonView>,
    /// What the field became; written by the server when it accepts the job.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub derived: Option<FieldReportView>,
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
pub(super) fn present<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(deserializer).map(Some)
}

/// A request's `sortie_epochs`: one limit for all UAVs, or one per UAV.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SortieEpochsView {
    All(u32),
    Each(Vec<u32>),
}

impl SortieEpochsView {
    fn limits(&self) -> Vec<u32> {
        match self {
            SortieEpochsView::All(epochs) => vec![*epochs],
            SortieEpochsView::Each(each) => each.clone(),
        }
    }
}

/// The longest accepted `endurance_s` or `swap_s`: a week.
const MAX_SORTIE_S: f64 = 7.0 * 24.0 * 3600.0;

/// The planner of a mission that names none: the revisit planner, which covers every
/// connected map and matches or beats the paper planner's epochs on all the paper's maps.
pub const DEFAULT_PLANNER: Planner = Planner::Revisit;

/// A request's `planner`, by the names of [`Planner::name`] (a test keeps them in step).
/// An unknown name is refused when the request is read, naming the field and the choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerView {
    Paper,
    Revisit,
    Greedy,
}

impl Default for PlannerView {
    fn default() -> PlannerView {
        DEFAULT_PLANNER.into()
    }
}

impl From<PlannerView> for Planner {
    fn from(view: PlannerView) -> Planner {
        match view {
            PlannerView::Paper => Planner::Paper,
            PlannerView::Revisit => Planner::Revisit,
            PlannerView::Greedy => Planner::Greedy,
        }
    }
}

impl From<Planner> for PlannerView {
    fn from(planner: Planner) -> PlannerView {
        match planner {
            Planner::Paper => PlannerView::Paper,
            Planner::Revisit => PlannerView::Revisit,
            Planner::Greedy => PlannerView::Greedy,
        }
    }
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// The map of a mission: inline `rows` or a built-in map's `name`, exactly one of them.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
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
    /// Route evaluations per restart's local search (up to 8 UAVs; see
    /// `RevisitParameters::budget`).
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

impl RevisitParams {
    /// The full configuration: the given parameters over the defaults, validated.
    ///
    /// # Errors
    /// An [`InputError`] naming a parameter out of range.
    pub(crate) fn config(&self) -> Result<RevisitConfig, InputError> {
        let defaults = RevisitParameters::default();
        RevisitConfig::new(RevisitParameters {
            restarts: self.restarts.unwrap_or(defaults.restarts),
            budget: self.budget.unwrap_or(defaults.budget),
            decoder_population: self.population.unwrap_or(defaults.decoder_population),
            decoder_generations: self.generations.unwrap_or(defaults.decoder_generations),
            ..defaults
        })
        .map_err(|err| InputError::at(FieldPath::new("revisit").key(err.field), err.problem))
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
                Err(InputError::at(
                    FieldPath::new("speeds").index(uav),
                    format!(
                        "{speed} is not a speed 1/p for a whole p from 1 to {MAX_PERIOD} (e.g. 1, 0.5, 0.25)"
                    ),
                ))
            }
        })
        .collect()
}

impl GaParams {
    /// The full configuration: the given parameters over the defaults, validated.
    ///
    /// # Errors
    /// An [`InputError`] naming a parameter out of range.
    pub fn config(&self) -> Result<GaConfig, InputError> {
        let defaults = GaParameters::default();
        GaConfig::new(GaParameters {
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
        })
        .map_err(|err| InputError::at(FieldPath::new("ga").key(err.field), err.problem))
    }
}

/// A validated request: what a planner needs.
#[derive(Clone, Debug)]
pub struct PlanInput {
    pub mission: Mission,
    pub settings: Settings,
    /// The mission's georeference, if it has one.
    pub geo: Option<GeoRef>,
    /// What the mission's field became, if it has one.
    pub field: Option<FieldReportView>,
    /// How the plan is flown.
    pub flight: Flight,
    /// The search's time budget (`time_limit_s`): the caller stops the run at this
    /// deadline and names the stop `time_limit`.
    pub time_limit: Option<std::time::Duration>,
}

/// The longest accepted `time_limit_s` whatever the server (which caps it lower, with
/// `--max-time-limit`): a year.
const MAX_TIME_LIMIT_S: f64 = 365.0 * 24.0 * 3600.0;

/// A request's `time_limit_s`: a positive number of seconds, at most [`MAX_TIME_LIMIT_S`].
fn time_limit_of(seconds: f64) -> Result<std::time::Duration, InputError> {
    if !(seconds > 0.0 && seconds <= MAX_TIME_LIMIT_S) {
        return Err(InputError::at(
            FieldPath::new("time_limit_s"),
            format!(
                "must be a number of seconds above 0 and at most {MAX_TIME_LIMIT_S}, got {seconds}"
            ),
        ));
    }
    Ok(std::time::Duration::from_secs_f64(seconds))
}

impl CreateJobRequest {
    /// Validates the request into a mission, a GA configuration and a planner.
    ///
    /// # Errors
    /// An [`InputError`] naming the first field at fault (for a map, the row and column).
    pub fn to_input(&self) -> Result<PlanInput, InputError> {
        let planner = Planner::from(self.planner);
        if let Some(label) = &self.label
            && label.chars().count() > MAX_LABEL_CHARS
        {
            return Err(InputError::at(
                FieldPath::new("label"),
                format!("at most {MAX_LABEL_CHARS} characters are accepted"),
            ));
        }
        // A label is shown in lists, logs and file names: no line breaks, escapes or tabs.
        if let Some(label) = &self.label
            && let Some(control) = label.chars().find(|c| c.is_control())
        {
            return Err(InputError::at(
                FieldPath::new("label"),
                format!("control characters are not accepted (found {control:?})"),
            ));
        }
        let flight = self.flight()?;
        let placed = self.placed(&flight)?;
        let mission =
            Mission::new(placed.grid, self.uavs, &placed.starts).map_err(mission_error)?;
        let config = self.ga.config()?;
        let n_uavs = mission.n_uavs() as u64;
        let n_free = mission.grid().n_free() as u64;
        let genome_bytes = (config.parameters().population as u64)
            .saturating_mul(n_uavs)
            .saturating_mul(n_free);
        if planner == Planner::Paper && genome_bytes > MAX_GENOME_BYTES {
            return Err(InputError::at(
                FieldPath::new("ga").key("population"),
                format!(
                    "population x uavs x free cells is {genome_bytes}; at most \
                     {MAX_GENOME_BYTES} is accepted (use a smaller population, fewer UAVs or a \
                     smaller map)"
                ),
            ));
        }
        let periods = periods_of(self.speeds.as_deref().unwrap_or(&[]))?;
        let return_to_start = self.return_to_start.unwrap_or(false);
        let separation = self.separation_epochs.unwrap_or(0);
        let options = PlanOptions::new(return_to_start, periods)
            .map_err(|err| InputError::at(FieldPath::new("speeds"), err))?
            .with_separation(separation)
            .map_err(|err| InputError::at(FieldPath::new("separation_epochs"), err))?;
        let epoch_s = placed
            .geo
            .as_ref()
            .map(|geo| geo.cell_size_m() / flight.speed_m_s());
        let sorties = self.sortie_limits(epoch_s)?;
        // The field a sortie error names: the one the limits came from.
        let sortie_field = if self.sortie_epochs.is_some() {
            "sortie_epochs"
        } else {
            "endurance_s"
        };
        let swap_field = if self.swap_epochs.is_some() || self.swap_s.is_none() {
            "swap_epochs"
        } else {
            "swap_s"
        };
        let options = match sorties {
            Some((endurance, swap)) => {
                options
                    .with_sorties(endurance, swap)
                    .map_err(|err| match err {
                        OptionsError::SwapEpochs { .. } => {
                            InputError::at(FieldPath::new(swap_field), err)
                        }
                        _ => InputError::at(FieldPath::new(sortie_field), err),
                    })?
            }
            None => options,
        };
        let has_sorties = options.sorties().is_some();
        let revisit = self.revisit.config()?;
        let settings =
            Settings::new(&mission, planner, options, config, revisit).map_err(|err| {
                // `fit` names the return first, then the separation, then the speeds.
                let field = match err {
                    OptionsError::TooManyPeriods { .. } | OptionsError::Period { .. } => "speeds",
                    OptionsError::Separation { .. } => "separation_epochs",
                    OptionsError::SortieEpochs { .. }
                    | OptionsError::SortieCount { .. }
                    | OptionsError::SortieReach { .. } => sortie_field,
                    OptionsError::SwapEpochs { .. } => swap_field,
                    OptionsError::Unsupported { .. } if has_sorties => sortie_field,
                    OptionsError::Unsupported { .. } if return_to_start => "return_to_start",
                    OptionsError::Unsupported { .. } if separation > 0 => "separation_epochs",
                    OptionsError::Unsupported { .. } => "speeds",
                };
                InputError::at(FieldPath::new(field), err)
            })?;
        let settings = match self.target_gap_pct {
            Some(pct) => settings.with_target_gap(
                TargetGap::new(pct)
                    .map_err(|err| InputError::at(FieldPath::new("target_gap_pct"), err))?,
            ),
            None => settings,
        };
        let time_limit = self.time_limit_s.map(time_limit_of).transpose()?;
        if planner != Planner::Paper {
            // The territory search keeps a distance map and an assignment pair per (UAV,
            // free cell); the decoder GA, on small maps, a genome per individual.
            let pair_bytes = REVISIT_BYTES_PER_PAIR
                .saturating_mul(n_uavs)
                .saturating_mul(n_free);
            if pair_bytes > MAX_GENOME_BYTES {
                return Err(InputError::at(
                    FieldPath::new("uavs"),
                    format!(
                        "uavs x free cells is {}; at most {} is accepted for this planner \
                         (use fewer UAVs or a smaller map)",
                        n_uavs * n_free,
                        MAX_GENOME_BYTES / REVISIT_BYTES_PER_PAIR
                    ),
                ));
            }
            let revisit = settings.revisit().parameters();
            let decoder_bytes = (revisit.decoder_population as u64)
                .saturating_mul(n_uavs)
                .saturating_mul(n_free.min(revisit.decoder_max_cells as u64));
            if decoder_bytes > MAX_GENOME_BYTES {
                return Err(InputError::at(
                    FieldPath::new("revisit").key("population"),
                    format!(
                        "population x uavs x free cells is {decoder_bytes}; at most \
                         {MAX_GENOME_BYTES} is accepted"
                    ),
                ));
            }
        }
        let geo = placed.geo;
        if let Some(geo) = &geo {
            let grid = mission.grid();
            geo.check_extent(grid.height(), grid.width())
                .map_err(|err| InputError::at(FieldPath::new("geo"), err))?;
        }
        Ok(PlanInput {
            mission,
            settings,
            geo,
            field: placed.field,
            flight,
            time_limit,
        })
    }
}

impl CreateJobRequest {
    /// The battery limits, `(endurance per UAV or for all, swap)` in epochs, from
    /// `sortie_epochs` and `swap_epochs`, or `endurance_s` and `swap_s` through `epoch_s`,
    /// the seconds an epoch lasts in a georeferenced mission; `None` without limits.
    ///
    /// # Errors
    /// An [`InputError`] naming the field: seconds without a georeference or out of range,
    /// epochs and seconds that disagree, a swap without an endurance.
    fn sortie_limits(&self, epoch_s: Option<f64>) -> Result<Option<(Vec<u32>, u32)>, InputError> {
        let seconds = |name: &'static str, value: f64| -> Result<f64, InputError> {
            let Some(epoch_s) = epoch_s else {
                return Err(InputError::at(
                    FieldPath::new(name),
                    "needs a georeferenced mission (geo or field), which gives the cell size \
                     and speed; give epochs instead",
                ));
            };
            if !(value.is_finite() && value > 0.0 && value <= MAX_SORTIE_S) {
                return Err(InputError::at(
                    FieldPath::new(name),
                    format!(
                        "must be a number of seconds above 0 and at most {MAX_SORTIE_S}, got \
                         {value}"
                    ),
                ));
            }
            // A hair of tolerance so that a whole number of epochs given in seconds stays whole.
            Ok(value / epoch_s)
        };
        let from_seconds = self
            .endurance_s
            .map(|value| seconds("endurance_s", value))
            .transpose()?
            .map(|epochs| (epochs + 1e-9).floor().min(f64::from(u32::MAX)) as u32);
        let endurance = match (&self.sortie_epochs, from_seconds) {
            (Some(given), Some(epochs)) => {
                let given = given.limits();
                if given.iter().any(|&e| e != epochs) {
                    return Err(InputError::at(
                        FieldPath::new("endurance_s"),
                        format!(
                            "is {epochs} epochs at the mission's speed, but sortie_epochs gives \
                             {given:?}; give one of them"
                        ),
                    ));
                }
                Some(given)
            }
            (Some(given), None) => Some(given.limits()),
            (None, Some(epochs)) => Some(vec![epochs]),
            (None, None) => None,
        };
        let swap_from_seconds = self
            .swap_s
            .map(|value| {
                if value == 0.0 {
                    Ok(0.0)
                } else {
                    seconds("swap_s", value)
                }
            })
            .transpose()?
            .map(|epochs| (epochs - 1e-9).ceil().clamp(0.0, f64::from(u32::MAX)) as u32);
        let swap = match (self.swap_epochs, swap_from_seconds) {
            (Some(given), Some(epochs)) if given != epochs => {
                return Err(InputError::at(
                    FieldPath::new("swap_s"),
                    format!(
                        "is {epochs} epochs at the mission's speed, but swap_epochs gives \
                         {given}; give one of them"
                    ),
                ));
            }
            (given, from_seconds) => given.or(from_seconds),
        };
        match (endurance, swap) {
            (Some(endurance), swap) => Ok(Some((endurance, swap.unwrap_or(0)))),
            (None, Some(_)) => Err(InputError::at(
                FieldPath::new(if self.swap_epochs.is_some() {
                    "swap_epochs"
                } else {
                    "swap_s"
                }),
                "a battery swap needs a sortie limit (sortie_epochs or endurance_s)",
            )),
            (None, None) => Ok(None),
        }
    }
}

impl MapSpec {
    /// Neither rows nor a name: the map of a mission with a field.
    pub fn is_empty(&self) -> bool {
        self.rows.is_none() && self.name.is_none()
    }

    /// The grid of this map.
    ///
    /// # Errors
    /// An [`InputError`] for a map that is neither or both forms, an unknown built-in name, or
    /// rows that do not parse (naming the row and column).
    pub(crate) fn grid(&self) -> Result<Grid, InputError> {
        match (&self.rows, &self.name) {
            (Some(rows), None) => Grid::from_rows(rows).map_err(|err| {
                let whole = matches!(
                    err.kind,
                    ParseErrorKind::Empty
                        | ParseErrorKind::NoFreeCell
                        | ParseErrorKind::TooLarge { .. }
                );
                let rows = FieldPath::new("map").key("rows");
                if whole {
                    InputError::at(rows, err.kind)
                } else {
                    let row = rows.index(err.line - 1);
                    let detail = format!("{row}, column {}: {}", err.column, err.kind);
                    InputError::with_detail(row, detail)
                }
            }),
            (None, Some(name)) => {
                let map = crate::maps::builtin(name).ok_or_else(|| {
                    let names: Vec<&str> = crate::maps::BUILTIN.iter().map(|m| m.name).collect();
                    InputError::at(
                        FieldPath::new("map").key("name"),
                        format!(
                            "no built-in map {name:?}; choose one of {}",
                            names.join(", ")
                        ),
                    )
                })?;
                map.grid()
                    .map_err(|err| InputError::at(FieldPath::new("map").key("name"), err))
            }
            (Some(_), Some(_)) => Err(InputError::at(
                FieldPath::new("map"),
                "give either rows or name, not both",
            )),
            (None, None) => Err(InputError::at(
                FieldPath::new("map"),
                "give rows (an array of strings of '.' and '#') or the name of a built-in map, or a field instead",
            )),
        }
    }
}

fn mission_error(err: MissionError) -> InputError {
    let path = match &err {
        MissionError::NoUavs
        | MissionError::TooManyUavs { .. }
        | MissionError::MoreUavsThanCells { .. } => FieldPath::new("uavs"),
        MissionError::TooManyStarts { .. } | MissionError::DefaultStartOnObstacle { .. } => {
            FieldPath::new("starts")
        }
        MissionError::StartOutOfBounds { uav, .. }
        | MissionError::StartOnObstacle { uav, .. }
        | MissionError::SharedStart { uav, .. } => FieldPath::new("starts").index(*uav),
        MissionError::Unreachable { .. } => FieldPath::new("map"),
    };
    InputError::at(path, err)
}

#[cfg(test)]
mod tests;
