//! One restart of the revisit planner: a starting partition of the map into territories,
//! the local search that moves cells between them, and the routes over them, shortened and
//! timed into a [`Candidate`] plan.
//!
//! The rounds of restarts and the choice among them are `mod.rs`'s; this module never sees
//! another restart. No I/O here.

use std::collections::HashSet;
use std::sync::OnceLock;

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::balance::balance_routes;
use super::deconflict::{Flight, LAND, PATIENCE, SortieFlight, Yielding, deconflict};
use super::route::{first_visits, greedy_route, improve_route, polish_route, two_opt};
use super::sortie::{
    Battery, Wedges, by_rank, deep_petals, fan_ranks, petal_cost, petal_route, sortie_cost,
    sorties, tree_ranks,
};
use super::split::split_tour;
use super::territory::{AssignOrder, Sectors, StraightLines, grow, power};
use crate::plan::model::graph::{SearchBuffers, UNREACHABLE, distances_into};
use crate::plan::model::{MoveTable, PlanOptions, Stop, round_trip_epochs};

/// On fields up to this many free cells the rounds and the whole local search weigh routes
/// after their 2-opt and Or-opt (`improve_route`), not only greedy ones: better balanced
/// territories for about three times the time. On a larger field of `n` cells the local
/// search weighs greedy routes, then shortened ones for the last 4096 / `n` of its budget
/// (none where that share is no more than the cells of all routes): its time changes
/// smoothly with the field's size, with no step at 4096 cells.
const SHORTENED_SEARCH_CELLS: usize = 4096;

/// Cells of routes the balancing rounds may build per restart (fewer rounds on huge fields).
const BALANCE_WORK: usize = 16_000_000;

/// Route cells the local search may build per unit of its evaluation budget.
const WORK_PER_EVALUATION: u64 = 1000;

/// Swarms of up to this many UAVs get the local search's evaluation budget as it is
/// (`swarm_evaluations`).
const SWARM_UAVS: u64 = 8;

/// The route evaluations a restart's local search may spend for a budget of `budget` and
/// `n_uavs` UAVs: the budget, times `(n_uavs / SWARM_UAVS)²` for larger swarms. A move
/// between two of `k` territories rarely lowers the makespan unless a chain of moves has
/// made room for it, and the chains lengthen with the swarm: on 48 x 48 fields with 24
/// UAVs the search spent the default budget before it reached a local optimum. The cells of
/// the routes it builds stay capped at `budget x WORK_PER_EVALUATION`, so that on large
/// fields (long routes) the search takes no longer than before.
pub(super) fn swarm_evaluations(budget: u64, n_uavs: usize) -> u64 {
    let k = n_uavs as u64;
    if k <= SWARM_UAVS {
        budget
    } else {
        u64::try_from(u128::from(budget) * u128::from(k * k) / u128::from(SWARM_UAVS * SWARM_UAVS))
            .unwrap_or(u64::MAX)
    }
}

/// Epochs kept in hand for waits on a sortie's way home, tried in turn until every sortie
/// keeps within its endurance.
const SORTIE_MARGINS: [u32; 4] = [0, 4, 12, 32];

/// Rounds of handing the cells a route flies over to its UAV (`absorb_transits`).
const TRANSIT_PASSES: usize = 3;

/// The petal layouts [`Planning::petal_route`] weighs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layouts {
    /// The balancing rounds: the fans and the branches from their first end.
    Rounds,
    /// The fans and the branches from either end, and the farthest cells first
    /// (`sortie::deep_petals`) in this many ways: ties as they fall, then ties drawn from
    /// seeds 1, 2, ...
    Farthest(u64),
    /// The fans and the branches from either end.
    Wedges,
}

/// The final petals are timed with each of these layouts in turn (`Planning::petals`).
const FINAL_LAYOUTS: [Layouts; 3] = [Layouts::Farthest(4), Layouts::Farthest(1), Layouts::Wedges];

/// The most sorties `Planning::move_sorties` moves off the UAV whose petals take longest.
const SORTIE_MOVES: usize = 64;

/// The ways `Planning::rebuild_sorties` flies a group of sorties anew: ties as they fall,
/// then drawn from seeds 1, 2, ...
const REBUILD_WAYS: u64 = 4;

/// The most sorties `Planning::rebuild_sorties` builds per UAV.
const REBUILD_SORTIES: usize = 4000;

/// The ways, and the most sorties built, with which `Planning::move_sorties` flies a UAV's
/// new sorties anew with its old ones, per sortie move weighed.
const MERGE: (u64, usize) = (1, 16);

/// In `Planning::replan_alone`, a cell no petals fly over, and one that several UAVs'
/// petals fly over.
const NO_FLIER: u32 = u32::MAX;
const SEVERAL_FLIERS: u32 = u32::MAX - 1;

/// A sortie moved off the UAV whose petals take longest (`Planning::move_sorties`).
struct SortieMove {
    /// The longer of the two UAVs' times after the move, and their sum.
    longer: u64,
    sum: u64,
    /// The giving UAV's route after it.
    shrunk: Vec<u32>,
    /// The receiving UAV and its route after it; none where the sortie is dropped.
    receiver: Option<(usize, Vec<u32>)>,
}

impl SortieMove {
    fn key(&self) -> (u64, u64) {
        (self.longer, self.sum)
    }
}

/// The other patiences (epochs a blocked UAV waits before one of two steps aside) tried
/// when the timing at `deconflict::PATIENCE` lost epochs to waits (`Planning::timed_once`).
const OTHER_PATIENCE: [u32; 2] = [1, 3];

/// Receivers tried for each last new cell in `Planning::hand_over_tails`.
const TAIL_RECEIVERS: usize = 3;

/// Timings per UAV that `Planning::hand_over_tails` may try.
const TAIL_TIMINGS_PER_UAV: usize = 8;

/// UAV-epochs of timing that `Planning::hand_over_tails` may spend (a timing of `k` UAVs
/// over `T` epochs costs `k T`), so that huge plans try few handovers.
const TAIL_WORK: u64 = 1 << 20;

/// Rounds of the territory rebalancing.
const BALANCE_ROUNDS: usize = 40;

/// The most rounds of `balance_routes` and the polish after it on one set of routes
/// (`Planning::balanced_rounds`): a polish can open moves the balance could not make.
const ROUTE_BALANCE_ROUNDS: u64 = 8;

/// The most cells one kick of the local search moves.
const KICK_CELLS: usize = 4;

/// Kicks in a row that found no better local optimum, after which the local search ends
/// (where its budget has not ended it first).
const KICKS_WITHOUT_GAIN: usize = 20;

/// The power partition's first step (offset change per epoch of cost off the mean, times
/// the square root of the mean cost) and its shrinking per round.
const POWER_STEP: f64 = 0.2;
const POWER_DECAY: f64 = 0.9;

/// With sorties, the power partition's first step (in moves of the measure) and its
/// growth per round while a UAV's offset keeps moving the same way.
const SORTIE_POWER_STEP: f64 = 2.0;
const SORTIE_POWER_GROWTH: f64 = 1.5;

/// The moves of a boundary local search that failed, by the versions of their two
/// territories. A move's outcome depends on its two territories alone (each route or tour
/// is built over its own territory), so a move that failed fails again until one of them
/// changes; each territory's version counts its changes, and a move is skipped while it
/// failed at the current two versions.
pub(super) struct FailedMoves {
    versions: Vec<u32>,
    failed: HashSet<(u32, u32, u32, u32)>,
}

impl FailedMoves {
    pub(super) fn new(n_uavs: usize) -> FailedMoves {
        FailedMoves {
            versions: vec![0; n_uavs],
            failed: HashSet::new(),
        }
    }

    fn key(&self, item: u32, from: usize, to: u32) -> (u32, u32, u32, u32) {
        (item, to, self.versions[from], self.versions[to as usize])
    }

    /// Whether moving `item` from `from`'s territory to `to`'s failed at their current
    /// versions.
    pub(super) fn failed(&self, item: u32, from: usize, to: u32) -> bool {
        self.failed.contains(&self.key(item, from, to))
    }

    /// Records that moving `item` from `from` to `to` failed.
    pub(super) fn fail(&mut self, item: u32, from: usize, to: u32) {
        let key = self.key(item, from, to);
        self.failed.insert(key);
    }

    /// Records that the territories of `from` and `to` changed.
    pub(super) fn moved(&mut self, from: usize, to: u32) {
        self.versions[from] += 1;
        self.versions[to as usize] += 1;
    }
}

/// How a restart finds its starting partition: by restart number modulo 3, so that every
/// round of restarts tries all three (none wins on every map).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Strategy {
    /// Territories grown from the starts by a balanced breadth-first search
    /// (`territory::grow`); each rebalancing round scales a UAV's weight by its route cost
    /// over the mean. Where the starts crowd together (`territory::clustered`) on one
    /// connected region of free cells, with local search, then as many rounds of sectors by
    /// the bearing of the way out of the pad (`territory::Sectors::geodesic`), each round
    /// scaling a UAV's share by the mean cost over its cost; the best partition of each kind
    /// is refined into a plan and the better plan kept. From crowded starts the
    /// breadth-first territories often wall the inner UAVs in (on 32 x 32 fields with 16
    /// UAVs on a pad, plans of over 280 epochs where sectors give 80), but on tiny crowded
    /// maps they can be the only ones whose routes do not block each other for good.
    Grow,
    /// Cells assigned to the nearest start under capacities (`territory::AssignOrder`); each
    /// rebalancing round scales a UAV's capacity by the mean cost over its cost. Then as
    /// many rounds of the power partition (`territory::power`), each moving a UAV's offset
    /// by how far its cost is below the mean; the best partition of each kind is refined
    /// into a plan and the better plan kept. Capacities serve sparse swarms well; with
    /// dense ones they leave far UAVs the last cells, which offsets do not. Where the starts
    /// crowd together (`territory::clustered`) on one connected region of free cells, the
    /// second kind is sectors by bearing from them (`territory::Sectors`), each round
    /// scaling a UAV's share by the mean cost over its cost: near-coincident starts make
    /// every nearest-start measure tie.
    Assign,
    /// One covering tour of the whole map cut among the UAVs (`split::split_tour`), with no
    /// rebalancing.
    Split,
}

impl Strategy {
    /// The strategy of restart `restart`. One covering tour needs one connected region of
    /// free cells: on a map of several regions (each with its own starts) the split's
    /// restarts grow territories instead.
    fn of(restart: u32, connected: bool) -> Strategy {
        match restart % 3 {
            0 => Strategy::Grow,
            1 => Strategy::Assign,
            _ if connected => Strategy::Split,
            _ => Strategy::Grow,
        }
    }
}

/// A partition of the free cells into territories, with each UAV's route over its
/// territory (for closed tours, `tour`'s territories of nodes and their tours).
pub(super) struct Partition {
    /// Per dense cell (per node, for closed tours): the UAV whose territory it is.
    pub(super) labels: Vec<u32>,
    /// Per UAV: its route after its start.
    pub(super) routes: Vec<Vec<u32>>,
    /// Per UAV: its route's cost in epochs without conflicts.
    pub(super) costs: Vec<u64>,
}

impl Partition {
    /// The largest route cost.
    pub(super) fn makespan(&self) -> u64 {
        self.costs.iter().copied().max().unwrap_or(0)
    }
}

/// One restart's plan: every UAV's timed trajectory and how it ranks.
#[derive(Clone)]
pub(super) struct Candidate {
    /// Per UAV: its dense cell at every epoch.
    pub(super) cells: Vec<Vec<u32>>,
    /// The makespan the plan would report: coverage, or with return to start, the last
    /// UAV home.
    pub(super) epochs: u32,
    /// The epoch at which every free cell had been visited, if that happened.
    pub(super) covered_at: Option<u32>,
    /// Every UAV flew its whole route (and, when asked or flying sorties, got home, every
    /// sortie within its endurance).
    pub(super) finished: bool,
    /// With battery limits, each UAV's sorties as (take-off, landing) epochs.
    pub(super) sorties: Vec<Vec<(u32, u32)>>,
    /// Route evaluations the restart spent.
    pub(super) evaluations: u64,
}

impl Candidate {
    /// Covers the map and every UAV finished its route (and, when asked, is back home).
    pub(super) fn complete(&self) -> bool {
        self.covered_at.is_some() && self.finished
    }

    /// Ranks strictly before `other`: complete first, then covering, then fewer epochs.
    pub(super) fn beats(&self, other: &Candidate) -> bool {
        self.key() < other.key()
    }

    fn key(&self) -> (bool, bool, u32) {
        (!self.complete(), self.covered_at.is_none(), self.epochs)
    }
}

/// What every restart of one mission shares, read-only (restarts run in parallel).
pub(super) struct Planning<'m> {
    pub(super) table: MoveTable,
    /// Breadth-first distances from each UAV's start.
    pub(super) distances: Vec<Vec<u32>>,
    /// The capacitated assignment's order of (cell, UAV) pairs, sorted by the first
    /// restart that needs it.
    pub(super) assign_order: OnceLock<AssignOrder>,
    /// The power partition's straight-line lengths, computed by the first restart that
    /// needs them.
    pub(super) straight_lines: OnceLock<StraightLines>,
    /// Sectors from a pad by straight bearing and by the bearing of the way out (see
    /// `Strategy`), each cut by the first restart that needs it.
    pub(super) sectors: OnceLock<Sectors>,
    pub(super) geodesic_sectors: OnceLock<Sectors>,
    /// Whether the starts crowd together (`territory::clustered`) on one connected region
    /// of free cells, where sectors hand out cells by bearing alone.
    pub(super) pad: bool,
    /// Dense start cell of each UAV.
    pub(super) starts: Vec<u32>,
    /// Each UAV's period (it moves every `period`-th epoch).
    pub(super) periods: Vec<u32>,
    pub(super) options: &'m PlanOptions,
    /// The epoch limit of deconfliction.
    pub(super) max_epochs: u32,
    /// The makespan at which the whole search stops (the lower bound, or more under a
    /// target gap): a restart whose routes are that short neither kicks nor polishes them.
    pub(super) target_epochs: u64,
    /// Whether the free cells form one connected region.
    pub(super) connected: bool,
    /// The caller's stop request, checked in every loop of a restart.
    pub(super) stop: Stop<'m>,
    /// The wedges of petals weighed so far, by all restarts.
    pub(super) wedges: Wedges,
    /// Per UAV, the cells' ranks in its shortest-path tree (`sortie::tree_ranks`), by the
    /// first restart that flies its petals.
    pub(super) petal_ranks: Vec<OnceLock<Vec<u32>>>,
    /// Per UAV, the cells' ranks in the fans of its shortest paths (`sortie::fan_ranks`),
    /// likewise.
    pub(super) fan_ranks: Vec<OnceLock<Vec<u32>>>,
}

impl Planning<'_> {
    /// Whether the rounds, and all of the local search, weigh shortened routes: on fields
    /// of up to `SHORTENED_SEARCH_CELLS` free cells.
    pub(super) fn shortens_everywhere(&self) -> bool {
        self.table.n_free() <= SHORTENED_SEARCH_CELLS
    }

    /// The part of a local-search budget `total` spent weighing shortened routes: all of
    /// it on fields of up to `SHORTENED_SEARCH_CELLS` free cells, `SHORTENED_SEARCH_CELLS`
    /// in `n_free` of it on larger ones.
    fn shortened_share(&self, total: u64) -> u64 {
        let (cells, n_free) = (SHORTENED_SEARCH_CELLS as u128, self.table.n_free() as u128);
        if n_free <= cells {
            total
        } else {
            (u128::from(total) * cells / n_free) as u64
        }
    }

    /// The route of `uav` over its territory, and its cost in epochs without conflicts:
    /// greedy, then with `shorten` shortened by `improve_route`.
    fn route(
        &self,
        labels: &[u32],
        uav: usize,
        search: &mut SearchBuffers,
        shorten: bool,
    ) -> (Vec<u32>, u64) {
        let mut target: Vec<bool> = labels.iter().map(|&l| l == uav as u32).collect();
        let mut route = greedy_route(
            &self.table,
            self.starts[uav],
            &mut target,
            search,
            None,
            self.stop,
        );
        if shorten
            && let Some(shorter) = improve_route(
                &self.table,
                self.starts[uav],
                &route,
                self.options.ends_home(),
                search,
                self.stop,
            )
        {
            route = shorter;
        }
        let cost = self.route_cost(uav, &route);
        (route, cost)
    }

    /// A route's cost in epochs without conflicts (with battery limits, in sorties).
    fn route_cost(&self, uav: usize, route: &[u32]) -> u64 {
        if let Some(battery) = self.battery(uav) {
            return sortie_cost(route, &battery);
        }
        let mut moves = route.len() as u64;
        if self.options.return_to_start() {
            // Moves are symmetric: the flight home is as long as the start's to the end.
            let end = route.last().copied().unwrap_or(self.starts[uav]);
            moves += u64::from(self.distances[uav][end as usize]);
        }
        moves * u64::from(self.periods[uav])
    }

    /// Runs restart `restart`: its starting partition (see `Strategy`), rebalanced over
    /// rounds; with `local_search`, the boundary local search within `budget` route
    /// evaluations; then the routes shortened and timed. It draws from the ChaCha8 streams
    /// `(seed, restart)` and, for the local search, `(seed, restart | 2^32)`.
    ///
    /// A stop request cuts it short within one route's work; it then gives no candidate
    /// (routes cut short cover nothing reliably).
    pub(super) fn search(
        &self,
        restart: u32,
        budget: u64,
        seed: u64,
        local_search: bool,
    ) -> Option<Candidate> {
        if self.stop.requested() {
            return None;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from(restart));
        let n_uavs = self.starts.len();
        let mut search = SearchBuffers::default();
        // Rebalance, keeping the best partition seen (see `Strategy`); restarts after the
        // first three jitter the UAVs' shares, grow with random look-ahead and split
        // jittered tours.
        let strategy = Strategy::of(restart, self.connected);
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
        // The power partition's offsets (see `Strategy::Assign`), jittered after the first
        // three restarts from the stream `(seed, restart | 2^33)`, apart from this restart's
        // other draws so those stay as they were (the closed tours, `tour`, draw from the
        // same stream for their own growth).
        let mut offsets: Vec<f64> = {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(u64::from(restart) | 1 << 33);
            (0..n_uavs)
                .map(|_| {
                    if restart > 2 {
                        rng.random_range(-2.0..2.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        // From a pad: by the bearing of the way out for the growth's restarts, by the
        // straight one for the assignment's second kind (see `Strategy`).
        let sectors = self.pad.then(|| match strategy {
            Strategy::Grow => self
                .geodesic_sectors
                .get_or_init(|| Sectors::geodesic(&self.table, &self.starts)),
            _ => self
                .sectors
                .get_or_init(|| Sectors::new(&self.table, &self.starts)),
        });
        let mut sector_shares = shares.clone();
        let mut best: Option<Partition> = None;
        let mut best_power: Option<Partition> = None;
        let mut evaluations = 0;
        if strategy == Strategy::Split {
            let mut split = self.split(restart, &mut rng, &mut search)?;
            if self.within_reach(&mut split.labels, &vec![1.0; n_uavs]) {
                // Cells moved to a UAV that reaches them in one sortie: routes anew.
                (split.routes, split.costs) = (0..n_uavs)
                    .map(|uav| {
                        self.route(&split.labels, uav, &mut search, self.shortens_everywhere())
                    })
                    .unzip();
            }
            best = Some(split);
            evaluations += n_uavs as u64;
        }
        // Huge fields get fewer rounds, so a plan stays within minutes.
        let affordable = (BALANCE_WORK / self.table.n_free().max(1)).max(2);
        let rounds = match strategy {
            Strategy::Split => 0,
            Strategy::Grow | Strategy::Assign if local_search => BALANCE_ROUNDS.min(affordable),
            Strategy::Grow | Strategy::Assign => 1,
        };
        // A second kind of partition, each refined into a plan and the better kept: the
        // assignment's power partition (or straight sectors), and from a pad the growth's
        // sectors by the way out (see `Strategy`).
        let second_kind = match strategy {
            Strategy::Assign => true,
            Strategy::Grow => local_search && sectors.is_some(),
            Strategy::Split => false,
        };
        let power_rounds = if second_kind { rounds } else { 0 };
        // With sorties, the power partition's measure sees each UAV's reach in a sortie
        // (`territory::power`), and its offsets move by steps of their own (below).
        let sortie_moves: Option<Vec<u64>> = self
            .options
            .sorties()
            .map(|_| (0..n_uavs).map(|uav| self.sortie_moves(uav, 0)).collect());
        let mut sortie_steps = vec![SORTIE_POWER_STEP; n_uavs];
        let mut sortie_signs = vec![0.0f64; n_uavs];
        for round in 0..rounds + power_rounds {
            if self.stop.requested() {
                return None;
            }
            let power_round = round >= rounds;
            let mut labels = if let Some(sectors) = sectors.filter(|_| power_round) {
                sectors.labels(&sector_shares)
            } else if power_round {
                power(
                    &self.table,
                    self.straight_lines
                        .get_or_init(|| StraightLines::new(&self.table)),
                    &self.distances,
                    &self.periods,
                    &offsets,
                    &self.starts,
                    sortie_moves.as_deref(),
                )
            } else if strategy == Strategy::Assign {
                let sum: f64 = shares.iter().sum();
                let capacities: Vec<usize> = shares
                    .iter()
                    .map(|s| (s / sum * n_free).ceil() as usize)
                    .collect();
                self.assign_order
                    .get_or_init(|| AssignOrder::new(&self.distances, &self.periods))
                    .labels(&capacities)
            } else {
                grow(
                    &self.table,
                    &self.starts,
                    &self.periods,
                    &weights,
                    (restart > 2).then_some(&mut rng),
                )
            };
            // The cells a UAV cannot reach go to the others by distance, weighed by how
            // loaded each was last round.
            let load: Vec<f64> = if strategy == Strategy::Assign {
                let sum: f64 = shares.iter().sum();
                shares.iter().map(|s| sum / n_uavs as f64 / s).collect()
            } else {
                weights.clone()
            };
            self.within_reach(&mut labels, &load);
            let (routes, mut costs): (Vec<Vec<u32>>, Vec<u64>) = (0..n_uavs)
                .map(|uav| self.route(&labels, uav, &mut search, self.shortens_everywhere()))
                .unzip();
            evaluations += n_uavs as u64;
            if self.options.sorties().is_some() {
                // Sorties are flown as petals when those are faster: weigh the territories
                // by the faster of the two.
                for (uav, cost) in costs.iter_mut().enumerate() {
                    if let Some(petals) = self.petal_epochs(&labels, uav, &mut search) {
                        *cost = (*cost).min(petals);
                    }
                }
            }
            let worst = costs.iter().copied().max().unwrap_or(0);
            let mean = costs.iter().sum::<u64>() as f64 / n_uavs as f64;
            if power_round && sortie_moves.is_some() {
                // A sortie plan's time jumps by a sortie at a time as its territory grows,
                // so a step in proportion to the imbalance either stalls or overshoots:
                // each UAV's offset moves by a step of its own towards the mean, which
                // grows while the direction holds and halves when it turns.
                for uav in 0..n_uavs {
                    let sign = (mean - costs[uav] as f64).signum();
                    if sign == 0.0 {
                        continue;
                    }
                    if sign == sortie_signs[uav] {
                        sortie_steps[uav] *= SORTIE_POWER_GROWTH;
                    } else if sortie_signs[uav] != 0.0 {
                        sortie_steps[uav] /= 2.0;
                    }
                    sortie_signs[uav] = sign;
                    offsets[uav] += sign * sortie_steps[uav];
                }
            } else if power_round {
                // A step that shrinks by round, in the measure's units: a territory's size
                // moves with its boundary, about the square root of its cost long.
                let step =
                    POWER_STEP * POWER_DECAY.powi((round - rounds) as i32) / mean.max(1.0).sqrt();
                for uav in 0..n_uavs {
                    offsets[uav] += step * (mean - costs[uav] as f64);
                }
            }
            for uav in 0..n_uavs {
                let cost = (costs[uav] as f64).max(1.0);
                if mean > 0.0 {
                    let scale = (mean / cost).powf(0.5);
                    shares[uav] *= scale;
                    if power_round {
                        sector_shares[uav] *= scale;
                    }
                    weights[uav] *= (cost / mean).powf(0.7);
                }
            }
            let kept = if power_round {
                &mut best_power
            } else {
                &mut best
            };
            if kept.as_ref().is_none_or(|best| worst < best.makespan()) {
                *kept = Some(Partition {
                    labels,
                    routes,
                    costs,
                });
            }
        }
        let mut candidate = self.refine(best?, restart, budget, seed, local_search, evaluations)?;
        if let Some(power) = best_power {
            let other = self.refine(power, restart, budget, seed, local_search, evaluations)?;
            let spent = candidate.evaluations + other.evaluations - evaluations;
            if other.beats(&candidate) {
                candidate = other;
            }
            candidate.evaluations = spent;
        }
        // With return to start, closed tours planned as such compete (`tour`).
        if self.options.return_to_start() {
            let tours = self.closed_tours(restart, budget, seed, local_search)?;
            let evaluations = candidate.evaluations + tours.evaluations;
            if tours.beats(&candidate) {
                candidate = tours;
            }
            candidate.evaluations = evaluations;
        }
        Some(candidate)
    }

    /// A restart's partition refined into a timed plan: the boundary local search (with
    /// `local_search`, within `swarm_evaluations(budget, k)` route evaluations and `budget x
    /// WORK_PER_EVALUATION` route cells, and one more evaluation per UAV where it
    /// switches to shortened routes; at each local optimum a kick moves a few cells of the
    /// costliest territory to a neighbour and the search goes on, until its budget ends or
    /// `KICKS_WITHOUT_GAIN` kicks in a row found no better optimum, and the best optimum
    /// is kept; drawing from the ChaCha8 stream `(seed, restart | 2^32)`), the routes
    /// shortened, with `local_search` the longest ones polished (`polish_longest`, from the
    /// stream `(seed, restart | 2^34)`), and timed; short routes balanced against one
    /// another, polished again and timed, in rounds (`balanced_rounds`, open paths only, from
    /// the streams `(seed, restart | 2^36 | round << 40)`), the best timing kept; and with
    /// battery limits the territories flown as petals where that is better (the cells other
    /// petals fly over handed to their flier, `absorb_petal_transits`, sorties moved off the
    /// longest UAV, `move_sorties`, and groups of sorties flown anew, `rebuild_sorties`).
    /// `None` when a stop request cut it short.
    fn refine(
        &self,
        partition: Partition,
        restart: u32,
        budget: u64,
        seed: u64,
        local_search: bool,
        mut evaluations: u64,
    ) -> Option<Candidate> {
        let n_uavs = self.starts.len();
        let search = &mut SearchBuffers::default();
        let Partition {
            mut labels,
            mut routes,
            mut costs,
        } = partition;
        if self.stop.requested() {
            return None;
        }
        // Whether `routes` and `costs` are of shortened routes (see `SHORTENED_SEARCH_CELLS`).
        let mut shortened = self.shortens_everywhere();
        // Before the local search, the handover lets it balance what each UAV must still
        // fly; with return to start, where the closed tours compete, it led the search to
        // longer plans (on 32 x 32 fields with 16 UAVs).
        if local_search && !self.options.return_to_start() {
            evaluations +=
                self.absorb_transits(&mut labels, &mut routes, &mut costs, search, shortened)?;
        }
        // With sorties the territories are weighed by their petals, which one cell more or
        // less rarely changes (a sortie more or less does): the rounds alone balance them.
        if local_search && n_uavs > 1 && self.options.sorties().is_none() {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(u64::from(restart) | 1 << 32);
            // The budget counts route evaluations, and also the cells they cover, so that
            // routes over huge territories do not stretch it without end. Only the local
            // search's own evaluations count against it: the rounds before it spent one
            // per UAV each, which with dense swarms left it little.
            let work_budget = budget.saturating_mul(WORK_PER_EVALUATION);
            let budget = swarm_evaluations(budget, n_uavs);
            let mut work = 0u64;
            // Each UAV's boundary moves in cell order, kept until a move changes a label
            // next to them, so that an accepted move does not cost a scan of the whole field
            // for every UAV the search then goes through.
            let mut boundaries: Vec<Option<Vec<(u32, u32)>>> = vec![None; n_uavs];
            // Greedy routes for the first part of the budget, shortened ones for the rest
            // (all of it on fields of up to `SHORTENED_SEARCH_CELLS` free cells).
            for shorten in [false, true] {
                let (phase_evaluations, phase_work) = if shorten {
                    (
                        self.shortened_share(budget),
                        self.shortened_share(work_budget),
                    )
                } else {
                    (
                        budget - self.shortened_share(budget),
                        work_budget - self.shortened_share(work_budget),
                    )
                };
                if phase_evaluations == 0 || phase_work == 0 {
                    continue;
                }
                if shorten && !shortened {
                    // Shortening every route anew, paid on top of the share, costs about
                    // their cells: a share no larger than that is not worth the switch and
                    // is skipped (with the default budget, past about 128,000 free cells).
                    let cells: u64 = routes.iter().map(|route| route.len() as u64).sum();
                    if phase_work <= cells {
                        continue;
                    }
                    // From here moves are weighed by shortened routes, so every route is
                    // shortened anew, unless the route it has is shorter still (after the
                    // handover a UAV may keep a route over more than its territory).
                    for uav in 0..n_uavs {
                        let (route, cost) = self.route(&labels, uav, search, true);
                        evaluations += 1;
                        work += route.len() as u64;
                        if cost < costs[uav] {
                            (routes[uav], costs[uav]) = (route, cost);
                        }
                    }
                    if self.stop.requested() {
                        return None;
                    }
                    shortened = true;
                }
                let evaluation_cap = evaluations.saturating_add(phase_evaluations);
                let work_cap = work.saturating_add(phase_work);
                // Moves that failed on greedy costs may succeed on shortened ones.
                let mut failed = FailedMoves::new(n_uavs);
                // The phase's best local optimum; the search kicks out of each (`kick`) until
                // `Optima::reached` says it is done, then takes the best back.
                let mut optima = Optima::default();
                // From the costliest UAV down: a boundary cell moves to a neighbouring
                // territory when that lowers the larger of the two routes. Moves between
                // UAVs below the makespan make room for the costliest one next time round.
                'improve: while evaluations < evaluation_cap && work < work_cap {
                    let mut by_cost: Vec<usize> = (0..n_uavs).collect();
                    by_cost.sort_by_key(|&u| (std::cmp::Reverse(costs[u]), u));
                    for &from in &by_cost {
                        let mut moves = boundaries[from]
                            .get_or_insert_with(|| self.boundary_moves(&labels, from))
                            .clone();
                        moves.shuffle(&mut rng);
                        for &(cell, to) in &moves {
                            if failed.failed(cell, from, to) {
                                continue;
                            }
                            labels[cell as usize] = to;
                            // The receiver's route first: where it is not shorter than the
                            // giver's, the move fails whatever the giver's route.
                            let (route_to, cost_to) =
                                self.route(&labels, to as usize, search, shorten);
                            evaluations += 1;
                            work += route_to.len() as u64;
                            let mut better = None;
                            if cost_to < costs[from] {
                                let (route_from, cost_from) =
                                    self.route(&labels, from, search, shorten);
                                evaluations += 1;
                                work += route_from.len() as u64;
                                better =
                                    (cost_from < costs[from]).then_some((route_from, cost_from));
                            }
                            if self.stop.requested() {
                                return None;
                            }
                            if let Some((route_from, cost_from)) = better {
                                routes[from] = route_from;
                                costs[from] = cost_from;
                                routes[to as usize] = route_to;
                                costs[to as usize] = cost_to;
                                failed.moved(from, to);
                                boundaries[from] = None;
                                boundaries[to as usize] = None;
                                for &next in self.table.neighbours(cell as usize) {
                                    boundaries[labels[next as usize] as usize] = None;
                                }
                                continue 'improve;
                            }
                            labels[cell as usize] = from as u32;
                            failed.fail(cell, from, to);
                            if evaluations >= evaluation_cap || work >= work_cap {
                                break 'improve;
                            }
                        }
                    }
                    if !optima.reached(&labels, &routes, &costs, self.target_epochs) {
                        break;
                    }
                    let from = by_cost[0];
                    let moves =
                        boundaries[from].get_or_insert_with(|| self.boundary_moves(&labels, from));
                    let Some((to, chunk)) = self.kick(&labels, moves, from, &mut rng) else {
                        break;
                    };
                    for &cell in &chunk {
                        labels[cell as usize] = to;
                    }
                    for uav in [from, to as usize] {
                        let (route, cost) = self.route(&labels, uav, search, shorten);
                        evaluations += 1;
                        work += route.len() as u64;
                        (routes[uav], costs[uav]) = (route, cost);
                    }
                    if self.stop.requested() {
                        return None;
                    }
                    failed.moved(from, to);
                    boundaries[from] = None;
                    boundaries[to as usize] = None;
                    for &cell in &chunk {
                        for &next in self.table.neighbours(cell as usize) {
                            boundaries[labels[next as usize] as usize] = None;
                        }
                    }
                }
                if let Some(partition) = optima.better_than(&costs) {
                    (labels, routes, costs) = (partition.labels, partition.routes, partition.costs);
                    boundaries = vec![None; n_uavs];
                }
            }
            evaluations +=
                self.absorb_transits(&mut labels, &mut routes, &mut costs, search, shortened)?;
        }
        let mut final_routes = routes.clone();
        for (uav, route) in final_routes.iter_mut().enumerate() {
            if let Some(shorter) = two_opt(
                &self.table,
                self.starts[uav],
                route,
                self.options.ends_home(),
                search,
                self.stop,
            ) {
                *route = shorter;
            }
            if let Some(shorter) = improve_route(
                &self.table,
                self.starts[uav],
                route,
                self.options.ends_home(),
                search,
                self.stop,
            ) {
                *route = shorter;
            }
        }
        if local_search {
            self.polish_longest(
                &mut final_routes,
                seed,
                u64::from(restart) | 1 << 34,
                search,
            );
        }
        let mut candidate = self.timed(&final_routes, evaluations)?;
        // The routes balanced against one another as they will be flown (`balance`); open
        // paths only: with return to start `tour` balances its closed tours, and these open
        // routes flown home, balanced as closed tours too (one round), shortened none of 18
        // plans on 32 x 32 fields and took time.
        if local_search && !self.options.ends_home() {
            let stream = u64::from(restart) | 1 << 36;
            let paths = (final_routes.as_slice(), false);
            if let Some((other, routes)) =
                self.balanced_rounds(paths, &candidate, (seed, stream), evaluations, search)?
            {
                candidate = other;
                final_routes = routes;
            }
        }
        let mut timed_routes = &final_routes;
        // Shorter routes can meet head-on where the longer ones did not; in crowded spaces
        // deconfliction may then fail, so the unshortened routes get their chance.
        if !candidate.complete() && final_routes != routes {
            let plain = self.timed(&routes, evaluations)?;
            if plain.beats(&candidate) {
                candidate = plain;
                timed_routes = &routes;
            }
        }
        if local_search {
            candidate = self.hand_over_tails(timed_routes.clone(), candidate, search)?;
        }
        if self.options.sorties().is_some() {
            let petals = self.petals(&labels, evaluations, search)?;
            if petals.beats(&candidate) {
                candidate = petals;
            }
        }
        Some(candidate)
    }

    /// Hands every cell that a UAV's route flies over on its way to the UAV that flies
    /// there, so the cell's owner need not come for it, and routes the owners anew over
    /// what is left (with `shorten`, shortened routes); an owner keeps its old route when
    /// the new one is not shorter (the old one still covers the smaller territory). Every
    /// route still covers its territory, so the plan covers the map, and no route gets
    /// longer. Repeated while an owner's route got shorter (its new way may pass other
    /// cells), a few times at most. The route evaluations spent, or `None` when a stop
    /// request cut it short. Not with battery limits, whose sorties each end at home.
    fn absorb_transits(
        &self,
        labels: &mut [u32],
        routes: &mut [Vec<u32>],
        costs: &mut [u64],
        search: &mut SearchBuffers,
        shorten: bool,
    ) -> Option<u64> {
        if self.options.sorties().is_some() || self.starts.len() < 2 {
            return Some(0);
        }
        let n_uavs = self.starts.len();
        let mut evaluations = 0;
        for _ in 0..TRANSIT_PASSES {
            let lost = hand_flown_cells(labels, &self.starts, routes);
            let mut shorter = false;
            for uav in (0..n_uavs).filter(|&uav| lost[uav]) {
                let (route, cost) = self.route(labels, uav, search, shorten);
                if self.stop.requested() {
                    return None;
                }
                evaluations += 1;
                if cost < costs[uav] {
                    routes[uav] = route;
                    costs[uav] = cost;
                    shorter = true;
                }
            }
            if !shorter {
                break;
            }
        }
        Some(evaluations)
    }

    /// Whether UAV `uav` can fly to `cell` and back within one sortie (always, without
    /// battery limits).
    fn reaches(&self, uav: usize, cell: u32) -> bool {
        self.options.sorties().is_none_or(|limits| {
            let moves = self.distances[uav][cell as usize];
            moves != UNREACHABLE
                && round_trip_epochs(moves, u64::from(self.periods[uav]))
                    <= u64::from(limits.endurance(uav))
        })
    }

    /// Gives every cell whose UAV cannot fly to it and back within one sortie to the UAV
    /// that can (the settings made sure one can) at the least distance times its `load`;
    /// whether any cell moved.
    fn within_reach(&self, labels: &mut [u32], load: &[f64]) -> bool {
        if self.options.sorties().is_none() {
            return false;
        }
        let mut moved = false;
        for cell in 0..labels.len() as u32 {
            if self.reaches(labels[cell as usize] as usize, cell) {
                continue;
            }
            let nearest = (0..self.starts.len())
                .filter(|&uav| self.reaches(uav, cell))
                .min_by(|&a, &b| {
                    let cost =
                        |uav: usize| f64::from(self.distances[uav][cell as usize]) * load[uav];
                    cost(a).total_cmp(&cost(b)).then(a.cmp(&b))
                });
            if let Some(uav) = nearest {
                labels[cell as usize] = uav as u32;
                moved = true;
            }
        }
        moved
    }

    /// UAV `uav`'s battery limits, if the UAVs fly sorties.
    fn battery(&self, uav: usize) -> Option<Battery<'_>> {
        self.options.sorties().map(|limits| Battery {
            home: self.starts[uav],
            home_moves: &self.distances[uav],
            endurance: limits.endurance(uav),
            swap: limits.swap(),
            period: self.periods[uav],
        })
    }

    /// The epochs UAV `uav`'s territory takes flown as petals, without conflicts; `None`
    /// when a stop request cut it short.
    fn petal_epochs(&self, labels: &[u32], uav: usize, search: &mut SearchBuffers) -> Option<u64> {
        let territory = territory(labels, uav);
        // The rounds weigh many territories: each layout from its first end only.
        let route = self.petal_route(
            uav,
            &territory,
            self.sortie_moves(uav, 0),
            Layouts::Rounds,
            search,
        )?;
        Some(self.petal_time(uav, &route))
    }

    /// The most moves UAV `uav` may fly in one sortie keeping `margin` epochs of its
    /// endurance in hand: a sortie of `m` moves lasts `(m - 1) p + 1` epochs, take-off to
    /// landing. 0 without battery limits.
    fn sortie_moves(&self, uav: usize, margin: u32) -> u64 {
        self.options.sorties().map_or(0, |limits| {
            let epochs = u64::from(limits.endurance(uav)).saturating_sub(u64::from(margin));
            epochs.saturating_sub(1) / u64::from(self.periods[uav]) + 1
        })
    }

    /// `cells` flown by UAV `uav` farthest first (`sortie::deep_petals` with ties `ties`),
    /// each sortie within `max_moves`: `Some(None)` when some cell lies too far, `None` when
    /// a stop request cut it short.
    fn farthest_first(
        &self,
        uav: usize,
        cells: &[u32],
        max_moves: u64,
        ties: u64,
        search: &mut SearchBuffers,
    ) -> Option<Option<Vec<u32>>> {
        let home = (self.starts[uav], &self.distances[uav][..]);
        let petals = deep_petals(&self.table, home, cells, max_moves, ties, search, self.stop);
        (!self.stop.requested()).then_some(petals)
    }

    /// The epochs UAV `uav`'s petal route takes without conflicts (`sortie::petal_cost`).
    fn petal_time(&self, uav: usize, route: &[u32]) -> u64 {
        let swap = self.options.sorties().map_or(0, |limits| limits.swap());
        petal_cost(route, self.periods[uav], swap)
    }

    /// UAV `uav`'s territory flown as petals of at most `max_moves` moves: its cells cut
    /// into wedges by the fans of its shortest paths and by their tree's branches, each
    /// laid out from its first end and, unless for the rounds, from its last too, and with
    /// [`Layouts::Farthest`] also flown farthest first (`sortie::deep_petals`) in that many
    /// ways; whichever flies in fewer epochs (the first on ties: fans, branches, both
    /// reversed, farthest first).
    /// `None` when a stop request cut it short or a cell lies too far for such a sortie.
    fn petal_route(
        &self,
        uav: usize,
        territory: &[u32],
        max_moves: u64,
        layouts: Layouts,
        search: &mut SearchBuffers,
    ) -> Option<Vec<u32>> {
        self.options.sorties()?;
        let home = self.starts[uav];
        let both_ends = layouts != Layouts::Rounds;
        let branches = self.petal_ranks[uav]
            .get_or_init(|| tree_ranks(&self.table, home, &self.distances[uav]));
        let fans =
            self.fan_ranks[uav].get_or_init(|| fan_ranks(&self.table, home, &self.distances[uav]));
        let cost = |route: &[u32]| self.petal_time(uav, route);
        let mut best: Option<Vec<u32>> = None;
        // Each layout from either end: where the wedges fall, and so how well the cells
        // left for the last sorties group, depends on the end the cutting starts from.
        for (ranks, reversed) in [
            (fans, false),
            (branches, false),
            (fans, true),
            (branches, true),
        ]
        .into_iter()
        .take(if both_ends { 4 } else { 2 })
        {
            let mut order = by_rank(ranks, home, territory);
            if reversed {
                order.reverse();
            }
            let route = petal_route(
                &self.table,
                home,
                &order,
                max_moves,
                &self.wedges,
                search,
                self.stop,
            );
            if self.stop.requested() {
                return None;
            }
            let Some(route) = route else {
                // Some cell lies too far for such a sortie, in every layout.
                return None;
            };
            if best.as_ref().is_none_or(|best| cost(&route) < cost(best)) {
                best = Some(route);
            }
        }
        let ways = match layouts {
            Layouts::Farthest(ways) => ways,
            _ => 0,
        };
        for ties in 0..ways {
            let Some(deep) = self.farthest_first(uav, territory, max_moves, ties, search)? else {
                break;
            };
            if best.as_ref().is_none_or(|best| cost(&deep) < cost(best)) {
                best = Some(deep);
            }
        }
        best
    }

    /// Hands every cell that a UAV's petals fly over to that UAV, so that its owner need
    /// not come for it, and flies the owners' smaller territories as petals anew (each of
    /// at most `max_moves` moves); an owner keeps its old petals when the new ones take no
    /// fewer epochs (they still cover the larger territory). Every route still covers its
    /// territory and none takes longer. Repeated while some owner's petals got shorter, a
    /// few times at most. `None` when a stop request cut it short.
    fn absorb_petal_transits(
        &self,
        labels: &[u32],
        routes: &mut [Vec<u32>],
        max_moves: &[u64],
        layouts: Layouts,
        search: &mut SearchBuffers,
    ) -> Option<()> {
        self.options.sorties()?;
        let n_uavs = self.starts.len();
        let cost = |uav: usize, route: &[u32]| self.petal_time(uav, route);
        let mut labels = labels.to_vec();
        for _ in 0..TRANSIT_PASSES {
            let lost = hand_flown_cells(&mut labels, &self.starts, routes);
            let mut shorter = false;
            for uav in (0..n_uavs).filter(|&uav| lost[uav]) {
                let route = self.petal_route(
                    uav,
                    &territory(&labels, uav),
                    max_moves[uav],
                    layouts,
                    search,
                );
                if self.stop.requested() {
                    return None;
                }
                if let Some(route) = route.filter(|r| cost(uav, r) < cost(uav, &routes[uav])) {
                    routes[uav] = route;
                    shorter = true;
                }
            }
            if !shorter {
                break;
            }
        }
        Some(())
    }

    /// Moves sorties off the UAV whose petals take longest: the cells one of its sorties
    /// alone covers go to another UAV, flown from its home as petals of their own after its
    /// other sorties (and the cells it does not reach as new petals of the longest UAV's),
    /// with `merge` the new petals then flown anew with the old ones in pairs and threes
    /// (`MERGE`; the longer UAV's first, the other's where it is then the longer), or
    /// the sortie is dropped when it covers nothing alone; the move that leaves the two
    /// UAVs' longer time least (then their sum) is made when it shortens the longest, at
    /// most `SORTIE_MOVES` times. `None` when a stop request cut it short.
    fn move_sorties(
        &self,
        routes: &mut [Vec<u32>],
        max_moves: &[u64],
        (layouts, merge): (Layouts, bool),
        search: &mut SearchBuffers,
    ) -> Option<()> {
        self.options.sorties()?;
        let n_uavs = self.starts.len();
        let n_free = self.table.n_free();
        let cost = |uav: usize, route: &[u32]| self.petal_time(uav, route);
        let nobody = vec![false; n_free];
        // A move's new petals: with `merge`, farthest first alone, as they are flown anew
        // with the old ones that way.
        let new_petals = |uav: usize, cells: &[u32], search: &mut SearchBuffers| {
            if merge {
                // A stop request is seen by the caller, as after `petal_route`.
                self.farthest_first(uav, cells, max_moves[uav], 0, search)
                    .flatten()
            } else {
                self.petal_route(uav, cells, max_moves[uav], layouts, search)
            }
        };
        for _ in 0..SORTIE_MOVES {
            let costs: Vec<u64> = (0..n_uavs).map(|uav| cost(uav, &routes[uav])).collect();
            let worst = (0..n_uavs)
                .max_by_key(|&uav| (costs[uav], std::cmp::Reverse(uav)))
                .unwrap_or(0);
            // How many sorties, of every UAV, fly over each cell.
            let mut flown = vec![0u32; n_free];
            let mut stamp = vec![usize::MAX; n_free];
            let mut id = 0;
            for route in routes.iter() {
                for sortie in sorties(route) {
                    id += 1;
                    for &cell in sortie {
                        if stamp[cell as usize] != id {
                            stamp[cell as usize] = id;
                            flown[cell as usize] += 1;
                        }
                    }
                }
            }
            for &start in &self.starts {
                flown[start as usize] = u32::MAX;
            }
            let flights: Vec<&[u32]> = sorties(&routes[worst]).collect();
            let mut best: Option<SortieMove> = None;
            let mut consider = |candidate: SortieMove| {
                if best.as_ref().is_none_or(|b| candidate.key() < b.key()) {
                    best = Some(candidate);
                }
            };
            for (j, sortie) in flights.iter().enumerate() {
                let mut alone: Vec<u32> = sortie
                    .iter()
                    .copied()
                    .filter(|&cell| flown[cell as usize] == 1)
                    .collect();
                alone.sort_unstable();
                alone.dedup();
                // Its other sorties, each followed by its landing.
                let without: Vec<u32> = flights
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != j)
                    .flat_map(|(_, sortie)| sortie.iter().copied().chain([LAND]))
                    .collect();
                let left = cost(worst, &without);
                if alone.is_empty() {
                    consider(SortieMove {
                        longer: left,
                        sum: left,
                        shrunk: without,
                        receiver: None,
                    });
                    continue;
                }
                for uav in (0..n_uavs).filter(|&uav| uav != worst && costs[uav] < costs[worst]) {
                    // The cells it reaches in a sortie; the rest stay with `worst`, flown
                    // as petals of their own.
                    let (given, kept): (Vec<u32>, Vec<u32>) = alone.iter().partition(|&&cell| {
                        2 * u64::from(self.distances[uav][cell as usize]) <= max_moves[uav]
                    });
                    if given.is_empty() {
                        continue;
                    }
                    let Some(extra) = new_petals(uav, &given, search) else {
                        if self.stop.requested() {
                            return None;
                        }
                        continue;
                    };
                    let mut grown = routes[uav].clone();
                    grown.extend_from_slice(&extra);
                    let mut shrunk = without.clone();
                    if !kept.is_empty() {
                        let Some(rest) = new_petals(worst, &kept, search) else {
                            if self.stop.requested() {
                                return None;
                            }
                            continue;
                        };
                        shrunk.extend_from_slice(&rest);
                    }
                    // Each UAV's new sorties flown anew with its old ones, which may then
                    // take them in fewer: the longer of the two first, the other where it is
                    // then the longer.
                    let mut sides = [
                        (uav, grown, sorties(&routes[uav]).count(), false),
                        (worst, shrunk, sorties(&without).count(), kept.is_empty()),
                    ];
                    if merge {
                        loop {
                            let [taken, left] = sides.each_ref().map(|side| cost(side.0, &side.1));
                            let longer = usize::from(left >= taken);
                            let (who, route, fresh, merged) = &mut sides[longer];
                            if *merged {
                                break;
                            }
                            *route = self.rebuilt_route(
                                *who,
                                route,
                                (&nobody, *fresh),
                                max_moves[*who],
                                MERGE,
                                search,
                            )?;
                            *merged = true;
                        }
                    }
                    let [(_, grown, ..), (_, shrunk, ..)] = sides;
                    let (taken, left) = (cost(uav, &grown), cost(worst, &shrunk));
                    consider(SortieMove {
                        longer: left.max(taken),
                        sum: left + taken,
                        shrunk,
                        receiver: Some((uav, grown)),
                    });
                }
            }
            let Some(best) = best.filter(|b| b.longer < costs[worst]) else {
                // No sortie moves with gain: the UAVs' petals flown anew over the cells
                // that they alone cover may open new moves.
                if self.replan_alone(routes, max_moves, layouts, search)? {
                    continue;
                }
                break;
            };
            routes[worst] = best.shrunk;
            if let Some((uav, grown)) = best.receiver {
                routes[uav] = grown;
            }
        }
        Some(())
    }

    /// Ruin and recreate on each UAV's sorties, the longest UAV first: every two, then every
    /// three of its sorties flown anew (`rebuilt_route`) over the cells that none of its
    /// other sorties and no other UAV's route fly over, within `REBUILD_SORTIES` sorties
    /// built per UAV. Every route still covers what it covered and none takes longer.
    /// `None` when a stop request cut it short.
    fn rebuild_sorties(
        &self,
        routes: &mut [Vec<u32>],
        max_moves: &[u64],
        search: &mut SearchBuffers,
    ) -> Option<()> {
        self.options.sorties()?;
        let n_uavs = self.starts.len();
        let n_free = self.table.n_free();
        let cost = |uav: usize, route: &[u32]| self.petal_time(uav, route);
        let mut order: Vec<usize> = (0..n_uavs).collect();
        order.sort_by_key(|&uav| (std::cmp::Reverse(cost(uav, &routes[uav])), uav));
        for uav in order {
            let mut others = vec![false; n_free];
            for (_, route) in routes.iter().enumerate().filter(|&(other, _)| other != uav) {
                for &cell in route.iter().filter(|&&cell| cell != LAND) {
                    others[cell as usize] = true;
                }
            }
            let rebuilt = self.rebuilt_route(
                uav,
                &routes[uav],
                (&others, 0),
                max_moves[uav],
                (REBUILD_WAYS, REBUILD_SORTIES),
                search,
            )?;
            routes[uav] = rebuilt;
        }
        Some(())
    }

    /// `uav`'s route of petals with groups of its sorties flown anew: every two, then every
    /// three of them, each group holding a sortie from the `fresh`-th on or one flown anew
    /// before, are flown farthest first (`sortie::deep_petals`, in `ways` ways: ties as
    /// they fall, then drawn from seeds 1, 2, ...) over the cells that none of its other
    /// sorties fly over and `others` does not mark; a rebuild is kept when the petals then
    /// take fewer epochs (fewer sorties, or shorter ones), and the search starts again from
    /// it, within `budget` sorties built. The route covers all it covered but the cells
    /// `others` marks, and takes no longer. `None` when a stop request cut it short.
    fn rebuilt_route(
        &self,
        uav: usize,
        route: &[u32],
        (others, fresh): (&[bool], usize),
        max_moves: u64,
        (ways, budget): (u64, usize),
        search: &mut SearchBuffers,
    ) -> Option<Vec<u32>> {
        let home = self.starts[uav];
        let cost = |route: &[u32]| self.petal_time(uav, route);
        // Its sorties, each with whether it is fresh.
        let mut flights: Vec<(Vec<u32>, bool)> = sorties(route)
            .enumerate()
            .map(|(i, sortie)| (sortie.to_vec(), i >= fresh))
            .collect();
        let mut best = cost(route);
        let mut improved = false;
        let mut seen = vec![false; self.table.n_free()];
        let mut built = 0usize;
        'rebuilt: while built < budget {
            let n = flights.len();
            let pairs = (0..n).flat_map(|i| (i + 1..n).map(move |j| vec![i, j]));
            let triples = (0..n)
                .flat_map(|i| (i + 1..n).flat_map(move |j| (j + 1..n).map(move |l| vec![i, j, l])));
            let groups = pairs
                .chain(triples)
                .filter(|group| group.iter().any(|&i| flights[i].1));
            for group in groups {
                let (ruined, kept): (Vec<_>, Vec<_>) = (0..n).partition(|i| group.contains(i));
                for &cell in kept.iter().flat_map(|&i| &flights[i].0) {
                    seen[cell as usize] = true;
                }
                let mut todo = Vec::new();
                for &cell in ruined.iter().flat_map(|&i| &flights[i].0) {
                    if cell != home && !others[cell as usize] && !seen[cell as usize] {
                        seen[cell as usize] = true;
                        todo.push(cell);
                    }
                }
                for &cell in kept.iter().flat_map(|&i| &flights[i].0).chain(&todo) {
                    seen[cell as usize] = false;
                }
                let kept_route: Vec<u32> = kept
                    .iter()
                    .flat_map(|&i| flights[i].0.iter().copied().chain([LAND]))
                    .collect();
                for ties in 0..ways {
                    let Some(rebuilt) = self.farthest_first(uav, &todo, max_moves, ties, search)?
                    else {
                        break;
                    };
                    built += sorties(&rebuilt).count().max(1);
                    let mut route = kept_route.clone();
                    route.extend_from_slice(&rebuilt);
                    let epochs = cost(&route);
                    if epochs < best {
                        best = epochs;
                        improved = true;
                        flights = kept.iter().map(|&i| flights[i].clone()).collect();
                        flights.extend(sorties(&rebuilt).map(|sortie| (sortie.to_vec(), true)));
                        continue 'rebuilt;
                    }
                    if built >= budget {
                        break 'rebuilt;
                    }
                }
            }
            break;
        }
        if !improved {
            return Some(route.to_vec());
        }
        Some(
            flights
                .iter()
                .flat_map(|(sortie, _)| sortie.iter().copied().chain([LAND]))
                .collect(),
        )
    }

    /// Flies each UAV's petals anew over the cells no other UAV's petals fly over, from
    /// the longest down, kept where they take fewer epochs; whether any did. `None` when a
    /// stop request cut it short.
    fn replan_alone(
        &self,
        routes: &mut [Vec<u32>],
        max_moves: &[u64],
        layouts: Layouts,
        search: &mut SearchBuffers,
    ) -> Option<bool> {
        self.options.sorties()?;
        let n_uavs = self.starts.len();
        let cost = |uav: usize, route: &[u32]| self.petal_time(uav, route);
        let mut order: Vec<usize> = (0..n_uavs).collect();
        order.sort_by_key(|&uav| (std::cmp::Reverse(cost(uav, &routes[uav])), uav));
        let mut changed = false;
        for uav in order {
            // The UAVs whose petals fly over each cell: none, one (which), or several.
            let mut flier = vec![NO_FLIER; self.table.n_free()];
            for (other, route) in routes.iter().enumerate() {
                for &cell in route.iter().filter(|&&cell| cell != LAND) {
                    let at = &mut flier[cell as usize];
                    if *at == NO_FLIER {
                        *at = other as u32;
                    } else if *at != other as u32 {
                        *at = SEVERAL_FLIERS;
                    }
                }
            }
            for &start in &self.starts {
                flier[start as usize] = NO_FLIER;
            }
            let alone: Vec<u32> = (0..flier.len() as u32)
                .filter(|&cell| flier[cell as usize] == uav as u32)
                .collect();
            let route = self.petal_route(uav, &alone, max_moves[uav], layouts, search);
            if self.stop.requested() {
                return None;
            }
            if let Some(route) = route.filter(|route| cost(uav, route) < cost(uav, &routes[uav])) {
                routes[uav] = route;
                changed = true;
            }
        }
        Some(changed)
    }

    /// The territories flown as petals (`sortie::petal_route`), each sortie a closed tour
    /// from home, the cells other petals fly over handed to their flier, sorties moved off
    /// the longest UAV and groups of each UAV's sorties flown anew where they then take
    /// fewer epochs, timed; then from there sorties moved again with each move's new
    /// sorties flown anew with the old ones and groups flown anew again, timed too (alone,
    /// in place of the first moves, it made some plans longer); with each of
    /// `FINAL_LAYOUTS` in turn (farthest first in four ways, in one, and the wedges alone:
    /// petals that fly in fewer epochs alone can time longer beside the others'), the best
    /// timing kept, and routes the same as an earlier timing's timed once. A timing whose
    /// waits stretched a sortie past its endurance is tried again with petals shorter by a
    /// margin. `None` when a stop request cut it short.
    fn petals(
        &self,
        labels: &[u32],
        evaluations: u64,
        search: &mut SearchBuffers,
    ) -> Option<Candidate> {
        self.options.sorties()?;
        let n_uavs = self.starts.len();
        let territories: Vec<Vec<u32>> = (0..n_uavs).map(|uav| territory(labels, uav)).collect();
        let mut best: Option<Candidate> = None;
        for &margin in &SORTIE_MARGINS {
            let max_moves: Vec<u64> = (0..n_uavs)
                .map(|uav| self.sortie_moves(uav, margin))
                .collect();
            let mut complete = false;
            let mut timed_routes: Vec<Vec<Vec<u32>>> = Vec::new();
            for layouts in FINAL_LAYOUTS {
                let mut routes = Vec::with_capacity(n_uavs);
                for (uav, territory) in territories.iter().enumerate() {
                    let route = self.petal_route(uav, territory, max_moves[uav], layouts, search);
                    if self.stop.requested() {
                        return None;
                    }
                    // A margin too large to fit the farthest cell: no petals at this margin.
                    let Some(route) = route else { break };
                    routes.push(route);
                }
                if routes.len() < n_uavs {
                    return Some(best.unwrap_or_else(|| self.at_starts()));
                }
                self.absorb_petal_transits(labels, &mut routes, &max_moves, layouts, search)?;
                self.move_sorties(&mut routes, &max_moves, (layouts, false), search)?;
                self.rebuild_sorties(&mut routes, &max_moves, search)?;
                // Both timed: the second pass never lengthens the longest UAV's petals, but
                // its routes can time longer beside one another.
                let mut merged = routes.clone();
                self.move_sorties(&mut merged, &max_moves, (layouts, true), search)?;
                self.rebuild_sorties(&mut merged, &max_moves, search)?;
                for routes in [routes, merged] {
                    // The same routes as with an earlier layout: the same timing.
                    if timed_routes.contains(&routes) {
                        continue;
                    }
                    let candidate = self.timed_once(&routes, evaluations, 0)?;
                    timed_routes.push(routes);
                    complete |= candidate.complete();
                    if best.as_ref().is_none_or(|b| candidate.beats(b)) {
                        best = Some(candidate);
                    }
                }
            }
            if complete {
                break;
            }
        }
        Some(best.unwrap_or_else(|| self.at_starts()))
    }

    /// Times routes into epochs without conflicts; `None` when a stop request cut the
    /// timing short. With sorties, a timing whose waits stretched a sortie past its
    /// endurance is tried again with a larger margin kept for the way home.
    pub(super) fn timed(&self, routes: &[Vec<u32>], evaluations: u64) -> Option<Candidate> {
        let margins: &[u32] = if self.options.sorties().is_some() {
            &SORTIE_MARGINS
        } else {
            &[0]
        };
        let mut best: Option<Candidate> = None;
        for &margin in margins {
            let candidate = self.timed_once(routes, evaluations, margin)?;
            let complete = candidate.complete();
            if best.as_ref().is_none_or(|b| candidate.beats(b)) {
                best = Some(candidate);
            }
            if complete {
                break;
            }
        }
        best
    }

    /// Times routes into epochs without conflicts, keeping `margin` epochs in hand for
    /// waits on a sortie's way home; `None` when a stop request cut the timing short.
    /// Without battery limits, where the timing is incomplete or longer than the longest
    /// route (and its way home) alone, the routes are timed again with each of
    /// `OTHER_PATIENCE` as the epochs a blocked UAV waits before one steps aside, and where
    /// the best of these is still incomplete (it stalled, or reached the epoch cap), once
    /// more with UAVs going round parked ones (`Flight::round_parked`); the best timing is
    /// kept: no timing is worse than the one with the default patience.
    fn timed_once(&self, routes: &[Vec<u32>], evaluations: u64, margin: u32) -> Option<Candidate> {
        let mut best = self.timed_patiently(routes, evaluations, margin, (PATIENCE, false))?;
        if self.options.sorties().is_some() {
            return Some(best);
        }
        let unhindered = self.unhindered_epochs(routes);
        for patience in OTHER_PATIENCE {
            if best.complete() && u64::from(best.epochs) <= unhindered {
                break;
            }
            let other = self.timed_patiently(routes, evaluations, margin, (patience, false))?;
            if other.beats(&best) {
                best = other;
            }
        }
        if !best.complete() {
            let other = self.timed_patiently(routes, evaluations, margin, (PATIENCE, true))?;
            if other.beats(&best) {
                best = other;
            }
        }
        Some(best)
    }

    /// The timed plan's last new cells handed to UAVs that are done sooner (without return
    /// to start or sorties, on a complete plan): each UAV whose last first visit sets the
    /// makespan gives that cell up (its route ends before it) to one of the UAVs that could
    /// be there soonest by the timing (when it let them finish, plus the flight on from
    /// their route's end, or a detour there and back from the nearest cell of their route,
    /// which delays the rest of it; up to `TAIL_RECEIVERS` of them), and the routes are
    /// timed again; a handover is kept when the plan is shorter, or as long with fewer UAVs
    /// setting its makespan, so that the next ones can follow. Waits and detours are the
    /// timing's, so this sees time that the route lengths the local search weighs do not:
    /// UAVs that a pad or a crowd held up finish late, others early nearby. Within
    /// `TAIL_WORK` UAV-epochs of timing and `TAIL_TIMINGS_PER_UAV` timings per UAV, each
    /// counted as a route evaluation. `routes` are those `best` was timed from. `None`
    /// when a stop request cut it short.
    fn hand_over_tails(
        &self,
        mut routes: Vec<Vec<u32>>,
        mut best: Candidate,
        search: &mut SearchBuffers,
    ) -> Option<Candidate> {
        let n_uavs = self.starts.len();
        let n_free = self.table.n_free();
        if n_uavs < 2 || self.options.ends_home() || !best.complete() {
            return Some(best);
        }
        let mut timings = (TAIL_TIMINGS_PER_UAV * n_uavs) as u64;
        let mut work = 0u64;
        let (mut from_tail, mut queue) = (Vec::new(), Vec::new());
        'rounds: while let Some(makespan) = best.covered_at {
            let tails = last_first_visits(&best.cells, makespan, n_free);
            if tails.is_empty() {
                break;
            }
            let binding = tails.len();
            for &(giver, cell) in &tails {
                let Some(cut) = routes[giver].iter().position(|&c| c == cell) else {
                    continue;
                };
                distances_into(&self.table, &[cell], &mut from_tail, &mut queue);
                // Receivers by the epoch they could be there: when the timing let them
                // finish, plus the flight on from their route's end, or a detour there and
                // back from the nearest cell of their route, which delays the rest of it.
                let mut receivers: Vec<(u64, usize, usize)> = (0..n_uavs)
                    .filter(|&uav| uav != giver)
                    .filter_map(|uav| {
                        let route = &routes[uav];
                        let (moves, at) = std::iter::once(self.starts[uav])
                            .chain(route.iter().copied())
                            .enumerate()
                            .filter(|&(_, c)| !matches!(from_tail[c as usize], 0 | UNREACHABLE))
                            .map(|(at, c)| {
                                let moves = u64::from(from_tail[c as usize]);
                                (if at == route.len() { moves } else { 2 * moves }, at)
                            })
                            .min_by_key(|&(moves, at)| (moves, std::cmp::Reverse(at)))?;
                        let done = u64::from(settled_at(&best.cells[uav]))
                            + moves * u64::from(self.periods[uav]);
                        Some((done, uav, at))
                    })
                    .filter(|&(done, _, _)| done < u64::from(makespan))
                    .collect();
                receivers.sort_unstable();
                for &(_, receiver, at) in receivers.iter().take(TAIL_RECEIVERS) {
                    if timings == 0 || work >= TAIL_WORK {
                        break 'rounds;
                    }
                    timings -= 1;
                    work += u64::from(makespan) * n_uavs as u64;
                    let mut tried = routes.clone();
                    tried[giver].truncate(cut);
                    let route = &mut tried[receiver];
                    let from = if at == 0 {
                        self.starts[receiver]
                    } else {
                        route[at - 1]
                    };
                    let mut way = Vec::new();
                    search.path_into(&self.table, from, cell, &mut way);
                    if at < route.len() {
                        // There and back to `from`, then on along the route.
                        let back: Vec<u32> = way[..way.len() - 1]
                            .iter()
                            .rev()
                            .copied()
                            .chain(std::iter::once(from))
                            .collect();
                        way.extend(back);
                    }
                    route.splice(at..at, way);
                    let timed = self.timed(&tried, best.evaluations + 1)?;
                    let fewer = |c: &Candidate| {
                        c.covered_at.map_or(usize::MAX, |at| {
                            last_first_visits(&c.cells, at, n_free).len()
                        })
                    };
                    let shorter = timed.complete()
                        && (timed.epochs < best.epochs
                            || (timed.epochs == best.epochs && fewer(&timed) < binding));
                    if shorter {
                        (routes, best) = (tried, timed);
                        continue 'rounds;
                    }
                    best.evaluations += 1;
                }
            }
            break;
        }
        Some(best)
    }

    /// The makespan of `routes` if no UAV ever waited: the largest route cost.
    fn unhindered_epochs(&self, routes: &[Vec<u32>]) -> u64 {
        routes
            .iter()
            .enumerate()
            .map(|(uav, route)| self.route_cost(uav, route))
            .max()
            .unwrap_or(0)
    }

    /// `timed_with` at the given patience and rule for parked UAVs (`Flight::round_parked`):
    /// where two UAVs blocked each other and the UAV with less work left was not the one
    /// that stepped aside, the routes are timed again with that one stepping aside
    /// (`Yielding::LessWork`), and the better timing is kept.
    fn timed_patiently(
        &self,
        routes: &[Vec<u32>],
        evaluations: u64,
        margin: u32,
        rules: (u32, bool),
    ) -> Option<Candidate> {
        let (first, contested) =
            self.timed_with(routes, evaluations, margin, Yielding::HigherNumbered, rules)?;
        if !contested {
            return Some(first);
        }
        let (second, _) =
            self.timed_with(routes, evaluations, margin, Yielding::LessWork, rules)?;
        Some(if second.beats(&first) { second } else { first })
    }

    /// Times routes with the given rule for who steps aside; the candidate and whether the
    /// other rule would have chosen otherwise somewhere.
    fn timed_with(
        &self,
        routes: &[Vec<u32>],
        evaluations: u64,
        margin: u32,
        yielding: Yielding,
        (patience, round_parked): (u32, bool),
    ) -> Option<(Candidate, bool)> {
        let endurance: Vec<u32> = (0..self.starts.len())
            .map(|uav| self.options.sorties().map_or(0, |l| l.endurance(uav)))
            .collect();
        let timed = deconflict(
            &self.table,
            &Flight {
                starts: &self.starts,
                routes,
                periods: &self.periods,
                return_to_start: self.options.return_to_start(),
                separation: self.options.separation(),
                sorties: self.options.sorties().map(|limits| SortieFlight {
                    endurance: &endurance,
                    swap: limits.swap(),
                    home_moves: &self.distances,
                    margin,
                }),
                yielding,
                patience,
                round_parked,
            },
            self.max_epochs,
            self.stop,
        )?;
        let epochs = match timed.covered_at {
            Some(at) if !self.options.ends_home() => at,
            _ => timed.cells[0].len() as u32 - 1,
        };
        let candidate = Candidate {
            cells: timed.cells,
            epochs,
            covered_at: timed.covered_at,
            finished: timed.finished,
            sorties: timed.sorties,
            evaluations,
        };
        Some((candidate, timed.contested))
    }

    /// The plan of a run stopped before any restart finished: every UAV at its start.
    pub(super) fn at_starts(&self) -> Candidate {
        let mut seen = vec![false; self.table.n_free()];
        for &start in &self.starts {
            seen[start as usize] = true;
        }
        let covered = seen.iter().all(|&s| s);
        Candidate {
            cells: self.starts.iter().map(|&start| vec![start]).collect(),
            epochs: 0,
            covered_at: covered.then_some(0),
            finished: covered,
            sorties: vec![Vec::new(); self.starts.len()],
            evaluations: 0,
        }
    }

    /// A partition from one covering tour of the whole map, cut among the UAVs
    /// (`split::split_tour`). The tour is a greedy route from one of the starts, jittered
    /// after the first such restart, improved as a closed tour. `None` when a stop request
    /// cut it short.
    fn split(
        &self,
        restart: u32,
        rng: &mut ChaCha8Rng,
        search: &mut SearchBuffers,
    ) -> Option<Partition> {
        let n_uavs = self.starts.len();
        let from = self.starts[(restart / 3) as usize % n_uavs];
        let mut target = vec![true; self.table.n_free()];
        let jitter = (restart > 2).then_some(rng);
        let mut tour = greedy_route(&self.table, from, &mut target, search, jitter, self.stop);
        if let Some(shorter) = improve_route(&self.table, from, &tour, true, search, self.stop) {
            tour = shorter;
        }
        if self.stop.requested() {
            return None;
        }
        let order = first_visits(self.table.n_free(), from, &tour);
        let (labels, shares) = split_tour(
            &self.table,
            &order,
            &self.starts,
            &self.distances,
            &self.periods,
            self.options.return_to_start(),
            search,
            self.stop,
        )?;
        let (routes, costs) = shares.into_iter().map(|s| (s.route, s.cost)).unzip();
        Some(Partition {
            labels,
            routes,
            costs,
        })
    }

    /// Routes balanced against one another as they will be flown (`balance_routes`; with
    /// `home` as closed tours, the flight home counted), the longest then polished again
    /// (`polish_longest`, from the ChaCha8 stream `(seed, stream | round << 40)` in round
    /// `round`) and timed; again from those routes, for up to `ROUTE_BALANCE_ROUNDS`
    /// rounds, while a round shortens the longest route flown alone and the balance finds a
    /// move. The best timing that beats `candidate`, with its routes, or none; `None` when a
    /// stop request cut it short.
    pub(super) fn balanced_rounds(
        &self,
        (routes, home): (&[Vec<u32>], bool),
        candidate: &Candidate,
        (seed, stream): (u64, u64),
        evaluations: u64,
        search: &mut SearchBuffers,
    ) -> Option<Option<(Candidate, Vec<Vec<u32>>)>> {
        let mut best: Option<(Candidate, Vec<Vec<u32>>)> = None;
        let mut alone = self.unhindered_epochs(routes);
        let mut from = routes.to_vec();
        for round in 0..ROUTE_BALANCE_ROUNDS {
            let balanced = balance_routes(
                &self.table,
                &self.starts,
                &from,
                &self.periods,
                home,
                search,
                self.stop,
            );
            if self.stop.requested() {
                return None;
            }
            let Some(mut balanced) = balanced else {
                break;
            };
            self.polish_longest(&mut balanced, seed, stream | round << 40, search);
            let timed = self.timed(&balanced, evaluations)?;
            if timed.beats(best.as_ref().map_or(candidate, |(b, _)| b)) {
                best = Some((timed, balanced.clone()));
            }
            let now = self.unhindered_epochs(&balanced);
            if now >= alone {
                break;
            }
            alone = now;
            from = balanced;
        }
        Some(best)
    }

    /// Polishes the longest routes (`polish_route`), longest first, while one is at least as
    /// long as every route polished before it (a route below that cannot shorten the
    /// makespan; one tied with it is polished too, so that routes tied at the top can all
    /// come down) and longer than the search's target. Draws from the ChaCha8 stream `(seed, stream)`.
    pub(super) fn polish_longest(
        &self,
        routes: &mut [Vec<u32>],
        seed: u64,
        stream: u64,
        search: &mut SearchBuffers,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        let cost = |uav: usize, route: &[u32]| self.route_cost(uav, route);
        let mut by_cost: Vec<usize> = (0..routes.len()).collect();
        by_cost.sort_by_key(|&u| (std::cmp::Reverse(cost(u, &routes[u])), u));
        let mut longest = 0;
        for uav in by_cost {
            let before = cost(uav, &routes[uav]);
            if before < longest || before <= self.target_epochs || self.stop.requested() {
                break;
            }
            if let Some(shorter) = polish_route(
                &self.table,
                self.starts[uav],
                &routes[uav],
                self.options.ends_home(),
                &mut rng,
                search,
                self.stop,
            ) && cost(uav, &shorter) <= before
            {
                routes[uav] = shorter;
            }
            longest = longest.max(cost(uav, &routes[uav]));
        }
    }

    /// A kick out of a local optimum: a few cells of `uav`'s territory, grown from a random
    /// one of its boundary `moves` (`boundary_moves`), with the neighbour that gets them.
    fn kick(
        &self,
        labels: &[u32],
        moves: &[(u32, u32)],
        uav: usize,
        rng: &mut ChaCha8Rng,
    ) -> Option<(u32, Vec<u32>)> {
        if moves.is_empty() {
            return None;
        }
        let (cell, to) = moves[rng.random_range(0..moves.len())];
        let chunk = kick_chunk(
            cell,
            |c| self.table.neighbours(c as usize),
            |c| {
                labels[c as usize] == uav as u32
                    && c != self.starts[uav]
                    && self.reaches(to as usize, c)
            },
            rng,
        );
        Some((to, chunk))
    }

    /// Cells of `uav`'s territory (its start excepted) next to another territory, with the
    /// neighbouring UAV, in cell order.
    fn boundary_moves(&self, labels: &[u32], uav: usize) -> Vec<(u32, u32)> {
        let mut moves = Vec::new();
        for cell in 0..self.table.n_free() {
            if labels[cell] != uav as u32 || cell as u32 == self.starts[uav] {
                continue;
            }
            for &next in self.table.neighbours(cell) {
                let other = labels[next as usize];
                if other != uav as u32
                    && self.reaches(other as usize, cell as u32)
                    && !moves.contains(&(cell as u32, other))
                {
                    moves.push((cell as u32, other));
                }
            }
        }
        moves
    }
}

/// A kick's chunk: 1 to `KICK_CELLS` items (cells, or closed tours' nodes), grown
/// breadth-first from `first` over `neighbours` through the items `movable` allows, each
/// item's neighbours taken in random order.
pub(super) fn kick_chunk<'n>(
    first: u32,
    neighbours: impl Fn(u32) -> &'n [u32],
    movable: impl Fn(u32) -> bool,
    rng: &mut ChaCha8Rng,
) -> Vec<u32> {
    let size = rng.random_range(1..=KICK_CELLS);
    let mut chunk = vec![first];
    let mut next = 0;
    while chunk.len() < size && next < chunk.len() {
        let mut around: Vec<u32> = neighbours(chunk[next])
            .iter()
            .copied()
            .filter(|&item| movable(item) && !chunk.contains(&item))
            .collect();
        around.shuffle(rng);
        for item in around {
            if chunk.len() < size {
                chunk.push(item);
            }
        }
        next += 1;
    }
    chunk
}

/// A plan's route costs as the local search ranks them: the makespan, then the sum.
fn cost_key(costs: &[u64]) -> (u64, u64) {
    (costs.iter().copied().max().unwrap_or(0), costs.iter().sum())
}

/// The best local optimum a boundary local search has reached (by `cost_key`), and the
/// local optima reached since without beating it.
#[derive(Default)]
pub(super) struct Optima {
    best: Option<((u64, u64), Partition)>,
    stale: usize,
}

impl Optima {
    /// Records a local optimum; whether the search should kick out of it: not after
    /// `KICKS_WITHOUT_GAIN` optima in a row that beat no earlier one, nor once its longest
    /// route is no longer than `target`.
    pub(super) fn reached(
        &mut self,
        labels: &[u32],
        routes: &[Vec<u32>],
        costs: &[u64],
        target: u64,
    ) -> bool {
        let key = cost_key(costs);
        if self.best.as_ref().is_none_or(|(best, _)| key < *best) {
            let partition = Partition {
                labels: labels.to_vec(),
                routes: routes.to_vec(),
                costs: costs.to_vec(),
            };
            self.best = Some((key, partition));
            self.stale = 0;
        } else {
            self.stale += 1;
        }
        self.stale < KICKS_WITHOUT_GAIN && key.0 > target
    }

    /// The best optimum, when it beats a search that ended at `costs`.
    pub(super) fn better_than(self, costs: &[u64]) -> Option<Partition> {
        let key = cost_key(costs);
        self.best
            .filter(|(best, _)| *best < key)
            .map(|(_, partition)| partition)
    }
}

/// UAV `uav`'s dense cells under `labels`, in cell order.
/// Hands every cell a route flies over (the first route to fly over it, starts and
/// landings aside) to that route's UAV in `labels`; which UAVs lost cells.
fn hand_flown_cells(labels: &mut [u32], starts: &[u32], routes: &[Vec<u32>]) -> Vec<bool> {
    let mut lost = vec![false; routes.len()];
    let mut handed = vec![false; labels.len()];
    for &start in starts {
        handed[start as usize] = true;
    }
    for (uav, route) in routes.iter().enumerate() {
        for &cell in route.iter().filter(|&&cell| cell != LAND) {
            let owner = labels[cell as usize] as usize;
            if owner != uav && !handed[cell as usize] {
                handed[cell as usize] = true;
                labels[cell as usize] = uav as u32;
                lost[owner] = true;
            }
        }
    }
    lost
}

fn territory(labels: &[u32], uav: usize) -> Vec<u32> {
    (0..labels.len() as u32)
        .filter(|&cell| labels[cell as usize] == uav as u32)
        .collect()
}

/// The UAVs whose first visit of a cell comes at epoch `at`, each with that cell, in UAV
/// order (`cells[u][t]` is UAV `u`'s dense cell of `n_free` at epoch `t`; no two UAVs share
/// a cell).
fn last_first_visits(cells: &[Vec<u32>], at: u32, n_free: usize) -> Vec<(usize, u32)> {
    let mut seen = vec![false; n_free];
    let at = at as usize;
    for t in 0..at {
        for trajectory in cells {
            if let Some(&cell) = trajectory.get(t).or(trajectory.last()) {
                seen[cell as usize] = true;
            }
        }
    }
    cells
        .iter()
        .enumerate()
        .filter_map(|(uav, trajectory)| {
            let &cell = trajectory.get(at).or(trajectory.last())?;
            (!seen[cell as usize]).then_some((uav, cell))
        })
        .collect()
}

/// The epoch from which a trajectory stays on one cell.
fn settled_at(trajectory: &[u32]) -> u32 {
    let last = trajectory.last();
    let moving = trajectory
        .iter()
        .rposition(|c| Some(c) != last)
        .map_or(0, |t| t + 1);
    moving as u32
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::plan::generate::{pad_starts, random_field, spread_starts, top_middle};
    use crate::plan::model::Grid;
    use crate::plan::model::graph::distances;
    use crate::plan::revisit::territory::clustered;

    /// The move table of `grid` and the dense cells of `n_uavs` starts on a pad in the
    /// middle of its top border.
    fn on_a_pad(grid: &Grid, n_uavs: usize) -> (MoveTable, Vec<u32>) {
        let table = MoveTable::new(grid);
        let starts = pad_starts(grid, n_uavs, top_middle(grid))
            .iter()
            .map(|&c| table.dense_of(grid.index(c)).unwrap() as u32)
            .collect();
        (table, starts)
    }

    /// A random `size` x `size` field with four UAVs spread over its border.
    fn four_on_the_border(size: usize, seed: u64) -> (MoveTable, Vec<u32>) {
        let grid = random_field(size, size, 0.2, seed);
        let table = MoveTable::new(&grid);
        let starts = spread_starts(&grid, 4)
            .iter()
            .map(|&c| table.dense_of(grid.index(c)).unwrap() as u32)
            .collect();
        (table, starts)
    }

    /// Each cell's UAV: the one whose start is fewest moves away.
    fn nearest_labels(plan: &Planning<'_>) -> Vec<u32> {
        (0..plan.table.n_free())
            .map(|cell| {
                (0..plan.starts.len() as u32)
                    .min_by_key(|&u| plan.distances[u as usize][cell])
                    .unwrap()
            })
            .collect()
    }

    /// Each UAV's territory flown as petals in every layout, farthest first in four ways.
    fn final_petals(
        plan: &Planning<'_>,
        labels: &[u32],
        max_moves: &[u64],
        search: &mut SearchBuffers,
    ) -> Vec<Vec<u32>> {
        (0..plan.starts.len())
            .map(|uav| {
                let cells = territory(labels, uav);
                plan.petal_route(uav, &cells, max_moves[uav], Layouts::Farthest(4), search)
                    .unwrap()
            })
            .collect()
    }

    pub(in crate::plan::revisit) fn planning<'m>(
        table: MoveTable,
        starts: &[u32],
        options: &'m PlanOptions,
    ) -> Planning<'m> {
        Planning {
            distances: starts.iter().map(|&s| distances(&table, &[s])).collect(),
            assign_order: OnceLock::new(),
            straight_lines: OnceLock::new(),
            sectors: OnceLock::new(),
            geodesic_sectors: OnceLock::new(),
            pad: clustered(&table, starts),
            starts: starts.to_vec(),
            periods: vec![1; starts.len()],
            table,
            options,
            max_epochs: 1000,
            target_epochs: 0,
            connected: true,
            stop: Stop::never(),
            wedges: Wedges::default(),
            petal_ranks: starts.iter().map(|_| OnceLock::new()).collect(),
            fan_ranks: starts.iter().map(|_| OnceLock::new()).collect(),
        }
    }

    /// A 1 x 9 corridor with UAVs at `starts`.
    fn corridor<'m>(starts: &[u32], options: &'m PlanOptions) -> Planning<'m> {
        planning(
            MoveTable::new(&Grid::parse(".........\n").unwrap()),
            starts,
            options,
        )
    }

    /// The routes of `n_uavs` UAVs over sectors by the way out (`Sectors::geodesic`).
    fn sector_routes(plan: &Planning<'_>, search: &mut SearchBuffers) -> Vec<Vec<u32>> {
        let n_uavs = plan.starts.len();
        let labels = Sectors::geodesic(&plan.table, &plan.starts).labels(&vec![1.0; n_uavs]);
        (0..n_uavs)
            .map(|uav| plan.route(&labels, uav, search, true).0)
            .collect()
    }

    #[test]
    fn the_local_search_budget_grows_with_the_square_of_large_swarms() {
        for k in [1, 2, 8] {
            assert_eq!(swarm_evaluations(4000, k), 4000);
        }
        assert_eq!(swarm_evaluations(4000, 12), 9000);
        assert_eq!(swarm_evaluations(4000, 16), 16_000);
        assert_eq!(swarm_evaluations(4000, 24), 36_000);
        assert_eq!(swarm_evaluations(4000, 32), 64_000);
        assert_eq!(swarm_evaluations(0, 64), 0);
        assert_eq!(swarm_evaluations(u64::MAX, 64), u64::MAX);
    }

    #[test]
    fn other_patiences_never_lengthen_a_timing_and_shorten_some() {
        let options = PlanOptions::default();
        let mut shortened = 0;
        for seed in 0..6 {
            let (table, starts) = on_a_pad(&random_field(24, 24, 0.2, seed), 12);
            let plan = planning(table, &starts, &options);
            let routes = sector_routes(&plan, &mut SearchBuffers::default());
            let default = plan
                .timed_patiently(&routes, 0, 0, (PATIENCE, false))
                .unwrap();
            let best = plan.timed_once(&routes, 0, 0).unwrap();
            assert!(best.complete(), "seed {seed}");
            assert!(best.epochs <= default.epochs, "seed {seed}");
            if best.epochs < default.epochs {
                shortened += 1;
            }
            assert_flies(&plan, &best, &format!("seed {seed}"));
        }
        assert!(shortened > 0);
    }

    #[test]
    fn a_timing_that_stalls_is_tried_again_with_uavs_going_round_parked_ones() {
        // The homes of `deconflict`'s test of the rule: B (UAV 0) parked beside A's corner
        // home, A (UAV 1) back from a loop by B's cell; with return to start.
        let options = PlanOptions::new(true, Vec::new()).unwrap();
        let table = MoveTable::new(&Grid::parse("....\n....\n.#..\n").unwrap());
        let plan = planning(table, &[9, 10], &options);
        let routes = vec![vec![], vec![7, 3, 2, 6, 9]];
        for patience in [PATIENCE].into_iter().chain(OTHER_PATIENCE) {
            let stalled = plan
                .timed_patiently(&routes, 0, 0, (patience, false))
                .unwrap();
            assert!(!stalled.complete(), "patience {patience}");
        }
        let best = plan.timed_once(&routes, 0, 0).unwrap();
        assert!(best.complete());
        assert_eq!(best.cells[1].last(), Some(&10));
        assert_flies(&plan, &best, "corner homes");
    }

    /// Collision-free: one UAV per cell each epoch, each step to a neighbour or none.
    fn assert_flies(plan: &Planning<'_>, timed: &Candidate, what: &str) {
        let n_uavs = timed.cells.len();
        for t in 0..timed.cells[0].len() {
            let here: HashSet<u32> = timed.cells.iter().map(|c| c[t]).collect();
            assert_eq!(here.len(), n_uavs, "{what}, epoch {t}");
            for trajectory in &timed.cells {
                if t > 0 && trajectory[t] != trajectory[t - 1] {
                    let from = trajectory[t - 1] as usize;
                    assert!(
                        plan.table.neighbours(from).contains(&trajectory[t]),
                        "{what}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_last_new_cells_go_to_uavs_done_sooner_and_no_plan_gets_longer() {
        // A 1 x 9 corridor, a UAV at each end, one of them with the whole corridor to fly:
        // the other takes its tail cell by cell until they meet halfway.
        let options = PlanOptions::default();
        let plan = corridor(&[0, 8], &options);
        let search = &mut SearchBuffers::default();
        let routes = vec![(1..8).collect::<Vec<u32>>(), Vec::new()];
        let alone = plan.timed(&routes, 0).unwrap();
        assert_eq!(alone.epochs, 7);
        let shared = plan.hand_over_tails(routes, alone, search).unwrap();
        assert!(shared.complete());
        assert_eq!(shared.epochs, 4);
        assert_flies(&plan, &shared, "corridor");
        // Twelve UAVs on a pad: never longer, still covering and collision-free, and
        // shorter on some fields.
        let mut shortened = 0;
        for seed in 0..6 {
            let (table, starts) = on_a_pad(&random_field(24, 24, 0.2, seed), 12);
            let plan = planning(table, &starts, &options);
            let routes = sector_routes(&plan, search);
            let timed = plan.timed(&routes, 0).unwrap();
            let handed = plan.hand_over_tails(routes, timed.clone(), search).unwrap();
            assert!(handed.complete(), "seed {seed}");
            assert!(handed.epochs <= timed.epochs, "seed {seed}");
            assert_eq!(handed.covered_at, Some(handed.epochs), "seed {seed}");
            let mut seen = vec![false; plan.table.n_free()];
            for &cell in handed.cells.iter().flatten() {
                seen[cell as usize] = true;
            }
            assert!(seen.iter().all(|&s| s), "seed {seed}");
            assert_flies(&plan, &handed, &format!("seed {seed}"));
            if handed.epochs < timed.epochs {
                shortened += 1;
            }
        }
        assert!(shortened > 0);
    }

    /// Every cell but the starts lies on some sortie of `routes`, every sortie is a walk
    /// of adjacent cells from its UAV's home back to it within `max_moves` moves.
    fn assert_petals_cover(
        plan: &Planning<'_>,
        routes: &[Vec<u32>],
        max_moves: &[u64],
        what: &str,
    ) {
        let mut seen = vec![false; plan.table.n_free()];
        for (uav, route) in routes.iter().enumerate() {
            let home = plan.starts[uav];
            seen[home as usize] = true;
            assert_eq!(route.last(), Some(&LAND), "{what}");
            for sortie in route.split(|&cell| cell == LAND).filter(|s| !s.is_empty()) {
                assert!(sortie.len() as u64 <= max_moves[uav], "{what}");
                assert_eq!(sortie.last(), Some(&home), "{what}");
                let mut at = home;
                for &cell in sortie {
                    assert!(plan.table.adjacent(at, cell), "{what}: {at} -> {cell}");
                    seen[cell as usize] = true;
                    at = cell;
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "{what}");
    }

    #[test]
    fn cells_other_petals_fly_over_and_whole_sorties_move_off_the_longest_uav() {
        // Random fields, four UAVs spread over the border, a short endurance: after each
        // step every cell is still covered by sorties that fit; the handover of cells flown
        // over lengthens no UAV's petals, the moves never lengthen the longest, and both
        // shorten some.
        let search = &mut SearchBuffers::default();
        let (mut absorbed, mut moved) = (0, 0);
        for seed in 0..6 {
            let (table, starts) = four_on_the_border(24, seed);
            let reach = starts
                .iter()
                .map(|&s| distances(&table, &[s]))
                .map(|d| d.iter().copied().filter(|&m| m != u32::MAX).max().unwrap())
                .min()
                .unwrap();
            let endurance = 2 * reach + 16;
            let options = PlanOptions::default()
                .with_sorties(vec![endurance], 0)
                .unwrap();
            let plan = planning(table, &starts, &options);
            let max_moves = vec![u64::from(endurance); 4];
            let labels = nearest_labels(&plan);
            let what = format!("seed {seed}");
            let mut routes = final_petals(&plan, &labels, &max_moves, search);
            assert_petals_cover(&plan, &routes, &max_moves, &what);
            let cost = |_: usize, route: &[u32]| petal_cost(route, 1, 0);
            let before: Vec<u64> = (0..4).map(|u| cost(u, &routes[u])).collect();
            plan.absorb_petal_transits(
                &labels,
                &mut routes,
                &max_moves,
                Layouts::Farthest(4),
                search,
            )
            .unwrap();
            assert_petals_cover(&plan, &routes, &max_moves, &what);
            let after: Vec<u64> = (0..4).map(|u| cost(u, &routes[u])).collect();
            assert!((0..4).all(|u| after[u] <= before[u]), "{what}");
            absorbed += usize::from(after != before);
            plan.move_sorties(
                &mut routes,
                &max_moves,
                (Layouts::Farthest(4), false),
                search,
            )
            .unwrap();
            assert_petals_cover(&plan, &routes, &max_moves, &what);
            let longest = (0..4).map(|u| cost(u, &routes[u])).max().unwrap();
            assert!(longest <= after.iter().copied().max().unwrap(), "{what}");
            moved += usize::from(longest < after.iter().copied().max().unwrap());
        }
        assert!(absorbed > 0 && moved > 0, "{absorbed} {moved}");
    }

    #[test]
    fn groups_of_sorties_flown_anew_and_merged_moves_cover_the_same_cells_and_shorten_some() {
        // Random fields, four UAVs spread over the border, territories by the nearest
        // start, an endurance that just reaches the farthest cell: the rebuilds keep every
        // cell covered by sorties that fit, lengthen no UAV's petals and shorten some; then
        // the sortie moves that fly their new sorties anew with the old ones keep every
        // cell covered, never lengthen the longest UAV and shorten it on some field.
        let search = &mut SearchBuffers::default();
        let (mut shortened, mut merged) = (0, 0);
        for seed in 0..4 {
            let (table, starts) = four_on_the_border(32, seed);
            let nearest: Vec<u32> = distances(&table, &starts);
            let endurance = 2 * nearest
                .iter()
                .copied()
                .filter(|&m| m != u32::MAX)
                .max()
                .unwrap()
                + 4;
            let options = PlanOptions::default()
                .with_sorties(vec![endurance], 0)
                .unwrap();
            let plan = planning(table, &starts, &options);
            let max_moves = vec![u64::from(endurance); 4];
            let labels = nearest_labels(&plan);
            let what = format!("seed {seed}");
            let mut routes = final_petals(&plan, &labels, &max_moves, search);
            let cost = |route: &[u32]| petal_cost(route, 1, 0);
            let before: Vec<u64> = routes.iter().map(|route| cost(route)).collect();
            plan.rebuild_sorties(&mut routes, &max_moves, search)
                .unwrap();
            assert_petals_cover(&plan, &routes, &max_moves, &what);
            let after: Vec<u64> = routes.iter().map(|route| cost(route)).collect();
            assert!(
                (0..4).all(|u| after[u] <= before[u]),
                "{what}: {before:?} {after:?}"
            );
            shortened += (0..4).filter(|&u| after[u] < before[u]).count();
            // Sorties moved with each move's new sorties flown anew with the old ones.
            let longest = after.iter().copied().max().unwrap();
            plan.move_sorties(
                &mut routes,
                &max_moves,
                (Layouts::Farthest(4), true),
                search,
            )
            .unwrap();
            assert_petals_cover(&plan, &routes, &max_moves, &what);
            let moved = routes.iter().map(|route| cost(route)).max().unwrap();
            assert!(moved <= longest, "{what}: {longest} -> {moved}");
            merged += usize::from(moved < longest);
        }
        assert!(shortened > 0 && merged > 0, "{shortened} {merged}");
    }

    #[test]
    fn a_failed_move_is_skipped_until_one_of_its_territories_changes() {
        let mut failed = FailedMoves::new(4);
        assert!(!failed.failed(7, 0, 1));
        failed.fail(7, 0, 1);
        assert!(failed.failed(7, 0, 1));
        // Another cell, or the same cell to another territory, was never tried.
        assert!(!failed.failed(8, 0, 1));
        assert!(!failed.failed(7, 0, 2));
        // A move between two other territories leaves it failed.
        failed.moved(2, 3);
        assert!(failed.failed(7, 0, 1));
        // A change of the receiver's territory, or of the giver's, makes it worth a try.
        failed.moved(3, 1);
        assert!(!failed.failed(7, 0, 1));
        failed.fail(7, 0, 1);
        failed.moved(0, 2);
        assert!(!failed.failed(7, 0, 1));
    }

    #[test]
    fn the_shortened_share_of_the_local_search_fades_with_the_field_and_never_steps() {
        let options = PlanOptions::default();
        let share = |side: usize| {
            let grid = Grid::parse(&format!("{}\n", ".".repeat(side)).repeat(side)).unwrap();
            let plan = planning(MoveTable::new(&grid), &[0], &options);
            (plan.shortens_everywhere(), plan.shortened_share(1_000_000))
        };
        // Up to 4096 free cells all of it, above that 4096 in n_free of it: one step of
        // the side moves the share by about what it moves the field.
        assert_eq!(share(64), (true, 1_000_000));
        assert_eq!(share(65), (false, 1_000_000 * 4096 / (65 * 65)));
        assert_eq!(share(128), (false, 250_000));
        let shares: Vec<u64> = (64..200).map(|side| share(side).1).collect();
        assert!(
            shares
                .windows(2)
                .all(|w| w[1] <= w[0] && w[1] * 100 >= w[0] * 95)
        );
    }

    #[test]
    fn cells_a_route_flies_over_go_to_its_uav_and_their_owner_stays_home() {
        // A 1 x 9 corridor: UAV 0 owns cells 2 to 4 and UAV 1, which starts next to it,
        // owns cells 5 to 8, so UAV 1 flies over UAV 0's whole territory on its way.
        let options = PlanOptions::default();
        let plan = corridor(&[0, 1], &options);
        let mut labels = vec![0, 1, 0, 0, 0, 1, 1, 1, 1];
        let search = &mut SearchBuffers::default();
        let (mut routes, mut costs): (Vec<_>, Vec<_>) = (0..2)
            .map(|uav| plan.route(&labels, uav, search, true))
            .unzip();
        assert_eq!(routes, vec![vec![1, 2, 3, 4], vec![2, 3, 4, 5, 6, 7, 8]]);
        plan.absorb_transits(&mut labels, &mut routes, &mut costs, search, true)
            .unwrap();
        // UAV 1's start is its own whatever UAV 0 flew; cells 2 to 4 are UAV 1's now.
        assert_eq!(labels, vec![0, 1, 1, 1, 1, 1, 1, 1, 1]);
        assert_eq!(routes, vec![vec![], vec![2, 3, 4, 5, 6, 7, 8]]);
        assert_eq!(costs, vec![0, 7]);
    }

    #[test]
    fn after_the_handover_every_route_still_covers_its_territory_and_none_is_longer() {
        // Eight UAVs on a pad in the top middle of a field with obstacles.
        let (table, starts) = on_a_pad(&random_field(16, 16, 0.2, 3), 8);
        let options = PlanOptions::default();
        let plan = planning(table, &starts, &options);
        let mut labels = grow(&plan.table, &plan.starts, &plan.periods, &[1.0; 8], None);
        let search = &mut SearchBuffers::default();
        let (mut routes, mut costs): (Vec<_>, Vec<_>) = (0..8)
            .map(|uav| plan.route(&labels, uav, search, true))
            .unzip();
        let before = costs.clone();
        plan.absorb_transits(&mut labels, &mut routes, &mut costs, search, true)
            .unwrap();
        assert!(
            costs
                .iter()
                .zip(&before)
                .all(|(after, before)| after <= before)
        );
        assert!(
            costs.iter().max() < before.iter().max(),
            "{before:?} {costs:?}"
        );
        for (cell, &uav) in labels.iter().enumerate() {
            let uav = uav as usize;
            assert!(
                plan.starts[uav] == cell as u32 || routes[uav].contains(&(cell as u32)),
                "cell {cell} of UAV {uav} is off its route"
            );
        }
    }
}
