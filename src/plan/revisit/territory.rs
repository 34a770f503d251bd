//! Territories for the revisit and greedy planners: a territory assigns every free cell
//! to one UAV, either grown from the starts by a balanced breadth-first search or assigned
//! to the nearest start under capacities.
//!
//! Territories only: the routes over them are `route`'s. No I/O here.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::plan::model::graph::distances_into;
use crate::plan::model::{Cell, MoveTable};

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
///
/// The order of the pairs depends on the distances and periods alone, so it is sorted once
/// per mission (`AssignOrder::new`) and every round's capacities only walk it
/// (`AssignOrder::labels`): on a huge field with many UAVs, sorting the pairs anew each
/// round was a quarter of the planner's time (256 x 256, 64 UAVs).
pub(super) struct AssignOrder {
    /// Every (cell, UAV) pair a UAV reaches, in order of (travel time, cell, UAV).
    pairs: Vec<(u32, u32)>,
    n_free: usize,
}

impl AssignOrder {
    pub(super) fn new(distances: &[Vec<u32>], periods: &[u32]) -> AssignOrder {
        let n_free = distances.first().map_or(0, Vec::len);
        let mut keyed: Vec<(u64, u32, u32)> = Vec::with_capacity(n_free * distances.len());
        for (uav, dist) in distances.iter().enumerate() {
            for (cell, &d) in dist.iter().enumerate() {
                if d != u32::MAX {
                    keyed.push((
                        u64::from(d) * u64::from(periods[uav]),
                        cell as u32,
                        uav as u32,
                    ));
                }
            }
        }
        keyed.sort_unstable();
        AssignOrder {
            pairs: keyed
                .into_iter()
                .map(|(_, cell, uav)| (cell, uav))
                .collect(),
            n_free,
        }
    }

    /// The territories for `capacities` (cells per UAV, one entry for every UAV).
    pub(super) fn labels(&self, capacities: &[usize]) -> Vec<u32> {
        let mut label = vec![NOBODY; self.n_free];
        let mut sizes = vec![0usize; capacities.len()];
        for &(cell, uav) in &self.pairs {
            if label[cell as usize] == NOBODY && sizes[uav as usize] < capacities[uav as usize] {
                label[cell as usize] = uav;
                sizes[uav as usize] += 1;
            }
        }
        for &(cell, uav) in &self.pairs {
            if label[cell as usize] == NOBODY {
                label[cell as usize] = uav;
            }
        }
        label
    }
}

/// Weight of the straight-line distance in the power partition's measure (the rest is
/// the flight distance). Flight distances alone tie everywhere between neighbouring starts
/// and give a pocket behind one gap whole to one UAV; the straight line splits both.
const STRAIGHT_SHARE: f64 = 0.5;

/// Territories as an additively weighted nearest-start (power) partition: a cell goes to
/// the UAV with the least measure to it, times its period, less its `offsets` entry (ties
/// to the lower UAV); the measure blends the flight distance (`distances`) with the
/// straight-line one (`STRAIGHT_SHARE`). Raising an offset grows that territory, so
/// offsets balance the territories smoothly where capacities (`AssignOrder`) hand the last
/// cells to whichever UAV has room, however far. With `sortie_moves` (each UAV's most moves
/// in one sortie) the measure is what a cell costs in sorties, and a cell beyond half a
/// sortie is not the UAV's. Starts stay with their UAVs; cells no UAV reaches keep no owner
/// (the mission rules them out).
pub(super) fn power(
    table: &MoveTable,
    straight_lines: &StraightLines,
    distances: &[Vec<u32>],
    periods: &[u32],
    offsets: &[f64],
    starts: &[u32],
    sortie_moves: Option<&[u64]>,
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
                straight_lines.length(home.row.abs_diff(here.row), home.col.abs_diff(here.col));
            let mut measure = f64::from(d) * (1.0 - STRAIGHT_SHARE) + straight * STRAIGHT_SHARE;
            if let Some(moves) = sortie_moves {
                // Out of reach in one sortie; else a sortie whose nearest new cell lies `d`
                // moves out covers at most about `moves - 2d` new cells, so a cell costs
                // about `moves / (moves - 2d)` epochs: the measure is `d` near home and
                // grows without bound towards half the sortie, the integral of that cost.
                if 2 * u64::from(d) > moves[uav] {
                    continue;
                }
                let half = (moves[uav] as f64 + 1.0) / 2.0;
                measure = -half * (1.0 - measure / half).ln();
            }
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

/// Straight-line lengths between cells by their row and column differences, each the
/// `hypot` of the two, computed once per mission: `power` needs one per cell and UAV in
/// every round, and computing them there was a seventh of a huge field's time (256 x 256,
/// 64 UAVs).
pub(super) struct StraightLines {
    /// One more than the largest column difference between free cells.
    cols: usize,
    lengths: Vec<f64>,
}

impl StraightLines {
    pub(super) fn new(table: &MoveTable) -> StraightLines {
        let span = |of: fn(Cell) -> usize| {
            let (low, high) = (0..table.n_free())
                .map(|cell| of(table.cell(cell)))
                .fold((usize::MAX, 0), |(low, high), x| (low.min(x), high.max(x)));
            high.saturating_sub(low) + 1
        };
        let (rows, cols) = (span(|cell| cell.row), span(|cell| cell.col));
        let lengths = (0..rows * cols)
            .map(|k| ((k / cols) as f64).hypot((k % cols) as f64))
            .collect();
        StraightLines { cols, lengths }
    }

    /// The straight line across `rows` rows and `cols` columns.
    pub(super) fn length(&self, rows: usize, cols: usize) -> f64 {
        self.lengths[rows * self.cols + cols]
    }
}

/// Whether the starts crowd together like a launch pad: none is farther from their centre
/// than twice the square root of their number, plus one cell.
pub(super) fn clustered(table: &MoveTable, starts: &[u32]) -> bool {
    let (centre_row, centre_col) = centre(table, starts);
    let reach = 2.0 * (starts.len() as f64).sqrt() + 1.0;
    starts.iter().all(|&start| {
        let cell = table.cell(start as usize);
        (cell.row as f64 - centre_row).hypot(cell.col as f64 - centre_col) <= reach
    })
}

/// The mean row and column of the starts.
fn centre(table: &MoveTable, starts: &[u32]) -> (f64, f64) {
    let n = starts.len().max(1) as f64;
    let (rows, cols) = starts.iter().fold((0.0, 0.0), |(r, c), &start| {
        let cell = table.cell(start as usize);
        (r + cell.row as f64, c + cell.col as f64)
    });
    (rows / n, cols / n)
}

/// Cells up to this many moves from the nearest start keep their straight bearing in
/// geodesic sectors (`Sectors::geodesic`); farther ones take their way's.
const GEODESIC_RADIUS: u32 = 4;

/// Territories as sectors around the starts' centre: cells in order of their bearing from
/// it (starting after the widest bearing without cells), cut into consecutive runs, one per
/// UAV in the order of its start's bearing, of given shares of all cells. A UAV of crowded
/// starts then covers new cells from its start outwards, on its own bearing, where
/// territories around each start make the far ones fly over the near ones. The orders are
/// found once; each cut (`Sectors::labels`) only walks them.
///
/// The bearing is the straight one from the centre (`Sectors::new`), or the bearing of the
/// way there (`Sectors::geodesic`): behind a wall, cells take the bearing of the way round
/// it, so that a sector follows the flights out of the pad instead of lying behind a wall
/// that its UAV must fly round through other sectors.
pub(super) struct Sectors {
    /// Every free cell, in order of bearing.
    cells: Vec<usize>,
    /// The UAVs in order of their start's bearing.
    uavs: Vec<usize>,
    starts: Vec<u32>,
}

impl Sectors {
    /// Sectors by the straight bearing from the starts' centre.
    pub(super) fn new(table: &MoveTable, starts: &[u32]) -> Sectors {
        Sectors::by_bearing(table, starts, false)
    }

    /// Sectors by the bearing of the way from the starts: up to `GEODESIC_RADIUS` moves
    /// from the nearest start, a cell's straight bearing from the centre; farther, the mean
    /// direction of its neighbours one move nearer (its breadth-first parents), or its own
    /// straight bearing where those cancel out. One connected region only.
    pub(super) fn geodesic(table: &MoveTable, starts: &[u32]) -> Sectors {
        Sectors::by_bearing(table, starts, true)
    }

    fn by_bearing(table: &MoveTable, starts: &[u32], geodesic: bool) -> Sectors {
        let (centre_row, centre_col) = centre(table, starts);
        let bearing = |cell: usize| {
            let here = table.cell(cell);
            (here.row as f64 - centre_row).atan2(here.col as f64 - centre_col)
        };
        let bearings: Vec<f64> = if geodesic {
            // The search's queue holds the cells in order of distance: parents first.
            let (mut from_starts, mut by_distance) = (Vec::new(), Vec::new());
            distances_into(table, starts, &mut from_starts, &mut by_distance);
            // Unit vectors.
            let mut direction = vec![(0.0f64, 0.0f64); table.n_free()];
            for &cell in &by_distance {
                let cell = cell as usize;
                let (mut x, mut y) = (0.0, 0.0);
                if from_starts[cell] > GEODESIC_RADIUS {
                    for &next in table.neighbours(cell) {
                        if from_starts[next as usize] + 1 == from_starts[cell] {
                            x += direction[next as usize].0;
                            y += direction[next as usize].1;
                        }
                    }
                }
                let length = x.hypot(y);
                direction[cell] = if length > 1e-9 {
                    (x / length, y / length)
                } else {
                    let straight = bearing(cell);
                    (straight.cos(), straight.sin())
                };
            }
            direction.iter().map(|&(x, y)| y.atan2(x)).collect()
        } else {
            (0..table.n_free()).map(bearing).collect()
        };
        let mut order: Vec<(f64, usize)> = bearings
            .iter()
            .enumerate()
            .map(|(cell, &angle)| (angle, cell))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        // Start after the widest gap between consecutive bearings (round the circle).
        let mut cut = 0;
        let mut widest = f64::NEG_INFINITY;
        for i in 0..order.len() {
            let next = order[(i + 1) % order.len()].0;
            let gap = (next - order[i].0).rem_euclid(std::f64::consts::TAU);
            if gap > widest {
                widest = gap;
                cut = (i + 1) % order.len();
            }
        }
        order.rotate_left(cut);
        let first = order.first().map_or(0.0, |o| o.0);
        let turned = |angle: f64| (angle - first).rem_euclid(std::f64::consts::TAU);
        let mut uavs: Vec<usize> = (0..starts.len()).collect();
        uavs.sort_by(|&a, &b| {
            turned(bearing(starts[a] as usize))
                .total_cmp(&turned(bearing(starts[b] as usize)))
                .then(a.cmp(&b))
        });
        Sectors {
            cells: order.into_iter().map(|(_, cell)| cell).collect(),
            uavs,
            starts: starts.to_vec(),
        }
    }

    /// The sectors for `shares` (per UAV, in any unit). Starts stay with their UAVs.
    pub(super) fn labels(&self, shares: &[f64]) -> Vec<u32> {
        let n_free = self.cells.len();
        let total: f64 = shares.iter().sum::<f64>().max(f64::MIN_POSITIVE);
        let mut label = vec![NOBODY; n_free];
        let mut next = 0;
        let mut share_so_far = 0.0;
        for (i, &uav) in self.uavs.iter().enumerate() {
            share_so_far += shares[uav] / total;
            let end = if i + 1 == self.uavs.len() {
                n_free
            } else {
                ((share_so_far * n_free as f64).round() as usize).clamp(next, n_free)
            };
            for &cell in &self.cells[next..end] {
                label[cell] = uav as u32;
            }
            next = end;
        }
        for (uav, &start) in self.starts.iter().enumerate() {
            label[start as usize] = uav as u32;
        }
        label
    }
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
        let lines = StraightLines::new(&table);
        let mut previous = power(&table, &lines, &dist, &periods, &offsets, &starts, None);
        for (uav, &start) in starts.iter().enumerate() {
            assert_eq!(previous[start as usize], uav as u32);
        }
        assert!(previous.iter().all(|&l| (l as usize) < starts.len()));
        // Raising UAV 1's offset step by step never takes a cell from it, and at last it
        // holds all but the other starts.
        for _ in 0..40 {
            offsets[1] += 0.5;
            let labels = power(&table, &lines, &dist, &periods, &offsets, &starts, None);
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
    fn with_sorties_no_cell_goes_beyond_its_uavs_reach_and_equal_reaches_split_as_without() {
        let map = "..........\n".repeat(10);
        let (table, starts, dist) = setting(&map, &[(0, 0), (9, 9), (0, 9)]);
        let lines = StraightLines::new(&table);
        let periods = [1, 1, 1];
        // Equal sorties and no offsets: the measure grows with the same blend of distances
        // for every UAV, so the partition is the one without sorties.
        let plain = power(&table, &lines, &dist, &periods, &[0.0; 3], &starts, None);
        let equal = power(
            &table,
            &lines,
            &dist,
            &periods,
            &[0.0; 3],
            &starts,
            Some(&[40; 3]),
        );
        assert_eq!(plain, equal);
        // UAV 0 favoured by a large offset, but flying sorties of 16 moves: it gets no cell
        // more than 8 moves out, and more cells than with a small offset.
        let moves = [16, 40, 40];
        let small = power(
            &table,
            &lines,
            &dist,
            &periods,
            &[1.0, 0.0, 0.0],
            &starts,
            Some(&moves),
        );
        let large = power(
            &table,
            &lines,
            &dist,
            &periods,
            &[60.0, 0.0, 0.0],
            &starts,
            Some(&moves),
        );
        for labels in [&small, &large] {
            for (cell, &uav) in labels.iter().enumerate() {
                assert!(2 * u64::from(dist[uav as usize][cell]) <= moves[uav as usize]);
            }
        }
        assert!(sizes(&large, 3)[0] > sizes(&small, 3)[0]);
    }

    #[test]
    fn offsets_share_a_field_finely_between_neighbouring_starts() {
        // A corner start and its neighbour on an open field: flight distances differ by
        // one almost everywhere, so by flight alone an offset gives the corner UAV either
        // its column or the whole field; with the straight line it can get any share.
        let map = "..........\n".repeat(10);
        let (table, starts, dist) = setting(&map, &[(0, 0), (0, 1)]);
        let lines = StraightLines::new(&table);
        let mut shares = Vec::new();
        for step in 0..=30 {
            let offsets = [f64::from(step) * 0.05, 0.0];
            let labels = power(&table, &lines, &dist, &[1, 1], &offsets, &starts, None);
            shares.push(sizes(&labels, 2)[0]);
        }
        assert_eq!(shares[0], 10);
        assert!(shares.windows(2).all(|w| w[0] <= w[1]));
        shares.dedup();
        assert!(shares.len() > 8, "{shares:?}");
        assert!(shares.iter().any(|s| (40..=60).contains(s)), "{shares:?}");
    }

    #[test]
    fn starts_on_a_pad_are_clustered_and_starts_along_the_border_are_not() {
        use crate::plan::generate::{pad_starts, random_field, spread_starts, top_middle};
        let grid = random_field(32, 32, 0.2, 1);
        let table = MoveTable::new(&grid);
        let dense = |cells: Vec<crate::plan::model::Cell>| -> Vec<u32> {
            cells
                .iter()
                .map(|&c| table.dense_of(grid.index(c)).unwrap() as u32)
                .collect()
        };
        for k in [4, 16, 32] {
            assert!(clustered(
                &table,
                &dense(pad_starts(&grid, k, top_middle(&grid)))
            ));
            assert!(!clustered(&table, &dense(spread_starts(&grid, k))));
        }
    }

    #[test]
    fn sectors_cut_the_field_by_bearing_from_the_pad() {
        // Two UAVs side by side on the top border of an open 5 x 9 field, the pad's centre
        // between them: the western one gets every cell west of it, the eastern one every
        // cell east, each a half by the shares.
        let (table, starts, _) = setting(&".........\n".repeat(5), &[(0, 3), (0, 5)]);
        let sectors = Sectors::new(&table, &starts);
        let labels = sectors.labels(&[1.0, 1.0]);
        for (cell, &label) in labels.iter().enumerate() {
            let col = table.cell(cell).col;
            if col < 4 {
                assert_eq!(label, 0, "{:?}", table.cell(cell));
            } else if col > 4 {
                assert_eq!(label, 1, "{:?}", table.cell(cell));
            }
        }
        let size = |uav| labels.iter().filter(|&&l| l == uav).count();
        assert_eq!((size(0), size(1)), (22, 23));
        // Shares of one to three: the eastern UAV's sector shrinks to a quarter.
        let labels = sectors.labels(&[3.0, 1.0]);
        assert_eq!(labels.iter().filter(|&&l| l == 1).count(), 11);
        assert!(labels.iter().all(|&l| l != NOBODY));
    }

    /// Whether the cells labelled `uav` form one connected region.
    fn connected(table: &MoveTable, labels: &[u32], uav: u32) -> bool {
        let own: Vec<usize> = (0..labels.len()).filter(|&c| labels[c] == uav).collect();
        let mut seen = vec![false; labels.len()];
        let mut stack = vec![own[0]];
        seen[own[0]] = true;
        let mut reached = 0;
        while let Some(cell) = stack.pop() {
            reached += 1;
            for &next in table.neighbours(cell) {
                let next = next as usize;
                if labels[next] == uav && !std::mem::replace(&mut seen[next], true) {
                    stack.push(next);
                }
            }
        }
        reached == own.len()
    }

    #[test]
    fn geodesic_sectors_follow_the_way_round_a_wall() {
        // A pad of two UAVs on the top border, a wall below it open only at its western
        // end, two rows behind it; the western UAV's share is three times the eastern's.
        // Straight bearings give the eastern UAV cells in the south-east behind the wall,
        // cut off from the rest of its sector; by the bearing of the way out the cells
        // behind the wall go with the gap that leads there, and each sector is one region.
        let map = format!(
            "{}.########\n{}",
            ".........\n".repeat(2),
            ".........\n".repeat(2)
        );
        let (table, starts, _) = setting(&map, &[(0, 3), (0, 5)]);
        let behind = |cell: usize| table.cell(cell).row > 2;
        let straight = Sectors::new(&table, &starts).labels(&[3.0, 1.0]);
        assert!((0..table.n_free()).any(|cell| behind(cell) && straight[cell] == 1));
        assert!(!connected(&table, &straight, 1));
        let labels = Sectors::geodesic(&table, &starts).labels(&[3.0, 1.0]);
        assert!((0..table.n_free()).all(|cell| !behind(cell) || labels[cell] == 0));
        for (uav, &start) in starts.iter().enumerate() {
            let uav = uav as u32;
            assert_eq!(labels[start as usize], uav);
            assert!(connected(&table, &labels, uav), "UAV {uav}");
        }
    }
}
