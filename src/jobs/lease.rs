//! A claim's lease while its job runs, and the write of its end.
//!
//! With a shared store, a heartbeat renews the lease of every job running here about once a
//! second, stores the job's progress (so any replica reports it) and brings back a cancel
//! asked on any replica; a lease found lost (it expired and another replica claimed the job)
//! stops the run, whose end is then written by nobody here. The end of a run is written until
//! the store takes it: a failed write is retried, never taken as done.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use tokio::task::JoinHandle;
use tracing::{error, info, warn};

use super::{Beat, Finish, JobId, Jobs, Live, now_ms};
use crate::plan::Progress;
use crate::wire::ProgressView;

/// The longest wait between two heartbeats of a running job.
const HEARTBEAT: Duration = Duration::from_secs(1);

/// The longest wait between two tries at writing a job's end.
const MAX_RETRY: Duration = Duration::from_secs(5);

/// The progress stored on a job, read back; `None` when there is none (or it is damaged:
/// progress is informative, the job is not failed for it).
pub(super) fn stored_progress(json: Option<&str>) -> Option<Progress> {
    let view: ProgressView = serde_json::from_str(json?).ok()?;
    Some(Progress {
        generation: view.generation,
        generations: view.generations,
        best_fitness: view.best_fitness,
        evaluations: view.evaluations,
    })
}

impl Jobs {
    /// Starts the heartbeat of job `id`, claimed here, when the store is shared; the caller
    /// aborts it once the job's end is written.
    pub(super) fn start_heartbeat(
        self: &Arc<Self>,
        id: JobId,
        live: &Arc<Live>,
    ) -> Option<JoinHandle<()>> {
        if !self.store.is_shared() {
            return None;
        }
        let jobs = Arc::clone(self);
        let live = Arc::clone(live);
        let every = HEARTBEAT
            .min(jobs.config.lease / 3)
            .max(Duration::from_millis(10));
        Some(tokio::spawn(async move {
            let mut ticks = tokio::time::interval(every);
            ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            // The first tick is at once; the claim has just set the lease.
            ticks.tick().await;
            let mut stored_generation = None;
            loop {
                ticks.tick().await;
                let progress = live.state.borrow().progress;
                let json = progress
                    .filter(|p| Some(p.generation) != stored_generation)
                    .map(|p| {
                        serde_json::to_string(&ProgressView::from(&p)).expect("progress serialises")
                    });
                let beat = jobs
                    .store
                    .heartbeat(id, live.lease(), now_ms() + jobs.lease_ms(), json)
                    .await;
                match beat {
                    Ok(Beat::Renewed { cancel_requested }) => {
                        stored_generation = progress.map(|p| p.generation);
                        if cancel_requested && !live.user_cancel.swap(true, Ordering::SeqCst) {
                            info!("cancel asked on another replica; the job stops");
                            live.cancel.store(true, Ordering::SeqCst);
                        }
                    }
                    Ok(Beat::Lost) => {
                        warn!(
                            "the job's lease was lost (it expired and another replica claimed \
                             the job); this run stops and its result is dropped"
                        );
                        live.cancel.store(true, Ordering::SeqCst);
                        return;
                    }
                    Err(err) => warn!(error = %err, "cannot renew the job's lease"),
                }
            }
        }))
    }

    /// Writes a job's end, trying again while the store fails. `Some(false)` when the job
    /// was not this claim's any more; `None` when a shutdown came first: the row stays
    /// `running` and is recovered (at the next start, or by another replica once its lease
    /// expires).
    pub(super) async fn record_end(&self, id: JobId, live: &Live, finish: Finish) -> Option<bool> {
        let mut wait = Duration::from_millis(250);
        loop {
            match self
                .store
                .finish(id, live.lease(), now_ms(), finish.clone())
                .await
            {
                Ok(done) => return Some(done),
                Err(err) if self.stopping.is_cancelled() => {
                    error!(error = %err, "cannot record the job's end before shutdown; it is recovered later");
                    return None;
                }
                Err(err) => {
                    error!(error = %err, "cannot record the job's end; trying again");
                }
            }
            tokio::select! {
                () = tokio::time::sleep(wait) => {}
                () = self.stopping.cancelled() => {}
            }
            wait = (wait * 2).min(MAX_RETRY);
        }
    }
}
