//! Random fields for experiments and tests: obstacles in blobs and walls, every free cell
//! connected, deterministic from a seed. No I/O here.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::model::graph::{MoveTable, UNREACHABLE, distances};
use super::model::mission::default_starts;
use super::model::{Cell, Grid};

/// A `height` x `width` field with about `obstacle_share` of its cells blocked (clamped to
/// [0, 0.6]) by rectangular blobs and straight walls with gaps; cells cut off from the
/// largest free region become obstacles too, so every free cell is reachable.
pub fn random_field(height: usize, width: usize, obstacle_share: f64, seed: u64) -> Grid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n_cells = height * width;
    let target = (n_cells as f64 * obstacle_share.clamp(0.0, 0.6)) as usize;
    let mut free = vec![true; n_cells];
    let mut blocked = 0;
    let side = height.min(width).max(1);
    let mut attempts = 0;
    while blocked < target && attempts < 10 * n_cells {
        attempts += 1;
        if rng.random_bool(0.6) {
            // A blob: a small rectangle.
            let blob_h = rng.random_range(1..=(side / 8).max(1));
            let blob_w = rng.random_range(1..=(side / 8).max(1));
            let top = rng.random_range(0..height);
            let left = rng.random_range(0..width);
            for row in top..(top + blob_h).min(height) {
                for col in left..(left + blob_w).min(width) {
                    blocked += usize::from(std::mem::replace(&mut free[row * width + col], false));
                }
            }
        } else {
            // A wall with a gap, so it rarely seals a region off.
            let length = rng.random_range(2..=(side / 2).max(2));
            let gap = rng.random_range(0..length);
            let horizontal = rng.random_bool(0.5);
            let (row0, col0) = (rng.random_range(0..height), rng.random_range(0..width));
            for step in 0..length {
                if step == gap {
                    continue;
                }
                let (row, col) = if horizontal {
                    (row0, col0 + step)
                } else {
                    (row0 + step, col0)
                };
                if row < height && col < width {
                    blocked += usize::from(std::mem::replace(&mut free[row * width + col], false));
                }
            }
        }
    }
    if !free.iter().any(|&f| f) {
        free[0] = true;
    }
    keep_largest_region(height, width, &mut free);
    Grid::from_mask(height, width, free).expect("a field has a free cell and a valid size")
}

/// A `height` x `width` maze: a perfect maze (one path between any two corridor cells,
/// by a randomised depth-first search) of corridors `corridor` cells wide between walls
/// as thick, with about `loops` of the walls between neighbouring corridor cells knocked
/// out afterwards for loops. The maze is laid out on cells of `corridor` x `corridor`;
/// rows and columns left over at the bottom and right are blocked.
pub fn maze_field(height: usize, width: usize, corridor: usize, loops: f64, seed: u64) -> Grid {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let corridor = corridor.max(1);
    // The coarse maze: rooms at even (row, column), walls between them at odd ones.
    let (coarse_h, coarse_w) = ((height / corridor).max(1), (width / corridor).max(1));
    let (rooms_h, rooms_w) = (coarse_h.div_ceil(2), coarse_w.div_ceil(2));
    let mut open = vec![false; coarse_h * coarse_w];
    let mut seen = vec![false; rooms_h * rooms_w];
    let mut stack = vec![(0usize, 0usize)];
    seen[0] = true;
    open[0] = true;
    while let Some(&(row, col)) = stack.last() {
        let mut next = Vec::with_capacity(4);
        if row > 0 {
            next.push((row - 1, col));
        }
        if row + 1 < rooms_h {
            next.push((row + 1, col));
        }
        if col > 0 {
            next.push((row, col - 1));
        }
        if col + 1 < rooms_w {
            next.push((row, col + 1));
        }
        next.retain(|&(r, c)| !seen[r * rooms_w + c]);
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (r, c) = next[rng.random_range(0..next.len())];
        seen[r * rooms_w + c] = true;
        open[(2 * r) * coarse_w + 2 * c] = true;
        open[(row + r) * coarse_w + (col + c)] = true;
        stack.push((r, c));
    }
    // Loops: walls between two rooms (odd in one coordinate, even in the other).
    for row in 0..coarse_h {
        for col in 0..coarse_w {
            if (row + col) % 2 == 1 && !open[row * coarse_w + col] && rng.random_bool(loops) {
                open[row * coarse_w + col] = true;
            }
        }
    }
    let mut free = vec![false; height * width];
    for row in 0..(coarse_h * corridor).min(height) {
        for col in 0..(coarse_w * corridor).min(width) {
            free[row * width + col] = open[(row / corridor) * coarse_w + col / corridor];
        }
    }
    keep_largest_region(height, width, &mut free);
    Grid::from_mask(height, width, free).expect("a maze has a free cell and a valid size")
}

/// Turns every free cell outside the largest 4-connected free region into an obstacle.
fn keep_largest_region(height: usize, width: usize, free: &mut [bool]) {
    let mut region = vec![usize::MAX; free.len()];
    let mut sizes = Vec::new();
    for seed in 0..free.len() {
        if !free[seed] || region[seed] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        let mut stack = vec![seed];
        region[seed] = id;
        let mut size = 0;
        while let Some(idx) = stack.pop() {
            size += 1;
            let (row, col) = (idx / width, idx % width);
            let mut visit = |r: usize, c: usize| {
                let next = r * width + c;
                if free[next] && region[next] == usize::MAX {
                    region[next] = id;
                    stack.push(next);
                }
            };
            if row > 0 {
                visit(row - 1, col);
            }
            if row + 1 < height {
                visit(row + 1, col);
            }
            if col > 0 {
                visit(row, col - 1);
            }
            if col + 1 < width {
                visit(row, col + 1);
            }
        }
        sizes.push(size);
    }
    let largest = (0..sizes.len()).max_by_key(|&id| (sizes[id], std::cmp::Reverse(id)));
    for (idx, slot) in free.iter_mut().enumerate() {
        *slot = *slot && Some(region[idx]) == largest;
    }
}

/// Starts for `n_uavs` UAVs on any field: the default start positions of the bare
/// rectangle, each moved to the nearest free cell not yet taken.
pub fn spread_starts(grid: &Grid, n_uavs: usize) -> Vec<Cell> {
    let open = Grid::from_mask(
        grid.height(),
        grid.width(),
        vec![true; grid.height() * grid.width()],
    )
    .expect("a bare rectangle is a valid grid");
    let wanted =
        default_starts(&open, n_uavs.min(grid.height() * grid.width())).unwrap_or_default();
    let mut taken: Vec<Cell> = Vec::with_capacity(n_uavs);
    for cell in wanted {
        let best = grid
            .free_cells()
            .filter(|c| !taken.contains(c))
            .min_by_key(|c| (c.manhattan(cell), *c));
        if let Some(best) = best {
            taken.push(best);
        }
    }
    taken
}

/// Launch-pad starts for `n_uavs` UAVs: the free cell nearest `anchor` (Manhattan, ties by
/// row then column) and the free cells nearest it by flight (breadth-first over the free
/// cells, ties by row then column), so the swarm starts together on one pad. Fewer cells
/// when the pad's region holds fewer.
pub fn pad_starts(grid: &Grid, n_uavs: usize, anchor: Cell) -> Vec<Cell> {
    let Some(centre) = grid.free_cells().min_by_key(|c| (c.manhattan(anchor), *c)) else {
        return Vec::new();
    };
    let table = MoveTable::new(grid);
    let centre = table
        .dense_of(grid.index(centre))
        .expect("a free cell is in the table") as u32;
    let from_centre = distances(&table, &[centre]);
    let mut reached: Vec<(u32, Cell)> = (0..table.n_free())
        .filter(|&dense| from_centre[dense] != UNREACHABLE)
        .map(|dense| (from_centre[dense], table.cell(dense)))
        .collect();
    reached.sort_unstable();
    reached
        .into_iter()
        .take(n_uavs)
        .map(|(_, cell)| cell)
        .collect()
}

/// The middle of a grid's top border, the anchor of [`pad_starts`] in experiments.
pub fn top_middle(grid: &Grid) -> Cell {
    Cell::new(0, grid.width() / 2)
}

/// A plus: four arms of `arm` free cells round a free centre at (`arm`, `arm`), the rest
/// blocked. For tests of dead ends.
#[cfg(test)]
pub(crate) fn plus(arm: usize) -> Grid {
    let side = 2 * arm + 1;
    let free = (0..side * side)
        .map(|idx| idx / side == arm || idx % side == arm)
        .collect();
    Grid::from_mask(side, side, free).expect("a plus is connected")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Mission;

    #[test]
    fn fields_are_connected_deterministic_and_near_their_share() {
        for seed in 0..5 {
            let grid = random_field(32, 32, 0.2, seed);
            assert_eq!(grid, random_field(32, 32, 0.2, seed));
            let share = 1.0 - grid.n_free() as f64 / 1024.0;
            assert!((0.15..0.45).contains(&share), "seed {seed}: {share}");
            let starts = spread_starts(&grid, 8);
            assert_eq!(starts.len(), 8);
            Mission::new(grid, 8, &starts).unwrap();
        }
    }

    #[test]
    fn mazes_are_connected_deterministic_and_mostly_corridors() {
        for seed in 0..4 {
            let grid = maze_field(30, 30, 2, 0.1, seed);
            assert_eq!(grid, maze_field(30, 30, 2, 0.1, seed));
            // Rooms (a quarter of the coarse cells) and the passages of a spanning tree of
            // them, plus a few loops: well over a third of the cells.
            let share = grid.n_free() as f64 / 900.0;
            assert!((0.4..0.7).contains(&share), "seed {seed}: {share}");
            // Every free cell lies in an aligned 2 x 2 block of free cells.
            for cell in grid.free_cells() {
                let (r, c) = (cell.row / 2 * 2, cell.col / 2 * 2);
                for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    assert!(grid.is_free(Cell::new(r + dr, c + dc)), "{cell:?}");
                }
            }
            let table = MoveTable::new(&grid);
            assert!(distances(&table, &[0]).iter().all(|&d| d != UNREACHABLE));
            let starts = spread_starts(&grid, 8);
            Mission::new(grid, 8, &starts).unwrap();
        }
        assert_ne!(maze_field(30, 30, 2, 0.1, 0), maze_field(30, 30, 2, 0.1, 1));
    }

    #[test]
    fn pad_starts_are_the_free_cells_nearest_the_pad_by_flight() {
        // The cell under the anchor is blocked: the pad is the nearest free cell, and the
        // wall sends the search around it, not through it.
        let grid = Grid::parse("..#..\n..#..\n.....\n").unwrap();
        let pad = pad_starts(&grid, 4, Cell::new(0, 2));
        let cells = |list: &[(usize, usize)]| {
            list.iter()
                .map(|&(r, c)| Cell::new(r, c))
                .collect::<Vec<_>>()
        };
        assert_eq!(pad, cells(&[(0, 1), (0, 0), (1, 1), (1, 0)]));
        // Every UAV of a random field gets its own free cell, all in one patch.
        let grid = random_field(32, 32, 0.2, 4);
        let pad = pad_starts(&grid, 16, top_middle(&grid));
        assert_eq!(pad.len(), 16);
        assert!(Mission::new(grid.clone(), 16, &pad).is_ok());
        // No cell outside the pad is nearer its centre than a cell of the pad.
        let table = MoveTable::new(&grid);
        let dense = |c: Cell| table.dense_of(grid.index(c)).unwrap();
        let from_centre = distances(&table, &[dense(pad[0]) as u32]);
        let farthest = pad.iter().map(|&c| from_centre[dense(c)]).max().unwrap();
        assert!(farthest <= 8, "{pad:?}");
        assert!(
            grid.free_cells()
                .filter(|c| !pad.contains(c))
                .all(|c| from_centre[dense(c)] >= farthest)
        );
        assert_eq!(pad, pad_starts(&grid, 16, top_middle(&grid)));
    }
}
