//! The free-cell graph: free cells numbered densely, row-major, and each one's moves.
//!
//! No I/O here.

use super::grid::Cell;
use super::mission::Mission;

/// Marks a cell with no entry in the dense index (an obstacle).
const NO_CELL: u32 = u32::MAX;

/// The feasible moves of every free cell, precomputed once per mission.
///
/// Free cells are numbered densely (`0..n_free`, row-major); a gene is an index into the
/// cell's list of moves, in the order up, down, left, right.
#[derive(Clone, Debug)]
pub struct MoveTable {
    /// Dense index of each free cell's neighbours; only the first `n_moves[c]` are valid.
    moves: Vec<[u32; 4]>,
    n_moves: Vec<u8>,
    /// Dense index to cell.
    cells: Vec<Cell>,
    /// Row-major grid index to dense index, or `NO_CELL`.
    dense: Vec<u32>,
}

impl MoveTable {
    pub fn new(mission: &Mission) -> MoveTable {
        let grid = mission.grid();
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
        MoveTable {
            moves,
            n_moves,
            cells,
            dense,
        }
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

    /// Target of move `gene` from a dense cell.
    #[inline]
    pub fn target(&self, dense_cell: usize, gene: u8) -> usize {
        debug_assert!(gene < self.n_moves[dense_cell]);
        self.moves[dense_cell][gene as usize] as usize
    }

    /// The cell of a dense index.
    #[inline]
    pub fn cell(&self, dense_cell: usize) -> Cell {
        self.cells[dense_cell]
    }

    /// The dense index of a free cell, given its row-major grid index.
    #[inline]
    pub fn dense_of(&self, grid_index: usize) -> Option<usize> {
        match self.dense[grid_index] {
            NO_CELL => None,
            idx => Some(idx as usize),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Grid;

    #[test]
    fn feasible_moves_skip_obstacles_and_borders() {
        let mission = Mission::new(Grid::parse("..#\n...\n").unwrap(), 1, &[]).unwrap();
        let table = MoveTable::new(&mission);
        let moves = |dense: usize| -> Vec<Cell> {
            (0..table.n_moves(dense))
                .map(|g| table.cell(table.target(dense, g)))
                .collect()
        };
        // Dense order is row-major over free cells: [0,0], [0,1], [1,0], [1,1], [1,2].
        assert_eq!(moves(0), vec![Cell::new(1, 0), Cell::new(0, 1)]);
        assert_eq!(moves(1), vec![Cell::new(1, 1), Cell::new(0, 0)]);
        assert_eq!(moves(4), vec![Cell::new(1, 1)]);
        assert_eq!(table.dense_of(2), None);
    }
}
