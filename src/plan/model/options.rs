//! Plan options beyond the paper's setting (return to start, UAV speeds, a separation in
//! time between UAVs, battery-limited sorties), valid by construction, and the check of
//! their fit to a mission and planner.
//!
//! No I/O here; the options' defaults are the paper's setting.

use super::graph::{MoveTable, UNREACHABLE, distances};
use super::mission::Mission;
use super::planner::Planner;

/// Options beyond the paper's setting, valid by construction: every period is in range.
/// Whether they fit a mission and planner is checked by `Settings::new`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Every UAV flies back to its start; the makespan includes the flight back.
    return_to_start: bool,
    /// Per UAV, its period: a UAV of period `p` (speed `1/p`) moves only in epochs divisible
    /// by `p`. Missing entries are 1. Each is in `1..=MAX_PERIOD`.
    periods: Vec<u32>,
    /// The separation `k`, in epochs: no UAV is in a cell that another UAV occupied within
    /// the last `k` epochs (0 is the paper's rule: never two UAVs in one cell, no swaps). At
    /// most [`MAX_SEPARATION`].
    separation: u32,
    /// Battery-limited sorties: each UAV flies sorties from and back to its start, each at
    /// most its endurance long, with a battery swap on the ground between them.
    sorties: Option<Sorties>,
}

/// Battery limits, valid by construction: one endurance for every UAV or one per UAV, each
/// from [`MIN_SORTIE_EPOCHS`] to [`MAX_SORTIE_EPOCHS`], and a swap of at most
/// [`MAX_SWAP_EPOCHS`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sorties {
    /// The most epochs one sortie may last, take-off to landing: one entry for all UAVs, or
    /// one per UAV (`fit` checks the count).
    endurance: Vec<u32>,
    /// The fewest epochs a UAV stays on its start between two sorties.
    swap: u32,
}

impl Sorties {
    /// The endurance of UAV `uav`, in epochs.
    pub fn endurance(&self, uav: usize) -> u32 {
        match self.endurance.as_slice() {
            [all] => *all,
            each => each.get(uav).copied().unwrap_or(each[0]),
        }
    }

    /// The endurances as given: one for all UAVs, or one per UAV.
    pub fn endurances(&self) -> &[u32] {
        &self.endurance
    }

    /// The fewest epochs on the ground between two sorties.
    pub fn swap(&self) -> u32 {
        self.swap
    }
}

/// The shortest accepted sortie, in epochs: one cell out and back.
pub const MIN_SORTIE_EPOCHS: u32 = 2;

/// The longest accepted sortie, in epochs.
pub const MAX_SORTIE_EPOCHS: u32 = 1_000_000;

/// The longest accepted battery swap, in epochs.
pub const MAX_SWAP_EPOCHS: u32 = 1_000_000;

/// The largest accepted separation, in epochs.
pub const MAX_SEPARATION: u32 = 16;

/// The largest accepted UAV period (slowest speed 1/16).
pub const MAX_PERIOD: u32 = 16;

/// Why plan options do not fit a mission or planner.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OptionsError {
    #[error("{n_periods} speeds given for {n_uavs} UAVs")]
    TooManyPeriods { n_periods: usize, n_uavs: usize },
    #[error("speed of UAV {uav}: the period must be between 1 and {max}, got {period}", max = MAX_PERIOD)]
    Period { uav: usize, period: u32 },
    #[error("the separation must be from 0 to {max} epochs, got {separation}", max = MAX_SEPARATION)]
    Separation { separation: u32 },
    #[error(
        "sortie of UAV {uav}: a sortie must last from {min} to {max} epochs, got {epochs}",
        min = MIN_SORTIE_EPOCHS,
        max = MAX_SORTIE_EPOCHS
    )]
    SortieEpochs { uav: usize, epochs: u32 },
    #[error("{given} sortie limits given for {n_uavs} UAVs (give one for all, or one per UAV)")]
    SortieCount { given: usize, n_uavs: usize },
    #[error("the swap must be at most {max} epochs, got {epochs}", max = MAX_SWAP_EPOCHS)]
    SwapEpochs { epochs: u32 },
    #[error(
        "no UAV can reach {cell} and come back within one sortie: the nearest, UAV {uav}, \
         needs {needed} epochs and its sortie lasts at most {endurance}"
    )]
    SortieReach {
        uav: usize,
        cell: super::grid::Cell,
        endurance: u32,
        needed: u64,
    },
    #[error("the {planner} planner cannot {what}; use the revisit or greedy planner")]
    Unsupported {
        planner: &'static str,
        what: &'static str,
    },
}

impl PlanOptions {
    /// Options with the given return rule and per-UAV periods (speed `1/period`).
    ///
    /// # Errors
    /// [`OptionsError::Period`] naming the first UAV whose period is outside
    /// `1..=MAX_PERIOD`.
    pub fn new(return_to_start: bool, periods: Vec<u32>) -> Result<PlanOptions, OptionsError> {
        if let Some((uav, &period)) = periods
            .iter()
            .enumerate()
            .find(|&(_, &p)| !(1..=MAX_PERIOD).contains(&p))
        {
            return Err(OptionsError::Period { uav, period });
        }
        Ok(PlanOptions {
            return_to_start,
            periods,
            separation: 0,
            sorties: None,
        })
    }

    /// The same options with battery-limited sorties: `endurance` is the most epochs one
    /// sortie may last, take-off to landing (one entry for all UAVs, or one per UAV), and
    /// `swap` the fewest epochs on the ground between two sorties.
    ///
    /// # Errors
    /// [`OptionsError::SortieEpochs`] naming the first endurance outside
    /// `MIN_SORTIE_EPOCHS..=MAX_SORTIE_EPOCHS` (or UAV 0 for an empty list),
    /// [`OptionsError::SwapEpochs`] for a swap above [`MAX_SWAP_EPOCHS`].
    pub fn with_sorties(
        mut self,
        endurance: Vec<u32>,
        swap: u32,
    ) -> Result<PlanOptions, OptionsError> {
        if endurance.is_empty() {
            return Err(OptionsError::SortieEpochs { uav: 0, epochs: 0 });
        }
        if let Some((uav, &epochs)) = endurance
            .iter()
            .enumerate()
            .find(|&(_, &e)| !(MIN_SORTIE_EPOCHS..=MAX_SORTIE_EPOCHS).contains(&e))
        {
            return Err(OptionsError::SortieEpochs { uav, epochs });
        }
        if swap > MAX_SWAP_EPOCHS {
            return Err(OptionsError::SwapEpochs { epochs: swap });
        }
        self.sorties = Some(Sorties { endurance, swap });
        Ok(self)
    }

    /// The battery limits, if the UAVs fly sorties.
    pub fn sorties(&self) -> Option<&Sorties> {
        self.sorties.as_ref()
    }

    /// Whether every UAV ends the plan on its start: with return to start, or at the end of
    /// its last sortie.
    pub fn ends_home(&self) -> bool {
        self.return_to_start || self.sorties.is_some()
    }

    /// The same options with a separation of `separation` epochs: no UAV enters a cell that
    /// another UAV occupied within the last `separation` epochs.
    ///
    /// # Errors
    /// [`OptionsError::Separation`] when it is above [`MAX_SEPARATION`].
    pub fn with_separation(mut self, separation: u32) -> Result<PlanOptions, OptionsError> {
        if separation > MAX_SEPARATION {
            return Err(OptionsError::Separation { separation });
        }
        self.separation = separation;
        Ok(self)
    }

    /// The separation `k`, in epochs (0: the paper's rule).
    pub fn separation(&self) -> u32 {
        self.separation
    }

    /// Whether every UAV flies back to its start.
    pub fn return_to_start(&self) -> bool {
        self.return_to_start
    }

    /// The periods given, one per UAV from UAV 0 (UAVs past the end have period 1).
    pub fn periods(&self) -> &[u32] {
        &self.periods
    }

    /// The same options without the flight back (always valid).
    #[must_use]
    pub(crate) fn without_return(mut self) -> PlanOptions {
        self.return_to_start = false;
        self
    }

    /// The period of UAV `uav`.
    pub fn period(&self, uav: usize) -> u32 {
        self.periods.get(uav).copied().unwrap_or(1)
    }

    /// Whether the options are those of the paper (no return, all at speed 1, no separation
    /// beyond the paper's rule).
    pub(crate) fn is_paper(&self) -> bool {
        self.moves_as_in_paper() && self.separation == 0
    }

    /// Whether the UAVs move as in the paper (no return, all at speed 1), whatever the
    /// separation.
    pub(crate) fn moves_as_in_paper(&self) -> bool {
        !self.ends_home() && self.periods.iter().all(|&p| p == 1)
    }

    /// Checks that the options fit a mission of `n_uavs` UAVs and the planner.
    ///
    /// # Errors
    /// An [`OptionsError`] naming the option at fault.
    pub(crate) fn fit(&self, n_uavs: usize, planner: Planner) -> Result<(), OptionsError> {
        if self.periods.len() > n_uavs {
            return Err(OptionsError::TooManyPeriods {
                n_periods: self.periods.len(),
                n_uavs,
            });
        }
        if let Some(sorties) = &self.sorties
            && sorties.endurance.len() != 1
            && sorties.endurance.len() != n_uavs
        {
            return Err(OptionsError::SortieCount {
                given: sorties.endurance.len(),
                n_uavs,
            });
        }
        if planner == Planner::Paper {
            if self.sorties.is_some() {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "fly battery-limited sorties (its UAVs never re-enter a cell)",
                });
            }
            if self.return_to_start {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "return to start (its UAVs never re-enter a cell)",
                });
            }
            if self.separation > 0 {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "keep a separation in time between UAVs (its UAVs never wait)",
                });
            }
            if !self.is_paper() {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "fly UAVs at different speeds",
                });
            }
        }
        Ok(())
    }

    /// Checks that some UAV can reach each free cell and come back within one of its
    /// sorties: at distance `d` and period `p` the round trip lasts `(2d - 1) p + 1` epochs,
    /// take-off to landing (it leaves home in an epoch divisible by `p`). A cell no UAV could
    /// fly to would make a plan without end; the planners give each cell to a UAV that
    /// reaches it.
    ///
    /// # Errors
    /// [`OptionsError::SortieReach`] naming the first such cell and the UAV that comes
    /// nearest to reaching it.
    pub(crate) fn fit_sorties(&self, mission: &Mission) -> Result<(), OptionsError> {
        let Some(sorties) = &self.sorties else {
            return Ok(());
        };
        let grid = mission.grid();
        let table = MoveTable::new(grid);
        let from_starts: Vec<Vec<u32>> = mission
            .starts()
            .iter()
            .map(|&start| {
                let start = table.dense_of(grid.index(start)).expect("starts are free") as u32;
                distances(&table, &[start])
            })
            .collect();
        for cell in 0..table.n_free() {
            // Per UAV that reaches the cell at all: the epochs over its endurance, and the
            // round trip (the one least over names the cell's nearest UAV).
            let nearest = from_starts
                .iter()
                .enumerate()
                .filter(|(_, from_start)| from_start[cell] != UNREACHABLE)
                .map(|(uav, from_start)| {
                    let needed = round_trip_epochs(from_start[cell], u64::from(self.period(uav)));
                    let endurance = sorties.endurance(uav);
                    (
                        needed.saturating_sub(u64::from(endurance)),
                        uav,
                        needed,
                        endurance,
                    )
                })
                .min();
            if let Some((over, uav, needed, endurance)) = nearest
                && over > 0
            {
                return Err(OptionsError::SortieReach {
                    uav,
                    cell: table.cell(cell),
                    endurance,
                    needed,
                });
            }
        }
        Ok(())
    }
}

/// The epochs, take-off to landing, of the shortest sortie that reaches a cell `moves` away
/// at period `period`: it leaves in an epoch divisible by `period`, so the epoch before is
/// its take-off, and makes `2 moves` moves, one every `period` epochs.
pub fn round_trip_epochs(moves: u32, period: u64) -> u64 {
    if moves == 0 {
        0
    } else {
        (2 * u64::from(moves) - 1) * period + 1
    }
}

/// How close to the lower bound a plan must come for a planner to stop searching, in percent
/// of the bound, valid by construction: a finite number from 0 to [`MAX_TARGET_GAP`]. The
/// default, 0, stops only at the bound itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TargetGap(f64);

/// The largest accepted target gap, in percent.
pub const MAX_TARGET_GAP: f64 = 1000.0;

/// Why a target gap is out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the target gap must be a percentage from 0 to {max}, got {pct}", max = MAX_TARGET_GAP)]
pub struct TargetGapError {
    pub pct: f64,
}

impl TargetGap {
    /// A target gap of `pct` percent.
    ///
    /// # Errors
    /// [`TargetGapError`] when `pct` is not a finite number from 0 to [`MAX_TARGET_GAP`].
    pub fn new(pct: f64) -> Result<TargetGap, TargetGapError> {
        if pct.is_finite() && (0.0..=MAX_TARGET_GAP).contains(&pct) {
            Ok(TargetGap(pct))
        } else {
            Err(TargetGapError { pct })
        }
    }

    /// The gap, in percent of the lower bound.
    pub fn percent(self) -> f64 {
        self.0
    }

    /// The most epochs a plan may take and still be within the gap of `lower`: the largest
    /// `e` with `100 (e - lower) / lower <= pct`, the plan's reported gap.
    pub fn target_epochs(self, lower: u32) -> u32 {
        let allowance = (f64::from(lower) * self.0 / 100.0 + 1e-9).floor();
        // At most 10 x a u32 bound: saturates rather than wraps.
        lower.saturating_add(allowance.min(f64::from(u32::MAX)) as u32)
    }
}
