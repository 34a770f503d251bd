//! A plan: each UAV's cell at every epoch, with its coverage, bounds and run statistics;
//! and what every planner reports while it runs (`Progress`) and why it stopped
//! (`StopReason`).
//!
//! Plain data that every planner returns and none owns, and [`Stop`], the one way a caller
//! asks a run to end early. No I/O and no clock here; the caller measures elapsed time and
//! turns a deadline into a stop request.

use std::sync::atomic::{AtomicBool, Ordering};

use super::bounds::Bounds;
use super::grid::Cell;
use super::options::PlanOptions;
use super::planner::Planner;

/// Progress of a run. The paper planner reports it once per generation (and once for the
/// initial population); the revisit and greedy planners once per round of restarts, then
/// once per generation of the decoder GA, counting on from the rounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Generations (or rounds) completed; 0 is the initial population.
    pub generation: u32,
    /// The generation limit (or the rounds planned so far, plus the decoder's generations).
    pub generations: u32,
    /// The best fitness so far: the paper's fitness, or the best plan's epochs.
    pub best_fitness: u32,
    /// Simulations (or route evaluations and simulations) run so far.
    pub evaluations: u64,
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The best plan reached the lower bound: it is optimal.
    LowerBound,
    /// The generation limit was reached (or the planned rounds of restarts ran out).
    Generations,
    /// The best plan came within the mission's target gap of the lower bound
    /// (`TargetGap`), short of the bound itself.
    TargetGap,
    /// The caller asked the run to stop.
    Cancelled,
    /// The caller's time budget ran out. The core never reports it (it has no clock): a run
    /// stopped by its caller ends `Cancelled`, and a caller that raised the stop for the
    /// mission's time limit names the reason with [`Plan::stopped_for_time`].
    TimeLimit,
}

/// A request to stop a run early, set from outside the core: a user's cancel, the job's
/// deadline and a shutdown all raise the same flag.
///
/// Every loop of a planner that can run long checks it after a bounded chunk of work (one
/// simulation, one route, one epoch of deconfliction, one breadth-first search), so a run
/// ends within about one such chunk of the request. Reading it is one relaxed atomic load
/// and changes nothing while the flag is down: a run that is never stopped makes the same
/// plan as one that checks nothing.
#[derive(Clone, Copy, Debug)]
pub struct Stop<'a>(&'a AtomicBool);

/// The flag of [`Stop::never`], which nothing raises.
static NEVER: AtomicBool = AtomicBool::new(false);

impl<'a> Stop<'a> {
    /// A stop request read from `flag`.
    pub fn new(flag: &'a AtomicBool) -> Stop<'a> {
        Stop(flag)
    }

    /// A request that never comes.
    pub fn never() -> Stop<'static> {
        Stop(&NEVER)
    }

    /// Whether the run was asked to stop.
    pub fn requested(self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// One UAV's cells, one per epoch from 0 to the plan's epochs; `cells[0]` is its start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Trajectory {
    pub uav: usize,
    pub cells: Vec<Cell>,
    /// With battery limits: the UAV's sorties in order, each from its take-off to its
    /// landing, both on its start; it is off its start only inside one. Empty without.
    pub sorties: Vec<Sortie>,
}

/// One sortie: the UAV is on its start at epoch `first` and takes off after it, and lands
/// back on its start at epoch `last`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sortie {
    pub first: u32,
    pub last: u32,
}

impl Sortie {
    /// Its length in epochs, take-off to landing.
    pub fn epochs(self) -> u32 {
        self.last.saturating_sub(self.first)
    }
}

/// How the plan was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlanStats {
    /// Generations run; for the revisit and greedy planners, rounds of restarts plus the
    /// decoder GA's generations.
    pub generations: u32,
    /// The paper planner: the generation in which the final best was first held. The
    /// revisit and greedy planners do not track when their best was found and report
    /// `generations` here.
    pub best_generation: u32,
    /// Simulations run; for the revisit and greedy planners, route evaluations plus the
    /// decoder GA's simulations.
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
    /// The options the plan was made under.
    pub options: PlanOptions,
    pub stats: PlanStats,
    /// Why the plan does not cover the map, when it does not.
    pub note: Option<String>,
}

impl Plan {
    /// The plan of a run its caller stopped at the mission's time limit: a run stopped early
    /// ends `TimeLimit` instead of `Cancelled`. Other reasons stay (the run ended by itself
    /// before the stop reached it).
    #[must_use]
    pub fn stopped_for_time(mut self) -> Plan {
        if self.stats.stop == StopReason::Cancelled {
            self.stats.stop = StopReason::TimeLimit;
        }
        self
    }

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
