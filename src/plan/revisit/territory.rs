//! Territories for the revisit and greedy planners: a territory assigns every free cell
//! to one UAV, either grown from the starts by a balanced breadth-first search or assigned
//! to the nearest start under capacities.
//!
//! Territories only: the routes over them are `route`'s. No I/O here.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::plan::model::MoveTable;

const NOBODY: u32 = u32::MAX;

/// The next cell (or node) a territory growing over `frontier` claims: the first one no
/// territory has yet (`label` says `u32::MAX`), dropping claimed ones on the way; with
/// `rng`, first a look a random number (0 to 2) of entries ahead. `None` when the frontier
/// runs out.
pub(super) fn claim(
    frontier: &mut VecDeque<u32>,
    label: &[u32],
    rng: Option<&mut ChaCha8Rng>,
) -> Option<u32> {
    let look_ahead = match rng {
        Some(rng) if frontier.len() > 1 => rng.random_range(0..frontier.len().min(3)),
        _ => 0,
    };
    if look_ahead > 0 && label[frontier[look_ahead] as usize] == NOBODY {
        return frontier.remove(look_ahead);
    }
    while let Some(cell) = frontier.pop_front() {
        if label[cell as usize] == NOBODY {
            return Some(cell);
        }
    }
    None
}

/// Territories grown from the starts by a balanced breadth-first search: the UAV with the
/// least weighted work so far (cells times period times weight) claims the next cell of its
/// frontier. With `rng`, each claim looks a random number of frontier cells ahead, for
/// varied territories.
pub(super) fn grow(
    table: &MoveTable,
    starts: &[u32],
    periods: &[u32],
    weights: &[f64],
    mut rng: Option<&mut ChaCha8Rng>,
) -> Vec<u32> {
    let work = |uav: usize, size: u64| -> u64 {
        (size as f64 * f64::from(periods[uav]) * weights[uav] * 1024.0) as u64
    };
    let n_free = table.n_free();
    let mut label = vec![NOBODY; n_free];
    let mut frontiers: Vec<VecDeque<u32>> = vec![Default::default(); starts.len()];
    let mut sizes = vec![0u64; starts.len()];
    let mut heap = BinaryHeap::new();
    for (uav, &start) in starts.iter().enumerate() {
        label[start as usize] = uav as u32;
        sizes[uav] = 1;
        push_neighbours(table, start, &label, &mut frontiers[uav]);
        heap.push(Reverse((work(uav, 1), uav)));
    }
    while let Some(Reverse((_, uav))) = heap.pop() {
        let Some(cell) = claim(&mut frontiers[uav], &label, rng.as_deref_mut()) else {
            continue;
        };
        label[cell as usize] = uav as u32;
        sizes[uav] += 1;
        push_neighbours(table, cell, &label, &mut frontiers[uav]);
        heap.push(Reverse((work(uav, sizes[uav]), uav)));
    }
    label
}

fn push_neighbours(table: &MoveTable, cell: u32, label: &[u32], frontier: &mut VecDeque<u32>) {
    for &next in table.neighbours(cell as usize) {
        if label[next as usize] == NOBODY {
            frontier.push_back(next);
        }
    }
}

/// Territories by capacitated nearest-start assignment: (UAV, cell) pairs are taken in
/// order of travel time (distance x period) and a cell goes to the first UAV that still has
/// room under its capacity. Unlike a plain nearest-start (Voronoi) partition this splits a
/// region behind a bottleneck between UAVs; cells left over when capacities run out go to
/// the nearest UAV.
pub(super) fn assign(distances: &[Vec<u32>], periods: &[u32], capacities: &[usize]) -> Vec<u32> {
    let n_free = distances.first().map_or(0, Vec::len);
    let mut pairs: Vec<(u64, u32, u32)> = Vec::with_capacity(n_free * distances.len());
    for (uav, dist) in distances.iter().enumerate() {
        for (cell, &d) in dist.iter().enumerate() {
            if d != u32::MAX {
                pairs.push((
                    u64::from(d) * u64::from(periods[uav]),
                    cell as u32,
                    uav as u32,
                ));
            }
        }
    }
    pairs.sort_unstable();
    let mut label = vec![NOBODY; n_free];
    let mut sizes = vec![0usize; distances.len()];
    for &(_, cell, uav) in &pairs {
        if label[cell as usize] == NOBODY && sizes[uav as usize] < capacities[uav as usize] {
            label[cell as usize] = uav;
            sizes[uav as usize] += 1;
        }
    }
    for &(_, cell, uav) in &pairs {
        if label[cell as usize] == NOBODY {
            label[cell as usize] = uav;
        }
    }
    label
}

/// Weight of the straight-line distance in the power partition's measure (the rest is
/// the flight distance). Flight distances alone tie everywhere between neighbouring starts
/// and give a pocket behind one gap whole to one UAV; the straight line splits both.
const STRAIGHT_SHARE: f64 = 0.5;

/// Territories as an additively weighted nearest-start (power) partition: a cell goes to
/// the UAV with the least measure to it, times its period, less its `offsets` entry (ties
/// to the lower UAV); the measure blends the flight distance (`distances`) with the
/// straight-line one (`STRAIGHT_SHARE`). Raising an offset grows that territory, so
/// offsets balance the territories smoothly where capacities (`assign`) hand the last
/// cells to whichever UAV has room, however far. Starts stay with their UAVs; cells no UAV
/// reaches keep no owner (the mission rules them out).
pub(super) fn power(
    table: &MoveTable,
    distances: &[Vec<u32>],
    periods: &[u32],
    offsets: &[f64],
    starts: &[u32],
) -> Vec<u32> {
    let n_free = distances.first().map_or(0, Vec::len);
    let mut label = vec![NOBODY; n_free];
    let mut best = vec![f64::INFINITY; n_free];
    for (uav, dist) in distances.iter().enumerate() {
        let period = f64::from(periods[uav]);
        let home = table.cell(starts[uav] as usize);
        for (cell, &d) in dist.iter().enumerate() {
            if d == u32::MAX {
                continue;
            }
            let here = table.cell(cell);
            let straight =
                (home.row.abs_diff(here.row) as f64).hypot(home.col.abs_diff(here.col) as f64);
            let measure = f64::from(d) * (1.0 - STRAIGHT_SHARE) + straight * STRAIGHT_SHARE;
            let score = measure * period - offsets[uav];
            if score < best[cell] {
                best[cell] = score;
                label[cell] = uav as u32;
            }
        }
    }
    for (uav, &start) in starts.iter().enumerate() {
        label[start as usize] = uav as u32;
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Grid;
    use crate::plan::model::graph::distances;

    fn setting(map: &str, starts: &[(usize, usize)]) -> (MoveTable, Vec<u32>, Vec<Vec<u32>>) {
        let grid = Grid::parse(map).unwrap();
        let table = MoveTable::new(&grid);
        let starts: Vec<u32> = starts
            .iter()
            .map(|&(row, col)| {
                let index = grid.index(crate::plan::model::Cell::new(row, col));
                table.dense_of(index).unwrap() as u32
            })
            .collect();
        let dist = starts.iter().map(|&s| distances(&table, &[s])).collect();
        (table, starts, dist)
    }

    fn sizes(labels: &[u32], n_uavs: usize) -> Vec<usize> {
        (0..n_uavs as u32)
            .map(|uav| labels.iter().filter(|&&l| l == uav).count())
            .collect()
    }

    #[test]
    fn the_power_partition_gives_every_cell_an_owner_and_grows_with_an_offset() {
        let map = "........\n..##....\n..#..##.\n........\n.###.#..\n........\n";
        let (table, starts, dist) = setting(map, &[(0, 0), (0, 1), (5, 7), (3, 4)]);
        let periods = [1, 1, 2, 1];
        let mut offsets = vec![0.0; starts.len()];
        let mut previous = power(&table, &dist, &periods, &offsets, &starts);
        for (uav, &start) in starts.iter().enumerate() {
            assert_eq!(previous[start as usize], uav as u32);
        }
        assert!(previous.iter().all(|&l| (l as usize) < starts.len()));
        // Raising UAV 1's offset step by step never takes a cell from it, and at last it
        // holds all but the other starts.
        for _ in 0..40 {
            offsets[1] += 0.5;
            let labels = power(&table, &dist, &periods, &offsets, &starts);
            for cell in 0..labels.len() {
                if previous[cell] == 1 {
                    assert_eq!(labels[cell], 1, "cell {cell} left UAV 1");
                }
            }
            previous = labels;
        }
        assert_eq!(sizes(&previous, 4)[1], table.n_free() - 3);
    }

    #[test]
    fn offsets_share_a_field_finely_between_neighbouring_starts() {
        // A corner start and its neighbour on an open field: flight distances differ by
        // one almost everywhere, so by flight alone an offset gives the corner UAV either
        // its column or the whole field; with the straight line it can get any share.
        let map = "..........\n".repeat(10);
        let (table, starts, dist) = setting(&map, &[(0, 0), (0, 1)]);
        let mut shares = Vec::new();
        for step in 0..=30 {
            let offsets = [f64::from(step) * 0.05, 0.0];
            shares.push(sizes(&power(&table, &dist, &[1, 1], &offsets, &starts), 2)[0]);
        }
        assert_eq!(shares[0], 10);
        assert!(shares.windows(2).all(|w| w[0] <= w[1]));
        shares.dedup();
        assert!(shares.len() > 8, "{shares:?}");
        assert!(shares.iter().any(|s| (40..=60).contains(s)), "{shares:?}");
    }
}
