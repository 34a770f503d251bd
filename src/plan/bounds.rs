//! Lower bounds on the makespan (epochs until every free cell is visited, and, with
//! return to start, every UAV is back).
//!
//! Every plan reports them: a plan whose epochs equal the lower bound is provably optimal.
//! No I/O here.

use super::mission::Mission;
use super::solution::PlanOptions;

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
    /// The largest of the above.
    pub lower: u32,
}

impl Bounds {
    /// The bounds of the paper's setting: speed 1, no return to start.
    pub fn new(mission: &Mission) -> Bounds {
        Bounds::with_options(mission, &PlanOptions::default())
    }

    /// The bounds under plan options (return to start, UAV periods).
    pub fn with_options(mission: &Mission, options: &PlanOptions) -> Bounds {
        let grid = mission.grid();
        let n_uavs = mission.n_uavs();
        let n_free = grid.n_free();
        let periods: Vec<u64> = (0..n_uavs)
            .map(|uav| u64::from(options.period(uav)))
            .collect();
        let back = options.return_to_start;

        // Distance: the nearest start counts in time, so weigh each start by its period.
        let mut distance = 0u64;
        let per_start: Vec<Vec<Option<u32>>> = mission
            .starts()
            .iter()
            .map(|&start| grid.bfs_distances(&[start]))
            .collect();
        for cell in grid.free_cells() {
            let idx = grid.index(cell);
            let best = (0..n_uavs)
                .filter_map(|uav| {
                    per_start[uav][idx]
                        .map(|d| u64::from(d) * periods[uav] * if back { 2 } else { 1 })
                })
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
        let clamp = |value: u64| u32::try_from(value).unwrap_or(u32::MAX);
        let (count, distance, parity) = (clamp(count), clamp(distance), clamp(parity));
        Bounds {
            count,
            distance,
            parity,
            lower: count.max(distance).max(parity),
        }
    }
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
    use crate::plan::grid::Grid;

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
    fn options_raise_the_bounds() {
        let back = PlanOptions {
            return_to_start: true,
            ..PlanOptions::default()
        };
        // A 1 x 5 corridor there and back: 8 moves; a closed walk of 8 moves visits 4 + 4
        // cells, but the corridor has 3 of the start's colour: parity needs 6, count 5.
        check_with(".....\n", 1, &back, (5, 8, 6, 8));
        // Half speed doubles the time of the corridor.
        let slow = PlanOptions {
            periods: vec![2],
            ..PlanOptions::default()
        };
        check_with(".....\n", 1, &slow, (8, 8, 8, 8));
    }
}
