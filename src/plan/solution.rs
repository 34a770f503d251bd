//! A plan: each UAV's cell at every epoch, with its coverage, bounds and run statistics.
//!
//! No I/O and no clock here; the caller measures elapsed time.

use std::sync::atomic::AtomicBool;

use super::bounds::Bounds;
use super::ga::{ConfigError, Engine, GaConfig, Progress, StopReason};
use super::grid::Cell;
use super::mission::Mission;

/// The planners gaswarm offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Planner {
    /// The paper's GA: fixed movement maps, no UAV re-enters a cell it visited.
    Paper,
}

impl Planner {
    pub const ALL: [Planner; 1] = [Planner::Paper];

    pub fn name(self) -> &'static str {
        match self {
            Planner::Paper => "paper",
        }
    }

    /// Parses a planner name.
    pub fn from_name(name: &str) -> Option<Planner> {
        Planner::ALL
            .into_iter()
            .find(|planner| planner.name() == name)
    }

    /// The movement rules the planner's plans obey.
    pub fn rules(self) -> Rules {
        match self {
            Planner::Paper => Rules::Paper,
        }
    }
}

/// Movement rules a plan must obey.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rules {
    /// No UAV re-enters a cell it visited before.
    Paper,
    /// UAVs may fly over cells they visited before.
    Revisit,
}

/// One UAV's cells, one per epoch from 0 to the plan's epochs; `cells[0]` is its start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Trajectory {
    pub uav: usize,
    pub cells: Vec<Cell>,
}

/// How the plan was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlanStats {
    pub generations: u32,
    /// The generation in which the final best was first held.
    pub best_generation: u32,
    pub evaluations: u64,
    pub seed: u64,
    pub stop: StopReason,
}

/// A plan for a mission.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub planner: Planner,
    /// Whether every free cell is visited.
    pub covered: bool,
    /// The makespan: every trajectory has `epochs + 1` cells.
    pub epochs: u32,
    pub bounds: Bounds,
    /// Free cells no UAV visits, row-major.
    pub unvisited: Vec<Cell>,
    pub n_free: usize,
    pub trajectories: Vec<Trajectory>,
    pub stats: PlanStats,
    /// Why the plan does not cover the map, when it does not.
    pub note: Option<String>,
}

impl Plan {
    /// Proven optimal: covered in the lower bound of epochs.
    pub fn optimal(&self) -> bool {
        self.covered && self.epochs == self.bounds.lower
    }

    /// Share of free cells visited, in [0, 1].
    pub fn coverage(&self) -> f64 {
        (self.n_free - self.unvisited.len()) as f64 / self.n_free as f64
    }

    /// Gap between epochs and the lower bound, in percent of the lower bound.
    pub fn gap_percent(&self) -> Option<f64> {
        match (self.covered, self.bounds.lower) {
            (false, _) => None,
            (true, 0) => Some(0.0),
            (true, lower) => {
                Some(100.0 * (f64::from(self.epochs) - f64::from(lower)) / f64::from(lower))
            }
        }
    }
}

/// Plans a mission with the paper's GA.
///
/// `cancel` stops the run at the next generation (the plan is then the best so far);
/// `progress` is called once per generation.
///
/// # Errors
/// A [`ConfigError`] for a GA parameter out of range.
pub fn plan_paper(
    mission: &Mission,
    config: &GaConfig,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Result<Plan, ConfigError> {
    let engine = Engine::new(mission, config.clone())?;
    let bounds = engine.bounds();
    let sim = engine.simulator().clone();
    let run = engine.run(cancel, progress);
    let (outcome, cells, unvisited) = sim.trajectories(&run.best_genes);
    let covered = outcome.covered();
    let note = (!covered).then(|| {
        format!(
            "{} free cells are left unvisited: under the paper's rules no UAV may re-enter a \
             cell it has visited, so dead ends and corners can trap UAVs; try more UAVs, \
             more generations, or a planner that allows revisits",
            unvisited.len()
        )
    });
    Ok(Plan {
        planner: Planner::Paper,
        covered,
        epochs: outcome.epochs,
        bounds,
        unvisited,
        n_free: mission.grid().n_free(),
        trajectories: cells
            .into_iter()
            .enumerate()
            .map(|(uav, cells)| Trajectory { uav, cells })
            .collect(),
        stats: PlanStats {
            generations: run.generations,
            best_generation: run.best_generation,
            evaluations: run.evaluations,
            seed: config.seed,
            stop: run.stop,
        },
        note,
    })
}
