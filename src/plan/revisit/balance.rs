//! Short routes balanced against one another once they are built, on the order of their
//! first visits and the field's shortest-path distances (legs between first visits are
//! shortest paths). From the costliest route down, the best of these moves is made while it
//! lowers the longer of the two routes it changes:
//! - a run of one to three (`SEGMENT`) consecutive first visits moves, either way round, to a
//!   route holding a cell beside its first or last, at the place that adds least (the
//!   relocate move of vehicle routing, and its run form, Or-opt between routes);
//! - a first visit that another route holds too is dropped;
//! - two routes next to each other exchange their tails after any two of their first
//!   visits, each tail either way round (2-opt* of vehicle routing).
//!
//! Each route a move changed is descended again by 2-opt and Or-opt. A route is next to
//! another when one of its first visits is, or lies beside, one of the other's; a route
//! with no move is not looked at again until it or a route next to it changes.
//!
//! The territory search weighs a territory by the greedy route built over it; this step
//! weighs routes by the order of their first visits, as they will be flown. It needs the
//! distance rows (fields of up to 4,096 free cells) and routes of at most
//! [`BALANCE_NODES`] first visits; its work is capped by [`BALANCE_LOOKUPS`]. It balances
//! open paths, and closed tours (`home`: each order ends at its start, every move weighed
//! with the flight back): `tour` balances its spanning-tree tours so. No I/O here.

use std::cmp::Reverse;

use super::route::{descend, first_visits};
use crate::plan::model::graph::{SearchBuffers, row_moves};
use crate::plan::model::{MoveTable, Stop};

/// The most first visits (the start included) a route may have for `balance_routes`.
pub(super) const BALANCE_NODES: usize = 1024;

/// Distance lookups `balance_routes` may spend on its moves, counted as it weighs them.
const BALANCE_LOOKUPS: u64 = 1 << 24;

/// The longest run of consecutive first visits one relocation moves.
const SEGMENT: usize = 3;

/// No route holds the cell.
const NONE: u32 = u32::MAX;

/// The end of every open path's order: a node at no distance from any (an open path ends
/// anywhere). A closed tour's order ends at its start instead, where the UAV flies home.
const END: u32 = u32::MAX;

/// Balances the routes `routes` (each the path after its UAV's start in `starts`, flown at
/// `periods`; open paths, or with `home` closed tours whose cost counts the flight back to
/// the start, which the routes leave out as the timing adds it) by moving first visits
/// and exchanging tails between them (see the module's notes). Every cell a route
/// covers stays covered by some route. Returns the new routes, walking shortest paths
/// between consecutive first visits, when a move was made (the costliest route then no
/// longer, and some pair of routes shorter); `None` when none was, when a stop request cut
/// it short, or when the routes or the field are too large for it.
pub(super) fn balance_routes(
    table: &MoveTable,
    starts: &[u32],
    routes: &[Vec<u32>],
    periods: &[u32],
    home: bool,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<Vec<u32>>> {
    let n_uavs = starts.len();
    if n_uavs < 2 || table.row(starts[0]).is_none() {
        return None;
    }
    let n_free = table.n_free();
    let mut orders: Vec<Vec<u32>> = Vec::with_capacity(n_uavs);
    for (&start, route) in starts.iter().zip(routes) {
        let mut order = first_visits(n_free, start, route);
        if order.len() > BALANCE_NODES {
            return None;
        }
        order.push(if home { start } else { END });
        orders.push(order);
    }
    let mut holders = vec![0u32; n_free];
    for order in &orders {
        for &cell in &order[..order.len() - 1] {
            holders[cell as usize] += 1;
        }
    }
    // A cell's distance row (every cell has one: the field has rows, `MoveTable::row`),
    // and the moves to a cell from it; unreachable pairs (starts in separate regions) are
    // far enough never to be taken.
    let row = |cell: u32| table.row(cell).unwrap_or_default();
    let at_row = |row: &[u16], cell: u32| {
        row.get(cell as usize)
            .map_or(i64::from(u32::MAX), |&m| i64::from(row_moves(m)))
    };
    let leg = |a: u32, b: u32| -> i64 { if b == END { 0 } else { at_row(row(a), b) } };
    // From `cell` to the end of `uav`'s order: home for a closed tour, nothing for a path.
    let back = |cell: u32, uav: usize| {
        if home { leg(cell, starts[uav]) } else { 0 }
    };
    let period = |uav: usize| i64::from(periods[uav]);
    let cost = |uav: usize, order: &[u32]| -> i64 {
        order.windows(2).map(|w| leg(w[0], w[1])).sum::<i64>() * period(uav)
    };
    let mut costs: Vec<i64> = (0..n_uavs).map(|uav| cost(uav, &orders[uav])).collect();
    // Each order's length up to each of its entries.
    let mut lengths: Vec<Vec<i64>> = orders.iter().map(|order| prefix(order, leg)).collect();
    let mut lookups = 0u64;
    let mut changed = false;
    // A route holding each cell (for the routes next to a route), and the routes that may
    // have a move: one without stays so until it or a route next to it changes.
    let mut owner = owners(&orders, n_free);
    let mut fresh = vec![true; n_uavs];
    let mut near = vec![false; n_uavs];
    'moves: while lookups < BALANCE_LOOKUPS {
        if stop.requested() {
            return None;
        }
        let mut by_cost: Vec<usize> = (0..n_uavs).filter(|&uav| fresh[uav]).collect();
        by_cost.sort_by_key(|&uav| (Reverse(costs[uav]), uav));
        for &from in &by_cost {
            let before = costs[from];
            let next_to = |cell: u32, near: &mut [bool]| mark_beside(table, &owner, cell, near);
            near.fill(false);
            for &cell in &orders[from][..orders[from].len() - 1] {
                next_to(cell, &mut near);
            }
            near[from] = false;
            let mut receivers = vec![false; n_uavs];
            // The best move by the longer of the two new costs, then their sum.
            let mut best: Option<(i64, i64, Move)> = None;
            let mut offer = |longer: i64, sum: i64, found: Move| {
                if longer < before && best.is_none_or(|b| (longer, sum) < (b.0, b.1)) {
                    best = Some((longer, sum, found));
                }
            };
            let own = &orders[from];
            let own_at = &lengths[from];
            for at in 1..own.len() - 1 {
                let (prev, cell, next) = (own[at - 1], own[at], own[at + 1]);
                let saved = leg(prev, cell) + leg(cell, next) - leg(prev, next);
                lookups += 3;
                if saved > 0 && holders[cell as usize] > 1 {
                    let left = before - saved * period(from);
                    offer(left, left, Move::Drop { at });
                    continue;
                }
                // Runs of one to three first visits from `at`, either way round.
                for len in 1..=SEGMENT.min(own.len() - 1 - at) {
                    let last = own[at + len - 1];
                    let next = own[at + len];
                    let inside = own_at[at + len - 1] - own_at[at];
                    let saved = leg(prev, cell) + inside + leg(last, next) - leg(prev, next);
                    lookups += 3;
                    if saved <= 0 {
                        continue;
                    }
                    let left = before - saved * period(from);
                    let (first_row, last_row) = (row(cell), row(last));
                    receivers.fill(false);
                    next_to(cell, &mut receivers);
                    next_to(last, &mut receivers);
                    for to in 0..n_uavs {
                        if !receivers[to] || to == from || costs[to] >= before {
                            continue;
                        }
                        let theirs = &orders[to];
                        let their_at = &lengths[to];
                        lookups += 2 * theirs.len() as u64;
                        let (mut added, mut after, mut flip) = (i64::MAX, 0, false);
                        for q in 0..theirs.len() - 1 {
                            let (a, b) = (theirs[q], theirs[q + 1]);
                            let (onward, backward) = if b == END {
                                (0, 0)
                            } else {
                                (at_row(last_row, b), at_row(first_row, b))
                            };
                            let forward = at_row(first_row, a) + onward;
                            let backward = at_row(last_row, a) + backward;
                            let extra =
                                forward.min(backward) + inside - (their_at[q + 1] - their_at[q]);
                            if extra < added {
                                (added, after, flip) = (extra, q, backward < forward);
                            }
                        }
                        let grown = costs[to] + added * period(to);
                        offer(
                            left.max(grown),
                            left + grown,
                            Move::Relocate {
                                at,
                                len,
                                to,
                                after,
                                flip,
                            },
                        );
                    }
                }
            }
            // Tails exchanged (2-opt* of vehicle routing): `from` keeps its first visits
            // up to `own[p]` and flies `to`'s after `theirs[q]`, either way round, and `to`
            // the other way about.
            for to in 0..n_uavs {
                if !near[to] || costs[to] >= before {
                    continue;
                }
                let theirs = &orders[to];
                let their_at = &lengths[to];
                let (own_last, their_last) = (own.len() - 2, theirs.len() - 2);
                lookups += 4 * (own.len() * theirs.len()) as u64;
                for p in 0..=own_last {
                    let head_row = row(own[p]);
                    // `to` after its entry `q` flies `from`'s tail after `p` (`own[p + 1..]`).
                    let own_inside = own_at[own_last] - own_at[(p + 1).min(own_last)];
                    for q in 0..=their_last {
                        if p == own_last && q == their_last {
                            continue;
                        }
                        let (grown_from, flip_from) = if q == their_last {
                            (own_at[p] + back(own[p], from), false)
                        } else {
                            let (first, end) = (theirs[q + 1], theirs[their_last]);
                            let inside = their_at[their_last] - their_at[q + 1];
                            let forward = at_row(head_row, first) + back(end, from);
                            let backward = at_row(head_row, end) + back(first, from);
                            (
                                own_at[p] + inside + forward.min(backward),
                                backward < forward,
                            )
                        };
                        let (grown_to, flip_to) = if p == own_last {
                            (their_at[q] + back(theirs[q], to), false)
                        } else {
                            let (first, end) = (own[p + 1], own[own_last]);
                            let tail_row = row(theirs[q]);
                            let forward = at_row(tail_row, first) + back(end, to);
                            let backward = at_row(tail_row, end) + back(first, to);
                            (
                                their_at[q] + own_inside + forward.min(backward),
                                backward < forward,
                            )
                        };
                        let (grown_from, grown_to) =
                            (grown_from * period(from), grown_to * period(to));
                        offer(
                            grown_from.max(grown_to),
                            grown_from + grown_to,
                            Move::Tails {
                                to,
                                p,
                                q,
                                flip_from,
                                flip_to,
                            },
                        );
                    }
                }
            }
            let Some((_, _, found)) = best else {
                fresh[from] = false;
                if lookups >= BALANCE_LOOKUPS {
                    break 'moves;
                }
                continue;
            };
            let mut touched = vec![from];
            match found {
                Move::Drop { at } => {
                    let cell = orders[from].remove(at);
                    holders[cell as usize] -= 1;
                }
                Move::Relocate {
                    at,
                    len,
                    to,
                    after,
                    flip,
                } => {
                    let mut run: Vec<u32> = orders[from].drain(at..at + len).collect();
                    if flip {
                        run.reverse();
                    }
                    orders[to].splice(after + 1..after + 1, run);
                    touched.push(to);
                }
                Move::Tails {
                    to,
                    p,
                    q,
                    flip_from,
                    flip_to,
                } => {
                    let own_end = orders[from].len() - 1;
                    let their_end = orders[to].len() - 1;
                    let mut own_tail: Vec<u32> = orders[from].drain(p + 1..own_end).collect();
                    let mut their_tail: Vec<u32> = orders[to].drain(q + 1..their_end).collect();
                    if flip_from {
                        their_tail.reverse();
                    }
                    if flip_to {
                        own_tail.reverse();
                    }
                    orders[from].splice(p + 1..p + 1, their_tail);
                    orders[to].splice(q + 1..q + 1, own_tail);
                    touched.push(to);
                }
            }
            for &uav in &touched {
                descend(&mut orders[uav], leg);
                lookups += (orders[uav].len() as u64).pow(2);
                costs[uav] = cost(uav, &orders[uav]);
                lengths[uav] = prefix(&orders[uav], leg);
            }
            owner = owners(&orders, n_free);
            near.fill(false);
            for &uav in &touched {
                for &cell in &orders[uav][..orders[uav].len() - 1] {
                    mark_beside(table, &owner, cell, &mut near);
                }
                near[uav] = true;
            }
            for (fresh, &near) in fresh.iter_mut().zip(&near) {
                *fresh |= near;
            }
            changed = true;
            continue 'moves;
        }
        break;
    }
    if !changed {
        return None;
    }
    let walks = orders
        .iter()
        .map(|order| {
            let mut walk = Vec::new();
            for w in order[..order.len() - 1].windows(2) {
                search.path_into(table, w[0], w[1], &mut walk);
            }
            walk
        })
        .collect();
    Some(walks)
}

/// A move of `balance_routes`, from the route it improves.
#[derive(Clone, Copy)]
enum Move {
    /// The first visit at `at` dropped: another route holds it too.
    Drop { at: usize },
    /// The `len` first visits from `at` moved to route `to`, after its entry `after`,
    /// reversed when `flip`.
    Relocate {
        at: usize,
        len: usize,
        to: usize,
        after: usize,
        flip: bool,
    },
    /// The entries after `p` and route `to`'s after `q` exchanged, each reversed when its
    /// flag says so (`flip_from`: the tail `from` takes).
    Tails {
        to: usize,
        p: usize,
        q: usize,
        flip_from: bool,
        flip_to: bool,
    },
}

/// Marks in `near` the routes holding `cell` or a cell beside it, by `owner`.
fn mark_beside(table: &MoveTable, owner: &[u32], cell: u32, near: &mut [bool]) {
    for &c in std::iter::once(&cell).chain(table.neighbours(cell as usize)) {
        if owner[c as usize] != NONE {
            near[owner[c as usize] as usize] = true;
        }
    }
}

/// A route holding each cell as a first visit (the last one in UAV order), or `NONE`.
fn owners(orders: &[Vec<u32>], n_free: usize) -> Vec<u32> {
    let mut owner = vec![NONE; n_free];
    for (uav, order) in orders.iter().enumerate() {
        for &cell in &order[..order.len() - 1] {
            owner[cell as usize] = uav as u32;
        }
    }
    owner
}

/// The length along `order` (by `leg`) up to each of its entries.
fn prefix(order: &[u32], leg: impl Fn(u32, u32) -> i64) -> Vec<i64> {
    let mut at = Vec::with_capacity(order.len());
    let mut sum = 0;
    at.push(0);
    for w in order.windows(2) {
        sum += leg(w[0], w[1]);
        at.push(sum);
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::generate::{random_field, spread_starts};
    use crate::plan::model::Grid;
    use crate::plan::model::graph::{UNREACHABLE, distances};
    use crate::plan::revisit::route::greedy_route;

    /// Each UAV's moves (with `home`, the flight back to its start too); panics unless every
    /// route is a walk of neighbours from its start and the routes together cover the field.
    fn flown(table: &MoveTable, starts: &[u32], routes: &[Vec<u32>], home: bool) -> Vec<u32> {
        let mut seen = vec![false; table.n_free()];
        let lengths = starts
            .iter()
            .zip(routes)
            .map(|(&start, route)| {
                seen[start as usize] = true;
                let mut here = start;
                for &cell in route {
                    assert!(table.adjacent(here, cell), "{here} -> {cell} is no move");
                    seen[cell as usize] = true;
                    here = cell;
                }
                let back = if home {
                    distances(table, &[start])[here as usize]
                } else {
                    0
                };
                route.len() as u32 + back
            })
            .collect();
        assert!(seen.iter().all(|&s| s), "a cell is left out");
        lengths
    }

    /// Greedy routes over the cells nearest each start (ties to the lower UAV).
    fn nearest_routes(
        table: &MoveTable,
        starts: &[u32],
        search: &mut SearchBuffers,
    ) -> Vec<Vec<u32>> {
        let rows: Vec<Vec<u32>> = starts.iter().map(|&s| distances(table, &[s])).collect();
        (0..starts.len())
            .map(|uav| {
                let mut target: Vec<bool> = (0..table.n_free())
                    .map(|cell| {
                        let nearest = (0..starts.len())
                            .filter(|&u| rows[u][cell] != UNREACHABLE)
                            .min_by_key(|&u| (rows[u][cell], u));
                        nearest == Some(uav)
                    })
                    .collect();
                greedy_route(table, starts[uav], &mut target, search, None, Stop::never())
            })
            .collect()
    }

    /// The longest route, with `home` its flight back included, once a 1 x 9 corridor flown
    /// (or toured) from one end by one UAV is balanced with a second UAV at the other end.
    fn corridor_balanced(home: bool) -> Option<u32> {
        let table = MoveTable::new(&Grid::parse(".........\n").unwrap());
        let starts = [0, 8];
        let routes = vec![(1..9).collect::<Vec<u32>>(), Vec::new()];
        let mut search = SearchBuffers::default();
        let balanced = balance_routes(
            &table,
            &starts,
            &routes,
            &[1, 1],
            home,
            &mut search,
            Stop::never(),
        )
        .expect("one UAV flies the whole corridor");
        flown(&table, &starts, &balanced, home).into_iter().max()
    }

    #[test]
    fn a_corridor_flown_from_one_end_is_shared_with_the_other() {
        // 4 moves each way (cells 1-4 and 4-7, or a split like it).
        assert_eq!(corridor_balanced(false), Some(4));
    }

    /// On 16 random 20 x 20 fields with 3 to 8 UAVs at two speeds, routes over the cells
    /// nearest each start balanced as open paths or, with `home`, as closed tours: panics
    /// unless every plan still covers the field and its longest route (with `home`, flight
    /// back included) is no longer. The number of plans whose longest route got shorter.
    fn balanced_on_random_fields(home: bool) -> usize {
        let mut search = SearchBuffers::default();
        let mut shorter = 0;
        for seed in 0..16u64 {
            let grid = random_field(20, 20, 0.2, seed);
            let table = MoveTable::new(&grid);
            let n_uavs = 3 + seed as usize % 6;
            let starts: Vec<u32> = spread_starts(&grid, n_uavs)
                .iter()
                .map(|&cell| table.dense_of(grid.index(cell)).unwrap() as u32)
                .collect();
            let periods: Vec<u32> = (0..n_uavs).map(|uav| 1 + (uav % 2) as u32).collect();
            let routes = nearest_routes(&table, &starts, &mut search);
            let cost = |lengths: Vec<u32>| {
                lengths
                    .iter()
                    .zip(&periods)
                    .map(|(l, p)| l * p)
                    .max()
                    .unwrap()
            };
            let before = cost(flown(&table, &starts, &routes, home));
            let Some(balanced) = balance_routes(
                &table,
                &starts,
                &routes,
                &periods,
                home,
                &mut search,
                Stop::never(),
            ) else {
                continue;
            };
            let after = cost(flown(&table, &starts, &balanced, home));
            assert!(after <= before, "field {seed}: {before} -> {after}");
            shorter += usize::from(after < before);
        }
        shorter
    }

    #[test]
    fn balanced_routes_cover_the_field_and_the_longest_never_grows() {
        // All 16 get shorter from routes over the cells nearest each start.
        let shorter = balanced_on_random_fields(false);
        assert_eq!(shorter, 16, "only {shorter} of 16 plans got shorter");
    }

    #[test]
    fn balanced_tours_cover_the_field_and_the_longest_with_its_flight_home_never_grows() {
        // All 16 get shorter with their flights home too.
        let shorter = balanced_on_random_fields(true);
        assert_eq!(shorter, 16, "only {shorter} of 16 plans got shorter");
    }

    #[test]
    fn a_corridor_toured_from_one_end_is_shared_with_the_other() {
        // From 16 moves there and back to at most 8: four cells out and back from one end,
        // the other three from the other.
        assert_eq!(corridor_balanced(true), Some(8));
    }
}
