//! The planning core: the shared model (grid, mission, free-cell graph, bounds, plan), the
//! paper's GA and its planner, the revisit and greedy planners, `solve` on top, and the
//! independent plan checker.
//!
//! Pure: no I/O, no async, no clock, no logging, no serde, no thread pool of its own
//! (parallel work uses the caller's rayon pool).
//!
//! Dependencies point one way: `model` <- `ga` <- `paper`; `model` <- `ga` <- `revisit`
//! (its decoder GA); `solve` -> `paper`, `revisit`. `check` and `generate` use `model` only.

pub mod check;
pub mod ga;
pub mod generate;
pub mod model;
mod paper;
mod revisit;
mod solve;

// Outside code names these two model modules by path (`plan::grid::MAX_SIDE`).
pub use model::{grid, mission};

pub use ga::{ConfigError, GaConfig, GaParameters};
pub use model::{
    Bounds, Cell, Grid, MAX_PERIOD, MAX_SEPARATION, MAX_SORTIE_EPOCHS, MAX_SWAP_EPOCHS,
    MAX_TARGET_GAP, MIN_SORTIE_EPOCHS, Mission, MissionError, OptionsError, ParseError, Plan,
    PlanOptions, PlanStats, Planner, Progress, Sortie, Sorties, Stop, StopReason, TargetGap,
    TargetGapError, Trajectory,
};
pub use paper::plan_paper;
pub(crate) use revisit::WEDGE_BYTES;
pub use revisit::{MAX_BUDGET, MAX_RESTARTS, RevisitConfig, RevisitParameters};
pub use solve::{Settings, solve};

#[cfg(test)]
mod tests;
