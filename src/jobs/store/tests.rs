//! The conformance suite: every case runs against both stores, SQLite in a temp dir and
//! PostgreSQL in a fresh database of the server `GASWARM_TEST_DATABASE_URL` names
//! (`scripts/test-all.sh` starts a throwaway one). Without that server the PostgreSQL cases
//! fail: they never skip.

use std::str::FromStr;

use super::*;

/// Where a case's store lives, so it can be opened again.
enum Backend {
    Sqlite(tempfile::TempDir),
    Postgres(Box<DatabaseUrl>),
}

impl Backend {
    fn sqlite() -> Backend {
        Backend::Sqlite(tempfile::tempdir().expect("a temp dir"))
    }

    /// A fresh database on the test server.
    async fn postgres() -> Backend {
        let url = std::env::var("GASWARM_TEST_DATABASE_URL").expect(
            "GASWARM_TEST_DATABASE_URL names the PostgreSQL server of the tests \
             (scripts/test-all.sh starts a throwaway one)",
        );
        let url = DatabaseUrl::from_str(&url).expect("GASWARM_TEST_DATABASE_URL parses");
        let (client, connection) = url
            .0
            .connect(tokio_postgres::NoTls)
            .await
            .expect("the test PostgreSQL server answers");
        tokio::spawn(connection);
        let name = format!("gaswarm_{}", uuid::Uuid::now_v7().simple());
        client
            .batch_execute(&format!("CREATE DATABASE {name}"))
            .await
            .expect("a test database");
        let mut config = url.0.clone();
        config.dbname(&name);
        Backend::Postgres(Box::new(DatabaseUrl(config, url.1.clone())))
    }

    async fn open(&self) -> Store {
        match self {
            Backend::Sqlite(dir) => Store::open(dir.path(), None).await,
            Backend::Postgres(url) => Store::open(Path::new("unused"), Some(url)).await,
        }
        .expect("the store opens")
    }
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// One case, run on both stores: `case_name::sqlite` and `case_name::postgres`.
macro_rules! conformance {
    ($case:ident) => {
        mod $case {
            #[test]
            fn sqlite() {
                super::runtime().block_on(super::$case(super::Backend::sqlite()));
            }

            #[test]
            fn postgres() {
                super::runtime().block_on(async {
                    let backend = super::Backend::postgres().await;
                    super::$case(backend).await
                });
            }
        }
    };
}

/// A queued job of the default client, for the tests of each store too.
pub(super) fn record(id: JobId) -> JobRecord {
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
        webhook: None,
    }
}

fn succeeded() -> Finish {
    Finish {
        status: JobStatus::Succeeded,
        progress: Some(r#"{"generation":9}"#.to_owned()),
        result: Some(r#"{"plan":1}"#.to_owned()),
        error: None,
    }
}

/// Ids in creation order (UUID v7 within one millisecond still sort by creation).
fn ids(n: usize) -> Vec<JobId> {
    (0..n).map(|_| JobId::new()).collect()
}

conformance!(a_job_goes_through_claim_heartbeat_finish_and_survives_reopening);
async fn a_job_goes_through_claim_heartbeat_finish_and_survives_reopening(backend: Backend) {
    let store = backend.open().await;
    store.ping().await.unwrap();
    let id = JobId::new();
    assert_eq!(store.insert(record(id), None).await.unwrap(), Inserted::New);
    let claimed = store.claim(id, "me".into(), 5, 10).await.unwrap().unwrap();
    assert_eq!(
        (claimed.record.status, claimed.record.attempts),
        (JobStatus::Running, 1)
    );
    assert_eq!(claimed.record.started_at, Some(5));
    assert!(
        store
            .claim(id, "other".into(), 5, 10)
            .await
            .unwrap()
            .is_none()
    );
    let token = claimed.token;
    let stale = LeaseToken(token.0 - 1);

    let beat = store
        .heartbeat(id, token, 20, Some(r#"{"generation":3}"#.into()))
        .await
        .unwrap();
    assert_eq!(
        beat,
        Beat::Renewed {
            cancel_requested: false
        }
    );
    let running = store.get(id).await.unwrap().unwrap();
    assert_eq!(running.progress.as_deref(), Some(r#"{"generation":3}"#));
    // A heartbeat without new progress keeps the stored one.
    store.heartbeat(id, token, 21, None).await.unwrap();
    let running = store.get(id).await.unwrap().unwrap();
    assert_eq!(running.progress.as_deref(), Some(r#"{"generation":3}"#));
    assert_eq!(
        store.heartbeat(id, stale, 20, None).await.unwrap(),
        Beat::Lost
    );

    assert!(!store.finish(id, stale, 6, succeeded()).await.unwrap());
    assert!(store.finish(id, token, 6, succeeded()).await.unwrap());
    assert!(
        !store.finish(id, token, 7, succeeded()).await.unwrap(),
        "a job ends once"
    );
    assert_eq!(
        store.heartbeat(id, token, 30, None).await.unwrap(),
        Beat::Lost
    );
    store.close().await.unwrap();
    assert!(matches!(store.ping().await, Err(StoreError::Closed)));

    let store = backend.open().await;
    let job = store.get(id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Succeeded);
    assert_eq!(job.result.as_deref(), Some(r#"{"plan":1}"#));
    assert_eq!(job.progress.as_deref(), Some(r#"{"generation":9}"#));
    assert_eq!(job.finished_at, Some(6));
    assert_eq!(
        store.counts().await.unwrap(),
        vec![(JobStatus::Succeeded, 1)]
    );
}

conformance!(claim_next_takes_the_oldest_queued_job_once);
async fn claim_next_takes_the_oldest_queued_job_once(backend: Backend) {
    let store = backend.open().await;
    assert!(store.claim_next("me".into(), 1, 2).await.unwrap().is_none());
    let ids = ids(3);
    for &id in &ids {
        store.insert(record(id), None).await.unwrap();
    }
    store.cancel_queued(ids[0], 1).await.unwrap();
    let first = store.claim_next("a".into(), 1, 2).await.unwrap().unwrap();
    let second = store.claim_next("b".into(), 1, 2).await.unwrap().unwrap();
    assert_eq!((first.record.id, second.record.id), (ids[1], ids[2]));
    assert!(store.claim_next("c".into(), 1, 2).await.unwrap().is_none());
}

conformance!(claims_racing_on_one_store_take_each_job_once);
async fn claims_racing_on_one_store_take_each_job_once(backend: Backend) {
    let store = backend.open().await;
    let ids = ids(12);
    for &id in &ids {
        store.insert(record(id), None).await.unwrap();
    }
    let claimers: Vec<_> = (0..4)
        .map(|n| {
            let store = store.clone();
            tokio::spawn(async move {
                let mut taken = Vec::new();
                while let Some(claimed) = store.claim_next(format!("r{n}"), 1, 2).await.unwrap() {
                    taken.push(claimed.record.id);
                }
                taken
            })
        })
        .collect();
    let mut taken = Vec::new();
    for claimer in claimers {
        taken.extend(claimer.await.unwrap());
    }
    taken.sort();
    assert_eq!(taken, ids);
}

conformance!(an_expired_lease_is_recovered_and_its_old_claim_changes_nothing);
async fn an_expired_lease_is_recovered_and_its_old_claim_changes_nothing(backend: Backend) {
    let store = backend.open().await;
    let (a, b, c) = (JobId::new(), JobId::new(), JobId::new());
    for id in [a, b, c] {
        store.insert(record(id), None).await.unwrap();
    }
    // a: one attempt, lease gone by 100; b: its second attempt, lease gone too; each ran
    // alone on its replica (SQLite: recovered one at a time, as after two crashes).
    let old_a = store
        .claim(a, "dead-a".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    let recovery = store
        .recover(100, 1, r#"{"gone":1}"#.into(), 0)
        .await
        .unwrap();
    assert_eq!(recovery.given_up, vec![a], "it used its one attempt alone");
    let first_b = store
        .claim(b, "dead-b".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    assert!(store.requeue(b, first_b.token).await.unwrap());
    assert_eq!(
        store.get(b).await.unwrap().unwrap().attempts,
        0,
        "a requeue does not count"
    );
    store
        .claim(b, "dead-b".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    let recovery = store
        .recover(100, 1, r#"{"gone":1}"#.into(), 0)
        .await
        .unwrap();
    assert_eq!(recovery.given_up, vec![b], "it used its one attempt alone");
    assert_eq!(
        store.get(a).await.unwrap().unwrap().error.as_deref(),
        Some(r#"{"gone":1}"#)
    );

    let d = JobId::new();
    store.insert(record(d), None).await.unwrap();
    let old = store.claim(d, "dead".into(), 1, 50).await.unwrap().unwrap();
    let recovery = store.recover(100, 3, "{}".into(), 0).await.unwrap();
    assert_eq!(recovery.requeued, vec![d]);
    assert!(recovery.given_up.is_empty());
    let new = store
        .claim(d, "alive".into(), 101, 200)
        .await
        .unwrap()
        .unwrap();
    assert!(new.token.0 > old.token.0, "every claim raises the token");
    assert_eq!(new.record.attempts, 2);
    assert_eq!(
        store.heartbeat(d, old.token, 300, None).await.unwrap(),
        Beat::Lost
    );
    assert!(!store.requeue(d, old.token).await.unwrap());
    assert!(!store.finish(d, old.token, 150, succeeded()).await.unwrap());
    assert!(store.finish(d, new.token, 150, succeeded()).await.unwrap());
    assert!(
        !store
            .finish(a, old_a.token, 150, succeeded())
            .await
            .unwrap()
    );
    let queued: Vec<JobId> = store
        .list(None, Some(JobStatus::Queued), None, 10)
        .await
        .unwrap()
        .iter()
        .map(|job| job.id)
        .collect();
    assert_eq!(queued, vec![c]);
}

conformance!(a_death_beside_others_refunds_them_and_a_suspect_alone_is_charged);
async fn a_death_beside_others_refunds_them_and_a_suspect_alone_is_charged(backend: Backend) {
    let store = backend.open().await;
    let (a, b, c) = (JobId::new(), JobId::new(), JobId::new());
    for id in [a, b, c] {
        store.insert(record(id), None).await.unwrap();
    }
    // a and b run together on one process, which dies: one of them may have killed it,
    // neither is known to have. Even with one attempt allowed, both get theirs back.
    for id in [a, b] {
        let claimed = store
            .claim(id, "gone".into(), 1, 50)
            .await
            .unwrap()
            .unwrap();
        assert!(!claimed.suspect);
        assert_eq!(claimed.record.attempts, 1);
    }
    let recovery = store.recover(100, 1, "{}".into(), 0).await.unwrap();
    assert_eq!(recovery.refunded, vec![a, b]);
    assert_eq!(recovery.requeued, vec![a, b]);
    assert!(recovery.given_up.is_empty());
    for id in [a, b] {
        let job = store.get(id).await.unwrap().unwrap();
        assert_eq!((job.status, job.attempts), (JobStatus::Queued, 0));
    }
    // Each is a suspect now and comes back marked so; c was not running and is not.
    let again = store
        .claim(a, "next".into(), 101, 150)
        .await
        .unwrap()
        .unwrap();
    assert!(again.suspect);
    assert_eq!(again.record.attempts, 1);
    // a ran alone (a suspect does) when the next process died: it is charged, b is not.
    let recovery = store
        .recover(200, 1, r#"{"alone":1}"#.into(), 0)
        .await
        .unwrap();
    assert_eq!(recovery.given_up, vec![a]);
    assert!(recovery.refunded.is_empty());
    let job = store.get(a).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Failed);
    assert_eq!(job.error.as_deref(), Some(r#"{"alone":1}"#));
    let b_claim = store
        .claim(b, "next".into(), 201, 250)
        .await
        .unwrap()
        .unwrap();
    assert!(b_claim.suspect);
    assert!(
        store
            .finish(b, b_claim.token, 210, succeeded())
            .await
            .unwrap()
    );
    let c_claim = store
        .claim(c, "next".into(), 211, 260)
        .await
        .unwrap()
        .unwrap();
    assert!(!c_claim.suspect);
    // The mark outlives a reopening (SQLite) and other connections (PostgreSQL).
    drop(store);
    let store = backend.open().await;
    assert_eq!(
        store.get(b).await.unwrap().unwrap().status,
        JobStatus::Succeeded
    );
}

conformance!(a_cancel_reaches_the_heartbeat_of_a_running_job);
async fn a_cancel_reaches_the_heartbeat_of_a_running_job(backend: Backend) {
    let store = backend.open().await;
    let (queued, running) = (JobId::new(), JobId::new());
    store.insert(record(queued), None).await.unwrap();
    store.insert(record(running), None).await.unwrap();
    let claimed = store
        .claim(running, "me".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    assert!(!store.request_cancel(queued).await.unwrap(), "not running");
    assert!(store.cancel_queued(queued, 2).await.unwrap());
    assert!(!store.cancel_queued(queued, 3).await.unwrap(), "once");
    assert!(
        !store.cancel_queued(running, 3).await.unwrap(),
        "not queued"
    );
    assert!(store.request_cancel(running).await.unwrap());
    assert_eq!(
        store
            .heartbeat(running, claimed.token, 60, None)
            .await
            .unwrap(),
        Beat::Renewed {
            cancel_requested: true
        }
    );
    let cancelled = Finish {
        status: JobStatus::Cancelled,
        ..succeeded()
    };
    assert!(
        store
            .finish(running, claimed.token, 4, cancelled)
            .await
            .unwrap()
    );
    let job = store.get(queued).await.unwrap().unwrap();
    assert_eq!(
        (job.status, job.cancel_requested, job.finished_at),
        (JobStatus::Cancelled, true, Some(2))
    );
}

conformance!(a_key_names_its_job_once_and_goes_with_it);
async fn a_key_names_its_job_once_and_goes_with_it(backend: Backend) {
    let store = backend.open().await;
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
    assert_eq!(
        store.find_key(String::new(), "k1".into()).await.unwrap(),
        Some((a, "d1".to_owned()))
    );
    assert_eq!(
        store.find_key("other".into(), "k1".into()).await.unwrap(),
        None
    );

    // Only finished jobs older than the cutoff go, and their keys with them.
    assert_eq!(store.purge_finished(100).await.unwrap(), 0);
    store.cancel_queued(a, 50).await.unwrap();
    assert_eq!(store.purge_finished(50).await.unwrap(), 0);
    assert_eq!(store.purge_finished(51).await.unwrap(), 1);
    assert_eq!(store.purge_finished(51).await.unwrap(), 0, "idempotent");
    assert!(store.get(a).await.unwrap().is_none());
    let fresh = store.insert(record(b), Some(key("d2"))).await;
    assert_eq!(fresh.unwrap(), Inserted::New);
}

conformance!(one_key_sent_at_once_many_times_makes_one_job);
async fn one_key_sent_at_once_many_times_makes_one_job(backend: Backend) {
    let store = backend.open().await;
    let inserts: Vec<_> = (0..8)
        .map(|_| {
            let store = store.clone();
            tokio::spawn(async move {
                let key = IdempotencyKey {
                    client: "c".to_owned(),
                    key: "same".to_owned(),
                    body_sha256: "d".to_owned(),
                };
                store.insert(record(JobId::new()), Some(key)).await.unwrap()
            })
        })
        .collect();
    let mut new = 0;
    for insert in inserts {
        if insert.await.unwrap() == Inserted::New {
            new += 1;
        }
    }
    assert_eq!(new, 1);
    assert_eq!(store.list(None, None, None, 100).await.unwrap().len(), 1);
}

conformance!(list_pages_newest_first_and_filters_by_status);
async fn list_pages_newest_first_and_filters_by_status(backend: Backend) {
    let store = backend.open().await;
    let ids = ids(5);
    for &id in &ids {
        store.insert(record(id), None).await.unwrap();
    }
    store.cancel_queued(ids[1], 9).await.unwrap();
    let page = |jobs: Vec<JobRecord>| jobs.iter().map(|j| j.id).collect::<Vec<_>>();
    assert_eq!(
        page(store.list(None, None, None, 2).await.unwrap()),
        vec![ids[4], ids[3]]
    );
    assert_eq!(
        page(store.list(None, None, Some(ids[3]), 10).await.unwrap()),
        vec![ids[2], ids[1], ids[0]]
    );
    let cancelled = store
        .list(None, Some(JobStatus::Cancelled), None, 10)
        .await
        .unwrap();
    assert_eq!(page(cancelled.clone()), vec![ids[1]]);
    assert!(cancelled[0].cancel_requested);
    assert_eq!(cancelled[0].request, "", "list rows skip the request");
    assert_eq!(cancelled[0].label.as_deref(), Some("north"));
}

conformance!(a_client_lists_only_its_own_jobs);
async fn a_client_lists_only_its_own_jobs(backend: Backend) {
    let store = backend.open().await;
    let ids = ids(3);
    for (&id, client) in ids.iter().zip(["alpha", "beta", "alpha"]) {
        let mut job = record(id);
        job.client = client.to_owned();
        store.insert(job, None).await.unwrap();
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
    let claimed = store
        .claim(ids[1], "me".into(), 1, 2)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(claimed.record.client, "beta");
    assert_eq!(store.list(None, None, None, 10).await.unwrap().len(), 3);
    let usage = store.disk_usage().await.unwrap();
    assert!(usage.store_bytes > 0, "{usage:?}");
}

/// SQLite's recovery on start: its one process is gone, so every `running` row is an
/// orphan, whatever its lease says; the queue comes back oldest first.
#[test]
fn sqlite_recovery_on_start_takes_every_running_job() {
    runtime().block_on(async {
        let backend = Backend::sqlite();
        let store = backend.open().await;
        let (a, b, c) = (JobId::new(), JobId::new(), JobId::new());
        for id in [a, b, c] {
            store.insert(record(id), None).await.unwrap();
        }
        store.claim(a, "me".into(), 1, i64::MAX).await.unwrap();
        store.claim(b, "me".into(), 1, i64::MAX).await.unwrap();
        // Two were running: both get their attempt back, as suspects.
        let recovery = store.recover(3, 1, "{}".into(), 0).await.unwrap();
        assert!(recovery.given_up.is_empty());
        assert_eq!(recovery.refunded, vec![a, b]);
        assert_eq!(
            recovery.queued,
            vec![(a, String::new()), (b, String::new()), (c, String::new())]
        );
        assert_eq!(recovery.suspects, vec![a, b]);
        // One running alone, its lease still valid: charged, and given up at one attempt.
        store.claim(c, "me".into(), 4, i64::MAX).await.unwrap();
        let recovery = store.recover(5, 1, "{}".into(), 0).await.unwrap();
        assert_eq!(recovery.given_up, vec![c]);
        assert_eq!(
            recovery,
            Recovery {
                given_up: vec![c],
                queued: vec![(a, String::new()), (b, String::new())],
                suspects: vec![a, b],
                ..Recovery::default()
            }
        );
    });
}

/// PostgreSQL's recovery runs while other replicas work: a live lease is theirs.
#[test]
fn postgres_recovery_leaves_live_leases_alone_and_refuses_a_newer_schema() {
    runtime().block_on(async {
        let backend = Backend::postgres().await;
        let store = backend.open().await;
        let id = JobId::new();
        store.insert(record(id), None).await.unwrap();
        store.claim(id, "alive".into(), 1, 1_000).await.unwrap();
        let recovery = store.recover(999, 1, "{}".into(), 0).await.unwrap();
        assert_eq!(recovery, Recovery::default());
        assert_eq!(
            store.get(id).await.unwrap().unwrap().status,
            JobStatus::Running
        );
        // A replica's jobs are judged together: while one lease of the owner lives and the
        // other expired less than `settle_ms` ago, neither is touched; later the expired one
        // is refunded (it ran beside the other) and the live one left running.
        let (d, e) = (JobId::new(), JobId::new());
        for job in [d, e] {
            store.insert(record(job), None).await.unwrap();
        }
        store.claim(d, "half".into(), 1, 250).await.unwrap();
        store.claim(e, "half".into(), 1, 10_000).await.unwrap();
        let recovery = store.recover(300, 3, "{}".into(), 1_000).await.unwrap();
        assert_eq!(recovery, Recovery::default());
        // By then the first job's lease (its replica ran it alone) has expired too: charged.
        let recovery = store.recover(1_300, 3, "{}".into(), 1_000).await.unwrap();
        assert_eq!(recovery.refunded, vec![d]);
        assert_eq!(recovery.requeued, vec![id, d]);
        assert_eq!(store.get(id).await.unwrap().unwrap().attempts, 1);
        assert_eq!(store.get(d).await.unwrap().unwrap().attempts, 0);
        assert_eq!(
            store.get(e).await.unwrap().unwrap().status,
            JobStatus::Running
        );
        // Two replicas starting at once migrate once (the advisory lock).
        let (one, two) = tokio::join!(backend.open(), backend.open());
        one.ping().await.unwrap();
        two.ping().await.unwrap();

        let Backend::Postgres(url) = &backend else {
            unreachable!()
        };
        let (client, connection) = url.0.connect(tokio_postgres::NoTls).await.unwrap();
        tokio::spawn(connection);
        client
            .batch_execute("INSERT INTO gaswarm_migrations VALUES (99, 0)")
            .await
            .unwrap();
        let refused = Store::open(Path::new("unused"), Some(url)).await;
        assert!(
            matches!(refused, Err(StoreError::NewerSchema { found: 99, .. })),
            "{:?}",
            refused.err()
        );
    });
}

/// A queued job with a webhook to `url`.
fn hooked(id: JobId) -> JobRecord {
    JobRecord {
        webhook: Some(WebhookRecord::waiting(format!(
            "https://hooks.example.org/{id}"
        ))),
        ..record(id)
    }
}

fn webhook_of(job: &JobRecord) -> &WebhookRecord {
    job.webhook.as_ref().expect("the job has a webhook")
}

conformance!(a_webhook_is_written_with_its_job_and_made_due_by_every_end);
async fn a_webhook_is_written_with_its_job_and_made_due_by_every_end(backend: Backend) {
    let store = backend.open().await;
    let [done, cancelled, given_up, plain] =
        [JobId::new(), JobId::new(), JobId::new(), JobId::new()];
    for id in [done, cancelled, given_up] {
        store.insert(hooked(id), None).await.unwrap();
    }
    store.insert(record(plain), None).await.unwrap();
    let waiting = store.get(done).await.unwrap().unwrap();
    assert_eq!(
        webhook_of(&waiting),
        &WebhookRecord::waiting(format!("https://hooks.example.org/{done}"))
    );
    assert_eq!(store.get(plain).await.unwrap().unwrap().webhook, None);
    // Nothing is due while the jobs run.
    assert_eq!(store.claim_delivery(1_000, 2_000).await.unwrap(), None);

    let claimed = store
        .claim(done, "me".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    store
        .claim(given_up, "dead".into(), 1, 50)
        .await
        .unwrap()
        .unwrap();
    assert!(
        store
            .finish(done, claimed.token, 10, succeeded())
            .await
            .unwrap()
    );
    assert!(store.cancel_queued(cancelled, 20).await.unwrap());
    // The lease of `given_up` expired at 50 with its one attempt used; it ran alone, so it
    // is charged (and given up).
    let recovery = store.recover(100, 1, "{}".into(), 0).await.unwrap();
    assert!(recovery.given_up.contains(&given_up));
    for (id, ended_at) in [(done, 10), (cancelled, 20), (given_up, 100)] {
        let job = store.get(id).await.unwrap().unwrap();
        let webhook = webhook_of(&job);
        assert_eq!(
            (
                webhook.state,
                webhook.ended_at,
                webhook.next_attempt_at,
                webhook.attempts
            ),
            (DeliveryState::Pending, Some(ended_at), Some(ended_at), 0),
            "the end of {id} made its webhook due"
        );
    }
    assert_eq!(store.get(plain).await.unwrap().unwrap().webhook, None);

    // Oldest due first, each once; the claim names the attempt and the end.
    let mut claimed = Vec::new();
    while let Some(claim) = store.claim_delivery(1_000, 2_000).await.unwrap() {
        assert_eq!(claim.attempt, 1);
        assert_eq!(
            claim.url,
            format!("https://hooks.example.org/{}", claim.job_id)
        );
        claimed.push((claim.job_id, claim.ended_at));
    }
    assert_eq!(claimed, vec![(done, 10), (cancelled, 20), (given_up, 100)]);

    // Retention takes the webhook with its job (the three that ended; `plain` is queued).
    assert_eq!(store.purge_finished(1_000).await.unwrap(), 3);
    assert_eq!(store.claim_delivery(5_000, 6_000).await.unwrap(), None);
}

conformance!(a_due_webhook_is_claimed_once_by_claimers_racing);
async fn a_due_webhook_is_claimed_once_by_claimers_racing(backend: Backend) {
    let store = backend.open().await;
    // Two replicas: two pools on one database; SQLite has one process, so one store shared.
    let other = match &backend {
        Backend::Postgres(_) => backend.open().await,
        Backend::Sqlite(_) => store.clone(),
    };
    let ids = ids(16);
    for &id in &ids {
        store.insert(hooked(id), None).await.unwrap();
        assert!(store.cancel_queued(id, 5).await.unwrap());
    }
    let claimers: Vec<_> = (0..4)
        .map(|n| {
            let store = if n % 2 == 0 {
                store.clone()
            } else {
                other.clone()
            };
            tokio::spawn(async move {
                let mut taken = Vec::new();
                while let Some(claim) = store.claim_delivery(10, 1_000).await.unwrap() {
                    taken.push(claim.job_id);
                }
                taken
            })
        })
        .collect();
    let mut taken = Vec::new();
    for claimer in claimers {
        taken.extend(claimer.await.unwrap());
    }
    taken.sort();
    assert_eq!(taken, ids, "every webhook claimed, each once");
}

conformance!(a_failed_attempt_is_retried_then_delivered_and_a_stale_claim_changes_nothing);
async fn a_failed_attempt_is_retried_then_delivered_and_a_stale_claim_changes_nothing(
    backend: Backend,
) {
    let store = backend.open().await;
    let (id, doomed) = (JobId::new(), JobId::new());
    for id in [id, doomed] {
        store.insert(hooked(id), None).await.unwrap();
        store.cancel_queued(id, 1).await.unwrap();
    }
    let retry = |at: i64, next: i64| DeliveryOutcome {
        state: DeliveryState::Pending,
        status: Some(500),
        error: None,
        next_attempt_at: Some(next),
        at,
    };
    // Attempt 1 fails: due again at 100, not before.
    let first = store.claim_delivery(10, 40).await.unwrap().unwrap();
    assert_eq!((first.job_id, first.attempt), (id, 1));
    let first_doomed = store.claim_delivery(10, 40).await.unwrap().unwrap();
    assert!(store.record_delivery(id, 1, retry(12, 100)).await.unwrap());
    let job = store.get(id).await.unwrap().unwrap();
    let webhook = webhook_of(&job);
    assert_eq!(
        (
            webhook.state,
            webhook.attempts,
            webhook.last_status,
            webhook.next_attempt_at
        ),
        (DeliveryState::Pending, 1, Some(500), Some(100))
    );
    // `doomed`'s claimer died: its claim expires at 40 and the row is claimed again.
    assert_eq!(store.claim_delivery(39, 80).await.unwrap(), None);
    let second_doomed = store.claim_delivery(40, 80).await.unwrap().unwrap();
    assert_eq!((second_doomed.job_id, second_doomed.attempt), (doomed, 2));
    assert!(
        !store
            .record_delivery(doomed, first_doomed.attempt, retry(41, 50))
            .await
            .unwrap(),
        "the expired claim records nothing"
    );
    let failed = DeliveryOutcome {
        state: DeliveryState::Failed,
        status: None,
        error: Some("cannot connect".into()),
        next_attempt_at: None,
        at: 45,
    };
    assert!(store.record_delivery(doomed, 2, failed).await.unwrap());

    assert_eq!(store.claim_delivery(99, 200).await.unwrap(), None);
    let second = store.claim_delivery(100, 200).await.unwrap().unwrap();
    assert_eq!((second.job_id, second.attempt), (id, 2));
    assert!(!store.record_delivery(id, 1, retry(101, 150)).await.unwrap());
    let delivered = DeliveryOutcome {
        state: DeliveryState::Delivered,
        status: Some(204),
        error: None,
        next_attempt_at: None,
        at: 105,
    };
    assert!(
        store
            .record_delivery(id, 2, delivered.clone())
            .await
            .unwrap()
    );
    assert!(
        !store.record_delivery(id, 2, delivered).await.unwrap(),
        "an outcome is recorded once"
    );
    let job = store.get(id).await.unwrap().unwrap();
    let webhook = webhook_of(&job);
    assert_eq!(
        (
            webhook.state,
            webhook.attempts,
            webhook.last_status,
            webhook.delivered_at
        ),
        (DeliveryState::Delivered, 2, Some(204), Some(105))
    );
    let job = store.get(doomed).await.unwrap().unwrap();
    let webhook = webhook_of(&job);
    assert_eq!(
        (
            webhook.state,
            webhook.attempts,
            webhook.last_error.as_deref()
        ),
        (DeliveryState::Failed, 2, Some("cannot connect"))
    );
    // Delivered and failed webhooks are never due again.
    assert_eq!(
        store
            .claim_delivery(i64::MAX / 2, i64::MAX / 2)
            .await
            .unwrap(),
        None
    );
}

/// A queued job of `client`.
fn of_client(id: JobId, client: &str) -> JobRecord {
    JobRecord {
        client: client.to_owned(),
        ..record(id)
    }
}

conformance!(admission_counts_the_queued_jobs_of_the_whole_store);
async fn admission_counts_the_queued_jobs_of_the_whole_store(backend: Backend) {
    let store = backend.open().await;
    let other = match &backend {
        Backend::Postgres(_) => backend.open().await,
        Backend::Sqlite(_) => store.clone(),
    };
    let bounds = Admission {
        capacity: 3,
        per_client: 2,
    };
    let admit = |store: &Store, id: JobId, client: &str| {
        let store = store.clone();
        let job = of_client(id, client);
        async move { store.insert_admitted(job, None, bounds).await.unwrap() }
    };
    let [a1, a2, a3, b1, b2] = [
        JobId::new(),
        JobId::new(),
        JobId::new(),
        JobId::new(),
        JobId::new(),
    ];
    assert_eq!(admit(&store, a1, "alice").await, Inserted::New);
    assert_eq!(admit(&other, a2, "alice").await, Inserted::New);
    assert_eq!(
        admit(&store, a3, "alice").await,
        Inserted::ClientFull { limit: 2 },
        "alice has two queued, on either replica"
    );
    assert_eq!(admit(&other, b1, "bob").await, Inserted::New);
    assert_eq!(
        admit(&store, b2, "bob").await,
        Inserted::Full { capacity: 3 }
    );
    assert_eq!(store.get(a3).await.unwrap(), None, "nothing stored");
    // A job that starts leaves the queue: room again.
    store.claim(a1, "me".into(), 1, 2).await.unwrap().unwrap();
    assert_eq!(admit(&other, b2, "bob").await, Inserted::New);

    // Many at once, on two pools: never more than the capacity.
    let fresh = Admission {
        capacity: 12,
        per_client: usize::MAX,
    };
    let racers: Vec<_> = (0..16)
        .map(|n| {
            let store = if n % 2 == 0 {
                store.clone()
            } else {
                other.clone()
            };
            tokio::spawn(async move {
                store
                    .insert_admitted(of_client(JobId::new(), "carol"), None, fresh)
                    .await
                    .unwrap()
            })
        })
        .collect();
    let mut admitted = 0;
    for racer in racers {
        if racer.await.unwrap() == Inserted::New {
            admitted += 1;
        }
    }
    // Three were queued before the race (a2, b1, b2; a1 runs).
    assert_eq!(admitted, 12 - 3);
}

conformance!(a_capped_claim_skips_the_clients_at_their_running_cap);
async fn a_capped_claim_skips_the_clients_at_their_running_cap(backend: Backend) {
    let store = backend.open().await;
    let other = match &backend {
        Backend::Postgres(_) => backend.open().await,
        Backend::Sqlite(_) => store.clone(),
    };
    let alice: Vec<JobId> = ids(4);
    for &id in &alice {
        store.insert(of_client(id, "alice"), None).await.unwrap();
    }
    let bob = JobId::new();
    store.insert(of_client(bob, "bob"), None).await.unwrap();
    let claim = |store: &Store, id: Option<JobId>| {
        let store = store.clone();
        async move {
            store
                .claim_capped(id, "r".into(), 1, 2, 2)
                .await
                .unwrap()
                .map(|claimed| claimed.record.id)
        }
    };
    assert_eq!(claim(&store, None).await, Some(alice[0]));
    assert_eq!(claim(&other, None).await, Some(alice[1]));
    // Alice runs two: the next claim passes her over for bob, then finds nothing.
    assert_eq!(claim(&store, None).await, Some(bob));
    assert_eq!(claim(&other, Some(alice[2])).await, None);
    assert_eq!(claim(&store, None).await, None);
    assert_eq!(
        store.get(alice[2]).await.unwrap().unwrap().status,
        JobStatus::Queued
    );
    // Claims racing on two pools never pass the cap.
    let carol = ids(8);
    for &id in &carol {
        store.insert(of_client(id, "carol"), None).await.unwrap();
    }
    let racers: Vec<_> = (0..8)
        .map(|n| {
            let store = if n % 2 == 0 {
                store.clone()
            } else {
                other.clone()
            };
            tokio::spawn(async move {
                store
                    .claim_capped(None, format!("r{n}"), 1, 2, 2)
                    .await
                    .unwrap()
                    .map(|claimed| claimed.record.client)
            })
        })
        .collect();
    let mut carols = 0;
    for racer in racers {
        if racer.await.unwrap().as_deref() == Some("carol") {
            carols += 1;
        }
    }
    assert_eq!(carols, 2, "carol runs two at most");
}
