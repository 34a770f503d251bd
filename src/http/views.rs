//! The JSON views of jobs: a stored [`JobRecord`] (and its live progress) as the `wire` job
//! JSON that `GET /v1/jobs`, `GET /v1/jobs/{id}` and the event stream answer.
//!
//! The stored `request`, `result` and `error` columns are served as stored, byte for byte.

use serde_json::value::RawValue;

use crate::jobs::{
    DeliveryState, JobId, JobRecord, JobStatus, StoreError, WebhookRecord, format_time,
};
use crate::plan::Progress;
use crate::wire::{
    JobStatusView, JobSummaryView, JobView, ProgressView, WebhookStatusView, WebhookView,
};

impl From<JobStatus> for JobStatusView {
    fn from(status: JobStatus) -> JobStatusView {
        match status {
            JobStatus::Queued => JobStatusView::Queued,
            JobStatus::Running => JobStatusView::Running,
            JobStatus::Succeeded => JobStatusView::Succeeded,
            JobStatus::Failed => JobStatusView::Failed,
            JobStatus::Cancelled => JobStatusView::Cancelled,
        }
    }
}

/// The JSON view of a job.
///
/// # Errors
/// [`StoreError::Corrupt`] when a stored JSON column does not parse.
pub(crate) fn job_view(record: JobRecord, live: Option<Progress>) -> Result<JobView, StoreError> {
    let progress = progress_view(&record, live)?;
    let webhook = record.webhook.as_ref().map(webhook_view);
    Ok(JobView {
        id: record.id.to_string(),
        status: record.status.into(),
        created_at: format_time(record.created_at),
        started_at: record.started_at.map(format_time),
        finished_at: record.finished_at.map(format_time),
        attempts: record.attempts,
        cancel_requested: record.cancel_requested,
        label: record.label.clone(),
        progress,
        request: raw(&record.request, record.id, "request")?,
        result: record
            .result
            .as_deref()
            .map(|json| raw(json, record.id, "result"))
            .transpose()?,
        error: record
            .error
            .as_deref()
            .map(|json| raw(json, record.id, "error"))
            .transpose()?,
        webhook,
    })
}

/// Where a job's webhook stands.
fn webhook_view(webhook: &WebhookRecord) -> WebhookView {
    let status = match webhook.state {
        DeliveryState::Waiting => WebhookStatusView::Waiting,
        DeliveryState::Pending => WebhookStatusView::Pending,
        DeliveryState::Delivered => WebhookStatusView::Delivered,
        DeliveryState::Failed => WebhookStatusView::Failed,
    };
    WebhookView {
        url: webhook.url.clone(),
        status,
        attempts: webhook.attempts,
        last_status_code: webhook.last_status,
        last_error: webhook.last_error.clone(),
        next_attempt_at: webhook
            .next_attempt_at
            .filter(|_| webhook.state == DeliveryState::Pending)
            .map(format_time),
        delivered_at: webhook.delivered_at.map(format_time),
    }
}

/// The body of a job's webhook: a Standard Webhooks event envelope, `type`
/// (`job.succeeded`, `job.failed` or `job.cancelled`), `timestamp` (when the job ended) and
/// `data`, the job as `GET /v1/jobs/{id}` gives it without its `webhook` member. The same
/// bytes on every attempt, since an ended job does not change.
///
/// # Errors
/// [`StoreError::Corrupt`] when a stored JSON column does not parse.
pub(crate) fn webhook_body(mut record: JobRecord) -> Result<Vec<u8>, StoreError> {
    #[derive(serde::Serialize)]
    struct Event {
        #[serde(rename = "type")]
        kind: String,
        timestamp: String,
        data: JobView,
    }
    record.webhook = None;
    let event = Event {
        kind: format!("job.{}", record.status.as_str()),
        timestamp: format_time(record.finished_at.unwrap_or(record.created_at)),
        data: job_view(record, None)?,
    };
    serde_json::to_vec(&event).map_err(|err| StoreError::Corrupt {
        id: event.data.id.clone(),
        problem: format!("the webhook body does not serialise: {err}"),
    })
}

/// The JSON view of a job in a list.
///
/// # Errors
/// [`StoreError::Corrupt`] when the stored progress does not parse.
pub(crate) fn job_summary_view(
    record: JobRecord,
    live: Option<Progress>,
) -> Result<JobSummaryView, StoreError> {
    let progress = progress_view(&record, live)?;
    Ok(JobSummaryView {
        id: record.id.to_string(),
        status: record.status.into(),
        created_at: format_time(record.created_at),
        started_at: record.started_at.map(format_time),
        finished_at: record.finished_at.map(format_time),
        attempts: record.attempts,
        cancel_requested: record.cancel_requested,
        label: record.label,
        progress,
    })
}

/// The live progress of a running job, else the progress stored when it ended.
fn progress_view(
    record: &JobRecord,
    live: Option<Progress>,
) -> Result<Option<ProgressView>, StoreError> {
    if let Some(progress) = live {
        return Ok(Some(ProgressView::from(&progress)));
    }
    record
        .progress
        .as_deref()
        .map(|json| {
            serde_json::from_str(json).map_err(|err| StoreError::Corrupt {
                id: record.id.to_string(),
                problem: format!("progress is not JSON: {err}"),
            })
        })
        .transpose()
}

fn raw(json: &str, id: JobId, column: &str) -> Result<Box<RawValue>, StoreError> {
    RawValue::from_string(json.to_owned()).map_err(|err| StoreError::Corrupt {
        id: id.to_string(),
        problem: format!("{column} is not JSON: {err}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(status: JobStatus) -> JobRecord {
        JobRecord {
            id: JobId::new(),
            status,
            created_at: 1_700_000_000_000,
            started_at: Some(1_700_000_000_250),
            finished_at: None,
            attempts: 1,
            cancel_requested: false,
            label: Some("yard".to_owned()),
            client: String::new(),
            request: r#"{"map":{"name":"map1"},"uavs":2}"#.to_owned(),
            progress: Some(
                r#"{"generation":3,"generations":10,"best_fitness":5,"evaluations":60}"#.to_owned(),
            ),
            result: None,
            error: None,
            webhook: None,
        }
    }

    #[test]
    fn a_job_is_served_with_its_stored_json_as_stored() {
        let record = record(JobStatus::Failed);
        let view = job_view(record.clone(), None).unwrap();
        assert_eq!(view.status, JobStatusView::Failed);
        assert_eq!(view.created_at, "2023-11-14T22:13:20.000Z");
        assert_eq!(view.started_at.as_deref(), Some("2023-11-14T22:13:20.250Z"));
        assert_eq!(view.request.get(), record.request);
        assert_eq!(view.progress.map(|p| p.generation), Some(3));
        let summary = job_summary_view(record, None).unwrap();
        assert_eq!(summary.label.as_deref(), Some("yard"));
    }

    #[test]
    fn live_progress_wins_and_a_corrupt_column_is_an_error() {
        let live = Progress {
            generation: 7,
            generations: 10,
            best_fitness: 4,
            evaluations: 140,
        };
        let view = job_view(record(JobStatus::Running), Some(live)).unwrap();
        assert_eq!(view.progress.map(|p| p.generation), Some(7));
        let mut corrupt = record(JobStatus::Succeeded);
        corrupt.result = Some("{not json".to_owned());
        assert!(matches!(
            job_view(corrupt, None),
            Err(StoreError::Corrupt { .. })
        ));
        let mut corrupt = record(JobStatus::Succeeded);
        corrupt.progress = Some("[".to_owned());
        assert!(matches!(
            job_summary_view(corrupt, None),
            Err(StoreError::Corrupt { .. })
        ));
    }

    #[test]
    fn every_status_has_its_view() {
        let names: Vec<String> = JobStatus::ALL
            .into_iter()
            .map(|status| serde_json::to_string(&JobStatusView::from(status)).unwrap())
            .collect();
        let expected: Vec<String> = JobStatus::ALL
            .into_iter()
            .map(|status| format!("\"{}\"", status.as_str()))
            .collect();
        assert_eq!(names, expected);
    }
}
