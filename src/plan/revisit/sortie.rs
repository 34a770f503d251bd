//! Battery-limited sorties, as the territory search weighs them: a route cut into sorties
//! the way deconfliction flies it without conflicts (follow the route while the UAV can
//! still get home within its endurance, then fly home, change the battery, fly back to
//! where it stopped), and the epochs that takes.
//!
//! Deconfliction decides the real landings as it times the routes; this estimate only ranks
//! territories, so that those far from home get fewer cells.
//!
//! A territory is also flown as petals (`petal_route`): the cells in order of the fans of
//! the shortest paths from home (`fan_ranks`: by bearing from home, and behind an obstacle
//! by bearing from the corner the way turns round), or of the branches of those paths
//! (`tree_ranks`), cut into wedges, each a closed tour from home that fits one sortie,
//! flown out along one side of its wedge and back along the other, so that the flights
//! out and home cover new cells instead of crossing covered ones. The same wedges
//! come up again and again (in every balancing round and restart that leaves a UAV the same
//! cells), so a plan weighs each once (`Wedges`). Or a territory is flown farthest first
//! (`deep_petals`): each sortie out to the farthest cell still to cover, on while it can
//! get home, and back, out and home the ways that cover the most. No I/O here.

use std::collections::HashMap;
use std::sync::Mutex;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::deconflict::LAND;
use super::route::{greedy_route, improve_route};
use crate::plan::model::graph::{SearchBuffers, UNREACHABLE};
use crate::plan::model::{MoveTable, Stop};

/// A UAV's battery limits and the way home, for [`sortie_cost`].
pub(super) struct Battery<'a> {
    /// Its start, dense.
    pub(super) home: u32,
    /// Moves from its start to every dense cell.
    pub(super) home_moves: &'a [u32],
    /// The most epochs one sortie may last.
    pub(super) endurance: u32,
    /// The fewest epochs on the ground between two sorties.
    pub(super) swap: u32,
    /// It moves every `period` epochs.
    pub(super) period: u32,
}

/// The epochs, without conflicts, to fly `route` (the cells after the start) in sorties,
/// the last one ending on the start: every move takes `period` epochs, a sortie turns home
/// before a cell it could not get home from in time, and every landing but the last is
/// followed by the swap.
pub(super) fn sortie_cost(route: &[u32], battery: &Battery<'_>) -> u64 {
    let period = u64::from(battery.period.max(1));
    let endurance = u64::from(battery.endurance);
    let home_time = |cell: u32| u64::from(battery.home_moves[cell as usize]) * period;
    let mut epochs = 0u64;
    // Epochs since take-off; 0 on the ground (before the first move).
    let mut elapsed = 0u64;
    let mut position = battery.home;
    for &next in route {
        if next == position {
            continue;
        }
        if elapsed > 0 && elapsed + period + home_time(next) > endurance {
            // Home, the swap, and straight back out to `next`.
            epochs += home_time(position) + u64::from(battery.swap) + home_time(next);
            elapsed = home_time(next);
        } else {
            epochs += period;
            elapsed += period;
        }
        position = next;
    }
    epochs + home_time(position)
}

/// Wedges one to this many cells larger than the bisection's that a petal tries.
const PROBES: usize = 8;

/// The sorties of a route of petals (or of a route cut by [`LAND`]), each its cells from
/// the first move to its landing, in flight order.
pub(super) fn sorties(route: &[u32]) -> impl Iterator<Item = &[u32]> {
    route
        .split(|&cell| cell == LAND)
        .filter(|sortie| !sortie.is_empty())
}

/// The epochs a route of petals takes without conflicts: each sortie of `m` moves lasts
/// `(m - 1) period + 1` epochs, take-off to landing, and a swap follows all but the last.
pub(super) fn petal_cost(route: &[u32], period: u32, swap: u32) -> u64 {
    let period = u64::from(period.max(1));
    let mut total = 0u64;
    let mut flown = 0u64;
    for sortie in sorties(route) {
        total += (sortie.len() as u64 - 1) * period + 1;
        flown += 1;
    }
    total + flown.saturating_sub(1) * u64::from(swap)
}

/// A territory flown as petals: `order` (its dense cells, home excepted, as
/// [`by_rank`] lays them out) cut into wedges of consecutive cells, each the
/// largest whose closed tour from home takes at most `max_moves` moves; the cells a tour
/// flies over are left out of the wedges after it. The route is every tour in turn, each
/// ending on home and followed by [`LAND`]. `None` when a stop request
/// cut it short or some cell lies too far for a sortie of `max_moves` moves.
pub(super) fn petal_route(
    table: &MoveTable,
    home: u32,
    order: &[u32],
    max_moves: u64,
    wedges: &Wedges,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let mut target = vec![false; table.n_free()];
    let mut flown = vec![false; table.n_free()];
    let mut route = Vec::new();
    // The cells still to visit, in order: a cell an earlier sortie flew over is covered.
    let mut rest: Vec<u32> = order.to_vec();
    while !rest.is_empty() {
        if stop.requested() {
            return None;
        }
        // Whether the wedge of the next `len` cells fits in a sortie, as weighed before
        // or now. Shortening never lengthens a tour, so a greedy tour that fits is kept as
        // it is until its wedge is chosen, and only one that does not is shortened to see.
        let mut fitting = |len: usize| -> Option<bool> {
            let key = Wedges::key(home, max_moves, &rest[..len]);
            if let Some(fits) = wedges.fits(&key) {
                return Some(fits);
            }
            let greedy = greedy_petal(table, home, &key[2..], &mut target, search, stop)?;
            let end = greedy.last().copied().unwrap_or(home);
            let back = search.within(table, end, home, u32::MAX)?;
            let weighed = if greedy.len() as u64 + u64::from(back) <= max_moves {
                Some(Petal::Greedy(greedy))
            } else {
                let tour = finish_petal(table, home, greedy, search, stop)?;
                (tour.len() as u64 <= max_moves).then_some(Petal::Tour(tour))
            };
            let fits = weighed.is_some();
            wedges.put(key, weighed);
            Some(fits)
        };
        // The largest wedge that fits, by bisection: a wedge of one cell must fit (else a
        // cell lies too far for a sortie), and the tour's length grows with the wedge (near
        // enough: a greedy tour is not monotone, so the bisection finds a wedge that fits,
        // not always the largest).
        if !fitting(1)? {
            return None;
        }
        let mut fits = 1usize;
        let mut too_many = (rest.len() + 1).min(max_moves as usize + 1);
        while too_many - fits > 1 {
            let mid = fits + (too_many - fits) / 2;
            if fitting(mid)? {
                fits = mid;
            } else {
                too_many = mid;
            }
        }
        // The bisection may stop short where a greedy tour grows and shrinks again: a few
        // larger wedges get their chance.
        let mut larger = fits + 1;
        while larger <= (fits + PROBES).min(rest.len()) {
            if fitting(larger)? {
                fits = larger;
            }
            larger += 1;
        }
        let key = Wedges::key(home, max_moves, &rest[..fits]);
        let tour = match wedges.petal(&key) {
            Some(Petal::Tour(tour)) => tour,
            weighed => {
                let greedy = match weighed {
                    Some(Petal::Greedy(greedy)) => greedy,
                    _ => greedy_petal(table, home, &key[2..], &mut target, search, stop)?,
                };
                let tour = finish_petal(table, home, greedy, search, stop)?;
                wedges.put(key, Some(Petal::Tour(tour.clone())));
                tour
            }
        };
        for &cell in &tour {
            flown[cell as usize] = true;
        }
        route.extend_from_slice(&tour);
        route.push(LAND);
        rest = rest[fits..]
            .iter()
            .copied()
            .filter(|&cell| !flown[cell as usize])
            .collect();
    }
    Some(route)
}

/// A territory flown as petals from its far end: each sortie flies out to the cell still to
/// cover farthest from home, over the shortest way there that covers the most cells still
/// to cover, then on from cell to cell still to cover while it can get home in time (to a
/// neighbour with the fewest neighbours still to cover, so that it leaves no stray cells
/// behind, the farthest from home on ties; else to the nearest such cell it still has
/// time for), then home the shortest way that covers the most. The flights out and home of
/// the far sorties so cover the cells near home, which wedges cut by bearing or branch
/// leave to sorties of their own. The route is every sortie in turn, each ending on home
/// and followed by [`LAND`]. `home` is the UAV's start with its moves to every dense cell;
/// `ties` 0 breaks the last ties by slot order, any other value by draws seeded with it.
/// `None` when a stop request cut it short or some cell lies too far for a sortie of
/// `max_moves` moves.
pub(super) fn deep_petals(
    table: &MoveTable,
    (home, home_moves): (u32, &[u32]),
    territory: &[u32],
    max_moves: u64,
    ties: u64,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let mut draws = (ties > 0).then(|| ChaCha8Rng::seed_from_u64(ties));
    let mut todo = vec![false; table.n_free()];
    let mut left = 0usize;
    for &cell in territory {
        if cell != home && !todo[cell as usize] {
            if 2 * u64::from(home_moves[cell as usize]) > max_moves {
                return None;
            }
            todo[cell as usize] = true;
            left += 1;
        }
    }
    let mut ways = WaysHome::new(table.n_free());
    let mut route = Vec::new();
    let mut sortie = Vec::new();
    while left > 0 {
        if stop.requested() {
            return None;
        }
        let target = territory
            .iter()
            .copied()
            .filter(|&cell| todo[cell as usize])
            .max_by_key(|&cell| (home_moves[cell as usize], std::cmp::Reverse(cell)))?;
        sortie.clear();
        ways.best_into(table, home_moves, &todo, target, &mut sortie);
        sortie.pop();
        sortie.reverse();
        let mut fly = |cell: u32, todo: &mut [bool]| {
            if std::mem::take(&mut todo[cell as usize]) {
                left -= 1;
            }
        };
        for &cell in &sortie {
            fly(cell, &mut todo);
        }
        let mut at = target;
        let mut used = u64::from(home_moves[target as usize]);
        loop {
            let fits =
                |cell: u32, moves: u64| moves + u64::from(home_moves[cell as usize]) <= max_moves;
            let next = table
                .neighbours(at as usize)
                .iter()
                .copied()
                .filter(|&next| todo[next as usize] && fits(next, used + 1))
                .min_by_key(|&next| {
                    let open = table.marked_neighbours(next as usize, &todo);
                    let draw = draws.as_mut().map_or(0, |rng| rng.random::<u32>());
                    (open, std::cmp::Reverse(home_moves[next as usize]), draw)
                });
            if let Some(next) = next {
                sortie.push(next);
                fly(next, &mut todo);
                (at, used) = (next, used + 1);
                continue;
            }
            // The nearest cell still to cover that the sortie has time for, the farthest
            // from home among the nearest.
            let spare = max_moves - used;
            let mut found: Option<(u32, u32)> = None;
            // Only cells it could still fly home from: every cell on a shortest way to one
            // is such a cell too, so the search goes no farther than it need.
            let fits = |cell: u32, moves: u32| {
                u64::from(moves) + u64::from(home_moves[cell as usize]) <= spare
            };
            search.scan_levels_where(table, at, fits, |cell, moves| {
                if todo[cell as usize]
                    && found.is_none_or(|(_, best)| home_moves[cell as usize] > best)
                {
                    found = Some((cell, home_moves[cell as usize]));
                }
                found.is_some() || u64::from(moves) >= spare
            });
            let Some((next, _)) = found else { break };
            let from = sortie.len();
            search.trace_into(at, next, &mut sortie);
            used += (sortie.len() - from) as u64;
            for &cell in &sortie[from..] {
                fly(cell, &mut todo);
            }
            at = next;
        }
        let from = sortie.len();
        ways.best_into(table, home_moves, &todo, at, &mut sortie);
        sortie.remove(from);
        for &cell in &sortie[from..] {
            fly(cell, &mut todo);
        }
        debug_assert!(sortie.len() as u64 <= max_moves);
        route.extend_from_slice(&sortie);
        route.push(LAND);
    }
    Some(route)
}

/// The shortest ways home from a cell that cover the most cells still to cover, for
/// [`deep_petals`]: a count over the cells each one move nearer home than the last.
struct WaysHome {
    /// The cells on some shortest way home from the cell asked about, farthest first.
    cone: Vec<u32>,
    /// Per dense cell: the search that put it in `cone`.
    seen: Vec<u32>,
    stamp: u32,
    /// Per dense cell in `cone`: the most cells still to cover on a shortest way home
    /// from it (itself included), and its next cell on that way.
    best: Vec<(u32, u32)>,
}

impl WaysHome {
    fn new(n_free: usize) -> WaysHome {
        WaysHome {
            cone: Vec::new(),
            seen: vec![0; n_free],
            stamp: 0,
            best: vec![(0, 0); n_free],
        }
    }

    /// Appends to `walk` a shortest way from `from` home, `from` first and home last,
    /// that covers the most cells still to cover (`todo`); on ties, the first neighbour
    /// in slot order.
    fn best_into(
        &mut self,
        table: &MoveTable,
        home_moves: &[u32],
        todo: &[bool],
        from: u32,
        walk: &mut Vec<u32>,
    ) {
        self.stamp += 1;
        let stamp = self.stamp;
        self.cone.clear();
        self.cone.push(from);
        self.seen[from as usize] = stamp;
        let mut idx = 0;
        while idx < self.cone.len() {
            let cell = self.cone[idx];
            idx += 1;
            for &next in table.neighbours(cell as usize) {
                if home_moves[next as usize] + 1 == home_moves[cell as usize]
                    && self.seen[next as usize] != stamp
                {
                    self.seen[next as usize] = stamp;
                    self.cone.push(next);
                }
            }
        }
        // Nearest home first: every cell's nearer neighbours are done before it.
        for &cell in self.cone.iter().rev() {
            let own = u32::from(todo[cell as usize]);
            let onward = table
                .neighbours(cell as usize)
                .iter()
                .copied()
                .filter(|&next| {
                    self.seen[next as usize] == stamp
                        && home_moves[next as usize] + 1 == home_moves[cell as usize]
                })
                .fold(None, |best: Option<(u32, u32)>, next| {
                    let count = self.best[next as usize].0;
                    match best {
                        Some((most, _)) if most >= count => best,
                        _ => Some((count, next)),
                    }
                });
            self.best[cell as usize] = match onward {
                Some((count, next)) => (own + count, next),
                None => (own, cell),
            };
        }
        let mut at = from;
        walk.push(at);
        while home_moves[at as usize] > 0 {
            at = self.best[at as usize].1;
            walk.push(at);
        }
    }
}

/// A wedge's tour that fits in a sortie: greedy, to be shortened once the wedge is chosen,
/// or already shortened and closed.
#[derive(Clone)]
enum Petal {
    Greedy(Vec<u32>),
    Tour(Vec<u32>),
}

/// The most bytes [`Wedges`] keeps, keys, tours and their entries together; when full it
/// starts again empty.
pub(crate) const WEDGE_BYTES: usize = 16 << 20;

/// The bytes of one kept wedge besides its cells: its map entry and two allocations.
const WEDGE_ENTRY_BYTES: usize = 96;

/// A wedge's key (home, the sortie's most moves, its cells) to its tour, `None` where it
/// does not fit.
type WedgeMap = HashMap<Box<[u32]>, Option<Petal>>;

/// The wedges a plan has weighed: whether each fits in a sortie from its home, and its tour
/// when it does, shared by all the plan's restarts. A wedge's outcome depends on nothing
/// else, so the plans are the same whichever search weighed it first, and with the store
/// full, emptied or shared by any number of threads.
pub(super) struct Wedges {
    /// Keyed by home, the sortie's most moves, and the wedge's cells in order; `None`
    /// for a wedge that does not fit. With the bytes it holds.
    weighed: Mutex<(WedgeMap, usize)>,
    /// The most bytes it holds.
    capacity: usize,
}

impl Default for Wedges {
    fn default() -> Wedges {
        Wedges {
            weighed: Mutex::default(),
            capacity: WEDGE_BYTES,
        }
    }
}

impl Wedges {
    /// A store that holds at most `capacity` bytes.
    #[cfg(test)]
    fn with_capacity(capacity: usize) -> Wedges {
        Wedges {
            capacity,
            ..Wedges::default()
        }
    }

    /// The map, whether or not a thread panicked while holding it (every change to it is
    /// whole by the time a panic could come).
    fn lock(&self) -> std::sync::MutexGuard<'_, (WedgeMap, usize)> {
        self.weighed
            .lock()
            .unwrap_or_else(|poison| poison.into_inner())
    }

    fn key(home: u32, max_moves: u64, wedge: &[u32]) -> Box<[u32]> {
        let max_moves = u32::try_from(max_moves).unwrap_or(u32::MAX);
        [home, max_moves].iter().chain(wedge).copied().collect()
    }

    /// Whether a wedge weighed before fits; `None` if it was not weighed (or no longer kept).
    fn fits(&self, key: &[u32]) -> Option<bool> {
        self.lock().0.get(key).map(Option::is_some)
    }

    /// The tour of a wedge weighed before, if it fits and is still kept.
    fn petal(&self, key: &[u32]) -> Option<Petal> {
        self.lock().0.get(key).cloned().flatten()
    }

    fn put(&self, key: Box<[u32]>, petal: Option<Petal>) {
        let size = |key_len: usize, petal: &Option<Petal>| {
            let tour = match petal {
                Some(Petal::Greedy(tour) | Petal::Tour(tour)) => tour.capacity(),
                None => 0,
            };
            WEDGE_ENTRY_BYTES + 4 * (key_len + tour)
        };
        let key_len = key.len();
        let bytes = size(key_len, &petal);
        let mut weighed = self.lock();
        let (map, kept) = &mut *weighed;
        if *kept + bytes > self.capacity {
            map.clear();
            *kept = 0;
        }
        *kept += bytes;
        if let Some(old) = map.insert(key, petal) {
            *kept -= size(key_len, &old);
        }
    }
}

/// Every dense cell's rank in a depth-first walk of the shortest-path tree from `home`
/// (`home_moves` its moves to every cell; a cell's parent is its first neighbour one move
/// nearer home, and a cell's children go by bearing from home): cells of one branch have
/// consecutive ranks, so a run of ranks is a stretch of cells near one another by their
/// paths from home. Cells `home` does not reach keep the rank `u32::MAX`.
pub(super) fn tree_ranks(table: &MoveTable, home: u32, home_moves: &[u32]) -> Vec<u32> {
    let n = table.n_free();
    let by_angle = by_bearing(table, home, &(0..n as u32).collect::<Vec<u32>>());
    let mut children: Vec<Vec<u32>> = vec![Vec::new(); n];
    for &cell in &by_angle {
        let moves = home_moves[cell as usize];
        if moves == UNREACHABLE || moves == 0 {
            continue;
        }
        let parent = table
            .neighbours(cell as usize)
            .iter()
            .copied()
            .find(|&next| home_moves[next as usize].wrapping_add(1) == moves);
        if let Some(parent) = parent {
            children[parent as usize].push(cell);
        }
    }
    preorder_ranks(n, home, |cell| std::mem::take(&mut children[cell as usize]))
}

/// Every dense cell's rank in a depth-first walk from `root` that goes into the cells
/// `children(cell)` gives, in their order, before the cell's next sibling (each cell is
/// some one cell's child at most once); cells the walk never meets keep `u32::MAX`.
fn preorder_ranks(n: usize, root: u32, mut children: impl FnMut(u32) -> Vec<u32>) -> Vec<u32> {
    let mut ranks = vec![u32::MAX; n];
    let mut next_rank = 0u32;
    let mut stack = vec![root];
    while let Some(cell) = stack.pop() {
        ranks[cell as usize] = next_rank;
        next_rank += 1;
        stack.extend(children(cell).into_iter().rev());
    }
    ranks
}

/// The farthest, in rows or columns, that [`fan_ranks`] looks back along a straight line
/// for the corner a cell's way turned last: a cell farther from it turns there itself (a
/// bound on the work, and on open fields a fan of the plane is as good as one from home).
const FAN_SIGHT: i64 = 64;

/// Every dense cell's rank in the fans of the shortest paths from `home` (`home_moves`
/// its moves to every cell): a cell belongs to the fan of its way's last corner, the
/// corner of a neighbour one move nearer home when it sees that corner in a straight line
/// over free cells, else that neighbour itself (an obstacle's corner, where the way
/// turns); a fan's cells go by bearing from its corner (as [`by_bearing`] orders them),
/// each followed at once by its own fan. On an open field within `FAN_SIGHT` rows and
/// columns of home this is the order by bearing from home; behind an obstacle, the cells in its shadow fan out from the corner the way
/// turns round, so that a run of ranks is a thin wedge of the ways from home, flown out
/// along one side and back along the other, where the plain bearing cuts across obstacles
/// and the branches of [`tree_ranks`] give each sortie a whole subtree, near cells first.
/// Cells `home` does not reach keep the rank `u32::MAX`.
pub(super) fn fan_ranks(table: &MoveTable, home: u32, home_moves: &[u32]) -> Vec<u32> {
    let n = table.n_free();
    let mut by_distance: Vec<u32> = (0..n as u32)
        .filter(|&cell| home_moves[cell as usize] != UNREACHABLE)
        .collect();
    by_distance.sort_by_key(|&cell| (home_moves[cell as usize], cell));
    let mut corner = vec![u32::MAX; n];
    corner[home as usize] = home;
    let mut fans: Vec<Vec<u32>> = vec![Vec::new(); n];
    for &cell in &by_distance {
        let moves = home_moves[cell as usize];
        if moves == 0 {
            continue;
        }
        let mut parents = table
            .neighbours(cell as usize)
            .iter()
            .copied()
            .filter(|&next| home_moves[next as usize].wrapping_add(1) == moves)
            .peekable();
        let Some(&first) = parents.peek() else {
            continue;
        };
        let seen = parents
            .map(|parent| corner[parent as usize])
            .find(|&at| in_sight(table, at, cell));
        let at = seen.unwrap_or(first);
        corner[cell as usize] = at;
        fans[at as usize].push(cell);
    }
    preorder_ranks(n, home, |cell| {
        by_bearing(table, cell, &fans[cell as usize])
    })
}

/// Whether the straight line between the centres of dense cells `from` and `to` crosses
/// only free cells (sampled twice a row or column), within [`FAN_SIGHT`].
fn in_sight(table: &MoveTable, from: u32, to: u32) -> bool {
    let (a, b) = (table.cell(from as usize), table.cell(to as usize));
    let (row, col) = (a.row as i64, a.col as i64);
    let (dr, dc) = (b.row as i64 - row, b.col as i64 - col);
    let span = dr.abs().max(dc.abs());
    if span > FAN_SIGHT {
        return false;
    }
    let steps = 2 * span;
    // The nearest whole number to `origin + delta * i / steps`.
    let round = |origin: i64, delta: i64, i: i64| {
        (2 * (origin * steps + delta * i) + steps).div_euclid(2 * steps)
    };
    (1..steps).all(|i| {
        table
            .dense_at(round(row, dr, i), round(col, dc, i))
            .is_some()
    })
}

/// `cells` but `home` by their `ranks` (ties by cell), for [`petal_route`].
pub(super) fn by_rank(ranks: &[u32], home: u32, cells: &[u32]) -> Vec<u32> {
    let mut order: Vec<u32> = cells.iter().copied().filter(|&c| c != home).collect();
    order.sort_by_key(|&cell| (ranks[cell as usize], cell));
    order
}

/// `cells` by bearing from `home` (ties by distance, then cell), the first after the widest
/// gap between bearings, so that a wedge never wraps round the gap.
fn by_bearing(table: &MoveTable, home: u32, cells: &[u32]) -> Vec<u32> {
    let at = table.cell(home as usize);
    let mut keyed: Vec<(f64, usize, u32)> = cells
        .iter()
        .filter(|&&cell| cell != home)
        .map(|&cell| {
            let c = table.cell(cell as usize);
            let (dr, dc) = (c.row as f64 - at.row as f64, c.col as f64 - at.col as f64);
            (dr.atan2(dc), c.manhattan(at), cell)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let n = keyed.len();
    if n < 2 {
        return keyed.into_iter().map(|k| k.2).collect();
    }
    let widest = (0..n)
        .max_by(|&i, &j| {
            let gap = |k: usize| {
                let next = if k + 1 == n {
                    keyed[0].0 + std::f64::consts::TAU
                } else {
                    keyed[k + 1].0
                };
                next - keyed[k].0
            };
            gap(i).total_cmp(&gap(j)).then(j.cmp(&i))
        })
        .unwrap_or(n - 1);
    keyed.rotate_left((widest + 1) % n);
    keyed.into_iter().map(|k| k.2).collect()
}

/// A greedy tour from `home` over `wedge` (cells in petal order): over the wedge's first
/// half, then on over its second half; not yet home. `target` is all false on entry and
/// exit. `None` when a stop request cut it short.
fn greedy_petal(
    table: &MoveTable,
    home: u32,
    wedge: &[u32],
    target: &mut [bool],
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    let half = wedge.len().div_ceil(2);
    for &cell in &wedge[..half] {
        target[cell as usize] = true;
    }
    let mut tour = greedy_route(table, home, target, search, None, stop);
    let mut wanted = false;
    for &cell in &wedge[half..] {
        target[cell as usize] = true;
        wanted = true;
    }
    for &cell in &tour {
        target[cell as usize] = false;
    }
    if wanted {
        let from = tour.last().copied().unwrap_or(home);
        tour.extend(greedy_route(table, from, target, search, None, stop));
    }
    for &cell in wedge {
        target[cell as usize] = false;
    }
    (!stop.requested()).then_some(tour)
}

/// A wedge's closed tour from `home`, home included at its end: its greedy tour
/// ([`greedy_petal`]) shortened by 2-opt and Or-opt as a closed tour, then home. `None`
/// when a stop request cut it short.
fn finish_petal(
    table: &MoveTable,
    home: u32,
    mut tour: Vec<u32>,
    search: &mut SearchBuffers,
    stop: Stop<'_>,
) -> Option<Vec<u32>> {
    if let Some(shorter) = improve_route(table, home, &tour, true, search, stop) {
        tour = shorter;
    }
    if stop.requested() {
        return None;
    }
    let end = tour.last().copied().unwrap_or(home);
    if end != home {
        let mut back = Vec::new();
        search.path_into(table, end, home, &mut back);
        tour.extend(back);
    }
    Some(tour)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cost of `route` from cell 0, with `moves` the moves home from each cell.
    fn cost(route: &[u32], moves: &[u32], endurance: u32, swap: u32) -> u64 {
        sortie_cost(
            route,
            &Battery {
                home: 0,
                home_moves: moves,
                endurance,
                swap,
                period: 1,
            },
        )
    }

    /// The petals of `route`, each checked to be a closed walk from `home` of at most
    /// `max_moves` moves, and the cells they fly over.
    fn checked_petals<'r>(
        table: &MoveTable,
        home: u32,
        route: &'r [u32],
        max_moves: u64,
    ) -> (Vec<&'r [u32]>, Vec<bool>) {
        assert_eq!(route.last(), Some(&LAND));
        let petals: Vec<&[u32]> = sorties(route).collect();
        let mut seen = vec![false; table.n_free()];
        for petal in &petals {
            assert!(
                petal.len() as u64 <= max_moves,
                "{max_moves}: {}",
                petal.len()
            );
            assert_eq!(petal.last(), Some(&home));
            let mut at = home;
            for &cell in *petal {
                assert!(table.adjacent(at, cell), "{at} -> {cell}");
                seen[cell as usize] = true;
                at = cell;
            }
        }
        (petals, seen)
    }

    #[test]
    fn petals_cover_the_territory_in_closed_tours_that_fit_a_sortie() {
        use crate::plan::model::{Grid, MoveTable, Stop};
        use std::sync::atomic::AtomicBool;
        let grid = Grid::parse(&"..........\n".repeat(10)).unwrap();
        let table = MoveTable::new(&grid);
        let home = 0u32;
        let cells: Vec<u32> = (0..table.n_free() as u32).collect();
        let flag = AtomicBool::new(false);
        let mut search = SearchBuffers::default();
        // One store for all the calls, and one that holds a few wedges at a time.
        let (shared, small) = (Wedges::default(), Wedges::with_capacity(1500));
        for max_moves in [36u64, 40, 60, 200] {
            let mut petals_with = |wedges: &Wedges| {
                petal_route(
                    &table,
                    home,
                    &by_bearing(&table, home, &cells),
                    max_moves,
                    wedges,
                    &mut search,
                    Stop::new(&flag),
                )
                .unwrap()
            };
            let route = petals_with(&Wedges::default());
            // Wedges weighed before, or forgotten, give the same petals.
            for wedges in [&shared, &shared, &small, &small] {
                assert_eq!(petals_with(wedges), route, "{max_moves}");
            }
            let (petals, mut seen) = checked_petals(&table, home, &route, max_moves);
            seen[home as usize] = true;
            assert!(seen.iter().all(|&s| s), "{max_moves}");
            // 99 cells besides home, at most `max_moves - 1` new ones a sortie.
            assert!(petals.len() as u64 >= 99u64.div_ceil(max_moves - 1));
            assert_eq!(
                petal_cost(&route, 1, 5),
                petals.iter().map(|p| p.len() as u64).sum::<u64>() + 5 * (petals.len() as u64 - 1)
            );
        }
        // The farthest cell is 18 moves away: a sortie of 35 moves cannot fly there and back.
        assert_eq!(
            petal_route(
                &table,
                home,
                &by_bearing(&table, home, &cells),
                35,
                &Wedges::default(),
                &mut search,
                Stop::new(&flag)
            ),
            None
        );
    }

    #[test]
    fn farthest_first_petals_cover_the_territory_in_closed_tours_that_fit_a_sortie() {
        use crate::plan::generate;
        use crate::plan::model::graph::distances;
        use crate::plan::model::{MoveTable, Stop};
        use std::sync::atomic::AtomicBool;
        let flag = AtomicBool::new(false);
        let mut search = SearchBuffers::default();
        for seed in 0..4u64 {
            let grid = generate::random_field(16, 20, 0.2, seed);
            let table = MoveTable::new(&grid);
            let home = 0u32;
            let home_moves = distances(&table, &[home]);
            // Every other cell of the field, so that the sorties fly over cells of others.
            let territory: Vec<u32> = (1..table.n_free() as u32).step_by(2).collect();
            let farthest = territory
                .iter()
                .map(|&c| u64::from(home_moves[c as usize]))
                .max()
                .unwrap();
            for max_moves in [2 * farthest, 2 * farthest + 7, 5 * farthest] {
                let route = deep_petals(
                    &table,
                    (home, &home_moves),
                    &territory,
                    max_moves,
                    0,
                    &mut search,
                    Stop::new(&flag),
                )
                .unwrap();
                let (petals, seen) = checked_petals(&table, home, &route, max_moves);
                assert!(territory.iter().all(|&c| seen[c as usize]), "seed {seed}");
                // The first sortie flies out to the farthest cell.
                assert!(
                    petals[0]
                        .iter()
                        .any(|&c| u64::from(home_moves[c as usize]) == farthest)
                );
            }
            // A sortie one move too short for the farthest cell and back.
            let short = deep_petals(
                &table,
                (home, &home_moves),
                &territory,
                2 * farthest - 1,
                0,
                &mut search,
                Stop::new(&flag),
            );
            assert_eq!(short, None);
        }
    }

    #[test]
    fn farthest_first_petals_fly_two_arms_of_a_plus_a_sortie() {
        // Four arms of 5 cells round home, sorties of 20 moves: the flight on from the end
        // of one arm goes to the next arm, out to its end and home.
        use crate::plan::model::graph::distances;
        use crate::plan::model::{MoveTable, Stop};
        use std::sync::atomic::AtomicBool;
        let grid = crate::plan::generate::plus(5);
        let table = MoveTable::new(&grid);
        let home = table.dense_at(5, 5).unwrap() as u32;
        let home_moves = distances(&table, &[home]);
        let territory: Vec<u32> = (0..table.n_free() as u32).filter(|&c| c != home).collect();
        let flag = AtomicBool::new(false);
        let route = deep_petals(
            &table,
            (home, &home_moves),
            &territory,
            20,
            0,
            &mut SearchBuffers::default(),
            Stop::new(&flag),
        )
        .unwrap();
        assert_eq!(route.len(), 2 * (20 + 1));
        assert_eq!(petal_cost(&route, 1, 3), 2 * 20 + 3);
    }

    #[test]
    fn tree_ranks_give_every_branch_of_the_shortest_paths_a_run_of_ranks() {
        use crate::plan::model::MoveTable;
        use crate::plan::model::graph::distances;
        for seed in 0..3 {
            let grid = crate::plan::generate::random_field(17, 21, 0.3, seed);
            let table = MoveTable::new(&grid);
            let home = (seed as u32 * 37) % table.n_free() as u32;
            let moves = distances(&table, &[home]);
            let ranks = tree_ranks(&table, home, &moves);
            let n = table.n_free();
            // Every cell once, home first.
            let mut sorted = ranks.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..n as u32).collect::<Vec<u32>>(), "seed {seed}");
            assert_eq!(ranks[home as usize], 0);
            // A cell's parent: its first neighbour one move nearer home. A subtree's ranks
            // run from its root's rank, one after another.
            let parent: Vec<Option<u32>> = (0..n)
                .map(|cell| {
                    table
                        .neighbours(cell)
                        .iter()
                        .copied()
                        .find(|&next| moves[next as usize] + 1 == moves[cell])
                })
                .collect();
            let mut size = vec![1u32; n];
            let mut by_depth: Vec<usize> = (0..n).collect();
            by_depth.sort_by_key(|&cell| std::cmp::Reverse(moves[cell]));
            for &cell in &by_depth {
                if let Some(p) = parent[cell] {
                    size[p as usize] += size[cell];
                }
            }
            for cell in 0..n {
                if let Some(p) = parent[cell] {
                    let (rp, rc) = (ranks[p as usize], ranks[cell]);
                    assert!(
                        rp < rc && rc + size[cell] <= rp + size[p as usize],
                        "seed {seed}"
                    );
                }
            }
        }
    }

    #[test]
    fn fans_are_the_bearing_on_an_open_field_and_turn_round_corners() {
        use crate::plan::model::graph::distances;
        use crate::plan::model::{Grid, MoveTable};
        let grid = Grid::parse(&"............\n".repeat(12)).unwrap();
        let table = MoveTable::new(&grid);
        let all: Vec<u32> = (0..table.n_free() as u32).collect();
        for home in [0u32, 77, 143] {
            let ranks = fan_ranks(&table, home, &distances(&table, &[home]));
            assert_eq!(by_rank(&ranks, home, &all), by_bearing(&table, home, &all));
            assert_eq!(ranks[home as usize], 0);
        }
        // Home at the top left; row 1 is a wall but for its last cell. Row 0 goes out by
        // bearing, then the way turns down at its end and fans back along row 2 from the
        // corner it turns round.
        let grid = Grid::parse("..........\n#########.\n..........\n").unwrap();
        let table = MoveTable::new(&grid);
        let ranks = fan_ranks(&table, 0, &distances(&table, &[0]));
        let dense = |row: usize, col: usize| table.dense_at(row as i64, col as i64).unwrap();
        let mut expected = vec![dense(0, 0)];
        expected.extend((1..10).map(|col| dense(0, col)));
        expected.push(dense(1, 9));
        expected.extend((0..10).rev().map(|col| dense(2, col)));
        let mut by_ranks: Vec<usize> = (0..table.n_free()).collect();
        by_ranks.sort_by_key(|&cell| ranks[cell]);
        assert_eq!(by_ranks, expected);
        // Every cell once.
        let mut sorted = ranks.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..table.n_free() as u32).collect::<Vec<u32>>());
    }

    #[test]
    fn one_sortie_is_the_route_and_the_way_home() {
        assert_eq!(cost(&[1, 2, 3], &[0, 1, 2, 3], 6, 5), 6);
        assert_eq!(cost(&[1, 2, 3, 2, 1], &[0, 1, 2, 3], 6, 5), 6);
    }

    #[test]
    fn a_short_battery_lands_changes_and_flies_back_out() {
        // Home in the middle of a corridor: one side (4 epochs), the swap, the other side.
        let moves = [0, 1, 2, 1, 2];
        assert_eq!(cost(&[1, 2, 1, 0, 3, 4], &moves, 4, 5), 4 + 5 + 4);
        // Cut on the way back in: at 1 it cannot reach 2 and get home in time, so it lands,
        // swaps, and flies straight out to 2.
        let moves = [0, 1, 2, 3];
        assert_eq!(cost(&[1, 2, 3, 2, 1, 2, 3], &moves, 6, 1), 6 + 1 + 6);
    }
}
