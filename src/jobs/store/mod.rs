//! The job store: one interface, [`Store`], over two backends with the same semantics.
//!
//! - `sqlite`: one SQLite file under the data dir (the default, for one machine): WAL, an
//!   fsync per commit, an exclusive lock on the data dir, so one process is its only user.
//! - `postgres`: a PostgreSQL database shared by several replicas (`--database-url`):
//!   claims with `FOR UPDATE SKIP LOCKED`, leases that expire when their replica dies.
//!
//! A job is claimed with a lease: an owner, an expiry and a token, a counter raised by every
//! claim. Every later change of a running job (a heartbeat, its end, a requeue) is a
//! conditional `UPDATE` on that token, so a replica that lost its lease can never overwrite
//! the work of the one that holds it: at-least-once running, exactly-once completion.
//! Every call is bounded by [`STORE_TIMEOUT`]: a frozen disk or an unreachable database gives
//! an error, never a hang.

mod postgres;
mod sqlite;
#[cfg(test)]
mod tests;
mod tls;

use std::future::Future;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::job::{JobId, JobStatus};

pub use postgres::DatabaseUrl;

/// The longest any store call may take before it fails with [`StoreError::Timeout`].
pub(crate) const STORE_TIMEOUT: Duration = Duration::from_secs(10);

/// A store failure: the database cannot be opened, read or written, or it was closed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("cannot create the data dir {path}: {source}")]
    DataDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("database error: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("database error: {0}")]
    Postgres(#[from] tokio_postgres::Error),
    #[error("cannot reach the database: {0}")]
    Pool(String),
    #[error("the store did not answer within {} s", STORE_TIMEOUT.as_secs())]
    Timeout,
    #[error("the store is closed")]
    Closed,
    #[error("a store task failed: {0}")]
    Task(#[from] tokio::task::JoinError),
    #[error("corrupt row for job {id}: {problem}")]
    Corrupt { id: String, problem: String },
    #[error(
        "the data dir {path} is in use by another gaswarm server (it holds the lock on \
         {path}/gaswarm.lock); run one server per data dir"
    )]
    Locked { path: PathBuf },
    #[error("cannot lock the data dir {path}: {source}")]
    Lock {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "the store's schema version is {found}, newer than this gaswarm knows ({known}); \
         run the gaswarm that wrote it, or a newer one"
    )]
    NewerSchema { found: i64, known: usize },
    #[error(
        "the job store {path} is damaged ({problem}); stop, and restore it from a backup \
         (gaswarm backup) or move it aside to start empty"
    )]
    Damaged { path: PathBuf, problem: String },
}

impl StoreError {
    /// Whether the failure is the store's condition rather than the data's: the database is
    /// unreachable, slow, full or read-only. A client may retry later.
    pub(crate) fn is_unavailable(&self) -> bool {
        !matches!(self, StoreError::Corrupt { .. })
    }
}

/// One job row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct JobRecord {
    pub id: JobId,
    pub status: JobStatus,
    pub created_at: i64,
    pub started_at: Option<i64>,
    pub finished_at: Option<i64>,
    pub attempts: u32,
    pub cancel_requested: bool,
    pub label: Option<String>,
    /// Who submitted it: see [`super::Scope`].
    pub client: String,
    /// Empty in list rows, which skip the large columns.
    pub request: String,
    pub progress: Option<String>,
    pub result: Option<String>,
    pub error: Option<String>,
    /// The webhook of a job submitted with a `callback_url` (its outbox row); `None` in list
    /// rows.
    pub webhook: Option<WebhookRecord>,
}

/// Where a job's webhook stands (the outbox row's `state`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DeliveryState {
    /// The job has not ended.
    Waiting,
    /// The job ended: the webhook is due at `next_attempt_at` (or being sent until then).
    Pending,
    Delivered,
    /// No more attempts.
    Failed,
}

impl DeliveryState {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            DeliveryState::Waiting => "waiting",
            DeliveryState::Pending => "pending",
            DeliveryState::Delivered => "delivered",
            DeliveryState::Failed => "failed",
        }
    }

    fn parse(id: &str, text: &str) -> Result<DeliveryState, StoreError> {
        Ok(match text {
            "waiting" => DeliveryState::Waiting,
            "pending" => DeliveryState::Pending,
            "delivered" => DeliveryState::Delivered,
            "failed" => DeliveryState::Failed,
            other => {
                return Err(StoreError::Corrupt {
                    id: id.to_owned(),
                    problem: format!("unknown webhook state {other:?}"),
                });
            }
        })
    }
}

/// A job's webhook: its outbox row, written with the job and made due in the same
/// transaction as the job's end, so no end goes unannounced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct WebhookRecord {
    pub url: String,
    pub state: DeliveryState,
    /// Attempts started; also the token of the latest claim.
    pub attempts: u32,
    pub last_status: Option<u16>,
    pub last_error: Option<String>,
    /// When the job ended (ms); `None` while it runs.
    pub ended_at: Option<i64>,
    /// While pending: when the next attempt is due (or the current claim expires).
    pub next_attempt_at: Option<i64>,
    pub delivered_at: Option<i64>,
}

impl WebhookRecord {
    /// The row of a job just submitted with `url`.
    pub(crate) fn waiting(url: String) -> WebhookRecord {
        WebhookRecord {
            url,
            state: DeliveryState::Waiting,
            attempts: 0,
            last_status: None,
            last_error: None,
            ended_at: None,
            next_attempt_at: None,
            delivered_at: None,
        }
    }
}

/// A webhook claimed for one attempt: due, and now this claimer's until the claim expires.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct DeliveryClaim {
    pub job_id: JobId,
    pub url: String,
    /// This attempt's number (1 for the first); the token that recording it is conditional on.
    pub attempt: u32,
    /// When the job ended (ms).
    pub ended_at: i64,
}

/// What one attempt came to, as [`Store::record_delivery`] writes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct DeliveryOutcome {
    /// `Delivered`, `Pending` (another attempt at `next_attempt_at`) or `Failed`.
    pub state: DeliveryState,
    pub status: Option<u16>,
    pub error: Option<String>,
    pub next_attempt_at: Option<i64>,
    /// When the attempt ended (ms).
    pub at: i64,
}

/// The token of a claim: raised by every claim of the job, so it names one claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LeaseToken(pub i64);

/// A claimed job: its row (now `running`) and the token of this claim.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Claimed {
    pub record: JobRecord,
    pub token: LeaseToken,
    /// The job was running beside others when their process died: it runs alone (see
    /// [`Store::recover`]).
    pub suspect: bool,
}

/// What a heartbeat found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Beat {
    /// The lease is renewed; `cancel_requested` tells whether a cancel was asked (on any
    /// replica).
    Renewed { cancel_requested: bool },
    /// The job is not this claim's any more (its lease expired and it was claimed again, or
    /// it ended).
    Lost,
}

/// How a worker ends a job it owns.
#[derive(Clone, Debug)]
pub(crate) struct Finish {
    pub status: JobStatus,
    pub progress: Option<String>,
    pub result: Option<String>,
    pub error: Option<String>,
}

/// What [`Store::recover`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Recovery {
    /// Orphaned `running` jobs (a crash, a replica gone) queued again.
    pub requeued: Vec<JobId>,
    /// Orphaned `running` jobs that had used up their attempts, now `failed`.
    pub given_up: Vec<JobId>,
    /// Every queued job and its client, oldest first: the queue to rebuild (SQLite only;
    /// replicas of a shared store claim from the table instead).
    pub queued: Vec<(JobId, String)>,
    /// Of `requeued`, the jobs given their attempt back: they were running beside others
    /// when their process died, so none of them is known to have caused it; each is now a
    /// suspect and runs alone.
    pub refunded: Vec<JobId>,
    /// Of `queued`, the suspects (SQLite only).
    pub suspects: Vec<JobId>,
}

/// The store's size, and the free space of the disk under it where the store knows it
/// (SQLite; a database server keeps its own disk), in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct DiskUsage {
    pub store_bytes: u64,
    pub free_bytes: Option<u64>,
}

/// Copies the SQLite store under `data_dir` into `target` with SQLite's online backup while
/// a server runs, then checks the copy; returns the number of jobs copied.
///
/// # Errors
/// When the store cannot be read, the target exists or cannot be written, or the copy fails
/// its integrity check.
pub fn backup(data_dir: &Path, target: &Path) -> Result<u64, StoreError> {
    sqlite::backup(data_dir, target)
}

/// An `Idempotency-Key` of a submission, scoped by client.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct IdempotencyKey {
    /// Who sent it: a digest of the bearer token, or empty without auth.
    pub client: String,
    pub key: String,
    /// Hex SHA-256 of the request body.
    pub body_sha256: String,
}

/// What [`Store::insert`] did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Inserted {
    /// The job is stored (with its key, if any).
    New,
    /// The key was used before, by job `id`; `same_body` tells whether the bodies match.
    Existing { id: JobId, same_body: bool },
    /// Nothing stored: `capacity` jobs are queued in the store already.
    Full { capacity: usize },
    /// Nothing stored: the job's client has `limit` jobs queued in the store already.
    ClientFull { limit: usize },
}

/// The bounds a submission is admitted within, counted over the whole store (every
/// replica's queued jobs) in the insert's own transaction, so replicas admitting at once
/// cannot pass them together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Admission {
    /// Queued jobs in all.
    pub capacity: usize,
    /// Queued jobs of the submitting client.
    pub per_client: usize,
}

/// A bound as a database integer (`usize::MAX`, no bound, as `i64::MAX`).
fn bound(value: usize) -> i64 {
    i64::try_from(value).unwrap_or(i64::MAX)
}

/// The job store. Cloning shares the connection (SQLite) or the pool (PostgreSQL).
#[derive(Clone)]
pub(crate) enum Store {
    Sqlite(sqlite::SqliteStore),
    Postgres(postgres::PgStore),
}

/// Bounds a store call by [`STORE_TIMEOUT`].
async fn timed<T>(call: impl Future<Output = Result<T, StoreError>>) -> Result<T, StoreError> {
    tokio::time::timeout(STORE_TIMEOUT, call)
        .await
        .map_err(|_| StoreError::Timeout)?
}

/// Calls the same method on whichever backend `self` is, within [`STORE_TIMEOUT`].
macro_rules! backend {
    ($self:ident . $method:ident ( $($arg:expr),* )) => {
        timed(async move {
            match $self {
                Store::Sqlite(store) => store.$method($($arg),*).await,
                Store::Postgres(store) => store.$method($($arg),*).await,
            }
        })
        .await
    };
}

impl Store {
    /// Opens the PostgreSQL store at `database` when given, else the SQLite store under
    /// `data_dir`, and brings its schema up to date.
    ///
    /// # Errors
    /// When the store cannot be reached, created, locked or migrated, or its schema is newer
    /// than this code.
    pub(crate) async fn open(
        data_dir: &Path,
        database: Option<&DatabaseUrl>,
    ) -> Result<Store, StoreError> {
        match database {
            Some(url) => Ok(Store::Postgres(postgres::PgStore::open(url).await?)),
            None => Ok(Store::Sqlite(sqlite::SqliteStore::open(data_dir).await?)),
        }
    }

    /// Ticks whenever any replica changed a job (PostgreSQL's `LISTEN`); `None` for SQLite,
    /// whose one process knows its own changes.
    pub(crate) fn changes(&self) -> Option<tokio::sync::watch::Receiver<u64>> {
        match self {
            Store::Sqlite(_) => None,
            Store::Postgres(store) => Some(store.changes()),
        }
    }

    /// Whether other processes share this store (so jobs may run on another replica).
    pub(crate) fn is_shared(&self) -> bool {
        matches!(self, Store::Postgres(_))
    }

    /// Checks that the store answers and takes writes (SQLite: a one-row write, so a
    /// read-only or full disk shows).
    ///
    /// # Errors
    /// When it is closed, does not answer in time, or fails.
    pub(crate) async fn ping(&self) -> Result<(), StoreError> {
        backend!(self.ping())
    }

    /// Inserts a queued job and, when given, its idempotency key, in one transaction; with a
    /// key already used, inserts nothing and says which job has it. The row is committed
    /// (durably) when this returns.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn insert(
        &self,
        job: JobRecord,
        key: Option<IdempotencyKey>,
    ) -> Result<Inserted, StoreError> {
        backend!(self.insert(job, key, None))
    }

    /// [`Store::insert`], within `admission`: with the store's queued jobs at a bound,
    /// stores nothing and says which bound ([`Inserted::Full`], [`Inserted::ClientFull`]).
    /// A key used before is answered first, whatever the bounds.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn insert_admitted(
        &self,
        job: JobRecord,
        key: Option<IdempotencyKey>,
        admission: Admission,
    ) -> Result<Inserted, StoreError> {
        backend!(self.insert(job, key, Some(admission)))
    }

    /// The job an idempotency key was used for, and the body digest it was used with.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn find_key(
        &self,
        client: String,
        key: String,
    ) -> Result<Option<(JobId, String)>, StoreError> {
        backend!(self.find_key(client, key))
    }

    /// Deletes finished jobs (and their idempotency keys) that ended before `before`;
    /// returns how many jobs went. Idempotent, so replicas may sweep at once.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn purge_finished(&self, before: i64) -> Result<usize, StoreError> {
        backend!(self.purge_finished(before))
    }

    /// One job, with every column.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn get(&self, id: JobId) -> Result<Option<JobRecord>, StoreError> {
        backend!(self.get(id))
    }

    /// Up to `limit` jobs older than `before` (all if `None`), newest first, optionally of
    /// one status. List rows leave out the request, result and error.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn list(
        &self,
        client: Option<String>,
        status: Option<JobStatus>,
        before: Option<JobId>,
        limit: u32,
    ) -> Result<Vec<JobRecord>, StoreError> {
        backend!(self.list(client, status, before, limit))
    }

    /// How much room the store takes, and the free space beside it where known.
    ///
    /// # Errors
    /// When the store cannot be read.
    pub(crate) async fn disk_usage(&self) -> Result<DiskUsage, StoreError> {
        backend!(self.disk_usage())
    }

    /// Claims queued job `id` for `owner`: `running`, one more attempt, a lease until
    /// `lease_until` with a new token. `None` when the job is not queued any more.
    ///
    /// # Errors
    /// When the database fails.
    #[cfg(test)]
    pub(crate) async fn claim(
        &self,
        id: JobId,
        owner: String,
        now: i64,
        lease_until: i64,
    ) -> Result<Option<Claimed>, StoreError> {
        backend!(self.claim(Some(id), owner, now, lease_until, usize::MAX))
    }

    /// [`Store::claim`] of job `id`, or [`Store::claim_next`] without one, taking only a job
    /// whose client has fewer than `running_per_client` jobs running in the whole store (the
    /// count and the claim in one step, so replicas claiming at once cannot pass the cap).
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn claim_capped(
        &self,
        id: Option<JobId>,
        owner: String,
        now: i64,
        lease_until: i64,
        running_per_client: usize,
    ) -> Result<Option<Claimed>, StoreError> {
        backend!(self.claim(id, owner, now, lease_until, running_per_client))
    }

    /// Claims the oldest queued job, whoever queued it, as [`Store::claim`] does; rows
    /// another replica is claiming at the same moment are skipped, not waited for.
    ///
    /// # Errors
    /// When the database fails.
    #[cfg(test)]
    pub(crate) async fn claim_next(
        &self,
        owner: String,
        now: i64,
        lease_until: i64,
    ) -> Result<Option<Claimed>, StoreError> {
        backend!(self.claim(None, owner, now, lease_until, usize::MAX))
    }

    /// Renews the lease of claim `token` on `id` until `lease_until` and, when given, stores
    /// the job's progress JSON.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn heartbeat(
        &self,
        id: JobId,
        token: LeaseToken,
        lease_until: i64,
        progress: Option<String>,
    ) -> Result<Beat, StoreError> {
        backend!(self.heartbeat(id, token, lease_until, progress))
    }

    /// Ends the running job `id` of claim `token`. `false` when the job is not that claim's
    /// any more (so a worker that lost its job changes nothing).
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn finish(
        &self,
        id: JobId,
        token: LeaseToken,
        now: i64,
        finish: Finish,
    ) -> Result<bool, StoreError> {
        backend!(self.finish(id, token, now, finish))
    }

    /// Puts the running job `id` of claim `token` back to `queued` (a shutdown interrupted
    /// it); the interrupted attempt is not counted.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn requeue(&self, id: JobId, token: LeaseToken) -> Result<bool, StoreError> {
        backend!(self.requeue(id, token))
    }

    /// Cancels a queued job. `false` when it is not queued.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn cancel_queued(&self, id: JobId, now: i64) -> Result<bool, StoreError> {
        backend!(self.cancel_queued(id, now))
    }

    /// Records that a cancel was asked for a running job. `false` when it is not running.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn request_cancel(&self, id: JobId) -> Result<bool, StoreError> {
        backend!(self.request_cancel(id))
    }

    /// Orphaned `running` jobs are queued again, or `failed` with `give_up_error` once they
    /// have used `max_attempts`. SQLite (one process, called on start): every `running` row
    /// is an orphan, and the queue to rebuild comes back too. PostgreSQL (called on start and
    /// then periodically by every replica): only rows whose lease expired before `now`,
    /// taken together per process (the lease owner) once every lease of that owner has
    /// expired or its first expired at least `settle_ms` ago.
    ///
    /// The attempt is charged only to a job that its process was running alone: when a
    /// process died running several jobs, each gets its attempt back and becomes a suspect
    /// (stored), and a suspect runs alone, so the next death while it runs charges it and
    /// no other. A job thus gets its attempt back at most once.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn recover(
        &self,
        now: i64,
        max_attempts: u32,
        give_up_error: String,
        settle_ms: i64,
    ) -> Result<Recovery, StoreError> {
        backend!(self.recover(now, max_attempts, give_up_error, settle_ms))
    }

    /// Claims the oldest due webhook for one attempt: its attempt count goes up by one and
    /// it is not due again until `claim_until` (so a claimer that dies leaves it to be tried
    /// again then). Rows another replica is claiming at the same moment are skipped.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn claim_delivery(
        &self,
        now: i64,
        claim_until: i64,
    ) -> Result<Option<DeliveryClaim>, StoreError> {
        backend!(self.claim_delivery(now, claim_until))
    }

    /// Records the outcome of attempt `attempt` of job `id`'s webhook. `false` when that
    /// attempt's claim is not the latest any more (it expired and another claimer took the
    /// row), so a late claimer changes nothing.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn record_delivery(
        &self,
        id: JobId,
        attempt: u32,
        outcome: DeliveryOutcome,
    ) -> Result<bool, StoreError> {
        backend!(self.record_delivery(id, attempt, outcome))
    }

    /// The number of jobs in each status.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        backend!(self.counts())
    }

    /// Closes the store (SQLite: checkpoints the WAL, releases the data dir's lock); later
    /// calls fail with [`StoreError::Closed`].
    ///
    /// # Errors
    /// When the checkpoint or the close fails.
    pub(crate) async fn close(&self) -> Result<(), StoreError> {
        backend!(self.close())
    }
}

/// A status read back from a row.
fn parse_status(id: &str, status: &str) -> Result<JobStatus, StoreError> {
    JobStatus::parse(status).ok_or_else(|| StoreError::Corrupt {
        id: id.to_owned(),
        problem: format!("unknown status {status:?}"),
    })
}

/// A job id read back from a row.
fn parse_id(text: &str) -> Result<JobId, StoreError> {
    JobId::parse(text).ok_or_else(|| StoreError::Corrupt {
        id: text.to_owned(),
        problem: "not a UUID".to_owned(),
    })
}
