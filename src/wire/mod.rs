//! The JSON contract, mirroring `openapi.yaml`: the only place with serde derives for domain
//! data. One file per seam: the plan, the mission's georeference, the mission's field on the Earth, how it is flown, the mission request and its
//! validation, the field paths its errors name, the service's work limits, jobs, problems and
//! the built-in maps. Everything is re-exported here, so callers write `crate::wire::PlanView`.
//!
//! No I/O here: the views convert to and from `plan` and `geo` types, nothing more.

mod area;
mod field;
mod flight;
mod geo;
mod job;
mod limits;
mod maps;
mod plan;
mod problem;
mod request;

// The mission request with its validation, the limits and the plan JSON are used outside the
// crate (by the CLI, the integration tests, the load example and the fuzz targets); the views
// of jobs, problems and maps only by the HTTP layer.
pub use area::{
    DroppedView, FieldPreviewRequest, FieldPreviewView, FieldReportView, FieldSpec, RotationView,
    RuleView,
};
pub use field::{FieldPath, InputError};
pub use flight::{CameraView, EndActionView, FirmwareView, FlightView, VehicleView};
pub use geo::{GeoView, LatLonView};
pub use limits::{Limits, MIB, memory_estimate};
pub use plan::{
    BoundsView, CellView, DriftView, PlanView, StatsView, StopReasonView, UavDriftView,
    UavPathView, plan_from_view,
};
pub use request::{
    CreateJobRequest, DEFAULT_PLANNER, GaParams, MapSpec, PlanInput, PlannerView, RevisitParams,
};

pub(crate) use job::{
    JobListView, JobStatusView, JobSummaryView, JobView, ProgressView, WebhookStatusView,
    WebhookView,
};
pub(crate) use maps::{MapListView, MapView};
pub(crate) use plan::{cell_from_view, cell_view};
pub(crate) use problem::{ProblemKind, ProblemView};
