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
    /// The delivery of the job's webhook, for a job submitted with a `callback_url`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub webhook: Option<WebhookView>,
}

/// Where a job's webhook delivery stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum WebhookStatusView {
    /// The job has not ended yet.
    Waiting,
    /// The job ended; the webhook is being delivered (or waits for its next attempt).
    Pending,
    /// The receiver answered 2xx.
    Delivered,
    /// Every attempt failed (or the delivery grew too old): no more attempts.
    Failed,
}

/// `webhook` of a job: each delivery's outcome.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct WebhookView {
    pub url: String,
    pub status: WebhookStatusView,
    /// Attempts made so far.
    pub attempts: u32,
    /// The HTTP status of the last attempt's answer, when one came.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_status_code: Option<u16>,
    /// Why the last attempt failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_error: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_attempt_at: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delivered_at: Option<String>,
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
