//! Lower bounds on the makespan (epochs until every free cell is visited).
//!
//! Every plan reports them: a plan whose epochs equal the lower bound is provably optimal.
//! No I/O here.

use super::mission::Mission;

/// The lower bounds of a mission, in epochs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bounds {
    /// `ceil((free - k) / k)`: each UAV visits at most one new cell per epoch.
    pub count: u32,
    /// The largest, over free cells, of the BFS distance from the nearest start.
    pub distance: u32,
    /// Checkerboard parity: in `M` moves a UAV visits at most `floor(M/2) + 1` cells of its
    /// start's colour and `ceil(M/2)` of the other; both colours must be covered.
    pub parity: u32,
    /// The largest of the above.
    pub lower: u32,
}

impl Bounds {
    pub fn new(mission: &Mission) -> Bounds {
        let grid = mission.grid();
        let n_uavs = mission.n_uavs();
        let n_free = grid.n_free();
        let count = (n_free - n_uavs).div_ceil(n_uavs) as u32;

        let distance = grid
            .bfs_distances(mission.starts())
            .into_iter()
            .flatten()
            .max()
            .unwrap_or(0);

        let mut per_colour = [0usize; 2];
        for cell in grid.free_cells() {
            per_colour[cell.colour()] += 1;
        }
        let mut starts_on = [0usize; 2];
        for start in mission.starts() {
            starts_on[start.colour()] += 1;
        }
        // Capacity of colour `c` after `m` moves, summed over the UAVs.
        let capacity = |colour: usize, moves: usize| {
            let same = starts_on[colour];
            let other = n_uavs - same;
            same * (moves / 2 + 1) + other * moves.div_ceil(2)
        };
        // The count bound is implied by parity (the capacities add up to k(M+1)), so the
        // search starts there and ends within n_free moves.
        let mut parity = count as usize;
        while capacity(0, parity) < per_colour[0] || capacity(1, parity) < per_colour[1] {
            parity += 1;
        }
        let parity = parity as u32;
        Bounds {
            count,
            distance,
            parity,
            lower: count.max(distance).max(parity),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::grid::Grid;

    fn check(map: &str, n_uavs: usize, expected: (u32, u32, u32, u32)) {
        let mission = Mission::new(Grid::parse(map).unwrap(), n_uavs, &[]).unwrap();
        let b = Bounds::new(&mission);
        assert_eq!((b.count, b.distance, b.parity, b.lower), expected, "{map}");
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
}
