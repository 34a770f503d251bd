//! The JSON contract, mirroring `openapi.yaml`: the only place with serde derives for domain
//! data. One file per seam: the plan, the mission's georeference, the mission request and its
//! validation, the field paths its errors name, the service's work limits, jobs, problems and
//! the built-in maps. Everything is re-exported here, so callers write `crate::wire::PlanView`.
//!
//! No I/O here: the views convert to and from `plan` and `geo` types, nothing more.

mod field;
mod geo;
mod job;
mod limits;
mod maps;
mod plan;
mod problem;
mod request;

pub use field::{FieldPath, InputError};
pub use geo::{GeoView, LatLonView};
pub use job::{JobListView, JobStatusView, JobSummaryView, JobView, ProgressView};
pub use limits::Limits;
pub use maps::{MapListView, MapSummaryView, MapView};
pub use plan::{
    BoundsView, CellView, PlanView, StatsView, StopReasonView, UavPathView, cell_from_view,
    cell_view, plan_from_view,
};
pub use problem::{ProblemKind, ProblemView};
pub use request::{
    CreateJobRequest, DEFAULT_PLANNER, GaParams, MAX_GENOME_BYTES, MAX_LABEL_CHARS, MAX_RESTARTS,
    MapSpec, PlanInput, PlannerView, RevisitParams,
};
