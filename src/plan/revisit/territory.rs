//! Territories and coverage routes for the revisit and greedy planners.
//!
//! A territory assigns every free cell to one UAV; a UAV's route visits every cell of its
//! territory from its start, flying over any free cell (revisits allowed). Routes are
//! built greedily (nearest uncovered cell first, ties to the cell with the fewest
//! uncovered neighbours, Warnsdorff's rule) and improved by 2-opt on small territories.
//! No I/O here.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::route::Distances;
use crate::plan::model::MoveTable;

const NOBODY: u32 = u32::MAX;

/// Territories grown from the starts by a balanced breadth-first search: the UAV with the
/// least weighted work so far (cells times period times weight) claims the next cell of its
/// frontier. With `rng`, each claim looks a random number of frontier cells ahead, for
/// varied territories.
pub fn grow(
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
    let mut frontiers: Vec<std::collections::VecDeque<u32>> =
        vec![Default::default(); starts.len()];
    let mut sizes = vec![0u64; starts.len()];
    let mut heap = BinaryHeap::new();
    for (uav, &start) in starts.iter().enumerate() {
        label[start as usize] = uav as u32;
        sizes[uav] = 1;
        push_neighbours(table, start, &label, &mut frontiers[uav]);
        heap.push(Reverse((work(uav, 1), uav)));
    }
    while let Some(Reverse((_, uav))) = heap.pop() {
        let frontier = &mut frontiers[uav];
        let look_ahead = match rng.as_deref_mut() {
            Some(rng) if frontier.len() > 1 => rng.random_range(0..frontier.len().min(3)),
            _ => 0,
        };
        let mut claimed = None;
        if look_ahead > 0 && label[frontier[look_ahead] as usize] == NOBODY {
            claimed = frontier.remove(look_ahead);
        }
        while claimed.is_none() {
            match frontier.pop_front() {
                Some(cell) if label[cell as usize] == NOBODY => claimed = Some(cell),
                Some(_) => {}
                None => break,
            }
        }
        let Some(cell) = claimed else { continue };
        label[cell as usize] = uav as u32;
        sizes[uav] += 1;
        push_neighbours(table, cell, &label, &mut frontiers[uav]);
        heap.push(Reverse((work(uav, sizes[uav]), uav)));
    }
    label
}

fn push_neighbours(
    table: &MoveTable,
    cell: u32,
    label: &[u32],
    frontier: &mut std::collections::VecDeque<u32>,
) {
    for gene in 0..table.n_moves(cell as usize) {
        let next = table.target(cell as usize, gene) as u32;
        if label[next as usize] == NOBODY {
            frontier.push_back(next);
        }
    }
}

/// Breadth-first distances from one dense cell to every dense cell (`u32::MAX` where
/// unreachable).
pub fn distances_from(table: &MoveTable, from: u32) -> Vec<u32> {
    let mut dist = vec![u32::MAX; table.n_free()];
    let mut queue = std::collections::VecDeque::from([from]);
    dist[from as usize] = 0;
    while let Some(cell) = queue.pop_front() {
        for gene in 0..table.n_moves(cell as usize) {
            let next = table.target(cell as usize, gene);
            if dist[next] == u32::MAX {
                dist[next] = dist[cell as usize] + 1;
                queue.push_back(next as u32);
            }
        }
    }
    dist
}

/// Territories by capacitated nearest-start assignment: (UAV, cell) pairs are taken in
/// order of travel time (distance x period) and a cell goes to the first UAV that still has
/// room under its capacity. Unlike a plain nearest-start (Voronoi) partition this splits a
/// region behind a bottleneck between UAVs; cells left over when capacities run out go to
/// the nearest UAV.
pub fn assign(distances: &[Vec<u32>], periods: &[u32], capacities: &[usize]) -> Vec<u32> {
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

/// A greedy coverage route from `start` over the cells with `target[c]` set (cleared as
/// they are covered): the path after the start, consecutive cells adjacent.
pub fn greedy_route(
    table: &MoveTable,
    start: u32,
    target: &mut [bool],
    search: &mut Distances,
    mut rng: Option<&mut ChaCha8Rng>,
) -> Vec<u32> {
    let n_free = table.n_free();
    let mut remaining = target.iter().filter(|&&t| t).count();
    if target[start as usize] {
        target[start as usize] = false;
        remaining -= 1;
    }
    let mut route = Vec::new();
    let mut here = start;
    while remaining > 0 {
        // Level-by-level search; among the nearest targets pick the fewest onward targets.
        let stamp = search.begin(n_free);
        search.queue.push(here);
        search.seen[here as usize] = stamp;
        let mut level_start = 0;
        let mut best: Option<(u32, (usize, u64))> = None;
        while best.is_none() && level_start < search.queue.len() {
            let level_end = search.queue.len();
            for idx in level_start..level_end {
                let cell = search.queue[idx];
                for gene in 0..table.n_moves(cell as usize) {
                    let next = table.target(cell as usize, gene) as u32;
                    if search.seen[next as usize] == stamp {
                        continue;
                    }
                    search.seen[next as usize] = stamp;
                    search.parent[next as usize] = cell;
                    search.queue.push(next);
                    if target[next as usize] {
                        let onward = (0..table.n_moves(next as usize))
                            .filter(|&g| target[table.target(next as usize, g)])
                            .count();
                        let jitter = rng.as_deref_mut().map_or(0, |rng| rng.random::<u64>());
                        let score = (onward, jitter);
                        if best.is_none_or(|(_, s)| score < s) {
                            best = Some((next, score));
                        }
                    }
                }
            }
            level_start = level_end;
        }
        let Some((goal, _)) = best else { break };
        let leg_start = route.len();
        let mut at = goal;
        while at != here {
            route.push(at);
            at = search.parent[at as usize];
        }
        route[leg_start..].reverse();
        for &cell in &route[leg_start..] {
            if std::mem::take(&mut target[cell as usize]) {
                remaining -= 1;
            }
        }
        here = goal;
    }
    route
}

/// The most targets a route's 2-opt improves (it keeps a distance matrix of their square).
pub const MAX_TWO_OPT: usize = 700;

/// Improves a route by 2-opt over the order in which it first reaches its cells, with
/// shortest-path distances (and the flight back to `start` when `closed`). Returns the new
/// route when it is shorter, walking shortest paths between consecutive cells.
pub fn two_opt(table: &MoveTable, start: u32, route: &[u32], closed: bool) -> Option<Vec<u32>> {
    let n_free = table.n_free();
    let nodes = super::route::first_visits(n_free, start, route);
    let n = nodes.len();
    if !(4..=MAX_TWO_OPT + 1).contains(&n) {
        return None;
    }
    let mut index_of = vec![u32::MAX; n_free];
    for (idx, &cell) in nodes.iter().enumerate() {
        index_of[cell as usize] = idx as u32;
    }
    // dist[a * n + b]: moves between node a and node b.
    let mut dist = vec![u32::MAX; n * n];
    let mut level = vec![u32::MAX; n_free];
    let mut queue = Vec::with_capacity(n_free);
    for (a, &from) in nodes.iter().enumerate() {
        level.fill(u32::MAX);
        level[from as usize] = 0;
        queue.clear();
        queue.push(from);
        let mut head = 0;
        while head < queue.len() {
            let cell = queue[head];
            head += 1;
            let node = index_of[cell as usize];
            if node != u32::MAX {
                dist[a * n + node as usize] = level[cell as usize];
            }
            for gene in 0..table.n_moves(cell as usize) {
                let next = table.target(cell as usize, gene);
                if level[next] == u32::MAX {
                    level[next] = level[cell as usize] + 1;
                    queue.push(next as u32);
                }
            }
        }
    }
    let d = |a: usize, b: usize| i64::from(dist[a * n + b]);
    // order[k] is a node index; order[0] is the start and stays first.
    let mut order: Vec<usize> = (0..n).collect();
    let length = |order: &[usize]| -> i64 {
        let open: i64 = order.windows(2).map(|w| d(w[0], w[1])).sum();
        open + if closed { d(order[n - 1], order[0]) } else { 0 }
    };
    let before = length(&order);
    let mut improved = true;
    let mut passes = 0;
    while improved && passes < 50 {
        improved = false;
        passes += 1;
        for i in 1..n - 1 {
            for j in i + 1..n {
                let (a, b, c) = (order[i - 1], order[i], order[j]);
                let after_c = if j + 1 < n {
                    Some(order[j + 1])
                } else if closed {
                    Some(order[0])
                } else {
                    None
                };
                let delta = match after_c {
                    Some(e) => d(a, c) + d(b, e) - d(a, b) - d(c, e),
                    None => d(a, c) - d(a, b),
                };
                if delta < 0 {
                    order[i..=j].reverse();
                    improved = true;
                }
            }
        }
    }
    if length(&order) >= before {
        return None;
    }
    let mut walk = Vec::new();
    for pair in order.windows(2) {
        let leg =
            super::deconflict::shortest_path(table, nodes[pair[0]], nodes[pair[1]], |_| true)?;
        walk.extend(leg);
    }
    (walk.len() < route.len()).then_some(walk)
}
