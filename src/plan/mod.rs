//! The planning core: grid, mission, bounds, simulation and fitness, the GA, and the
//! independent plan checker.
//!
//! Pure: no I/O, no async, no clock, no logging, no serde, no thread pool of its own
//! (parallel work uses the caller's rayon pool).

pub mod bounds;
pub mod check;
pub mod deconflict;
pub mod ga;
pub mod generate;
pub mod grid;
pub mod mission;
pub mod revisit;
pub mod route;
pub mod sim;
pub mod solution;
pub mod split;
pub mod territory;

pub use bounds::Bounds;
pub use ga::{GaConfig, Progress, StopReason};
pub use grid::{Cell, Grid, ParseError};
pub use mission::{Mission, MissionError};
pub use revisit::{RevisitConfig, plan_revisit};
pub use solution::{
    OptionsError, Plan, PlanOptions, PlanStats, Planner, Rules, Settings, SettingsError,
    Trajectory, plan_paper, solve,
};

#[cfg(test)]
mod tests;
