//! An independent plan checker: re-simulates trajectories cell by cell and reports the first
//! rule they break.
//!
//! It uses `model` only and must not use the simulator (`ga::sim`) or any planner, so that a
//! bug there cannot hide here. No I/O here.

use std::collections::{HashMap, HashSet};

use super::model::{Cell, Mission, Plan, PlanOptions, Rules, Trajectory};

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
    #[error("UAV {uav} lists sorties, but the plan has no sortie limits")]
    SortiesWithoutLimits { uav: usize },
    #[error(
        "sortie {sortie} of UAV {uav} runs from epoch {first} to {last}, which is not after \
         the previous one and within the plan"
    )]
    SortieOrder {
        uav: usize,
        sortie: usize,
        first: u32,
        last: u32,
    },
    #[error(
        "UAV {uav} is at {found} at epoch {epoch}, an end of its sortie {sortie}, not on its start"
    )]
    SortieAway {
        uav: usize,
        sortie: usize,
        epoch: u32,
        found: Cell,
    },
    #[error("sortie {sortie} of UAV {uav} lasts {epochs} epochs; its endurance is {endurance}")]
    SortieTooLong {
        uav: usize,
        sortie: usize,
        epochs: u32,
        endurance: u32,
    },
    #[error(
        "UAV {uav} is on the ground {epochs} epochs before its sortie {sortie}; a battery swap \
         takes {swap}"
    )]
    SwapTooShort {
        uav: usize,
        sortie: usize,
        epochs: u32,
        swap: u32,
    },
    #[error("UAV {uav} is off its start at {cell} at epoch {epoch}, outside its sorties")]
    OffHome {
        uav: usize,
        epoch: usize,
        cell: Cell,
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
    check_sorties(mission, &plan.options, &plan.trajectories)?;
    // With return to start (or sorties) the flight back comes after coverage.
    if let Some(at) = report.covered_at
        && (at > plan.epochs as usize || (at != plan.epochs as usize && !plan.options.ends_home()))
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

/// Checks each UAV's listed sorties against its cells and the plan's battery limits: every
/// sortie begins and ends on the UAV's start, lasts at most its endurance, follows the one
/// before after at least the swap, and the UAV is off its start only inside a sortie. The
/// trajectories are already checked to have the same length.
///
/// # Errors
/// The first [`Violation`], UAV by UAV.
fn check_sorties(
    mission: &Mission,
    options: &PlanOptions,
    trajectories: &[Trajectory],
) -> Result<(), Violation> {
    let Some(limits) = options.sorties() else {
        return match trajectories.iter().find(|t| !t.sorties.is_empty()) {
            Some(t) => Err(Violation::SortiesWithoutLimits { uav: t.uav }),
            None => Ok(()),
        };
    };
    for (uav, trajectory) in trajectories.iter().enumerate() {
        let home = mission.starts()[uav];
        let cells = &trajectory.cells;
        let length = cells.len() as u64;
        let endurance = limits.endurance(uav);
        let mut inside = vec![false; cells.len()];
        let mut previous_last: Option<u32> = None;
        for (sortie, span) in trajectory.sorties.iter().enumerate() {
            let (first, last) = (span.first, span.last);
            if first > last
                || u64::from(last) >= length
                || previous_last.is_some_and(|previous| first < previous)
            {
                return Err(Violation::SortieOrder {
                    uav,
                    sortie,
                    first,
                    last,
                });
            }
            for epoch in [first, last] {
                let found = cells[epoch as usize];
                if found != home {
                    return Err(Violation::SortieAway {
                        uav,
                        sortie,
                        epoch,
                        found,
                    });
                }
            }
            if last - first > endurance {
                return Err(Violation::SortieTooLong {
                    uav,
                    sortie,
                    epochs: last - first,
                    endurance,
                });
            }
            if let Some(previous) = previous_last
                && first - previous < limits.swap()
            {
                return Err(Violation::SwapTooShort {
                    uav,
                    sortie,
                    epochs: first - previous,
                    swap: limits.swap(),
                });
            }
            inside[first as usize..=last as usize].fill(true);
            previous_last = Some(last);
        }
        if let Some(epoch) = (0..cells.len()).find(|&t| cells[t] != home && !inside[t]) {
            return Err(Violation::OffHome {
                uav,
                epoch,
                cell: cells[epoch],
            });
        }
    }
    Ok(())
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

    /// Checks one UAV's sorties on the corridor `...` from `(0, 0)` under an endurance and
    /// a swap (`None`: no battery limits).
    fn sorties(
        limits: Option<(u32, u32)>,
        cells: &[(usize, usize)],
        spans: &[(u32, u32)],
    ) -> Result<(), Violation> {
        let m = mission("...\n", 1);
        let options = match limits {
            Some((endurance, swap)) => PlanOptions::default()
                .with_sorties(vec![endurance], swap)
                .unwrap(),
            None => PlanOptions::default(),
        };
        let trajectory = Trajectory {
            uav: 0,
            cells: path(cells),
            sorties: spans
                .iter()
                .map(|&(first, last)| crate::plan::model::Sortie { first, last })
                .collect(),
        };
        check_sorties(&m, &options, &[trajectory])
    }

    /// Two sorties: out to the end and back (epochs 0 to 4), a swap of one epoch, out one
    /// cell and back (5 to 7).
    const TWO_SORTIES: [(usize, usize); 8] = [
        (0, 0),
        (0, 1),
        (0, 2),
        (0, 1),
        (0, 0),
        (0, 0),
        (0, 1),
        (0, 0),
    ];

    #[test]
    fn sorties_within_their_limits_pass() {
        assert_eq!(
            sorties(Some((4, 1)), &TWO_SORTIES, &[(0, 4), (5, 7)]),
            Ok(())
        );
        // A swap of 0 lets a sortie start in the epoch of the last landing.
        assert_eq!(
            sorties(Some((4, 0)), &TWO_SORTIES, &[(0, 4), (4, 7)]),
            Ok(())
        );
    }

    #[test]
    fn each_sortie_rule_is_caught() {
        let limits = Some((4, 1));
        assert_eq!(
            sorties(Some((3, 1)), &TWO_SORTIES, &[(0, 4), (5, 7)]),
            Err(Violation::SortieTooLong {
                uav: 0,
                sortie: 0,
                epochs: 4,
                endurance: 3
            })
        );
        assert_eq!(
            sorties(Some((4, 2)), &TWO_SORTIES, &[(0, 4), (5, 7)]),
            Err(Violation::SwapTooShort {
                uav: 0,
                sortie: 1,
                epochs: 1,
                swap: 2
            })
        );
        assert_eq!(
            sorties(limits, &TWO_SORTIES, &[(0, 4)]),
            Err(Violation::OffHome {
                uav: 0,
                epoch: 6,
                cell: Cell::new(0, 1)
            })
        );
        assert_eq!(
            sorties(limits, &TWO_SORTIES, &[(0, 3), (5, 7)]),
            Err(Violation::SortieAway {
                uav: 0,
                sortie: 0,
                epoch: 3,
                found: Cell::new(0, 1)
            })
        );
        assert_eq!(
            sorties(limits, &TWO_SORTIES, &[(5, 7), (0, 4)]),
            Err(Violation::SortieOrder {
                uav: 0,
                sortie: 1,
                first: 0,
                last: 4
            })
        );
        assert_eq!(
            sorties(limits, &TWO_SORTIES, &[(0, 4), (5, 8)]),
            Err(Violation::SortieOrder {
                uav: 0,
                sortie: 1,
                first: 5,
                last: 8
            })
        );
        assert_eq!(
            sorties(None, &TWO_SORTIES, &[(0, 4), (5, 7)]),
            Err(Violation::SortiesWithoutLimits { uav: 0 })
        );
        // Never back home: the last epoch is off home outside any sortie.
        assert_eq!(
            sorties(limits, &[(0, 0), (0, 1), (0, 2)], &[]),
            Err(Violation::OffHome {
                uav: 0,
                epoch: 1,
                cell: Cell::new(0, 1)
            })
        );
    }

    #[test]
    fn a_uav_on_its_launch_pad_is_in_the_way_of_the_others() {
        // UAV 0 waits on its pad cell (0, 1) between sorties; UAV 1 flies through it.
        let m = Mission::new(
            Grid::parse("...\n").unwrap(),
            2,
            &[Cell::new(0, 1), Cell::new(0, 0)],
        )
        .unwrap();
        let paths = [
            path(&[(0, 1), (0, 1), (0, 1)]),
            path(&[(0, 0), (0, 1), (0, 2)]),
        ];
        assert_eq!(
            check_trajectories(&m, Rules::Revisit, &PlanOptions::default(), &paths).unwrap_err(),
            Violation::CoLocation {
                uav: 0,
                other: 1,
                epoch: 1,
                cell: Cell::new(0, 1)
            }
        );
    }
}
