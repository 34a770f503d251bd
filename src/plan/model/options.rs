//! Plan options beyond the paper's setting (return to start, UAV speeds) and their
//! validation against a mission and planner.
//!
//! No I/O here; the options' defaults are the paper's setting.

use super::planner::Planner;

/// Options beyond the paper's setting.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Every UAV flies back to its start; the makespan includes the flight back.
    pub return_to_start: bool,
    /// Per UAV, its period: a UAV of period `p` (speed `1/p`) moves only in epochs divisible
    /// by `p`. Missing entries are 1.
    pub periods: Vec<u32>,
}

/// The largest accepted UAV period (slowest speed 1/16).
pub const MAX_PERIOD: u32 = 16;

/// Why plan options do not fit a mission or planner.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OptionsError {
    #[error("{n_periods} speeds given for {n_uavs} UAVs")]
    TooManyPeriods { n_periods: usize, n_uavs: usize },
    #[error("speed of UAV {uav}: the period must be between 1 and {max}, got {period}", max = MAX_PERIOD)]
    Period { uav: usize, period: u32 },
    #[error("the {planner} planner cannot {what}; use the revisit or greedy planner")]
    Unsupported {
        planner: &'static str,
        what: &'static str,
    },
}

impl PlanOptions {
    /// The period of UAV `uav`.
    pub fn period(&self, uav: usize) -> u32 {
        self.periods.get(uav).copied().unwrap_or(1)
    }

    /// Whether the options are those of the paper (no return, all at speed 1).
    pub(crate) fn is_paper(&self) -> bool {
        !self.return_to_start && self.periods.iter().all(|&p| p == 1)
    }

    /// Checks the options against a mission and planner.
    ///
    /// # Errors
    /// An [`OptionsError`] naming the UAV or option at fault.
    pub fn validate(&self, n_uavs: usize, planner: Planner) -> Result<(), OptionsError> {
        if self.periods.len() > n_uavs {
            return Err(OptionsError::TooManyPeriods {
                n_periods: self.periods.len(),
                n_uavs,
            });
        }
        if let Some((uav, &period)) = self
            .periods
            .iter()
            .enumerate()
            .find(|&(_, &p)| !(1..=MAX_PERIOD).contains(&p))
        {
            return Err(OptionsError::Period { uav, period });
        }
        if planner == Planner::Paper {
            if self.return_to_start {
                return Err(OptionsError::Unsupported {
                    planner: "paper",
                    what: "return to start (its UAVs never re-enter a cell)",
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
