//! Random fields for experiments and tests: obstacles in blobs and walls, every free cell
//! connected, deterministic from a seed. No I/O here.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
}
