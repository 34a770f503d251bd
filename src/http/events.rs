//! `GET /v1/jobs/{id}/events`: Server-Sent Events of a job's progress, then its end.
//!
//! Events: `progress` (data: the progress JSON, id: the generation) whenever a generation
//! completes — a slow client may miss some, it always gets the latest — then one `done`
//! (data: the job JSON, as `GET /v1/jobs/{id}` gives it) when the job is finished, and the
//! stream closes. A finished job gives `done` at once. Comments keep the connection alive.
//! A client reconnecting with `Last-Event-ID: N` gets only the generations after N. With a
//! shared store the stream follows the job wherever it runs (see `Jobs::subscribe`).

use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream};
use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

use super::error::{ApiError, ApiPath};
use super::jobs::job_id;
use super::state::AppState;
use super::views::job_view;
use crate::jobs::{JobId, Jobs, LiveState};
use crate::wire::ProgressView;

struct Follow {
    jobs: Arc<Jobs>,
    id: JobId,
    /// `None` once the job is known to be finished.
    live: Option<watch::Receiver<LiveState>>,
    last_generation: Option<u32>,
    /// From `Last-Event-ID`: generations up to this one were sent before a reconnect.
    seen_through: Option<u32>,
    shutdown: CancellationToken,
    done: bool,
    /// This stream's slot of `--max-event-streams`, given back when the stream is dropped.
    _slot: tokio::sync::OwnedSemaphorePermit,
}

pub(crate) async fn job_events(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let id = job_id(&id)?;
    // An id this server did not send (or none) resumes nothing.
    let seen_through = headers
        .get("last-event-id")
        .and_then(|value| value.to_str().ok())
        .and_then(|value| value.trim().parse::<u32>().ok());
    let slot = Arc::clone(&state.event_streams)
        .try_acquire_owned()
        .map_err(|_| ApiError::TooManyStreams {
            limit: state.max_event_streams,
            retry_after: state.retry_after_secs,
        })?;
    // Subscribe before reading the row, so an end between the two is not missed.
    let mut live = state.jobs.subscribe(id);
    let Some((record, _)) = state.jobs.get(id).await? else {
        return Err(ApiError::NotFound {
            detail: format!("no job {id}"),
        });
    };
    // A job already finished in the store gets its `done` at once, even while its live
    // state is still being dropped.
    if record.status.is_terminal() {
        live = None;
    }
    let follow = Follow {
        jobs: Arc::clone(&state.jobs),
        id,
        live,
        last_generation: None,
        seen_through,
        shutdown: state.shutdown.clone(),
        done: false,
        _slot: slot,
    };
    let events = stream::unfold(follow, |mut follow| async move {
        let event = follow.next_event().await?;
        Some((Ok(event), follow))
    });
    Ok(Sse::new(events).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

impl Follow {
    /// The next event, or `None` to close the stream.
    async fn next_event(&mut self) -> Option<Event> {
        if self.done {
            return None;
        }
        while let Some(live) = self.live.as_mut() {
            let state = *live.borrow_and_update();
            if state.status.is_terminal() {
                self.live = None;
                break;
            }
            if let Some(progress) = state.progress
                && self.last_generation != Some(progress.generation)
                && self
                    .seen_through
                    .is_none_or(|seen| progress.generation > seen)
            {
                self.last_generation = Some(progress.generation);
                let data = serde_json::to_string(&ProgressView::from(&progress)).ok()?;
                return Some(
                    Event::default()
                        .event("progress")
                        .id(progress.generation.to_string())
                        .data(data),
                );
            }
            tokio::select! {
                changed = live.changed() => {
                    // The sender is dropped with the live state: the job has ended (or a
                    // shutdown requeued it); the store says which.
                    if changed.is_err() {
                        self.live = None;
                    }
                }
                () = self.shutdown.cancelled() => return None,
            }
        }
        self.done = true;
        let (record, progress) = self.jobs.get(self.id).await.ok()??;
        if !record.status.is_terminal() {
            // Requeued by a shutdown: nothing final to tell.
            return None;
        }
        let data = serde_json::to_string(&job_view(record, progress).ok()?).ok()?;
        Some(Event::default().event("done").data(data))
    }
}
