//! The job JSON: a job's status and progress, the job, and a page of jobs.

use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

/// The state of a job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum JobStatusView {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

/// Progress of a running or finished job.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ProgressView {
    pub generation: u32,
    pub generations: u32,
    pub best_fitness: u32,
    pub evaluations: u64,
}

impl From<&crate::plan::Progress> for ProgressView {
    fn from(progress: &crate::plan::Progress) -> Self {
        ProgressView {
            generation: progress.generation,
            generations: progress.generations,
            best_fitness: progress.best_fitness,
            evaluations: progress.evaluations,
        }
    }
}

/// `GET /v1/jobs/{id}`: a job. `request`, `result` and `error` are stored JSON, served as
/// stored (byte for byte).
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct JobView {
    pub id: String,
    pub status: JobStatusView,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Times a worker started the job (a restart interrupting a run counts).
    pub attempts: u32,
    /// A cancel was asked for and the job has not stopped yet, or stopped because of it.
    pub cancel_requested: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub progress: Option<ProgressView>,
    pub request: Box<RawValue>,
    /// The plan: final for `succeeded`, the best so far for `cancelled` (null if it never ran).
    pub result: Option<Box<RawValue>>,
    /// Why a `failed` job failed.
    pub error: Option<Box<RawValue>>,
}

/// One job in a list: the job without its request, result and error.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct JobSummaryView {
    pub id: String,
    pub status: JobStatusView,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub attempts: u32,
    pub cancel_requested: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    pub progress: Option<ProgressView>,
}

/// `GET /v1/jobs`: a page of jobs, newest first; `next_cursor` fetches the next page.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct JobListView {
    pub items: Vec<JobSummaryView>,
    pub next_cursor: Option<String>,
}
