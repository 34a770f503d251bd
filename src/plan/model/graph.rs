//! The free-cell graph every planner walks: free cells numbered densely (`0..n_free`,
//! row-major), each one's moves in the order up, down, left, right, and the one set of
//! breadth-first searches over it.
//!
//! Every search here expands a cell's neighbours in that order and records a cell's parent
//! when it first reaches it, so paths and ties come out the same whoever searches. Searches
//! that run many times share stamped `SearchBuffers`, so a search costs nothing to reset.
//! On fields of up to [`ROW_CELLS`] free cells the table also keeps the moves from each
//! cell to every other, a row per cell searched once when first asked for: the distance
//! questions the route search asks millions of times are then lookups, and a path search
//! only walks the cells on shortest paths (it takes the same path as the full search).
//! No I/O here, and nothing of any planner.

use std::sync::{Arc, OnceLock};

use super::grid::{Cell, Grid};

/// Marks a cell with no entry in the dense index (an obstacle).
const NO_CELL: u32 = u32::MAX;

/// The distance of a cell no source reaches.
pub(crate) const UNREACHABLE: u32 = u32::MAX;

/// The feasible moves of every free cell, precomputed once per grid.
///
/// Free cells are numbered densely (`0..n_free`, row-major); a cell's moves form a list in
/// the order up, down, left, right, and a move is named by its slot in that list (the GA's
/// genes are such slots).
#[derive(Clone, Debug)]
pub struct MoveTable {
    /// Dense index of each free cell's neighbours; only the first `n_moves[c]` are valid.
    moves: Vec<[u32; 4]>,
    n_moves: Vec<u8>,
    /// Dense index to cell.
    cells: Vec<Cell>,
    /// Row-major grid index to dense index, or `NO_CELL`.
    dense: Vec<u32>,
    /// The grid's width, for [`MoveTable::dense_at`].
    width: usize,
    /// The moves from each cell to every other, one row per cell, on fields of up to
    /// [`ROW_CELLS`] free cells (none above); shared by the table's clones.
    rows: Arc<DistanceRows>,
}

/// The most free cells on which a [`MoveTable`] keeps its distance rows: 2 bytes per pair
/// of cells, so about 32 MiB at most for a field.
pub(crate) const ROW_CELLS: usize = 4096;

/// A row's entry for a cell its source does not reach.
const ROW_UNREACHABLE: u16 = u16::MAX;

/// Breadth-first distances from each cell, a row computed on its first use and kept.
struct DistanceRows(Box<[OnceLock<Box<[u16]>>]>);

impl std::fmt::Debug for DistanceRows {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.0.iter().filter(|row| row.get().is_some()).count();
        write!(f, "DistanceRows({kept} of {} kept)", self.0.len())
    }
}

/// The moves a distance row's entry stands for: [`UNREACHABLE`] for its unreachable mark.
pub(crate) fn row_moves(entry: u16) -> u32 {
    if entry == ROW_UNREACHABLE {
        UNREACHABLE
    } else {
        u32::from(entry)
    }
}

impl MoveTable {
    pub(crate) fn new(grid: &Grid) -> MoveTable {
        let cells: Vec<Cell> = grid.free_cells().collect();
        let mut dense = vec![NO_CELL; grid.height() * grid.width()];
        for (idx, &cell) in cells.iter().enumerate() {
            dense[grid.index(cell)] = idx as u32;
        }
        let mut moves = Vec::with_capacity(cells.len());
        let mut n_moves = Vec::with_capacity(cells.len());
        for &cell in &cells {
            let mut row = [NO_CELL; 4];
            let mut n = 0;
            for next in grid.neighbours(cell) {
                row[n] = dense[grid.index(next)];
                n += 1;
            }
            moves.push(row);
            n_moves.push(n as u8);
        }
        let rows = if cells.len() <= ROW_CELLS {
            (0..cells.len()).map(|_| OnceLock::new()).collect()
        } else {
            Box::default()
        };
        MoveTable {
            moves,
            n_moves,
            cells,
            dense,
            width: grid.width(),
            rows: Arc::new(DistanceRows(rows)),
        }
    }

    /// The same table without distance rows, as on a field of more than [`ROW_CELLS`]
    /// free cells.
    #[cfg(test)]
    pub(crate) fn without_rows(mut self) -> MoveTable {
        self.rows = Arc::new(DistanceRows(Box::default()));
        self
    }

    /// The moves from `from` to every dense cell (`u16::MAX` where it does not reach), on
    /// fields of up to [`ROW_CELLS`] free cells; searched on the first call.
    pub(crate) fn row(&self, from: u32) -> Option<&[u16]> {
        let row = self.rows.0.get(from as usize)?.get_or_init(|| {
            let mut dist = Vec::new();
            distances_into(self, &[from], &mut dist, &mut Vec::new());
            dist.into_iter()
                .map(|d| u16::try_from(d).unwrap_or(ROW_UNREACHABLE))
                .collect()
        });
        Some(row)
    }

    #[inline]
    pub fn n_free(&self) -> usize {
        self.cells.len()
    }

    /// Number of feasible moves from a dense cell.
    #[inline]
    pub fn n_moves(&self, dense_cell: usize) -> u8 {
        self.n_moves[dense_cell]
    }

    /// Target of the move in slot `slot` of a dense cell's moves.
    #[inline]
    pub(crate) fn target(&self, dense_cell: usize, slot: u8) -> usize {
        debug_assert!(slot < self.n_moves[dense_cell]);
        self.moves[dense_cell][slot as usize] as usize
    }

    /// The dense cells one move away, in slot order (up, down, left, right).
    #[inline]
    pub(crate) fn neighbours(&self, dense_cell: usize) -> &[u32] {
        &self.moves[dense_cell][..self.n_moves[dense_cell] as usize]
    }

    /// How many of a dense cell's neighbours `marked` holds (Warnsdorff's count of onward
    /// cells).
    #[inline]
    pub(crate) fn marked_neighbours(&self, dense_cell: usize, marked: &[bool]) -> usize {
        self.neighbours(dense_cell)
            .iter()
            .filter(|&&next| marked[next as usize])
            .count()
    }

    /// Whether dense cells `a` and `b` are one move apart.
    #[inline]
    pub(crate) fn adjacent(&self, a: u32, b: u32) -> bool {
        self.neighbours(a as usize).contains(&b)
    }

    /// The cell of a dense index.
    #[inline]
    pub(crate) fn cell(&self, dense_cell: usize) -> Cell {
        self.cells[dense_cell]
    }

    /// The dense index of the cell at `row`, `col`; `None` for an obstacle or a cell off
    /// the grid.
    #[inline]
    pub(crate) fn dense_at(&self, row: i64, col: i64) -> Option<usize> {
        let (row, col) = (usize::try_from(row).ok()?, usize::try_from(col).ok()?);
        if col >= self.width {
            return None;
        }
        match *self
            .dense
            .get(row.checked_mul(self.width)?.checked_add(col)?)?
        {
            NO_CELL => None,
            idx => Some(idx as usize),
        }
    }

    /// The dense index of a free cell, given its row-major grid index.
    #[inline]
    pub(crate) fn dense_of(&self, grid_index: usize) -> Option<usize> {
        match self.dense[grid_index] {
            NO_CELL => None,
            idx => Some(idx as usize),
        }
    }
}

/// Breadth-first distances (in moves) from the nearest of `sources` to every dense cell;
/// [`UNREACHABLE`] where no source reaches.
pub(crate) fn distances(table: &MoveTable, sources: &[u32]) -> Vec<u32> {
    let mut dist = Vec::new();
    distances_into(table, sources, &mut dist, &mut Vec::new());
    dist
}

/// [`distances`] into reused buffers: `dist` gets one entry per dense cell; `queue` is
/// scratch space.
pub(crate) fn distances_into(
    table: &MoveTable,
    sources: &[u32],
    dist: &mut Vec<u32>,
    queue: &mut Vec<u32>,
) {
    dist.clear();
    dist.resize(table.n_free(), UNREACHABLE);
    queue.clear();
    for &source in sources {
        if dist[source as usize] == UNREACHABLE {
            dist[source as usize] = 0;
            queue.push(source);
        }
    }
    let mut head = 0;
    while head < queue.len() {
        let cell = queue[head] as usize;
        head += 1;
        let next_dist = dist[cell] + 1;
        for &next in table.neighbours(cell) {
            if dist[next as usize] == UNREACHABLE {
                dist[next as usize] = next_dist;
                queue.push(next);
            }
        }
    }
}

/// Reusable breadth-first-search buffers: visited marks as stamps (a search costs nothing
/// to reset), parents, and the queue.
///
/// A search that finds a cell leaves its parents behind: [`SearchBuffers::trace_into`] and
/// [`SearchBuffers::first_step`] read the path to it until the next search.
#[derive(Clone, Debug, Default)]
pub(crate) struct SearchBuffers {
    /// Stamp of the current search; a mark equal to it was written by this search.
    stamp: u32,
    /// Per dense cell: the stamp of the last search that reached it.
    seen: Vec<u32>,
    /// Per dense cell: where the last search that reached it came from.
    parent: Vec<u32>,
    queue: Vec<u32>,
}

impl SearchBuffers {
    /// Starts a search over `n_free` cells with an empty queue; returns its stamp.
    fn begin(&mut self, n_free: usize) -> u32 {
        if self.seen.len() != n_free || self.stamp == u32::MAX {
            self.seen = vec![0; n_free];
            self.parent = vec![NO_CELL; n_free];
            self.stamp = 0;
        }
        self.stamp += 1;
        self.queue.clear();
        self.stamp
    }

    /// Moves from `from` to `to` if at most `limit`, else `None`. Cut off at `limit`, so a
    /// short question costs a short search; and since every move changes the row or the
    /// column by one, the grid distance to `to` is a lower bound on the moves left, so the
    /// search answers at once when it exceeds `limit` and never expands a cell from which
    /// `to` lies farther than the moves that remain (the answer is the same).
    pub(crate) fn within(
        &mut self,
        table: &MoveTable,
        from: u32,
        to: u32,
        limit: u32,
    ) -> Option<u32> {
        if from == to {
            return Some(0);
        }
        if limit == 0 {
            return None;
        }
        if table.adjacent(from, to) {
            return Some(1);
        }
        if limit == 1 {
            return None;
        }
        let goal = table.cell(to as usize);
        let apart = |cell: u32| {
            let at = table.cell(cell as usize);
            u32::try_from(at.row.abs_diff(goal.row) + at.col.abs_diff(goal.col)).unwrap_or(u32::MAX)
        };
        if apart(from) > limit {
            return None;
        }
        if let Some(row) = table.row(from) {
            let moves = row[to as usize];
            return (moves != ROW_UNREACHABLE && u32::from(moves) <= limit)
                .then_some(u32::from(moves));
        }
        let stamp = self.begin(table.n_free());
        self.queue.push(from);
        self.seen[from as usize] = stamp;
        let mut level_start = 0;
        for depth in 1..=limit {
            let level_end = self.queue.len();
            if level_start == level_end {
                return None;
            }
            for idx in level_start..level_end {
                let cell = self.queue[idx] as usize;
                for &next in table.neighbours(cell) {
                    if self.seen[next as usize] == stamp {
                        continue;
                    }
                    if next == to {
                        return Some(depth);
                    }
                    self.seen[next as usize] = stamp;
                    // Reached first at `depth`, so no later path through it is shorter.
                    if depth.saturating_add(apart(next)) <= limit {
                        self.queue.push(next);
                    }
                }
            }
            level_start = level_end;
        }
        None
    }

    /// Breadth-first distances from `from` to the cells that `node_of` numbers
    /// (`node_of[cell]` is the cell's entry in `out`, or [`UNREACHABLE`] for a cell that is
    /// none), written into `out` ([`SearchBuffers::scan_levels`]). The search stops at the
    /// end of the level in which it has reached `wanted` of them (`from` counts when it is
    /// one), so distances among cells that lie close together cost a search of their
    /// neighbourhood, not of the whole field. Entries of cells it did not reach are left
    /// as they were.
    pub(crate) fn distances_to_nodes(
        &mut self,
        table: &MoveTable,
        from: u32,
        node_of: &[u32],
        wanted: usize,
        out: &mut [u32],
    ) {
        let mut found = 0;
        if node_of[from as usize] != UNREACHABLE {
            out[node_of[from as usize] as usize] = 0;
            found += 1;
        }
        if found >= wanted {
            return;
        }
        self.scan_levels(table, from, |cell, depth| {
            let node = node_of[cell as usize];
            if node != UNREACHABLE {
                out[node as usize] = depth;
                found += 1;
            }
            found >= wanted
        });
    }

    /// Searches from `from` through cells allowed by `passable` for the nearest cell
    /// (other than `from`) satisfying `goal`; of equally near ones, the first the search
    /// reaches. Returns it; its path is then [`SearchBuffers::trace_into`]'s.
    pub(crate) fn nearest(
        &mut self,
        table: &MoveTable,
        from: u32,
        passable: impl Fn(u32) -> bool,
        goal: impl Fn(u32) -> bool,
    ) -> Option<u32> {
        self.nearest_among(table, from, passable, goal, usize::MAX)
    }

    /// [`SearchBuffers::nearest`], giving up (`None`) once the search has reached
    /// `max_reached` cells without finding one.
    pub(crate) fn nearest_among(
        &mut self,
        table: &MoveTable,
        from: u32,
        passable: impl Fn(u32) -> bool,
        goal: impl Fn(u32) -> bool,
        max_reached: usize,
    ) -> Option<u32> {
        let stamp = self.begin(table.n_free());
        self.queue.push(from);
        self.seen[from as usize] = stamp;
        let mut head = 0;
        while head < self.queue.len() {
            let cell = self.queue[head];
            head += 1;
            for &next in table.neighbours(cell as usize) {
                if self.seen[next as usize] == stamp || !passable(next) {
                    continue;
                }
                self.seen[next as usize] = stamp;
                self.parent[next as usize] = cell;
                if goal(next) {
                    return Some(next);
                }
                self.queue.push(next);
                if self.queue.len() >= max_reached {
                    return None;
                }
            }
        }
        None
    }

    /// Searches from `from` one distance level at a time: `visit` sees each cell, with its
    /// distance, as the search first reaches it, and the search stops at the end of the
    /// first level in which `visit` returned true (or when it has reached every cell).
    /// Every reached cell's path is then [`SearchBuffers::trace_into`]'s.
    pub(crate) fn scan_levels(
        &mut self,
        table: &MoveTable,
        from: u32,
        visit: impl FnMut(u32, u32) -> bool,
    ) {
        self.scan_levels_where(table, from, |_, _| true, visit);
    }

    /// [`SearchBuffers::scan_levels`] through the cells `keep` takes (with their distance)
    /// only: a cell it refuses is neither visited nor searched on from. Where every cell on
    /// some shortest path to a taken cell is taken too, every taken cell is reached by the
    /// same path as without `keep`, in the same order.
    pub(crate) fn scan_levels_where(
        &mut self,
        table: &MoveTable,
        from: u32,
        mut keep: impl FnMut(u32, u32) -> bool,
        mut visit: impl FnMut(u32, u32) -> bool,
    ) {
        let stamp = self.begin(table.n_free());
        self.queue.push(from);
        self.seen[from as usize] = stamp;
        let mut level_start = 0;
        let mut depth = 0;
        let mut found = false;
        while !found && level_start < self.queue.len() {
            depth += 1;
            let level_end = self.queue.len();
            for idx in level_start..level_end {
                let cell = self.queue[idx];
                for &next in table.neighbours(cell as usize) {
                    if self.seen[next as usize] == stamp {
                        continue;
                    }
                    self.seen[next as usize] = stamp;
                    if !keep(next, depth) {
                        continue;
                    }
                    self.parent[next as usize] = cell;
                    self.queue.push(next);
                    found |= visit(next, depth);
                }
            }
            level_start = level_end;
        }
    }

    /// Appends the path the last search took from `from` to `to` (`from` excluded, `to`
    /// included) to `walk`. `to` must be a cell that search reached.
    pub(crate) fn trace_into(&self, from: u32, to: u32, walk: &mut Vec<u32>) {
        let leg_start = walk.len();
        let mut at = to;
        while at != from {
            walk.push(at);
            at = self.parent[at as usize];
        }
        walk[leg_start..].reverse();
    }

    /// The first move of the path the last search took from `from` to `to` (a cell it
    /// reached, other than `from`).
    pub(crate) fn first_step(&self, from: u32, to: u32) -> u32 {
        let mut step = to;
        while self.parent[step as usize] != from {
            step = self.parent[step as usize];
        }
        step
    }

    /// Appends a shortest path from `from` to `to` (`from` excluded) to `walk`.
    ///
    /// `to` must be reachable from `from`: the trace follows the parents the search
    /// left, and an unreached `to` has none of its own.
    pub(crate) fn path_into(&mut self, table: &MoveTable, from: u32, to: u32, walk: &mut Vec<u32>) {
        if from == to {
            return;
        }
        if table.adjacent(from, to) {
            // The search reaches `to` in its first level, from `from`.
            walk.push(to);
            return;
        }
        let found = match (table.row(from), table.row(to)) {
            // Only through cells on shortest paths from `from` to `to`. Each of them is
            // reached first from the same cell as in the full search: every neighbour of
            // such a cell one move nearer `from` is on a shortest path as well, so none of
            // them is left out, and by induction on the distance from `from` the search
            // meets them in the same order.
            (Some(from_row), Some(to_row)) => {
                let moves = u32::from(to_row[from as usize]);
                let on_a_shortest_path = |cell: u32| {
                    u32::from(from_row[cell as usize]) + u32::from(to_row[cell as usize]) == moves
                };
                self.nearest(table, from, on_a_shortest_path, |cell| cell == to)
            }
            _ => self.nearest(table, from, |_| true, |cell| cell == to),
        };
        debug_assert!(found.is_some(), "{to} is unreachable from {from}");
        self.trace_into(from, to, walk);
    }

    /// The path after `from` to the nearest cell satisfying `goal`, through cells allowed
    /// by `passable` (see [`SearchBuffers::nearest`]).
    pub(crate) fn path_to_nearest(
        &mut self,
        table: &MoveTable,
        from: u32,
        passable: impl Fn(u32) -> bool,
        goal: impl Fn(u32) -> bool,
    ) -> Option<Vec<u32>> {
        self.path_to_nearest_among(table, from, passable, goal, usize::MAX)
    }

    /// [`SearchBuffers::path_to_nearest`] within the first `max_reached` cells the search
    /// reaches (see [`SearchBuffers::nearest_among`]).
    pub(crate) fn path_to_nearest_among(
        &mut self,
        table: &MoveTable,
        from: u32,
        passable: impl Fn(u32) -> bool,
        goal: impl Fn(u32) -> bool,
        max_reached: usize,
    ) -> Option<Vec<u32>> {
        let found = self.nearest_among(table, from, passable, goal, max_reached)?;
        let mut path = Vec::new();
        self.trace_into(from, found, &mut path);
        Some(path)
    }

    /// A shortest path from `from` to `to` through passable cells, after `from`; empty
    /// when they are the same, `None` when `to` cannot be reached.
    pub(crate) fn shortest_path(
        &mut self,
        table: &MoveTable,
        from: u32,
        to: u32,
        passable: impl Fn(u32) -> bool,
    ) -> Option<Vec<u32>> {
        if from == to {
            return Some(Vec::new());
        }
        self.path_to_nearest(table, from, passable, |cell| cell == to)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(map: &str) -> MoveTable {
        MoveTable::new(&Grid::parse(map).unwrap())
    }

    #[test]
    fn feasible_moves_skip_obstacles_and_borders() {
        let table = table("..#\n...\n");
        let moves = |dense: usize| -> Vec<Cell> {
            (0..table.n_moves(dense))
                .map(|slot| table.cell(table.target(dense, slot)))
                .collect()
        };
        // Dense order is row-major over free cells: [0,0], [0,1], [1,0], [1,1], [1,2].
        assert_eq!(moves(0), vec![Cell::new(1, 0), Cell::new(0, 1)]);
        assert_eq!(moves(1), vec![Cell::new(1, 1), Cell::new(0, 0)]);
        assert_eq!(moves(4), vec![Cell::new(1, 1)]);
        assert_eq!(table.dense_of(2), None);
        assert_eq!(table.neighbours(4), &[3]);
        assert!(table.adjacent(0, 2) && !table.adjacent(0, 3));
    }

    #[test]
    fn distances_take_the_nearest_source() {
        // Dense cells: row 0 is 0..=3, [1, 2] is 4, row 2 is 5..=8.
        let table = table("....\n##.#\n....\n");
        assert_eq!(distances(&table, &[0])[5], 6);
        assert_eq!(distances(&table, &[0, 8]), vec![0, 1, 2, 3, 2, 3, 2, 1, 0]);
        let split = MoveTable::new(&Grid::parse("..#..\n").unwrap());
        assert_eq!(
            distances(&split, &[0]),
            vec![0, 1, UNREACHABLE, UNREACHABLE]
        );
    }

    #[test]
    fn within_answers_as_the_full_search_does_for_every_limit() {
        // Fields with walls and blobs, where the grid distance often undercuts the moves;
        // with distance rows and without (the bounded search).
        let mut search = SearchBuffers::default();
        for seed in 0..4 {
            let grid = crate::plan::generate::random_field(18, 23, 0.3, seed);
            for table in [MoveTable::new(&grid), MoveTable::new(&grid).without_rows()] {
                let n = table.n_free() as u32;
                for from in (0..n).step_by(7) {
                    let dist = distances(&table, &[from]);
                    for to in (0..n).step_by(5) {
                        let d = dist[to as usize];
                        for limit in [0, 1, 2, d.saturating_sub(1), d, d + 1, d + 9, u32::MAX] {
                            let expected = (d <= limit).then_some(d);
                            assert_eq!(
                                search.within(&table, from, to, limit),
                                expected,
                                "seed {seed}, {from} to {to} within {limit}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn paths_on_shortest_paths_alone_are_the_full_search_paths() {
        // The search that only walks cells on shortest paths (with distance rows) takes the
        // path the full search takes, on fields with walls and blobs and many ties; the
        // distance rows also answer on a field split in two.
        let (mut with_rows, mut full) = (SearchBuffers::default(), SearchBuffers::default());
        for seed in 0..4 {
            let grid = crate::plan::generate::random_field(21, 17, 0.25, seed);
            let table = MoveTable::new(&grid);
            let plain = MoveTable::new(&grid).without_rows();
            let n = table.n_free() as u32;
            for from in (0..n).step_by(3) {
                for to in (0..n).step_by(4) {
                    let (mut a, mut b) = (vec![from], vec![from]);
                    with_rows.path_into(&table, from, to, &mut a);
                    full.path_into(&plain, from, to, &mut b);
                    assert_eq!(a, b, "seed {seed}, {from} to {to}");
                    let moves = distances(&table, &[from])[to as usize];
                    assert_eq!(a.len() as u32 - 1, moves, "seed {seed}, {from} to {to}");
                }
            }
        }
        let split = MoveTable::new(&Grid::parse("..#..\n").unwrap());
        assert_eq!(
            SearchBuffers::default().within(&split, 0, 3, u32::MAX),
            None
        );
    }

    #[test]
    fn paths_go_up_down_left_right_first() {
        // From the top-left corner of an open 3 x 3, the search goes down before right, so
        // the path to the far corner runs down the left side.
        let table = table("...\n...\n...\n");
        let mut search = SearchBuffers::default();
        let mut walk = Vec::new();
        search.path_into(&table, 0, 8, &mut walk);
        assert_eq!(walk, vec![3, 6, 7, 8]);
        assert_eq!(search.within(&table, 0, 8, 4), Some(4));
        assert_eq!(search.within(&table, 0, 8, 3), None);
        assert_eq!(
            search.shortest_path(&table, 4, 4, |_| true),
            Some(Vec::new())
        );
        // Around a wall of impassable cells.
        let around = search.shortest_path(&table, 0, 6, |cell| cell != 3);
        assert_eq!(around, Some(vec![1, 4, 7, 6]));
        assert_eq!(
            search.shortest_path(&table, 0, 8, |cell| cell != 1 && cell != 3),
            None
        );
        // The nearest goal of equally near ones is the first reached.
        // From the centre, the corners are the nearest even cells; the search reaches
        // the top-left one first, through the cell above the centre.
        assert_eq!(
            search.nearest(&table, 4, |_| true, |cell| cell % 2 == 0),
            Some(0)
        );
        assert_eq!(search.first_step(4, 0), 1);
    }

    #[test]
    fn level_scans_stop_after_the_first_level_with_a_find() {
        let table = table("....\n");
        let mut search = SearchBuffers::default();
        let mut seen = Vec::new();
        search.scan_levels(&table, 1, |cell, _| {
            seen.push(cell);
            cell == 0
        });
        // Level 1 holds 0 and 2; the scan finishes it and stops before 3.
        assert_eq!(seen, vec![0, 2]);
    }

    #[test]
    fn distances_to_nodes_are_the_full_searches_and_stop_once_all_are_reached() {
        // A ring of cells round a wall, and a tail below it.
        let table = table("...\n.#.\n...\n#..\n");
        let full = distances(&table, &[0]);
        let mut search = SearchBuffers::default();
        let nodes = [1u32, 5, 7];
        let mut node_of = vec![UNREACHABLE; table.n_free()];
        for (k, &cell) in nodes.iter().enumerate() {
            node_of[cell as usize] = k as u32;
        }
        let mut out = vec![u32::MAX - 1; nodes.len()];
        search.distances_to_nodes(&table, 0, &node_of, nodes.len(), &mut out);
        let expected: Vec<u32> = nodes.iter().map(|&c| full[c as usize]).collect();
        assert_eq!(out, expected);
        // Wanting one node, the search stops at the nearest and leaves the rest alone.
        let mut out = vec![u32::MAX - 1; nodes.len()];
        search.distances_to_nodes(&table, 0, &node_of, 1, &mut out);
        assert_eq!(out, vec![1, u32::MAX - 1, u32::MAX - 1]);
        // A source that is a node counts itself, at distance 0.
        let mut out = vec![u32::MAX - 1; nodes.len()];
        search.distances_to_nodes(&table, 5, &node_of, 1, &mut out);
        assert_eq!(out[1], 0);
    }
}
