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
    /// Territories balanced by memetic local search, coverage routes that may revisit
    /// cells, and time deconfliction.
    Revisit,
    /// The constructive baseline: balanced territories and greedy routes, no search.
    Greedy,
}

impl Planner {
    pub const ALL: [Planner; 3] = [Planner::Paper, Planner::Revisit, Planner::Greedy];

    pub fn name(self) -> &'static str {
        match self {
            Planner::Paper => "paper",
            Planner::Revisit => "revisit",
            Planner::Greedy => "greedy",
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
            Planner::Revisit | Planner::Greedy => Rules::Revisit,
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

/// Options beyond the paper's setting.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Every UAV flies back to its start; the makespan includes the flight back.
    pub return_to_start: bool,
    /// Per UAV, its period: a UAV of period `p` (speed `1/p`) moves only in epochs divisible
    /// by `p`. Missing entries are 1.
    pub periods: Vec<u32>,
}

/// The largest accepted UAV period (slowest speed 1/16).
pub const MAX_PERIOD: u32 = 16;

/// Why plan options do not fit a mission or planner.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OptionsError {
    #[error("{n_periods} speeds given for {n_uavs} UAVs")]
    TooManyPeriods { n_periods: usize, n_uavs: usize },
    #[error("speed of UAV {uav}: the period must be between 1 and {max}, got {period}", max = MAX_PERIOD)]
    Period { uav: usize, period: u32 },
    #[error("the {planner} planner cannot {what}; use the revisit or greedy planner")]
    Unsupported {
        planner: &'static str,
        what: &'static str,
    },
}

impl PlanOptions {
    /// The period of UAV `uav`.
    pub fn period(&self, uav: usize) -> u32 {
        self.periods.get(uav).copied().unwrap_or(1)
    }

    /// Whether the options are those of the paper (no return, all at speed 1).
    pub fn is_paper(&self) -> bool {
        !self.return_to_start && self.periods.iter().all(|&p| p == 1)
    }

    /// Checks the options against a mission and planner.
    ///
    /// # Errors
    /// An [`OptionsError`] naming the UAV or option at fault.
    pub fn validate(&self, n_uavs: usize, planner: Planner) -> Result<(), OptionsError> {
        if self.periods.len() > n_uavs {
            return Err(OptionsError::TooManyPeriods {
                n_periods: self.periods.len(),
                n_uavs,
            });
        }
        if let Some((uav, &period)) = self
            .periods
            .iter()
            .enumerate()
            .find(|&(_, &p)| !(1..=MAX_PERIOD).contains(&p))
        {
            return Err(OptionsError::Period { uav, period });
        }
        if planner == Planner::Paper {
            if self.return_to_start {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "return to start (its UAVs never re-enter a cell)",
                });
            }
            if !self.is_paper() {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "fly UAVs at different speeds",
                });
            }
        }
        Ok(())
    }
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
    /// The options the plan was made under.
    pub options: PlanOptions,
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
        options: PlanOptions::default(),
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

/// Everything a planner needs besides the mission.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub planner: Planner,
    pub options: PlanOptions,
    /// The paper planner's parameters; its `seed` seeds every planner.
    pub ga: GaConfig,
    pub revisit: super::revisit::RevisitConfig,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            planner: Planner::Paper,
            options: PlanOptions::default(),
            ga: GaConfig::default(),
            revisit: super::revisit::RevisitConfig::default(),
        }
    }
}

/// Why settings are invalid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SettingsError {
    #[error(transparent)]
    Ga(#[from] ConfigError),
    #[error(transparent)]
    Options(#[from] OptionsError),
}

impl Settings {
    /// Checks the settings against a mission without planning.
    ///
    /// # Errors
    /// The first parameter or option out of range.
    pub fn validate(&self, mission: &Mission) -> Result<(), SettingsError> {
        self.options.validate(mission.n_uavs(), self.planner)?;
        self.ga.validate()?;
        Ok(())
    }
}

/// Plans a mission with the planner the settings name: the one entry point of the core.
///
/// # Errors
/// A [`SettingsError`] for invalid settings.
pub fn solve(
    mission: &Mission,
    settings: &Settings,
    cancel: &AtomicBool,
    progress: impl FnMut(&Progress),
) -> Result<Plan, SettingsError> {
    settings.validate(mission)?;
    Ok(match settings.planner {
        Planner::Paper => plan_paper(mission, &settings.ga, cancel, progress)?,
        planner => super::revisit::plan_revisit(
            mission,
            planner,
            &settings.options,
            &settings.revisit,
            settings.ga.seed,
            cancel,
            progress,
        )?,
    })
}
