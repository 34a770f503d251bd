//! The plan JSON: [`PlanView`] and its parts, made from a core [`Plan`] and read back into one.
//! The CLI, the store and HTTP all emit the same plan JSON through [`PlanView`].

use serde::{Deserialize, Serialize};

use crate::plan::{Cell, Plan, PlanOptions, Planner, StopReason};

/// A cell as `[row, col]`.
pub type CellView = [usize; 2];

pub(crate) fn cell_view(cell: Cell) -> CellView {
    [cell.row, cell.col]
}

pub(crate) fn cell_from_view(view: CellView) -> Cell {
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
    /// The plan's separation `k` in epochs: no UAV is in a cell another UAV was in within
    /// the last `k` epochs (0: never two in one cell, no swaps).
    #[serde(default)]
    pub separation_epochs: u32,
    /// With battery limits: the most epochs one sortie may last, one for all UAVs or one per
    /// UAV; empty without.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sortie_epochs: Vec<u32>,
    /// With battery limits: the fewest epochs on the ground between two sorties.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swap_epochs: Option<u32>,
    pub stats: StatsView,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// For a georeferenced mission: each UAV's expected drift from the plan in real flight
    /// and the time margin its altitude layer and the separation give it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<DriftView>,
}

/// How far real flight can drift from the plan, and how much drift the plan can take.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftView {
    /// The plan's separation, in epochs.
    pub separation_epochs: u32,
    /// The margin the separation guarantees to UAVs on one altitude layer, in seconds.
    pub guaranteed_margin_s: f64,
    pub epoch_s: f64,
    /// The spread of the UAVs' starts assumed, in seconds.
    pub start_spread_s: f64,
    pub uavs: Vec<UavDriftView>,
    /// One line per UAV whose drift can exceed its margin.
    pub warnings: Vec<String>,
}

/// One UAV's drift and margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavDriftView {
    pub uav: usize,
    pub altitude_m: f64,
    /// How late the UAV can be at the end of its route, in seconds.
    pub expected_drift_s: f64,
    /// The time before it can come within a cell of another UAV on its layer, in seconds;
    /// null when no other UAV on its layer flies over any of its cells.
    pub margin_s: Option<f64>,
    /// The UAV on its layer that the margin is to.
    pub closest_uav: Option<usize>,
    /// Its drift or the closest UAV's, plus the start spread, can exceed the margin.
    pub warning: bool,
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
    /// Absent from plans stored before the release bound existed.
    #[serde(default)]
    pub release: u32,
    /// Absent from plans stored before the timed bound existed.
    #[serde(default)]
    pub timed: u32,
    /// The sortie bound; 0 without battery limits.
    #[serde(default)]
    pub sortie: u32,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavPathView {
    pub uav: usize,
    pub start: CellView,
    /// `cells[t]` is the UAV's cell at epoch `t`; a wait repeats the cell.
    pub cells: Vec<CellView>,
    /// With battery limits: its sorties as `[first_epoch, last_epoch]`, on its start at both
    /// ends; between them it is on its start changing its battery.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sorties: Vec<[u32; 2]>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatsView {
    pub generations: u32,
    pub best_generation: u32,
    pub evaluations: u64,
    pub elapsed_ms: u64,
    /// Milliseconds from the start of the run to the first report of its best plan.
    #[serde(default)]
    pub time_to_best_ms: u64,
    pub seed: u64,
    pub stop_reason: StopReasonView,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReasonView {
    LowerBound,
    Generations,
    TargetGap,
    Cancelled,
    TimeLimit,
}

impl From<StopReason> for StopReasonView {
    fn from(stop: StopReason) -> Self {
        match stop {
            StopReason::LowerBound => StopReasonView::LowerBound,
            StopReason::Generations => StopReasonView::Generations,
            StopReason::TargetGap => StopReasonView::TargetGap,
            StopReason::Cancelled => StopReasonView::Cancelled,
            StopReason::TimeLimit => StopReasonView::TimeLimit,
        }
    }
}

impl PlanView {
    /// The JSON view of a plan; `elapsed_ms` (the run's time) and `time_to_best_ms` (from
    /// its start to the first report of its best plan) are measured by the caller: the core
    /// has no clock.
    pub fn new(plan: &Plan, elapsed_ms: u64, time_to_best_ms: u64) -> PlanView {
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
                release: plan.bounds.release,
                timed: plan.bounds.timed,
                sortie: plan.bounds.sortie,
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
                    sorties: t.sorties.iter().map(|s| [s.first, s.last]).collect(),
                })
                .collect(),
            return_to_start: plan.options.return_to_start(),
            periods: (0..plan.trajectories.len())
                .map(|uav| plan.options.period(uav))
                .collect(),
            separation_epochs: plan.options.separation(),
            sortie_epochs: plan
                .options
                .sorties()
                .map(|limits| limits.endurances().to_vec())
                .unwrap_or_default(),
            swap_epochs: plan.options.sorties().map(|limits| limits.swap()),
            stats: StatsView {
                generations: plan.stats.generations,
                best_generation: plan.stats.best_generation,
                evaluations: plan.stats.evaluations,
                elapsed_ms,
                time_to_best_ms,
                seed: plan.stats.seed,
                stop_reason: plan.stats.stop.into(),
            },
            note: plan.note.clone(),
            drift: None,
        }
    }
}

/// Rebuilds a core [`Plan`] from its JSON view, e.g. to re-check a served plan with
/// [`check_plan`](crate::plan::check::check_plan). `n_free` comes from the mission.
///
/// # Errors
/// When the planner name is unknown or a period is out of range.
pub fn plan_from_view(view: &PlanView, n_free: usize) -> Result<Plan, String> {
    let planner = Planner::from_name(&view.planner)
        .ok_or_else(|| format!("unknown planner {:?}", view.planner))?;
    let options = PlanOptions::new(view.return_to_start, view.periods.clone())
        .and_then(|options| options.with_separation(view.separation_epochs))
        .and_then(|options| match view.swap_epochs {
            Some(swap) => options.with_sorties(view.sortie_epochs.clone(), swap),
            None => Ok(options),
        })
        .map_err(|err| err.to_string())?;
    Ok(Plan {
        planner,
        covered: view.covered,
        epochs: view.epochs,
        bounds: crate::plan::Bounds {
            count: view.bounds.count,
            distance: view.bounds.distance,
            parity: view.bounds.parity,
            reach: view.bounds.reach,
            release: view.bounds.release,
            timed: view.bounds.timed,
            sortie: view.bounds.sortie,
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
                sorties: path
                    .sorties
                    .iter()
                    .map(|&[first, last]| crate::plan::Sortie { first, last })
                    .collect(),
            })
            .collect(),
        options,
        stats: crate::plan::PlanStats {
            generations: view.stats.generations,
            best_generation: view.stats.best_generation,
            evaluations: view.stats.evaluations,
            seed: view.stats.seed,
            stop: match view.stats.stop_reason {
                StopReasonView::LowerBound => StopReason::LowerBound,
                StopReasonView::Generations => StopReason::Generations,
                StopReasonView::TargetGap => StopReason::TargetGap,
                StopReasonView::Cancelled => StopReason::Cancelled,
                StopReasonView::TimeLimit => StopReason::TimeLimit,
            },
        },
        note: view.note.clone(),
    })
}
