//! Lower bounds on the makespan (epochs until every free cell is visited, and, with
//! return to start, every UAV is back).
//!
//! Every plan reports them: a plan whose epochs equal the lower bound is provably optimal.
//! No I/O here.

use super::graph::{MoveTable, UNREACHABLE, distances};
use super::mission::Mission;
use super::options::PlanOptions;

/// The reach bound is computed on missions of at most this many (free cell, UAV) pairs;
/// above, it is the largest of the other bounds (each of its searches is linear in the
/// pairs).
pub(crate) const REACH_MAX_PAIRS: usize = 16 << 20;

/// The timed bound is computed on missions of at most this many (free cell, UAV) pairs;
/// above, it is the largest of the other bounds (its flow network has an edge per pair and
/// a node per UAV, colour and move).
pub(crate) const TIMED_MAX_PAIRS: usize = 1 << 18;

/// The lower bounds of a mission, in epochs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bounds {
    /// Cell count: a UAV visits at most one new cell per move; without options this is
    /// `ceil((free - k) / k)`.
    pub count: u32,
    /// The largest, over free cells, of the BFS distance from the nearest start (there and
    /// back with return to start, times the UAV's period with speeds).
    pub distance: u32,
    /// Checkerboard parity: in `M` moves a UAV visits at most `floor(M/2) + 1` cells of its
    /// start's colour and `ceil(M/2)` of the other (`floor(M/2)` of each, its start
    /// included, on a closed walk); both colours must be covered.
    pub parity: u32,
    /// Reach: in `M` epochs a UAV visits only cells it can reach (and, with return to
    /// start, come back from) in time, and at most its parity capacities; the smallest `M`
    /// for which the free cells can be shared out among the UAVs under both limits (a
    /// transportation problem, solved as a maximum flow). At least the three above, and
    /// far above them where starts crowd together or cells lie far from most starts.
    /// (Above `REACH_MAX_PAIRS` = 2^24 (free cell, UAV) pairs, the largest of the others.)
    pub reach: u32,
    /// Release: a cell is first visited no earlier than the nearest UAV can get there (its
    /// release epoch), and each epoch adds at most one new cell per UAV that moves in it;
    /// so by epoch `t` at most `V(t) = min(R(t), V(t - 1) + m(t))` cells are visited, with
    /// `R(t)` the cells released by `t`, `m(t)` the UAVs that move in epoch `t` and `V(0)`
    /// the starts. The smallest `t` with `V(t)` = every free cell. It sees UAVs that start
    /// crowded together (a launch pad): they share few cells near the pad in the first
    /// epochs, where the count bound lets each of them visit a new cell every epoch.
    pub release: u32,
    /// Timed reach: a UAV's `m`-th move lands on a cell of its start's colour when `m` is
    /// even and of the other when odd, at most `m` moves from its start (and, with return
    /// to start, at most `M - m` moves from it when the walk has `M` moves); its cells
    /// are new ones at most once each. The smallest `M` for which every free cell can be
    /// given its own (UAV, move) slot under these rules (a transportation problem whose
    /// slots of one UAV and colour form a chain by distance, solved as a maximum flow).
    /// It joins the reach, parity and release bounds: UAVs serving the middle of a field
    /// spend their first moves flying there, and UAVs crowded on a pad share the cells
    /// near it. At least the five above. (Above `TIMED_MAX_PAIRS` = 2^18 (free cell, UAV)
    /// pairs, the largest of the others.)
    pub timed: u32,
    /// Sorties (0 without battery limits): a sortie of `L` epochs visits at most
    /// `L - 2r + 1` new cells at `r` or more moves from its UAV's start (it needs `r`
    /// epochs to get there and `r` to get back), and all sorties together visit at most the
    /// cells nearer than `r`; sorties of at most the endurance `E`, a swap of `s` between
    /// them, so in `T` epochs a UAV visits at most
    /// `min over r of near(r) + max over m of (min(m E, T - (m - 1) s) - m (2r - 1))` new
    /// cells, and never more than the cells within `E / 2` moves of its start (no sortie
    /// gets farther and back). The smallest `T` at which the UAVs together can visit every
    /// cell but the starts, and, on missions of up to `TIMED_MAX_PAIRS` (free cell, UAV)
    /// pairs, at which the cells can be shared out so that each goes to a UAV within `E / 2`
    /// moves of it and no UAV gets more than that many new cells at `r` or more moves from
    /// its start, for any `r` (a transportation problem whose nodes of one UAV form a chain
    /// by distance, solved as a maximum flow): it sees the cells that only a few UAVs reach.
    /// And no earlier than any UAV can land from the sorties that fly the cells only it
    /// reaches, counted on the tree of its cells by distance (`pocket_bound`): a sortie
    /// flies into one dead end and back out before it flies into the next.
    pub sortie: u32,
    /// The largest of the above.
    pub lower: u32,
}

impl Bounds {
    /// The bounds of the paper's setting: speed 1, no return to start.
    pub fn new(mission: &Mission) -> Bounds {
        Bounds::with_options(mission, &PlanOptions::default())
    }

    /// The bounds under plan options (return to start, UAV periods).
    pub(crate) fn with_options(mission: &Mission, options: &PlanOptions) -> Bounds {
        let grid = mission.grid();
        let n_uavs = mission.n_uavs();
        let n_free = grid.n_free();
        let periods: Vec<u64> = (0..n_uavs)
            .map(|uav| u64::from(options.period(uav)))
            .collect();
        let back = options.ends_home();

        // Distance: the nearest start counts in time, so weigh each start by its period.
        let mut distance = 0u64;
        let table = MoveTable::new(grid);
        let per_start: Vec<Vec<u32>> = mission
            .starts()
            .iter()
            .map(|&start| {
                let start = table.dense_of(grid.index(start)).expect("starts are free");
                distances(&table, &[start as u32])
            })
            .collect();
        // The arrival time of UAV `uav` at dense cell `cell` (there and back with return).
        let arrival = |uav: usize, cell: usize| -> Option<u64> {
            let moves = per_start[uav][cell];
            (moves != UNREACHABLE)
                .then(|| u64::from(moves) * periods[uav] * if back { 2 } else { 1 })
        };
        for cell in 0..table.n_free() {
            let best = (0..n_uavs)
                .filter_map(|uav| arrival(uav, cell))
                .min()
                .unwrap_or(0);
            distance = distance.max(best);
        }

        let mut per_colour = [0u64; 2];
        for cell in grid.free_cells() {
            per_colour[cell.colour()] += 1;
        }
        let colours: Vec<usize> = mission.starts().iter().map(|s| s.colour()).collect();
        // Cells of each colour UAV `uav` can visit in `epochs` epochs.
        let capacity = |uav: usize, epochs: u64| -> [u64; 2] {
            let moves = epochs / periods[uav];
            let (own, other) = if back {
                let half = moves / 2;
                (half.max(1), half)
            } else {
                (moves / 2 + 1, moves.div_ceil(2))
            };
            let mut caps = [0; 2];
            caps[colours[uav]] = own;
            caps[1 - colours[uav]] = other;
            caps
        };
        let totals = |epochs: u64| -> [u64; 2] {
            (0..n_uavs).fold([0, 0], |acc, uav| {
                let caps = capacity(uav, epochs);
                [acc[0] + caps[0], acc[1] + caps[1]]
            })
        };
        let n_free = n_free as u64;
        // A walk of `m` moves visits at most `m + 1` cells; a closed one at most `m` (and 1).
        let count = smallest(|epochs| {
            let cells: u64 = (0..n_uavs)
                .map(|uav| {
                    let moves = epochs / periods[uav];
                    if back { moves.max(1) } else { moves + 1 }
                })
                .sum();
            cells >= n_free
        });
        let parity = smallest(|epochs| {
            let caps = totals(epochs);
            caps[0] >= per_colour[0] && caps[1] >= per_colour[1]
        });
        // Each cell's arrival time from each start (there and back with return), in epochs.
        let pairs = if n_free as usize * n_uavs <= REACH_MAX_PAIRS {
            n_uavs
        } else {
            0
        };
        let reach_times: Vec<Vec<u64>> = (0..pairs)
            .map(|uav| {
                (0..table.n_free())
                    .map(|cell| arrival(uav, cell).unwrap_or(u64::MAX))
                    .collect()
            })
            .collect();
        let cell_colours: Vec<usize> = grid.free_cells().map(|c| c.colour()).collect();
        let floor = count.max(distance).max(parity);
        let reach = if n_free as usize * n_uavs <= REACH_MAX_PAIRS {
            smallest_from(floor, |epochs| {
                shareable(&reach_times, &cell_colours, epochs, |uav| {
                    capacity(uav, epochs)
                })
            })
        } else {
            floor
        };
        let release = release_bound(&per_start, &periods, n_free);
        let floor = floor.max(reach).max(release);
        let timed = if n_free as usize * n_uavs <= TIMED_MAX_PAIRS {
            let slots = Slots {
                per_start: &per_start,
                cell_colours: &cell_colours,
                start_colours: &colours,
                periods: &periods,
                back,
            };
            smallest_from(floor, |epochs| slots.fit(epochs))
        } else {
            floor
        };
        let sortie = options.sorties().map_or(0, |limits| {
            let endurance = |uav: usize| limits.endurance(uav);
            sortie_bound(&per_start, endurance, limits.swap()).max(pocket_bound(
                &table,
                &per_start,
                endurance,
                limits.swap(),
            ))
        });
        let clamp = |value: u64| u32::try_from(value).unwrap_or(u32::MAX);
        let (count, distance, parity, reach, release, timed, sortie) = (
            clamp(count),
            clamp(distance),
            clamp(parity),
            clamp(reach),
            clamp(release),
            clamp(timed),
            clamp(sortie),
        );
        Bounds {
            count,
            distance,
            parity,
            reach,
            release,
            timed,
            sortie,
            lower: count
                .max(distance)
                .max(parity)
                .max(reach)
                .max(release)
                .max(timed)
                .max(sortie),
        }
    }
}

/// The sortie bound (see [`Bounds::sortie`]) from each UAV's move distances to every dense
/// cell, its endurance and the swap, all in epochs. On missions of up to `TIMED_MAX_PAIRS`
/// (free cell, UAV) pairs, it also shares the cells out among the UAVs that can reach them
/// (`Sorties::fit`).
fn sortie_bound(per_start: &[Vec<u32>], endurance: impl Fn(usize) -> u32, swap: u32) -> u64 {
    let sorties = Sorties::new(per_start, endurance, swap);
    if sorties.new_cells.is_empty() {
        return 0;
    }
    let pooled = smallest(|epochs| sorties.pooled(epochs));
    let pairs = per_start.first().map_or(0, Vec::len) * per_start.len();
    if pairs > TIMED_MAX_PAIRS {
        return pooled;
    }
    // Each UAV's chain ends at its farthest cell within `E / 2` moves: nodes beyond would
    // carry no flow.
    let max_r: Vec<usize> = (0..per_start.len())
        .map(|uav| {
            let half = (sorties.uavs[uav].0 / 2) as usize;
            sorties
                .new_cells
                .iter()
                .map(|&cell| per_start[uav][cell])
                .filter(|&d| d != UNREACHABLE && d as usize <= half)
                .max()
                .map_or(0, |d| d as usize)
        })
        .collect();
    let Some(groups) = groups_by_reach(
        per_start,
        sorties.new_cells.iter().copied(),
        |_| (),
        |uav, _, d| d as usize <= max_r[uav],
    ) else {
        return u64::from(u32::MAX);
    };
    smallest_from(pooled, |epochs| sorties.fit(&groups, &max_r, epochs))
}

/// A mission's UAVs under battery limits, for the sortie bound.
struct Sorties {
    /// The dense cells that are no UAV's start (a start is visited at epoch 0).
    new_cells: Vec<usize>,
    /// Per UAV: its endurance, `near[r]` (its cells at 1 to `r - 1` moves, for every `r`
    /// with `2r - 1 <= E`: beyond, a sortie reaches no cell at `r` moves and back, and a
    /// larger `r` only loosens the bound) and its reach (its cells within `E / 2` moves).
    uavs: Vec<(u64, Vec<u64>, u64)>,
    swap: u64,
}

impl Sorties {
    fn new(per_start: &[Vec<u32>], endurance: impl Fn(usize) -> u32, swap: u32) -> Self {
        let n_cells = per_start.first().map_or(0, Vec::len);
        let new_cells: Vec<usize> = (0..n_cells)
            .filter(|&cell| per_start.iter().all(|moves| moves[cell] != 0))
            .collect();
        let uavs = per_start
            .iter()
            .enumerate()
            .map(|(uav, moves)| {
                let endurance = u64::from(endurance(uav));
                // Past the farthest cell `near(r)` holds every reached cell, no fewer than
                // `reach`: such `r` never bind, so the arrays end there, whatever `E`.
                let farthest = moves.iter().filter(|&&d| d != UNREACHABLE).max();
                let farthest = farthest.map_or(0, |&d| d as usize);
                let max_r = (endurance.div_ceil(2) as usize).min(farthest + 1);
                let mut at = vec![0u64; max_r + 1];
                for &d in moves {
                    if d != UNREACHABLE && (d as usize) < at.len() {
                        at[d as usize] += 1;
                    }
                }
                let mut near = vec![0u64; max_r + 1];
                for r in 2..=max_r {
                    near[r] = near[r - 1] + at[r - 1];
                }
                // Every cell a UAV visits lies on a sortie there and back: at most `E / 2`
                // moves from its start, so it visits at most those cells.
                let reach = (1..at.len())
                    .filter(|&d| 2 * d as u64 <= endurance)
                    .map(|d| at[d])
                    .sum::<u64>();
                (endurance, near, reach)
            })
            .collect();
        Sorties {
            new_cells,
            uavs,
            swap: u64::from(swap),
        }
    }

    /// The most new cells UAV `uav` can visit in `epochs` epochs at `r` or more moves from
    /// its start: a sortie of `L` epochs visits at most `L - 2r + 1` of them, and `m`
    /// sorties fly at most `min(m E, epochs - (m - 1) s)` epochs.
    fn far(&self, uav: usize, epochs: u64, r: usize) -> u64 {
        let (endurance, swap) = (self.uavs[uav].0, self.swap);
        let lost = 2 * r as u64 - 1;
        // Full sorties pay while they fit; past that each one more only costs: the best
        // count is where `m E` meets the time left, or one above.
        let fit = (epochs + swap) / (endurance + swap);
        [fit, fit + 1]
            .into_iter()
            .filter(|&m| m >= 1 && (m - 1) * swap <= epochs)
            .map(|m| {
                (m * endurance)
                    .min(epochs - (m - 1) * swap)
                    .saturating_sub(m * lost)
            })
            .max()
            .unwrap_or(0)
    }

    /// Whether the UAVs together can visit every new cell in `epochs` epochs, each at most
    /// `min(reach, min over r of near(r) + far(r))` of them, whichever cells those are.
    fn pooled(&self, epochs: u64) -> bool {
        let capacity = |uav: usize| -> u64 {
            let (_, near, reach) = &self.uavs[uav];
            let mut best = *reach;
            for (r, &near) in near.iter().enumerate().skip(1) {
                best = best.min(near + self.far(uav, epochs, r));
            }
            best
        };
        (0..self.uavs.len()).map(capacity).sum::<u64>() >= self.new_cells.len() as u64
    }

    /// Whether every new cell can go to a UAV that reaches it (within `E / 2` moves) with
    /// no UAV taking more than `far(r)` cells at `r` or more moves from its start, for any
    /// `r`, in `epochs` epochs: a maximum flow. Nodes: the source, the sink, one per group
    /// of cells with the same distances, then per UAV one per distance `1..=max_r`; a group
    /// feeds, for every UAV that reaches it, the node of its distance; the node of
    /// distance `r` passes on to `r - 1` (the node of 1 to the sink) at most `far(r)`.
    /// `groups` are the new cells by their moves from each start within `max_r[uav]`,
    /// each UAV's farthest new cell within `E / 2` moves ([`groups_by_reach`]).
    fn fit(&self, groups: &[ReachGroup<()>], max_r: &[usize], epochs: u64) -> bool {
        let n_uavs = self.uavs.len();
        // Node of UAV `uav` at distance `r >= 1`: `first[uav] + r - 1`.
        let mut first = vec![0usize; n_uavs];
        let mut nodes = 2 + groups.len();
        for uav in 0..n_uavs {
            first[uav] = nodes;
            nodes += max_r[uav];
        }
        let mut flow = MaxFlow::new(nodes);
        for (g, (((), reach), cells)) in groups.iter().enumerate() {
            flow.edge(0, 2 + g, *cells);
            for (uav, &d) in reach.iter().enumerate() {
                if d != UNREACHABLE {
                    flow.edge(2 + g, first[uav] + d as usize - 1, *cells);
                }
            }
        }
        for uav in 0..n_uavs {
            for r in 1..=max_r[uav] {
                let node = first[uav] + r - 1;
                let onward = if r == 1 { 1 } else { node - 1 };
                flow.edge(node, onward, self.far(uav, epochs, r));
            }
        }
        flow.max_flow(0, 1) >= self.new_cells.len() as u64
    }
}

/// The pocket part of the sortie bound (see [`Bounds::sortie`]): the latest any UAV can
/// land from the sorties that fly the cells only it reaches, from each UAV's move
/// distances to every dense cell, its endurance and the swap, all in epochs.
///
/// A UAV's cells within `E / 2` moves form a tree by distance: a node is a connected part
/// of the cells at `r` or more moves (its level `r`), its children the parts at `r + 1`
/// or more inside it, and its layer the node's cells at exactly `r`. Moves change the
/// distance by one, so a sortie that enters a node enters through its layer, comes back
/// to the layer after each child it flies into, and leaves through the layer: it is at
/// least `1 + k` epochs in the layer when it flies into `k` children, and at most
/// `E + 1 - 2r` epochs in the node (it needs `r` to get there and `r` to get back).
/// With `n` sorties into a node, `P` epochs in it, and the sums over its children:
/// `P >= sum P_child + max(w, n + sum n_child)`, with `w` the layer's cells that only
/// this UAV reaches, and `n (E + 1 - 2r) >= P`, `n >= n_child`, `n >= 1` where such
/// cells lie in the node. The smallest such `n` and `P`, children first, bound every
/// plan's (each is monotone in its children's). At the root, the start, `n` is the
/// number of sorties `m`, and the UAV lands no earlier than `P - m + (m - 1) s`.
///
/// It sees what the sortie bound's flow does not: a sortie flies into one dead end and
/// out again before the next, however close their far cells lie by distance from home.
fn pocket_bound(
    table: &MoveTable,
    per_start: &[Vec<u32>],
    endurance: impl Fn(usize) -> u32,
    swap: u32,
) -> u64 {
    let n_cells = table.n_free();
    let halves: Vec<u32> = (0..per_start.len()).map(|uav| endurance(uav) / 2).collect();
    // Per cell, the one UAV that reaches it within half its endurance, if only one does
    // (a start is visited at epoch 0 and is no UAV's own).
    let sole: Vec<Option<usize>> = (0..n_cells)
        .map(|cell| {
            if per_start.iter().any(|moves| moves[cell] == 0) {
                return None;
            }
            let mut reaching =
                (0..per_start.len()).filter(|&uav| per_start[uav][cell] <= halves[uav]);
            match (reaching.next(), reaching.next()) {
                (Some(uav), None) => Some(uav),
                _ => None,
            }
        })
        .collect();
    // Union-find over the dense cells, and per part's root its node so far.
    let mut parent: Vec<u32> = vec![0; n_cells];
    let mut node: Vec<PocketNode> = vec![PocketNode::default(); n_cells];
    let mut by_level: Vec<Vec<u32>> = Vec::new();
    let mut latest = 0u64;
    for (uav, moves) in per_start.iter().enumerate() {
        if !sole.contains(&Some(uav)) {
            continue;
        }
        let half = halves[uav];
        by_level.iter_mut().for_each(Vec::clear);
        by_level.resize(half as usize + 1, Vec::new());
        for (cell, &d) in moves.iter().enumerate() {
            if d <= half {
                by_level[d as usize].push(cell as u32);
            }
        }
        let mut home = PocketNode::default();
        for r in (0..=half).rev() {
            let layer = &by_level[r as usize];
            for &cell in layer {
                parent[cell as usize] = cell;
                node[cell as usize] = PocketNode {
                    cells: u64::from(sole[cell as usize] == Some(uav)),
                    ..PocketNode::default()
                };
            }
            for &cell in layer {
                for &next in table.neighbours(cell as usize) {
                    if (r..=half).contains(&moves[next as usize]) {
                        let (a, b) = (find(&mut parent, cell), find(&mut parent, next));
                        if a != b {
                            parent[a as usize] = b;
                            let merged = node[a as usize];
                            node[b as usize].absorb(merged);
                        }
                    }
                }
            }
            // Every part of the cells at `r + 1` or more holds a cell next to one at `r`
            // (on its shortest way home), so the parts with a cell in this layer are all
            // the nodes of level `r`.
            let cap = u64::from(endurance(uav)) + 1 - 2 * u64::from(r);
            let mut roots: Vec<u32> = layer.iter().map(|&cell| find(&mut parent, cell)).collect();
            roots.sort_unstable();
            roots.dedup();
            for root in roots {
                node[root as usize] = node[root as usize].finish(cap);
                home = node[root as usize];
            }
        }
        // At level 0 the one node is the start's: its sorties are the UAV's.
        let (m, positions) = (home.sum_n, home.sum_p);
        if m > 0 {
            latest = latest.max(positions - m + (m - 1) * u64::from(swap));
        }
    }
    latest
}

/// A node of a UAV's distance tree in [`pocket_bound`], while its level is built: the
/// sums over its children of the epochs in them and the sorties into them, the most
/// sorties into one child, and its layer's cells that only this UAV reaches. Once built
/// (`finish`), it reads as a child of its parent: `P` and `n` in both sums and the most.
#[derive(Clone, Copy, Default)]
struct PocketNode {
    sum_p: u64,
    sum_n: u64,
    max_n: u64,
    cells: u64,
}

impl PocketNode {
    fn absorb(&mut self, other: PocketNode) {
        self.sum_p += other.sum_p;
        self.sum_n += other.sum_n;
        self.max_n = self.max_n.max(other.max_n);
        self.cells += other.cells;
    }

    /// The node's fewest sorties and epochs, for at most `cap` epochs a sortie in it, as
    /// a child of its parent.
    fn finish(self, cap: u64) -> PocketNode {
        let (n, p) = if self.sum_p == 0 && self.cells == 0 {
            (0, 0)
        } else {
            // `n cap >= sum_p + cells` and `n (cap - 1) >= sum_p + sum_n`; a node with
            // children lies below `E / 2`, so `cap >= 2` there.
            let mut n = self
                .max_n
                .max(1)
                .max((self.sum_p + self.cells).div_ceil(cap));
            if self.sum_p + self.sum_n > 0 {
                n = n.max((self.sum_p + self.sum_n).div_ceil(cap.saturating_sub(1).max(1)));
            }
            (n, self.sum_p + self.cells.max(n + self.sum_n))
        };
        PocketNode {
            sum_p: p,
            sum_n: n,
            max_n: n,
            cells: 0,
        }
    }
}

/// The root of `cell`'s part, halving the path on the way.
fn find(parent: &mut [u32], mut cell: u32) -> u32 {
    while parent[cell as usize] != cell {
        let up = parent[parent[cell as usize] as usize];
        parent[cell as usize] = up;
        cell = up;
    }
    cell
}

/// The release bound (see [`Bounds::release`]) from each UAV's move distances to every
/// dense cell and its period, for `n_free` cells.
fn release_bound(per_start: &[Vec<u32>], periods: &[u64], n_free: u64) -> u64 {
    // Cells by release epoch: the earliest any UAV can be there.
    let mut released_at: Vec<u64> = Vec::new();
    let n_cells = per_start.first().map_or(0, Vec::len);
    for cell in 0..n_cells {
        let release = per_start
            .iter()
            .zip(periods)
            .filter(|(moves, _)| moves[cell] != UNREACHABLE)
            .map(|(moves, &period)| u64::from(moves[cell]) * period)
            .min();
        let Some(release) = release.and_then(|r| usize::try_from(r).ok()) else {
            continue;
        };
        if released_at.len() <= release {
            released_at.resize(release + 1, 0);
        }
        released_at[release] += 1;
    }
    // UAVs per period, for the movers of an epoch.
    let mut per_period: Vec<(u64, u64)> = Vec::new();
    for &period in periods {
        match per_period.iter_mut().find(|(p, _)| *p == period) {
            Some((_, count)) => *count += 1,
            None => per_period.push((period, 1)),
        }
    }
    let (mut released, mut visited) = (0u64, 0u64);
    for epoch in 0u64.. {
        released += usize::try_from(epoch)
            .ok()
            .and_then(|e| released_at.get(e))
            .copied()
            .unwrap_or(0);
        visited = if epoch == 0 {
            released
        } else {
            let movers: u64 = per_period
                .iter()
                .filter(|(period, _)| epoch % period == 0)
                .map(|(_, count)| count)
                .sum();
            released.min(visited + movers)
        };
        // Cells no UAV reaches (none, in a valid mission) never count against the bound.
        if visited >= n_free.min(released_at.iter().sum()) {
            return epoch;
        }
    }
    unreachable!("the epochs run until every released cell is visited")
}

/// Whether every free cell can go to a UAV that reaches it within `epochs` (per
/// `reach_times[uav][cell]`) without any UAV taking more cells of a colour than
/// `capacity(uav)` allows. Cells that the same UAVs reach, of one colour, form one supply
/// node, so the flow network stays small however large the map.
fn shareable(
    reach_times: &[Vec<u64>],
    cell_colours: &[usize],
    epochs: u64,
    capacity: impl Fn(usize) -> [u64; 2],
) -> bool {
    let n_uavs = reach_times.len();
    let words = n_uavs.div_ceil(64);
    let mut groups: std::collections::HashMap<(Vec<u64>, usize), u64> = Default::default();
    let mut mask = vec![0u64; words];
    for (cell, &colour) in cell_colours.iter().enumerate() {
        mask.fill(0);
        for (uav, times) in reach_times.iter().enumerate() {
            if times[cell] <= epochs {
                mask[uav / 64] |= 1 << (uav % 64);
            }
        }
        if mask.iter().all(|&w| w == 0) {
            return false;
        }
        *groups.entry((mask.clone(), colour)).or_default() += 1;
    }
    // Nodes: source 0, sink 1, one per group, then one per (UAV, colour).
    let mut groups: Vec<_> = groups.into_iter().collect();
    groups.sort_unstable();
    let mut flow = MaxFlow::new(2 + groups.len() + 2 * n_uavs);
    let uav_node = |uav: usize, colour: usize| 2 + groups.len() + 2 * uav + colour;
    for (g, ((mask, colour), cells)) in groups.iter().enumerate() {
        flow.edge(0, 2 + g, *cells);
        for uav in 0..n_uavs {
            if mask[uav / 64] >> (uav % 64) & 1 == 1 {
                flow.edge(2 + g, uav_node(uav, *colour), *cells);
            }
        }
    }
    for uav in 0..n_uavs {
        let caps = capacity(uav);
        for (colour, &cap) in caps.iter().enumerate() {
            flow.edge(uav_node(uav, colour), 1, cap);
        }
    }
    flow.max_flow(0, 1) >= cell_colours.len() as u64
}

/// A mission's (UAV, move) slots for the timed bound (see [`Bounds::timed`]).
struct Slots<'a> {
    /// Per UAV, its move distance to every dense cell.
    per_start: &'a [Vec<u32>],
    cell_colours: &'a [usize],
    start_colours: &'a [usize],
    periods: &'a [u64],
    back: bool,
}

impl Slots<'_> {
    /// How far from its start a UAV's move `m` of `moves` may land, or `None` when that
    /// move can visit no new cell (the last move of a closed walk lands on its start; a
    /// closed walk on the checkerboard has an even number of moves).
    fn level(&self, moves: u64, m: u64) -> Option<u64> {
        let moves = if self.back { moves - moves % 2 } else { moves };
        if !self.back {
            Some(m)
        } else if m == 0 {
            Some(0)
        } else if m < moves {
            Some(m.min(moves - m))
        } else {
            None
        }
    }

    /// Whether every free cell gets its own slot within `epochs` epochs. Nodes: the source,
    /// the sink, one per group of cells with the same colour and distances, then per UAV
    /// and colour one per distance `0..=L`; a group feeds, for every UAV, the node of its
    /// distance; the node of distance `r` passes flow on to `r + 1` without limit (a slot
    /// that may reach farther serves nearer cells too) and to the sink as many as the
    /// UAV's slots of that colour whose farthest cell is exactly `r` moves away.
    fn fit(&self, epochs: u64) -> bool {
        let n_uavs = self.per_start.len();
        // Per UAV: its moves, and per colour the slots at each level.
        let mut levels: Vec<[Vec<u64>; 2]> = Vec::with_capacity(n_uavs);
        for uav in 0..n_uavs {
            let moves = epochs / self.periods[uav];
            let mut at: [Vec<u64>; 2] = [Vec::new(), Vec::new()];
            for m in 0..=moves {
                let Some(level) = self.level(moves, m) else {
                    continue;
                };
                let colour = (self.start_colours[uav] + (m % 2) as usize) % 2;
                let level = level as usize;
                if at[colour].len() <= level {
                    at[colour].resize(level + 1, 0);
                }
                at[colour][level] += 1;
            }
            levels.push(at);
        }
        let colours = self.cell_colours;
        let Some(groups) = groups_by_reach(
            self.per_start,
            0..colours.len(),
            |cell| colours[cell],
            |uav, cell, d| (d as usize) < levels[uav][colours[cell]].len(),
        ) else {
            return false;
        };
        let mut first = vec![[0usize; 2]; n_uavs];
        let mut nodes = 2 + groups.len();
        for uav in 0..n_uavs {
            for colour in 0..2 {
                first[uav][colour] = nodes;
                nodes += levels[uav][colour].len();
            }
        }
        let mut flow = MaxFlow::new(nodes);
        for (g, ((colour, reach), cells)) in groups.iter().enumerate() {
            flow.edge(0, 2 + g, *cells);
            for (uav, &d) in reach.iter().enumerate() {
                if d != UNREACHABLE {
                    flow.edge(2 + g, first[uav][*colour] + d as usize, *cells);
                }
            }
        }
        let unlimited = self.cell_colours.len() as u64;
        for uav in 0..n_uavs {
            for colour in 0..2 {
                let at = &levels[uav][colour];
                for (level, &slots) in at.iter().enumerate() {
                    let node = first[uav][colour] + level;
                    if slots > 0 {
                        flow.edge(node, 1, slots);
                    }
                    if level + 1 < at.len() {
                        flow.edge(node, node + 1, unlimited);
                    }
                }
            }
        }
        flow.max_flow(0, 1) >= self.cell_colours.len() as u64
    }
}

/// A group of cells for [`groups_by_reach`]: its tag and the moves to it from every UAV's
/// start, and how many cells it has.
type ReachGroup<T> = ((T, Vec<u32>), u64);

/// `cells` grouped by their moves from every UAV's start (kept where `reaches(uav, cell,
/// moves)` holds, [`UNREACHABLE`] elsewhere) and by `tag(cell)`, each group with its cell
/// count, in key order; `None` when some cell has no UAV that reaches it. The flow
/// networks of the bounds need one supply node per group, not per cell.
fn groups_by_reach<T: Ord + std::hash::Hash>(
    per_start: &[Vec<u32>],
    cells: impl Iterator<Item = usize>,
    tag: impl Fn(usize) -> T,
    reaches: impl Fn(usize, usize, u32) -> bool,
) -> Option<Vec<ReachGroup<T>>> {
    let mut groups: std::collections::HashMap<(T, Vec<u32>), u64> = Default::default();
    for cell in cells {
        let reach: Vec<u32> = per_start
            .iter()
            .enumerate()
            .map(|(uav, moves)| {
                let d = moves[cell];
                if d != UNREACHABLE && reaches(uav, cell, d) {
                    d
                } else {
                    UNREACHABLE
                }
            })
            .collect();
        if reach.iter().all(|&d| d == UNREACHABLE) {
            return None;
        }
        *groups.entry((tag(cell), reach)).or_default() += 1;
    }
    let mut groups: Vec<_> = groups.into_iter().collect();
    groups.sort_unstable();
    Some(groups)
}

/// Dinic's maximum flow on a small network.
struct MaxFlow {
    /// Per node: indices into `edges`.
    adjacent: Vec<Vec<usize>>,
    /// (to, remaining capacity); edge `e ^ 1` is the reverse of `e`.
    edges: Vec<(usize, u64)>,
}

impl MaxFlow {
    fn new(nodes: usize) -> MaxFlow {
        MaxFlow {
            adjacent: vec![Vec::new(); nodes],
            edges: Vec::new(),
        }
    }

    fn edge(&mut self, from: usize, to: usize, capacity: u64) {
        self.adjacent[from].push(self.edges.len());
        self.edges.push((to, capacity));
        self.adjacent[to].push(self.edges.len());
        self.edges.push((from, 0));
    }

    fn max_flow(&mut self, source: usize, sink: usize) -> u64 {
        let n = self.adjacent.len();
        let mut total = 0;
        loop {
            let mut level = vec![u32::MAX; n];
            level[source] = 0;
            let mut queue = std::collections::VecDeque::from([source]);
            while let Some(node) = queue.pop_front() {
                for &e in &self.adjacent[node] {
                    let (to, cap) = self.edges[e];
                    if cap > 0 && level[to] == u32::MAX {
                        level[to] = level[node] + 1;
                        queue.push_back(to);
                    }
                }
            }
            if level[sink] == u32::MAX {
                return total;
            }
            let mut next = vec![0usize; n];
            loop {
                let pushed = self.push(source, sink, &level, &mut next);
                if pushed == 0 {
                    break;
                }
                total += pushed;
            }
        }
    }

    /// One augmenting path along level-increasing edges, found without recursion (chains
    /// of the timed bound make paths as long as a UAV's moves).
    fn push(&mut self, source: usize, sink: usize, level: &[u32], next: &mut [usize]) -> u64 {
        let mut path: Vec<usize> = Vec::new();
        let mut node = source;
        loop {
            if node == sink {
                let pushed = path.iter().map(|&e| self.edges[e].1).min().unwrap_or(0);
                for &e in &path {
                    self.edges[e].1 -= pushed;
                    self.edges[e ^ 1].1 += pushed;
                }
                return pushed;
            }
            let mut advanced = false;
            while next[node] < self.adjacent[node].len() {
                let e = self.adjacent[node][next[node]];
                let (to, cap) = self.edges[e];
                if cap > 0 && level[to] == level[node] + 1 {
                    path.push(e);
                    node = to;
                    advanced = true;
                    break;
                }
                next[node] += 1;
            }
            if !advanced {
                // A dead end: back up and skip the edge that led here.
                let Some(e) = path.pop() else {
                    return 0;
                };
                node = self.edges[e ^ 1].0;
                next[node] += 1;
            }
        }
    }
}

/// The smallest `epochs` at or above `floor` for which a monotone predicate holds (it
/// holds at `2^40`). It gallops up from `floor` in steps 1, 2, 4, ..., as the answer is
/// usually close to it.
fn smallest_from(floor: u64, holds: impl Fn(u64) -> bool) -> u64 {
    if holds(floor) {
        return floor;
    }
    let (mut low, mut step) = (floor, 1u64);
    let mut high = floor + step;
    while !holds(high) {
        low = high;
        step *= 2;
        high = low + step;
        if high >= 1 << 40 {
            return high;
        }
    }
    while high - low > 1 {
        let mid = low + (high - low) / 2;
        if holds(mid) { high = mid } else { low = mid }
    }
    high
}

/// The smallest `epochs` for which a monotone predicate holds (it holds at `2^40`).
fn smallest(holds: impl Fn(u64) -> bool) -> u64 {
    let (mut low, mut high) = (0u64, 1u64);
    while !holds(high) {
        low = high;
        high *= 2;
        if high >= 1 << 40 {
            return high;
        }
    }
    if holds(low) {
        return low;
    }
    // Invariant: !holds(low) && holds(high).
    while high - low > 1 {
        let mid = low + (high - low) / 2;
        if holds(mid) { high = mid } else { low = mid }
    }
    high
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::grid::{Cell, Grid};

    fn check_with(map: &str, n_uavs: usize, options: &PlanOptions, expected: (u32, u32, u32, u32)) {
        let mission = Mission::new(Grid::parse(map).unwrap(), n_uavs, &[]).unwrap();
        let b = Bounds::with_options(&mission, options);
        assert_eq!((b.count, b.distance, b.parity, b.lower), expected, "{map}");
    }

    fn check(map: &str, n_uavs: usize, expected: (u32, u32, u32, u32)) {
        check_with(map, n_uavs, &PlanOptions::default(), expected);
    }

    #[test]
    fn count_distance_and_parity() {
        // 1 x 5 corridor from the left end: 4 moves.
        check(".....\n", 1, (4, 4, 4, 4));
        // 3 x 3 open: 8 cells to visit, 5 of colour 0 (start colour) and 4 of colour 1.
        check("...\n...\n...\n", 1, (8, 4, 8, 8));
        // Two UAVs at the ends of a 1 x 6 corridor (the bottom-left corner is the top-left).
        check("......\n", 2, (2, 2, 2, 2));
        // A long dead-end arm makes distance the binding bound.
        check(".......\n.######\n", 2, (3, 6, 3, 6));
        check("..\n..\n", 1, (3, 2, 3, 3));
        // Parity binds: on 3 x 2 both UAVs start on colour 0, and two moves each reach only
        // two of the three colour-1 cells.
        check("..\n..\n..\n", 2, (2, 2, 3, 3));
    }

    #[test]
    fn reach_binds_when_a_lone_uav_owns_a_room() {
        // A 4 x 4 room with UAV 0, and a corridor leading to three UAVs 11 to 13 cells away:
        // count and distance say 7 and 8, but within 8 epochs the others cannot reach the
        // room, and UAV 0 alone cannot visit its 16 cells. (`plan::tests` plans it.)
        let mut map = String::from(".................\n");
        for _ in 0..3 {
            map.push_str("....#############\n");
        }
        let grid = Grid::parse(&map).unwrap();
        let starts = [
            Cell::new(3, 0),
            Cell::new(0, 16),
            Cell::new(0, 15),
            Cell::new(0, 14),
        ];
        let mission = Mission::new(grid, 4, &starts).unwrap();
        let b = Bounds::new(&mission);
        assert_eq!((b.count, b.distance), (7, 8));
        assert!(b.reach >= 12, "{b:?}");
        // The timed bound sees more: the others reach the room only after 11 moves.
        assert!(b.timed > b.reach, "{b:?}");
        assert_eq!(b.lower, b.timed);
    }

    #[test]
    fn the_paper_maps_match_the_count_bounds_of_the_paper() {
        for (map, expected) in crate::maps::BUILTIN.iter().zip([
            [48, 24, 16, 12],
            [20, 10, 6, 5],
            [27, 13, 9, 6],
            [38, 19, 12, 9],
            [50, 25, 16, 12],
            [59, 29, 19, 14],
        ]) {
            for n_uavs in 1..=4 {
                let mission = Mission::new(map.grid().unwrap(), n_uavs, &[]).unwrap();
                assert_eq!(
                    Bounds::new(&mission).count,
                    expected[n_uavs - 1],
                    "{}",
                    map.name
                );
            }
        }
    }

    #[test]
    fn no_bound_exceeds_the_proven_optima_of_the_paper_maps() {
        for map in crate::maps::BUILTIN {
            for n_uavs in 1..=4 {
                let mission = Mission::new(map.grid().unwrap(), n_uavs, &[]).unwrap();
                let b = Bounds::new(&mission);
                let optimum = map.revisit_optimum[n_uavs - 1];
                for (name, bound) in [
                    ("count", b.count),
                    ("distance", b.distance),
                    ("parity", b.parity),
                    ("reach", b.reach),
                    ("release", b.release),
                    ("timed", b.timed),
                    ("lower", b.lower),
                ] {
                    assert!(
                        bound <= optimum,
                        "{} with {n_uavs} UAVs: the {name} bound {bound} is above the optimum {optimum}",
                        map.name
                    );
                }
            }
        }
    }

    #[test]
    fn release_binds_on_a_launch_pad() {
        // A 1 x 8 corridor with two UAVs at its left end: the count bound says 3 epochs, but
        // only one new cell is released per epoch, so covering the 8 cells takes 6.
        let grid = Grid::parse("........\n").unwrap();
        let mission = Mission::new(grid, 2, &[Cell::new(0, 0), Cell::new(0, 1)]).unwrap();
        let b = Bounds::new(&mission);
        assert_eq!((b.count, b.distance, b.release), (3, 6, 6));
        // The release bound is never below the count and distance bounds (without options).
        let grid = Grid::parse(&"............\n".repeat(12)).unwrap();
        let pad = [(0, 0), (0, 1), (1, 0), (1, 1)].map(|(r, c)| Cell::new(r, c));
        let b = Bounds::new(&Mission::new(grid, 4, &pad).unwrap());
        assert!(b.release >= b.count.max(b.distance), "{b:?}");
        // Sixteen UAVs on a launch pad at the top of 32 x 32 random fields: the release bound
        // is above every other bound on some of them.
        let above = (0..4)
            .filter(|&seed| {
                let grid = crate::plan::generate::random_field(32, 32, 0.2, seed);
                let pad = crate::plan::generate::pad_starts(
                    &grid,
                    16,
                    crate::plan::generate::top_middle(&grid),
                );
                let b = Bounds::new(&Mission::new(grid, 16, &pad).unwrap());
                b.release > b.count.max(b.distance).max(b.parity).max(b.reach)
            })
            .count();
        assert!(above > 0, "the release bound never binds on a pad");
        // Half speed: one UAV of period 2 on a 1 x 5 corridor releases a cell every 2 epochs.
        let slow = PlanOptions::new(false, vec![2]).unwrap();
        let grid = Grid::parse(".....\n").unwrap();
        let b = Bounds::with_options(&Mission::new(grid, 1, &[]).unwrap(), &slow);
        assert_eq!(b.release, 8);
    }

    #[test]
    fn timed_reach_sees_uavs_that_must_fly_over_other_uavs_cells() {
        // A 1 x 9 corridor with two UAVs at its left end, in cells 0 and 1: count says 4,
        // release 7 (one new cell per epoch from cell 2 on). Timed says 7 as well: UAV 1's
        // move `m` can land no farther than cell `1 + m`.
        let grid = Grid::parse(".........\n").unwrap();
        let mission = Mission::new(grid, 2, &[Cell::new(0, 0), Cell::new(0, 1)]).unwrap();
        let b = Bounds::new(&mission);
        assert_eq!((b.count, b.release, b.timed, b.lower), (4, 7, 7, 7));
        // Sixteen UAVs spread over the border of 32 x 32 random fields, and on a pad: the
        // timed bound is above every other bound on some of them, and never below them.
        let mut above = 0;
        for seed in 0..4 {
            let grid = crate::plan::generate::random_field(32, 32, 0.2, seed);
            let spread = crate::plan::generate::spread_starts(&grid, 16);
            let pad = crate::plan::generate::pad_starts(
                &grid,
                16,
                crate::plan::generate::top_middle(&grid),
            );
            for starts in [spread, pad] {
                let b = Bounds::new(&Mission::new(grid.clone(), 16, &starts).unwrap());
                let others = b
                    .count
                    .max(b.distance)
                    .max(b.parity)
                    .max(b.reach)
                    .max(b.release);
                assert!(b.timed >= others, "{b:?}");
                above += usize::from(b.timed > others);
            }
        }
        assert!(above > 0, "the timed bound never binds");
    }

    #[test]
    fn the_sortie_bound_sees_cells_that_only_one_uav_reaches() {
        // A 10 x 10 room with UAV 0 in its bottom-left corner and UAV 1 in its top-right
        // one, and an 8 x 8 room 10 cells down a corridor from UAV 1. With sorties of 50
        // epochs a UAV reaches 25 moves out: UAV 1 the whole far room, UAV 0 none of it.
        // Pooled, the UAVs' capacities cover the cells early, as UAV 0 could take more of
        // the near room; but UAV 1 must fly the far room itself, a few cells a sortie.
        let mut map = String::new();
        for row in 0..10 {
            let corridor = if row == 0 { "." } else { "#" };
            let far = if row < 8 { "........" } else { "########" };
            map.push_str(&format!("{}{}{far}\n", ".".repeat(10), corridor.repeat(10)));
        }
        let grid = Grid::parse(&map).unwrap();
        let starts = [Cell::new(9, 0), Cell::new(0, 9)];
        let mission = Mission::new(grid.clone(), 2, &starts).unwrap();
        let (endurance, swap) = (50, 2);
        let options = PlanOptions::default()
            .with_sorties(vec![endurance], swap)
            .unwrap();
        let bounds = Bounds::with_options(&mission, &options);
        let table = MoveTable::new(&grid);
        let per_start: Vec<Vec<u32>> = starts
            .iter()
            .map(|&s| distances(&table, &[table.dense_of(grid.index(s)).unwrap() as u32]))
            .collect();
        let pooled =
            smallest(|epochs| Sorties::new(&per_start, |_| endurance, swap).pooled(epochs));
        // UAV 1 alone on the cells UAV 0 cannot reach (those it can count as starts here,
        // 0 moves: none to visit), a bound on its own.
        let alone: Vec<Vec<u32>> = vec![
            per_start[1]
                .iter()
                .zip(&per_start[0])
                .map(|(&own, &other)| if 2 * other > endurance { own } else { 0 })
                .collect(),
        ];
        let lone = smallest(|epochs| Sorties::new(&alone, |_| endurance, swap).pooled(epochs));
        assert!(pooled < lone, "pooled {pooled}, UAV 1 alone {lone}");
        assert!(u64::from(bounds.sortie) >= lone, "{bounds:?}, alone {lone}");
        assert_eq!(bounds.lower, bounds.sortie);
    }

    #[test]
    fn the_pocket_bound_sees_that_a_sortie_flies_one_dead_end_at_a_time() {
        // A plus of four arms of `a` cells round a UAV at its centre, sorties of `4a`
        // epochs: a sortie flies two arms, out and back each, so the best plan is two
        // full sorties and a swap. The flow counts all `4a` cells at one move or more as
        // if one sortie of `4a` epochs could take them; the tree does not.
        let (a, swap) = (5usize, 3u32);
        let grid = crate::plan::generate::plus(a);
        let starts = [Cell::new(a, a)];
        let mission = Mission::new(grid.clone(), 1, &starts).unwrap();
        let endurance = 4 * a as u32;
        let options = PlanOptions::default()
            .with_sorties(vec![endurance], swap)
            .unwrap();
        let table = MoveTable::new(&grid);
        let per_start = vec![distances(
            &table,
            &[table.dense_of(grid.index(starts[0])).unwrap() as u32],
        )];
        let flow = sortie_bound(&per_start, |_| endurance, swap);
        let pocket = pocket_bound(&table, &per_start, |_| endurance, swap);
        assert_eq!(pocket, 2 * u64::from(endurance) + u64::from(swap));
        assert!(flow < pocket, "flow {flow}, pocket {pocket}");
        assert_eq!(
            u64::from(Bounds::with_options(&mission, &options).sortie),
            pocket
        );
    }

    #[test]
    fn the_pocket_bound_counts_only_the_cells_no_other_uav_reaches() {
        // The plus again, a second UAV at the end of one arm: the cells it reaches within
        // half a sortie are no longer the first UAV's alone. With sorties of 10 epochs
        // the second UAV reaches all of its arm and the centre's neighbour on it; the
        // first flies the other three arms, one a sortie (5 moves out and back each):
        // `3 * 10 + 2 s`.
        let (a, swap) = (5usize, 3u32);
        let grid = crate::plan::generate::plus(a);
        let starts = [Cell::new(a, a), Cell::new(a, 0)];
        let table = MoveTable::new(&grid);
        let per_start: Vec<Vec<u32>> = starts
            .iter()
            .map(|&s| distances(&table, &[table.dense_of(grid.index(s)).unwrap() as u32]))
            .collect();
        let endurance = 2 * a as u32;
        let pocket = pocket_bound(&table, &per_start, |_| endurance, swap);
        assert_eq!(pocket, 3 * u64::from(endurance) + 2 * u64::from(swap));
        // Without the second UAV all four arms are the first's: four sorties.
        let lone = pocket_bound(&table, &per_start[..1], |_| endurance, swap);
        assert_eq!(lone, 4 * u64::from(endurance) + 3 * u64::from(swap));
    }

    #[test]
    fn options_raise_the_bounds() {
        let back = PlanOptions::new(true, Vec::new()).unwrap();
        // A 1 x 5 corridor there and back: 8 moves; a closed walk of 8 moves visits 4 + 4
        // cells, but the corridor has 3 of the start's colour: parity needs 6, count 5.
        check_with(".....\n", 1, &back, (5, 8, 6, 8));
        // Half speed doubles the time of the corridor.
        let slow = PlanOptions::new(false, vec![2]).unwrap();
        check_with(".....\n", 1, &slow, (8, 8, 8, 8));
    }
}
