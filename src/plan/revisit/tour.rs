//! Closed tours by spanning-tree coverage: with return to start, each UAV's territory is
//! flown as one closed tour from its start, planned as a cycle rather than as an open route
//! with the flight home appended.
//!
//! The map is laid out in blocks of 2 x 2 free cells (one alignment per mission, the one
//! whose blocks hold the most cells). In a territory, the blocks whose four cells are all its
//! own form components; a spanning tree of a component, circumnavigated, gives a cycle
//! through its cells as long as the cells it covers (spanning-tree coverage, Gabriely and
//! Rimon). The component with the start's block (else the largest) is the tour; then the
//! start, the cells in no such block and the other components are inserted where they cost
//! least, the cheapest first: a cell beside a one-move leg costs a detour of two moves, a
//! cell beside both ends of a two-move leg fills it for nothing (so a strip along the tour
//! costs nothing per pair of cells), and a component's cycle is opened beside the tour and
//! spliced in whole. The 2-opt and Or-opt of `route::improve_route` then polish the jumps.
//!
//! Territories for such tours are grown over nodes, the blocks and the cells in no block,
//! rather than over cells, so that a territory of whole blocks costs exactly its cells;
//! they are rebalanced on tour lengths over rounds and improved by a boundary local search
//! that moves nodes, as `restart` does with cells (`TourSearch`). Where no neighbour takes a
//! node, nodes of costlier territories are offered to the cheapest UAVs (on fields of up to
//! 4,096 free cells), which fly to them over others' cells: in a maze, a UAV whose
//! neighbour's cells near it are the neighbour's only way on is otherwise walled in with
//! what it has. The tours of the best territories are then balanced against one another
//! on their first visits, flight home included, in rounds (`Planning::balanced_rounds`).
//! `Planning::closed_tours` builds that plan; `restart` keeps it where it beats the plan of
//! the open routes.
//! Every loop checks the caller's stop request (before each tour and each round); a tour is
//! linear in its territory, with short bounded searches. No I/O here.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::restart::{
    Candidate, FailedMoves, Optima, Partition, Planning, kick_chunk, swarm_evaluations,
};
use super::route::{first_visits, improve_route};
use super::split::split_tour;
use super::territory::claim;
use crate::plan::model::graph::{SearchBuffers, UNREACHABLE, distances_into};
use crate::plan::model::{MoveTable, Stop};

const NONE: u32 = u32::MAX;

/// Corners of a block, clockwise from the top left.
const TL: usize = 0;
const TR: usize = 1;
const BR: usize = 2;
const BL: usize = 3;

/// Sides of a block, as indices into `Blocks::around` and bits of a side mask.
const UP: usize = 0;
const DOWN: usize = 1;
const LEFT: usize = 2;
const RIGHT: usize = 3;

/// Per corner: its two sides, each with the corner of its own block along that side's edge
/// and the corner of the neighbouring block it joins instead when a tree edge crosses that
/// side. Opening a side swaps its edge for two edges into the neighbour, which opens the
/// facing side: so every cell keeps two cycle neighbours and the blocks of a tree make one
/// cycle.
const LINKS: [[(usize, usize, usize); 2]; 4] = [
    [(UP, TR, BL), (LEFT, BL, TR)],
    [(UP, TL, BR), (RIGHT, BR, TL)],
    [(RIGHT, TR, BL), (DOWN, BL, TR)],
    [(DOWN, BR, TL), (LEFT, TL, BR)],
];

/// Rounds of territory rebalancing on tour lengths per restart.
const TOUR_ROUNDS: usize = 16;

/// Tour cells the rebalancing rounds may build per restart (fewer rounds on huge fields).
const TOUR_WORK: usize = 16_000_000;

/// Tour cells the local search may build per unit of its evaluation budget, so that tours
/// of huge territories do not stretch it without end.
const WORK_PER_EVALUATION: u64 = 1000;

/// The most moves an insertion may add beyond the cells it inserts, while the tour grows
/// cell by cell; cells farther from the tour wait for the nearest-first fallback.
const MAX_EXCESS: u32 = 6;

/// The 2 x 2 blocks of free cells of one alignment.
pub(super) struct Blocks {
    /// Per block: its four dense cells (`TL`, `TR`, `BR`, `BL`).
    cells: Vec<[u32; 4]>,
    /// Per block: the block beyond each side (`UP`, `DOWN`, `LEFT`, `RIGHT`), or `NONE`.
    around: Vec<[u32; 4]>,
    /// Per dense cell: its block, or `NONE`.
    block_of: Vec<u32>,
}

impl Blocks {
    /// The blocks of the alignment (row and column offsets 0 or 1) that holds the most cells
    /// in blocks, the first of equals. A block holding more than one of `starts` is left out
    /// (its cells stay single), so that each start lies in a node of its own.
    pub(super) fn new(table: &MoveTable, starts: &[u32]) -> Blocks {
        let n_free = table.n_free();
        let (mut height, mut width) = (0, 0);
        for cell in 0..n_free {
            let at = table.cell(cell);
            height = height.max(at.row + 1);
            width = width.max(at.col + 1);
        }
        let mut dense = vec![NONE; height * width];
        for cell in 0..n_free {
            let at = table.cell(cell);
            dense[at.row * width + at.col] = cell as u32;
        }
        let mut is_start = vec![false; n_free];
        for &start in starts {
            is_start[start as usize] = true;
        }
        let quad = |row: usize, col: usize| -> Option<[u32; 4]> {
            if row + 1 >= height || col + 1 >= width {
                return None;
            }
            let cells = [
                dense[row * width + col],
                dense[row * width + col + 1],
                dense[(row + 1) * width + col + 1],
                dense[(row + 1) * width + col],
            ];
            let starts = cells
                .iter()
                .filter(|&&c| c != NONE && is_start[c as usize])
                .count();
            (cells.iter().all(|&c| c != NONE) && starts <= 1).then_some(cells)
        };
        let layout = |(dr, dc): (usize, usize)| {
            let rows = height.saturating_sub(dr) / 2;
            let cols = width.saturating_sub(dc) / 2;
            (rows, cols)
        };
        let offsets = [(0, 0), (0, 1), (1, 0), (1, 1)];
        let count = |offset: (usize, usize)| {
            let (rows, cols) = layout(offset);
            (0..rows)
                .flat_map(|r| (0..cols).map(move |c| (r, c)))
                .filter(|&(r, c)| quad(offset.0 + 2 * r, offset.1 + 2 * c).is_some())
                .count()
        };
        let mut offset = offsets[0];
        let mut most = count(offset);
        for &other in &offsets[1..] {
            let blocks = count(other);
            if blocks > most {
                (offset, most) = (other, blocks);
            }
        }
        let (rows, cols) = layout(offset);
        let mut at = vec![NONE; rows * cols];
        let mut cells = Vec::with_capacity(most);
        let mut block_of = vec![NONE; n_free];
        for r in 0..rows {
            for c in 0..cols {
                if let Some(quad) = quad(offset.0 + 2 * r, offset.1 + 2 * c) {
                    let block = cells.len() as u32;
                    at[r * cols + c] = block;
                    for &cell in &quad {
                        block_of[cell as usize] = block;
                    }
                    cells.push(quad);
                }
            }
        }
        let mut around = vec![[NONE; 4]; cells.len()];
        for r in 0..rows {
            for c in 0..cols {
                let block = at[r * cols + c];
                if block == NONE {
                    continue;
                }
                let sides = &mut around[block as usize];
                if r > 0 {
                    sides[UP] = at[(r - 1) * cols + c];
                }
                if r + 1 < rows {
                    sides[DOWN] = at[(r + 1) * cols + c];
                }
                if c > 0 {
                    sides[LEFT] = at[r * cols + c - 1];
                }
                if c + 1 < cols {
                    sides[RIGHT] = at[r * cols + c + 1];
                }
            }
        }
        Blocks {
            cells,
            around,
            block_of,
        }
    }

    /// The two cycle neighbours of `corner` of `block`, given which sides of each block a
    /// tree edge crosses (`open`, a side mask per block).
    fn cycle_neighbours(&self, block: u32, corner: usize, open: &[u8]) -> [u32; 2] {
        LINKS[corner].map(|(side, own, joined)| {
            if open[block as usize] & (1 << side) != 0 {
                self.cells[self.around[block as usize][side] as usize][joined]
            } else {
                self.cells[block as usize][own]
            }
        })
    }

    /// The corner of `cell` in its block.
    fn corner(&self, cell: u32) -> usize {
        let block = self.block_of[cell as usize];
        self.cells[block as usize]
            .iter()
            .position(|&c| c == cell)
            .expect("a block holds its cells")
    }
}

/// The nodes territories are made of: the blocks, then every cell in no block.
pub(super) struct Nodes {
    /// Per dense cell: its node.
    node_of: Vec<u32>,
    /// Per node: its cells (`cells[cell_start[v]..cell_start[v + 1]]`).
    cell_start: Vec<u32>,
    cells: Vec<u32>,
    /// Per node: its neighbouring nodes (`adjacent[adjacent_start[v]..adjacent_start[v + 1]]`).
    adjacent_start: Vec<u32>,
    adjacent: Vec<u32>,
}

impl Nodes {
    pub(super) fn new(table: &MoveTable, blocks: &Blocks) -> Nodes {
        let n_free = table.n_free();
        let n_blocks = blocks.cells.len();
        let mut node_of = blocks.block_of.clone();
        let mut cell_start = Vec::with_capacity(n_free + 1);
        let mut cells = Vec::with_capacity(n_free);
        for quad in &blocks.cells {
            cell_start.push(cells.len() as u32);
            cells.extend_from_slice(quad);
        }
        let mut n_nodes = n_blocks as u32;
        for (cell, node) in node_of.iter_mut().enumerate() {
            if *node == NONE {
                *node = n_nodes;
                n_nodes += 1;
                cell_start.push(cells.len() as u32);
                cells.push(cell as u32);
            }
        }
        cell_start.push(cells.len() as u32);
        let mut adjacent_start = Vec::with_capacity(n_nodes as usize + 1);
        let mut adjacent = Vec::new();
        for node in 0..n_nodes as usize {
            adjacent_start.push(adjacent.len() as u32);
            let first = adjacent.len();
            for &cell in &cells[cell_start[node] as usize..cell_start[node + 1] as usize] {
                for &next in table.neighbours(cell as usize) {
                    let other = node_of[next as usize];
                    if other as usize != node && !adjacent[first..].contains(&other) {
                        adjacent.push(other);
                    }
                }
            }
        }
        adjacent_start.push(adjacent.len() as u32);
        Nodes {
            node_of,
            cell_start,
            cells,
            adjacent_start,
            adjacent,
        }
    }

    fn len(&self) -> usize {
        self.cell_start.len() - 1
    }

    fn cells_of(&self, node: u32) -> &[u32] {
        &self.cells
            [self.cell_start[node as usize] as usize..self.cell_start[node as usize + 1] as usize]
    }

    fn neighbours(&self, node: u32) -> &[u32] {
        &self.adjacent[self.adjacent_start[node as usize] as usize
            ..self.adjacent_start[node as usize + 1] as usize]
    }

    /// Territories of nodes grown from the seed nodes by a balanced breadth-first search:
    /// the UAV with the least weighted work so far (cells times period times weight) claims
    /// the next node of its frontier; with `rng`, a random one of the first three. Nodes no
    /// seed reaches stay `NONE`.
    fn grow(
        &self,
        seeds: &[u32],
        periods: &[u32],
        weights: &[f64],
        mut rng: Option<&mut ChaCha8Rng>,
    ) -> Vec<u32> {
        let work = |uav: usize, cells: usize| -> u64 {
            (cells as f64 * f64::from(periods[uav]) * weights[uav] * 1024.0) as u64
        };
        let mut label = vec![NONE; self.len()];
        let mut frontiers: Vec<VecDeque<u32>> = vec![VecDeque::new(); seeds.len()];
        let mut sizes = vec![0usize; seeds.len()];
        let mut heap = BinaryHeap::new();
        for (uav, &seed) in seeds.iter().enumerate() {
            if label[seed as usize] == NONE {
                label[seed as usize] = uav as u32;
            }
            sizes[uav] = self.cells_of(seed).len();
        }
        for (uav, &seed) in seeds.iter().enumerate() {
            frontiers[uav].extend(self.neighbours(seed).iter().copied());
            heap.push(Reverse((work(uav, sizes[uav]), uav)));
        }
        while let Some(Reverse((_, uav))) = heap.pop() {
            let Some(node) = claim(&mut frontiers[uav], &label, rng.as_deref_mut()) else {
                continue;
            };
            label[node as usize] = uav as u32;
            sizes[uav] += self.cells_of(node).len();
            for &next in self.neighbours(node) {
                if label[next as usize] == NONE {
                    frontiers[uav].push_back(next);
                }
            }
            heap.push(Reverse((work(uav, sizes[uav]), uav)));
        }
        label
    }

    /// Per node: the label most of its cells have in `cell_labels` (the lowest of equals).
    fn majority(&self, cell_labels: &[u32], n_uavs: usize) -> Vec<u32> {
        let mut votes = vec![0u32; n_uavs];
        (0..self.len() as u32)
            .map(|node| {
                votes.fill(0);
                for &cell in self.cells_of(node) {
                    votes[cell_labels[cell as usize] as usize] += 1;
                }
                let most = votes.iter().copied().max().unwrap_or(0);
                votes.iter().position(|&v| v == most).unwrap_or(0) as u32
            })
            .collect()
    }

    /// Per dense cell: the label of its node.
    fn cell_labels(&self, node_labels: &[u32]) -> Vec<u32> {
        self.node_of
            .iter()
            .map(|&node| node_labels[node as usize])
            .collect()
    }
}

/// A closed tour under construction: a cyclic order of cells, consecutive ones joined by
/// legs of shortest paths (one move, or a jump).
struct Order {
    next: Vec<u32>,
    prev: Vec<u32>,
    /// Per cell in the order: moves to its successor.
    leg: Vec<u32>,
}

impl Order {
    fn contains(&self, cell: u32) -> bool {
        self.next[cell as usize] != NONE
    }
}

/// Where a sequence goes: after or before a cell of the order.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Side {
    After,
    Before,
}

/// One insertion: the pending cell `first` (a single cell, or a cell of a component whose
/// cycle then runs from `first` round to its cycle neighbour `last`) goes beside `at`.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
struct Insertion {
    first: u32,
    last: u32,
    at: u32,
    side: Side,
}

/// The state of one tour's construction.
struct Builder<'a> {
    table: &'a MoveTable,
    order: Order,
    /// Per cell: in the territory and not yet in the order.
    pending: Vec<bool>,
    n_pending: usize,
    /// Per cell: its component's index in `units` (`NONE` for a single cell).
    unit_of: Vec<u32>,
    /// Each other component's cycle, and per cell its position in it.
    units: Vec<Vec<u32>>,
    unit_pos: Vec<u32>,
    heap: BinaryHeap<Reverse<(i64, Insertion)>>,
}

impl Builder<'_> {
    /// The moves `insertion` adds beyond the cells it inserts, if at most `limit` (distances
    /// measured up to it).
    fn excess(&self, insertion: Insertion, search: &mut SearchBuffers, limit: u32) -> Option<i64> {
        let Insertion {
            first,
            last,
            at,
            side,
        } = insertion;
        let (p, q, into, out_of) = match side {
            Side::After => (at, self.order.next[at as usize], first, last),
            Side::Before => (self.order.prev[at as usize], at, last, first),
        };
        let old = self.order.leg[p as usize];
        let budget = old.saturating_add(limit).saturating_add(1);
        let d_in = search.within(self.table, p, into, budget)?;
        let d_out = search.within(self.table, out_of, q, budget.saturating_sub(d_in))?;
        let excess = i64::from(d_in) + i64::from(d_out) - 1 - i64::from(old);
        (excess <= i64::from(limit)).then_some(excess)
    }

    /// The cells an insertion puts into the order, in order.
    fn sequence(&self, insertion: Insertion) -> Vec<u32> {
        let Insertion {
            first, last, side, ..
        } = insertion;
        let mut cells = match self.unit_of[first as usize] {
            NONE => vec![first],
            unit => {
                let cycle = &self.units[unit as usize];
                let n = cycle.len();
                let from = self.unit_pos[first as usize] as usize;
                // Round the cycle away from `last`, so that it ends there.
                let forward = cycle[(from + n - 1) % n] == last;
                (0..n)
                    .map(|k| {
                        if forward {
                            cycle[(from + k) % n]
                        } else {
                            cycle[(from + n - k) % n]
                        }
                    })
                    .collect()
            }
        };
        if side == Side::Before {
            cells.reverse();
        }
        cells
    }

    /// Puts an insertion into the order and queues the insertions it makes possible.
    fn apply(&mut self, insertion: Insertion, search: &mut SearchBuffers) {
        let cells = self.sequence(insertion);
        let (p, q) = match insertion.side {
            Side::After => (insertion.at, self.order.next[insertion.at as usize]),
            Side::Before => (self.order.prev[insertion.at as usize], insertion.at),
        };
        let distance = |search: &mut SearchBuffers, a: u32, b: u32| {
            search
                .within(self.table, a, b, u32::MAX)
                .unwrap_or(UNREACHABLE / 4)
        };
        let (head, tail) = (cells[0], cells[cells.len() - 1]);
        let d_in = distance(search, p, head);
        let d_out = distance(search, tail, q);
        let order = &mut self.order;
        order.next[p as usize] = head;
        order.prev[head as usize] = p;
        order.leg[p as usize] = d_in;
        for pair in cells.windows(2) {
            order.next[pair[0] as usize] = pair[1];
            order.prev[pair[1] as usize] = pair[0];
            order.leg[pair[0] as usize] = 1;
        }
        order.next[tail as usize] = q;
        order.prev[q as usize] = tail;
        order.leg[tail as usize] = d_out;
        for &cell in &cells {
            if std::mem::take(&mut self.pending[cell as usize]) {
                self.n_pending -= 1;
            }
        }
        for &cell in cells.iter().chain([p, q].iter()) {
            self.queue_beside(cell, search);
        }
    }

    /// The cells that can end the insertion of pending `first`: its two neighbours on its
    /// unit's cycle, or `first` itself (twice) for a cell of no unit; equal for a cycle of
    /// two.
    fn lasts(&self, first: u32) -> [u32; 2] {
        match self.unit_of[first as usize] {
            NONE => [first, first],
            unit => {
                let cycle = &self.units[unit as usize];
                let n = cycle.len();
                let k = self.unit_pos[first as usize] as usize;
                [cycle[(k + n - 1) % n], cycle[(k + 1) % n]]
            }
        }
    }

    /// Queues the insertions of the pending neighbours of `at`, a cell of the order.
    fn queue_beside(&mut self, at: u32, search: &mut SearchBuffers) {
        for &first in self.table.neighbours(at as usize) {
            if !self.pending[first as usize] {
                continue;
            }
            let lasts = self.lasts(first);
            for last in lasts {
                for side in [Side::After, Side::Before] {
                    let insertion = Insertion {
                        first,
                        last,
                        at,
                        side,
                    };
                    if let Some(excess) = self.excess(insertion, search, MAX_EXCESS) {
                        self.heap.push(Reverse((excess, insertion)));
                    }
                }
                if lasts[0] == lasts[1] {
                    break;
                }
            }
        }
    }

    /// Inserts the pending cell nearest the order (the lowest of equals) beside its nearest
    /// cell of the order, however far: for territories in pieces.
    fn insert_nearest(&mut self, search: &mut SearchBuffers) {
        let in_order: Vec<u32> = (0..self.table.n_free() as u32)
            .filter(|&c| self.order.contains(c))
            .collect();
        let (mut level, mut queue) = (Vec::new(), Vec::new());
        distances_into(self.table, &in_order, &mut level, &mut queue);
        let first = (0..self.table.n_free() as u32)
            .filter(|&c| self.pending[c as usize])
            .min_by_key(|&c| (level[c as usize], c))
            .expect("a pending cell");
        let order = &self.order;
        let Some(at) = search.nearest(self.table, first, |_| true, |c| order.contains(c)) else {
            // Out of reach of the order (a territory across regions): flown as it can be.
            self.pending[first as usize] = false;
            self.n_pending -= 1;
            return;
        };
        let lasts = self.lasts(first);
        let mut best: Option<(i64, Insertion)> = None;
        for &last in &lasts[..if lasts[0] == lasts[1] { 1 } else { 2 }] {
            for side in [Side::After, Side::Before] {
                let insertion = Insertion {
                    first,
                    last,
                    at,
                    side,
                };
                if let Some(excess) = self.excess(insertion, search, u32::MAX / 4)
                    && best.is_none_or(|b| (excess, insertion) < b)
                {
                    best = Some((excess, insertion));
                }
            }
        }
        let (_, insertion) = best.expect("a reachable cell can be inserted");
        self.apply(insertion, search);
    }
}

/// The closed tour of the territory of cells with `labels[cell] == uav` from `start` (which
/// need not be in it): the route after the start, the flight back not included. `None` when
/// a stop request came first.
pub(super) fn closed_tour(
    table: &MoveTable,
    blocks: &Blocks,
    labels: &[u32],
    uav: u32,
    start: u32,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    if stop.requested() {
        return None;
    }
    let n_free = table.n_free();
    let n_blocks = blocks.cells.len();
    let own = |cell: u32| labels[cell as usize] == uav;
    // The territory's blocks, and its components with a spanning tree each (breadth-first,
    // from the start's block first).
    let mut in_tree = vec![false; n_blocks];
    let mut territory_blocks = Vec::new();
    for (block, quad) in blocks.cells.iter().enumerate() {
        if quad.iter().all(|&c| own(c)) {
            in_tree[block] = true;
            territory_blocks.push(block as u32);
        }
    }
    let start_block = blocks.block_of[start as usize];
    let mut roots = Vec::with_capacity(territory_blocks.len());
    if start_block != NONE && in_tree[start_block as usize] {
        roots.push(start_block);
    }
    roots.extend(territory_blocks.iter().copied());
    let mut open = vec![0u8; n_blocks];
    let mut component_of = vec![NONE; n_blocks];
    let mut components: Vec<Vec<u32>> = Vec::new();
    for root in roots {
        if component_of[root as usize] != NONE {
            continue;
        }
        let id = components.len() as u32;
        component_of[root as usize] = id;
        let mut members = vec![root];
        let mut head = 0;
        while head < members.len() {
            let block = members[head];
            head += 1;
            for side in [UP, DOWN, LEFT, RIGHT] {
                let next = blocks.around[block as usize][side];
                if next == NONE || !in_tree[next as usize] || component_of[next as usize] != NONE {
                    continue;
                }
                component_of[next as usize] = id;
                open[block as usize] |= 1 << side;
                let facing = [DOWN, UP, RIGHT, LEFT][side];
                open[next as usize] |= 1 << facing;
                members.push(next);
            }
        }
        components.push(members);
    }
    // Each component's cycle, round the tree from a corner of its root.
    let cycle_of = |members: &[u32], from: u32| -> Vec<u32> {
        let mut cycle = Vec::with_capacity(4 * members.len());
        let (mut previous, mut here) = (NONE, from);
        loop {
            cycle.push(here);
            let block = blocks.block_of[here as usize];
            let [a, b] = blocks.cycle_neighbours(block, blocks.corner(here), &open);
            let next = if a != previous { a } else { b };
            (previous, here) = (here, next);
            if here == from {
                break;
            }
        }
        cycle
    };
    let main = (0..components.len()).max_by_key(|&c| {
        (
            components[c].contains(&start_block),
            components[c].len(),
            Reverse(c),
        )
    });
    let mut builder = Builder {
        table,
        order: Order {
            next: vec![NONE; n_free],
            prev: vec![NONE; n_free],
            leg: vec![0; n_free],
        },
        pending: (0..n_free as u32).map(own).collect(),
        n_pending: 0,
        unit_of: vec![NONE; n_free],
        units: Vec::new(),
        unit_pos: vec![NONE; n_free],
        heap: BinaryHeap::new(),
    };
    for (index, members) in components.iter().enumerate() {
        let from = if Some(index) == main && start_block == members[0] {
            start
        } else {
            blocks.cells[members[0] as usize][TL]
        };
        let cycle = cycle_of(members, from);
        if Some(index) == main {
            let n = cycle.len();
            for (k, &cell) in cycle.iter().enumerate() {
                builder.order.next[cell as usize] = cycle[(k + 1) % n];
                builder.order.prev[cell as usize] = cycle[(k + n - 1) % n];
                builder.order.leg[cell as usize] = 1;
                builder.pending[cell as usize] = false;
            }
        } else {
            let unit = builder.units.len() as u32;
            for (k, &cell) in cycle.iter().enumerate() {
                builder.unit_of[cell as usize] = unit;
                builder.unit_pos[cell as usize] = k as u32;
            }
            builder.units.push(cycle);
        }
    }
    builder.n_pending = builder.pending.iter().filter(|&&p| p).count();
    if !builder.order.contains(start) {
        if builder.n_pending == 0 && main.is_none() {
            return Some(Vec::new());
        }
        if main.is_none() {
            builder.order.next[start as usize] = start;
            builder.order.prev[start as usize] = start;
            builder.order.leg[start as usize] = 0;
            if std::mem::take(&mut builder.pending[start as usize]) {
                builder.n_pending -= 1;
            }
        } else {
            // The start (in no block of the territory) is inserted first, wherever it costs
            // least.
            if !builder.pending[start as usize] {
                builder.pending[start as usize] = true;
                builder.n_pending += 1;
            }
            let order = &builder.order;
            if let Some(at) = search.nearest(table, start, |_| true, |c| order.contains(c)) {
                let mut best: Option<(i64, Insertion)> = None;
                for side in [Side::After, Side::Before] {
                    let insertion = Insertion {
                        first: start,
                        last: start,
                        at,
                        side,
                    };
                    if let Some(excess) = builder.excess(insertion, search, u32::MAX / 4)
                        && best.is_none_or(|b| (excess, insertion) < b)
                    {
                        best = Some((excess, insertion));
                    }
                }
                if let Some((_, insertion)) = best {
                    builder.apply(insertion, search);
                }
            }
        }
    }
    // The cheapest insertion first; a queued insertion whose cost has grown since (the order
    // changed around it) goes back with its new cost.
    let pending_cells: Vec<u32> = (0..n_free as u32)
        .filter(|&c| builder.pending[c as usize])
        .collect();
    for &cell in &pending_cells {
        for &at in table.neighbours(cell as usize) {
            if builder.order.contains(at) {
                builder.queue_beside(at, search);
            }
        }
    }
    while builder.n_pending > 0 {
        let Some(Reverse((excess, insertion))) = builder.heap.pop() else {
            builder.insert_nearest(search);
            continue;
        };
        if !builder.pending[insertion.first as usize] {
            continue;
        }
        match builder.excess(insertion, search, MAX_EXCESS) {
            Some(now) if now <= excess => builder.apply(insertion, search),
            Some(now) => builder.heap.push(Reverse((now, insertion))),
            None => {}
        }
    }
    // The walk: round the order from the start, jumps along shortest paths.
    let mut route = Vec::with_capacity(n_free);
    let mut here = start;
    let mut jumped = false;
    loop {
        let next = builder.order.next[here as usize];
        if next == NONE {
            break;
        }
        jumped |= builder.order.leg[here as usize] > 1;
        if next == start {
            break;
        }
        if builder.order.leg[here as usize] == 1 {
            route.push(next);
        } else {
            search.path_into(table, here, next, &mut route);
        }
        here = next;
    }
    if jumped && let Some(shorter) = improve_route(table, start, &route, true, search, stop) {
        route = shorter;
    }
    Some(route)
}

impl Planning<'_> {
    /// The closed tour of `uav` over the cells of `labels` (per dense cell) that are its
    /// own, and its cost in epochs without conflicts, the flight back included.
    fn tour(
        &self,
        blocks: &Blocks,
        labels: &[u32],
        uav: usize,
        search: &mut SearchBuffers,
    ) -> Option<(Vec<u32>, u64)> {
        let start = self.starts[uav];
        let route = closed_tour(
            &self.table,
            blocks,
            labels,
            uav as u32,
            start,
            search,
            self.stop,
        )?;
        let end = route.last().copied().unwrap_or(start);
        let back = search
            .within(&self.table, end, start, u32::MAX)
            .unwrap_or(0);
        let moves = route.len() as u64 + u64::from(back);
        Some((route, moves * u64::from(self.periods[uav])))
    }

    /// One restart's plan of closed tours (see the module's notes): territories of nodes
    /// grown from the starts' nodes, rebalanced on tour lengths over rounds, improved by the
    /// boundary local search (`TourSearch`, with offers to the cheapest UAVs and
    /// `swarm_evaluations(budget, k)` tour evaluations on fields of up to
    /// `SHORTENED_SEARCH_CELLS` free cells, else `budget`) within `budget x
    /// WORK_PER_EVALUATION` tour cells when `local_search`
    /// (kicked out of its local optima as `restart`'s is) and the longest tours polished
    /// (`Planning::polish_longest`, from the stream `(seed, restart | 2^35)`), then timed;
    /// with `local_search` the tours are also balanced against one another, polished again
    /// and timed, in rounds (`Planning::balanced_rounds` with the flight home, from the
    /// streams `(seed, restart | 2^37 | round << 40)`), the best timing kept. It draws from
    /// the ChaCha8 stream `(seed, restart | 2^33)`; restart 0 grows without randomness.
    /// `None` when a stop request cut it short.
    pub(super) fn closed_tours(
        &self,
        restart: u32,
        budget: u64,
        seed: u64,
        local_search: bool,
    ) -> Option<Candidate> {
        let n_uavs = self.starts.len();
        let blocks = Blocks::new(&self.table, &self.starts);
        let nodes = Nodes::new(&self.table, &blocks);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::from(restart) | 1 << 33);
        let mut search = SearchBuffers::default();
        let seeds: Vec<u32> = self
            .starts
            .iter()
            .map(|&s| nodes.node_of[s as usize])
            .collect();
        let tours_of = |labels: Vec<u32>, search: &mut SearchBuffers| -> Option<Partition> {
            let cells = nodes.cell_labels(&labels);
            let (routes, costs) = (0..n_uavs)
                .map(|uav| self.tour(&blocks, &cells, uav, search))
                .collect::<Option<Vec<_>>>()?
                .into_iter()
                .unzip();
            Some(Partition {
                labels,
                routes,
                costs,
            })
        };
        let mut weights: Vec<f64> = (0..n_uavs)
            .map(|_| {
                if restart > 0 {
                    rng.random_range(0.9..1.1)
                } else {
                    1.0
                }
            })
            .collect();
        let affordable = (TOUR_WORK / self.table.n_free().max(1)).max(1);
        let rounds = if local_search {
            TOUR_ROUNDS.min(affordable)
        } else {
            1
        };
        let mut evaluations = 0u64;
        let mut best: Option<Partition> = None;
        for _ in 0..rounds {
            let labels = nodes.grow(
                &seeds,
                &self.periods,
                &weights,
                (restart > 0).then_some(&mut rng),
            );
            let tours = tours_of(labels, &mut search)?;
            evaluations += n_uavs as u64;
            let mean = tours.costs.iter().sum::<u64>() as f64 / n_uavs as f64;
            for (weight, &cost) in weights.iter_mut().zip(&tours.costs) {
                if mean > 0.0 {
                    *weight *= ((cost as f64).max(1.0) / mean).powf(0.7);
                }
            }
            if best
                .as_ref()
                .is_none_or(|b| tours.makespan() < b.makespan())
            {
                best = Some(tours);
            }
        }
        // Route first: the closed tour of the whole map cut among the UAVs, each flying
        // from its start to its stretch and back; on maps where territories grown from the
        // starts trap some UAVs (mazes), UAVs fly over others' cells to far stretches.
        let cut = if self.connected && n_uavs > 1 {
            let all = vec![0; self.table.n_free()];
            let from = self.starts[restart as usize % n_uavs];
            let tour = closed_tour(&self.table, &blocks, &all, 0, from, &mut search, self.stop)?;
            let order = first_visits(self.table.n_free(), from, &tour);
            let (cells, shares) = split_tour(
                &self.table,
                &order,
                &self.starts,
                &self.distances,
                &self.periods,
                true,
                &mut search,
                self.stop,
            )?;
            evaluations += n_uavs as u64;
            let tours = tours_of(nodes.majority(&cells, n_uavs), &mut search)?;
            evaluations += n_uavs as u64;
            if best
                .as_ref()
                .is_none_or(|b| tours.makespan() < b.makespan())
            {
                best = Some(tours);
            }
            Some(
                shares
                    .into_iter()
                    .map(|share| share.route)
                    .collect::<Vec<_>>(),
            )
        } else {
            None
        };
        let Partition {
            labels,
            mut routes,
            costs,
        } = best?;
        if local_search && n_uavs > 1 {
            // Offers, and the swarm's budget they need, where they were measured to gain:
            // on larger fields the cells cap binds, and the swarm's budget alone made a 128 x
            // 128 field's plan longer (docs/results.md, round nineteen).
            let offers = self.shortens_everywhere();
            let mut tours = TourSearch {
                plan: self,
                blocks: &blocks,
                nodes: &nodes,
                seeds: &seeds,
                cells: nodes.cell_labels(&labels),
                labels,
                routes,
                costs,
                evaluations,
                budget: if offers {
                    swarm_evaluations(budget, n_uavs)
                } else {
                    budget
                },
                offers,
                work: 0,
                work_budget: budget.saturating_mul(WORK_PER_EVALUATION),
                failed: FailedMoves::new(n_uavs),
                search,
            };
            routes = tours.improve(&mut rng)?;
            (evaluations, search) = (tours.evaluations, tours.search);
        }
        if local_search {
            self.polish_longest(&mut routes, seed, u64::from(restart) | 1 << 35, &mut search);
        }
        let mut candidate = self.timed(&routes, evaluations)?;
        // The tours balanced against one another as they will be flown, home included.
        if local_search {
            let stream = u64::from(restart) | 1 << 37;
            let tours = (routes.as_slice(), true);
            if let Some((other, _)) =
                self.balanced_rounds(tours, &candidate, (seed, stream), evaluations, &mut search)?
            {
                candidate = other;
            }
        }
        if let Some(stretches) = cut {
            let flown = self.timed(&stretches, evaluations)?;
            if flown.beats(&candidate) {
                candidate = flown;
            }
        }
        Some(candidate)
    }
}

/// The closed tours' boundary local search over one restart's territories of nodes.
struct TourSearch<'s, 'm> {
    plan: &'s Planning<'m>,
    blocks: &'s Blocks,
    nodes: &'s Nodes,
    /// Per UAV: its start's node, which stays its own.
    seeds: &'s [u32],
    /// Per node and per dense cell: its UAV.
    labels: Vec<u32>,
    cells: Vec<u32>,
    /// Per UAV: its tour and the tour's cost.
    routes: Vec<Vec<u32>>,
    costs: Vec<u64>,
    /// Tour evaluations spent (the rounds before the search included) and allowed.
    evaluations: u64,
    budget: u64,
    /// Tour cells built (and cells searched for offers) so far, and allowed.
    work: u64,
    work_budget: u64,
    /// Whether nodes are offered to the cheapest UAVs where no neighbour takes one
    /// (`remote_move`).
    offers: bool,
    failed: FailedMoves,
    search: SearchBuffers,
}

impl TourSearch<'_, '_> {
    fn spent(&self) -> bool {
        self.evaluations >= self.budget || self.work >= self.work_budget
    }

    /// The closed tour of `uav` over its cells, counted against the budget.
    fn tour(&mut self, uav: usize) -> Option<(Vec<u32>, u64)> {
        let (route, cost) = self
            .plan
            .tour(self.blocks, &self.cells, uav, &mut self.search)?;
        self.evaluations += 1;
        self.work += route.len() as u64;
        Some((route, cost))
    }

    fn relabel(&mut self, node: u32, uav: usize) {
        for &cell in self.nodes.cells_of(node) {
            self.cells[cell as usize] = uav as u32;
        }
    }

    /// Moves `node` from `from`'s territory to `to`'s when both new tours are shorter than
    /// `from`'s was; whether it moved. The receiver's tour is built first (see `restart`'s
    /// local search). `None` when a stop request cut a tour short.
    fn try_move(&mut self, node: u32, from: usize, to: usize) -> Option<bool> {
        self.relabel(node, to);
        let (route_to, cost_to) = self.tour(to)?;
        if cost_to < self.costs[from] {
            let (route_from, cost_from) = self.tour(from)?;
            if cost_from < self.costs[from] {
                self.labels[node as usize] = to as u32;
                (self.routes[from], self.costs[from]) = (route_from, cost_from);
                (self.routes[to], self.costs[to]) = (route_to, cost_to);
                self.failed.moved(from, to as u32);
                return Some(true);
            }
        }
        self.relabel(node, from);
        self.failed.fail(node, from, to as u32);
        Some(false)
    }

    /// Nodes of costlier territories offered to the `REMOTE_RECEIVERS` cheapest UAVs,
    /// which fly to them over other territories: per giver from the costliest down, its
    /// nodes (its seed excepted) whose estimated cost to a receiver (the receiver's tour,
    /// the node's cells and twice the moves to it from the receiver's cells or start) is
    /// below the giver's tour, up to `REMOTE_OFFERS` of them, the cheapest first; taken
    /// as the boundary moves are. Whether one moved. One receiver's distances at a time
    /// (in `near`); each receiver's search and scan of the nodes cost about the free
    /// cells, counted as work.
    fn remote_move(&mut self, by_cost: &[usize], near: &mut Vec<u32>) -> Option<bool> {
        let n_uavs = by_cost.len();
        let mut owned: Vec<Vec<u32>> = vec![Vec::new(); n_uavs];
        for node in 0..self.nodes.len() as u32 {
            let owner = self.labels[node as usize] as usize;
            if owner < n_uavs && node != self.seeds[owner] {
                owned[owner].push(node);
            }
        }
        // Per giver: its cheapest offers so far, as (estimate, node, receiver).
        let mut offers: Vec<Vec<(u64, u32, usize)>> = vec![Vec::new(); n_uavs];
        let (mut sources, mut queue) = (Vec::new(), Vec::new());
        for &to in by_cost.iter().rev().take(REMOTE_RECEIVERS) {
            sources.clear();
            sources.push(self.plan.starts[to]);
            sources.extend(
                (0..self.cells.len() as u32).filter(|&cell| self.cells[cell as usize] == to as u32),
            );
            distances_into(&self.plan.table, &sources, near, &mut queue);
            self.work += self.plan.table.n_free() as u64;
            for (from, nodes) in owned.iter().enumerate() {
                if self.costs[to] >= self.costs[from] {
                    continue;
                }
                for &node in nodes {
                    if self.failed.failed(node, from, to as u32) {
                        continue;
                    }
                    let cells = self.nodes.cells_of(node);
                    let gap = near[cells[0] as usize];
                    if gap == UNREACHABLE {
                        continue;
                    }
                    let moves = 2 * u64::from(gap) + cells.len() as u64;
                    let estimate = self.costs[to] + moves * u64::from(self.plan.periods[to]);
                    if estimate < self.costs[from] {
                        offers[from].push((estimate, node, to));
                    }
                }
                offers[from].sort_unstable();
                offers[from].truncate(REMOTE_OFFERS);
            }
        }
        for &from in by_cost {
            for (_, node, to) in std::mem::take(&mut offers[from]) {
                if self.try_move(node, from, to)? {
                    return Some(true);
                }
                if self.spent() {
                    return Some(false);
                }
            }
        }
        Some(false)
    }

    /// The search (see `Planning::closed_tours`): from the costliest UAV down, a boundary
    /// node moves to a neighbouring territory when that lowers the larger of the two
    /// tours; where none does, a node of a costlier territory to one of the cheapest UAVs
    /// (`remote_move`); at each local optimum a kick, as in `restart`'s local search. The
    /// best optimum's tours; `None` when a stop request cut it short.
    fn improve(&mut self, rng: &mut ChaCha8Rng) -> Option<Vec<Vec<u32>>> {
        let n_uavs = self.costs.len();
        let mut optima = Optima::default();
        let mut near = Vec::new();
        'improve: while !self.spent() {
            let mut by_cost: Vec<usize> = (0..n_uavs).collect();
            by_cost.sort_by_key(|&u| (Reverse(self.costs[u]), u));
            for &from in &by_cost {
                let mut moves =
                    boundary_moves(self.nodes, &self.labels, from as u32, self.seeds[from]);
                moves.shuffle(rng);
                for &(node, to) in &moves {
                    if self.failed.failed(node, from, to) {
                        continue;
                    }
                    if self.try_move(node, from, to as usize)? {
                        continue 'improve;
                    }
                    if self.spent() {
                        break 'improve;
                    }
                }
            }
            if self.offers && self.remote_move(&by_cost, &mut near)? {
                continue;
            }
            if self.spent()
                || !optima.reached(
                    &self.labels,
                    &self.routes,
                    &self.costs,
                    self.plan.target_epochs,
                )
            {
                break;
            }
            let from = by_cost[0];
            let Some((to, chunk)) =
                kick(self.nodes, &self.labels, from as u32, self.seeds[from], rng)
            else {
                break;
            };
            for &node in &chunk {
                self.labels[node as usize] = to;
                self.relabel(node, to as usize);
            }
            for uav in [from, to as usize] {
                (self.routes[uav], self.costs[uav]) = self.tour(uav)?;
            }
            self.failed.moved(from, to);
        }
        // Only the routes are flown from here.
        Some(match optima.better_than(&self.costs) {
            Some(partition) => partition.routes,
            None => std::mem::take(&mut self.routes),
        })
    }
}

/// A kick out of a local optimum of the closed tours' local search: a few nodes of `uav`'s
/// territory (its seed excepted), grown from a random boundary node, with the neighbour
/// that gets them.
fn kick(
    nodes: &Nodes,
    labels: &[u32],
    uav: u32,
    seed: u32,
    rng: &mut ChaCha8Rng,
) -> Option<(u32, Vec<u32>)> {
    let moves = boundary_moves(nodes, labels, uav, seed);
    if moves.is_empty() {
        return None;
    }
    let (node, to) = moves[rng.random_range(0..moves.len())];
    let chunk = kick_chunk(
        node,
        |n| nodes.neighbours(n),
        |n| labels[n as usize] == uav && n != seed,
        rng,
    );
    Some((to, chunk))
}

/// Where no neighbour takes a node in the closed tours' local search, the cheapest UAVs
/// that are offered nodes of costlier territories, which they fly to over others' cells
/// (`TourSearch::remote_move`).
const REMOTE_RECEIVERS: usize = 8;

/// The most such offers tried per costlier territory, the cheapest by estimate first.
const REMOTE_OFFERS: usize = 8;

/// Nodes of `uav`'s territory (its seed excepted) next to another territory, with the
/// neighbouring UAV, in node order.
fn boundary_moves(nodes: &Nodes, labels: &[u32], uav: u32, seed: u32) -> Vec<(u32, u32)> {
    let mut moves = Vec::new();
    for node in 0..nodes.len() as u32 {
        if labels[node as usize] != uav || node == seed {
            continue;
        }
        for &next in nodes.neighbours(node) {
            let other = labels[next as usize];
            if other != uav && other != NONE && !moves.contains(&(node, other)) {
                moves.push((node, other));
            }
        }
    }
    moves
}

#[cfg(test)]
mod tests;
