//! Replicas on one PostgreSQL: real `gaswarm serve` binaries sharing a database, one of
//! them SIGKILLed mid-run; a job followed and cancelled through the replica that does not
//! run it; and the database stopped for ten seconds under load.
//!
//! The database server comes from `GASWARM_TEST_DATABASE_URL` (each test makes its own
//! database on it); the outage test starts a cluster of its own with
//! `scripts/pg-cluster.sh`, since it stops it. Without PostgreSQL these tests fail.

use std::io::BufReader;
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::time::Duration;

use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::helpers::{
    DEADLINE, TestApp, assert_problem, check_result, endless_mission, listening_base,
};

/// A fresh, empty database on the server of `server_url` (a `postgres://.../db` URL);
/// returns its URL.
pub(crate) async fn fresh_database(server_url: &str) -> String {
    let (client, connection) = tokio_postgres::connect(server_url, tokio_postgres::NoTls)
        .await
        .unwrap_or_else(|err| panic!("the test PostgreSQL server {server_url} answers: {err}"));
    tokio::spawn(connection);
    let name = format!("gaswarm_it_{}", uuid::Uuid::now_v7().simple());
    client
        .batch_execute(&format!("CREATE DATABASE {name}"))
        .await
        .expect("a test database");
    let (server, _) = server_url
        .rsplit_once('/')
        .expect("a URL that ends in /DATABASE");
    format!("{server}/{name}")
}

fn test_server_url() -> String {
    std::env::var("GASWARM_TEST_DATABASE_URL").expect(
        "GASWARM_TEST_DATABASE_URL names the PostgreSQL server of the tests \
         (scripts/test-all.sh starts a throwaway one)",
    )
}

/// A replica: the real binary on a shared database, SIGKILLed when dropped.
struct Replica {
    child: Child,
    _stdout: BufReader<ChildStdout>,
    _dir: tempfile::TempDir,
    app: TestApp,
}

impl Replica {
    async fn start(database_url: &str, extra: &[&str]) -> Replica {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
            .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
            .args(["--parallel-jobs", "2", "--shutdown-grace-secs", "1"])
            .args(["--database-url", database_url])
            .args(extra)
            .arg("--data-dir")
            .arg(dir.path())
            .env("RUST_LOG", "warn")
            .env_remove("GASWARM_API_TOKENS")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the gaswarm binary starts");
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let base = listening_base(&mut stdout);
        let app = TestApp::attach(base, dir.path().to_owned());
        app.wait_until(|| async { ready(&app).await == Some(StatusCode::OK) })
            .await;
        Replica {
            child,
            _stdout: stdout,
            _dir: dir,
            app,
        }
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().expect("the child's state").is_none()
    }

    fn kill(&mut self) {
        self.child.kill().expect("SIGKILL");
        self.child.wait().expect("the killed replica is reaped");
    }
}

impl Drop for Replica {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `/readyz`'s status, or `None` when the replica does not answer.
async fn ready(app: &TestApp) -> Option<StatusCode> {
    app.client
        .get(app.url("/readyz"))
        .timeout(Duration::from_secs(5))
        .send()
        .await
        .ok()
        .map(|r| r.status())
}

/// A gauge or counter of `/metrics`, by its whole series name.
async fn metric(app: &TestApp, series: &str) -> f64 {
    let text = app
        .client
        .get(app.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    text.lines()
        .find_map(|line| line.strip_prefix(series)?.strip_prefix(' '))
        .unwrap_or_else(|| panic!("no {series} in /metrics"))
        .parse()
        .unwrap()
}

/// A job of about a second: one UAV cannot cover map6, so the GA runs all its generations.
fn second_mission(seed: u64) -> Value {
    json!({
        "map": { "name": "map6" },
        "uavs": 1,
        "planner": "paper",
        "ga": { "population": 30, "generations": 1500, "seed": seed, "local_search": false },
        "label": format!("r{seed}")
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_replicas_share_the_jobs_and_one_survives_the_other_being_killed() {
    let url = fresh_database(&test_server_url()).await;
    // The queue's bounds count both replicas' queued jobs: room for all 50 of one client.
    let flags = ["--lease", "5s", "--max-queued-per-client", "64"];
    let mut a = Replica::start(&url, &flags).await;
    // A job that runs until cancelled first, on A alone (so B cannot claim it): it is surely
    // running on A when A is killed, so it must run again on B (a 1 s job may end in the
    // instant between the look and the kill); there it is cancelled.
    let mut long = second_mission(100);
    long["ga"]["generations"] = json!(1_000_000);
    let long = a.app.submit(&long).await["id"].as_str().unwrap().to_owned();
    let on_a = a.app.wait_running(&long).await["started_at"].clone();
    let b = Replica::start(&url, &flags).await;
    let mut ids = Vec::new();
    for seed in 0..50 {
        let replica = if seed % 2 == 0 { &a.app } else { &b.app };
        ids.push(
            replica.submit(&second_mission(seed)).await["id"]
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }
    // Kill A while it plans the long job.
    a.kill();
    let killed = std::time::Instant::now();
    // What A finished is in the store now; B's counter moves while it works, so read the
    // store between two equal readings of it. B counts a job just before its row turns
    // terminal, so a job counted but not yet written would read as one A did not finish:
    // the store is read twice, a moment apart, and must read the same both times (a row
    // being written in between changes the second reading).
    let succeeded = r#"gaswarm_jobs_finished_total{status="succeeded"}"#;
    let stored_succeeded = r#"gaswarm_jobs{status="succeeded"}"#;
    let (b_then, stored_then) = loop {
        let before = metric(&b.app, succeeded).await;
        let stored = metric(&b.app, stored_succeeded).await;
        tokio::time::sleep(std::time::Duration::from_millis(250)).await;
        let stored_again = metric(&b.app, stored_succeeded).await;
        if metric(&b.app, succeeded).await == before && stored_again == stored {
            break (before, stored);
        }
    };
    let finished_by_a = stored_then - b_then;

    // It runs again on B: charged a second attempt if A was running it alone when it died,
    // given its attempt back (and run alone on B) if A was running others beside it.
    let again = b
        .app
        .wait_for_job(&long, |job| {
            job["status"] == "running" && job["started_at"] != on_a
        })
        .await;
    let long_attempts = again["attempts"].clone();
    b.app.cancel(&long).await;
    let cancelled = b.app.wait_finished(&long).await;
    assert_eq!(cancelled["status"], "cancelled", "{cancelled}");

    for id in &ids {
        let job = b.app.wait_finished(id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        check_result(&job);
        assert_eq!(
            b.app
                .client
                .get(b.app.url(&format!("/v1/jobs/{id}/plan.svg")))
                .send()
                .await
                .unwrap()
                .status(),
            StatusCode::OK,
            "B serves the plan of {id}"
        );
    }
    // Figures for docs/reliability.md (printed with --nocapture; nothing is asserted on time).
    eprintln!(
        "figures: A finished {finished_by_a} before the kill, B the other {}; the long job \
         ran again on B at attempt {long_attempts}; all {} done {:.1} s after the kill",
        ids.len() as f64 - finished_by_a,
        ids.len(),
        killed.elapsed().as_secs_f64()
    );
    // Every job ended once: A's ends plus B's make all 50, and none was ended twice.
    let b_total = metric(&b.app, succeeded).await;
    assert_eq!(
        finished_by_a + b_total,
        ids.len() as f64,
        "A {finished_by_a}, B {b_total}"
    );
    assert_eq!(metric(&b.app, "gaswarm_queue_depth").await, 0.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_running_on_one_replica_is_followed_and_cancelled_through_the_other() {
    let url = fresh_database(&test_server_url()).await;
    let a = Replica::start(&url, &[]).await;
    // B starts once A runs the job, so the job is A's.
    let id = a.app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    a.app.wait_running(&id).await;
    let b = Replica::start(&url, &[]).await;

    // Progress, stored by A about once a second, read from B.
    let first = b.app.wait_running(&id).await["progress"]["generation"]
        .as_u64()
        .unwrap();
    b.app
        .wait_for_job(&id, |job| {
            job["progress"]["generation"]
                .as_u64()
                .is_some_and(|g| g > first)
        })
        .await;

    // B's event stream follows the job, and a reconnect with Last-Event-ID resumes after it.
    let seen = first_progress_event(&b.app, &id, None).await;
    let resumed = first_progress_event(&b.app, &id, Some(seen)).await;
    assert!(resumed > seen, "resumed at {resumed} after {seen}");

    // A cancel sent to B stops the job on A, which keeps its best plan.
    let cancelled = std::time::Instant::now();
    let response = b.app.cancel(&id).await;
    assert_eq!(response.status(), StatusCode::ACCEPTED);
    let job = b.app.wait_finished(&id).await;
    eprintln!(
        "figures: a cancel sent to B ended the job on A in {:.2} s",
        cancelled.elapsed().as_secs_f64()
    );
    assert_eq!(job["status"], "cancelled", "{job}");
    check_result(&job);
    // A frees its worker once it has recorded the end (the store may show it a moment first).
    a.app
        .wait_until(|| async { metric(&a.app, "gaswarm_workers_busy").await == 0.0 })
        .await;
    assert_eq!(
        metric(&a.app, r#"gaswarm_jobs_finished_total{status="cancelled"}"#).await,
        1.0,
        "A ended the job"
    );
}

/// The generation of the first `progress` event of the job's stream on `app`.
async fn first_progress_event(app: &TestApp, id: &str, last_event_id: Option<u64>) -> u64 {
    let mut request = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/events")))
        .timeout(DEADLINE);
    if let Some(last) = last_event_id {
        request = request.header("last-event-id", last.to_string());
    }
    let mut response = request.send().await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let mut text = String::new();
    while let Some(chunk) = response.chunk().await.unwrap() {
        text.push_str(&String::from_utf8_lossy(&chunk));
        let mut event = None;
        for line in text.lines() {
            if let Some(name) = line.strip_prefix("event: ") {
                event = Some(name.to_owned());
            }
            if let Some(id) = line.strip_prefix("id: ")
                && event.as_deref() == Some("progress")
            {
                return id.trim().parse().unwrap();
            }
        }
    }
    panic!("the stream ended without progress: {text}");
}

/// A PostgreSQL cluster of this test's own, started and stopped with `scripts/pg-cluster.sh`.
struct Cluster {
    dir: tempfile::TempDir,
}

impl Cluster {
    fn script(args: &[&str]) -> String {
        Cluster::script_tls(args, false)
    }

    /// With `tls`, a new cluster also takes TLS (a self-signed certificate, `server.crt`).
    fn script_tls(args: &[&str], tls: bool) -> String {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/pg-cluster.sh");
        let output = Command::new("bash")
            .arg(script)
            .args(args)
            .env("PG_CLUSTER_TLS", if tls { "1" } else { "0" })
            .output()
            .expect("bash runs");
        assert!(
            output.status.success(),
            "pg-cluster.sh {args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout).unwrap().trim().to_owned()
    }

    fn start() -> (Cluster, String) {
        Cluster::start_with(false)
    }

    fn start_with(tls: bool) -> (Cluster, String) {
        let dir = tempfile::tempdir().unwrap();
        // The cluster's user (postgres, when the tests run as root) must reach the dir.
        std::fs::set_permissions(
            dir.path(),
            std::os::unix::fs::PermissionsExt::from_mode(0o755),
        )
        .unwrap();
        let url = Cluster::script_tls(&["start", &pg_dir(dir.path())], tls);
        (Cluster { dir }, url)
    }

    fn stop(&self) {
        Cluster::script(&["stop", &pg_dir(self.dir.path())]);
    }

    fn resume(&self) {
        Cluster::script(&["resume", &pg_dir(self.dir.path())]);
    }
}

fn pg_dir(dir: &Path) -> String {
    dir.join("pg").display().to_string()
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/pg-cluster.sh");
        let _ = Command::new("bash")
            .arg(script)
            .args(["stop", &pg_dir(self.dir.path())])
            .output();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_database_stopped_for_ten_seconds_loses_no_accepted_job() {
    let (cluster, server_url) = Cluster::start();
    let url = fresh_database(&server_url).await;
    let mut a = Replica::start(&url, &[]).await;
    let mut b = Replica::start(&url, &[]).await;
    let mut accepted = Vec::new();
    for seed in 0..12 {
        let replica = if seed % 2 == 0 { &a.app } else { &b.app };
        accepted.push(
            replica.submit(&second_mission(seed)).await["id"]
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }

    cluster.stop();
    let outage = tokio::time::Instant::now();
    for replica in [&a.app, &b.app] {
        replica
            .wait_until(|| async { ready(replica).await == Some(StatusCode::SERVICE_UNAVAILABLE) })
            .await;
    }
    // Submissions during the outage: a 503 with Retry-After, never a 202.
    let mut refused = 0;
    while outage.elapsed() < Duration::from_secs(10) {
        for (seed, replica) in [(100, &a.app), (101, &b.app)] {
            let response = replica.post_json("/v1/jobs", &second_mission(seed)).await;
            if response.status() == StatusCode::ACCEPTED {
                panic!("a submission was accepted while the database was down");
            }
            assert!(response.headers().contains_key("retry-after"));
            let problem = assert_problem(response, 503, None).await;
            assert_eq!(problem["type"], "urn:gaswarm:problem:store-unavailable");
            refused += 1;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    assert!(refused > 0);
    assert!(a.alive() && b.alive(), "no replica exits during the outage");
    cluster.resume();
    let resumed = std::time::Instant::now();

    for replica in [&a.app, &b.app] {
        replica
            .wait_until(|| async { ready(replica).await == Some(StatusCode::OK) })
            .await;
    }
    let ready_after = resumed.elapsed().as_secs_f64();
    accepted.push(
        a.app.submit(&second_mission(200)).await["id"]
            .as_str()
            .unwrap()
            .to_owned(),
    );
    for id in &accepted {
        let job = b.app.wait_finished(id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        check_result(&job);
    }
    eprintln!(
        "figures: {refused} submissions refused with 503 during the outage; both replicas \
         ready {ready_after:.1} s after the database came back; all {} accepted jobs done \
         {:.1} s after it",
        accepted.len(),
        resumed.elapsed().as_secs_f64()
    );
    assert!(a.alive() && b.alive());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_webhook_of_a_job_is_delivered_once_though_both_replicas_deliver() {
    use crate::webhooks::{Receiver, secret_flag, wait_all_delivered};
    let receiver = Receiver::start().await;
    let url = fresh_database(&test_server_url()).await;
    let secret = secret_flag();
    let flags = [
        "--webhook-secret",
        secret.as_str(),
        "--webhook-allow-host",
        "127.0.0.1",
    ];
    let a = Replica::start(&url, &flags).await;
    let b = Replica::start(&url, &flags).await;
    let mut ids = Vec::new();
    let submitted = std::time::Instant::now();
    for seed in 0..20 {
        let replica = if seed % 2 == 0 { &a.app } else { &b.app };
        let mut mission = crate::helpers::small_mission(seed);
        mission["callback_url"] = json!(format!("{}/ok/{seed}", receiver.base));
        ids.push(
            replica.submit(&mission).await["id"]
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }
    let jobs = wait_all_delivered(&b.app, &ids).await;
    let all_delivered = submitted.elapsed();
    // Both replicas poll every half second: any second claim would have come by now.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    for id in &ids {
        assert_eq!(receiver.of(id).len(), 1, "one delivery of {id}");
        assert_eq!(jobs[id]["webhook"]["attempts"], 1, "{}", jobs[id]);
        // A's view of the outcome is the same.
        assert_eq!(a.app.job(id).await["webhook"]["status"], "delivered");
    }
    assert_eq!(receiver.deliveries().len(), ids.len());
    let worst = ids
        .iter()
        .map(|id| {
            let job = &jobs[id];
            let ended = humantime::parse_rfc3339(job["finished_at"].as_str().unwrap()).unwrap();
            let delivered =
                humantime::parse_rfc3339(job["webhook"]["delivered_at"].as_str().unwrap()).unwrap();
            delivered.duration_since(ended).unwrap_or_default()
        })
        .max()
        .unwrap();
    eprintln!(
        "figures: {} webhooks over two replicas, each delivered once, all within {:.1} s of \
         submission; the slowest {} ms after its job's end",
        ids.len(),
        all_delivered.as_secs_f64(),
        worst.as_millis()
    );
}

/// A client of `replica` holding `token`.
fn as_client(replica: &Replica, token: &str) -> TestApp {
    let mut app = TestApp::attach(replica.app.base.clone(), replica.app.data_dir.clone());
    app.use_token(token);
    app
}

/// Submits `mission` and asserts it refused with `status`, `Retry-After` and `flag` named.
async fn assert_refused(app: &TestApp, mission: &Value, status: u16, flag: &str) {
    let response = app.post_json("/v1/jobs", mission).await;
    assert!(
        response.headers().contains_key("retry-after"),
        "{response:?}"
    );
    let problem = assert_problem(response, status, None).await;
    assert!(
        problem["detail"].as_str().unwrap().contains(flag),
        "{problem}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_queue_bounds_count_the_jobs_queued_on_every_replica() {
    let url = fresh_database(&test_server_url()).await;
    let (alice_token, bob_token) = ("alice-token-0123456789abcdef", "bob-token-0123456789abcdef");
    let flags = [
        "--queue-capacity",
        "3",
        "--max-queued-per-client",
        "2",
        "--api-token",
        alice_token,
        "--api-token",
        bob_token,
        "--metrics-public",
    ];
    let a = Replica::start(&url, &flags).await;
    let b = Replica::start(&url, &flags).await;
    let (alice_a, alice_b) = (as_client(&a, alice_token), as_client(&b, alice_token));
    let (bob_a, bob_b) = (as_client(&a, bob_token), as_client(&b, bob_token));
    // Every worker slot (two a replica) busy with a job that runs until cancelled, so what
    // comes next waits in the queue.
    for n in 0..4 {
        let app = if n % 2 == 0 { &bob_a } else { &bob_b };
        let id = app.submit(&endless_mission()).await["id"]
            .as_str()
            .unwrap()
            .to_owned();
        app.wait_running(&id).await;
    }
    let small = crate::helpers::small_mission(1);
    // Alice: one queued on A, one on B; her third is refused on A, whose own queue holds
    // only one of them.
    assert_eq!(alice_a.submit(&small).await["status"], "queued");
    assert_eq!(alice_b.submit(&small).await["status"], "queued");
    assert_refused(&alice_a, &small, 429, "--max-queued-per-client").await;
    // Bob's first makes three in the store; his second is refused by B as well as by A.
    assert_eq!(bob_b.submit(&small).await["status"], "queued");
    assert_refused(&bob_a, &small, 503, "queue").await;
    assert_refused(&bob_b, &small, 503, "queue").await;
    assert_eq!(metric(&a.app, "gaswarm_queue_depth").await, 3.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_running_cap_of_a_client_holds_across_replicas() {
    let url = fresh_database(&test_server_url()).await;
    let flags = ["--max-running-per-client", "1"];
    let a = Replica::start(&url, &flags).await;
    let b = Replica::start(&url, &flags).await;
    let first = a.app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    a.app.wait_running(&first).await;
    // B has two free workers, but the client runs its one job already (on A).
    let second = b.app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    for _ in 0..8 {
        tokio::time::sleep(Duration::from_millis(250)).await;
        for app in [&a.app, &b.app] {
            assert_eq!(app.job(&second).await["status"], "queued");
        }
    }
    // Once the first ends, the second gets its turn (on either replica).
    b.app.cancel(&first).await;
    assert_eq!(b.app.wait_finished(&first).await["status"], "cancelled");
    b.app.wait_running(&second).await;
    b.app.cancel(&second).await;
    b.app.wait_finished(&second).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replica_reaches_its_database_over_tls_verified_or_not() {
    let (cluster, server) = Cluster::start_with(true);
    let cert = format!("{}/server.crt", pg_dir(cluster.dir.path()));
    let database = fresh_database(&server).await;
    let (client, connection) = tokio_postgres::connect(&database, tokio_postgres::NoTls)
        .await
        .unwrap();
    tokio::spawn(connection);
    for query in [
        format!("sslmode=verify-full&sslrootcert={cert}"),
        "sslmode=require".to_owned(),
    ] {
        let replica = Replica::start(&format!("{database}?{query}"), &[]).await;
        let id = replica.app.submit(&crate::helpers::small_mission(1)).await["id"]
            .as_str()
            .unwrap()
            .to_owned();
        assert_eq!(replica.app.wait_finished(&id).await["status"], "succeeded");
        // The replica's sessions are encrypted, as the server sees them.
        let row = client
            .query_one(
                "SELECT COUNT(*) FILTER (WHERE s.ssl), COUNT(*) FROM pg_stat_ssl s \
                 JOIN pg_stat_activity a USING (pid) WHERE a.application_name = 'gaswarm'",
                &[],
            )
            .await
            .unwrap();
        let (encrypted, all): (i64, i64) = (row.get(0), row.get(1));
        assert!(
            encrypted >= 1 && encrypted == all,
            "{query}: {encrypted} of {all} over TLS"
        );
        drop(replica);
    }
    // verify-full without the server's certificate as its root: the web's roots do not
    // vouch for a self-signed certificate, so the replica refuses to start.
    let mut refused = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
        .args(["serve", "--addr", "127.0.0.1:0"])
        .args(["--database-url", &format!("{database}?sslmode=verify-full")])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + DEADLINE;
    let status = loop {
        if let Some(status) = refused.try_wait().unwrap() {
            break status;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "the replica did not give up"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut refused.stderr.take().unwrap(), &mut stderr).unwrap();
    assert!(!status.success(), "{stderr}");
    assert!(stderr.to_lowercase().contains("certificate"), "{stderr}");
}
