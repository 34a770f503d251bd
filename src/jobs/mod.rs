//! Jobs: ids and states, the store, the queue, the worker pool, and `Jobs`, which ties them
//! together: submit, look up, cancel, list, run, and shut down.
//!
//! A job's life: `submit` reserves a queue slot, commits a `queued` row, registers the job's
//! `Live` state and queues its id. The dispatcher takes ids oldest first whenever a worker
//! is free, claims the row (`running`), and hands the mission to the pool (`run`); the outcome
//! is written back with a conditional update, then the live state turns terminal and is
//! dropped. The store is the truth; the live state only carries what changes every generation
//! (progress) and the cancel flag the planner polls.

mod job;
mod lease;
mod queue;
mod run;
mod store;
mod worker;

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::{Semaphore, watch};
use tokio::task::JoinHandle;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;
use tracing::{error, info, warn};
use uuid::Uuid;

use crate::plan::Progress;
use crate::wire::CreateJobRequest;

// Outside the crate, only the configuration and the errors of `server::serve` are seen.
pub use store::{DatabaseUrl, StoreError, backup};

pub(crate) use job::{JobId, JobStatus};
pub(crate) use queue::{Queue, QueueError, QueueLimits};
pub(crate) use store::{
    Admission, Beat, Claimed, DeliveryClaim, DeliveryOutcome, DeliveryState, Finish,
    IdempotencyKey, Inserted, JobRecord, LeaseToken, Store, WebhookRecord,
};
pub(crate) use worker::{Outcome, WorkerPool};

/// What changes while a job waits and runs, for `GET` and the event stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LiveState {
    pub status: JobStatus,
    pub progress: Option<Progress>,
}

/// The in-memory side of a job that has not finished.
#[derive(Debug)]
pub(crate) struct Live {
    /// Polled by the planner once per generation: a user's cancel or a shutdown.
    cancel: Arc<AtomicBool>,
    /// Set by a user's cancel only, so a shutdown's stop is told apart (it requeues).
    user_cancel: AtomicBool,
    /// Set when the job ran past its wall-time limit (it fails with its best plan so far).
    timed_out: AtomicBool,
    state: watch::Sender<LiveState>,
    /// The `x-request-id` of the submission, for the job's log lines.
    request_id: String,
    /// The token of this process's claim on the job (0 before it is claimed here).
    lease: AtomicI64,
}

impl Live {
    fn new(request_id: String) -> Arc<Live> {
        Arc::new(Live {
            cancel: Arc::new(AtomicBool::new(false)),
            user_cancel: AtomicBool::new(false),
            timed_out: AtomicBool::new(false),
            state: watch::Sender::new(LiveState {
                status: JobStatus::Queued,
                progress: None,
            }),
            request_id,
            lease: AtomicI64::new(0),
        })
    }

    /// The token of this process's claim on the job.
    fn lease(&self) -> LeaseToken {
        LeaseToken(self.lease.load(Ordering::SeqCst))
    }
}

/// Settings of the job machinery (from the command line).
#[derive(Clone, Debug)]
pub struct JobsConfig {
    /// Rayon worker threads for the GA, all jobs together.
    pub workers: usize,
    /// Jobs planned at once (`None`: one per worker); the workers are split evenly between them.
    pub parallel_jobs: Option<usize>,
    /// Jobs that may wait for a worker; more are refused.
    pub queue_capacity: usize,
    /// Jobs one client may have waiting; more of its jobs are refused (429).
    pub max_queued_per_client: usize,
    /// Jobs of one client planned at once; its others wait while other clients' jobs run.
    pub max_running_per_client: usize,
    /// The most bytes the store may take (database and write-ahead log); past it new jobs
    /// are refused (507) until retention frees room. 0: no cap.
    pub max_store_bytes: u64,
    /// New jobs are refused (507) while the store's disk has less free space than this.
    pub min_free_disk_bytes: u64,
    /// Runs a job may start (restarts after crashes included) before it is `failed`.
    pub max_attempts: u32,
    /// Wall time one run of a job may take; past it the job is `failed` with its best plan
    /// so far. `None`: no limit.
    pub job_timeout: Option<Duration>,
    /// Finished jobs older than this are deleted (with their idempotency keys). `None`: kept.
    pub retention: Option<Duration>,
    /// How often the retention sweep runs.
    pub retention_interval: Duration,
    /// Estimated memory all running jobs together may need, in MiB (see
    /// `wire::memory_estimate`): the oldest queued job waits until the running jobs leave it
    /// room. `None`: no budget. A job estimated above the whole budget runs alone.
    pub memory_budget_mib: Option<u32>,
    /// How long a claim on a job lasts without a heartbeat (a shared store only): past it, a
    /// job whose replica died or hung is claimed again by any replica.
    pub lease: Duration,
}

/// Counters for `/metrics`.
#[derive(Debug, Default)]
pub(crate) struct JobCounters {
    /// Fitness evaluations (simulations) of every job.
    pub evaluations: AtomicU64,
    /// Jobs finished since start, one counter per status (indexed by its discriminant); only
    /// the terminal ones ever count.
    finished: [AtomicU64; JobStatus::ALL.len()],
}

impl JobCounters {
    /// Counts a job that ended `status`.
    fn count_finished(&self, status: JobStatus) {
        self.finished[status as usize].fetch_add(1, Ordering::Relaxed);
    }

    /// Jobs that ended `status` since start.
    pub(crate) fn finished(&self, status: JobStatus) -> u64 {
        self.finished[status as usize].load(Ordering::Relaxed)
    }
}

/// Why a submission was not accepted.
#[derive(Debug, thiserror::Error)]
pub(crate) enum SubmitError {
    #[error(transparent)]
    Queue(#[from] QueueError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("the submission task failed: {0}")]
    Task(#[from] tokio::task::JoinError),
    /// The store is at its size cap, or its disk nearly full.
    #[error("{0}")]
    Storage(String),
    /// The `Idempotency-Key` was used before with another body.
    #[error("the Idempotency-Key was already used for job {id} with a different request body")]
    KeyConflict { id: JobId },
}

/// An accepted submission.
#[derive(Debug)]
pub(crate) struct Submitted {
    pub record: JobRecord,
    /// True when the `Idempotency-Key` was seen before: `record` is the earlier job.
    pub replayed: bool,
}

/// What a cancel did.
#[derive(Debug)]
pub(crate) enum CancelOutcome {
    /// The job is `cancelled` now (it was queued, or was cancelled before).
    Cancelled(JobRecord),
    /// The job runs and stops within about one simulation's or one route's work.
    Stopping(JobRecord),
    /// The job had already succeeded or failed.
    Finished(JobRecord),
    NotFound,
}

/// How often an idle dispatcher of a shared store looks for jobs queued by other replicas
/// (and for leases that expired), besides when the store tells it that a job changed.
const POLL_INTERVAL: Duration = Duration::from_millis(500);

/// How often an event stream of a shared store reads a job that runs elsewhere, besides when
/// the store tells it that a job changed.
const FOLLOW_INTERVAL: Duration = Duration::from_millis(500);

/// Waits for the store's next change notification; forever without them (SQLite), or once
/// they end, so callers fall back to polling.
async fn store_changed(changes: &mut Option<watch::Receiver<u64>>) {
    if let Some(receiver) = changes.as_mut()
        && receiver.changed().await.is_ok()
    {
        return;
    }
    *changes = None;
    std::future::pending::<()>().await;
}

/// The job service. Shared as `Arc<Jobs>`.
pub(crate) struct Jobs {
    store: Store,
    queue: Queue,
    pool: WorkerPool,
    config: JobsConfig,
    /// Jobs not finished yet. A `std` mutex: lookups and inserts only, never across an `.await`.
    live: Mutex<HashMap<JobId, Arc<Live>>>,
    /// This process's claim owner.
    owner: String,
    /// Free workers: the dispatcher takes a permit before it takes a job.
    permits: Arc<Semaphore>,
    /// The memory budget of running jobs, one permit a MiB (see
    /// `JobsConfig::memory_budget_mib`); a running job holds its estimate.
    memory: Option<Arc<Semaphore>>,
    /// The jobs on the pool, waited for on shutdown.
    tracker: TaskTracker,
    /// Jobs claimed and not yet recorded as ended.
    busy: AtomicUsize,
    stopping: CancellationToken,
    pub counters: JobCounters,
    /// Queued jobs that were running beside others when their process died (SQLite's
    /// recovery; the store keeps the mark): each runs alone, holding every worker permit.
    suspects: Mutex<std::collections::HashSet<JobId>>,
}

/// Whose jobs a request may see: every client's (an operator, or an open API), or one
/// client's own. A job of another client is answered as if it did not exist.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Scope {
    All,
    Client(String),
}

impl Scope {
    /// Whether this scope sees a job of `client`.
    pub(crate) fn sees(&self, client: &str) -> bool {
        match self {
            Scope::All => true,
            Scope::Client(own) => own == client,
        }
    }

    fn client_filter(&self) -> Option<String> {
        match self {
            Scope::All => None,
            Scope::Client(own) => Some(own.clone()),
        }
    }
}

/// A worker slot taken by the dispatcher for one job: the pool's permit, the job's share of
/// the memory budget and its turn in its client's running share, all given back when the
/// job's end is recorded.
pub(crate) struct WorkerSlot {
    _permit: tokio::sync::OwnedSemaphorePermit,
    _memory: Option<tokio::sync::OwnedSemaphorePermit>,
    _turn: Turn,
    /// A suspect's hold on every other worker permit: nothing runs beside it.
    _alone: Option<tokio::sync::OwnedSemaphorePermit>,
}

/// A job counted as running for its client in the queue until dropped.
struct Turn {
    jobs: Arc<Jobs>,
    client: String,
}

impl Drop for Turn {
    fn drop(&mut self) {
        self.jobs.queue.done(&self.client);
    }
}

/// Milliseconds since the Unix epoch.
pub(crate) fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |since| {
            i64::try_from(since.as_millis()).unwrap_or(i64::MAX)
        })
}

/// An RFC 3339 timestamp with milliseconds, in UTC.
pub(crate) fn format_time(ms: i64) -> String {
    let time = UNIX_EPOCH + Duration::from_millis(u64::try_from(ms).unwrap_or(0));
    humantime::format_rfc3339_millis(time).to_string()
}

impl Jobs {
    /// Recovers the store's jobs (see [`Store::recover`]), builds the pool and starts the
    /// dispatcher; the handle ends once [`Jobs::shutdown`] has stopped it.
    ///
    /// # Errors
    /// When the store cannot be read or the pool cannot be built.
    pub(crate) async fn start(
        store: Store,
        config: JobsConfig,
    ) -> Result<(Arc<Jobs>, JoinHandle<()>), StartError> {
        let give_up = run::problem_json(&run::attempts_exhausted_problem(config.max_attempts));
        let settle_ms = i64::try_from(config.lease.as_millis()).unwrap_or(i64::MAX);
        let recovery = store
            .recover(now_ms(), config.max_attempts, give_up, settle_ms)
            .await?;
        if !recovery.requeued.is_empty() || !recovery.given_up.is_empty() {
            warn!(
                requeued = recovery.requeued.len(),
                refunded = recovery.refunded.len(),
                given_up = recovery.given_up.len(),
                "recovered jobs left running by an earlier process"
            );
        }
        let pool = WorkerPool::new(
            config.workers,
            config.parallel_jobs.unwrap_or(config.workers),
        )?;
        let shared = store.is_shared();
        let jobs = Arc::new(Jobs {
            permits: Arc::new(Semaphore::new(pool.slots())),
            memory: config
                .memory_budget_mib
                .map(|mib| Arc::new(Semaphore::new(mib as usize))),
            store,
            // A shared store counts its queue's bounds itself, over every replica: this
            // replica's queue may hold ids another replica has claimed meanwhile, so it
            // bounds nothing of its own there.
            queue: Queue::new(if shared {
                QueueLimits {
                    capacity: usize::MAX,
                    per_client: usize::MAX,
                    running_per_client: config.max_running_per_client,
                }
            } else {
                QueueLimits {
                    capacity: config.queue_capacity,
                    per_client: config.max_queued_per_client,
                    running_per_client: config.max_running_per_client,
                }
            }),
            pool,
            live: Mutex::new(HashMap::new()),
            owner: Uuid::now_v7().to_string(),
            tracker: TaskTracker::new(),
            busy: AtomicUsize::new(0),
            stopping: CancellationToken::new(),
            counters: JobCounters::default(),
            suspects: Mutex::new(recovery.suspects.iter().copied().collect()),
            config,
        });
        for (id, client) in &recovery.queued {
            jobs.live_map().insert(*id, Live::new(String::new()));
            jobs.queue.push_recovered(*id, client);
        }
        if !recovery.queued.is_empty() {
            info!(
                queued = recovery.queued.len(),
                "queued jobs picked up again"
            );
        }
        if let Some(retention) = jobs.config.retention {
            tokio::spawn(Arc::clone(&jobs).sweep(retention));
        }
        let dispatcher = tokio::spawn(Arc::clone(&jobs).dispatch());
        Ok((jobs, dispatcher))
    }

    fn live_map(&self) -> std::sync::MutexGuard<'_, HashMap<JobId, Arc<Live>>> {
        self.live
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn live_entry(&self, id: JobId) -> Option<Arc<Live>> {
        self.live_map().get(&id).cloned()
    }

    pub(crate) fn store(&self) -> &Store {
        &self.store
    }

    pub(crate) fn config(&self) -> &JobsConfig {
        &self.config
    }

    /// Jobs planned at once.
    pub(crate) fn parallel_jobs(&self) -> usize {
        self.pool.slots()
    }

    /// Jobs waiting for a worker in this process's queue.
    pub(crate) fn queue_depth(&self) -> usize {
        self.queue.len()
    }

    /// Jobs on the pool now.
    pub(crate) fn running(&self) -> usize {
        self.busy.load(Ordering::Relaxed)
    }

    /// Whether new jobs are taken (false once shutdown began).
    pub(crate) fn accepting(&self) -> bool {
        !self.stopping.is_cancelled()
    }

    /// The retention sweep: every `retention_interval`, deletes jobs that finished more than
    /// `retention` ago, with their idempotency keys. Ends with the shutdown.
    async fn sweep(self: Arc<Self>, retention: Duration) {
        let age = i64::try_from(retention.as_millis()).unwrap_or(i64::MAX);
        let mut ticks = tokio::time::interval(self.config.retention_interval);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                _ = ticks.tick() => {}
                () = self.stopping.cancelled() => return,
            }
            match self
                .store
                .purge_finished(now_ms().saturating_sub(age))
                .await
            {
                Ok(0) => {}
                Ok(deleted) => info!(deleted, "retention: old finished jobs deleted"),
                Err(StoreError::Closed) => return,
                Err(err) => warn!(error = %err, "retention sweep failed"),
            }
        }
    }

    /// Accepts a job: commits its row, then queues it. Runs in its own task so a client that
    /// hangs up mid-way cannot leave a stored job unqueued. With an idempotency key seen
    /// before, the same body gives the earlier job back (nothing new is stored or queued), and
    /// another body [`SubmitError::KeyConflict`].
    ///
    /// # Errors
    /// [`QueueError::Full`] or [`QueueError::Closed`] before anything is stored, a store
    /// failure, or [`SubmitError::KeyConflict`].
    pub(crate) async fn submit(
        self: &Arc<Self>,
        request: &CreateJobRequest,
        client: String,
        request_id: String,
        key: Option<IdempotencyKey>,
    ) -> Result<Submitted, SubmitError> {
        let jobs = Arc::clone(self);
        let record = JobRecord {
            id: JobId::new(),
            status: JobStatus::Queued,
            created_at: now_ms(),
            started_at: None,
            finished_at: None,
            attempts: 0,
            cancel_requested: false,
            label: request.label.clone(),
            client,
            request: serde_json::to_string(request).expect("a request serialises"),
            progress: None,
            result: None,
            error: None,
            webhook: request.callback_url.clone().map(WebhookRecord::waiting),
        };
        tokio::spawn(async move {
            // A retry of a known key is answered even when the queue is full. A key whose job
            // the retention sweep deleted meanwhile (with the key) is a miss.
            if let Some(key) = &key
                && let Some((id, digest)) = jobs
                    .store
                    .find_key(key.client.clone(), key.key.clone())
                    .await?
                && let Some(replayed) = jobs.replay(id, digest == key.body_sha256).await?
            {
                return Ok(replayed);
            }
            jobs.check_storage().await?;
            let slot = jobs.queue.reserve(&record.client)?;
            // Twice at most: a key found in the insert's transaction whose job is swept
            // before it is read is gone, and the second insert finds no key.
            let mut tries = 0;
            loop {
                tries += 1;
                // A shared store's queue is every replica's: its bounds are counted there.
                let inserted = if jobs.store.is_shared() {
                    let admission = Admission {
                        capacity: jobs.config.queue_capacity,
                        per_client: jobs.config.max_queued_per_client,
                    };
                    jobs.store
                        .insert_admitted(record.clone(), key.clone(), admission)
                        .await?
                } else {
                    jobs.store.insert(record.clone(), key.clone()).await?
                };
                match inserted {
                    Inserted::New => break,
                    Inserted::Full { capacity } => {
                        return Err(SubmitError::Queue(QueueError::Full { capacity }));
                    }
                    Inserted::ClientFull { limit } => {
                        return Err(SubmitError::Queue(QueueError::ClientFull { limit }));
                    }
                    Inserted::Existing { id, same_body } => {
                        if let Some(replayed) = jobs.replay(id, same_body).await? {
                            return Ok(replayed);
                        }
                        if tries == 2 {
                            return Err(SubmitError::Store(StoreError::Corrupt {
                                id: id.to_string(),
                                problem: "an idempotency key names a job that is gone".to_owned(),
                            }));
                        }
                    }
                }
            }
            jobs.live_map().insert(record.id, Live::new(request_id));
            slot.fill(record.id);
            Ok(Submitted {
                record,
                replayed: false,
            })
        })
        .await?
    }

    /// Refuses a new job while the store is at `max_store_bytes` or its disk has less than
    /// `min_free_disk_bytes` free: the jobs already accepted must still be able to write
    /// their results.
    async fn check_storage(&self) -> Result<(), SubmitError> {
        let usage = self.store.disk_usage().await?;
        let cap = self.config.max_store_bytes;
        if cap > 0 && usage.store_bytes >= cap {
            return Err(SubmitError::Storage(format!(
                "the job store holds {} MiB, its cap is {} MiB (--max-store-bytes); new jobs \
                 are refused until retention deletes finished ones",
                usage.store_bytes >> 20,
                cap >> 20
            )));
        }
        if let Some(free_bytes) = usage.free_bytes
            && free_bytes < self.config.min_free_disk_bytes
        {
            return Err(SubmitError::Storage(format!(
                "the job store's disk has {} MiB free, less than the {} MiB kept in reserve \
                 (--min-free-disk); new jobs are refused until there is room",
                free_bytes >> 20,
                self.config.min_free_disk_bytes >> 20
            )));
        }
        Ok(())
    }

    /// The earlier job of a repeated idempotency key; `None` when that job is gone (the
    /// retention sweep deletes a job and its key together, between the key's lookup and
    /// this read).
    async fn replay(&self, id: JobId, same_body: bool) -> Result<Option<Submitted>, SubmitError> {
        let Some(record) = self.store.get(id).await? else {
            return Ok(None);
        };
        if !same_body {
            return Err(SubmitError::KeyConflict { id });
        }
        Ok(Some(Submitted {
            record,
            replayed: true,
        }))
    }

    /// A job's row, and its live progress while it runs; `None` when there is no such job
    /// in `scope`.
    ///
    /// # Errors
    /// When the store fails.
    pub(crate) async fn get(
        &self,
        id: JobId,
        scope: &Scope,
    ) -> Result<Option<(JobRecord, Option<Progress>)>, StoreError> {
        let Some(record) = self.store.get(id).await? else {
            return Ok(None);
        };
        if !scope.sees(&record.client) {
            return Ok(None);
        }
        let progress = self.live_progress(&record);
        Ok(Some((record, progress)))
    }

    fn live_progress(&self, record: &JobRecord) -> Option<Progress> {
        if record.status == JobStatus::Running {
            self.live_entry(record.id)
                .and_then(|live| live.state.borrow().progress)
        } else {
            None
        }
    }

    /// A page of jobs, newest first, each with its live progress while it runs.
    ///
    /// # Errors
    /// When the store fails.
    pub(crate) async fn list(
        &self,
        scope: &Scope,
        status: Option<JobStatus>,
        before: Option<JobId>,
        limit: u32,
    ) -> Result<Vec<(JobRecord, Option<Progress>)>, StoreError> {
        let records = self
            .store
            .list(scope.client_filter(), status, before, limit)
            .await?;
        Ok(records
            .into_iter()
            .map(|record| {
                let progress = self.live_progress(&record);
                (record, progress)
            })
            .collect())
    }

    /// Follows a job that has not finished; `None` once it has. With a shared store the
    /// job may run on another replica: the stream then follows the store (see
    /// [`Jobs::follow_store`]).
    pub(crate) fn subscribe(self: &Arc<Self>, id: JobId) -> Option<watch::Receiver<LiveState>> {
        if self.store.is_shared() {
            return Some(self.follow_store(id));
        }
        self.live_entry(id).map(|live| live.state.subscribe())
    }

    /// A job's state as this process has it while the job runs here, else as the store has
    /// it, read every [`FOLLOW_INTERVAL`]; the sender goes (ending the stream's wait) once the
    /// job is finished or gone, or nobody follows any more.
    fn follow_store(self: &Arc<Self>, id: JobId) -> watch::Receiver<LiveState> {
        let (sender, receiver) = watch::channel(LiveState {
            status: JobStatus::Queued,
            progress: None,
        });
        let jobs = Arc::clone(self);
        let forward = move |sender: &watch::Sender<LiveState>, state: LiveState| {
            sender.send_if_modified(|current| {
                let changed = *current != state;
                *current = state;
                changed
            });
        };
        tokio::spawn(async move {
            let mut changes = jobs.store.changes();
            loop {
                // Running here: every generation, from the live state, until it ends here.
                let local = jobs
                    .live_entry(id)
                    .filter(|live| live.state.borrow().status == JobStatus::Running);
                if let Some(live) = local {
                    let mut changes = live.state.subscribe();
                    // Only the subscription: the sender must go when the job ends.
                    drop(live);
                    loop {
                        let state = *changes.borrow_and_update();
                        forward(&sender, state);
                        if state.status.is_terminal() {
                            return;
                        }
                        tokio::select! {
                            changed = changes.changed() => if changed.is_err() { break },
                            () = sender.closed() => return,
                            () = jobs.stopping.cancelled() => return,
                        }
                    }
                }
                let state = match jobs.store.get(id).await {
                    Ok(Some(record)) => LiveState {
                        status: record.status,
                        progress: lease::stored_progress(record.progress.as_deref()),
                    },
                    Ok(None) => return,
                    // The store is down: keep the last state and look again.
                    Err(_) => *sender.borrow(),
                };
                forward(&sender, state);
                if state.status.is_terminal() {
                    return;
                }
                tokio::select! {
                    () = tokio::time::sleep(FOLLOW_INTERVAL) => {}
                    () = store_changed(&mut changes) => {}
                    () = sender.closed() => return,
                    () = jobs.stopping.cancelled() => return,
                }
            }
        });
        receiver
    }

    /// Cancels a job of `scope`. Idempotent: a queued job becomes `cancelled` at once; a
    /// running one is told to stop (within about one simulation's or one route's work) and
    /// keeps its best plan so far; a cancelled one
    /// stays so.
    ///
    /// # Errors
    /// When the store fails.
    pub(crate) async fn cancel(
        &self,
        id: JobId,
        scope: &Scope,
    ) -> Result<CancelOutcome, StoreError> {
        let Some(record) = self
            .store
            .get(id)
            .await?
            .filter(|record| scope.sees(&record.client))
        else {
            return Ok(CancelOutcome::NotFound);
        };
        match record.status {
            JobStatus::Succeeded | JobStatus::Failed => return Ok(CancelOutcome::Finished(record)),
            JobStatus::Cancelled => return Ok(CancelOutcome::Cancelled(record)),
            JobStatus::Queued | JobStatus::Running => {}
        }
        // Flag first: if the dispatcher claims the job meanwhile, the planner sees the flag
        // before its first generation.
        if let Some(live) = self.live_entry(id) {
            live.user_cancel.store(true, Ordering::SeqCst);
            live.cancel.store(true, Ordering::SeqCst);
        }
        if self.store.cancel_queued(id, now_ms()).await? {
            self.queue.remove(id);
            if let Some(live) = self.live_map().remove(&id) {
                live.state
                    .send_modify(|state| state.status = JobStatus::Cancelled);
            }
            info!(job_id = %id, "queued job cancelled");
        } else {
            self.store.request_cancel(id).await?;
            info!(job_id = %id, "running job asked to stop");
        }
        let Some(record) = self.store.get(id).await? else {
            return Ok(CancelOutcome::NotFound);
        };
        Ok(match record.status {
            JobStatus::Cancelled => CancelOutcome::Cancelled(record),
            JobStatus::Queued | JobStatus::Running => CancelOutcome::Stopping(record),
            JobStatus::Succeeded | JobStatus::Failed => CancelOutcome::Finished(record),
        })
    }

    /// The dispatcher: whenever a worker is free, the next queued job in the clients' turns
    /// goes to the pool.
    async fn dispatch(self: Arc<Self>) {
        let shared = self.store.is_shared();
        let mut changes = self.store.changes();
        loop {
            let permit = tokio::select! {
                permit = Arc::clone(&self.permits).acquire_owned() => match permit {
                    Ok(permit) => permit,
                    Err(_) => return,
                },
                () = self.stopping.cancelled() => return,
            };
            let local = tokio::select! {
                next = self.queue.pop() => match next {
                    Some(next) => Some(next),
                    None => return,
                },
                () = tokio::time::sleep(POLL_INTERVAL), if shared => None,
                () = store_changed(&mut changes), if shared => None,
                () = self.stopping.cancelled() => return,
            };
            let claimed = match local {
                Some((id, client)) => {
                    let turn = Turn {
                        jobs: Arc::clone(&self),
                        client,
                    };
                    let Some(live) = self.live_entry(id) else {
                        continue;
                    };
                    // A suspect waits (queued) until every other job has ended, and holds
                    // every worker while it runs: if the process dies again, it was alone.
                    let alone = if self.is_suspect(id) {
                        let others =
                            u32::try_from(self.pool.slots().saturating_sub(1)).unwrap_or(u32::MAX);
                        tokio::select! {
                            alone = Arc::clone(&self.permits).acquire_many_owned(others) => match alone {
                                Ok(alone) => Some(alone),
                                Err(_) => return,
                            },
                            () = self.stopping.cancelled() => return,
                        }
                    } else {
                        None
                    };
                    // The oldest job waits (queued) for room in the memory budget, the ones
                    // behind it with it, so that a large job is not passed over for ever.
                    let memory = match &self.memory {
                        Some(budget) => {
                            let mib = match self.store.get(id).await {
                                Ok(Some(record)) => self.memory_mib(&record.request),
                                _ => 0,
                            };
                            tokio::select! {
                                memory = Arc::clone(budget).acquire_many_owned(mib) => match memory {
                                    Ok(memory) => Some(memory),
                                    Err(_) => return,
                                },
                                () = self.stopping.cancelled() => return,
                            }
                        }
                        None => None,
                    };
                    if live.user_cancel.load(Ordering::SeqCst) {
                        self.forget_queued(id);
                        continue;
                    }
                    let now = now_ms();
                    match self
                        .store
                        .claim_capped(
                            Some(id),
                            self.owner.clone(),
                            now,
                            now + self.lease_ms(),
                            self.shared_running_cap(),
                        )
                        .await
                    {
                        Ok(Some(claimed)) => Some((claimed, live, memory, turn, alone)),
                        Ok(None) => {
                            // Cancelled, claimed by another replica, or its client has its
                            // most jobs running on the replicas: it stays queued in the
                            // store, for whichever replica claims it once a turn is free.
                            self.forget_queued(id);
                            None
                        }
                        Err(err) => {
                            // Not claimed: the row stays queued, and so does the id.
                            error!(job_id = %id, error = %err, "cannot claim a queued job; trying again");
                            let client = turn.client.clone();
                            drop(turn);
                            self.queue.push_recovered(id, &client);
                            self.back_off().await;
                            None
                        }
                    }
                }
                None => {
                    let now = now_ms();
                    match self.claim_elsewhere(now, now + self.lease_ms()).await {
                        Some((claimed, live)) => {
                            let client = claimed.record.client.clone();
                            self.queue.count_running(&client);
                            let turn = Turn {
                                jobs: Arc::clone(&self),
                                client,
                            };
                            // A suspect runs only alone on this replica: with another job
                            // running here it goes back for any replica.
                            let alone = if claimed.suspect {
                                let others = u32::try_from(self.pool.slots().saturating_sub(1))
                                    .unwrap_or(u32::MAX);
                                match Arc::clone(&self.permits).try_acquire_many_owned(others) {
                                    Ok(alone) => Some(alone),
                                    Err(_) => {
                                        let _ = self
                                            .store
                                            .requeue(claimed.record.id, claimed.token)
                                            .await;
                                        self.forget_queued(claimed.record.id);
                                        self.back_off().await;
                                        continue;
                                    }
                                }
                            } else {
                                None
                            };
                            // Claimed before its size was known: it runs only if the memory
                            // budget has room now, else it goes back for any replica.
                            let memory = match &self.memory {
                                Some(budget) => {
                                    let mib = self.memory_mib(&claimed.record.request);
                                    match Arc::clone(budget).try_acquire_many_owned(mib) {
                                        Ok(memory) => Some(memory),
                                        Err(_) => {
                                            let _ = self
                                                .store
                                                .requeue(claimed.record.id, claimed.token)
                                                .await;
                                            self.forget_queued(claimed.record.id);
                                            self.back_off().await;
                                            continue;
                                        }
                                    }
                                }
                                None => None,
                            };
                            Some((claimed, live, memory, turn, alone))
                        }
                        None => None,
                    }
                }
            };
            if let Some((claimed, live, memory, turn, alone)) = claimed {
                live.lease.store(claimed.token.0, Ordering::SeqCst);
                let slot = WorkerSlot {
                    _permit: permit,
                    _memory: memory,
                    _turn: turn,
                    _alone: alone,
                };
                self.run_claimed(claimed.record, live, slot);
            }
        }
    }

    /// Whether a queued job is a suspect, to run alone.
    fn is_suspect(&self, id: JobId) -> bool {
        self.suspects
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .contains(&id)
    }

    /// The memory a queued job's estimate takes of the budget, in MiB: all of the budget for
    /// a job estimated above it (it then runs alone), none for a job whose stored request no
    /// longer reads (it fails at once when it runs).
    fn memory_mib(&self, request: &str) -> u32 {
        let total = self.config.memory_budget_mib.unwrap_or(0);
        let estimate = run::prepare(request)
            .map(|input| crate::wire::memory_estimate(&input).div_ceil(crate::wire::MIB))
            .unwrap_or(0);
        u32::try_from(estimate).unwrap_or(u32::MAX).min(total)
    }

    /// The per-client running cap the store enforces: `--max-running-per-client` over every
    /// replica of a shared store; none for SQLite, whose one queue counts its own.
    fn shared_running_cap(&self) -> usize {
        if self.store.is_shared() {
            self.config.max_running_per_client
        } else {
            usize::MAX
        }
    }

    /// Forgets the live state of a job that will not run here (unless it does already).
    fn forget_queued(&self, id: JobId) {
        let mut live = self.live_map();
        if live
            .get(&id)
            .is_some_and(|entry| entry.state.borrow().status == JobStatus::Queued)
        {
            live.remove(&id);
        }
    }

    /// Waits a moment after a store failure, so a failing store is not hammered.
    async fn back_off(&self) {
        tokio::select! {
            () = tokio::time::sleep(Duration::from_secs(1)) => {}
            () = self.stopping.cancelled() => {}
        }
    }

    /// Shared store, nothing queued here: gives up expired leases' jobs or queues them again,
    /// then claims the oldest queued job of any replica.
    async fn claim_elsewhere(&self, now: i64, lease_until: i64) -> Option<(Claimed, Arc<Live>)> {
        let give_up = run::problem_json(&run::attempts_exhausted_problem(self.config.max_attempts));
        match self
            .store
            .recover(now, self.config.max_attempts, give_up, self.lease_ms())
            .await
        {
            Ok(recovery) if !recovery.requeued.is_empty() || !recovery.given_up.is_empty() => {
                warn!(
                    requeued = recovery.requeued.len(),
                    refunded = recovery.refunded.len(),
                    given_up = recovery.given_up.len(),
                    "jobs whose lease expired (their replica died or hung) recovered"
                );
            }
            Ok(_) => {}
            Err(err) => {
                warn!(error = %err, "cannot look for expired leases");
                self.back_off().await;
                return None;
            }
        }
        match self
            .store
            .claim_capped(
                None,
                self.owner.clone(),
                now,
                lease_until,
                self.shared_running_cap(),
            )
            .await
        {
            Ok(Some(claimed)) => {
                let live = Arc::clone(
                    self.live_map()
                        .entry(claimed.record.id)
                        .or_insert_with(|| Live::new(String::new())),
                );
                Some((claimed, live))
            }
            Ok(None) => None,
            Err(err) => {
                warn!(error = %err, "cannot claim a queued job");
                self.back_off().await;
                None
            }
        }
    }

    /// The lease of a claim, in milliseconds.
    fn lease_ms(&self) -> i64 {
        i64::try_from(self.config.lease.as_millis()).unwrap_or(i64::MAX)
    }

    /// Stops the machinery: refuses new jobs, stops the dispatcher, tells running jobs to stop
    /// (they do within about one simulation's or one route's work) and waits up to `grace`
    /// for them to be requeued. Jobs still running after that stay `running` in the store and
    /// are requeued at the next start.
    pub(crate) async fn shutdown(&self, dispatcher: JoinHandle<()>, grace: Duration) {
        self.stopping.cancel();
        self.queue.close();
        if tokio::time::timeout(grace, dispatcher).await.is_err() {
            warn!("the dispatcher did not stop in time");
        }
        for live in self.live_map().values() {
            live.cancel.store(true, Ordering::SeqCst);
        }
        self.tracker.close();
        if tokio::time::timeout(grace, self.tracker.wait())
            .await
            .is_err()
        {
            warn!(
                running = self.tracker.len(),
                "jobs still running after the grace period; they are requeued at the next start"
            );
        }
    }
}

/// Why `Jobs::start` failed.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot start the worker pool: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_whose_job_the_sweep_deleted_is_a_miss_not_an_error() {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path(), None).await.unwrap();
            let config = crate::config::Settings::new(dir.path().to_owned(), 1).jobs;
            let (jobs, dispatcher) = Jobs::start(store.clone(), config).await.unwrap();
            let request: CreateJobRequest =
                serde_json::from_str(r#"{"map":{"rows":["...","..."]},"uavs":1}"#).unwrap();
            let key = IdempotencyKey {
                client: String::new(),
                key: "k".to_owned(),
                body_sha256: "00".to_owned(),
            };
            let first = jobs
                .submit(&request, String::new(), String::new(), Some(key.clone()))
                .await
                .unwrap();
            // The race: the key was found, then its job deleted before it was read.
            assert!(jobs.replay(first.record.id, true).await.unwrap().is_some());
            assert!(jobs.replay(JobId::new(), true).await.unwrap().is_none());
            // After the sweep took the job and its key, the same key makes a new job.
            for _ in 0..2000 {
                let record = store.get(first.record.id).await.unwrap().unwrap();
                if record.status.is_terminal() {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            assert_eq!(store.purge_finished(i64::MAX).await.unwrap(), 1);
            let again = jobs
                .submit(&request, String::new(), String::new(), Some(key))
                .await
                .unwrap();
            assert!(!again.replayed);
            assert_ne!(again.record.id, first.record.id);
            jobs.shutdown(dispatcher, Duration::from_secs(5)).await;
            store.close().await.unwrap();
        });
    }

    #[test]
    fn finished_jobs_are_counted_by_their_status() {
        let counters = JobCounters::default();
        for status in [JobStatus::Failed, JobStatus::Succeeded, JobStatus::Failed] {
            counters.count_finished(status);
        }
        let counts: Vec<(JobStatus, u64)> = JobStatus::ALL
            .into_iter()
            .map(|status| (status, counters.finished(status)))
            .collect();
        assert_eq!(
            counts,
            [
                (JobStatus::Queued, 0),
                (JobStatus::Running, 0),
                (JobStatus::Succeeded, 1),
                (JobStatus::Failed, 2),
                (JobStatus::Cancelled, 0),
            ]
        );
    }
}
