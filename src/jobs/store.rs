//! The job store: one SQLite file under the data dir (WAL mode, bundled SQLite).
//!
//! The schema is shaped for a shared queue: a job is claimed by an owner with a lease
//! (`lease_owner`, `lease_until`), and every state change is a conditional `UPDATE` on the
//! state it expects, so a Postgres backend with `FOR UPDATE SKIP LOCKED` can follow with the
//! same semantics. SQLite calls are blocking: every method runs on tokio's blocking pool
//! behind one connection, which also serialises writes (SQLite has one writer anyway).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rusqlite::{Connection, OptionalExtension, params};

use super::job::{JobId, JobStatus};

/// The schema, one entry per version; `PRAGMA user_version` records how many were applied.
const MIGRATIONS: [&str; 3] = [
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
    // The client that submitted a job (a token's name, or a digest of an unnamed token; ''
    // when the API is open): jobs are listed, read and cancelled by their own client only.
    r#"
ALTER TABLE jobs ADD COLUMN client TEXT NOT NULL DEFAULT '';
CREATE INDEX jobs_client_id ON jobs (client, id);
"#,
];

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
}

/// How a worker ends a job it owns.
#[derive(Clone, Debug)]
pub(crate) struct Finish {
    pub status: JobStatus,
    pub progress: Option<String>,
    pub result: Option<String>,
    pub error: Option<String>,
}

/// What [`Store::recover`] did on start.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Recovery {
    /// Jobs found `running` (a crash or a shutdown past its grace) and queued again.
    pub requeued: Vec<JobId>,
    /// Jobs found `running` that had used up their attempts, now `failed`.
    pub given_up: Vec<JobId>,
    /// Every queued job and its client, oldest first: the queue to rebuild.
    pub queued: Vec<(JobId, String)>,
}

/// The store's size and the free space beside it, in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct DiskUsage {
    pub store_bytes: u64,
    pub free_bytes: u64,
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
}

/// The SQLite job store. Cloning shares the connection.
#[derive(Clone)]
pub(crate) struct Store {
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

impl Store {
    /// Opens (creating if needed) `gaswarm.db` under `data_dir` and brings its schema up to date.
    ///
    /// # Errors
    /// When the directory or the database cannot be created or migrated.
    pub(crate) async fn open(data_dir: &Path) -> Result<Store, StoreError> {
        let data_dir = data_dir.to_owned();
        let (conn, lock) = tokio::task::spawn_blocking(move || open_blocking(&data_dir)).await??;
        Ok(Store {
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

    /// Checks that the store answers.
    ///
    /// # Errors
    /// When it is closed or the database fails.
    pub(crate) async fn ping(&self) -> Result<(), StoreError> {
        self.with(|conn| {
            conn.query_row("SELECT 1", [], |_| Ok(()))?;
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
            row.transpose()
        })
        .await
    }

    /// Up to `limit` jobs older than `before` (all if `None`), newest first, optionally of
    /// one status and of one client (`None`: every client's). List rows leave out the
    /// request, result and error.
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

    /// Claims a queued job for `owner`: `running`, one more attempt, a lease until
    /// `lease_until`. `None` when the job is not queued any more (cancelled meanwhile).
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn claim(
        &self,
        id: JobId,
        owner: String,
        now: i64,
        lease_until: i64,
    ) -> Result<Option<JobRecord>, StoreError> {
        self.with(move |conn| {
            let sql = format!(
                "UPDATE jobs SET status = 'running', attempts = attempts + 1, started_at = ?2, \
                 lease_owner = ?3, lease_until = ?4 \
                 WHERE id = ?1 AND status = 'queued' RETURNING {COLUMNS}"
            );
            let row = conn
                .query_row(
                    &sql,
                    params![id.to_string(), now, owner, lease_until],
                    read_row,
                )
                .optional()?;
            row.transpose()
        })
        .await
    }

    /// Ends a running job owned by `owner`. `false` when the job is not this owner's running
    /// job any more (so a worker that lost its job changes nothing).
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn finish(
        &self,
        id: JobId,
        owner: String,
        now: i64,
        finish: Finish,
    ) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let changed = conn.execute(
                "UPDATE jobs SET status = ?3, finished_at = ?4, progress = ?5, result = ?6, \
                 error = ?7, lease_owner = NULL, lease_until = NULL, \
                 cancel_requested = CASE WHEN ?3 = 'cancelled' THEN 1 ELSE cancel_requested END \
                 WHERE id = ?1 AND lease_owner = ?2 AND status = 'running'",
                params![
                    id.to_string(),
                    owner,
                    finish.status.as_str(),
                    now,
                    finish.progress,
                    finish.result,
                    finish.error
                ],
            )?;
            Ok(changed == 1)
        })
        .await
    }

    /// Puts a running job owned by `owner` back to `queued` (a shutdown interrupted it);
    /// the interrupted attempt is not counted.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn requeue(&self, id: JobId, owner: String) -> Result<bool, StoreError> {
        self.with(move |conn| {
            let changed = conn.execute(
                "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                 lease_until = NULL, attempts = MAX(attempts - 1, 0) \
                 WHERE id = ?1 AND lease_owner = ?2 AND status = 'running'",
                params![id.to_string(), owner],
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
            let changed = conn.execute(
                "UPDATE jobs SET status = 'cancelled', finished_at = ?2, cancel_requested = 1 \
                 WHERE id = ?1 AND status = 'queued'",
                params![id.to_string(), now],
            )?;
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
    /// This store has one process as its only user, so every `running` row is an orphan.
    /// A shared backend would instead requeue only rows whose lease has expired.
    ///
    /// # Errors
    /// When the database fails.
    pub(crate) async fn recover(
        &self,
        now: i64,
        max_attempts: u32,
        give_up_error: String,
    ) -> Result<Recovery, StoreError> {
        self.with(move |conn| {
            let tx = conn.transaction()?;
            let mut recovery = Recovery::default();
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
            }
            for id in &recovery.requeued {
                tx.execute(
                    "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                     lease_until = NULL WHERE id = ?1",
                    [id.to_string()],
                )?;
            }
            {
                let mut statement =
                    tx.prepare("SELECT id, client FROM jobs WHERE status = 'queued' ORDER BY id")?;
                let rows = statement.query_map([], |row| {
                    Ok((row.get::<_, String>(0)?, row.get::<_, String>(1)?))
                })?;
                for row in rows {
                    let (id, client) = row?;
                    match parse_id(&id) {
                        Ok(id) => recovery.queued.push((id, client)),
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
                free_bytes,
            })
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
                let status = JobStatus::parse(&status).ok_or_else(|| StoreError::Corrupt {
                    id: String::new(),
                    problem: format!("unknown status {status:?}"),
                })?;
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
pub fn backup(data_dir: &Path, target: &Path) -> Result<u64, StoreError> {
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

fn parse_id(text: &str) -> Result<JobId, StoreError> {
    JobId::parse(text).ok_or_else(|| StoreError::Corrupt {
        id: text.to_owned(),
        problem: "not a UUID".to_owned(),
    })
}

/// Reads a row of [`COLUMNS`]; the outer error is SQLite's, the inner one a corrupt value.
fn read_row(row: &rusqlite::Row<'_>) -> rusqlite::Result<Result<JobRecord, StoreError>> {
    let id: String = row.get(0)?;
    let status: String = row.get(1)?;
    let record = (|| {
        Ok(JobRecord {
            id: parse_id(&id)?,
            status: JobStatus::parse(&status).ok_or_else(|| StoreError::Corrupt {
                id: id.clone(),
                problem: format!("unknown status {status:?}"),
            })?,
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
        })
    })();
    Ok(record)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: JobId) -> JobRecord {
        JobRecord {
            id,
            status: JobStatus::Queued,
            created_at: 1,
            started_at: None,
            finished_at: None,
            attempts: 0,
            cancel_requested: false,
            label: Some("north".to_owned()),
            client: String::new(),
            request: "{}".to_owned(),
            progress: None,
            result: None,
            error: None,
        }
    }

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
    }

    #[test]
    fn a_job_goes_through_claim_finish_and_survives_reopening() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            let id = JobId::new();
            store.insert(record(id), None).await.unwrap();
            let claimed = store.claim(id, "me".into(), 5, 10).await.unwrap().unwrap();
            assert_eq!((claimed.status, claimed.attempts), (JobStatus::Running, 1));
            assert!(
                store
                    .claim(id, "other".into(), 5, 10)
                    .await
                    .unwrap()
                    .is_none()
            );
            let finish = Finish {
                status: JobStatus::Succeeded,
                progress: None,
                result: Some("{\"plan\":1}".into()),
                error: None,
            };
            assert!(
                !store
                    .finish(id, "other".into(), 6, finish.clone())
                    .await
                    .unwrap()
            );
            assert!(store.finish(id, "me".into(), 6, finish).await.unwrap());
            store.close().await.unwrap();
            assert!(matches!(store.ping().await, Err(StoreError::Closed)));

            let store = Store::open(dir.path()).await.unwrap();
            let job = store.get(id).await.unwrap().unwrap();
            assert_eq!(job.status, JobStatus::Succeeded);
            assert_eq!(job.result.as_deref(), Some("{\"plan\":1}"));
            assert_eq!(job.finished_at, Some(6));
        });
    }

    #[test]
    fn recovery_requeues_orphans_and_gives_up_after_the_attempts() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            let (a, b, c) = (JobId::new(), JobId::new(), JobId::new());
            for id in [a, b, c] {
                store.insert(record(id), None).await.unwrap();
            }
            store.claim(a, "me".into(), 1, 2).await.unwrap();
            store.claim(b, "me".into(), 1, 2).await.unwrap();
            let recovery = store.recover(3, 1, "{}".into()).await.unwrap();
            assert_eq!(recovery.given_up, vec![a, b]);
            assert_eq!(recovery.queued, vec![(c, String::new())]);
            let recovery = store.recover(3, 3, "{}".into()).await.unwrap();
            assert_eq!(
                recovery,
                Recovery {
                    queued: vec![(c, String::new())],
                    ..Recovery::default()
                }
            );
        });
    }

    #[test]
    fn a_key_names_its_job_once_and_goes_with_it() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            let key = |digest: &str| IdempotencyKey {
                client: String::new(),
                key: "k1".to_owned(),
                body_sha256: digest.to_owned(),
            };
            let (a, b) = (JobId::new(), JobId::new());
            let first = store.insert(record(a), Some(key("d1"))).await;
            assert_eq!(first.unwrap(), Inserted::New);
            let again = store.insert(record(b), Some(key("d1"))).await;
            assert_eq!(
                again.unwrap(),
                Inserted::Existing {
                    id: a,
                    same_body: true
                }
            );
            let other = store.insert(record(b), Some(key("d2"))).await;
            assert_eq!(
                other.unwrap(),
                Inserted::Existing {
                    id: a,
                    same_body: false
                }
            );
            assert!(store.get(b).await.unwrap().is_none(), "no second job");

            // Only finished jobs older than the cutoff go, and their keys with them.
            assert_eq!(store.purge_finished(100).await.unwrap(), 0);
            store.cancel_queued(a, 50).await.unwrap();
            assert_eq!(store.purge_finished(50).await.unwrap(), 0);
            assert_eq!(store.purge_finished(51).await.unwrap(), 1);
            assert!(store.get(a).await.unwrap().is_none());
            let fresh = store.insert(record(b), Some(key("d2"))).await;
            assert_eq!(fresh.unwrap(), Inserted::New);
        });
    }

    #[test]
    fn list_pages_newest_first_and_filters_by_status() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            let ids: Vec<JobId> = (0..5).map(|_| JobId::new()).collect();
            for &id in &ids {
                store.insert(record(id), None).await.unwrap();
            }
            store.cancel_queued(ids[1], 9).await.unwrap();
            let page: Vec<JobId> = store
                .list(None, None, None, 2)
                .await
                .unwrap()
                .iter()
                .map(|j| j.id)
                .collect();
            assert_eq!(page, vec![ids[4], ids[3]]);
            let page: Vec<JobId> = store
                .list(None, None, Some(ids[3]), 10)
                .await
                .unwrap()
                .iter()
                .map(|j| j.id)
                .collect();
            assert_eq!(page, vec![ids[2], ids[1], ids[0]]);
            let cancelled = store
                .list(None, Some(JobStatus::Cancelled), None, 10)
                .await
                .unwrap();
            assert_eq!(cancelled.len(), 1);
            assert_eq!(cancelled[0].id, ids[1]);
            assert!(cancelled[0].cancel_requested);
        });
    }

    #[test]
    fn a_backup_is_a_checked_copy_and_a_damaged_store_is_refused_at_start() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            for _ in 0..200 {
                let mut job = record(JobId::new());
                job.request = "x".repeat(500);
                store.insert(job, None).await.unwrap();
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
            let copy = Store::open(restored.path()).await.unwrap();
            assert_eq!(copy.list(None, None, None, 500).await.unwrap().len(), 200);
            copy.close().await.unwrap();

            // Garbage over a page in the middle of the file.
            let db = dir.path().join("gaswarm.db");
            let mut bytes = std::fs::read(&db).unwrap();
            assert!(bytes.len() > 3 * 4096, "{}", bytes.len());
            bytes[2 * 4096..3 * 4096].fill(0xA5);
            std::fs::write(&db, bytes).unwrap();
            let err = Store::open(dir.path()).await.err().expect("refused");
            let text = err.to_string();
            assert!(
                text.contains("damaged") || text.contains("malformed"),
                "{text}"
            );
        });
    }

    #[test]
    fn a_client_lists_only_its_own_jobs() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let store = Store::open(dir.path()).await.unwrap();
            let mut ids = Vec::new();
            for client in ["alpha", "beta", "alpha"] {
                let id = JobId::new();
                let mut job = record(id);
                job.client = client.to_owned();
                store.insert(job, None).await.unwrap();
                ids.push(id);
            }
            let alpha = store
                .list(Some("alpha".to_owned()), None, None, 10)
                .await
                .unwrap();
            assert_eq!(
                alpha.iter().map(|j| j.id).collect::<Vec<_>>(),
                vec![ids[2], ids[0]]
            );
            assert!(alpha.iter().all(|j| j.client == "alpha"));
            assert_eq!(store.get(ids[1]).await.unwrap().unwrap().client, "beta");
            assert_eq!(store.list(None, None, None, 10).await.unwrap().len(), 3);
            let recovery = store.recover(5, 3, String::new()).await.unwrap();
            assert_eq!(recovery.queued[1], (ids[1], "beta".to_owned()));
        });
    }
}
