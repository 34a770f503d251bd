//! An independent plan checker: re-simulates trajectories cell by cell and reports the first
//! rule they break.
//!
//! It uses `model` only and must not use the simulator (`ga::sim`) or any planner, so that a
//! bug there cannot hide here. No I/O here.

use std::collections::{HashMap, HashSet};

use super::model::{Cell, Mission, Plan, PlanOptions, Rules};

/// The first rule a plan breaks.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Violation {
    #[error("{found} trajectories for {expected} UAVs")]
    UavCount { expected: usize, found: usize },
    #[error("UAV {uav} has {found} cells; every UAV needs {expected}")]
    Length {
        uav: usize,
        expected: usize,
        found: usize,
    },
    #[error("UAV {uav} starts at {found} instead of {expected}")]
    WrongStart {
        uav: usize,
        expected: Cell,
        found: Cell,
    },
    #[error("UAV {uav} is outside the map at epoch {epoch}: {cell}")]
    OutOfBounds {
        uav: usize,
        epoch: usize,
        cell: Cell,
    },
    #[error("UAV {uav} is on the obstacle {cell} at epoch {epoch}")]
    Obstacle {
        uav: usize,
        epoch: usize,
        cell: Cell,
    },
    #[error("UAV {uav} jumps from {from} to {to} at epoch {epoch}")]
    NotAdjacent {
        uav: usize,
        epoch: usize,
        from: Cell,
        to: Cell,
    },
    #[error("UAVs {uav} and {other} are both in {cell} at epoch {epoch}")]
    CoLocation {
        uav: usize,
        other: usize,
        epoch: usize,
        cell: Cell,
    },
    #[error("UAVs {uav} and {other} swap cells at epoch {epoch}")]
    Swap {
        uav: usize,
        other: usize,
        epoch: usize,
    },
    #[error(
        "UAV {uav} is in {cell} at epoch {epoch}, {gap} epochs after UAV {other} was there; \
         the plan's separation asks for more than {separation}"
    )]
    TooClose {
        uav: usize,
        other: usize,
        epoch: usize,
        cell: Cell,
        gap: usize,
        separation: u32,
    },
    #[error("UAV {uav} re-enters {cell} at epoch {epoch}, which the paper's rules forbid")]
    Revisit {
        uav: usize,
        epoch: usize,
        cell: Cell,
    },
    #[error("UAV {uav} of period {period} moves at epoch {epoch}")]
    TooFast {
        uav: usize,
        period: u32,
        epoch: usize,
    },
    #[error("UAV {uav} ends at {found} instead of back at its start {start}")]
    NotBack {
        uav: usize,
        start: Cell,
        found: Cell,
    },
    #[error("the plan claims {claimed} but the trajectories give {actual}")]
    Claim { claimed: String, actual: String },
}

/// What the trajectories achieve.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Report {
    /// The first epoch at which every free cell has been visited, if any.
    pub covered_at: Option<usize>,
    /// Free cells never visited, row-major.
    pub unvisited: Vec<Cell>,
}

/// Checks trajectories (one per UAV, one cell per epoch) against a mission, movement rules
/// and plan options: a UAV of period `p` moves only in epochs divisible by `p`, with a
/// separation of `k` epochs no UAV is in a cell another UAV was in within the last `k`
/// epochs, and with return to start every UAV ends at its start.
///
/// # Errors
/// The first [`Violation`], in the order: counts and lengths, starts, then epoch by epoch
/// each UAV's cell, step, and conflicts with the other UAVs, then the flight home.
fn check_trajectories(
    mission: &Mission,
    rules: Rules,
    options: &PlanOptions,
    trajectories: &[Vec<Cell>],
) -> Result<Report, Violation> {
    let grid = mission.grid();
    let starts = mission.starts();
    if trajectories.len() != starts.len() {
        return Err(Violation::UavCount {
            expected: starts.len(),
            found: trajectories.len(),
        });
    }
    let length = trajectories[0].len().max(1);
    for (uav, cells) in trajectories.iter().enumerate() {
        if cells.len() != length {
            return Err(Violation::Length {
                uav,
                expected: length,
                found: cells.len(),
            });
        }
        if cells[0] != starts[uav] {
            return Err(Violation::WrongStart {
                uav,
                expected: starts[uav],
                found: cells[0],
            });
        }
    }

    let n_free = grid.n_free();
    let mut visited: HashSet<Cell> = HashSet::new();
    let mut own_visited: Vec<HashSet<Cell>> = vec![HashSet::new(); starts.len()];
    let mut covered_at = None;
    let separation = options.separation();
    // Per cell, the last UAV seen there and its epoch. The most recent other UAV in a cell
    // is all the separation needs: when the last one seen is the UAV itself, every other
    // UAV was there before it arrived, and so at least `k + 1` epochs before now.
    let mut last_seen: HashMap<Cell, (usize, usize)> = HashMap::new();
    for epoch in 0..length {
        for (uav, cells) in trajectories.iter().enumerate() {
            let cell = cells[epoch];
            if !grid.contains(cell) {
                return Err(Violation::OutOfBounds { uav, epoch, cell });
            }
            if !grid.is_free(cell) {
                return Err(Violation::Obstacle { uav, epoch, cell });
            }
            if epoch > 0 {
                let from = cells[epoch - 1];
                let moved = from != cell;
                if from.manhattan(cell) > 1 {
                    return Err(Violation::NotAdjacent {
                        uav,
                        epoch,
                        from,
                        to: cell,
                    });
                }
                if moved && rules == Rules::Paper && own_visited[uav].contains(&cell) {
                    return Err(Violation::Revisit { uav, epoch, cell });
                }
                let period = options.period(uav);
                if moved && epoch % period as usize != 0 {
                    return Err(Violation::TooFast { uav, period, epoch });
                }
            }
            own_visited[uav].insert(cell);
            visited.insert(cell);
        }
        for uav in 0..trajectories.len() {
            for other in uav + 1..trajectories.len() {
                let (here, there) = (trajectories[uav][epoch], trajectories[other][epoch]);
                if here == there {
                    return Err(Violation::CoLocation {
                        uav,
                        other,
                        epoch,
                        cell: here,
                    });
                }
                if epoch > 0
                    && trajectories[uav][epoch - 1] == there
                    && trajectories[other][epoch - 1] == here
                {
                    return Err(Violation::Swap { uav, other, epoch });
                }
            }
        }
        for (uav, cells) in trajectories.iter().enumerate() {
            let cell = cells[epoch];
            if let Some(&(other, then)) = last_seen.get(&cell)
                && other != uav
                && epoch - then <= separation as usize
            {
                return Err(Violation::TooClose {
                    uav,
                    other,
                    epoch,
                    cell,
                    gap: epoch - then,
                    separation,
                });
            }
        }
        for (uav, cells) in trajectories.iter().enumerate() {
            last_seen.insert(cells[epoch], (uav, epoch));
        }
        if covered_at.is_none() && visited.len() == n_free {
            covered_at = Some(epoch);
        }
    }
    if options.return_to_start() {
        for (uav, cells) in trajectories.iter().enumerate() {
            let found = cells[length - 1];
            if found != starts[uav] {
                return Err(Violation::NotBack {
                    uav,
                    start: starts[uav],
                    found,
                });
            }
        }
    }
    let unvisited = grid.free_cells().filter(|c| !visited.contains(c)).collect();
    Ok(Report {
        covered_at,
        unvisited,
    })
}

/// Checks a plan: its trajectories obey its planner's rules, and its claims (covered,
/// epochs, unvisited cells, UAV numbering) match what the trajectories do.
///
/// # Errors
/// The first [`Violation`].
pub fn check_plan(mission: &Mission, plan: &Plan) -> Result<Report, Violation> {
    let cells: Vec<Vec<Cell>> = plan.trajectories.iter().map(|t| t.cells.clone()).collect();
    for (idx, trajectory) in plan.trajectories.iter().enumerate() {
        if trajectory.uav != idx {
            return Err(claim(
                format!("uav {}", trajectory.uav),
                format!("uav {idx}"),
            ));
        }
    }
    let report = check_trajectories(mission, plan.planner.rules(), &plan.options, &cells)?;
    let length = plan.epochs as usize + 1;
    if cells[0].len() != length {
        return Err(claim(
            format!("{} epochs", plan.epochs),
            format!("{} epochs", cells[0].len().saturating_sub(1)),
        ));
    }
    if plan.covered != report.covered_at.is_some() {
        return Err(claim(
            format!("covered = {}", plan.covered),
            format!("covered = {}", report.covered_at.is_some()),
        ));
    }
    // With return to start the flight back comes after coverage.
    if let Some(at) = report.covered_at
        && (at > plan.epochs as usize
            || (at != plan.epochs as usize && !plan.options.return_to_start()))
    {
        return Err(claim(
            format!("coverage at epoch {}", plan.epochs),
            format!("coverage at epoch {at}"),
        ));
    }
    if plan.unvisited != report.unvisited {
        return Err(claim(
            format!("{} unvisited cells", plan.unvisited.len()),
            format!("{} unvisited cells", report.unvisited.len()),
        ));
    }
    if plan.covered && plan.epochs < plan.bounds.lower {
        return Err(claim(
            format!("{} epochs", plan.epochs),
            format!("at least the lower bound {}", plan.bounds.lower),
        ));
    }
    Ok(report)
}

fn claim(claimed: String, actual: String) -> Violation {
    Violation::Claim { claimed, actual }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::model::Grid;

    fn mission(map: &str, n_uavs: usize) -> Mission {
        Mission::new(Grid::parse(map).unwrap(), n_uavs, &[]).unwrap()
    }

    fn path(pairs: &[(usize, usize)]) -> Vec<Cell> {
        pairs.iter().map(|&(r, c)| Cell::new(r, c)).collect()
    }

    fn check(map: &str, rules: Rules, paths: &[&[(usize, usize)]]) -> Result<Report, Violation> {
        let m = mission(map, paths.len());
        let paths: Vec<Vec<Cell>> = paths.iter().map(|p| path(p)).collect();
        check_trajectories(&m, rules, &PlanOptions::default(), &paths)
    }

    #[test]
    fn a_valid_snake_covers() {
        let report = check(
            "..\n..\n",
            Rules::Paper,
            &[&[(0, 0), (0, 1), (1, 1), (1, 0)]],
        )
        .unwrap();
        assert_eq!(report.covered_at, Some(3));
    }

    #[test]
    fn each_rule_is_caught() {
        let map = "...\n.#.\n...\n";
        let v = |rules, paths: &[&[(usize, usize)]]| check(map, rules, paths).unwrap_err();
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 1)]]),
            Violation::WrongStart { .. }
        ));
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 0), (1, 1)]]),
            Violation::Obstacle { .. }
        ));
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 0), (0, 2)]]),
            Violation::NotAdjacent { .. }
        ));
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 0), (0, 1), (0, 0)]]),
            Violation::Revisit { .. }
        ));
        assert!(check(map, Rules::Revisit, &[&[(0, 0), (0, 1), (0, 0)]]).is_ok());
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 0), (1, 0)], &[(2, 0), (1, 0)]]),
            Violation::CoLocation { epoch: 1, .. }
        ));
        assert!(matches!(
            v(Rules::Paper, &[&[(0, 0), (0, 1)], &[(2, 0)]]),
            Violation::Length { .. }
        ));
    }

    #[test]
    fn swaps_are_caught_but_following_is_allowed() {
        let map = "..\n";
        let m = Mission::new(
            Grid::parse(map).unwrap(),
            2,
            &[Cell::new(0, 0), Cell::new(0, 1)],
        )
        .unwrap();
        let swap = [path(&[(0, 0), (0, 1)]), path(&[(0, 1), (0, 0)])];
        assert!(matches!(
            check_trajectories(&m, Rules::Revisit, &PlanOptions::default(), &swap).unwrap_err(),
            Violation::Swap {
                uav: 0,
                other: 1,
                epoch: 1
            }
        ));
        let m = Mission::new(
            Grid::parse("...\n").unwrap(),
            2,
            &[Cell::new(0, 1), Cell::new(0, 0)],
        )
        .unwrap();
        let follow = [path(&[(0, 1), (0, 2)]), path(&[(0, 0), (0, 1)])];
        assert_eq!(
            check_trajectories(&m, Rules::Paper, &PlanOptions::default(), &follow)
                .unwrap()
                .covered_at,
            Some(1)
        );
        // With a separation of one epoch, following into the cell just left is too close.
        let one = PlanOptions::default().with_separation(1).unwrap();
        assert_eq!(
            check_trajectories(&m, Rules::Revisit, &one, &follow).unwrap_err(),
            Violation::TooClose {
                uav: 1,
                other: 0,
                epoch: 1,
                cell: Cell::new(0, 1),
                gap: 1,
                separation: 1
            }
        );
    }

    #[test]
    fn a_separation_of_k_epochs_needs_k_plus_one_between_visits() {
        let m = Mission::new(
            Grid::parse("...\n.#.\n").unwrap(),
            2,
            &[Cell::new(1, 0), Cell::new(0, 0)],
        )
        .unwrap();
        // UAV 1 flies (0,1), (0,2), (1,2) in epochs 1 to 3 and parks; UAV 0 waits at home and
        // is in (0,0) at `enter - 1` and in (0,1) at `enter`: both `enter - 1` epochs after
        // UAV 1 was there.
        let plans = |enter: usize| {
            let mut zero = vec![Cell::new(1, 0); enter - 1];
            zero.extend(path(&[(0, 0), (0, 1)]));
            let mut one = path(&[(0, 0), (0, 1), (0, 2), (1, 2)]);
            let length = zero.len().max(one.len());
            for trajectory in [&mut zero, &mut one] {
                let last = *trajectory.last().unwrap();
                trajectory.resize(length, last);
            }
            [zero, one]
        };
        for k in 0..4u32 {
            let options = PlanOptions::default().with_separation(k).unwrap();
            for enter in 2..8usize {
                let result = check_trajectories(&m, Rules::Revisit, &options, &plans(enter));
                let ok = enter - 1 > k as usize;
                assert_eq!(result.is_ok(), ok, "k {k}, enter {enter}: {result:?}");
            }
        }
    }
}
