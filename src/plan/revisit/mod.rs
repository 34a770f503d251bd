//! The revisit and greedy planners: UAVs may fly over cells they visited before.
//!
//! A plan is built in three layers. Territories assign every free cell to a UAV
//! (`territory`, or `split`, which cuts one covering tour of the whole map). Each UAV's
//! route covers its territory greedily and is shortened by 2-opt and Or-opt (`route`).
//! Deconfliction times the routes into epochs without collisions (`deconflict`), and with
//! battery limits cuts them into sorties as it flies them (the territory search weighs the
//! cost of those sorties, `sortie`). One
//! restart builds one such plan (`restart`); this module runs the restarts and keeps the
//! best.
//!
//! The greedy planner builds one plan: territories grown once from the starts, with no
//! search over them; only while that plan is incomplete (UAVs that block each other in
//! crowded spaces) does it try further rounds of restarts. The revisit planner searches:
//! each restart takes its starting partition by restart number modulo 3 (grown by a
//! balanced breadth-first search, assigned to the nearest start under capacities and then
//! by a power partition (sectors from a launch pad), or cut from one tour; from a launch
//! pad, sectors by the bearing of the way out besides grown ones), restarts 0 to 2
//! deterministically and later ones jittered; rebalances it over rounds; and runs a local
//! search that moves boundary cells from the UAV with the longest route down to a
//! neighbouring territory while the longer of the two new routes is shorter than the old
//! one (the territory-boundary local search of multi-robot coverage planning), kicked out
//! of its local optima by moving a few cells of the costliest territory at once (until its
//! budget ends, 20 kicks in a row find no better optimum or its routes reach the search's
//! target), with the cells a route flies over handed to its UAV before and after it;
//! the routes that make the makespan are then polished by an iterated local search when
//! they are short (`route::polish_route`), and short routes are balanced against one
//! another by moving first visits and exchanging tails between them (`balance`), kept when
//! their timed plan is better. On small maps without options, when the restarts did not
//! reach the lower bound, the revisit decoder GA (the `ga` engine under `Rules::Revisit`)
//! runs too, and the better plan wins; on maps of up to 128 free cells, up to twice as
//! many restarts run again before it.
//!
//! Restarts run in parallel on the caller's rayon pool, in rounds of four; each draws from
//! its own ChaCha8 streams (see `Planning::search`), and the best plan wins with ties to
//! the lowest restart, so the result does not depend on the number of threads.
//! A stop request reaches every loop of a restart (territory rounds, the boundary local
//! search, each route's construction, 2-opt and Or-opt, deconfliction) and the decoder GA;
//! a restart it cuts short gives no candidate, and the run ends `Cancelled` with the best
//! plan of the restarts that finished, or, when none did, the UAVs at their starts.
//! No I/O here; the folder uses `model` and the `ga` engine, never the paper planner.

mod balance;
mod deconflict;
mod restart;
mod route;
mod sortie;
mod split;
mod territory;
mod tour;

use std::collections::HashMap;
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use crate::plan::ga::{ConfigError, Engine, GaConfig, GaParameters};
use crate::plan::model::graph::{UNREACHABLE, distances};
use crate::plan::model::{
    Bounds, Cell, Mission, MoveTable, Plan, PlanOptions, PlanStats, Planner, Progress, Rules,
    Sortie, Stop, StopReason, TargetGap, Trajectory,
};
use restart::{Candidate, Planning};
pub(crate) use sortie::WEDGE_BYTES;
use sortie::Wedges;
use territory::clustered;

/// Parameters of the revisit planner, not yet validated. Defaults live in
/// [`RevisitParameters::default`] and are the documented CLI and API defaults.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RevisitParameters {
    /// Starting partitions searched by the revisit planner (1 to [`MAX_RESTARTS`]; the
    /// greedy planner ignores it and starts from one). Restarts run in rounds of four, at
    /// most `2^20 / free cells` rounds and at least one (`ROUND_CELLS`): huge fields search
    /// fewer. On maps of up to 128 free cells in the paper's setting (`SMALL_MAP_CELLS`), a
    /// plan still above the lower bound gets up to `SMALL_MAP_ROUNDS` times as many.
    pub restarts: u32,
    /// Route evaluations each restart's local search may spend (at most [`MAX_BUDGET`]),
    /// for swarms of up to 8 UAVs; with `k` > 8 UAVs the searches over paths and (on fields
    /// of up to 4,096 free cells) over closed tours may spend `(k / 8)²` times as many,
    /// while the route cells they build stay capped at `1000 x budget` (see
    /// `restart::swarm_evaluations`).
    pub budget: u64,
    /// The revisit decoder GA (speed 1, no return) runs too on maps up to this many free
    /// cells when the restarts did not reach the lower bound, and the better plan wins.
    pub decoder_max_cells: usize,
    /// The decoder GA's population (2 to [`crate::plan::ga::MAX_POPULATION`]).
    pub decoder_population: usize,
    /// The decoder GA's generation limit (at most [`crate::plan::ga::MAX_GENERATIONS`]).
    pub decoder_generations: u32,
}

impl Default for RevisitParameters {
    fn default() -> Self {
        RevisitParameters {
            restarts: 24,
            budget: 4000,
            decoder_max_cells: 400,
            decoder_population: 300,
            decoder_generations: 200,
        }
    }
}

/// The most restarts accepted.
pub const MAX_RESTARTS: u32 = 1024;

/// The largest local-search budget accepted, in route evaluations per restart.
pub const MAX_BUDGET: u64 = 10_000_000;

/// The decoder GA's tournament size and elites, where its population allows them.
const DECODER_TOURNAMENT: usize = 3;
const DECODER_ELITES: usize = 2;

/// Validated parameters of the revisit planner, with the decoder GA's configuration built
/// from them, so planning cannot fail on settings.
#[derive(Clone, Debug, PartialEq)]
pub struct RevisitConfig {
    parameters: RevisitParameters,
    /// The decoder GA, seeded at planning time with the mission's seed.
    decoder: GaConfig,
    /// The search stops once its best plan is within this gap of the lower bound (the
    /// decoder GA's too).
    target_gap: TargetGap,
}

impl Default for RevisitConfig {
    /// The documented defaults, which are valid.
    fn default() -> Self {
        RevisitConfig::new(RevisitParameters::default()).expect("the defaults are in range")
    }
}

impl RevisitConfig {
    /// Validates the parameters and builds the decoder GA's configuration: the GA defaults
    /// with the given population and generations, and a tournament size and elites that
    /// the population can hold (3 and 2, fewer for populations below 4). The population
    /// and generations are checked by [`GaConfig::new`], in the GA's ranges.
    ///
    /// # Errors
    /// A [`ConfigError`] whose `field` is the API name of the parameter out of range
    /// (`restarts`, `budget`, `population`, `generations`).
    pub fn new(parameters: RevisitParameters) -> Result<RevisitConfig, ConfigError> {
        let fail = |field, problem: String| Err(ConfigError { field, problem });
        if !(1..=MAX_RESTARTS).contains(&parameters.restarts) {
            return fail(
                "restarts",
                format!(
                    "must be between 1 and {MAX_RESTARTS}, got {}",
                    parameters.restarts
                ),
            );
        }
        if parameters.budget > MAX_BUDGET {
            return fail(
                "budget",
                format!("must be at most {MAX_BUDGET}, got {}", parameters.budget),
            );
        }
        // The tournament and elites follow the population, so only the population and the
        // generations can be out of range; the GA names them as the API does.
        let population = parameters.decoder_population;
        let decoder = GaConfig::new(GaParameters {
            population,
            generations: parameters.decoder_generations,
            tournament_size: DECODER_TOURNAMENT.min(population),
            elites: DECODER_ELITES.min(population.saturating_sub(1)),
            ..GaParameters::default()
        })?;
        Ok(RevisitConfig {
            parameters,
            decoder,
            target_gap: TargetGap::default(),
        })
    }

    /// The parameters, all in range.
    pub fn parameters(&self) -> &RevisitParameters {
        &self.parameters
    }

    /// The gap to the lower bound at which the search stops (0 unless set).
    pub fn target_gap(&self) -> TargetGap {
        self.target_gap
    }

    /// The same parameters, stopping (the restarts and the decoder GA) once the best plan is
    /// within `target_gap` of the lower bound.
    #[must_use]
    pub fn with_target_gap(mut self, target_gap: TargetGap) -> RevisitConfig {
        self.target_gap = target_gap;
        self.decoder = self.decoder.with_target_gap(target_gap);
        self
    }
}

/// Restarts searched in parallel per round; the run may stop at the lower bound between
/// rounds.
const RESTARTS_PER_ROUND: u32 = 4;

/// Free cells times rounds of restarts a plan may take: 80 rounds on 128 x 128, one on
/// a million cells.
const ROUND_CELLS: usize = 1 << 20;

/// Rounds of restarts tried beyond the configured ones while no plan is complete.
const EXTRA_ROUNDS: u32 = 8;

/// On maps of up to `SMALL_MAP_CELLS` free cells in the paper's setting, the most rounds
/// of restarts, as a multiple of the configured ones, while the best plan is above the
/// lower bound (or the target gap).
const SMALL_MAP_ROUNDS: u32 = 3;

/// The largest maps, in free cells, that get `SMALL_MAP_ROUNDS`.
const SMALL_MAP_CELLS: usize = 128;

/// Plans a mission with the revisit planner (or, with `Planner::Greedy`, the constructive
/// baseline). `cancel` stops the run within one route's or one simulation's work (see the
/// module's notes); `progress` is called after each round, with rounds as generations and
/// the best epochs as fitness, then after each decoder generation, counting on.
pub(crate) fn plan_revisit(
    mission: &Mission,
    planner: Planner,
    options: &PlanOptions,
    config: &RevisitConfig,
    seed: u64,
    cancel: &AtomicBool,
    mut progress: impl FnMut(&Progress),
) -> Plan {
    let stop = Stop::new(cancel);
    let table = MoveTable::new(mission.grid());
    let grid = mission.grid();
    let starts: Vec<u32> = mission
        .starts()
        .iter()
        .map(|&s| table.dense_of(grid.index(s)).expect("starts are free") as u32)
        .collect();
    let periods: Vec<u32> = (0..starts.len()).map(|uav| options.period(uav)).collect();
    let bounds = Bounds::with_options(mission, options);
    // The search stops at a plan this short: the lower bound, or more under a target gap.
    let target_epochs = config.target_gap.target_epochs(bounds.lower);
    let reached = |epochs: u32| {
        if epochs <= bounds.lower {
            Some(StopReason::LowerBound)
        } else if epochs <= target_epochs {
            Some(StopReason::TargetGap)
        } else {
            None
        }
    };
    // Generous: every UAV could fly its whole territory twice over, at its speed, waiting
    // out the separation at every step (an epoch cap, so additive: the trajectories are
    // kept epoch by epoch).
    let max_period = u64::from(periods.iter().copied().max().unwrap_or(1));
    let slowest = max_period + u64::from(options.separation());
    let mut max_epochs = (4 * table.n_free() as u64 + 16) * slowest;
    if let Some(limits) = options.sorties() {
        // Sorties add flights home and swaps: room for one sortie per quarter endurance of
        // that flying, each with its swap and a round trip.
        let shortest = (0..starts.len())
            .map(|uav| u64::from(limits.endurance(uav)))
            .min()
            .unwrap_or(1);
        let n_sorties = max_epochs / (shortest / 4).max(1) + 16;
        max_epochs += n_sorties * (u64::from(limits.swap()) + shortest);
    }
    let max_epochs = u32::try_from(max_epochs).unwrap_or(u32::MAX);
    let distances: Vec<Vec<u32>> = starts.iter().map(|&s| distances(&table, &[s])).collect();
    // Every cell is reachable from some start (the mission says so), but the starts may
    // lie in separate regions.
    let connected = distances[0].iter().all(|&d| d != UNREACHABLE);
    let petal_ranks = starts.iter().map(|_| OnceLock::new()).collect();
    let fan_ranks = starts.iter().map(|_| OnceLock::new()).collect();
    let planning = Planning {
        distances,
        assign_order: OnceLock::new(),
        straight_lines: OnceLock::new(),
        sectors: OnceLock::new(),
        geodesic_sectors: OnceLock::new(),
        pad: connected && clustered(&table, &starts),
        table,
        starts,
        periods,
        options,
        max_epochs,
        target_epochs: u64::from(target_epochs),
        connected,
        stop,
        wedges: Wedges::default(),
        petal_ranks,
        fan_ranks,
    };
    let (restarts, local_search) = match planner {
        Planner::Greedy => (1, false),
        _ => (config.parameters.restarts, true),
    };
    // A fixed round size keeps the work done, and so every statistic, the same on any
    // number of threads.
    let batch = RESTARTS_PER_ROUND;
    // Huge fields get fewer rounds (at least one), so a plan stays within minutes.
    let affordable = u32::try_from(ROUND_CELLS / planning.table.n_free().max(1))
        .unwrap_or(u32::MAX)
        .max(1);
    let rounds = restarts.div_ceil(batch).min(affordable);
    // On tiny maps in the paper's setting, where a round costs little, a plan above the
    // lower bound gets up to `SMALL_MAP_ROUNDS` times the rounds.
    let small = planner == Planner::Revisit
        && options.moves_as_in_paper()
        && planning.table.n_free() <= SMALL_MAP_CELLS;
    let deeper = if small {
        rounds
            .saturating_mul(SMALL_MAP_ROUNDS)
            .min(affordable.max(rounds))
    } else {
        rounds
    };
    let mut best: Option<Candidate> = None;
    let mut evaluations = 0;
    let mut done_rounds = 0;
    let mut reason = StopReason::Generations;
    // Rounds planned; while no restart has found a complete plan (UAVs that block each
    // other in crowded spaces), a few more rounds are tried.
    let mut planned = rounds;
    let mut round = 0;
    loop {
        if round == planned {
            let incomplete = best.as_ref().is_none_or(|b| !b.complete());
            let above = best.as_ref().is_some_and(|b| b.epochs > target_epochs);
            if (incomplete && planned < rounds + EXTRA_ROUNDS.min(affordable))
                || (above && planned < deeper)
            {
                planned += 1;
            } else {
                break;
            }
        }
        if stop.requested() {
            reason = StopReason::Cancelled;
            break;
        }
        let first = round * batch;
        let last = if round < rounds {
            (first + batch).min(restarts)
        } else {
            first + batch
        };
        round += 1;
        let candidates: Vec<Option<Candidate>> = (first..last)
            .into_par_iter()
            .map(|restart| planning.search(restart, config.parameters.budget, seed, local_search))
            .collect();
        for candidate in candidates.into_iter().flatten() {
            evaluations += candidate.evaluations;
            if best.as_ref().is_none_or(|b| candidate.beats(b)) {
                best = Some(candidate);
            }
        }
        done_rounds = round;
        let best_epochs = best.as_ref().map_or(u32::MAX, |b| b.epochs);
        progress(&Progress {
            generation: done_rounds,
            generations: planned,
            best_fitness: best_epochs,
            evaluations,
        });
        if let Some(reached) = best
            .as_ref()
            .filter(|b| b.complete())
            .and_then(|b| reached(b.epochs))
        {
            reason = reached;
            break;
        }
        // A stop during the round (which may have cut restarts short) ends the run, so even
        // a run of one round reports that it was stopped.
        if stop.requested() {
            reason = StopReason::Cancelled;
            break;
        }
    }
    // Only a stop leaves no candidate: then the UAVs at their starts, so there is a plan.
    let mut best = best.unwrap_or_else(|| planning.at_starts());
    // The decoder GA moves UAVs as the paper does; under a separation its plan is kept only
    // where it happens to keep the separation (always, when no two UAVs share a cell).
    if planner == Planner::Revisit
        && options.moves_as_in_paper()
        && planning.table.n_free() <= config.parameters.decoder_max_cells
        && reason != StopReason::Cancelled
        && best.epochs > target_epochs
    {
        let decoder = config.decoder.clone().with_seed(seed);
        let engine = Engine::with_rules(mission, &decoder, Rules::Revisit, stop);
        let sim = engine.simulator().clone();
        let run = engine.run(stop, |p| {
            progress(&Progress {
                generation: done_rounds + p.generation,
                generations: planned + p.generations,
                best_fitness: p.best_fitness.min(best.epochs),
                evaluations: evaluations + p.evaluations,
            })
        });
        evaluations += run.evaluations;
        done_rounds += run.generations;
        let (outcome, cells, _) = sim.trajectories(&run.best_genes);
        if outcome.covered()
            && (!best.complete() || outcome.epochs < best.epochs)
            && separated(&cells, options.separation())
        {
            best = Candidate {
                cells: cells
                    .iter()
                    .map(|t| {
                        t.iter()
                            .map(|&c| planning.table.dense_of(grid.index(c)).unwrap_or(0) as u32)
                            .collect()
                    })
                    .collect(),
                epochs: outcome.epochs,
                covered_at: Some(outcome.epochs),
                finished: true,
                sorties: vec![Vec::new(); cells.len()],
                evaluations: 0,
            };
        }
        if run.stop == StopReason::Cancelled {
            reason = StopReason::Cancelled;
        } else if let Some(reached) = reached(best.epochs) {
            reason = reached;
        }
    }
    // With sorties, a plan whose UAVs did not all land, or flew a sortie past its endurance,
    // has no truthful form: the UAVs stay at their starts, with a note.
    let sorties_failed = options.sorties().is_some() && !best.complete();
    if sorties_failed {
        best = planning.at_starts();
    }
    let table = &planning.table;
    let trajectories: Vec<Trajectory> = best
        .cells
        .iter()
        .zip(&best.sorties)
        .enumerate()
        .map(|(uav, (cells, sorties))| Trajectory {
            uav,
            cells: cells.iter().map(|&c| table.cell(c as usize)).collect(),
            sorties: sorties
                .iter()
                .map(|&(first, last)| Sortie { first, last })
                .collect(),
        })
        .collect();
    let mut seen = vec![false; table.n_free()];
    for cells in &best.cells {
        for &cell in cells {
            seen[cell as usize] = true;
        }
    }
    let unvisited: Vec<_> = (0..table.n_free())
        .filter(|&c| !seen[c])
        .map(|c| table.cell(c))
        .collect();
    let covered = unvisited.is_empty();
    let complete = covered && best.finished;
    // A plan that covers the map but could not bring every UAV home is served truthfully as
    // a plan without the flight back, ending at coverage.
    let returned = options.ends_home() && complete;
    let epochs = if covered && !returned {
        best.covered_at.unwrap_or(0)
    } else {
        best.cells[0].len() as u32 - 1
    };
    let plan_options = if returned || options.sorties().is_some() {
        options.clone()
    } else {
        options.clone().without_return()
    };
    let bounds = if plan_options == *options {
        bounds
    } else {
        Bounds::with_options(mission, &plan_options)
    };
    let trajectories = trajectories
        .into_iter()
        .map(|mut t| {
            t.cells.truncate(epochs as usize + 1);
            t
        })
        .collect();
    let note = (!complete).then(|| {
        if sorties_failed && reason != StopReason::Cancelled {
            "the UAVs could not fly every sortie within its endurance (they block each other \
             near their starts or in narrow passages), so this plan keeps them at their \
             starts; try other starts, fewer UAVs or a longer endurance"
                .to_owned()
        } else if reason == StopReason::Cancelled && !covered {
            format!(
                "the run was stopped before it found a complete plan; {} free cells are left \
                 unvisited",
                unvisited.len()
            )
        } else if covered {
            "the UAVs cover the map but could not all get back to their starts (they block \
             each other in narrow passages), so this plan ends at coverage, without the \
             flight back"
                .to_owned()
        } else {
            format!(
                "{} free cells are left unvisited: the UAVs blocked each other within the \
                 epoch limit; try other starts or fewer UAVs",
                unvisited.len()
            )
        }
    });
    Plan {
        planner,
        covered,
        epochs,
        bounds,
        unvisited,
        n_free: table.n_free(),
        trajectories,
        options: plan_options,
        stats: PlanStats {
            generations: done_rounds,
            best_generation: done_rounds,
            evaluations,
            seed,
            stop: reason,
        },
        note,
    }
}

/// Whether trajectories (one cell per epoch each) keep a separation of `separation` epochs:
/// no UAV in a cell that another UAV was in within the last `separation` epochs.
fn separated(trajectories: &[Vec<Cell>], separation: u32) -> bool {
    if separation == 0 {
        return true;
    }
    let mut last_seen: HashMap<Cell, (usize, usize)> = HashMap::new();
    let length = trajectories.iter().map(Vec::len).max().unwrap_or(0);
    for epoch in 0..length {
        let at = |cells: &Vec<Cell>| cells[epoch.min(cells.len() - 1)];
        for (uav, cells) in trajectories.iter().enumerate() {
            if let Some(&(other, then)) = last_seen.get(&at(cells))
                && other != uav
                && epoch - then <= separation as usize
            {
                return false;
            }
        }
        for (uav, cells) in trajectories.iter().enumerate() {
            last_seen.insert(at(cells), (uav, epoch));
        }
    }
    true
}
