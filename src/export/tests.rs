//! Shared fixtures for the export tests, and the tests of routes and path checks.

use proptest::prelude::*;

use super::*;
use crate::geo::LatLon;
use crate::wire::{BoundsView, CellView, StatsView, StopReasonView};

/// The fixture's map: 3 × 4, one obstacle at [1, 1].
pub(crate) const MAP: &str = "\
....
.#..
....";

/// A plan JSON with the given paths (UAV `i` gets `paths[i]`) and placeholder statistics.
pub(crate) fn plan_view(paths: &[&[CellView]]) -> PlanView {
    let epochs = paths
        .iter()
        .map(|p| p.len().saturating_sub(1))
        .max()
        .unwrap_or(0) as u32;
    PlanView {
        planner: "paper".to_owned(),
        uavs: paths.len(),
        covered: false,
        epochs,
        lower_bound: epochs,
        bounds: BoundsView {
            count: epochs,
            distance: epochs,
            parity: epochs,
            reach: epochs,
            release: epochs,
            timed: epochs,
            sortie: 0,
        },
        optimal: false,
        coverage: 0.0,
        gap_percent: None,
        unvisited: Vec::new(),
        paths: paths
            .iter()
            .enumerate()
            .map(|(uav, cells)| crate::wire::UavPathView {
                uav,
                start: cells.first().copied().unwrap_or([0, 0]),
                cells: cells.to_vec(),
                sorties: Vec::new(),
            })
            .collect(),
        return_to_start: false,
        periods: vec![1; paths.len()],
        separation_epochs: 0,
        sortie_epochs: Vec::new(),
        swap_epochs: None,
        drift: None,
        stats: StatsView {
            generations: 0,
            best_generation: 0,
            evaluations: 0,
            elapsed_ms: 0,
            time_to_best_ms: 0,
            seed: 0,
            stop_reason: StopReasonView::Generations,
        },
        note: None,
    }
}

/// The fixture: UAV 0 flies along row 0 and down column 3, then waits out the makespan;
/// UAV 1 stays at its start [2, 0].
pub(crate) fn fixture() -> (Grid, PlanView) {
    let grid = Grid::parse(MAP).unwrap();
    let plan = plan_view(&[
        &[[0, 0], [0, 1], [0, 2], [0, 3], [1, 3], [2, 3], [2, 3]],
        &[[2, 0]; 7],
    ]);
    (grid, plan)
}

/// A plan to export, with no job id or label.
pub(crate) fn flown<'a>(
    plan: &'a PlanView,
    grid: &'a Grid,
    geo: Option<&'a GeoRef>,
    flight: &'a crate::flight::Flight,
) -> mission::FlownPlan<'a> {
    mission::FlownPlan {
        plan,
        grid,
        geo,
        flight,
        job: None,
        label: None,
    }
}

/// The fixture's georeference: 10 m cells at (47° N, 8° E), 30 m up, 5 m/s (2 s epochs).
pub(crate) fn geo(rotation_deg: f64) -> GeoRef {
    GeoRef::new(
        LatLon {
            lat: 47.0,
            lon: 8.0,
        },
        10.0,
        rotation_deg,
        30.0,
        5.0,
    )
    .unwrap()
}

/// Asserts the route of `cells` as `(row, col, epoch, hold_epochs)` tuples.
#[track_caller]
fn check(cells: &[[usize; 2]], expected: &[(usize, usize, usize, usize)]) {
    let cells: Vec<Cell> = cells
        .iter()
        .map(|&[row, col]| Cell::new(row, col))
        .collect();
    let got: Vec<(usize, usize, usize, usize)> = route(&cells)
        .iter()
        .map(|w| (w.cell.row, w.cell.col, w.epoch, w.hold_epochs))
        .collect();
    assert_eq!(got, expected);
}

#[test]
fn straight_runs_collapse_to_their_ends() {
    check(&[[0, 0], [0, 1], [0, 2]], &[(0, 0, 0, 0), (0, 2, 2, 0)]);
    check(
        &[[3, 1], [2, 1], [1, 1], [0, 1]],
        &[(3, 1, 0, 0), (0, 1, 3, 0)],
    );
}

#[test]
fn turns_are_kept() {
    check(
        &[[0, 0], [0, 1], [0, 2], [1, 2], [2, 2]],
        &[(0, 0, 0, 0), (0, 2, 2, 0), (2, 2, 4, 0)],
    );
    // A staircase turns at every cell.
    check(
        &[[0, 0], [0, 1], [1, 1], [1, 2]],
        &[(0, 0, 0, 0), (0, 1, 1, 0), (1, 1, 2, 0), (1, 2, 3, 0)],
    );
    // Turning back is a turn.
    check(
        &[[0, 0], [0, 1], [0, 0]],
        &[(0, 0, 0, 0), (0, 1, 1, 0), (0, 0, 2, 0)],
    );
}

#[test]
fn waits_become_holds() {
    // A wait in a straight run splits it.
    check(
        &[[0, 0], [0, 1], [0, 1], [0, 1], [0, 2]],
        &[(0, 0, 0, 0), (0, 1, 1, 2), (0, 2, 4, 0)],
    );
    // A wait at the start holds the first waypoint.
    check(&[[0, 0], [0, 0], [0, 1]], &[(0, 0, 0, 1), (0, 1, 2, 0)]);
}

#[test]
fn trailing_waits_and_idle_uavs() {
    check(
        &[[0, 0], [0, 1], [0, 1], [0, 1]],
        &[(0, 0, 0, 0), (0, 1, 1, 0)],
    );
    check(&[[4, 4]], &[(4, 4, 0, 0)]);
    check(&[[4, 4], [4, 4], [4, 4]], &[(4, 4, 0, 0)]);
}

#[test]
fn hold_time_is_epochs_times_cell_over_speed() {
    let waypoint = Waypoint {
        cell: Cell::new(0, 0),
        epoch: 3,
        hold_epochs: 3,
    };
    assert_eq!(waypoint.hold_s(&geo(0.0)), 6.0);
}

#[test]
fn per_uav_lookup_and_checks() {
    let (grid, plan) = fixture();
    assert_eq!(
        uav_path(&plan, &grid, 1).unwrap().cells,
        vec![Cell::new(2, 0); 7]
    );
    assert_eq!(
        uav_path(&plan, &grid, 2),
        Err(ExportError::UnknownUav { uav: 2, uavs: 2 })
    );
    let empty = plan_view(&[&[]]);
    assert_eq!(
        uav_paths(&empty, &grid),
        Err(ExportError::EmptyPath { uav: 0 })
    );
    let outside = plan_view(&[&[[3, 0]]]);
    assert_eq!(
        uav_paths(&outside, &grid).unwrap_err().to_string(),
        "UAV 0 is at cell [3, 0] at epoch 0, outside the 3 x 4 grid"
    );
    assert!(
        ExportError::GeoMissing
            .to_string()
            .starts_with("geo is needed")
    );
}

#[test]
fn length_counts_moves() {
    let cells = [
        Cell::new(0, 0),
        Cell::new(0, 1),
        Cell::new(0, 1),
        Cell::new(1, 1),
    ];
    assert_eq!(length_cells(&cells), 2.0);
    assert_eq!(length_cells(&cells[..1]), 0.0);
}

/// Flies a route the way a ground station does: hold at each waypoint, then one cell per
/// epoch in a straight line to the next; returns the cell at each epoch.
fn fly(route: &[Waypoint]) -> Vec<Cell> {
    let mut cells = vec![route[0].cell];
    for (idx, waypoint) in route.iter().enumerate() {
        assert_eq!(
            cells.len() - 1,
            waypoint.epoch,
            "arrival epoch of {waypoint:?}"
        );
        cells.extend(std::iter::repeat_n(waypoint.cell, waypoint.hold_epochs));
        if let Some(next) = route.get(idx + 1) {
            let mut here = waypoint.cell;
            assert!(
                here.row == next.cell.row || here.col == next.cell.col,
                "a straight leg"
            );
            while here != next.cell {
                here.row = step_towards(here.row, next.cell.row);
                here.col = step_towards(here.col, next.cell.col);
                cells.push(here);
            }
        }
    }
    cells
}

fn step_towards(from: usize, to: usize) -> usize {
    match from.cmp(&to) {
        std::cmp::Ordering::Less => from + 1,
        std::cmp::Ordering::Equal => from,
        std::cmp::Ordering::Greater => from - 1,
    }
}

proptest! {
    /// Flying the route reproduces the plan epoch by epoch: the collapsing and the holds keep
    /// the swarm in step.
    #[test]
    fn flying_the_route_reproduces_the_path(moves in proptest::collection::vec(0usize..5, 0..60)) {
        let mut cell = Cell::new(100, 100);
        let mut cells = vec![cell];
        for direction in moves {
            match direction {
                0 => cell.row -= 1,
                1 => cell.row += 1,
                2 => cell.col -= 1,
                3 => cell.col += 1,
                _ => {}
            }
            cells.push(cell);
        }
        let flown = fly(&route(&cells));
        // Trailing waits are not flown.
        let mut expected = cells.clone();
        while expected.len() > 1 && expected[expected.len() - 2] == expected[expected.len() - 1] {
            expected.pop();
        }
        prop_assert_eq!(flown, expected);
    }
}
