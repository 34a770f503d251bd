//! Algorithm 1 of the paper: the epoch simulation of movement maps under the paper's
//! rules, the paper's fitness, and the repair of genes that would trap a UAV; and the
//! revisit decoder, the same epochs under `Rules::Revisit`, where a UAV may fly over cells
//! visited before.
//!
//! This is the hot loop of the GA: it allocates nothing per evaluation (all state lives in a
//! reusable [`Scratch`]) and resets nothing per evaluation either (visited marks are
//! generation stamps). No I/O here, and nothing of territories or routes.

use crate::plan::model::graph::SearchBuffers;
use crate::plan::model::{Cell, Mission, MoveTable, Rules};

/// What one simulated flight of all UAVs ended with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct FlightOutcome {
    /// The epoch at which every cell was visited, or else the last epoch in which some UAV
    /// moved (the plan is trimmed there).
    pub epochs: u32,
    /// Free cells no UAV visited.
    pub unvisited: u32,
    /// Sum over visited cells of the epoch of their first visit: lower means the map is
    /// covered sooner on average. The GA breaks fitness ties with it.
    pub latency: u32,
}

impl FlightOutcome {
    pub(crate) fn covered(&self) -> bool {
        self.unvisited == 0
    }

    /// The paper's fitness (minimised): the epochs when covered, else
    /// `max_epochs + unvisited`.
    pub(crate) fn fitness(&self, max_epochs: u32) -> u32 {
        if self.covered() {
            self.epochs
        } else {
            max_epochs + self.unvisited
        }
    }
}

/// Where a simulation reads genes from; a repairing source may rewrite them.
trait Genes {
    const REPAIRS: bool;
    fn fresh_only(&self) -> bool {
        false
    }
    fn len(&self) -> usize;
    fn get(&self, idx: usize) -> u8;
    fn set(&mut self, idx: usize, gene: u8);
}

struct Fixed<'g>(&'g [u8]);

impl Genes for Fixed<'_> {
    const REPAIRS: bool = false;
    fn len(&self) -> usize {
        self.0.len()
    }
    fn get(&self, idx: usize) -> u8 {
        self.0[idx]
    }
    fn set(&mut self, _idx: usize, _gene: u8) {
        unreachable!("fixed genes are never repaired")
    }
}

struct Repairing<'g>(&'g mut [u8], Repair);

impl Genes for Repairing<'_> {
    const REPAIRS: bool = true;
    fn fresh_only(&self) -> bool {
        self.1 == Repair::Fresh
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn get(&self, idx: usize) -> u8 {
        self.0[idx]
    }
    fn set(&mut self, idx: usize, gene: u8) {
        self.0[idx] = gene;
    }
}

/// Which moves a repair may choose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Repair {
    /// Any cell the UAV has not visited itself: the UAV keeps flying while it can.
    Open,
    /// Only cells no UAV has visited: a UAV surrounded by covered cells stops (its gene
    /// stays as it was), out of the others' way.
    Fresh,
}

/// Observes a simulation; the default methods do nothing, so the fitness loop pays nothing.
pub(crate) trait Recorder {
    /// UAV `uav` is in dense cell `cell` for the first time (its start or a move).
    fn visit(&mut self, _uav: usize, _cell: usize) {}
    /// All UAVs have made their move of `epoch` (0 is the start); `positions` are dense cells.
    fn epoch(&mut self, _epoch: u32, _positions: &[u32]) {}
}

/// A recorder that keeps nothing.
pub(crate) struct NoRecord;
impl Recorder for NoRecord {}

/// Reusable per-thread state of a simulation.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    /// Current stamp; a mark equal to it was written by this simulation.
    stamp: u32,
    /// Per (UAV, dense cell): visited by that UAV.
    own: Vec<u32>,
    /// Per dense cell: visited by any UAV.
    any: Vec<u32>,
    /// Per dense cell: a UAV is there now. Cleared at the end of each simulation.
    occupied: Vec<bool>,
    /// Dense cell of each UAV.
    positions: Vec<u32>,
    /// Revisit decoder: the search for the nearest unvisited cell.
    search: SearchBuffers,
    /// Revisit decoder: the UAV heading for a cell (valid when `claim_stamp` is current).
    claim_owner: Vec<u32>,
    claim_stamp: Vec<u32>,
    /// Revisit decoder: per UAV, the unvisited cells it is heading for, and their sum; empty
    /// under the paper's rules.
    claims: Vec<u32>,
    claimed: u32,
    /// Cells no UAV has visited yet in this simulation.
    unvisited: u32,
}

impl Scratch {
    fn begin(&mut self, n_uavs: usize, n_free: usize) {
        if self.any.len() != n_free || self.own.len() != n_uavs * n_free {
            self.own = vec![0; n_uavs * n_free];
            self.any = vec![0; n_free];
            self.occupied = vec![false; n_free];
            self.stamp = 0;
        }
        if self.stamp == u32::MAX {
            self.own.fill(0);
            self.any.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
    }
}

/// Simulates genomes of one mission: Algorithm 1 under the paper's rules, or the revisit
/// decoder under `Rules::Revisit`.
#[derive(Clone, Debug)]
pub struct Simulator {
    table: MoveTable,
    /// Dense start cell of each UAV.
    starts: Vec<u32>,
    max_epochs: u32,
    rules: Rules,
}

impl Simulator {
    pub fn new(mission: &Mission, max_epochs: u32) -> Simulator {
        let table = MoveTable::new(mission.grid());
        let grid = mission.grid();
        let starts = mission
            .starts()
            .iter()
            .map(|&start| table.dense_of(grid.index(start)).expect("starts are free") as u32)
            .collect();
        Simulator {
            table,
            starts,
            max_epochs,
            rules: Rules::Paper,
        }
    }

    /// A simulator under `rules`: the paper's Algorithm 1, or the revisit decoder (see
    /// [`Simulator::simulate`]).
    pub(crate) fn with_rules(mission: &Mission, max_epochs: u32, rules: Rules) -> Simulator {
        Simulator {
            rules,
            ..Simulator::new(mission, max_epochs)
        }
    }

    /// The same mission flown by UAVs starting on `starts` (dense cells) instead.
    pub(crate) fn with_starts(&self, starts: Vec<u32>) -> Simulator {
        Simulator {
            starts,
            ..self.clone()
        }
    }

    /// The dense start cell of `uav`.
    pub(crate) fn start(&self, uav: usize) -> u32 {
        self.starts[uav]
    }

    pub(crate) fn rules(&self) -> Rules {
        self.rules
    }

    pub fn table(&self) -> &MoveTable {
        &self.table
    }

    pub(crate) fn n_uavs(&self) -> usize {
        self.starts.len()
    }

    pub(crate) fn max_epochs(&self) -> u32 {
        self.max_epochs
    }

    /// Genome length: one gene per (UAV, free cell), UAV-major.
    pub fn genome_len(&self) -> usize {
        self.starts.len() * self.table.n_free()
    }

    /// The paper's fitness of a genome.
    pub fn fitness(&self, genes: &[u8], scratch: &mut Scratch) -> u32 {
        self.simulate(genes, scratch, &mut NoRecord)
            .fitness(self.max_epochs)
    }

    /// Runs Algorithm 1: UAVs move in UAV order within each epoch; a UAV moves to the cell
    /// its movement map names only if it never visited that cell and no UAV is there now
    /// (a UAV that moved earlier in the same epoch has already left its cell). The run ends
    /// when every cell is visited, when no UAV moved in an epoch (the state can then never
    /// change, since movement maps are fixed), or after `max_epochs`.
    ///
    /// A mission whose starts already cover the map ends at epoch 0. Under
    /// `Rules::Revisit` the moves are the revisit decoder's instead (see `run_revisit`).
    pub(crate) fn simulate<R: Recorder>(
        &self,
        genes: &[u8],
        scratch: &mut Scratch,
        recorder: &mut R,
    ) -> FlightOutcome {
        self.run(&mut Fixed(genes), scratch, recorder)
    }

    /// Simulates like [`Simulator::simulate`] and repairs the genome on the way: when a
    /// UAV's gene points at a cell it already visited (which would trap it for good) and
    /// some neighbour is still new to it, the gene is rewritten to that neighbour, choosing
    /// cells no UAV visited first, then the one with the fewest unvisited neighbours
    /// (Warnsdorff's rule). The outcome is exactly the paper's simulation of the repaired
    /// genome (`repair` says which cells the rewritten gene may point at): a UAV reads a
    /// cell's gene only while it stands there, and it never comes
    /// back to a cell, so no gene is read again after the UAV has moved on.
    pub(crate) fn simulate_repairing<R: Recorder>(
        &self,
        genes: &mut [u8],
        repair: Repair,
        scratch: &mut Scratch,
        recorder: &mut R,
    ) -> FlightOutcome {
        self.run(&mut Repairing(genes, repair), scratch, recorder)
    }

    fn run<G: Genes, R: Recorder>(
        &self,
        genes: &mut G,
        scratch: &mut Scratch,
        recorder: &mut R,
    ) -> FlightOutcome {
        let n_free = self.table.n_free();
        debug_assert_eq!(genes.len(), self.starts.len() * n_free);
        scratch.begin(self.starts.len(), n_free);
        if self.rules == Rules::Revisit {
            return self.run_revisit(genes, scratch, recorder);
        }
        scratch.claims.clear();
        self.epochs(scratch, recorder, |uav, here, scratch| {
            if self.table.n_moves(here) == 0 {
                return None;
            }
            let gene_idx = uav * n_free + here;
            let target = self.table.target(here, genes.get(gene_idx));
            if scratch.own[uav * n_free + target] != scratch.stamp {
                return Some(target);
            }
            if !G::REPAIRS {
                return None;
            }
            let own_row = &scratch.own[uav * n_free..(uav + 1) * n_free];
            let gene = self.warnsdorff(
                here,
                own_row,
                &scratch.any,
                scratch.stamp,
                genes.fresh_only(),
            )?;
            genes.set(gene_idx, gene);
            Some(self.table.target(here, gene))
        })
    }

    /// The epoch loop both rule sets share: UAVs in UAV order, each moving to the cell
    /// `choose` names unless a UAV is there now (a UAV that moved earlier in the same epoch
    /// has already left its cell). The run ends when every cell is visited, when no UAV
    /// moved in an epoch, or after `max_epochs`.
    fn epochs<R: Recorder>(
        &self,
        scratch: &mut Scratch,
        recorder: &mut R,
        mut choose: impl FnMut(usize, usize, &mut Scratch) -> Option<usize>,
    ) -> FlightOutcome {
        let n_free = self.table.n_free();
        let n_uavs = self.starts.len();
        let stamp = scratch.stamp;
        scratch.positions.clear();
        scratch.positions.extend_from_slice(&self.starts);
        let mut visited = 0;
        for (uav, &start) in self.starts.iter().enumerate() {
            let start = start as usize;
            scratch.own[uav * n_free + start] = stamp;
            if scratch.any[start] != stamp {
                scratch.any[start] = stamp;
                visited += 1;
            }
            scratch.occupied[start] = true;
            recorder.visit(uav, start);
        }
        recorder.epoch(0, &scratch.positions);

        scratch.unvisited = (n_free - visited) as u32;
        let mut outcome = FlightOutcome {
            epochs: 0,
            unvisited: scratch.unvisited,
            latency: 0,
        };
        if visited < n_free {
            outcome.epochs = self.max_epochs;
            for epoch in 1..=self.max_epochs {
                let mut moved = false;
                for uav in 0..n_uavs {
                    let here = scratch.positions[uav] as usize;
                    let Some(target) = choose(uav, here, scratch) else {
                        continue;
                    };
                    if scratch.occupied[target] {
                        continue;
                    }
                    scratch.own[uav * n_free + target] = stamp;
                    scratch.occupied[here] = false;
                    scratch.occupied[target] = true;
                    scratch.positions[uav] = target as u32;
                    if scratch.any[target] != stamp {
                        scratch.any[target] = stamp;
                        visited += 1;
                        outcome.latency += epoch;
                        scratch.unvisited -= 1;
                        if !scratch.claims.is_empty() && scratch.claim_stamp[target] == stamp {
                            scratch.claims[scratch.claim_owner[target] as usize] -= 1;
                            scratch.claimed -= 1;
                        }
                    }
                    moved = true;
                    recorder.visit(uav, target);
                }
                if !moved {
                    outcome.epochs = epoch - 1;
                    break;
                }
                recorder.epoch(epoch, &scratch.positions);
                if visited == n_free {
                    outcome.epochs = epoch;
                    break;
                }
            }
            outcome.unvisited = (n_free - visited) as u32;
        }
        for &pos in &scratch.positions {
            scratch.occupied[pos as usize] = false;
        }
        outcome
    }

    /// The move from `here` to a cell the UAV has not visited: cells no UAV visited first,
    /// then fewest unvisited onward neighbours; `None` when every neighbour is on its trail,
    /// or, with `fresh_only`, when every neighbour was visited by some UAV.
    fn warnsdorff(
        &self,
        here: usize,
        own_row: &[u32],
        any: &[u32],
        stamp: u32,
        fresh_only: bool,
    ) -> Option<u8> {
        let mut best: Option<(u8, (bool, u8))> = None;
        for gene in 0..self.table.n_moves(here) {
            let target = self.table.target(here, gene);
            if own_row[target] == stamp || (fresh_only && any[target] == stamp) {
                continue;
            }
            let onward = (0..self.table.n_moves(target))
                .filter(|&j| any[self.table.target(target, j)] != stamp)
                .count() as u8;
            let score = (any[target] == stamp, onward);
            if best.is_none_or(|(_, best_score)| score < best_score) {
                best = Some((gene, score));
            }
        }
        best.map(|(gene, _)| gene)
    }

    /// The revisit decoder: the paper's epochs and UAV order, but a UAV may fly over cells
    /// visited before. Each move, a UAV takes the cell its gene names if no UAV visited it
    /// yet; else the unvisited neighbour with the fewest unvisited neighbours (Warnsdorff);
    /// else the first step of a shortest path to the nearest unvisited cell no other UAV
    /// is heading for (it then heads for that cell). It never enters an occupied cell, so
    /// no two UAVs share a cell and none swap; a blocked UAV waits.
    fn run_revisit<G: Genes, R: Recorder>(
        &self,
        genes: &mut G,
        scratch: &mut Scratch,
        recorder: &mut R,
    ) -> FlightOutcome {
        let n_free = self.table.n_free();
        if scratch.claim_stamp.len() != n_free {
            scratch.claim_owner = vec![0; n_free];
            scratch.claim_stamp = vec![0; n_free];
        }
        if scratch.stamp == 1 {
            scratch.claim_stamp.fill(0);
        }
        scratch.claims.clear();
        scratch.claims.resize(self.starts.len(), 0);
        scratch.claimed = 0;
        self.epochs(scratch, recorder, |uav, here, scratch| {
            self.revisit_step(uav, here, genes, scratch)
        })
    }

    /// Where a UAV at `here` wants to go next under the revisit decoder, if anywhere.
    fn revisit_step<G: Genes>(
        &self,
        uav: usize,
        here: usize,
        genes: &G,
        scratch: &mut Scratch,
    ) -> Option<usize> {
        let n_moves = self.table.n_moves(here);
        if n_moves == 0 {
            return None;
        }
        let stamp = scratch.stamp;
        let fresh = |cell: usize, scratch: &Scratch| scratch.any[cell] != stamp;
        let gene = genes.get(uav * self.table.n_free() + here);
        let named = self.table.target(here, gene);
        if fresh(named, scratch) && !scratch.occupied[named] {
            return Some(named);
        }
        let mut best: Option<(usize, u8)> = None;
        for slot in 0..n_moves {
            let next = self.table.target(here, slot);
            if !fresh(next, scratch) || scratch.occupied[next] {
                continue;
            }
            let onward = (0..self.table.n_moves(next))
                .filter(|&j| fresh(self.table.target(next, j), scratch))
                .count() as u8;
            if best.is_none_or(|(_, b)| onward < b) {
                best = Some((next, onward));
            }
        }
        if let Some((next, _)) = best {
            return Some(next);
        }
        // Nearest unvisited cell nobody else is heading for: none when the others head for
        // every unvisited cell, which late in a flight saves a search of the whole map.
        if scratch.unvisited <= scratch.claimed - scratch.claims[uav] {
            return None;
        }
        let Scratch {
            any,
            claim_owner,
            claim_stamp,
            search,
            claims,
            claimed,
            ..
        } = scratch;
        let here = here as u32;
        let goal = search.nearest(
            &self.table,
            here,
            |_| true,
            |cell| {
                let cell = cell as usize;
                let claimed_by_other =
                    claim_stamp[cell] == stamp && claim_owner[cell] != uav as u32;
                any[cell] != stamp && !claimed_by_other
            },
        )?;
        if claim_stamp[goal as usize] != stamp {
            claims[uav] += 1;
            *claimed += 1;
        }
        claim_stamp[goal as usize] = stamp;
        claim_owner[goal as usize] = uav as u32;
        Some(search.first_step(here, goal) as usize)
    }

    /// Simulates a genome and returns each UAV's cell at every epoch `0..=epochs`, with the
    /// outcome and the cells left unvisited.
    pub(crate) fn trajectories(&self, genes: &[u8]) -> (FlightOutcome, Vec<Vec<Cell>>, Vec<Cell>) {
        struct Track<'t> {
            table: &'t MoveTable,
            cells: Vec<Vec<Cell>>,
            seen: Vec<bool>,
        }
        impl Recorder for Track<'_> {
            fn visit(&mut self, _uav: usize, cell: usize) {
                self.seen[cell] = true;
            }
            fn epoch(&mut self, _epoch: u32, positions: &[u32]) {
                for (uav, &pos) in positions.iter().enumerate() {
                    self.cells[uav].push(self.table.cell(pos as usize));
                }
            }
        }
        let mut track = Track {
            table: &self.table,
            cells: vec![Vec::new(); self.n_uavs()],
            seen: vec![false; self.table.n_free()],
        };
        let outcome = self.simulate(genes, &mut Scratch::default(), &mut track);
        let unvisited = (0..self.table.n_free())
            .filter(|&cell| !track.seen[cell])
            .map(|cell| self.table.cell(cell))
            .collect();
        (outcome, track.cells, unvisited)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Grid;

    /// Builds genes from per-UAV arrows drawn on the map: `^ v < >` name the move from that
    /// cell, any other free-cell character means "first feasible move".
    fn genes_from_arrows(sim: &Simulator, mission: &Mission, arrows: &[&str]) -> Vec<u8> {
        let grid = mission.grid();
        let table = sim.table();
        let mut genes = vec![0u8; sim.genome_len()];
        for (uav, drawing) in arrows.iter().enumerate() {
            let rows: Vec<&str> = drawing.lines().collect();
            for dense in 0..table.n_free() {
                let cell = table.cell(dense);
                let ch = rows[cell.row].as_bytes()[cell.col] as char;
                let wanted = match ch {
                    '^' => Some(Cell::new(cell.row.wrapping_sub(1), cell.col)),
                    'v' => Some(Cell::new(cell.row + 1, cell.col)),
                    '<' => Some(Cell::new(cell.row, cell.col.wrapping_sub(1))),
                    '>' => Some(Cell::new(cell.row, cell.col + 1)),
                    _ => None,
                };
                if let Some(wanted) = wanted {
                    let gene = grid
                        .neighbours(cell)
                        .position(|n| n == wanted)
                        .expect("arrow points at a free neighbour");
                    genes[uav * table.n_free() + dense] = gene as u8;
                }
            }
        }
        genes
    }

    fn check(map: &str, n_uavs: usize, arrows: &[&str], expected: (u32, u32), fitness: u32) {
        let mission = Mission::new(Grid::parse(map).unwrap(), n_uavs, &[]).unwrap();
        let max_epochs = 2 * crate::plan::model::Bounds::new(&mission).count;
        let sim = Simulator::new(&mission, max_epochs);
        let genes = genes_from_arrows(&sim, &mission, arrows);
        let outcome = sim.simulate(&genes, &mut Scratch::default(), &mut NoRecord);
        assert_eq!((outcome.epochs, outcome.unvisited), expected);
        assert_eq!(sim.fitness(&genes, &mut Scratch::default()), fitness);
    }

    #[test]
    fn one_uav_snake_covers_in_free_minus_one_epochs() {
        check("...\n...\n", 1, &[">>v\n^<<\n"], (5, 0), 5);
    }

    #[test]
    fn a_uav_pointing_back_at_its_own_trail_is_stuck_for_good() {
        // Max epochs = 2 * 5 = 10; it moves right twice, then points left at its trail.
        check("...\n...\n", 1, &["><<\n...\n"], (1, 4), 14);
        check("...\n...\n", 1, &[">><\n...\n"], (2, 3), 13);
    }

    #[test]
    fn uavs_move_in_order_and_may_follow_into_a_vacated_cell() {
        // UAV 0 top-left, UAV 1 bottom-left. In epoch 1 UAV 1 moves up into the cell UAV 0
        // left in the same epoch, then points back at its trail; UAV 0 snakes round and
        // takes UAV 1's start once it is free.
        check("...\n...\n", 2, &[">>v\n.<<\n", "v..\n^..\n"], (4, 0), 4);
    }

    #[test]
    fn a_blocked_uav_waits_and_moves_later() {
        let mission = Mission::new(Grid::parse("..\n..\n").unwrap(), 2, &[]).unwrap();
        let sim = Simulator::new(&mission, 4);
        // UAV 0 wants to go down into UAV 1's start; UAV 1 only leaves after UAV 0's turn.
        let genes = genes_from_arrows(&sim, &mission, &["v.\n..\n", "..\n>^\n"]);
        let (outcome, cells, unvisited) = sim.trajectories(&genes);
        assert_eq!(
            outcome,
            FlightOutcome {
                epochs: 2,
                unvisited: 0,
                latency: 3
            }
        );
        let expect = |pairs: &[(usize, usize)]| -> Vec<Cell> {
            pairs.iter().map(|&(r, c)| Cell::new(r, c)).collect()
        };
        assert_eq!(cells[0], expect(&[(0, 0), (0, 0), (1, 0)]));
        assert_eq!(cells[1], expect(&[(1, 0), (1, 1), (0, 1)]));
        assert!(unvisited.is_empty());
    }

    #[test]
    fn no_co_location_and_no_move_means_stop() {
        // 1 x 3 with UAVs at both ends pointing at the middle: UAV 0 takes it first and
        // UAV 1 is blocked; the map is covered after epoch 1.
        check("...\n", 2, &[">>.\n", ".<<\n"], (1, 0), 1);
        // 1 x 5: both turn back onto their trails after one move; nobody can move in epoch
        // 2, so the middle cell stays unvisited: fitness = max epochs (2 * 2) + 1.
        check(".....\n", 2, &["><...\n", "...><\n"], (1, 1), 5);
    }

    #[test]
    fn starts_that_cover_the_map_end_at_epoch_zero() {
        check("..\n", 2, &["..\n", "..\n"], (0, 0), 0);
    }
}
