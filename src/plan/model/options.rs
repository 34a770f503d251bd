//! Plan options beyond the paper's setting (return to start, UAV speeds, a separation in
//! time between UAVs), valid by construction, and the check of their fit to a mission and
//! planner.
//!
//! No I/O here; the options' defaults are the paper's setting.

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
}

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
        })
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
        !self.return_to_start && self.periods.iter().all(|&p| p == 1)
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
        if planner == Planner::Paper {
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
