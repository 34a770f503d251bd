//! A job's run, from its claim to its end: [`Jobs::run_claimed`] hands the claimed job to the
//! pool and records what came back; [`Jobs::end`] writes a terminal state.
//!
//! What a run's end means is decided by pure functions, testable without tokio: [`prepare`]
//! reads the stored request back into a mission (or the problem that fails the job), and
//! [`decide`] turns the worker's outcome and the job's flags (a user's cancel, the wall-time
//! limit) into an [`Ending`]: a terminal state with its problem, or back to the queue.
//! The methods around them only do the effects: the store, the live state, the logs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use tokio::sync::oneshot::error::RecvError;
use tokio::task::JoinHandle;
use tracing::{Instrument, error, info, info_span, warn};

use super::{Finish, JobId, JobRecord, JobStatus, Jobs, Live, Outcome};
use crate::export::drift;
use crate::export::mission::FlownPlan;
use crate::flight::Flight;
use crate::geo::GeoRef;
use crate::plan::{Grid, Progress, StopReason};
use crate::wire::{
    CreateJobRequest, DriftView, PlanInput, PlanView, ProblemKind, ProblemView, ProgressView,
};

/// What the worker gave back, reduced to what decides the job's end.
#[derive(Clone, Copy, Debug)]
pub(super) enum Worked {
    /// A plan: complete, or the best so far when the run was stopped (`Cancelled`).
    Planned(StopReason),
    /// The planner panicked.
    Panicked,
    /// The worker dropped the job without an answer.
    Lost,
}

impl Worked {
    fn of(outcome: &Result<Outcome, RecvError>) -> Worked {
        match outcome {
            Ok(Outcome::Planned { plan, .. }) => Worked::Planned(plan.stats.stop),
            Ok(Outcome::Panicked(_)) => Worked::Panicked,
            Err(_) => Worked::Lost,
        }
    }
}

/// The job's flags once its run is over.
#[derive(Clone, Copy, Debug)]
pub(super) struct Flags {
    /// A user asked to cancel the job.
    pub user_cancel: bool,
    /// The job ran past its wall-time limit.
    pub timed_out: bool,
    /// The mission's time limit (`time_limit_s`) ran out.
    pub time_up: bool,
}

/// How a run ends.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Ending {
    /// The job turns `status` (terminal), keeping the plan as its result when there is one,
    /// and `problem` as its error.
    Finish {
        status: JobStatus,
        problem: Option<ProblemView>,
    },
    /// A shutdown stopped the run: the job goes back to the queue for the next start.
    Requeue,
}

/// Decides how a run ends. A stopped run was stopped by the wall-time limit (it fails, keeping
/// its best plan), a user's cancel (it is cancelled, keeping its best plan), the mission's
/// time limit (it succeeds with its best plan, stop reason `time_limit`), or else a
/// shutdown, the only other source of the stop flag (it is queued again). A run that
/// completed succeeds, even if its time ran out meanwhile.
///
/// `job_timeout` is the wall-time limit, for the problem's detail.
pub(super) fn decide(worked: Worked, flags: Flags, job_timeout: Option<Duration>) -> Ending {
    let failed = |problem| Ending::Finish {
        status: JobStatus::Failed,
        problem: Some(problem),
    };
    match worked {
        Worked::Planned(StopReason::Cancelled) if flags.timed_out => {
            failed(timeout_problem(job_timeout.unwrap_or_default()))
        }
        Worked::Planned(StopReason::Cancelled) if flags.user_cancel => Ending::Finish {
            status: JobStatus::Cancelled,
            problem: None,
        },
        Worked::Planned(StopReason::Cancelled) if !flags.time_up => Ending::Requeue,
        Worked::Planned(
            StopReason::Cancelled
            | StopReason::TimeLimit
            | StopReason::LowerBound
            | StopReason::TargetGap
            | StopReason::Generations,
        ) => Ending::Finish {
            status: JobStatus::Succeeded,
            problem: None,
        },
        Worked::Panicked => failed(
            ProblemKind::PlannerFailed
                .problem("the planner failed unexpectedly; this is a bug, please report it"),
        ),
        Worked::Lost => failed(ProblemKind::Internal.problem("the worker went away")),
    }
}

/// Reads a claimed job's stored request back and validates it again.
///
/// # Errors
/// The problem that fails the job: the request no longer reads, or is no longer a valid
/// mission (a later version of gaswarm validates more strictly than the one that accepted it).
pub(super) fn prepare(request: &str) -> Result<PlanInput, Box<ProblemView>> {
    let request: CreateJobRequest = serde_json::from_str(request).map_err(|err| {
        ProblemKind::Internal.problem(format!("the stored request cannot be read: {err}"))
    })?;
    request.to_input().map_err(|err| Box::new(err.problem()))
}

/// The problem stored on a job given up after `max_attempts` interrupted runs.
pub(super) fn attempts_exhausted_problem(max_attempts: u32) -> ProblemView {
    ProblemKind::AttemptsExhausted.problem(format!(
        "the job was interrupted {max_attempts} times (crashes or restarts) and is not tried again"
    ))
}

fn timeout_problem(limit: Duration) -> ProblemView {
    ProblemKind::JobTimeout.problem(format!(
        "the job ran past its wall-time limit of {} (--job-timeout); the result is the best plan \
         found by then",
        humantime::format_duration(limit)
    ))
}

pub(super) fn problem_json(problem: &ProblemView) -> String {
    serde_json::to_string(problem).expect("a problem serialises")
}

impl Jobs {
    /// Runs a claimed job on the pool and records its outcome. `slot` holds its worker, its
    /// share of the memory budget and its client's turn, given back once its end is recorded.
    pub(super) fn run_claimed(
        self: &Arc<Self>,
        record: JobRecord,
        live: Arc<Live>,
        slot: super::WorkerSlot,
    ) {
        let id = record.id;
        let span = info_span!("job", job_id = %id, request_id = %live.request_id);
        let jobs = Arc::clone(self);
        self.busy.fetch_add(1, Ordering::Relaxed);
        let timer = self.config.job_timeout.map(|limit| {
            let live = Arc::clone(&live);
            tokio::spawn(async move {
                tokio::time::sleep(limit).await;
                live.timed_out.store(true, Ordering::SeqCst);
                live.cancel.store(true, Ordering::SeqCst);
            })
        });
        let heartbeat = self.start_heartbeat(id, &live);
        let task = async move {
            let _busy = Busy(&jobs.busy);
            let _timer = timer.map(AbortOnDrop);
            let _heartbeat = heartbeat.map(AbortOnDrop);
            // The worker slot and the memory are free again once the job's end is recorded.
            let _slot = slot;
            info!(attempt = record.attempts, "job started");
            live.state
                .send_modify(|state| state.status = JobStatus::Running);
            let input = match prepare(&record.request) {
                Ok(input) => input,
                Err(problem) => {
                    jobs.end(id, &live, JobStatus::Failed, None, Some(*problem))
                        .await;
                    return;
                }
            };
            // The mission's time limit raises the same stop as the wall-time limit, with its
            // own flag so the run ends `succeeded` with its best plan. It counts from this
            // run's start: a run a shutdown interrupted gets its whole budget again.
            let time_up = Arc::new(AtomicBool::new(false));
            let _time_limit = input.time_limit.map(|limit| {
                let live = Arc::clone(&live);
                let time_up = Arc::clone(&time_up);
                AbortOnDrop(tokio::spawn(async move {
                    tokio::time::sleep(limit).await;
                    time_up.store(true, Ordering::SeqCst);
                    live.cancel.store(true, Ordering::SeqCst);
                }))
            });
            let progress = {
                let live = Arc::clone(&live);
                let jobs = Arc::clone(&jobs);
                let mut last_evaluations = 0;
                move |progress: &Progress| {
                    let delta = progress.evaluations.saturating_sub(last_evaluations);
                    last_evaluations = progress.evaluations;
                    jobs.counters
                        .evaluations
                        .fetch_add(delta, Ordering::Relaxed);
                    live.state
                        .send_modify(|state| state.progress = Some(*progress));
                }
            };
            // A georeferenced plan gets its drift report: what the run needs to make it.
            let flown = input
                .geo
                .clone()
                .map(|geo| (input.mission.grid().clone(), geo, input.flight.clone()));
            let outcome = jobs
                .pool
                .spawn(
                    input,
                    Arc::clone(&live.cancel),
                    tracing::Span::current(),
                    progress,
                )
                .await;
            let flags = Flags {
                user_cancel: live.user_cancel.load(Ordering::SeqCst),
                timed_out: live.timed_out.load(Ordering::SeqCst),
                time_up: time_up.load(Ordering::SeqCst),
            };
            let (status, problem) =
                match decide(Worked::of(&outcome), flags, jobs.config.job_timeout) {
                    Ending::Requeue => {
                        jobs.requeue(id, &live).await;
                        return;
                    }
                    Ending::Finish { status, problem } => (status, problem),
                };
            let mut result = None;
            match outcome {
                Ok(Outcome::Planned {
                    plan,
                    elapsed_ms,
                    best_ms,
                }) => {
                    // A run the mission's time limit stopped says so.
                    let plan = if flags.time_up && status == JobStatus::Succeeded {
                        (*plan).stopped_for_time()
                    } else {
                        *plan
                    };
                    // A plan that failed its job is the best one found by the wall-time limit.
                    if status == JobStatus::Failed {
                        warn!(elapsed_ms, "job ran past its wall-time limit; failed");
                    } else {
                        info!(
                            status = status.as_str(),
                            epochs = plan.epochs,
                            covered = plan.covered,
                            generations = plan.stats.generations,
                            elapsed_ms,
                            "job finished"
                        );
                    }
                    let view = PlanView::new(&plan, elapsed_ms, best_ms);
                    let view = with_drift(view, flown);
                    result = Some(serde_json::to_string(&view).expect("a plan serialises"));
                }
                Ok(Outcome::Panicked(message)) => {
                    error!(panic = %message, "the planner panicked; the job failed");
                }
                Err(_) => {}
            }
            jobs.end(id, &live, status, result, problem).await;
        };
        self.tracker.spawn(task.instrument(span));
    }

    /// Puts a job a shutdown interrupted back in the queue, for the next start.
    async fn requeue(&self, id: JobId, live: &Live) {
        match self.store.requeue(id, live.lease()).await {
            Ok(true) => info!("job interrupted by shutdown, queued again"),
            // Its lease was lost: another replica holds the job now.
            Ok(false) => info!("job stopped; it is not this process's any more"),
            Err(err) => error!(error = %err, "cannot requeue an interrupted job"),
        }
        self.live_map().remove(&id);
        live.state
            .send_modify(|state| state.status = JobStatus::Queued);
    }

    /// Records a job's end, then tells its followers and forgets its live state.
    async fn end(
        &self,
        id: JobId,
        live: &Live,
        status: JobStatus,
        result: Option<String>,
        error: Option<ProblemView>,
    ) {
        let progress =
            live.state.borrow().progress.map(|p| {
                serde_json::to_string(&ProgressView::from(&p)).expect("progress serialises")
            });
        let finish = Finish {
            status,
            progress,
            result,
            error: error.as_ref().map(problem_json),
        };
        // Counted before the row turns terminal, so whoever sees the job finished also sees
        // it in the metrics.
        self.counters.count_finished(status);
        if self.record_end(id, live, finish).await == Some(false) {
            warn!("the job was not ours to finish any more");
        }
        self.live_map().remove(&id);
        live.state.send_modify(|state| state.status = status);
    }
}

/// Aborts a task when dropped (the job's wall-time timer once the job has ended).
struct AbortOnDrop(JoinHandle<()>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        self.0.abort();
    }
}

/// Counts a job as busy while alive.
struct Busy<'a>(&'a AtomicUsize);

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests;

/// The plan with its drift report, for a georeferenced mission (`flown`: its grid,
/// georeference and flight). A plan the exports cannot fly keeps no report.
fn with_drift(mut view: PlanView, flown: Option<(Grid, GeoRef, Flight)>) -> PlanView {
    if let Some((grid, geo, flight)) = flown {
        let flown = FlownPlan {
            plan: &view,
            grid: &grid,
            geo: Some(&geo),
            flight: &flight,
            job: None,
            label: None,
        };
        let drift = drift::plan_report(&flown)
            .ok()
            .map(|report| DriftView::from(&report));
        view.drift = drift;
    }
    view
}
