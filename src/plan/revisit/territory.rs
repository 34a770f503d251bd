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
