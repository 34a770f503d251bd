//! The SQLite job store: one file under the data dir (WAL mode, bundled SQLite), for one
//! process (the data dir is locked).
//!
//! Every state change is a conditional `UPDATE` on the state it expects, with the same
//! semantics as the PostgreSQL store. SQLite calls are blocking: every method runs on tokio's
//! blocking pool behind one connection, which also serialises writes (SQLite has one writer
//! anyway).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rusqlite::{Connection, OptionalExtension, params};

use super::{
    Admission, Beat, Claimed, DeliveryClaim, DeliveryOutcome, DeliveryState, DiskUsage, Finish,
    IdempotencyKey, Inserted, JobId, JobRecord, JobStatus, LeaseToken, Recovery, StoreError,
    WebhookRecord, parse_id, parse_status,
};

/// The schema, one entry per version; `PRAGMA user_version` records how many were applied.
const MIGRATIONS: [&str; 6] = [
    r#"
CREATE TABLE jobs (
    id               TEXT PRIMARY KEY,          -- UUID v7, hyphenated lower case: sorts by creation
    status           TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    created_at       INTEGER NOT NULL,          -- milliseconds since the Unix epoch
    started_at       INTEGER,
    finished_at      INTEGER,
    attempts         INTEGER NOT NULL DEFAULT 0,
    lease_owner      TEXT,                      -- the process that claimed the job
    lease_until      INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    label            TEXT,
    request          TEXT NOT NULL,             -- the request JSON, as accepted
    progress         TEXT,                      -- the last progress JSON, for finished jobs
    result           TEXT,                      -- the plan JSON
    error            TEXT                       -- the problem JSON of a failed job
);
CREATE INDEX jobs_status_id ON jobs (status, id);
"#,
    // Idempotency keys, scoped by client (a digest of its bearer token, '' without auth).
    // A key lives as long as its job: retention deletes both.
    r#"
CREATE TABLE idempotency_keys (
    client       TEXT NOT NULL,
    key          TEXT NOT NULL,
    body_sha256  TEXT NOT NULL,             -- hex SHA-256 of the request body as sent
    job_id       TEXT NOT NULL,
    created_at   INTEGER NOT NULL,
    PRIMARY KEY (client, key)
);
CREATE INDEX idempotency_keys_job ON idempotency_keys (job_id);
CREATE INDEX jobs_finished_at ON jobs (finished_at) WHERE finished_at IS NOT NULL;
"#,
    // The lease token, raised by every claim; and the one-row table readiness writes to.
    r#"
ALTER TABLE jobs ADD COLUMN lease_token INTEGER NOT NULL DEFAULT 0;
CREATE TABLE store_health (
    id          INTEGER PRIMARY KEY CHECK (id = 1),
    checked_at  INTEGER NOT NULL
);
"#,
    // The client that submitted a job (a token's name, or a digest of an unnamed token; ''
    // when the API is open): jobs are listed, read and cancelled by their own client only.
    r#"
ALTER TABLE jobs ADD COLUMN client TEXT NOT NULL DEFAULT '';
CREATE INDEX jobs_client_id ON jobs (client, id);
"#,
    // A suspect: running beside others when their process died, so it runs alone.
    r#"
ALTER TABLE jobs ADD COLUMN suspect INTEGER NOT NULL DEFAULT 0;
"#,
    // The webhook outbox: one row per job submitted with a callback_url, written with the
    // job, made due in the same transaction as the job's end, claimed per attempt.
    r#"
CREATE TABLE webhooks (
    job_id          TEXT PRIMARY KEY,
    url             TEXT NOT NULL,
    state           TEXT NOT NULL CHECK (state IN ('waiting', 'pending', 'delivered', 'failed')),
    attempts        INTEGER NOT NULL DEFAULT 0,  -- attempts started; the claim's token
    last_status     INTEGER,                     -- HTTP status of the last answer
    last_error      TEXT,
    ended_at        INTEGER,                     -- when the job ended
    next_attempt_at INTEGER,                     -- pending: due then (or a claim expires)
    delivered_at    INTEGER
);
CREATE INDEX webhooks_due ON webhooks (next_attempt_at) WHERE state = 'pending';
"#,
];

/// The columns of a webhook row, as [`read_webhook`] reads them.
const WEBHOOK_COLUMNS: &str = "url, state, attempts, last_status, last_error, ended_at, \
                               next_attempt_at, delivered_at";

/// Makes the webhook of job `?1`, if it has one, due at `?2`: its job just ended.
const WEBHOOK_DUE: &str = "UPDATE webhooks SET state = 'pending', ended_at = ?2, \
                           next_attempt_at = ?2 WHERE job_id = ?1 AND state = 'waiting'";

/// The SQLite job store. Cloning shares the connection.
#[derive(Clone)]
pub(crate) struct SqliteStore {
    /// `None` once closed. A `std` mutex: it is only held inside blocking tasks, never across
    /// an `.await`.
    conn: Arc<Mutex<Option<Connection>>>,
    /// The exclusive lock on the data dir, held from open to close: one server per store,
    /// since a second would run the same jobs and ignore the first's cancels.
    lock: Arc<Mutex<Option<std::fs::File>>>,
}

const COLUMNS: &str = "id, status, created_at, started_at, finished_at, attempts, \
                       cancel_requested, label, request, progress, result, error, client";
const SUMMARY_COLUMNS: &str = "id, status, created_at, started_at, finished_at, attempts, \
                               cancel_requested, label, '' AS request, progress, NULL AS result, \
                               NULL AS error, client";

impl SqliteStore {
    /// Opens (creating if needed) `gaswarm.db` under `data_dir` and brings its schema up to date.
    ///
    /// # Errors
    /// When the directory or the database cannot be created or migrated.
    pub(crate) async fn open(data_dir: &Path) -> Result<SqliteStore, StoreError> {
        let data_dir = data_dir.to_owned();
        let (conn, lock) = tokio::task::spawn_blocking(move || open_blocking(&data_dir)).await??;
        Ok(SqliteStore {
            conn: Arc::new(Mutex::new(Some(conn))),
            lock: Arc::new(Mutex::new(Some(lock))),
        })
    }

    /// Runs `work` on the connection in a blocking task.
    async fn with<T, F>(&self, work: F) -> Result<T, StoreError>
    where
        T: Send + 'static,
        F: FnOnce(&mut Connection) -> Result<T, StoreError> + Send + 'static,
    {
        let conn = Arc::clone(&self.conn);
        tokio::task::spawn_blocking(move || {
            let mut guard = conn.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            match guard.as_mut() {
                Some(conn) => work(conn),
                None => Err(StoreError::Closed),
            }
        })
        .await?
    }

    /// Checks that the store answers and takes a write: a read-only or full disk fails here.
    ///
    /// # Errors
    /// When it is closed or the database fails.
    pub(crate) async fn ping(&self) -> Result<(), StoreError> {
        self.with(|conn| {
            conn.execute(
                "INSERT INTO store_health (id, checked_at) VALUES (1, ?1) \
                 ON CONFLICT (id) DO UPDATE SET checked_at = excluded.checked_at",
                [super::super::now_ms()],
            )?;
            Ok(())
        })
        .await
    }

    /// Inserts a queued job and, when given, its idempotency key, in one transaction; with a
    /// key already used, inserts nothing and says which job has it. The row is committed
    /// (and fsync'd) when this returns.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn insert(
        &self,
        job: JobRecord,
        key: Option<IdempotencyKey>,
        admission: Option<Admission>,
    ) -> Result<Inserted, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            if let Some(key) = &key
                && let Some(existing) = lookup_key(&tx, &key.client, &key.key)?
            {
                return Ok(Inserted::Existing {
                    id: existing.0,
                    same_body: existing.1 == key.body_sha256,
                });
            }
            if let Some(admission) = admission {
                let (total, own): (i64, i64) = tx.query_row(
                    "SELECT COUNT(*), COALESCE(SUM(client = ?1), 0) FROM jobs \
                     WHERE status = 'queued'",
                    [&job.client],
                    |row| Ok((row.get(0)?, row.get(1)?)),
                )?;
                if total >= super::bound(admission.capacity) {
                    return Ok(Inserted::Full {
                        capacity: admission.capacity,
                    });
                }
                if own >= super::bound(admission.per_client) {
                    return Ok(Inserted::ClientFull {
                        limit: admission.per_client,
                    });
                }
            }
            tx.execute(
                "INSERT INTO jobs (id, status, created_at, attempts, label, request, client) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    job.id.to_string(),
                    job.status.as_str(),
                    job.created_at,
                    job.attempts,
                    job.label,
                    job.request,
                    job.client
                ],
            )?;
            if let Some(webhook) = &job.webhook {
                tx.execute(
                    "INSERT INTO webhooks (job_id, url, state) VALUES (?1, ?2, 'waiting')",
                    params![job.id.to_string(), webhook.url],
                )?;
            }
            if let Some(key) = &key {
                tx.execute(
                    "INSERT INTO idempotency_keys (client, key, body_sha256, job_id, created_at) \
                     VALUES (?1, ?2, ?3, ?4, ?5)",
                    params![
                        key.client,
                        key.key,
                        key.body_sha256,
                        job.id.to_string(),
                        job.created_at
                    ],
                )?;
            }
            tx.commit()?;
            Ok(Inserted::New)
        })
        .await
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
        self.with(move |conn| lookup_key(conn, &client, &key)).await
    }

    /// Deletes finished jobs (and their idempotency keys) that ended before `before`;
    /// returns how many jobs went.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn purge_finished(&self, before: i64) -> Result<usize, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            tx.execute(
                "DELETE FROM idempotency_keys WHERE job_id IN \
                 (SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < ?1 \
                  AND status IN ('succeeded', 'failed', 'cancelled'))",
                [before],
            )?;
            tx.execute(
                "DELETE FROM webhooks WHERE job_id IN \
                 (SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < ?1 \
                  AND status IN ('succeeded', 'failed', 'cancelled'))",
                [before],
            )?;
            let deleted = tx.execute(
                "DELETE FROM jobs WHERE finished_at IS NOT NULL AND finished_at < ?1 \
                 AND status IN ('succeeded', 'failed', 'cancelled')",
                [before],
            )?;
            tx.commit()?;
            Ok(deleted)
        })
        .await
    }

    /// One job, with every column.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn get(&self, id: JobId) -> Result<Option<JobRecord>, StoreError> {
        self.with(move |conn| {
            let sql = format!("SELECT {COLUMNS} FROM jobs WHERE id = ?1");
            let row = conn
                .query_row(&sql, [id.to_string()], read_row)
                .optional()?;
            let Some(mut record) = row.transpose()? else {
                return Ok(None);
            };
            let sql = format!("SELECT {WEBHOOK_COLUMNS} FROM webhooks WHERE job_id = ?1");
            record.webhook = conn
                .query_row(&sql, [id.to_string()], |row| {
                    Ok(read_webhook(&id.to_string(), row))
                })
                .optional()?
                .transpose()?;
            Ok(Some(record))
        })
        .await
    }

    /// Up to `limit` jobs older than `before` (all if `None`), newest first, optionally of
    /// one client and of one status. List rows leave out the request, result and error.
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
        self.with(move |conn| {
            let sql = format!(
                "SELECT {SUMMARY_COLUMNS} FROM jobs \
                 WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR id < ?2) \
                 AND (?4 IS NULL OR client = ?4) \
                 ORDER BY id DESC LIMIT ?3"
            );
            let mut statement = conn.prepare_cached(&sql)?;
            let rows = statement.query_map(
                params![
                    status.map(JobStatus::as_str),
                    before.map(|id| id.to_string()),
                    limit,
                    client
                ],
                read_row,
            )?;
            let mut jobs = Vec::new();
            for row in rows {
                // A row this code cannot read is left out of the page (and logged), so one
                // bad row does not hide every other job.
                match row? {
                    Ok(job) => jobs.push(job),
                    Err(err) => tracing::warn!(error = %err, "a job row left out of a list"),
                }
            }
            Ok(jobs)
        })
        .await
    }

    /// Claims queued job `id`, or the oldest queued job without one.
    pub(crate) async fn claim(
        &self,
        id: Option<JobId>,
        owner: String,
        now: i64,
        lease_until: i64,
        running_per_client: usize,
    ) -> Result<Option<Claimed>, StoreError> {
        self.with(move |conn| {
            let sql = format!(
                "UPDATE jobs SET status = 'running', attempts = attempts + 1, started_at = ?2, \
                 lease_owner = ?3, lease_until = ?4, lease_token = lease_token + 1 \
                 WHERE id = (SELECT id FROM jobs WHERE status = 'queued' \
                             AND (?1 IS NULL OR id = ?1) \
                             AND client NOT IN (SELECT client FROM jobs WHERE status = 'running' \
                                                GROUP BY client HAVING COUNT(*) >= ?5) \
                             ORDER BY id LIMIT 1) \
                 AND status = 'queued' RETURNING {COLUMNS}, lease_token, suspect"
            );
            let row = conn
                .query_row(
                    &sql,
                    params![
                        id.map(|id| id.to_string()),
                        now,
                        owner,
                        lease_until,
                        super::bound(running_per_client)
                    ],
                    |row| {
                        Ok((
                            read_row(row)?,
                            row.get::<_, i64>(13)?,
                            row.get::<_, i64>(14)?,
                        ))
                    },
                )
                .optional()?;
            row.map(|(record, token, suspect)| {
                Ok(Claimed {
                    record: record?,
                    token: LeaseToken(token),
                    suspect: suspect != 0,
                })
            })
            .transpose()
        })
        .await
    }

    /// Renews a claim's lease and stores its progress.
    pub(crate) async fn heartbeat(
        &self,
        id: JobId,
        token: LeaseToken,
        lease_until: i64,
        progress: Option<String>,
    ) -> Result<Beat, StoreError> {
        self.with(move |conn| {
            let row = conn
                .query_row(
                    "UPDATE jobs SET lease_until = ?3, progress = COALESCE(?4, progress) \
                     WHERE id = ?1 AND lease_token = ?2 AND status = 'running' \
                     RETURNING cancel_requested",
                    params![id.to_string(), token.0, lease_until, progress],
                    |row| row.get::<_, i64>(0),
                )
                .optional()?;
            Ok(match row {
                Some(cancel) => Beat::Renewed {
                    cancel_requested: cancel != 0,
                },
                None => Beat::Lost,
            })
        })
        .await
    }

    /// Ends the running job of a claim.
    pub(crate) async fn finish(
        &self,
        id: JobId,
        token: LeaseToken,
        now: i64,
        finish: Finish,
    ) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            let changed = tx.execute(
                "UPDATE jobs SET status = ?3, finished_at = ?4, progress = COALESCE(?5, progress), \
                 result = ?6, \
                 error = ?7, lease_owner = NULL, lease_until = NULL, \
                 cancel_requested = CASE WHEN ?3 = 'cancelled' THEN 1 ELSE cancel_requested END \
                 WHERE id = ?1 AND lease_token = ?2 AND status = 'running'",
                params![
                    id.to_string(),
                    token.0,
                    finish.status.as_str(),
                    now,
                    finish.progress,
                    finish.result,
                    finish.error
                ],
            )?;
            if changed == 1 {
                tx.execute(WEBHOOK_DUE, params![id.to_string(), now])?;
            }
            tx.commit()?;
            Ok(changed == 1)
        })
        .await
    }

    /// Puts the running job of a claim back to `queued`, not counting the attempt.
    pub(crate) async fn requeue(&self, id: JobId, token: LeaseToken) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let changed = conn.execute(
                "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                 lease_until = NULL, attempts = MAX(attempts - 1, 0) \
                 WHERE id = ?1 AND lease_token = ?2 AND status = 'running'",
                params![id.to_string(), token.0],
            )?;
            Ok(changed == 1)
        })
        .await
    }

    /// Cancels a queued job. `false` when it is not queued.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn cancel_queued(&self, id: JobId, now: i64) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            let changed = tx.execute(
                "UPDATE jobs SET status = 'cancelled', finished_at = ?2, cancel_requested = 1 \
                 WHERE id = ?1 AND status = 'queued'",
                params![id.to_string(), now],
            )?;
            if changed == 1 {
                tx.execute(WEBHOOK_DUE, params![id.to_string(), now])?;
            }
            tx.commit()?;
            Ok(changed == 1)
        })
        .await
    }

    /// Records that a cancel was asked for a running job. `false` when it is not running.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn request_cancel(&self, id: JobId) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let changed = conn.execute(
                "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND status = 'running'",
                [id.to_string()],
            )?;
            Ok(changed == 1)
        })
        .await
    }

    /// On start: jobs left `running` (by a crash) are queued again, or `failed` once they
    /// have used `max_attempts`; returns them and the queue to rebuild, oldest first.
    ///
    /// This store has one process as its only user, so every `running` row is an orphan,
    /// and they were all running together: one alone is charged its attempt; several are
    /// each given it back and marked suspects (see [`super::Store::recover`]).
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn recover(
        &self,
        now: i64,
        max_attempts: u32,
        give_up_error: String,
        _settle_ms: i64,
    ) -> Result<Recovery, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction()?;
            let mut recovery = Recovery::default();
            let mut running = Vec::new();
            {
                let mut statement = tx.prepare(
                    "SELECT id, attempts FROM jobs WHERE status = 'running' ORDER BY id",
                )?;
                let rows = statement.query_map([], |row| {
                    Ok((row.get::<_, String>(0)?, row.get::<_, u32>(1)?))
                })?;
                for row in rows {
                    let (id, attempts) = row?;
                    // A row whose id this code cannot read is left where it is, reported.
                    let Ok(id) = parse_id(&id) else {
                        tracing::warn!(id, "a running job row with a bad id left alone");
                        continue;
                    };
                    running.push((id, attempts));
                }
            }
            if running.len() > 1 {
                recovery.refunded = running.iter().map(|&(id, _)| id).collect();
                recovery.requeued.clone_from(&recovery.refunded);
            } else {
                for (id, attempts) in running {
                    if attempts >= max_attempts {
                        recovery.given_up.push(id);
                    } else {
                        recovery.requeued.push(id);
                    }
                }
            }
            for id in &recovery.given_up {
                tx.execute(
                    "UPDATE jobs SET status = 'failed', finished_at = ?2, error = ?3, \
                     lease_owner = NULL, lease_until = NULL WHERE id = ?1",
                    params![id.to_string(), now, give_up_error],
                )?;
                tx.execute(WEBHOOK_DUE, params![id.to_string(), now])?;
            }
            // A job that was running alone stays a suspect: it runs alone again.
            let refund = !recovery.refunded.is_empty();
            for id in &recovery.requeued {
                tx.execute(
                    "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                     lease_until = NULL, suspect = 1, \
                     attempts = CASE WHEN ?2 THEN MAX(attempts - 1, 0) ELSE attempts END \
                     WHERE id = ?1",
                    params![id.to_string(), refund],
                )?;
            }
            {
                let mut statement = tx.prepare(
                    "SELECT id, client, suspect FROM jobs WHERE status = 'queued' ORDER BY id",
                )?;
                let rows = statement.query_map([], |row| {
                    Ok((
                        row.get::<_, String>(0)?,
                        row.get::<_, String>(1)?,
                        row.get::<_, i64>(2)?,
                    ))
                })?;
                for row in rows {
                    let (id, client, suspect) = row?;
                    match parse_id(&id) {
                        Ok(id) => {
                            if suspect != 0 {
                                recovery.suspects.push(id);
                            }
                            recovery.queued.push((id, client));
                        }
                        Err(_) => tracing::warn!(id, "a queued job row with a bad id left alone"),
                    }
                }
            }
            tx.commit()?;
            Ok(recovery)
        })
        .await
    }

    /// How much room the store takes (its database and write-ahead log files) and how much
    /// the disk under it has free, in bytes.
    ///
    /// # Errors
    /// When the store is closed or the files cannot be inspected.
    pub(crate) async fn disk_usage(&self) -> Result<DiskUsage, StoreError> {
        self.with(|conn| {
            let path = PathBuf::from(conn.path().unwrap_or_default());
            let size = |path: &Path| std::fs::metadata(path).map_or(0, |meta| meta.len());
            let mut wal = path.clone().into_os_string();
            wal.push("-wal");
            let dir = path.parent().unwrap_or(Path::new("."));
            let free_bytes = fs4::available_space(dir).map_err(|source| StoreError::DataDir {
                path: dir.to_owned(),
                source,
            })?;
            Ok(DiskUsage {
                store_bytes: size(&path) + size(Path::new(&wal)),
                free_bytes: Some(free_bytes),
            })
        })
        .await
    }

    /// Claims the oldest due webhook for one attempt (see [`super::Store::claim_delivery`]).
    /// The one connection serialises claimers.
    pub(crate) async fn claim_delivery(
        &self,
        now: i64,
        claim_until: i64,
    ) -> Result<Option<DeliveryClaim>, StoreError> {
        self.with(move |conn| {
            let row = conn
                .query_row(
                    "UPDATE webhooks SET attempts = attempts + 1, next_attempt_at = ?2 \
                     WHERE job_id = (SELECT job_id FROM webhooks WHERE state = 'pending' \
                                     AND next_attempt_at <= ?1 \
                                     ORDER BY next_attempt_at, job_id LIMIT 1) \
                     AND state = 'pending' RETURNING job_id, url, attempts, ended_at",
                    params![now, claim_until],
                    |row| {
                        Ok((
                            row.get::<_, String>(0)?,
                            row.get::<_, String>(1)?,
                            row.get::<_, u32>(2)?,
                            row.get::<_, Option<i64>>(3)?,
                        ))
                    },
                )
                .optional()?;
            row.map(|(id, url, attempt, ended_at)| {
                Ok(DeliveryClaim {
                    job_id: parse_id(&id)?,
                    url,
                    attempt,
                    ended_at: ended_at.unwrap_or(now),
                })
            })
            .transpose()
        })
        .await
    }

    /// Records an attempt's outcome, if its claim is still the latest.
    pub(crate) async fn record_delivery(
        &self,
        id: JobId,
        attempt: u32,
        outcome: DeliveryOutcome,
    ) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let changed = conn.execute(
                "UPDATE webhooks SET state = ?3, last_status = ?4, last_error = ?5, \
                 next_attempt_at = ?6, \
                 delivered_at = CASE WHEN ?3 = 'delivered' THEN ?7 ELSE delivered_at END \
                 WHERE job_id = ?1 AND attempts = ?2 AND state = 'pending'",
                params![
                    id.to_string(),
                    attempt,
                    outcome.state.as_str(),
                    outcome.status,
                    outcome.error,
                    outcome.next_attempt_at,
                    outcome.at
                ],
            )?;
            Ok(changed == 1)
        })
        .await
    }

    /// The number of jobs in each status.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        self.with(|conn| {
            let mut statement =
                conn.prepare_cached("SELECT status, COUNT(*) FROM jobs GROUP BY status")?;
            let rows = statement.query_map([], |row| {
                Ok((row.get::<_, String>(0)?, row.get::<_, i64>(1)?))
            })?;
            let mut counts = Vec::new();
            for row in rows {
                let (status, count) = row?;
                let status = parse_status("", &status)?;
                counts.push((status, u64::try_from(count).unwrap_or(0)));
            }
            Ok(counts)
        })
        .await
    }

    /// Checkpoints the WAL into the main file and closes the connection; later calls fail
    /// with [`StoreError::Closed`].
    ///
    /// # Errors
    /// When the checkpoint or the close fails.
    pub(crate) async fn close(&self) -> Result<(), StoreError> {
        let conn = Arc::clone(&self.conn);
        let lock = Arc::clone(&self.lock);
        tokio::task::spawn_blocking(move || {
            let taken = conn
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner())
                .take();
            if let Some(conn) = taken {
                conn.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
                conn.close().map_err(|(_, err)| err)?;
            }
            // Closing the file releases the lock: a server may now open the dir.
            lock.lock().unwrap_or_else(|p| p.into_inner()).take();
            Ok(())
        })
        .await?
    }
}

fn open_blocking(data_dir: &Path) -> Result<(Connection, std::fs::File), StoreError> {
    std::fs::create_dir_all(data_dir).map_err(|source| StoreError::DataDir {
        path: data_dir.to_owned(),
        source,
    })?;
    // The lock file outlives the servers: its presence says a store was kept here.
    let served_before = data_dir.join("gaswarm.lock").exists();
    let lock = lock_data_dir(data_dir)?;
    let db_path = data_dir.join("gaswarm.db");
    match std::fs::metadata(&db_path) {
        Ok(meta) if meta.len() == 0 => tracing::warn!(
            path = %db_path.display(),
            "the job store is an empty (zero-byte) file: starting with no jobs; if it held \
             jobs, stop the server and restore it from a backup"
        ),
        Err(_) if served_before => tracing::warn!(
            path = %db_path.display(),
            "the job store is missing from a data dir a server used before: starting with \
             no jobs; if it held jobs, stop the server and restore it from a backup"
        ),
        _ => {}
    }
    let mut conn = Connection::open(&db_path)?;
    // WAL lets readers run beside the writer; synchronous=FULL fsyncs each commit, so a job
    // whose 202 has left survives a power cut, not only a crash.
    conn.query_row("PRAGMA journal_mode = WAL", [], |_| Ok(()))?;
    conn.execute_batch("PRAGMA synchronous = FULL; PRAGMA busy_timeout = 5000;")?;
    check_integrity(&conn, &db_path)?;
    let found: i64 = conn.query_row("PRAGMA user_version", [], |row| row.get(0))?;
    // A newer server's store may hold rows or meanings this code would misread.
    if found > MIGRATIONS.len() as i64 {
        return Err(StoreError::NewerSchema {
            found,
            known: MIGRATIONS.len(),
        });
    }
    let version = usize::try_from(found).unwrap_or(0);
    let tx = conn.transaction()?;
    for (idx, migration) in MIGRATIONS.iter().enumerate().skip(version) {
        tx.execute_batch(migration)?;
        tx.execute_batch(&format!("PRAGMA user_version = {}", idx + 1))?;
    }
    tx.commit()?;
    Ok((conn, lock))
}

/// SQLite's `quick_check` (every page and index entry readable and well formed, in time
/// linear in the file): a damaged store is refused at start, with what SQLite found, rather
/// than failing request by request.
fn check_integrity(conn: &Connection, db_path: &Path) -> Result<(), StoreError> {
    let damaged = |problem: String| StoreError::Damaged {
        path: db_path.to_owned(),
        problem,
    };
    let mut statement = conn
        .prepare("PRAGMA quick_check")
        .map_err(|err| damaged(err.to_string()))?;
    let findings: Vec<String> = statement
        .query_map([], |row| row.get::<_, String>(0))
        .and_then(|rows| rows.collect())
        .map_err(|err| damaged(err.to_string()))?;
    if findings.len() == 1 && findings[0] == "ok" {
        return Ok(());
    }
    Err(damaged(
        findings.into_iter().take(5).collect::<Vec<_>>().join("; "),
    ))
}

/// Copies the store into `target` with SQLite's online backup, page by page, while the
/// server runs (a consistent snapshot, the write-ahead log included), then checks the copy.
///
/// # Errors
/// When the store cannot be read, the target exists or cannot be written, or the copy fails
/// its integrity check.
pub(crate) fn backup(data_dir: &Path, target: &Path) -> Result<u64, StoreError> {
    let db_path = data_dir.join("gaswarm.db");
    if !db_path.is_file() {
        return Err(StoreError::DataDir {
            path: db_path,
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no job store here"),
        });
    }
    if target.exists() {
        return Err(StoreError::DataDir {
            path: target.to_owned(),
            source: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "the backup target exists; name a new file",
            ),
        });
    }
    let source = Connection::open_with_flags(&db_path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)?;
    source.execute_batch("PRAGMA busy_timeout = 5000;")?;
    let mut copy = Connection::open(target)?;
    {
        let backup = rusqlite::backup::Backup::new(&source, &mut copy)?;
        backup.run_to_completion(256, std::time::Duration::from_millis(5), None)?;
    }
    check_integrity(&copy, target)?;
    let jobs: i64 = copy.query_row("SELECT COUNT(*) FROM jobs", [], |row| row.get(0))?;
    Ok(u64::try_from(jobs).unwrap_or(0))
}

/// Takes the exclusive lock on `data_dir` (`flock` on `gaswarm.lock`), without waiting.
fn lock_data_dir(data_dir: &Path) -> Result<std::fs::File, StoreError> {
    let path = data_dir.join("gaswarm.lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|source| StoreError::Lock {
            path: data_dir.to_owned(),
            source,
        })?;
    // `File::try_lock` is `flock(LOCK_EX | LOCK_NB)` on Unix: held until the file closes.
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(StoreError::Locked {
                path: data_dir.to_owned(),
            });
        }
        Err(std::fs::TryLockError::Error(source)) => {
            return Err(StoreError::Lock {
                path: data_dir.to_owned(),
                source,
            });
        }
    }
    Ok(file)
}

fn lookup_key(
    conn: &Connection,
    client: &str,
    key: &str,
) -> Result<Option<(JobId, String)>, StoreError> {
    let row = conn
        .query_row(
            "SELECT job_id, body_sha256 FROM idempotency_keys WHERE client = ?1 AND key = ?2",
            params![client, key],
            |row| Ok((row.get::<_, String>(0)?, row.get::<_, String>(1)?)),
        )
        .optional()?;
    row.map(|(id, digest)| Ok((parse_id(&id)?, digest)))
        .transpose()
}

/// Reads a row of [`COLUMNS`]; the outer error is SQLite's, the inner one a corrupt value.
fn read_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<Result<JobRecord, StoreError>> {
    let id: String = row.get(0)?;
    let status: String = row.get(1)?;
    let record = (|| {
        Ok(JobRecord {
            id: parse_id(&id)?,
            status: parse_status(&id, &status)?,
            created_at: row.get(2)?,
            started_at: row.get(3)?,
            finished_at: row.get(4)?,
            attempts: row.get(5)?,
            cancel_requested: row.get::<_, i64>(6)? != 0,
            label: row.get(7)?,
            request: row.get(8)?,
            progress: row.get(9)?,
            result: row.get(10)?,
            error: row.get(11)?,
            client: row.get(12)?,
            webhook: None,
        })
    })();
    Ok(record)
}

/// Reads a row of [`WEBHOOK_COLUMNS`] of job `id`.
fn read_webhook(id: &str, row: &rusqlite::Row<'_>) -> Result<WebhookRecord, StoreError> {
    let state: String = row.get(1)?;
    Ok(WebhookRecord {
        url: row.get(0)?,
        state: DeliveryState::parse(id, &state)?,
        attempts: row.get(2)?,
        last_status: row.get(3)?,
        last_error: row.get(4)?,
        ended_at: row.get(5)?,
        next_attempt_at: row.get(6)?,
        delivered_at: row.get(7)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A store that cannot write (here: the connection made read-only, as a read-only or
    /// full disk would) fails its readiness ping and refuses new jobs as unavailable.
    #[test]
    fn a_store_that_cannot_write_is_not_ready_and_takes_no_job() {
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = SqliteStore::open(dir.path()).await.unwrap();
            store.ping().await.unwrap();
            store
                .with(|conn| Ok(conn.execute_batch("PRAGMA query_only = ON")?))
                .await
                .unwrap();
            let err = store.ping().await.unwrap_err();
            assert!(err.is_unavailable(), "{err}");
            let job = JobRecord {
                request: "{}".to_owned(),
                label: None,
                ..crate::jobs::store::tests::record(JobId::new())
            };
            let err = store.insert(job, None, None).await.unwrap_err();
            assert!(err.is_unavailable(), "{err}");
            assert!(store.list(None, None, None, 10).await.unwrap().is_empty());
        });
    }

    #[test]
    fn a_backup_is_a_checked_copy_and_a_damaged_store_is_refused_at_start() {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
            .block_on(async {
                let dir = tempfile::tempdir().unwrap();
                let store = SqliteStore::open(dir.path()).await.unwrap();
                for _ in 0..200 {
                    let job = JobRecord {
                        request: "x".repeat(500),
                        label: None,
                        ..crate::jobs::store::tests::record(JobId::new())
                    };
                    store.insert(job, None, None).await.unwrap();
                }
                // While the store is open, as a server would hold it.
                let target = dir.path().join("copy.db");
                assert_eq!(backup(dir.path(), &target).unwrap(), 200);
                let err = backup(dir.path(), &target).unwrap_err();
                assert!(err.to_string().contains("exists"), "{err}");
                store.close().await.unwrap();

                // The copy is a store of its own.
                let restored = tempfile::tempdir().unwrap();
                std::fs::copy(&target, restored.path().join("gaswarm.db")).unwrap();
                let copy = SqliteStore::open(restored.path()).await.unwrap();
                assert_eq!(copy.list(None, None, None, 500).await.unwrap().len(), 200);
                copy.close().await.unwrap();

                // Garbage over a page in the middle of the file.
                let db = dir.path().join("gaswarm.db");
                let mut bytes = std::fs::read(&db).unwrap();
                assert!(bytes.len() > 3 * 4096, "{}", bytes.len());
                bytes[2 * 4096..3 * 4096].fill(0xA5);
                std::fs::write(&db, bytes).unwrap();
                let err = SqliteStore::open(dir.path()).await.err().expect("refused");
                let text = err.to_string();
                assert!(
                    text.contains("damaged") || text.contains("malformed"),
                    "{text}"
                );
            });
    }
}
