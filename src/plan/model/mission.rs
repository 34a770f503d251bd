//! A validated mission: the grid, the number of UAVs and their starts.
//!
//! Building a [`Mission`] is where mission input is validated, once; everything
//! downstream may assume its invariants. No I/O here.

use super::graph::{MoveTable, UNREACHABLE, distances};
use super::grid::{Cell, Grid};

/// The largest accepted number of UAVs in one mission.
pub const MAX_UAVS: usize = 256;

/// How many unreachable cells an error lists.
const UNREACHABLE_SAMPLE: usize = 5;

/// Why a mission is invalid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MissionError {
    #[error("uavs must be at least 1")]
    NoUavs,
    #[error("uavs is {n_uavs}; at most {max} are accepted", max = MAX_UAVS)]
    TooManyUavs { n_uavs: usize },
    #[error("uavs is {n_uavs} but the map has only {n_free} free cells")]
    MoreUavsThanCells { n_uavs: usize, n_free: usize },
    #[error("{n_starts} starts given for {n_uavs} UAVs")]
    TooManyStarts { n_starts: usize, n_uavs: usize },
    #[error("start of UAV {uav} at {cell} is outside the {height} x {width} map")]
    StartOutOfBounds {
        uav: usize,
        cell: Cell,
        height: usize,
        width: usize,
    },
    #[error("start of UAV {uav} at {cell} is an obstacle")]
    StartOnObstacle { uav: usize, cell: Cell },
    #[error("UAV {uav} and UAV {other} share the start {cell}")]
    SharedStart {
        uav: usize,
        other: usize,
        cell: Cell,
    },
    #[error(
        "the default start of UAV {uav} at {cell} is an obstacle; give explicit starts for this map"
    )]
    DefaultStartOnObstacle { uav: usize, cell: Cell },
    #[error("{count} free cells cannot be reached from any start, e.g. {}", list(.sample))]
    Unreachable { count: usize, sample: Vec<Cell> },
}

fn list(cells: &[Cell]) -> String {
    cells
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A valid mission.
///
/// Invariants: `1 <= starts.len() <= MAX_UAVS`, starts are distinct free cells,
/// and every free cell is reachable from some start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mission {
    grid: Grid,
    starts: Vec<Cell>,
}

impl Mission {
    /// Validates a mission. `starts` gives the starts of the first UAVs (all of them, some or
    /// none); the others take the default starts not already taken: the paper's corners,
    /// then the edge midpoints, then free border cells, then inner cells (`default_starts`
    /// has the details).
    ///
    /// # Errors
    /// A [`MissionError`] naming the UAV or cells at fault.
    pub fn new(grid: Grid, n_uavs: usize, starts: &[Cell]) -> Result<Mission, MissionError> {
        if n_uavs == 0 {
            return Err(MissionError::NoUavs);
        }
        if n_uavs > MAX_UAVS {
            return Err(MissionError::TooManyUavs { n_uavs });
        }
        let n_free = grid.n_free();
        if n_uavs > n_free {
            return Err(MissionError::MoreUavsThanCells { n_uavs, n_free });
        }
        if starts.len() > n_uavs {
            return Err(MissionError::TooManyStarts {
                n_starts: starts.len(),
                n_uavs,
            });
        }
        for (uav, &cell) in starts.iter().enumerate() {
            if !grid.contains(cell) {
                return Err(MissionError::StartOutOfBounds {
                    uav,
                    cell,
                    height: grid.height(),
                    width: grid.width(),
                });
            }
            if !grid.is_free(cell) {
                return Err(MissionError::StartOnObstacle { uav, cell });
            }
            if let Some(other) = starts[..uav].iter().position(|&c| c == cell) {
                return Err(MissionError::SharedStart { uav, other, cell });
            }
        }
        let mut all_starts = starts.to_vec();
        fill_default_starts(&grid, n_uavs, &mut all_starts)?;

        let table = MoveTable::new(&grid);
        let sources: Vec<u32> = all_starts
            .iter()
            .map(|&start| table.dense_of(grid.index(start)).expect("starts are free") as u32)
            .collect();
        let unreachable: Vec<Cell> = distances(&table, &sources)
            .into_iter()
            .enumerate()
            .filter(|&(_, dist)| dist == UNREACHABLE)
            .map(|(cell, _)| table.cell(cell))
            .collect();
        if !unreachable.is_empty() {
            return Err(MissionError::Unreachable {
                count: unreachable.len(),
                sample: unreachable.into_iter().take(UNREACHABLE_SAMPLE).collect(),
            });
        }
        Ok(Mission {
            grid,
            starts: all_starts,
        })
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Start of each UAV, in UAV order.
    pub fn starts(&self) -> &[Cell] {
        &self.starts
    }

    pub fn n_uavs(&self) -> usize {
        self.starts.len()
    }
}

/// The default start of every UAV: the paper's corners (top-left, bottom-left, top-right,
/// bottom-right), then the edge midpoints (top `[0, w/2]`, bottom `[h-1, w/2]`,
/// left `[h/2, 0]`, right `[h/2, w-1]`), then free border cells spread evenly along the
/// border walked clockwise from the top-left corner, then free inner cells in row-major
/// order. A corner or midpoint that coincides with an earlier start (narrow maps) is
/// skipped; one that is an obstacle is an error.
///
/// # Errors
/// [`MissionError::DefaultStartOnObstacle`] for a corner or midpoint on an obstacle.
pub(crate) fn default_starts(grid: &Grid, n_uavs: usize) -> Result<Vec<Cell>, MissionError> {
    let mut starts = Vec::with_capacity(n_uavs);
    fill_default_starts(grid, n_uavs, &mut starts)?;
    Ok(starts)
}

fn fill_default_starts(
    grid: &Grid,
    n_uavs: usize,
    starts: &mut Vec<Cell>,
) -> Result<(), MissionError> {
    let (h, w) = (grid.height(), grid.width());
    let fixed = [
        Cell::new(0, 0),
        Cell::new(h - 1, 0),
        Cell::new(0, w - 1),
        Cell::new(h - 1, w - 1),
        Cell::new(0, w / 2),
        Cell::new(h - 1, w / 2),
        Cell::new(h / 2, 0),
        Cell::new(h / 2, w - 1),
    ];
    // Candidates the explicit starts did not take, in order; UAV numbering continues
    // after the explicit ones.
    let mut fixed_iter = fixed.iter().copied();
    while starts.len() < n_uavs {
        let Some(cell) = fixed_iter.next() else { break };
        if starts.contains(&cell) {
            continue;
        }
        if !grid.is_free(cell) {
            return Err(MissionError::DefaultStartOnObstacle {
                uav: starts.len(),
                cell,
            });
        }
        starts.push(cell);
    }
    if starts.len() == n_uavs {
        return Ok(());
    }
    let border: Vec<Cell> = border_clockwise(h, w)
        .into_iter()
        .filter(|&cell| grid.is_free(cell) && !starts.contains(&cell))
        .collect();
    let missing = n_uavs - starts.len();
    let take = missing.min(border.len());
    for slot in 0..take {
        starts.push(border[slot * border.len() / take]);
    }
    if starts.len() < n_uavs {
        let inner: Vec<Cell> = grid
            .free_cells()
            .filter(|cell| !starts.contains(cell))
            .take(n_uavs - starts.len())
            .collect();
        starts.extend(inner);
    }
    Ok(())
}

/// Border cells of an `h` x `w` grid, clockwise from the top-left corner, each once.
fn border_clockwise(h: usize, w: usize) -> Vec<Cell> {
    let mut cells = Vec::new();
    for col in 0..w {
        cells.push(Cell::new(0, col));
    }
    for row in 1..h {
        cells.push(Cell::new(row, w - 1));
    }
    if h > 1 {
        for col in (0..w.saturating_sub(1)).rev() {
            cells.push(Cell::new(h - 1, col));
        }
    }
    if w > 1 {
        for row in (1..h.saturating_sub(1)).rev() {
            cells.push(Cell::new(row, 0));
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> Grid {
        Grid::parse(text).unwrap()
    }

    fn cells(pairs: &[(usize, usize)]) -> Vec<Cell> {
        pairs.iter().map(|&(r, c)| Cell::new(r, c)).collect()
    }

    #[test]
    fn default_starts_follow_the_paper_then_midpoints_then_border() {
        let g = grid(&".....\n".repeat(5));
        let starts = default_starts(&g, 4).unwrap();
        assert_eq!(starts, cells(&[(0, 0), (4, 0), (0, 4), (4, 4)]));
        let starts = default_starts(&g, 8).unwrap();
        assert_eq!(&starts[4..], &cells(&[(0, 2), (4, 2), (2, 0), (2, 4)])[..]);
        let starts = default_starts(&g, 12).unwrap();
        assert_eq!(starts.len(), 12);
        let mut unique = starts.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), 12);
        assert!(
            starts
                .iter()
                .all(|c| c.row == 0 || c.row == 4 || c.col == 0 || c.col == 4)
        );
    }

    #[test]
    fn narrow_maps_skip_coinciding_corners() {
        let g = grid("....\n");
        assert_eq!(default_starts(&g, 2).unwrap(), cells(&[(0, 0), (0, 3)]));
        assert_eq!(
            default_starts(&g, 4).unwrap(),
            cells(&[(0, 0), (0, 3), (0, 2), (0, 1)])
        );
    }

    #[test]
    fn explicit_starts_come_first_and_defaults_fill_the_rest() {
        let m = Mission::new(grid(&"...\n".repeat(3)), 3, &cells(&[(2, 0), (1, 1)])).unwrap();
        assert_eq!(m.starts(), &cells(&[(2, 0), (1, 1), (0, 0)])[..]);
    }

    #[test]
    fn invalid_starts_name_the_uav() {
        let g = grid("..#\n...\n");
        let err = |n, s: &[(usize, usize)]| Mission::new(g.clone(), n, &cells(s)).unwrap_err();
        assert_eq!(
            err(2, &[(0, 0), (0, 2)]),
            MissionError::StartOnObstacle {
                uav: 1,
                cell: Cell::new(0, 2)
            }
        );
        assert_eq!(
            err(2, &[(0, 1), (0, 1)]),
            MissionError::SharedStart {
                uav: 1,
                other: 0,
                cell: Cell::new(0, 1)
            }
        );
        assert!(matches!(
            err(1, &[(5, 0)]),
            MissionError::StartOutOfBounds { uav: 0, .. }
        ));
        assert!(matches!(
            err(1, &[(0, 0), (1, 1)]),
            MissionError::TooManyStarts { .. }
        ));
        assert_eq!(err(0, &[]), MissionError::NoUavs);
        assert!(matches!(
            err(9, &[]),
            MissionError::MoreUavsThanCells { .. }
        ));
        assert_eq!(
            err(3, &[]),
            MissionError::DefaultStartOnObstacle {
                uav: 2,
                cell: Cell::new(0, 2)
            }
        );
    }

    #[test]
    fn unreachable_cells_are_listed() {
        let err = Mission::new(grid("..#.\n..#.\n"), 1, &[]).unwrap_err();
        assert_eq!(
            err,
            MissionError::Unreachable {
                count: 2,
                sample: cells(&[(0, 3), (1, 3)])
            }
        );
        assert_eq!(
            err.to_string(),
            "2 free cells cannot be reached from any start, e.g. [0, 3], [1, 3]"
        );
    }
}
