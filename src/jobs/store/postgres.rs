//! The PostgreSQL job store: one database shared by every replica of a deployment.
//!
//! A pool of connections (deadpool) over tokio-postgres, with TLS when the URL's `sslmode`
//! asks for it (see `tls`). Claims take the oldest queued row with
//! `FOR UPDATE SKIP LOCKED`, so two replicas claiming at once take two different jobs and
//! never wait on each other. The schema is versioned in `gaswarm_migrations` and migrated on
//! start under an advisory lock, so replicas starting together apply each step once.
//!
//! Every change another replica may wait for (a job queued, progress stored, a cancel asked,
//! a job ended) also sends `NOTIFY gaswarm_jobs`; one more connection per replica `LISTEN`s
//! and turns each notification into a tick of [`PgStore::changes`], which wakes the idle
//! dispatcher and the event streams at once. Notifications are a shortcut only: whoever
//! waits on them also polls, so a lost one (the listener reconnecting) costs a poll's delay.

use std::collections::HashMap;
use std::str::FromStr;
use std::time::Duration;

use deadpool_postgres::{GenericClient, Manager, ManagerConfig, Pool, RecyclingMethod, Runtime};
use futures_util::StreamExt;
use tokio::sync::watch;
use tokio_postgres::{AsyncMessage, Row};
use tokio_postgres_rustls::MakeRustlsConnect;

use super::tls::PgTls;
use tokio_util::sync::CancellationToken;

use super::{
    Admission, Beat, Claimed, DeliveryClaim, DeliveryOutcome, DeliveryState, DiskUsage, Finish,
    IdempotencyKey, Inserted, JobId, JobRecord, JobStatus, LeaseToken, Recovery, StoreError,
    WebhookRecord, parse_id, parse_status,
};

/// The schema, one entry per version. `id` sorts bytewise (`COLLATE "C"`): UUID v7 text
/// then sorts by creation whatever the database's locale.
const MIGRATIONS: [&str; 4] = [
    r#"
CREATE TABLE jobs (
    id               TEXT COLLATE "C" PRIMARY KEY,
    status           TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    created_at       BIGINT NOT NULL,
    started_at       BIGINT,
    finished_at      BIGINT,
    attempts         INTEGER NOT NULL DEFAULT 0,
    lease_owner      TEXT,
    lease_until      BIGINT,
    lease_token      BIGINT NOT NULL DEFAULT 0,
    cancel_requested BOOLEAN NOT NULL DEFAULT FALSE,
    label            TEXT,
    request          TEXT NOT NULL,
    progress         TEXT,
    result           TEXT,
    error            TEXT
);
CREATE INDEX jobs_status_id ON jobs (status, id);
CREATE INDEX jobs_finished_at ON jobs (finished_at) WHERE finished_at IS NOT NULL;
CREATE INDEX jobs_lease_until ON jobs (lease_until) WHERE status = 'running';
CREATE TABLE idempotency_keys (
    client       TEXT NOT NULL,
    key          TEXT NOT NULL,
    body_sha256  TEXT NOT NULL,
    job_id       TEXT COLLATE "C" NOT NULL,
    created_at   BIGINT NOT NULL,
    PRIMARY KEY (client, key)
);
CREATE INDEX idempotency_keys_job ON idempotency_keys (job_id);
"#,
    // The client that submitted a job (see the SQLite store's migration 4).
    r#"
ALTER TABLE jobs ADD COLUMN client TEXT NOT NULL DEFAULT '';
CREATE INDEX jobs_client_id ON jobs (client, id);
"#,
    // A suspect: running beside others on a replica that died, so it runs alone.
    r#"
ALTER TABLE jobs ADD COLUMN suspect BOOLEAN NOT NULL DEFAULT FALSE;
"#,
    // The webhook outbox (see the SQLite store's migration 6).
    r#"
CREATE TABLE webhooks (
    job_id          TEXT COLLATE "C" PRIMARY KEY,
    url             TEXT NOT NULL,
    state           TEXT NOT NULL CHECK (state IN ('waiting', 'pending', 'delivered', 'failed')),
    attempts        INTEGER NOT NULL DEFAULT 0,
    last_status     INTEGER,
    last_error      TEXT,
    ended_at        BIGINT,
    next_attempt_at BIGINT,
    delivered_at    BIGINT
);
CREATE INDEX webhooks_due ON webhooks (next_attempt_at) WHERE state = 'pending';
"#,
];

/// The columns of a webhook row, as [`read_webhook`] reads them.
const WEBHOOK_COLUMNS: &str = "url, state, attempts, last_status, last_error, ended_at, \
                               next_attempt_at, delivered_at";

/// Makes the webhook of job `$1`, if it has one, due at `$2`: its job just ended.
const WEBHOOK_DUE: &str = "UPDATE webhooks SET state = 'pending', ended_at = $2, \
                           next_attempt_at = $2 WHERE job_id = $1 AND state = 'waiting'";

/// The advisory lock migrations run under (any constant shared by every replica).
const MIGRATION_LOCK: i64 = 0x6761_7377_6172_6d00;
/// The advisory lock admissions within the store's queue bounds take turns under.
const ADMISSION_LOCK: i64 = 0x6761_7377_6172_6d01;
/// The advisory lock claims under a per-client running cap take turns under.
const CLAIM_LOCK: i64 = 0x6761_7377_6172_6d02;

/// The statements of the change channel, `gaswarm_jobs`.
const NOTIFY: &str = "NOTIFY gaswarm_jobs";
const LISTEN: &str = "LISTEN gaswarm_jobs";

/// Connections kept by one replica.
const POOL_SIZE: usize = 16;

/// How long a replica waits for a connection, or to open one.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

const COLUMNS: &str = "id, status, created_at, started_at, finished_at, attempts, \
                       cancel_requested, label, request, progress, result, error, client";
const SUMMARY_COLUMNS: &str = "id, status, created_at, started_at, finished_at, attempts, \
                               cancel_requested, label, '' AS request, progress, \
                               NULL::text AS result, NULL::text AS error, client";

/// A `postgres://` (or `postgresql://`) URL, parsed: the value of `--database-url`, with how
/// its connections use TLS (`sslmode`, `sslrootcert`). Its `Debug` hides the password.
#[derive(Clone, Debug)]
pub struct DatabaseUrl(pub(super) tokio_postgres::Config, pub(super) PgTls);

impl FromStr for DatabaseUrl {
    type Err = String;

    fn from_str(text: &str) -> Result<DatabaseUrl, String> {
        if !(text.starts_with("postgres://") || text.starts_with("postgresql://")) {
            return Err(
                "a database URL starts with postgres:// (PostgreSQL is the one \
                        shared store; leave it out for SQLite under --data-dir)"
                    .to_owned(),
            );
        }
        let (text, tls) = super::tls::split(text)?;
        let mut config = tokio_postgres::Config::from_str(&text)
            .map_err(|err| format!("not a PostgreSQL URL: {err}"))?;
        config.ssl_mode(tls.ssl_mode());
        if config.get_connect_timeout().is_none() {
            config.connect_timeout(CONNECT_TIMEOUT);
        }
        config.application_name("gaswarm");
        Ok(DatabaseUrl(config, tls))
    }
}

/// The PostgreSQL store. Cloning shares the pool.
#[derive(Clone)]
pub(crate) struct PgStore {
    pool: Pool,
    /// Ticks on every notification of another (or this) replica's change.
    changes: watch::Sender<u64>,
    /// Ends the listener on close.
    closed: CancellationToken,
}

impl PgStore {
    /// Connects and brings the schema up to date.
    pub(crate) async fn open(url: &DatabaseUrl) -> Result<PgStore, StoreError> {
        let tls = url.1.connector().map_err(StoreError::Pool)?;
        let manager = Manager::from_config(
            url.0.clone(),
            tls.clone(),
            ManagerConfig {
                recycling_method: RecyclingMethod::Fast,
            },
        );
        let pool = Pool::builder(manager)
            .max_size(POOL_SIZE)
            .runtime(Runtime::Tokio1)
            .wait_timeout(Some(CONNECT_TIMEOUT))
            .create_timeout(Some(CONNECT_TIMEOUT))
            .recycle_timeout(Some(CONNECT_TIMEOUT))
            .build()
            .map_err(|err| StoreError::Pool(err.to_string()))?;
        let store = PgStore {
            pool,
            changes: watch::Sender::new(0),
            closed: CancellationToken::new(),
        };
        store.migrate().await?;
        tokio::spawn(listen(
            url.0.clone(),
            tls,
            store.changes.clone(),
            store.closed.clone(),
        ));
        Ok(store)
    }

    /// Ticks whenever a replica changed a job (see the module's doc).
    pub(crate) fn changes(&self) -> watch::Receiver<u64> {
        self.changes.subscribe()
    }

    async fn client(&self) -> Result<deadpool_postgres::Object, StoreError> {
        self.pool.get().await.map_err(|err| match err {
            deadpool_postgres::PoolError::Closed => StoreError::Closed,
            deadpool_postgres::PoolError::Backend(err) => StoreError::Postgres(err),
            other => StoreError::Pool(other.to_string()),
        })
    }

    async fn migrate(&self) -> Result<(), StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
            .await?;
        tx.batch_execute(
            "CREATE TABLE IF NOT EXISTS gaswarm_migrations \
             (version INTEGER PRIMARY KEY, applied_at BIGINT NOT NULL)",
        )
        .await?;
        let found: i32 = tx
            .query_one(
                "SELECT COALESCE(MAX(version), 0) FROM gaswarm_migrations",
                &[],
            )
            .await?
            .get(0);
        if found > MIGRATIONS.len() as i32 {
            return Err(StoreError::NewerSchema {
                found: i64::from(found),
                known: MIGRATIONS.len(),
            });
        }
        let now = super::super::now_ms();
        for (idx, migration) in MIGRATIONS
            .iter()
            .enumerate()
            .skip(usize::try_from(found).unwrap_or(0))
        {
            tx.batch_execute(migration).await?;
            let version = i32::try_from(idx + 1).unwrap_or(i32::MAX);
            tx.execute(
                "INSERT INTO gaswarm_migrations (version, applied_at) VALUES ($1, $2)",
                &[&version, &now],
            )
            .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    pub(crate) async fn ping(&self) -> Result<(), StoreError> {
        self.client().await?.query_one("SELECT 1", &[]).await?;
        Ok(())
    }

    pub(crate) async fn insert(
        &self,
        job: JobRecord,
        key: Option<IdempotencyKey>,
        admission: Option<Admission>,
    ) -> Result<Inserted, StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        if let Some(key) = &key {
            // The key's row goes first: a second submission of the same key waits here on
            // the unique index until the first commits, then finds its job.
            let taken = tx
                .execute(
                    "INSERT INTO idempotency_keys (client, key, body_sha256, job_id, created_at) \
                     VALUES ($1, $2, $3, $4, $5) ON CONFLICT (client, key) DO NOTHING",
                    &[
                        &key.client,
                        &key.key,
                        &key.body_sha256,
                        &job.id.to_string(),
                        &job.created_at,
                    ],
                )
                .await?;
            if taken == 0 {
                let row = tx
                    .query_opt(
                        "SELECT job_id, body_sha256 FROM idempotency_keys \
                         WHERE client = $1 AND key = $2",
                        &[&key.client, &key.key],
                    )
                    .await?
                    .ok_or_else(|| StoreError::Corrupt {
                        id: String::new(),
                        problem: "an idempotency key went while it was being used".to_owned(),
                    })?;
                let id: String = row.try_get(0)?;
                let digest: String = row.try_get(1)?;
                return Ok(Inserted::Existing {
                    id: parse_id(&id)?,
                    same_body: digest == key.body_sha256,
                });
            }
        }
        if let Some(admission) = admission {
            // One admission at a time across replicas, so the count below stays true until
            // this job is in (a dropped transaction rolls the key back too).
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&ADMISSION_LOCK])
                .await?;
            let row = tx
                .query_one(
                    "SELECT COUNT(*), COUNT(*) FILTER (WHERE client = $1) FROM jobs \
                     WHERE status = 'queued'",
                    &[&job.client],
                )
                .await?;
            let (total, own): (i64, i64) = (row.try_get(0)?, row.try_get(1)?);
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
        if let Some(webhook) = &job.webhook {
            tx.execute(
                "INSERT INTO webhooks (job_id, url, state) VALUES ($1, $2, 'waiting')",
                &[&job.id.to_string(), &webhook.url],
            )
            .await?;
        }
        tx.execute(
            "INSERT INTO jobs (id, status, created_at, attempts, label, request, client) \
             VALUES ($1, $2, $3, $4, $5, $6, $7)",
            &[
                &job.id.to_string(),
                &job.status.as_str(),
                &job.created_at,
                &i32::try_from(job.attempts).unwrap_or(i32::MAX),
                &job.label,
                &job.request,
                &job.client,
            ],
        )
        .await?;
        notify(&tx).await?;
        tx.commit().await?;
        Ok(Inserted::New)
    }

    pub(crate) async fn find_key(
        &self,
        client: String,
        key: String,
    ) -> Result<Option<(JobId, String)>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt(
                "SELECT job_id, body_sha256 FROM idempotency_keys WHERE client = $1 AND key = $2",
                &[&client, &key],
            )
            .await?;
        row.map(|row| {
            let id: String = row.try_get(0)?;
            Ok((parse_id(&id)?, row.try_get(1)?))
        })
        .transpose()
    }

    pub(crate) async fn purge_finished(&self, before: i64) -> Result<usize, StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        tx.execute(
            "DELETE FROM idempotency_keys WHERE job_id IN \
             (SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < $1 \
              AND status IN ('succeeded', 'failed', 'cancelled'))",
            &[&before],
        )
        .await?;
        tx.execute(
            "DELETE FROM webhooks WHERE job_id IN \
             (SELECT id FROM jobs WHERE finished_at IS NOT NULL AND finished_at < $1 \
              AND status IN ('succeeded', 'failed', 'cancelled'))",
            &[&before],
        )
        .await?;
        let deleted = tx
            .execute(
                "DELETE FROM jobs WHERE finished_at IS NOT NULL AND finished_at < $1 \
                 AND status IN ('succeeded', 'failed', 'cancelled')",
                &[&before],
            )
            .await?;
        tx.commit().await?;
        Ok(usize::try_from(deleted).unwrap_or(usize::MAX))
    }

    pub(crate) async fn get(&self, id: JobId) -> Result<Option<JobRecord>, StoreError> {
        let sql = format!("SELECT {COLUMNS} FROM jobs WHERE id = $1");
        let client = self.client().await?;
        let row = client.query_opt(&sql, &[&id.to_string()]).await?;
        let Some(mut record) = row.as_ref().map(read_row).transpose()? else {
            return Ok(None);
        };
        let sql = format!("SELECT {WEBHOOK_COLUMNS} FROM webhooks WHERE job_id = $1");
        record.webhook = client
            .query_opt(&sql, &[&id.to_string()])
            .await?
            .map(|row| read_webhook(&id.to_string(), &row))
            .transpose()?;
        Ok(Some(record))
    }

    pub(crate) async fn list(
        &self,
        client: Option<String>,
        status: Option<JobStatus>,
        before: Option<JobId>,
        limit: u32,
    ) -> Result<Vec<JobRecord>, StoreError> {
        let sql = format!(
            "SELECT {SUMMARY_COLUMNS} FROM jobs \
             WHERE ($1::text IS NULL OR status = $1) AND ($2::text IS NULL OR id < $2) \
             AND ($4::text IS NULL OR client = $4) \
             ORDER BY id DESC LIMIT $3"
        );
        let rows = self
            .client()
            .await?
            .query(
                &sql,
                &[
                    &status.map(JobStatus::as_str),
                    &before.map(|id| id.to_string()),
                    &i64::from(limit),
                    &client,
                ],
            )
            .await?;
        // A row this code cannot read is left out of the page (and logged).
        Ok(rows
            .iter()
            .filter_map(|row| {
                read_row(row)
                    .inspect_err(|err| tracing::warn!(error = %err, "a job row left out of a list"))
                    .ok()
            })
            .collect())
    }

    pub(crate) async fn claim(
        &self,
        id: Option<JobId>,
        owner: String,
        now: i64,
        lease_until: i64,
        running_per_client: usize,
    ) -> Result<Option<Claimed>, StoreError> {
        let sql = format!(
            "UPDATE jobs SET status = 'running', attempts = attempts + 1, started_at = $2, \
             lease_owner = $3, lease_until = $4, lease_token = lease_token + 1 \
             WHERE id = (SELECT id FROM jobs WHERE status = 'queued' \
                         AND ($1::text IS NULL OR id = $1) \
                         AND ($5 = {NO_CAP} OR client NOT IN \
                              (SELECT client FROM jobs WHERE status = 'running' \
                               GROUP BY client HAVING COUNT(*) >= $5)) \
                         ORDER BY id LIMIT 1 FOR UPDATE SKIP LOCKED) \
             AND status = 'queued' RETURNING {COLUMNS}, lease_token, suspect",
            NO_CAP = i64::MAX
        );
        let cap = super::bound(running_per_client);
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        if cap != i64::MAX {
            // With a cap, claims take turns across replicas, so the running count read
            // here stays true until this claim commits.
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&CLAIM_LOCK])
                .await?;
        }
        let row = tx
            .query_opt(
                &sql,
                &[
                    &id.map(|id| id.to_string()),
                    &now,
                    &owner,
                    &lease_until,
                    &cap,
                ],
            )
            .await?;
        tx.commit().await?;
        row.map(|row| {
            Ok(Claimed {
                record: read_row(&row)?,
                token: LeaseToken(row.try_get(13)?),
                suspect: row.try_get(14)?,
            })
        })
        .transpose()
    }

    pub(crate) async fn heartbeat(
        &self,
        id: JobId,
        token: LeaseToken,
        lease_until: i64,
        progress: Option<String>,
    ) -> Result<Beat, StoreError> {
        let client = self.client().await?;
        let row = client
            .query_opt(
                "UPDATE jobs SET lease_until = $3, progress = COALESCE($4, progress) \
                 WHERE id = $1 AND lease_token = $2 AND status = 'running' \
                 RETURNING cancel_requested",
                &[&id.to_string(), &token.0, &lease_until, &progress],
            )
            .await?;
        if row.is_some() && progress.is_some() {
            notify(&client).await?;
        }
        Ok(match row {
            Some(row) => Beat::Renewed {
                cancel_requested: row.try_get(0)?,
            },
            None => Beat::Lost,
        })
    }

    pub(crate) async fn finish(
        &self,
        id: JobId,
        token: LeaseToken,
        now: i64,
        finish: Finish,
    ) -> Result<bool, StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        let changed = tx
            .execute(
                "UPDATE jobs SET status = $3, finished_at = $4, \
                 progress = COALESCE($5, progress), result = $6, error = $7, \
                 lease_owner = NULL, lease_until = NULL, \
                 cancel_requested = (cancel_requested OR $3 = 'cancelled') \
                 WHERE id = $1 AND lease_token = $2 AND status = 'running'",
                &[
                    &id.to_string(),
                    &token.0,
                    &finish.status.as_str(),
                    &now,
                    &finish.progress,
                    &finish.result,
                    &finish.error,
                ],
            )
            .await?;
        if changed == 1 {
            tx.execute(WEBHOOK_DUE, &[&id.to_string(), &now]).await?;
            notify(&tx).await?;
        }
        tx.commit().await?;
        Ok(changed == 1)
    }

    pub(crate) async fn requeue(&self, id: JobId, token: LeaseToken) -> Result<bool, StoreError> {
        let client = self.client().await?;
        let changed = client
            .execute(
                "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                 lease_until = NULL, attempts = GREATEST(attempts - 1, 0) \
                 WHERE id = $1 AND lease_token = $2 AND status = 'running'",
                &[&id.to_string(), &token.0],
            )
            .await?;
        if changed == 1 {
            notify(&client).await?;
        }
        Ok(changed == 1)
    }

    pub(crate) async fn cancel_queued(&self, id: JobId, now: i64) -> Result<bool, StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        let changed = tx
            .execute(
                "UPDATE jobs SET status = 'cancelled', finished_at = $2, cancel_requested = TRUE \
                 WHERE id = $1 AND status = 'queued'",
                &[&id.to_string(), &now],
            )
            .await?;
        if changed == 1 {
            tx.execute(WEBHOOK_DUE, &[&id.to_string(), &now]).await?;
            notify(&tx).await?;
        }
        tx.commit().await?;
        Ok(changed == 1)
    }

    pub(crate) async fn request_cancel(&self, id: JobId) -> Result<bool, StoreError> {
        let client = self.client().await?;
        let changed = client
            .execute(
                "UPDATE jobs SET cancel_requested = TRUE WHERE id = $1 AND status = 'running'",
                &[&id.to_string()],
            )
            .await?;
        if changed == 1 {
            notify(&client).await?;
        }
        Ok(changed == 1)
    }

    /// Expired leases only: their replica died or hung. The rows are locked before they are
    /// judged, so replicas recovering at once change each row once. "Running alone" is per
    /// lease owner: a replica that died running one job is charged for it; one that died
    /// running several gives each its attempt back and makes it a suspect.
    pub(crate) async fn recover(
        &self,
        now: i64,
        max_attempts: u32,
        give_up_error: String,
        settle_ms: i64,
    ) -> Result<Recovery, StoreError> {
        let mut client = self.client().await?;
        let tx = client.transaction().await?;
        // Every running row of each owner with an expired lease, locked in one order (so
        // replicas recovering at once wait on each other rather than deadlock); a row another
        // replica changed meanwhile is read again and left out once it is no longer running.
        let rows = tx
            .query(
                "SELECT id, attempts, lease_owner, lease_until FROM jobs \
                 WHERE status = 'running' AND lease_owner IN \
                   (SELECT lease_owner FROM jobs WHERE status = 'running' AND lease_until < $1) \
                 ORDER BY id FOR UPDATE",
                &[&now],
            )
            .await?;
        let mut owners: HashMap<String, Vec<(JobId, i32, i64)>> = HashMap::new();
        for row in &rows {
            let id = parse_id(&row.try_get::<_, String>(0)?)?;
            let owner: Option<String> = row.try_get(2)?;
            owners.entry(owner.unwrap_or_default()).or_default().push((
                id,
                row.try_get(1)?,
                row.try_get::<_, Option<i64>>(3)?.unwrap_or(i64::MIN),
            ));
        }
        let max_attempts = i32::try_from(max_attempts).unwrap_or(i32::MAX);
        let mut recovery = Recovery::default();
        let (mut charged, mut refunded) = (Vec::new(), Vec::new());
        for jobs in owners.values() {
            let expired: Vec<&(JobId, i32, i64)> =
                jobs.iter().filter(|(_, _, until)| *until < now).collect();
            let first_expired = expired.iter().map(|(_, _, until)| *until).min();
            let settling = expired.len() < jobs.len()
                && first_expired.is_some_and(|until| until >= now.saturating_sub(settle_ms));
            if expired.is_empty() || settling {
                // Its other leases are alive or may still be expiring: wait, so the jobs
                // of one dead replica are judged together.
                continue;
            }
            if jobs.len() == 1 {
                let (id, attempts, _) = jobs[0];
                if attempts >= max_attempts {
                    recovery.given_up.push(id);
                } else {
                    charged.push(id.to_string());
                }
            } else {
                refunded.extend(expired.iter().map(|(id, _, _)| *id));
            }
        }
        if !recovery.given_up.is_empty() {
            let ids: Vec<String> = recovery.given_up.iter().map(JobId::to_string).collect();
            tx.execute(
                "UPDATE jobs SET status = 'failed', finished_at = $1, error = $2, \
                 lease_owner = NULL, lease_until = NULL WHERE id = ANY($3)",
                &[&now, &give_up_error, &ids],
            )
            .await?;
            for id in &ids {
                tx.execute(WEBHOOK_DUE, &[id, &now]).await?;
            }
        }
        // A job its replica ran alone stays a suspect too: it runs alone again.
        for (ids, refund) in [
            (charged, false),
            (refunded.iter().map(JobId::to_string).collect(), true),
        ] {
            if ids.is_empty() {
                continue;
            }
            let requeued = tx
                .query(
                    "UPDATE jobs SET status = 'queued', started_at = NULL, lease_owner = NULL, \
                     lease_until = NULL, suspect = TRUE, \
                     attempts = CASE WHEN $2 THEN GREATEST(attempts - 1, 0) ELSE attempts END \
                     WHERE id = ANY($1) RETURNING id",
                    &[&ids, &refund],
                )
                .await?;
            for row in &requeued {
                recovery
                    .requeued
                    .push(parse_id(&row.try_get::<_, String>(0)?)?);
            }
        }
        if !recovery.requeued.is_empty() || !recovery.given_up.is_empty() {
            notify(&tx).await?;
        }
        tx.commit().await?;
        refunded.sort();
        recovery.refunded = refunded;
        recovery.requeued.sort();
        recovery.given_up.sort();
        Ok(recovery)
    }

    /// Claims the oldest due webhook for one attempt; `SKIP LOCKED`, so replicas claiming
    /// at once take different rows.
    pub(crate) async fn claim_delivery(
        &self,
        now: i64,
        claim_until: i64,
    ) -> Result<Option<DeliveryClaim>, StoreError> {
        let row = self
            .client()
            .await?
            .query_opt(
                "UPDATE webhooks SET attempts = attempts + 1, next_attempt_at = $2 \
                 WHERE job_id = (SELECT job_id FROM webhooks WHERE state = 'pending' \
                                 AND next_attempt_at <= $1 \
                                 ORDER BY next_attempt_at, job_id LIMIT 1 FOR UPDATE SKIP LOCKED) \
                 AND state = 'pending' RETURNING job_id, url, attempts, ended_at",
                &[&now, &claim_until],
            )
            .await?;
        row.map(|row| {
            let id: String = row.try_get(0)?;
            Ok(DeliveryClaim {
                job_id: parse_id(&id)?,
                url: row.try_get(1)?,
                attempt: u32::try_from(row.try_get::<_, i32>(2)?).unwrap_or(0),
                ended_at: row.try_get::<_, Option<i64>>(3)?.unwrap_or(now),
            })
        })
        .transpose()
    }

    /// Records an attempt's outcome, if its claim is still the latest.
    pub(crate) async fn record_delivery(
        &self,
        id: JobId,
        attempt: u32,
        outcome: DeliveryOutcome,
    ) -> Result<bool, StoreError> {
        let changed = self
            .client()
            .await?
            .execute(
                "UPDATE webhooks SET state = $3, last_status = $4, last_error = $5, \
                 next_attempt_at = $6, \
                 delivered_at = CASE WHEN $3 = 'delivered' THEN $7 ELSE delivered_at END \
                 WHERE job_id = $1 AND attempts = $2 AND state = 'pending'",
                &[
                    &id.to_string(),
                    &i32::try_from(attempt).unwrap_or(i32::MAX),
                    &outcome.state.as_str(),
                    &outcome.status.map(i32::from),
                    &outcome.error,
                    &outcome.next_attempt_at,
                    &outcome.at,
                ],
            )
            .await?;
        Ok(changed == 1)
    }

    /// The database's size; its free disk is the database server's to watch.
    pub(crate) async fn disk_usage(&self) -> Result<DiskUsage, StoreError> {
        let row = self
            .client()
            .await?
            .query_one("SELECT pg_database_size(current_database())", &[])
            .await?;
        Ok(DiskUsage {
            store_bytes: u64::try_from(row.try_get::<_, i64>(0)?).unwrap_or(0),
            free_bytes: None,
        })
    }

    pub(crate) async fn counts(&self) -> Result<Vec<(JobStatus, u64)>, StoreError> {
        let rows = self
            .client()
            .await?
            .query("SELECT status, COUNT(*) FROM jobs GROUP BY status", &[])
            .await?;
        rows.iter()
            .map(|row| {
                let status: String = row.try_get(0)?;
                let count: i64 = row.try_get(1)?;
                Ok((
                    parse_status("", &status)?,
                    u64::try_from(count).unwrap_or(0),
                ))
            })
            .collect()
    }

    pub(crate) async fn close(&self) -> Result<(), StoreError> {
        self.closed.cancel();
        self.pool.close();
        Ok(())
    }
}

/// Tells the listening replicas that a job changed (sent when the transaction commits).
async fn notify(client: &impl GenericClient) -> Result<(), StoreError> {
    client.execute(NOTIFY, &[]).await?;
    Ok(())
}

/// The listener: one connection that `LISTEN`s on `gaswarm_jobs` and ticks `changes` on every
/// notification, connecting again (after a second) whenever the connection is lost, until
/// `closed`. Each (re)connection ticks too, since notifications may have been missed.
async fn listen(
    config: tokio_postgres::Config,
    tls: MakeRustlsConnect,
    changes: watch::Sender<u64>,
    closed: CancellationToken,
) {
    loop {
        let listened = async {
            let (client, mut connection) = config.connect(tls.clone()).await?;
            // The connection yields the notifications; it must be polled for the client's
            // LISTEN to go through, so both run together.
            let mut messages = futures_util::stream::poll_fn(move |cx| connection.poll_message(cx));
            let subscribe = client.batch_execute(LISTEN);
            tokio::pin!(subscribe);
            let mut subscribed = false;
            loop {
                tokio::select! {
                    done = &mut subscribe, if !subscribed => {
                        done?;
                        subscribed = true;
                        changes.send_modify(|tick| *tick += 1);
                    }
                    message = messages.next() => match message {
                        Some(Ok(AsyncMessage::Notification(_))) => {
                            changes.send_modify(|tick| *tick += 1);
                        }
                        Some(Ok(_)) => {}
                        Some(Err(err)) => return Err::<(), tokio_postgres::Error>(err),
                        None => return Ok(()),
                    },
                }
            }
        };
        tokio::select! {
            ended = listened => {
                if let Err(err) = ended {
                    tracing::debug!(error = %err, "the store's listener lost its connection");
                }
            }
            () = closed.cancelled() => return,
        }
        tokio::select! {
            () = tokio::time::sleep(Duration::from_secs(1)) => {}
            () = closed.cancelled() => return,
        }
    }
}

/// Reads a row of [`COLUMNS`].
fn read_row(row: &Row) -> Result<JobRecord, StoreError> {
    let id: String = row.try_get(0)?;
    let status: String = row.try_get(1)?;
    Ok(JobRecord {
        id: parse_id(&id)?,
        status: parse_status(&id, &status)?,
        created_at: row.try_get(2)?,
        started_at: row.try_get(3)?,
        finished_at: row.try_get(4)?,
        attempts: u32::try_from(row.try_get::<_, i32>(5)?).unwrap_or(0),
        cancel_requested: row.try_get(6)?,
        label: row.try_get(7)?,
        request: row.try_get(8)?,
        progress: row.try_get(9)?,
        result: row.try_get(10)?,
        error: row.try_get(11)?,
        client: row.try_get(12)?,
        webhook: None,
    })
}

/// Reads a row of [`WEBHOOK_COLUMNS`] of job `id`.
fn read_webhook(id: &str, row: &Row) -> Result<WebhookRecord, StoreError> {
    let state: String = row.try_get(1)?;
    let last_status: Option<i32> = row.try_get(3)?;
    Ok(WebhookRecord {
        url: row.try_get(0)?,
        state: DeliveryState::parse(id, &state)?,
        attempts: u32::try_from(row.try_get::<_, i32>(2)?).unwrap_or(0),
        last_status: last_status.and_then(|code| u16::try_from(code).ok()),
        last_error: row.try_get(4)?,
        ended_at: row.try_get(5)?,
        next_attempt_at: row.try_get(6)?,
        delivered_at: row.try_get(7)?,
    })
}
