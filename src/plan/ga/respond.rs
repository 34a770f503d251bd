//! Responses under the paper's rules: the whole walks of one or two UAVs searched anew
//! against the other UAVs' flights, which they must leave exactly as they are.
//!
//! The GA's genes change one move at a time, and the memetic step's climb with them; a
//! plan whose UAVs must trade whole regions (one UAV gives up a dead end so that another
//! can end there) is then out of reach, however long the GA runs. A response fixes every
//! other UAV's movement map, flies them without the responders, and searches depth-first
//! over the responders' self-avoiding walks for ones that visit, by the target epoch, every
//! cell the others leave unvisited by then. A walk must never block another UAV nor wait
//! itself, so the other UAVs fly exactly as without it and the plan's flight is known
//! before it is simulated; the caller still simulates the genome it returns. For a pair,
//! each longest walk of the first UAV (one that cannot go on) is answered by the second's
//! response to it; the cells the second cannot reach in time are the first's to visit.
//!
//! The search is pruned by distance (a cell still to visit farther in moves than the epochs
//! left ends the branch; so does a set of cells no single walk can visit in time, two of
//! them too far apart or two dead ends among them) and bounded by node budgets, per
//! response and per GA run, so it costs at most those budgets whatever the field. No I/O
//! here.

use std::cell::Cell;

use super::sim::{Recorder, Scratch, Simulator};
use crate::plan::model::MoveTable;
use crate::plan::model::graph::row_moves;

/// The most free cells on which responses run. A node costs work that grows with the field
/// (its checks scan the cells still to visit and the other UAVs' flights up to the target):
/// about 0.13 us on 12 x 12 and 1.2 us on 20 x 20. At 144 cells the run's budget is then a
/// few seconds at most; the paper's maps have up to 81.
pub(crate) const RESPONSE_CELLS: usize = 144;

/// The most (target epochs + 1) x UAVs a response takes on: the others' flights it keeps,
/// and the cost of its stop check, grow with it. The paper's maps under the default epoch
/// limit (twice the count bound) stay below 500.
pub(crate) const RESPONSE_SPAN: usize = 4096;

/// Search nodes one response may expand: 128 Ki. On map 5 with 3 UAVs, 32 Ki to 4 Mi
/// were tried (docs/results.md): below 128 Ki too few pairs are answered, above it the
/// run's budget goes to a few long searches from one plan instead of descents from many.
pub(crate) const RESPONSE_NODES: u64 = 1 << 17;

/// Search nodes all the responses of one GA run may expand: 16 Mi, about a second of work
/// on one thread on the paper's maps, as much as the GA's own 500 generations there.
pub(crate) const RUN_NODES: u64 = 1 << 24;

/// The flights of the UAVs that do not respond, epoch by epoch up to the target.
struct Flights {
    /// The UAVs flown, in UAV order.
    uavs: Vec<usize>,
    /// `positions[t * uavs.len() + j]`: the cell of `uavs[j]` after epoch `t`, for every
    /// `t` up to the target (a UAV stays where its flight ended).
    positions: Vec<u32>,
    /// Epoch of each cell's first visit by these UAVs (`u32::MAX` if none).
    first: Vec<u32>,
}

/// Records a simulation into [`Flights`].
struct Record<'f> {
    flights: &'f mut Flights,
    now: u32,
}

impl Recorder for Record<'_> {
    fn visit(&mut self, _uav: usize, cell: usize) {
        let first = &mut self.flights.first[cell];
        *first = (*first).min(self.now);
    }

    fn epoch(&mut self, epoch: u32, positions: &[u32]) {
        self.flights.positions.extend_from_slice(positions);
        self.now = epoch + 1;
    }
}

impl Flights {
    /// The flights of every UAV but `responders` under `genes`, up to epoch `target`.
    fn without(sim: &Simulator, genes: &[u8], responders: &[usize], target: u32) -> Flights {
        let n_free = sim.table().n_free();
        let uavs: Vec<usize> = (0..sim.n_uavs())
            .filter(|uav| !responders.contains(uav))
            .collect();
        let mut own_genes = Vec::with_capacity(uavs.len() * n_free);
        for &uav in &uavs {
            own_genes.extend_from_slice(&genes[uav * n_free..(uav + 1) * n_free]);
        }
        let mut flights = Flights {
            positions: Vec::new(),
            first: vec![u32::MAX; n_free],
            uavs,
        };
        let others = sim.with_starts(flights.uavs.iter().map(|&uav| sim.start(uav)).collect());
        let mut record = Record {
            flights: &mut flights,
            now: 0,
        };
        others.simulate(&own_genes, &mut Scratch::default(), &mut record);
        flights.extend_to(target);
        flights
    }

    /// Repeats the last epoch's positions up to `target`.
    fn extend_to(&mut self, target: u32) {
        let width = self.uavs.len();
        if width == 0 {
            return;
        }
        let last = self.positions[self.positions.len() - width..].to_vec();
        while self.positions.len() < (target as usize + 1) * width {
            self.positions.extend_from_slice(&last);
        }
        self.positions.truncate((target as usize + 1) * width);
    }

    /// The cells of the UAVs flown, after `epoch`.
    fn at(&self, epoch: u32) -> &[u32] {
        let width = self.uavs.len();
        &self.positions[epoch as usize * width..(epoch as usize + 1) * width]
    }

    /// These flights and `uav` flying `walk` (one cell per epoch, then staying).
    fn with(&self, uav: usize, walk: &[u32], target: u32) -> Flights {
        let slot = self.earlier(uav);
        let width = self.uavs.len();
        let mut uavs = self.uavs.clone();
        uavs.insert(slot, uav);
        let mut positions = Vec::with_capacity((width + 1) * (target as usize + 1));
        for epoch in 0..=target as usize {
            let row = &self.positions[epoch * width..(epoch + 1) * width];
            positions.extend_from_slice(&row[..slot]);
            positions.push(walk[epoch.min(walk.len() - 1)]);
            positions.extend_from_slice(&row[slot..]);
        }
        let mut first = self.first.clone();
        for (epoch, &cell) in walk.iter().enumerate() {
            first[cell as usize] = first[cell as usize].min(epoch as u32);
        }
        Flights {
            uavs,
            positions,
            first,
        }
    }

    /// How many of the UAVs flown move before `uav` in an epoch (their place in a row).
    fn earlier(&self, uav: usize) -> usize {
        self.uavs.partition_point(|&other| other < uav)
    }

    /// Moving a UAV from `here` to `next` in `epoch` leaves these flights as they are and
    /// is not blocked: no UAV is in `next` when it moves (the earlier UAVs have moved, the
    /// later not yet), no earlier UAV found `here` taken, and no later one finds `next`.
    /// `earlier` is [`Flights::earlier`] of the moving UAV.
    fn free_move(&self, earlier: usize, here: u32, next: u32, epoch: u32) -> bool {
        let (earlier_after, later_after) = self.at(epoch).split_at(earlier);
        let later_before = &self.at(epoch - 1)[earlier..];
        !earlier_after.contains(&next)
            && !earlier_after.contains(&here)
            && !later_before.contains(&next)
            && !later_after.contains(&next)
    }

    /// A UAV may end its walk on `cell` after `epoch`: no UAV flown comes there later.
    fn may_stay(&self, cell: u32, epoch: u32, target: u32) -> bool {
        (epoch + 1..=target).all(|t| !self.at(t).contains(&cell))
    }
}

/// A depth-first search over the self-avoiding walks of `uav` from its start that never
/// wait and leave `flights` as they are, up to epoch `target`, spending `budget` nodes.
struct Walks<'a> {
    table: &'a MoveTable,
    flights: &'a Flights,
    uav: usize,
    target: u32,
    /// The cells the walk must visit by the target, with their distances to every cell.
    needed: Vec<(u32, &'a [u16])>,
    /// Offer only walks that cannot go on (or have reached the target), not every walk that
    /// has visited the needed cells.
    longest: bool,
}

impl Walks<'_> {
    /// Runs the search; `found` is called with each complete walk and ends the search by
    /// returning true. A complete walk visits every needed cell and may end where it is;
    /// with `longest`, it also cannot go on (it has reached the target, every move from its
    /// end is taken, or the budget is spent). Returns whether `found` ended it.
    fn search(&self, home: u32, budget: &Cell<u64>, mut found: impl FnMut(&[u32]) -> bool) -> bool {
        let n_free = self.table.n_free();
        let mut slot_of = vec![u32::MAX; n_free];
        for (slot, (cell, _)) in self.needed.iter().enumerate() {
            slot_of[*cell as usize] = slot as u32;
        }
        let mut own = vec![false; n_free];
        let mut seen = vec![false; self.needed.len()];
        own[home as usize] = true;
        let mut left = self.needed.len();
        let mut walk = vec![home];
        let mut tried: Vec<u8> = vec![0];
        let mut order = vec![self.moves(home, &own, &slot_of)];
        let mut extended = true;
        let earlier = self.flights.earlier(self.uav);
        loop {
            let depth = walk.len() - 1;
            let here = walk[depth];
            let epoch = depth as u32;
            if extended
                && !self.longest
                && left == 0
                && self.flights.may_stay(here, epoch, self.target)
                && found(&walk)
            {
                return true;
            }
            let mut next = None;
            let mut could_go_on = false;
            if epoch < self.target && budget.get() > 0 {
                let moves = order[depth].as_slice();
                while (tried[depth] as usize) < moves.len() {
                    let cell = moves[tried[depth] as usize];
                    tried[depth] += 1;
                    if !self.flights.free_move(earlier, here, cell, epoch + 1) {
                        continue;
                    }
                    could_go_on = true;
                    let epochs_left = self.target - epoch - 1;
                    let reachable = self
                        .needed
                        .iter()
                        .enumerate()
                        .all(|(slot, (needed, dist))| {
                            seen[slot]
                                || *needed == cell
                                || row_moves(dist[cell as usize]) <= epochs_left
                        });
                    if reachable {
                        next = Some(cell);
                        break;
                    }
                }
            }
            if extended
                && self.longest
                && left == 0
                && next.is_none()
                && !could_go_on
                && self.flights.may_stay(here, epoch, self.target)
                && found(&walk)
            {
                return true;
            }
            match next {
                Some(cell) => {
                    budget.set(budget.get() - 1);
                    own[cell as usize] = true;
                    let slot = slot_of[cell as usize];
                    if slot != u32::MAX && !seen[slot as usize] {
                        seen[slot as usize] = true;
                        left -= 1;
                    }
                    walk.push(cell);
                    tried.push(0);
                    order.push(self.moves(cell, &own, &slot_of));
                    extended = true;
                }
                None => {
                    if depth == 0 {
                        return false;
                    }
                    walk.pop();
                    tried.pop();
                    order.pop();
                    own[here as usize] = false;
                    let slot = slot_of[here as usize];
                    if slot != u32::MAX && seen[slot as usize] {
                        seen[slot as usize] = false;
                        left += 1;
                    }
                    extended = false;
                }
            }
        }
    }

    /// The cells one move from `here` the walk has not visited, in the order the search
    /// tries them: cells still to visit first, then the rest, each in slot order.
    fn moves(&self, here: u32, own: &[bool], slot_of: &[u32]) -> Moves {
        let mut moves = Moves::default();
        for pass_needed in [true, false] {
            for &next in self.table.neighbours(here as usize) {
                if !own[next as usize] && (slot_of[next as usize] != u32::MAX) == pass_needed {
                    moves.cells[moves.len as usize] = next;
                    moves.len += 1;
                }
            }
        }
        moves
    }
}

/// Up to four cells one move away.
#[derive(Clone, Copy, Default)]
struct Moves {
    cells: [u32; 4],
    len: u8,
}

impl Moves {
    fn as_slice(&self) -> &[u32] {
        &self.cells[..self.len as usize]
    }
}

/// The cells `flights` leave unvisited by `target` (less `home`), each with its distances;
/// `None` on a field without distance rows.
fn needed_cells<'t>(
    table: &'t MoveTable,
    flights: &Flights,
    home: u32,
    target: u32,
) -> Option<Vec<(u32, &'t [u16])>> {
    (0..table.n_free() as u32)
        .filter(|&cell| cell != home && flights.first[cell as usize] > target)
        .map(|cell| Some((cell, table.row(cell)?)))
        .collect()
}

/// Whether one walk from `home` could visit all of `needed` by `target`: there are no
/// more of them than epochs, none is farther, every two of them can be visited in one or
/// the other order, and at most one is a dead end (a self-avoiding walk enters a cell with
/// one neighbour only to end there).
fn within_reach(table: &MoveTable, needed: &[(u32, &[u16])], home: u32, target: u32) -> bool {
    let dead_ends = needed
        .iter()
        .filter(|(cell, _)| table.n_moves(*cell as usize) == 1)
        .count();
    needed.len() <= target as usize
        && dead_ends <= 1
        && needed.iter().enumerate().all(|(i, (_, to_x))| {
            let from_home = row_moves(to_x[home as usize]);
            from_home <= target
                && needed[i + 1..].iter().all(|(y, to_y)| {
                    let apart = row_moves(to_x[*y as usize]);
                    from_home
                        .min(row_moves(to_y[home as usize]))
                        .saturating_add(apart)
                        <= target
                })
        })
}

/// A genome in which `uav` flies a new walk that, with the others' flights unchanged,
/// visits every free cell by epoch `target`; `None` if the search finds none within
/// `budget` nodes (which it spends).
pub(crate) fn respond(
    sim: &Simulator,
    genes: &[u8],
    uav: usize,
    target: u32,
    budget: &Cell<u64>,
) -> Option<Vec<u8>> {
    let flights = Flights::without(sim, genes, &[uav], target);
    let home = sim.start(uav);
    let needed = needed_cells(sim.table(), &flights, home, target)?;
    if needed.is_empty() || !within_reach(sim.table(), &needed, home, target) {
        return None;
    }
    let walks = Walks {
        table: sim.table(),
        flights: &flights,
        uav,
        target,
        needed,
        longest: false,
    };
    let mut response = None;
    walks.search(home, budget, |walk| {
        response = Some(with_walk(sim, genes, uav, walk));
        true
    });
    response
}

/// A genome in which UAVs `first` and `second` fly new walks that, with the others' flights
/// unchanged, visit every free cell by epoch `target`: each longest walk of `first` is
/// answered by `second`'s response to it. `None` if none is found within `budget` nodes.
pub(crate) fn respond_pair(
    sim: &Simulator,
    genes: &[u8],
    first: usize,
    second: usize,
    target: u32,
    budget: &Cell<u64>,
) -> Option<Vec<u8>> {
    let table = sim.table();
    let flights = Flights::without(sim, genes, &[first, second], target);
    // The cells left to the pair that `second` cannot reach in time are `first`'s to visit.
    let second_home = sim.start(second);
    let mut needed = needed_cells(table, &flights, sim.start(first), target)?;
    if needed.iter().all(|(cell, _)| *cell == second_home) {
        // The others visit every cell in time: nothing is left for the pair to answer.
        return None;
    }
    needed.retain(|(_, dist)| row_moves(dist[second_home as usize]) > target);
    if !within_reach(table, &needed, sim.start(first), target) {
        return None;
    }
    let free = Walks {
        table,
        flights: &flights,
        uav: first,
        target,
        needed,
        longest: true,
    };
    let mut response = None;
    free.search(sim.start(first), budget, |walk| {
        if walk.len() < 2 {
            return false;
        }
        let with_first = flights.with(first, walk, target);
        let home = sim.start(second);
        let Some(needed) = needed_cells(table, &with_first, home, target) else {
            return false;
        };
        if needed.is_empty() || !within_reach(table, &needed, home, target) {
            return false;
        }
        let answer = Walks {
            table,
            flights: &with_first,
            uav: second,
            target,
            needed,
            longest: false,
        };
        answer.search(home, budget, |second_walk| {
            let genes = with_walk(sim, genes, first, walk);
            response = Some(with_walk(sim, &genes, second, second_walk));
            true
        })
    });
    response
}

/// `genes` with `uav`'s movement map set to fly `walk` and then stay: each cell's gene names
/// the next cell, the last one's names the cell before it (visited, so the UAV stops).
fn with_walk(sim: &Simulator, genes: &[u8], uav: usize, walk: &[u32]) -> Vec<u8> {
    let table = sim.table();
    let n_free = table.n_free();
    let slot = |from: u32, to: u32| {
        table
            .neighbours(from as usize)
            .iter()
            .position(|&cell| cell == to)
            .expect("a walk moves between neighbours") as u8
    };
    let mut genes = genes.to_vec();
    for pair in walk.windows(2) {
        genes[uav * n_free + pair[0] as usize] = slot(pair[0], pair[1]);
    }
    if let [.., before, last] = walk {
        genes[uav * n_free + *last as usize] = slot(*last, *before);
    }
    genes
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::sim::NoRecord;
    use super::*;
    use crate::plan::generate::{random_field, spread_starts};
    use crate::plan::model::{Bounds, Mission};

    /// The flights of every UAV under `genes`, one row of cells per UAV, to the end.
    fn flown(sim: &Simulator, genes: &[u8]) -> Vec<Vec<crate::plan::model::Cell>> {
        sim.trajectories(genes).1
    }

    #[test]
    fn responses_cover_the_field_by_the_target_and_leave_the_others_flights_alone() {
        let (mut singles, mut pairs) = (0, 0);
        for seed in 0..24u64 {
            let grid = random_field(6 + (seed % 3) as usize, 7, 0.12, seed);
            let n_uavs = 2 + (seed % 3) as usize;
            let mission =
                Mission::new(grid.clone(), n_uavs, &spread_starts(&grid, n_uavs)).unwrap();
            let max_epochs = 2 * Bounds::new(&mission).count;
            let sim = Simulator::new(&mission, max_epochs);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let n_free = sim.table().n_free();
            let genes: Vec<u8> = (0..sim.genome_len())
                .map(|gene| rng.random_range(0..sim.table().n_moves(gene % n_free).max(1)))
                .collect();
            let before = sim.simulate(&genes, &mut Scratch::default(), &mut NoRecord);
            let target = if before.covered() {
                before.epochs.saturating_sub(1)
            } else {
                max_epochs
            };
            for first in 0..n_uavs {
                for second in 0..n_uavs {
                    let budget = Cell::new(1 << 18);
                    let response = if first == second {
                        respond(&sim, &genes, first, target, &budget)
                    } else {
                        respond_pair(&sim, &genes, first, second, target, &budget)
                    };
                    let Some(response) = response else { continue };
                    let after = sim.simulate(&response, &mut Scratch::default(), &mut NoRecord);
                    assert!(
                        after.covered() && after.epochs <= target,
                        "seed {seed}: {after:?} for target {target}"
                    );
                    // The UAVs that did not respond fly as they would without the responders.
                    let responders = [first, second];
                    let alone = Flights::without(&sim, &genes, &responders, target);
                    let new_paths = flown(&sim, &response);
                    for (j, &uav) in alone.uavs.iter().enumerate() {
                        for (epoch, cell) in new_paths[uav].iter().enumerate() {
                            let expected = alone.at(epoch as u32)[j] as usize;
                            assert_eq!(
                                *cell,
                                sim.table().cell(expected),
                                "seed {seed}, UAV {uav}, epoch {epoch}"
                            );
                        }
                    }
                    if first == second {
                        singles += 1;
                    } else {
                        pairs += 1;
                    }
                }
            }
        }
        assert!(
            singles > 0 && pairs > 0,
            "{singles} single and {pairs} pair responses found"
        );
    }
}
