//! The shared vocabulary every planner uses and none owns: the grid and its cells, the
//! validated mission, the free-cell graph, the lower bounds, the planners' names and
//! rules, plan options, and the plan a planner returns.
//!
//! It imports nothing else from `plan`: no GA, no simulator, no planner. No I/O here.

pub mod bounds;
pub mod graph;
pub mod grid;
pub mod mission;
pub mod options;
pub mod plan;
pub mod planner;

pub use bounds::Bounds;
pub use graph::MoveTable;
pub use grid::{Cell, Grid, ParseError, ParseErrorKind};
pub use mission::{Mission, MissionError};
pub use options::{
    MAX_PERIOD, MAX_SEPARATION, MAX_SORTIE_EPOCHS, MAX_SWAP_EPOCHS, MAX_TARGET_GAP,
    MIN_SORTIE_EPOCHS, OptionsError, PlanOptions, Sorties, TargetGap, TargetGapError,
    round_trip_epochs,
};
pub use plan::{Plan, PlanStats, Progress, Sortie, Stop, StopReason, Trajectory};
pub use planner::Planner;
pub(crate) use planner::Rules;
