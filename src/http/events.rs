//! `GET /v1/jobs/{id}/events`: Server-Sent Events of a job's progress, then its end.
//!
//! Events: `progress` (data: the progress JSON, id: the generation) whenever a generation
//! completes — a slow client may miss some, it always gets the latest — then one `done`
//! (data: the job JSON, as `GET /v1/jobs/{id}` gives it) when the job is finished, and the
//! stream closes. A finished job gives `done` at once. Comments keep the connection alive.
//! A client reconnecting with `Last-Event-ID: N` gets only the generations after N. With a
//! shared store the stream follows the job wherever it runs (see `Jobs::subscribe`).

use std::collections::HashMap;
use std::convert::Infallible;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::stream::{self, Stream};
use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

use super::auth::Client;
use super::error::{ApiError, ApiPath};
use super::jobs::job_id;
use super::state::AppState;
use super::views::job_view;
use crate::jobs::{JobId, Jobs, LiveState, Scope};
use crate::wire::ProgressView;

/// The event streams each client holds open, bounded per client.
#[derive(Debug)]
pub(crate) struct ClientStreams {
    limit: usize,
    /// A `std` mutex: a lookup and an add, never across an `.await`.
    open: Mutex<HashMap<String, usize>>,
}

/// One client's open stream, given back when dropped.
struct ClientStream {
    streams: Arc<ClientStreams>,
    client: String,
}

impl ClientStreams {
    pub(crate) fn new(limit: usize) -> ClientStreams {
        ClientStreams {
            limit,
            open: Mutex::new(HashMap::new()),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, usize>> {
        self.open
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// A stream for `client`, unless it holds its most already.
    fn open(self: &Arc<Self>, client: &str) -> Option<ClientStream> {
        let mut open = self.lock();
        let count = open.entry(client.to_owned()).or_default();
        if *count >= self.limit {
            return None;
        }
        *count += 1;
        Some(ClientStream {
            streams: Arc::clone(self),
            client: client.to_owned(),
        })
    }
}

impl Drop for ClientStream {
    fn drop(&mut self) {
        let mut open = self.streams.lock();
        if let Some(count) = open.get_mut(&self.client) {
            *count -= 1;
            if *count == 0 {
                open.remove(&self.client);
            }
        }
    }
}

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
    /// And of `--max-event-streams-per-client`.
    _client_slot: ClientStream,
}

pub(crate) async fn job_events(
    State(state): State<AppState>,
    client: Client,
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
    let client_slot =
        state
            .client_streams
            .open(&client.id)
            .ok_or_else(|| ApiError::QuotaExceeded {
                detail: format!(
                    "this client holds {} event streams open, the most one client may \
                 (--max-event-streams-per-client); close one first",
                    state.client_streams.limit
                ),
                retry_after: state.retry_after_secs,
            })?;
    // Subscribe before reading the row, so an end between the two is not missed.
    let mut live = state.jobs.subscribe(id);
    let Some((record, _)) = state.jobs.get(id, &client.scope()).await? else {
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
        _client_slot: client_slot,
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
        // The stream was opened for a job this client sees: the end needs no second check.
        let (record, progress) = self.jobs.get(self.id, &Scope::All).await.ok()??;
        if !record.status.is_terminal() {
            // Requeued by a shutdown: nothing final to tell.
            return None;
        }
        let data = serde_json::to_string(&job_view(record, progress).ok()?).ok()?;
        Some(Event::default().event("done").data(data))
    }
}
