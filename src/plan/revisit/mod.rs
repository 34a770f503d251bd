//! The revisit and greedy planners: UAVs may fly over cells they visited before.
//!
//! A plan is built in three layers. Territories assign every free cell to a UAV, grown from
//! the starts by a balanced breadth-first search (`territory::grow`). Each UAV's route
//! covers its territory greedily (`territory::greedy_route`). Deconfliction times the
//! routes into epochs without collisions (`deconflict`).
//!
//! The greedy planner stops there. The revisit planner searches territories: a local
//! search moves boundary cells of the UAV with the longest route to a neighbouring
//! territory while that shortens the longest of the two routes (the territory-boundary
//! local search of multi-robot coverage planning), from several starting partitions, by
//! restart number modulo 3: grown by a balanced breadth-first search, assigned to the
//! nearest start under capacities, or cut from one covering tour of the whole map
//! (`split`); restarts 0 to 2 deterministically, later ones with random look-ahead or
//! jittered tours. Final routes are shortened by 2-opt and Or-opt (`route`).
//! Restarts run in parallel on the caller's rayon pool, in rounds of four; each draws from its own
//! ChaCha8 stream `(seed, restart)`, and the best plan wins with ties to the lowest
//! restart, so the result does not depend on the number of threads.
//! No I/O here.

pub mod deconflict;
pub mod route;
pub mod split;
pub mod territory;

use std::sync::atomic::{AtomicBool, Ordering};

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::plan::ga::{Engine, GaConfig};
use crate::plan::model::graph::{SearchBuffers, distances};
use crate::plan::model::{
    Bounds, Mission, MoveTable, OptionsError, Plan, PlanOptions, PlanStats, Planner, Progress,
    Rules, StopReason, Trajectory,
};
use deconflict::{Flight, deconflict};
use route::{first_visits, greedy_route, improve_route, two_opt};
use split::split_tour;
use territory::{assign, grow};

/// Parameters of the revisit planner.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RevisitConfig {
    /// Starting partitions searched (at least 1); the greedy planner uses only the first.
    /// Restarts run in rounds of four, at most `2^20 / free cells` rounds and at least one
    /// (`ROUND_CELLS`): huge fields search fewer.
    pub restarts: u32,
    /// Route evaluations each restart's local search may spend.
    pub budget: u64,
    /// The revisit decoder GA (speed 1, no return) runs too on maps up to this many free
    /// cells, and the better plan wins.
    pub decoder_max_cells: usize,
    pub decoder_population: usize,
    pub decoder_generations: u32,
}

impl Default for RevisitConfig {
    fn default() -> Self {
        RevisitConfig {
            restarts: 24,
            budget: 4000,
            decoder_max_cells: 400,
            decoder_population: 300,
            decoder_generations: 200,
        }
    }
}

/// Restarts searched in parallel per round; the run may stop at the lower bound between
/// rounds.
const RESTARTS_PER_ROUND: u32 = 4;

/// Free cells times rounds of restarts a plan may take: 80 rounds on 128 x 128, one on
/// a million cells.
const ROUND_CELLS: usize = 1 << 20;

/// On fields up to this many free cells the local search weighs routes after their 2-opt
/// and Or-opt, not only greedy ones: better balanced territories for about three times the
/// time, which larger fields cannot afford.
const SHORTENED_SEARCH_CELLS: usize = 4096;

/// Rounds of restarts tried beyond the configured ones while no plan is complete.
const EXTRA_ROUNDS: u32 = 8;

/// Cells of routes the balancing rounds may build per restart (fewer rounds on huge fields).
const BALANCE_WORK: usize = 16_000_000;

/// Route cells the local search may build per unit of its evaluation budget.
const WORK_PER_EVALUATION: u64 = 1000;

/// Rounds of the territory rebalancing.
const BALANCE_ROUNDS: usize = 40;

/// Territory labels, each UAV's route and its cost.
type Partition = (Vec<u32>, Vec<Vec<u32>>, Vec<u64>);

struct Candidate {
    cells: Vec<Vec<u32>>,
    /// The makespan the plan would report: coverage, or with return to start, the last
    /// UAV home.
    epochs: u32,
    covered_at: Option<u32>,
    finished: bool,
    evaluations: u64,
}

impl Candidate {
    /// Ranking: complete (covering and finished) first, then covering, then fewer epochs.
    fn key(&self) -> (bool, bool, u32) {
        let covered = self.covered_at.is_some();
        (!(covered && self.finished), !covered, self.epochs)
    }
}

struct Planning<'m> {
    table: MoveTable,
    /// Breadth-first distances from each UAV's start.
    distances: Vec<Vec<u32>>,
    starts: Vec<u32>,
    periods: Vec<u32>,
    options: &'m PlanOptions,
    max_epochs: u32,
}

impl Planning<'_> {
    /// The route of `uav` over its territory, and its cost in epochs without conflicts:
    /// greedy, then shortened on fields of up to `SHORTENED_SEARCH_CELLS` free cells.
    fn route(&self, labels: &[u32], uav: usize, search: &mut SearchBuffers) -> (Vec<u32>, u64) {
        let mut target: Vec<bool> = labels.iter().map(|&l| l == uav as u32).collect();
        let mut route = greedy_route(&self.table, self.starts[uav], &mut target, search, None);
        if self.table.n_free() <= SHORTENED_SEARCH_CELLS
            && let Some(shorter) = improve_route(
                &self.table,
                self.starts[uav],
                &route,
                self.options.return_to_start,
                search,
            )
        {
            route = shorter;
        }
        let mut moves = route.len() as u64;
        if self.options.return_to_start {
            let end = route.last().copied().unwrap_or(self.starts[uav]);
            moves += search
                .within(&self.table, end, self.starts[uav], u32::MAX)
                .map_or(0, u64::from);
        }
        (route, moves * u64::from(self.periods[uav]))
    }

    fn search(
        &self,
        restart: u32,
        config: &RevisitConfig,
        seed: u64,
        local_search: bool,
    ) -> Candidate {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from(restart));
        let n_uavs = self.starts.len();
        let mut search = SearchBuffers::default();
        // Rebalance, keeping the best partition seen. Even restarts grow territories by a
        // balanced breadth-first search and scale each UAV's weight by its route cost over
        // the mean; odd restarts assign cells to the nearest start under capacities and
        // scale each UAV's capacity by the mean cost over its cost. Neither wins everywhere.
        let capacitated = restart % 3 == 1;
        let total_speed: f64 = self.periods.iter().map(|&p| 1.0 / f64::from(p)).sum();
        let n_free = self.table.n_free() as f64;
        let mut shares: Vec<f64> = (0..n_uavs)
            .map(|uav| {
                let jitter = if restart > 2 {
                    rng.random_range(0.85..1.15)
                } else {
                    1.0
                };
                jitter / f64::from(self.periods[uav]) / total_speed
            })
            .collect();
        let mut weights = vec![1.0; n_uavs];
        let mut best: Option<Partition> = None;
        let mut evaluations = 0;
        if restart % 3 == 2 {
            best = Some(self.split(restart, &mut rng, &mut search));
            evaluations += n_uavs as u64;
        }
        // Huge fields get fewer rounds, so a plan stays within minutes.
        let affordable = (BALANCE_WORK / self.table.n_free().max(1)).max(2);
        let rounds = if best.is_some() {
            0
        } else if local_search {
            BALANCE_ROUNDS.min(affordable)
        } else {
            1
        };
        for _ in 0..rounds {
            let labels = if capacitated {
                let sum: f64 = shares.iter().sum();
                let capacities: Vec<usize> = shares
                    .iter()
                    .map(|s| (s / sum * n_free).ceil() as usize)
                    .collect();
                assign(&self.distances, &self.periods, &capacities)
            } else {
                grow(
                    &self.table,
                    &self.starts,
                    &self.periods,
                    &weights,
                    (restart > 2).then_some(&mut rng),
                )
            };
            let (routes, costs): (Vec<Vec<u32>>, Vec<u64>) = (0..n_uavs)
                .map(|uav| self.route(&labels, uav, &mut search))
                .unzip();
            evaluations += n_uavs as u64;
            let worst = costs.iter().copied().max().unwrap_or(0);
            let mean = costs.iter().sum::<u64>() as f64 / n_uavs as f64;
            for uav in 0..n_uavs {
                let cost = (costs[uav] as f64).max(1.0);
                if mean > 0.0 {
                    shares[uav] *= (mean / cost).powf(0.5);
                    weights[uav] *= (cost / mean).powf(0.7);
                }
            }
            if best
                .as_ref()
                .is_none_or(|(_, _, c)| worst < c.iter().copied().max().unwrap_or(0))
            {
                best = Some((labels, routes, costs));
            }
        }
        let (mut labels, mut routes, mut costs) = best.expect("at least one round");
        if local_search && n_uavs > 1 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(u64::from(restart) | 1 << 32);
            // The budget counts route evaluations, and also the cells they cover, so that
            // routes over huge territories do not stretch it without end.
            let work_budget = config.budget.saturating_mul(WORK_PER_EVALUATION);
            let mut work = 0u64;
            // From the costliest UAV down: a boundary cell moves to a neighbouring territory
            // when that lowers the larger of the two routes. Moves between UAVs below the
            // makespan make room for the costliest one next time round.
            'improve: while evaluations < config.budget && work < work_budget {
                let mut by_cost: Vec<usize> = (0..n_uavs).collect();
                by_cost.sort_by_key(|&u| (std::cmp::Reverse(costs[u]), u));
                for &from in &by_cost {
                    let mut moves = self.boundary_moves(&labels, from);
                    moves.shuffle(&mut rng);
                    for &(cell, to) in &moves {
                        labels[cell as usize] = to;
                        let (route_from, cost_from) = self.route(&labels, from, &mut search);
                        let (route_to, cost_to) = self.route(&labels, to as usize, &mut search);
                        evaluations += 2;
                        work += (route_from.len() + route_to.len()) as u64;
                        if cost_from.max(cost_to) < costs[from] {
                            routes[from] = route_from;
                            costs[from] = cost_from;
                            routes[to as usize] = route_to;
                            costs[to as usize] = cost_to;
                            continue 'improve;
                        }
                        labels[cell as usize] = from as u32;
                        if evaluations >= config.budget || work >= work_budget {
                            break 'improve;
                        }
                    }
                }
                break;
            }
        }
        let mut shortened = routes.clone();
        for (uav, route) in shortened.iter_mut().enumerate() {
            if let Some(shorter) = two_opt(
                &self.table,
                self.starts[uav],
                route,
                self.options.return_to_start,
                &mut search,
            ) {
                *route = shorter;
            }
            if let Some(shorter) = improve_route(
                &self.table,
                self.starts[uav],
                route,
                self.options.return_to_start,
                &mut search,
            ) {
                *route = shorter;
            }
        }
        let mut candidate = self.timed(&shortened, evaluations);
        // Shorter routes can meet head-on where the longer ones did not; in crowded spaces
        // deconfliction may then fail, so the unshortened routes get their chance.
        if candidate.key().0 && shortened != routes {
            let plain = self.timed(&routes, evaluations);
            if plain.key() < candidate.key() {
                candidate = plain;
            }
        }
        candidate
    }

    /// Times routes into epochs without conflicts.
    fn timed(&self, routes: &[Vec<u32>], evaluations: u64) -> Candidate {
        let timed = deconflict(
            &self.table,
            &Flight {
                starts: &self.starts,
                routes,
                periods: &self.periods,
                return_to_start: self.options.return_to_start,
            },
            self.max_epochs,
        );
        let epochs = match timed.covered_at {
            Some(at) if !self.options.return_to_start => at,
            _ => timed.cells[0].len() as u32 - 1,
        };
        Candidate {
            cells: timed.cells,
            epochs,
            covered_at: timed.covered_at,
            finished: timed.finished,
            evaluations,
        }
    }

    /// A partition from one covering tour of the whole map, cut among the UAVs
    /// (`split::split_tour`). The tour is a greedy route from one of the starts, jittered
    /// after the first such restart, improved as a closed tour.
    fn split(&self, restart: u32, rng: &mut ChaCha8Rng, search: &mut SearchBuffers) -> Partition {
        let n_uavs = self.starts.len();
        let from = self.starts[(restart / 3) as usize % n_uavs];
        let mut target = vec![true; self.table.n_free()];
        let jitter = (restart > 2).then_some(rng);
        let mut tour = greedy_route(&self.table, from, &mut target, search, jitter);
        if let Some(shorter) = improve_route(&self.table, from, &tour, true, search) {
            tour = shorter;
        }
        let order = first_visits(self.table.n_free(), from, &tour);
        let (labels, shares) = split_tour(
            &self.table,
            &order,
            &self.starts,
            &self.distances,
            &self.periods,
            self.options.return_to_start,
            search,
        );
        let (routes, costs) = shares.into_iter().map(|s| (s.route, s.cost)).unzip();
        (labels, routes, costs)
    }

    /// Cells of `uav`'s territory (its start excepted) next to another territory, with the
    /// neighbouring UAV, in cell order.
    fn boundary_moves(&self, labels: &[u32], uav: usize) -> Vec<(u32, u32)> {
        let mut moves = Vec::new();
        for cell in 0..self.table.n_free() {
            if labels[cell] != uav as u32 || cell as u32 == self.starts[uav] {
                continue;
            }
            for gene in 0..self.table.n_moves(cell) {
                let other = labels[self.table.target(cell, gene)];
                if other != uav as u32 && !moves.contains(&(cell as u32, other)) {
                    moves.push((cell as u32, other));
                }
            }
        }
        moves
    }
}

/// Plans a mission with the revisit planner (or, with `Planner::Greedy`, the constructive
/// baseline alone). `cancel` is checked between rounds of restarts; `progress` is called
/// after each round, with rounds as generations and the best epochs as fitness.
///
/// # Errors
/// An [`OptionsError`] when the options do not fit the mission.
pub fn plan_revisit(
    mission: &Mission,
    planner: Planner,
    options: &PlanOptions,
    config: &RevisitConfig,
    seed: u64,
    cancel: &AtomicBool,
    mut progress: impl FnMut(&Progress),
) -> Result<Plan, OptionsError> {
    options.validate(mission.n_uavs(), planner)?;
    let table = MoveTable::new(mission.grid());
    let grid = mission.grid();
    let starts: Vec<u32> = mission
        .starts()
        .iter()
        .map(|&s| table.dense_of(grid.index(s)).expect("starts are free") as u32)
        .collect();
    let periods: Vec<u32> = (0..starts.len()).map(|uav| options.period(uav)).collect();
    let bounds = Bounds::with_options(mission, options);
    // Generous: every UAV could fly its whole territory twice over, at its speed.
    let max_period = u64::from(periods.iter().copied().max().unwrap_or(1));
    let max_epochs =
        u32::try_from((4 * table.n_free() as u64 + 16) * max_period).unwrap_or(u32::MAX);
    let distances: Vec<Vec<u32>> = starts.iter().map(|&s| distances(&table, &[s])).collect();
    let planning = Planning {
        distances,
        table,
        starts,
        periods,
        options,
        max_epochs,
    };
    let (restarts, local_search) = match planner {
        Planner::Greedy => (1, false),
        _ => (config.restarts.max(1), true),
    };
    // A fixed round size keeps the work done, and so every statistic, the same on any
    // number of threads.
    let batch = RESTARTS_PER_ROUND;
    // Huge fields get fewer rounds (at least one), so a plan stays within minutes.
    let affordable = u32::try_from(ROUND_CELLS / planning.table.n_free().max(1))
        .unwrap_or(u32::MAX)
        .max(1);
    let rounds = restarts.div_ceil(batch).min(affordable);
    let mut best: Option<Candidate> = None;
    let mut evaluations = 0;
    let mut done_rounds = 0;
    let mut stop = StopReason::Generations;
    // Rounds planned; while no restart has found a complete plan (UAVs that block each
    // other in crowded spaces), a few more rounds are tried.
    let mut planned = rounds;
    let mut round = 0;
    loop {
        if round == planned {
            let incomplete = best.as_ref().is_none_or(|b| b.key().0);
            if incomplete && planned < rounds + EXTRA_ROUNDS.min(affordable) {
                planned += 1;
            } else {
                break;
            }
        }
        if cancel.load(Ordering::Relaxed) {
            stop = StopReason::Cancelled;
            break;
        }
        let first = round * batch;
        let last = if round < rounds {
            (first + batch).min(restarts)
        } else {
            first + batch
        };
        round += 1;
        let candidates: Vec<Candidate> = (first..last)
            .into_par_iter()
            .map(|restart| planning.search(restart, config, seed, local_search))
            .collect();
        for candidate in candidates {
            evaluations += candidate.evaluations;
            if best.as_ref().is_none_or(|b| candidate.key() < b.key()) {
                best = Some(candidate);
            }
        }
        done_rounds = round;
        let best_epochs = best.as_ref().map_or(u32::MAX, |b| b.key().2);
        progress(&Progress {
            generation: done_rounds,
            generations: planned,
            best_fitness: best_epochs,
            evaluations,
        });
        if best
            .as_ref()
            .is_some_and(|b| !b.key().0 && b.key().2 <= bounds.lower)
        {
            stop = StopReason::LowerBound;
            break;
        }
    }
    let mut best = match best {
        Some(best) => best,
        // Cancelled before the first round: the greedy plan, so there is always a plan.
        None => planning.search(0, config, seed, false),
    };
    if planner == Planner::Revisit
        && options.is_paper()
        && planning.table.n_free() <= config.decoder_max_cells
        && stop != StopReason::Cancelled
        && best.key().2 > bounds.lower
    {
        let ga = GaConfig {
            population: config.decoder_population,
            generations: config.decoder_generations,
            seed,
            ..GaConfig::default()
        };
        let engine = Engine::with_rules(mission, ga, Rules::Revisit).expect("valid GA settings");
        let sim = engine.simulator().clone();
        let run = engine.run(cancel, |p| {
            progress(&Progress {
                generation: done_rounds + p.generation,
                generations: planned + p.generations,
                best_fitness: p.best_fitness.min(best.key().2),
                evaluations: evaluations + p.evaluations,
            })
        });
        evaluations += run.evaluations;
        done_rounds += run.generations;
        let (outcome, cells, _) = sim.trajectories(&run.best_genes);
        if outcome.covered() && (best.key().0 || outcome.epochs < best.key().2) {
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
                evaluations: 0,
            };
        }
        if run.stop == StopReason::Cancelled {
            stop = StopReason::Cancelled;
        } else if best.key().2 <= bounds.lower {
            stop = StopReason::LowerBound;
        }
    }
    let table = &planning.table;
    let trajectories: Vec<Trajectory> = best
        .cells
        .iter()
        .enumerate()
        .map(|(uav, cells)| Trajectory {
            uav,
            cells: cells.iter().map(|&c| table.cell(c as usize)).collect(),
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
    let returned = options.return_to_start && complete;
    let epochs = if covered && !returned {
        best.covered_at.unwrap_or(0)
    } else {
        best.cells[0].len() as u32 - 1
    };
    let mut plan_options = options.clone();
    plan_options.return_to_start = returned;
    let bounds = if returned == options.return_to_start {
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
        if covered {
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
    Ok(Plan {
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
            stop,
        },
        note,
    })
}
