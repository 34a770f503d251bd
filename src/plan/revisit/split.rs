//! Route first, split second: one covering tour of the whole map, cut into one contiguous
//! stretch per UAV.
//!
//! Territories grown from the starts follow the starts, and on maps of walls and corridors
//! they take shapes that no single route covers well. A single tour of the whole map, cut
//! into stretches, gives every UAV a territory that one route covers by construction. A
//! UAV flies to the nearer end of its stretch and along it; the cuts come from a binary
//! search on the makespan, packing stretches greedily around the tour in the order in which
//! the tour passes the starts, from several cut points.
//! No I/O here; the stretches' routes are timed by `deconflict`, not here.

use crate::plan::model::graph::SearchBuffers;
use crate::plan::model::{MoveTable, Stop};

/// The most cut points tried.
const MAX_CUTS: usize = 32;

/// One UAV's share of the tour: its route from its start and the cost in epochs.
pub(super) struct Share {
    pub(super) route: Vec<u32>,
    pub(super) cost: u64,
}

/// Cuts the cyclic tour `order` (every free cell once, consecutive cells not necessarily
/// adjacent) among the UAVs; `distances[uav][cell]` are BFS distances from `starts[uav]`.
/// Returns each cell's UAV and each UAV's share (empty routes for UAVs without a stretch),
/// or `None` when a stop request came first (checked before each leg's search and each
/// packing of the tour).
// The mission's parts (table, starts, distances, periods) plus the tour, the return flag,
// the buffers and the stop: grouping them for this one caller would only rename them.
#[allow(clippy::too_many_arguments)]
pub(super) fn split_tour(
    table: &MoveTable,
    order: &[u32],
    starts: &[u32],
    distances: &[Vec<u32>],
    periods: &[u32],
    back: bool,
    d: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<(Vec<u32>, Vec<Share>)> {
    let n = order.len();
    let n_uavs = distances.len();
    // legs[t]: moves from order[t] to order[t + 1] (cyclically).
    let mut legs: Vec<u64> = Vec::with_capacity(n);
    for t in 0..n {
        if stop.requested() {
            return None;
        }
        legs.push(u64::from(
            d.within(table, order[t], order[(t + 1) % n], u32::MAX)
                .unwrap_or(0),
        ));
    }
    let mut position = vec![0usize; table.n_free()];
    for (t, &cell) in order.iter().enumerate() {
        position[cell as usize] = t;
    }
    // UAVs in the order in which the tour passes their starts.
    let mut by_tour: Vec<usize> = (0..n_uavs).collect();
    by_tour.sort_by_key(|&uav| (position[starts[uav] as usize], uav));
    let start_pos: Vec<usize> = by_tour
        .iter()
        .map(|&uav| position[starts[uav] as usize])
        .collect();
    // Cut points: at each start and halfway to the next one.
    let mut cuts = Vec::with_capacity(2 * n_uavs);
    for j in 0..n_uavs {
        let here = start_pos[j];
        let next = start_pos[(j + 1) % n_uavs];
        let gap = (next + n - here) % n;
        cuts.push((here, j));
        cuts.push(((here + gap / 2) % n, (j + 1) % n_uavs));
    }
    // Each cut costs a few packings of the whole tour: many UAVs try a spread of them.
    let step = cuts.len().div_ceil(MAX_CUTS);
    let cuts: Vec<(usize, usize)> = cuts.into_iter().step_by(step).collect();
    let cost = |uav: usize, first: usize, last: usize, moves: u64| -> u64 {
        let to_first = u64::from(distances[uav][order[first] as usize]);
        let to_last = u64::from(distances[uav][order[last] as usize]);
        let flight = if back {
            moves + to_first + to_last
        } else {
            moves + to_first.min(to_last)
        };
        flight * u64::from(periods[uav])
    };
    // Greedy packing from `cut` with UAVs from `by_tour[first_uav]` on: every stretch as
    // long as `limit` allows. The cost of a stretch never falls as it grows.
    let pack = |limit: u64, cut: usize, first_uav: usize| -> Option<Vec<(usize, usize, usize)>> {
        let mut stretches = Vec::with_capacity(n_uavs);
        let mut t = 0usize;
        for j in 0..n_uavs {
            if t >= n {
                break;
            }
            let uav = by_tour[(first_uav + j) % n_uavs];
            let first = (cut + t) % n;
            if cost(uav, first, first, 0) > limit {
                continue;
            }
            let mut end = t;
            let mut moves = 0u64;
            while end + 1 < n {
                let leg = legs[(cut + end) % n];
                if cost(uav, first, (cut + end + 1) % n, moves + leg) > limit {
                    break;
                }
                moves += leg;
                end += 1;
            }
            stretches.push((uav, t, end));
            t = end + 1;
        }
        (t >= n).then_some(stretches)
    };
    let total: u64 = legs.iter().sum();
    // prefix[t]: moves from order[cut] to order[cut + t], set once the cut is known.
    let mut prefix = vec![0u64; n + 1];
    let slowest = u64::from(periods.iter().copied().max().unwrap_or(1));
    let mut best: Option<(u64, usize, usize)> = None;
    for &(cut, first_uav) in &cuts {
        let (mut low, mut high) = (0u64, (3 * total + 3 * n as u64 + 2) * slowest);
        if let Some((limit, _, _)) = best {
            if limit == 0 || pack(limit - 1, cut, first_uav).is_none() {
                continue;
            }
            high = limit - 1;
        }
        // Packing holds at `high`; below `low` it fails.
        while low < high {
            if stop.requested() {
                return None;
            }
            let mid = low + (high - low) / 2;
            if pack(mid, cut, first_uav).is_some() {
                high = mid;
            } else {
                low = mid + 1;
            }
        }
        if best.is_none_or(|(limit, _, _)| high < limit) {
            best = Some((high, cut, first_uav));
        }
    }
    let (limit, cut, first_uav) = best.expect("one UAV can fly the whole tour");
    for t in 0..n {
        prefix[t + 1] = prefix[t] + legs[(cut + t) % n];
    }
    let packed = pack(limit, cut, first_uav).expect("the limit packs");
    // Offsets from the cut may leave [0, n) as the refinement shifts the first boundary.
    let moves_to = |t: i64| -> i64 {
        let laps = t.div_euclid(n as i64);
        let rest = t.rem_euclid(n as i64) as usize;
        laps * total as i64 + prefix[rest] as i64
    };
    let cell_at = |t: i64| -> usize { (cut as i64 + t).rem_euclid(n as i64) as usize };
    let cost_at = |uav: usize, x: i64, y: i64| {
        cost(
            uav,
            cell_at(x),
            cell_at(y),
            (moves_to(y) - moves_to(x)) as u64,
        )
    };
    let stretches = refine(&packed, n, n_uavs, &cost_at);
    let mut labels = vec![0u32; table.n_free()];
    let mut shares: Vec<Share> = (0..n_uavs)
        .map(|_| Share {
            route: Vec::new(),
            cost: 0,
        })
        .collect();
    for (uav, from, to) in stretches {
        let cells: Vec<u32> = (from..=to).map(|t| order[cell_at(t)]).collect();
        for &cell in &cells {
            labels[cell as usize] = uav as u32;
        }
        let (first, last) = (cells[0], cells[cells.len() - 1]);
        let forward = back || distances[uav][first as usize] <= distances[uav][last as usize];
        let mut route = Vec::new();
        let mut here = starts[uav];
        let mut visit = |cell: u32| {
            d.path_into(table, here, cell, &mut route);
            here = cell;
        };
        if forward {
            cells.iter().for_each(|&c| visit(c));
        } else {
            cells.iter().rev().for_each(|&c| visit(c));
        }
        let mut moves = route.len() as u64;
        if back {
            moves += u64::from(distances[uav][here as usize]);
        }
        shares[uav] = Share {
            route,
            cost: moves * u64::from(periods[uav]),
        };
    }
    Some((labels, shares))
}

/// Rounds of assignment and boundary balancing.
const REFINE_ROUNDS: usize = 20;

/// Above this many UAVs the stretches keep the UAVs the packing gave them (the assignment
/// costs grow with the cube of the UAVs).
const MAX_ASSIGNED_UAVS: usize = 64;

/// Refines packed stretches `(uav, first, last)` (offsets from the cut, in tour order):
/// gives every UAV a stretch (halving the longest), then alternates a bottleneck
/// assignment of UAVs to stretches with sweeps that move each boundary between two
/// neighbouring stretches to where the larger of their two costs is least. Keeps the best
/// split seen.
fn refine(
    packed: &[(usize, usize, usize)],
    n: usize,
    n_uavs: usize,
    cost_at: &impl Fn(usize, i64, i64) -> u64,
) -> Vec<(usize, i64, i64)> {
    let mut bounds: Vec<i64> = packed.iter().map(|&(_, from, _)| from as i64).collect();
    let mut owner: Vec<usize> = packed.iter().map(|&(uav, _, _)| uav).collect();
    let n_i = n as i64;
    let end = |bounds: &[i64], j: usize| -> i64 {
        // One past the last offset of stretch j.
        if j + 1 < bounds.len() {
            bounds[j + 1]
        } else {
            bounds[0] + n_i
        }
    };
    let mut idle: Vec<usize> = (0..n_uavs).filter(|u| !owner.contains(u)).collect();
    while let Some(&uav) = idle.first() {
        let (j, size) = (0..bounds.len())
            .map(|j| (j, end(&bounds, j) - bounds[j]))
            .max_by_key(|&(j, size)| (size, std::cmp::Reverse(j)))
            .expect("at least one stretch");
        if size < 2 {
            break;
        }
        bounds.insert(j + 1, bounds[j] + size / 2);
        owner.insert(j + 1, uav);
        idle.remove(0);
    }
    let m = bounds.len();
    let costs = |bounds: &[i64], owner: &[usize]| -> Vec<u64> {
        (0..m)
            .map(|j| cost_at(owner[j], bounds[j], end(bounds, j) - 1))
            .collect()
    };
    let worst =
        |bounds: &[i64], owner: &[usize]| costs(bounds, owner).into_iter().max().unwrap_or(0);
    let mut best = (worst(&bounds, &owner), bounds.clone(), owner.clone());
    if m > 1 {
        for _ in 0..REFINE_ROUNDS {
            if n_uavs <= MAX_ASSIGNED_UAVS {
                owner = assign_stretches(&bounds, &owner, n_uavs, |uav, j| {
                    cost_at(uav, bounds[j], end(&bounds, j) - 1)
                });
            }
            for _ in 0..4 {
                for j in 0..m {
                    balance(&mut bounds, &owner, j, n_i, cost_at);
                }
            }
            let now = worst(&bounds, &owner);
            if now < best.0 {
                best = (now, bounds.clone(), owner.clone());
            } else {
                break;
            }
        }
    }
    let (_, bounds, owner) = best;
    (0..m)
        .map(|j| (owner[j], bounds[j], end(&bounds, j) - 1))
        .collect()
}

/// Moves the boundary between stretch `j` and the next (cyclically) to where the larger of
/// their costs is least; each keeps at least one cell.
fn balance(
    bounds: &mut [i64],
    owner: &[usize],
    j: usize,
    n: i64,
    cost_at: &impl Fn(usize, i64, i64) -> u64,
) {
    let m = bounds.len();
    // Boundary offsets B(i) = bounds[i mod m] + n * (i div m), for i = j, j + 1, j + 2.
    let at = |i: usize| bounds[i % m] + n * (i / m) as i64;
    let (low, high) = (at(j) + 1, at(j + 2) - 1);
    if low > high {
        return;
    }
    let (left, right) = (owner[j], owner[(j + 1) % m]);
    let (first, last) = (at(j), at(j + 2) - 1);
    let pair = |b: i64| -> u64 { cost_at(left, first, b - 1).max(cost_at(right, b, last)) };
    // The smallest b where the left cost reaches the right one; the best is b or b - 1.
    let (mut lo, mut hi) = (low, high);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if cost_at(left, first, mid - 1) >= cost_at(right, mid, last) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    let current = at(j + 1);
    let mut chosen = current;
    for b in [lo - 1, lo] {
        if (low..=high).contains(&b) && pair(b) < pair(chosen) {
            chosen = b;
        }
    }
    if j + 1 < m {
        bounds[j + 1] = chosen;
    } else {
        bounds[0] = chosen - n;
    }
}

/// A bottleneck assignment of UAVs to stretches: the least largest cost, by a binary search
/// over the costs with an augmenting-path matching; ties keep the current owner first.
fn assign_stretches(
    bounds: &[i64],
    owner: &[usize],
    n_uavs: usize,
    cost: impl Fn(usize, usize) -> u64,
) -> Vec<usize> {
    let m = bounds.len();
    let table: Vec<Vec<u64>> = (0..m)
        .map(|j| (0..n_uavs).map(|uav| cost(uav, j)).collect())
        .collect();
    let mut levels: Vec<u64> = table.iter().flatten().copied().collect();
    levels.sort_unstable();
    levels.dedup();
    let matching = |limit: u64| -> Option<Vec<usize>> {
        let mut uav_of = vec![usize::MAX; m];
        let mut stretch_of = vec![usize::MAX; n_uavs];
        for j in 0..m {
            let mut seen = vec![false; n_uavs];
            if !augment(
                j,
                limit,
                &table,
                owner,
                &mut seen,
                &mut uav_of,
                &mut stretch_of,
            ) {
                return None;
            }
        }
        Some(uav_of)
    };
    let (mut lo, mut hi) = (0, levels.len() - 1);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if matching(levels[mid]).is_some() {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    matching(levels[lo]).unwrap_or_else(|| owner.to_vec())
}

fn augment(
    j: usize,
    limit: u64,
    table: &[Vec<u64>],
    owner: &[usize],
    seen: &mut [bool],
    uav_of: &mut [usize],
    stretch_of: &mut [usize],
) -> bool {
    let n_uavs = seen.len();
    // The current owner first, then the others in order.
    let order = std::iter::once(owner[j]).chain((0..n_uavs).filter(|&u| u != owner[j]));
    for uav in order {
        if table[j][uav] > limit || seen[uav] {
            continue;
        }
        seen[uav] = true;
        if stretch_of[uav] == usize::MAX
            || augment(
                stretch_of[uav],
                limit,
                table,
                owner,
                seen,
                uav_of,
                stretch_of,
            )
        {
            uav_of[j] = uav;
            stretch_of[uav] = j;
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::graph::distances;
    use crate::plan::model::{Grid, Mission};

    #[test]
    fn every_cell_gets_a_uav_and_every_route_flies_its_stretch() {
        let map = "..........\n..##......\n..#...###.\n..........\n.####.#...\n..........\n";
        let grid = Grid::parse(map).unwrap();
        for n_uavs in 1..=5 {
            let mission = Mission::new(grid.clone(), n_uavs, &[]).unwrap();
            let table = MoveTable::new(mission.grid());
            let starts: Vec<u32> = mission
                .starts()
                .iter()
                .map(|&s| table.dense_of(grid.index(s)).unwrap() as u32)
                .collect();
            let distances: Vec<Vec<u32>> =
                starts.iter().map(|&s| distances(&table, &[s])).collect();
            let order: Vec<u32> = (0..table.n_free() as u32).collect();
            for back in [false, true] {
                let periods = vec![1; n_uavs];
                let mut d = SearchBuffers::default();
                let (labels, shares) = split_tour(
                    &table,
                    &order,
                    &starts,
                    &distances,
                    &periods,
                    back,
                    &mut d,
                    Stop::never(),
                )
                .unwrap();
                for (uav, share) in shares.iter().enumerate() {
                    let mut here = starts[uav];
                    let mut seen = vec![false; table.n_free()];
                    for &cell in &share.route {
                        assert!(
                            table.adjacent(here, cell),
                            "UAV {uav} jumps from {here} to {cell}"
                        );
                        seen[cell as usize] = true;
                        here = cell;
                    }
                    seen[starts[uav] as usize] = true;
                    for cell in 0..table.n_free() {
                        if labels[cell] == uav as u32 {
                            assert!(seen[cell], "UAV {uav} misses cell {cell} of its stretch");
                        }
                    }
                    let home = if back {
                        distances[uav][here as usize]
                    } else {
                        0
                    };
                    assert_eq!(share.cost, share.route.len() as u64 + u64::from(home));
                }
                // More UAVs never make the split worse than UAV 0 flying the whole tour.
                let worst = shares.iter().map(|s| s.cost).max().unwrap();
                let (_, alone) = split_tour(
                    &table,
                    &order,
                    &starts[..1],
                    &distances[..1],
                    &periods[..1],
                    back,
                    &mut d,
                    Stop::never(),
                )
                .unwrap();
                assert!(worst <= alone[0].cost, "{worst} > {}", alone[0].cost);
            }
        }
    }
}
