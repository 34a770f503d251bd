//! Coverage routes for the revisit and greedy planners: a UAV's route visits every cell of
//! its territory from its start, flying over any free cell (revisits allowed).
//!
//! Routes are built greedily (nearest uncovered cell first, ties to the cell with the
//! fewest uncovered neighbours, Warnsdorff's rule) and improved by 2-opt over a distance
//! matrix on small territories (`two_opt`) and by 2-opt and Or-opt around jumps on any
//! (`improve_route`); a route of up to [`POLISH_NODES`] first visits can be polished further
//! by an iterated local search over a full distance matrix (`polish_route`), which the
//! planner spends on the routes that make a plan's makespan.
//!
//! For `improve_route`, a coverage route is seen as a tour over the order in which it first
//! reaches its cells, each leg a shortest path. Almost every leg of a good route is one
//! move; the rest are jumps, and every improving 2-opt or Or-opt move removes at least one
//! jump. So the search looks only at jumps and at the grid neighbours of their ends
//! (neighbour lists of four), and measures the one unknown distance of a move by a
//! breadth-first search cut off at the length that would still improve. No distance
//! matrix: the work and memory grow with the number of jumps, not with the square of the
//! territory.
//! Each function takes the caller's stop request: the greedy route checks it before every
//! leg and returns the route so far (which the caller must then drop); 2-opt and Or-opt
//! check it before every breadth-first search row or jump and return the best route so
//! far, which is always a valid covering walk.
//! No I/O here.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::plan::model::graph::{SearchBuffers, UNREACHABLE, row_moves};
use crate::plan::model::{MoveTable, Stop};

const NONE: u32 = u32::MAX;

/// Passes over the jumps; each pass tries every jump once.
const MAX_PASSES: usize = 30;

/// A greedy coverage route from `start` over the cells with `target[c]` set (cleared as
/// they are covered): the path after the start, consecutive cells adjacent. Each leg goes
/// to the nearest target with the fewest targets next to it; `rng` breaks ties between
/// those at random (else the first the search reaches wins).
pub(super) fn greedy_route(
    table: &MoveTable,
    start: u32,
    target: &mut [bool],
    search: &mut SearchBuffers,
    mut rng: Option<&mut ChaCha8Rng>,
    stop: Stop<'_>,
) -> Vec<u32> {
    let mut remaining = target.iter().filter(|&&t| t).count();
    if target[start as usize] {
        target[start as usize] = false;
        remaining -= 1;
    }
    let mut route = Vec::new();
    let mut here = start;
    while remaining > 0 && !stop.requested() {
        // Among the nearest targets, the one with the fewest onward targets (the first
        // reached of equals, or with `rng` a random one of them).
        let mut best: Option<(u32, (usize, u64))> = None;
        search.scan_levels(table, here, |next, _| {
            if !target[next as usize] {
                return false;
            }
            let onward = table.marked_neighbours(next as usize, target);
            let jitter = rng.as_deref_mut().map_or(0, |rng| rng.random::<u64>());
            let score = (onward, jitter);
            if best.is_none_or(|(_, s)| score < s) {
                best = Some((next, score));
            }
            true
        });
        let Some((goal, _)) = best else { break };
        let leg_start = route.len();
        search.trace_into(here, goal, &mut route);
        for &cell in &route[leg_start..] {
            if std::mem::take(&mut target[cell as usize]) {
                remaining -= 1;
            }
        }
        here = goal;
    }
    route
}

/// The most targets a route's 2-opt improves.
const MAX_TWO_OPT: usize = 700;

/// Improves a route by 2-opt over the order in which it first reaches its cells, with
/// shortest-path distances (and the flight back to `start` when `closed`). Returns the new
/// route when it is shorter, walking shortest paths between consecutive cells.
///
/// Distinct cells are at least one move apart, so reversing a stretch gains nothing unless
/// one of the two legs it cuts is a jump (two moves or more): where the leg into the
/// stretch is one move, only the jumps are tried as its other end. That tries the same
/// reversals in the same order as trying every pair, and needs only the distances from the
/// ends of jumps, which `NodeDistances` searches on demand.
pub(super) fn two_opt(
    table: &MoveTable,
    start: u32,
    route: &[u32],
    closed: bool,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let nodes = first_visits(table.n_free(), start, route);
    let n = nodes.len();
    if !(4..=MAX_TWO_OPT + 1).contains(&n) {
        return None;
    }
    let mut dist = NodeDistances::new(table, &nodes, search);
    // order[k] is a node index; order[0] is the start and stays first. legs[p] is the
    // distance from order[p] to the next node (for the last, back to the start when
    // closed, else 0).
    let mut order: Vec<usize> = (0..n).collect();
    let mut legs: Vec<u32> = Vec::with_capacity(n);
    for p in 0..n {
        if stop.requested() {
            return None;
        }
        legs.push(if p + 1 < n {
            if table.adjacent(nodes[p], nodes[p + 1]) {
                1
            } else {
                dist.get(p, p + 1, search)
            }
        } else if closed {
            dist.get(p, 0, search)
        } else {
            0
        });
    }
    let length = |legs: &[u32]| -> u64 { legs.iter().map(|&l| u64::from(l)).sum() };
    let before = length(&legs);
    let jumps_of = |legs: &[u32]| -> Vec<usize> { (0..n).filter(|&p| legs[p] >= 2).collect() };
    let mut jumps = jumps_of(&legs);
    let mut improved = true;
    let mut passes = 0;
    while improved && passes < 50 && !stop.requested() {
        improved = false;
        passes += 1;
        for i in 1..n - 1 {
            let mut j = i + 1;
            while j < n {
                // A pair may search two rows of distances.
                if stop.requested() {
                    return None;
                }
                if legs[i - 1] < 2 {
                    match jumps.get(jumps.partition_point(|&p| p < j)) {
                        Some(&p) => j = p,
                        None => break,
                    }
                }
                let (a, b, c) = (order[i - 1], order[i], order[j]);
                // The distance between a node of the leg into the stretch and one of the
                // leg out, read from the row of the jump's end: searched once and read
                // again for every other reversal that cuts the same jump.
                let jump_in = legs[i - 1] >= 2;
                let mut from_jump = |on_leg_in: usize, on_leg_out: usize| {
                    if jump_in {
                        dist.get(on_leg_in, on_leg_out, search)
                    } else {
                        dist.get(on_leg_out, on_leg_in, search)
                    }
                };
                let a_c = from_jump(a, c);
                // Past the end of an open route both the leg out of the stretch and its
                // replacement are 0.
                let b_e = successor(&order, j, closed).map_or(0, |e| from_jump(b, e));
                let delta =
                    i64::from(a_c) + i64::from(b_e) - i64::from(legs[i - 1]) - i64::from(legs[j]);
                if delta < 0 {
                    order[i..=j].reverse();
                    // Moves are symmetric: the legs inside the stretch only turn round.
                    legs[i..j].reverse();
                    legs[i - 1] = a_c;
                    legs[j] = b_e;
                    jumps = jumps_of(&legs);
                    improved = true;
                }
                j += 1;
            }
        }
    }
    if length(&legs) >= before {
        return None;
    }
    let mut walk = Vec::new();
    for pair in order.windows(2) {
        let leg = search.shortest_path(table, nodes[pair[0]], nodes[pair[1]], |_| true)?;
        walk.extend(leg);
    }
    (walk.len() < route.len()).then_some(walk)
}

/// The node after position `j` of a 2-opt's `order`: the next one, or on a closed tour
/// after the last the start; `None` after the last of an open one.
fn successor(order: &[usize], j: usize, closed: bool) -> Option<usize> {
    match order.get(j + 1) {
        Some(&next) => Some(next),
        None => closed.then_some(order[0]),
    }
}

/// Moves between the nodes of a 2-opt (cells, by their index in `nodes`), one row of
/// distances per node, searched the first time a distance from or to it is asked for.
/// Each search stops once it has reached every node but the start, so it covers the
/// neighbourhood of the territory the nodes crowd in, not the whole field; the start's row
/// (searched at once) reaches them all, and gives every node's distance to the start.
struct NodeDistances<'t> {
    table: &'t MoveTable,
    nodes: &'t [u32],
    /// Per dense cell: its node index, or `UNREACHABLE` (the start is none, see above).
    node_of: Vec<u32>,
    /// Per node: its row's slot in `rows`, or `NONE`.
    slot: Vec<u32>,
    rows: Vec<u32>,
}

impl<'t> NodeDistances<'t> {
    fn new(table: &'t MoveTable, nodes: &'t [u32], search: &mut SearchBuffers) -> Self {
        let mut node_of = vec![UNREACHABLE; table.n_free()];
        for (b, &cell) in nodes.iter().enumerate().skip(1) {
            node_of[cell as usize] = b as u32;
        }
        let mut distances = NodeDistances {
            table,
            nodes,
            node_of,
            slot: vec![NONE; nodes.len()],
            rows: Vec::new(),
        };
        distances.search_row(0, search);
        distances
    }

    /// Moves between nodes `x` and `y` (UNREACHABLE never happens: the nodes lie on one
    /// walk); searches the row of `x` when neither has one.
    fn get(&mut self, x: usize, y: usize, search: &mut SearchBuffers) -> u32 {
        let n = self.nodes.len();
        if x == y {
            return 0;
        }
        let row = match (self.slot[x], self.slot[y]) {
            (NONE, NONE) => self.search_row(x, search),
            (NONE, row) => return self.rows[row as usize * n + x],
            (row, _) => row as usize,
        };
        self.rows[row * n + y]
    }

    /// Searches the row of node `x`; returns its slot.
    fn search_row(&mut self, x: usize, search: &mut SearchBuffers) -> usize {
        let n = self.nodes.len();
        let row = self.rows.len() / n;
        self.rows.resize(self.rows.len() + n, UNREACHABLE);
        // The start's row is slot 0.
        let to_start = if x == 0 { 0 } else { self.rows[x] };
        let out = &mut self.rows[row * n..];
        search.distances_to_nodes(self.table, self.nodes[x], &self.node_of, n - 1, out);
        out[0] = to_start;
        self.slot[x] = row as u32;
        row
    }
}

/// The start, then each cell of `route` where the route first reaches it.
pub(super) fn first_visits(n_free: usize, start: u32, route: &[u32]) -> Vec<u32> {
    let mut seen = vec![false; n_free];
    seen[start as usize] = true;
    let mut order = vec![start];
    for &cell in route {
        if !std::mem::replace(&mut seen[cell as usize], true) {
            order.push(cell);
        }
    }
    order
}

/// A tour over first visits: `order[0]` is the start; when closed, the last entry is the
/// start again. `legs[k]` is the distance from `order[k]` to `order[k + 1]`.
struct Tour {
    order: Vec<u32>,
    legs: Vec<u32>,
    /// Position of each cell in `order` (`NONE` when not a node; the start's is 0).
    pos: Vec<u32>,
    /// First position that may move (1), and one past the last.
    end: usize,
}

impl Tour {
    fn new(
        table: &MoveTable,
        start: u32,
        route: &[u32],
        closed: bool,
        d: &mut SearchBuffers,
        stop: Stop<'_>,
    ) -> Option<Tour> {
        let mut order = first_visits(table.n_free(), start, route);
        let mut pos = vec![NONE; table.n_free()];
        for (k, &cell) in order.iter().enumerate() {
            pos[cell as usize] = k as u32;
        }
        let end = order.len();
        if closed {
            order.push(start);
        }
        let mut legs = Vec::with_capacity(order.len());
        for w in order.windows(2) {
            if stop.requested() {
                return None;
            }
            legs.push(
                d.within(table, w[0], w[1], u32::MAX)
                    .unwrap_or(u32::MAX / 4),
            );
        }
        Some(Tour {
            order,
            legs,
            pos,
            end,
        })
    }

    fn length(&self) -> u64 {
        self.legs.iter().map(|&l| u64::from(l)).sum()
    }

    /// Reverses `order[from..=to]` (both movable), keeping `legs` and `pos` true.
    fn reverse(&mut self, from: usize, to: usize) {
        self.order[from..=to].reverse();
        self.legs[from..to].reverse();
        for k in from..=to {
            self.pos[self.order[k] as usize] = k as u32;
        }
    }

    /// Recomputes `pos` and `legs` over `order[lo..=hi]` after a move changed it.
    fn refresh(&mut self, table: &MoveTable, lo: usize, hi: usize, d: &mut SearchBuffers) {
        let hi = hi.min(self.order.len() - 1);
        for k in lo..=hi {
            if k < self.end {
                self.pos[self.order[k] as usize] = k as u32;
            }
        }
        for k in lo.saturating_sub(1)..hi.min(self.legs.len()) {
            self.legs[k] = d
                .within(table, self.order[k], self.order[k + 1], u32::MAX)
                .unwrap_or(u32::MAX / 4);
        }
        if hi < self.legs.len() {
            self.legs[hi] = d
                .within(table, self.order[hi], self.order[hi + 1], u32::MAX)
                .unwrap_or(u32::MAX / 4);
        }
    }
}

/// Improves a coverage route from `start` by 2-opt and Or-opt moves around its jumps (and
/// the flight back to `start` when `closed`). Returns the new route when it is shorter,
/// walking shortest paths between consecutive first visits.
pub(super) fn improve_route(
    table: &MoveTable,
    start: u32,
    route: &[u32],
    closed: bool,
    d: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let mut tour = Tour::new(table, start, route, closed, d, stop)?;
    if tour.end < 4 {
        return None;
    }
    let before = route.len() as u64
        + if closed {
            u64::from(tour.legs.last().copied().unwrap_or(0))
        } else {
            0
        };
    for _ in 0..MAX_PASSES {
        let mut improved = false;
        let mut k = 0;
        while k + 1 < tour.order.len() && !stop.requested() {
            if tour.legs[k] >= 2
                && (two_opt_at(table, &mut tour, k, d) || or_opt_at(table, &mut tour, k, d))
            {
                improved = true;
                continue;
            }
            k += 1;
        }
        if !improved {
            break;
        }
    }
    let mut walk = Vec::with_capacity(route.len());
    for w in tour.order[..tour.end].windows(2) {
        d.path_into(table, w[0], w[1], &mut walk);
    }
    let back = if closed {
        u64::from(tour.legs[tour.end - 1])
    } else {
        0
    };
    (walk.len() as u64 + back < before && tour.length() < before).then_some(walk)
}

/// Tries the 2-opt moves that remove the jump `order[k] -> order[k + 1]` and join one of
/// its ends to a grid neighbour; applies the first that shortens the tour.
///
/// A move `(i, j)` reverses `order[i + 1..=j]`: legs `(i, i + 1)` and `(j, j + 1)` become
/// `(i, j)` and `(i + 1, j + 1)`; on an open tour `j` may be the last node, and then the
/// second leg is absent.
fn two_opt_at(table: &MoveTable, tour: &mut Tour, k: usize, d: &mut SearchBuffers) -> bool {
    let (u, v) = (tour.order[k], tour.order[k + 1]);
    for end in [u, v] {
        for &c in table.neighbours(end as usize) {
            let m = tour.pos[c as usize];
            if m == NONE {
                continue;
            }
            let m = m as usize;
            let (i, j) = match (end == u, m > k) {
                // New leg (u, c).
                (true, true) => (k, m),
                (true, false) => (m, k),
                // New leg (v, c).
                (false, true) if m >= k + 2 => (k, m - 1),
                (false, false) if m >= 1 => (m - 1, k),
                _ => continue,
            };
            if try_two_opt(table, tour, i, j, d) {
                return true;
            }
        }
    }
    // The open end: reverse the whole tail after u.
    let last = tour.order.len() - 1;
    tour.end == tour.order.len() && k + 1 < last && try_two_opt(table, tour, k, last, d)
}

fn try_two_opt(
    table: &MoveTable,
    tour: &mut Tour,
    i: usize,
    j: usize,
    d: &mut SearchBuffers,
) -> bool {
    if i + 1 >= j || j >= tour.end {
        return false;
    }
    let last = tour.order.len() - 1;
    let second = j < last;
    let old = tour.legs[i] + if second { tour.legs[j] } else { 0 };
    let Some(new_first) = d.within(table, tour.order[i], tour.order[j], old - 1) else {
        return false;
    };
    let new_second = if second {
        let limit = old - new_first - 1;
        match d.within(table, tour.order[i + 1], tour.order[j + 1], limit) {
            Some(x) => x,
            None => return false,
        }
    } else {
        0
    };
    if new_first + new_second >= old {
        return false;
    }
    tour.reverse(i + 1, j);
    tour.legs[i] = new_first;
    if second {
        tour.legs[j] = new_second;
    }
    true
}

/// Tries Or-opt moves: a segment of one to three nodes next to the jump
/// `order[k] -> order[k + 1]` moves beside a grid neighbour of one of its ends elsewhere in
/// the tour; applies the first that shortens the tour.
fn or_opt_at(table: &MoveTable, tour: &mut Tour, k: usize, d: &mut SearchBuffers) -> bool {
    let n = tour.order.len();
    for len in 1..=3usize {
        let mut segments = vec![(k + 1, k + len)];
        if k + 1 >= len {
            segments.push((k + 1 - len, k));
        }
        for (from, to) in segments {
            if from < 1 || to >= tour.end {
                continue;
            }
            let prev = tour.order[from - 1];
            let next = (to + 1 < n).then(|| tour.order[to + 1]);
            let removed = tour.legs[from - 1] + if next.is_some() { tour.legs[to] } else { 0 };
            let bridge = match next {
                Some(next) => match d.within(table, prev, next, removed - 1) {
                    Some(x) => x,
                    None => continue,
                },
                None => 0,
            };
            let gain = removed - bridge;
            let (first, last) = (tour.order[from], tour.order[to]);
            for (end, other) in [(first, last), (last, first)] {
                for &c in table.neighbours(end as usize) {
                    let q = tour.pos[c as usize];
                    if q == NONE || (from as u32..=to as u32).contains(&q) {
                        continue;
                    }
                    let q = q as usize;
                    // c to the left of the segment (which then begins with `end`), or to
                    // its right (the segment then ends with `end`).
                    for c_left in [true, false] {
                        let after = if c_left { q } else { q.wrapping_sub(1) };
                        if after == usize::MAX || (from - 1..=to).contains(&after) {
                            continue;
                        }
                        let right = (after + 1 < n).then(|| tour.order[after + 1]);
                        if right.is_none() && tour.end != n {
                            continue;
                        }
                        let old_leg = if right.is_some() { tour.legs[after] } else { 0 };
                        let budget = gain + old_leg;
                        if budget < 2 {
                            continue;
                        }
                        let (seg_first, seg_last) =
                            if c_left { (end, other) } else { (other, end) };
                        let in_left = if c_left {
                            1
                        } else {
                            match d.within(table, tour.order[after], seg_first, budget - 2) {
                                Some(x) => x,
                                None => continue,
                            }
                        };
                        let in_right = match right {
                            Some(_) if !c_left => 1,
                            Some(r) => match d.within(table, seg_last, r, budget - in_left - 1) {
                                Some(x) => x,
                                None => continue,
                            },
                            None => 0,
                        };
                        if in_left + in_right >= budget {
                            continue;
                        }
                        move_segment(table, tour, (from, to), after, seg_first != first, d);
                        return true;
                    }
                }
            }
        }
    }
    false
}

/// Moves `order[from..=to]` to follow the node now at `after` (outside the segment),
/// reversed when `flip`, and refreshes the legs around both places.
fn move_segment(
    table: &MoveTable,
    tour: &mut Tour,
    (from, to): (usize, usize),
    after: usize,
    flip: bool,
    d: &mut SearchBuffers,
) {
    let mut segment: Vec<u32> = tour.order.drain(from..=to).collect();
    if flip {
        segment.reverse();
    }
    let len = segment.len();
    let at = if after > to {
        after - len + 1
    } else {
        after + 1
    };
    tour.order.splice(at..at, segment);
    let (lo, hi) = (from.min(at), to.max(at + len - 1));
    tour.refresh(table, lo, hi + 1, d);
}

/// 2-opt and Or-opt (segments of one to three, either way round) over `order` to a local
/// optimum under the leg lengths `at`, its first and last entries kept in place.
pub(super) fn descend<T: Copy>(order: &mut Vec<T>, at: impl Fn(T, T) -> i64) {
    let m = order.len();
    if m < 3 {
        return;
    }
    loop {
        let mut improved = false;
        // 2-opt: reverse order[i + 1..=j].
        for i in 0..m - 2 {
            for j in i + 2..m - 1 {
                let (a, b, c, e) = (order[i], order[i + 1], order[j], order[j + 1]);
                if at(a, c) + at(b, e) < at(a, b) + at(c, e) {
                    order[i + 1..=j].reverse();
                    improved = true;
                }
            }
        }
        // Or-opt: order[s..=e] moves between order[p] and order[p + 1].
        for len in 1..=3 {
            let mut s = 1;
            while s + len < m {
                let e = s + len - 1;
                let (prev, first, last, next) = (order[s - 1], order[s], order[e], order[e + 1]);
                let gain = at(prev, first) + at(last, next) - at(prev, next);
                let mut applied = false;
                for p in 0..m - 1 {
                    if p + 1 >= s && p <= e {
                        continue;
                    }
                    let (x, y) = (order[p], order[p + 1]);
                    let forward = at(x, first) + at(last, y);
                    let backward = at(x, last) + at(first, y);
                    let cost = forward.min(backward);
                    if cost < gain + at(x, y) {
                        let mut segment: Vec<T> = order.drain(s..=e).collect();
                        if backward < forward {
                            segment.reverse();
                        }
                        let p = if p > e { p - len } else { p };
                        order.splice(p + 1..p + 1, segment);
                        improved = true;
                        applied = true;
                        break;
                    }
                }
                if !applied {
                    s += 1;
                }
            }
        }
        if !improved {
            break;
        }
    }
}

/// The most first visits (the start included) a route may have for `polish_route`.
pub(super) const POLISH_NODES: usize = 64;

/// Kicks of `polish_route`'s iterated local search.
const POLISH_KICKS: usize = 300;

/// Polishes a short coverage route by an iterated local search over the order of its first
/// visits, on their full matrix of shortest-path distances: 2-opt and Or-opt (segments of
/// one to three, either way round) to a local optimum, then kicks (a double bridge, or a
/// reversal on short routes) from the best order found, each descended again and kept
/// when no longer. Only routes of up to [`POLISH_NODES`] first visits. Returns the new
/// route when it is shorter (with the flight back to `start` when `closed`), walking
/// shortest paths between consecutive first visits; draws its kicks from `rng`.
pub(super) fn polish_route(
    table: &MoveTable,
    start: u32,
    route: &[u32],
    closed: bool,
    rng: &mut ChaCha8Rng,
    d: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let nodes = first_visits(table.n_free(), start, route);
    let n = nodes.len();
    if !(4..=POLISH_NODES).contains(&n) {
        return None;
    }
    // Node `n` ends every order: the start again on a closed tour, else a node at no
    // distance from any, so an open route's last leg costs nothing.
    let m = n + 1;
    let mut dist = vec![0u32; m * m];
    // Without distance rows, each node's search stops once it has reached every node.
    let mut node_of = Vec::new();
    if table.row(start).is_none() {
        node_of = vec![UNREACHABLE; table.n_free()];
        for (i, &cell) in nodes.iter().enumerate() {
            node_of[cell as usize] = i as u32;
        }
    }
    let mut row = vec![UNREACHABLE; n];
    for (i, &cell) in nodes.iter().enumerate() {
        if stop.requested() {
            return None;
        }
        match table.row(cell) {
            Some(moves) => {
                for (entry, &c) in row.iter_mut().zip(&nodes) {
                    *entry = row_moves(moves[c as usize]);
                }
            }
            None => {
                row.fill(UNREACHABLE);
                d.distances_to_nodes(table, cell, &node_of, n, &mut row);
            }
        }
        if row.contains(&UNREACHABLE) {
            return None;
        }
        for (j, &x) in row.iter().enumerate() {
            dist[i * m + j] = x;
        }
        if closed {
            dist[i * m + n] = row[0];
            dist[n * m + i] = row[0];
        }
    }
    let at = |a: usize, b: usize| i64::from(dist[a * m + b]);
    let length = |order: &[usize]| -> i64 { order.windows(2).map(|w| at(w[0], w[1])).sum() };
    // The route as it is, with its flight back (the last cell it flies is a node).
    let last = route
        .last()
        .and_then(|cell| nodes.iter().position(|node| node == cell))
        .unwrap_or(0);
    let before = route.len() as i64 + if closed { at(last, n) } else { 0 };
    let descend = |order: &mut Vec<usize>| descend(order, at);
    let mut best: Vec<usize> = (0..m).collect();
    descend(&mut best);
    let mut best_length = length(&best);
    let inner = m - 2;
    for _ in 0..POLISH_KICKS {
        if stop.requested() {
            break;
        }
        let mut order = best.clone();
        if inner >= 8 {
            let mut cuts = [0usize; 3];
            for cut in &mut cuts {
                *cut = rng.random_range(2..=inner);
            }
            cuts.sort_unstable();
            let [a, b, c] = cuts;
            if a == b || b == c {
                continue;
            }
            // order[..a] + order[b..c] + order[a..b] + order[c..]: the start, the first
            // node after it and the last node before the end stay where they are.
            let mut kicked = order[..a].to_vec();
            kicked.extend_from_slice(&order[b..c]);
            kicked.extend_from_slice(&order[a..b]);
            kicked.extend_from_slice(&order[c..]);
            order = kicked;
        } else {
            let i = rng.random_range(1..=inner);
            let j = rng.random_range(1..=inner);
            order[i.min(j)..=i.max(j)].reverse();
        }
        descend(&mut order);
        let l = length(&order);
        if l <= best_length {
            (best, best_length) = (order, l);
        }
    }
    if best_length >= before {
        return None;
    }
    let mut walk = Vec::with_capacity(route.len());
    for w in best[..n].windows(2) {
        d.path_into(table, nodes[w[0]], nodes[w[1]], &mut walk);
    }
    Some(walk)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::plan::model::{Grid, Mission};

    /// A route through every free cell in a random order, walking shortest paths.
    fn shuffled_route(table: &MoveTable, seed: u64, d: &mut SearchBuffers) -> Vec<u32> {
        let mut cells: Vec<u32> = (1..table.n_free() as u32).collect();
        cells.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        let mut walk = Vec::new();
        let mut here = 0;
        for cell in cells {
            d.path_into(table, here, cell, &mut walk);
            here = cell;
        }
        walk
    }

    fn assert_covering_walk(table: &MoveTable, route: &[u32]) {
        let mut seen = vec![false; table.n_free()];
        seen[0] = true;
        let mut here = 0;
        for &cell in route {
            assert!(table.adjacent(here, cell), "{here} -> {cell} is no move");
            seen[cell as usize] = true;
            here = cell;
        }
        assert!(seen.iter().all(|&s| s), "a cell is left out");
    }

    #[test]
    fn improved_routes_are_shorter_covering_walks() {
        let map = "........\n..##....\n..#...#.\n......#.\n.####.#.\n........\n";
        let mission = Mission::new(Grid::parse(map).unwrap(), 1, &[]).unwrap();
        let table = MoveTable::new(mission.grid());
        let mut d = SearchBuffers::default();
        for seed in 0..20 {
            let route = shuffled_route(&table, seed, &mut d);
            for closed in [false, true] {
                let better = improve_route(&table, 0, &route, closed, &mut d, Stop::never())
                    .expect("a random order always improves");
                assert!(better.len() < route.len());
                assert_covering_walk(&table, &better);
                if closed {
                    // The flight back is part of the length that must not grow.
                    let mut back = |r: &[u32]| {
                        d.within(&table, *r.last().unwrap(), 0, u32::MAX).unwrap() as usize
                    };
                    assert!(better.len() + back(&better) < route.len() + back(&route));
                }
            }
        }
    }

    /// 2-opt as it was before it tried only the reversals that cut a jump: a full distance
    /// matrix, every pair tried.
    fn two_opt_every_pair(
        table: &MoveTable,
        start: u32,
        route: &[u32],
        closed: bool,
        search: &mut SearchBuffers,
    ) -> Option<Vec<u32>> {
        let nodes = first_visits(table.n_free(), start, route);
        let n = nodes.len();
        if !(4..=MAX_TWO_OPT + 1).contains(&n) {
            return None;
        }
        let rows: Vec<Vec<u32>> = nodes
            .iter()
            .map(|&from| crate::plan::model::graph::distances(table, &[from]))
            .collect();
        let d = |a: usize, b: usize| i64::from(rows[a][nodes[b] as usize]);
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
                    let delta = match successor(&order, j, closed) {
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
            walk.extend(search.shortest_path(table, nodes[pair[0]], nodes[pair[1]], |_| true)?);
        }
        (walk.len() < route.len()).then_some(walk)
    }

    #[test]
    fn two_opt_over_jumps_makes_the_reversals_of_two_opt_over_every_pair() {
        let mut search = SearchBuffers::default();
        let mut improved = 0;
        for seed in 0..12 {
            let grid = crate::plan::generate::random_field(14, 17, 0.1 + 0.02 * seed as f64, seed);
            let table = MoveTable::new(&grid);
            let start = (seed as u32 * 7) % table.n_free() as u32;
            let mut target = vec![true; table.n_free()];
            let greedy = greedy_route(&table, start, &mut target, &mut search, None, Stop::never());
            let reach = crate::plan::model::graph::distances(&table, &[start]);
            let mut cells: Vec<u32> = (0..table.n_free() as u32)
                .filter(|&c| c != start && reach[c as usize] != UNREACHABLE)
                .collect();
            cells.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
            let mut shuffled = Vec::new();
            let mut here = start;
            for cell in cells.into_iter().take(60) {
                search.path_into(&table, here, cell, &mut shuffled);
                here = cell;
            }
            for route in [&greedy, &shuffled] {
                for closed in [false, true] {
                    let expected = two_opt_every_pair(&table, start, route, closed, &mut search);
                    let got = two_opt(&table, start, route, closed, &mut search, Stop::never());
                    assert_eq!(got, expected, "field {seed}, closed {closed}");
                    improved += usize::from(got.is_some());
                }
            }
        }
        // Most routes tried get shorter, so the comparison covers many reversals.
        assert!(improved >= 24, "only {improved} of 48 routes improved");
    }

    /// The shortest order of `nodes` from `nodes[0]` (every other node once, with the
    /// flight back when `closed`), by dynamic programming over subsets.
    fn held_karp(table: &MoveTable, nodes: &[u32], closed: bool) -> u64 {
        let n = nodes.len();
        let rows: Vec<Vec<u32>> = nodes
            .iter()
            .map(|&from| crate::plan::model::graph::distances(table, &[from]))
            .collect();
        let d = |a: usize, b: usize| u64::from(rows[a][nodes[b] as usize]);
        let full = 1usize << (n - 1);
        // `best[set * n + last]`: the shortest walk from the start through `set`, ending
        // at `last`.
        let mut best = vec![u64::MAX; full * n];
        for last in 1..n {
            best[(1 << (last - 1)) * n + last] = d(0, last);
        }
        for set in 1..full {
            for last in 1..n {
                let here = best[set * n + last];
                if here == u64::MAX {
                    continue;
                }
                for next in (1..n).filter(|next| set & 1 << (next - 1) == 0) {
                    let to = (set | 1 << (next - 1)) * n + next;
                    best[to] = best[to].min(here + d(last, next));
                }
            }
        }
        (1..n)
            .map(|last| best[(full - 1) * n + last] + if closed { d(last, 0) } else { 0 })
            .min()
            .unwrap()
    }

    #[test]
    fn polished_routes_are_shortest_covering_walks_on_small_territories() {
        let mut search = SearchBuffers::default();
        let mut polished = 0;
        for seed in 0..24u64 {
            let grid = crate::plan::generate::random_field(6, 7, 0.15, seed);
            let table = MoveTable::new(&grid);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let start = rng.random_range(0..table.n_free() as u32);
            // A route through a few random cells in a random order.
            let reach = crate::plan::model::graph::distances(&table, &[start]);
            let mut cells: Vec<u32> = (0..table.n_free() as u32)
                .filter(|&c| c != start && reach[c as usize] != UNREACHABLE)
                .collect();
            if cells.len() < 8 {
                continue;
            }
            cells.shuffle(&mut rng);
            let mut route = Vec::new();
            let mut here = start;
            for &cell in &cells[..4 + seed as usize % 4] {
                search.path_into(&table, here, cell, &mut route);
                here = cell;
            }
            let nodes = first_visits(table.n_free(), start, &route);
            if nodes.len() > 14 {
                continue;
            }
            for closed in [false, true] {
                let back = |r: &[u32], d: &mut SearchBuffers| {
                    if closed {
                        d.within(&table, *r.last().unwrap(), start, u32::MAX)
                            .unwrap() as u64
                    } else {
                        0
                    }
                };
                let optimum = held_karp(&table, &nodes, closed);
                let mut kicks = ChaCha8Rng::seed_from_u64(seed);
                let length = match polish_route(
                    &table,
                    start,
                    &route,
                    closed,
                    &mut kicks,
                    &mut search,
                    Stop::never(),
                ) {
                    Some(walk) => {
                        let mut here = start;
                        for &cell in &walk {
                            assert!(table.adjacent(here, cell), "{here} -> {cell} is no move");
                            here = cell;
                        }
                        let covered = first_visits(table.n_free(), start, &walk);
                        assert!(nodes.iter().all(|node| covered.contains(node)));
                        let length = walk.len() as u64 + back(&walk, &mut search);
                        assert!(length < route.len() as u64 + back(&route, &mut search));
                        polished += 1;
                        length
                    }
                    None => route.len() as u64 + back(&route, &mut search),
                };
                assert_eq!(length, optimum, "seed {seed}, closed {closed}");
            }
        }
        assert!(polished >= 10, "only {polished} routes were polished");
    }
}
