//! Real crashes: the `gaswarm` binary is killed with SIGKILL while jobs run, or aborted by a
//! job that takes more memory than the process may have, and restarted on the same data dir.
//! Every accepted job must reach a terminal state: queued ones run, interrupted ones run
//! again until `--max-attempts` and then fail with a problem, finished ones read back byte
//! for byte; and only a job the process was running alone is charged an attempt.

use std::io::BufReader;
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};

use serde_json::Value;

use crate::helpers::{TestApp, check_result, endless_mission, listening_base, small_mission};

/// The server binary as a child process, killed (SIGKILL) when dropped.
struct Server {
    child: Child,
    /// Kept open so the server's stdout never breaks.
    _stdout: BufReader<ChildStdout>,
    app: TestApp,
}

impl Server {
    async fn start(data_dir: &Path) -> Server {
        let mut command = Command::new(env!("CARGO_BIN_EXE_gaswarm"));
        command.args(["serve", "--workers", "2", "--max-attempts", "2"]);
        Server::start_with(command, data_dir).await
    }

    /// Spawns `command` (a `gaswarm serve`) on `data_dir`, on a port of its own, its stdout
    /// piped for the address it prints.
    fn launch(command: &mut Command, data_dir: &Path) -> std::process::Child {
        command
            .args(["--addr", "127.0.0.1:0", "--shutdown-grace-secs", "1"])
            .arg("--data-dir")
            .arg(data_dir)
            .env("RUST_LOG", "warn")
            .env_remove("GASWARM_API_TOKENS")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the gaswarm binary starts")
    }

    /// Starts `command` (a `gaswarm serve` with its own arguments) on `data_dir`.
    async fn start_with(mut command: Command, data_dir: &Path) -> Server {
        let mut child = Self::launch(&mut command, data_dir);
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        // The server prints its bound address once it listens.
        let base = listening_base(&mut stdout);
        let app = TestApp::attach(base, data_dir.to_owned());
        app.wait_until(|| async {
            app.client
                .get(app.url("/readyz"))
                .send()
                .await
                .is_ok_and(|r| r.status() == 200)
        })
        .await;
        Server {
            child,
            _stdout: stdout,
            app,
        }
    }

    /// Starts `command` on `data_dir` without waiting for readiness; the process may die
    /// at any moment after (a job that aborts it), before it prints its address included:
    /// then its exit status.
    fn spawn(mut command: Command, data_dir: &Path) -> Result<Server, std::process::ExitStatus> {
        use std::io::BufRead;
        let mut child = Self::launch(&mut command, data_dir);
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        let _ = stdout.read_line(&mut line);
        let Some(base) = line.trim().strip_prefix("gaswarm listening on ") else {
            return Err(child.wait().unwrap());
        };
        let app = TestApp::attach(base.to_owned(), data_dir.to_owned());
        Ok(Server {
            child,
            _stdout: stdout,
            app,
        })
    }

    /// SIGKILL, and wait for the process to be gone.
    fn kill(mut self) {
        self.child.kill().expect("SIGKILL");
        self.child.wait().expect("the killed server is reaped");
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

async fn raw_job(app: &TestApp, id: &str) -> String {
    app.client
        .get(app.url(&format!("/v1/jobs/{id}")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_while_jobs_run_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path()).await;
    let app = &server.app;

    // One job finished before the crash.
    let done = app.submit(&small_mission(1)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_finished(&done).await;
    let done_before = raw_job(app, &done).await;
    // Two jobs that run until stopped take both workers; a batch waits behind them.
    let mut endless = Vec::new();
    for _ in 0..2 {
        let id = app.submit(&endless_mission()).await["id"]
            .as_str()
            .unwrap()
            .to_owned();
        endless.push(id);
    }
    for id in &endless {
        app.wait_running(id).await;
    }
    let mut batch = Vec::new();
    for seed in 10..16 {
        let job = app.submit(&small_mission(seed)).await;
        assert_eq!(job["status"], "queued");
        batch.push(job["id"].as_str().unwrap().to_owned());
    }
    server.kill();

    // Second life: the two interrupted jobs were running together, so neither is charged;
    // each is a suspect and runs alone, oldest first, ahead of the batch: the first runs
    // (its first counted attempt), the second and the batch wait. Then a second crash.
    let server = Server::start(dir.path()).await;
    let app = &server.app;
    assert_eq!(raw_job(app, &done).await, done_before, "byte for byte");
    let job = app.wait_running(&endless[0]).await;
    assert_eq!(job["attempts"], 1, "{job}");
    for id in endless[1..].iter().chain(&batch) {
        assert_eq!(app.job(id).await["status"], "queued");
    }
    server.kill();

    // Third life: the first ran alone when the process died, so it is charged: its second
    // attempt; the others still wait. A third crash.
    let server = Server::start(dir.path()).await;
    let app = &server.app;
    let job = app.wait_running(&endless[0]).await;
    assert_eq!(job["attempts"], 2, "{job}");
    assert_eq!(app.job(&endless[1]).await["status"], "queued");
    server.kill();

    // Fourth life: the first used its 2 attempts and fails with a problem; the second runs
    // alone on its first counted attempt (and is cancelled, as it never ends); then the
    // batch runs to completion once each.
    let server = Server::start(dir.path()).await;
    let app = &server.app;
    let job = app.wait_finished(&endless[0]).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(
        job["error"]["type"], "urn:gaswarm:problem:attempts-exhausted",
        "{job}"
    );
    let job = app.wait_running(&endless[1]).await;
    assert_eq!(job["attempts"], 1, "{job}");
    for id in &batch {
        assert_eq!(
            app.job(id).await["status"],
            "queued",
            "nothing beside a suspect"
        );
    }
    app.cancel(&endless[1]).await;
    assert_eq!(app.wait_finished(&endless[1]).await["status"], "cancelled");
    for id in &batch {
        let job = app.wait_finished(id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        assert_eq!(job["attempts"], 1, "{job}");
        check_result(&job);
    }
    assert_eq!(raw_job(app, &done).await, done_before, "byte for byte");
    let list: Value = app.get_json("/v1/jobs", reqwest::StatusCode::OK).await;
    assert_eq!(list["items"].as_array().unwrap().len(), 1 + 2 + batch.len());
    drop(server);
}

/// The most address space the server of the next test may take: about twice what it needs
/// idle with two small jobs (about 150 MiB with `MALLOC_ARENA_MAX=2`), and well below what
/// the culprit's planner needs on top (its lower bounds alone are about 250 MiB).
const ADDRESS_SPACE_CAP: u64 = 320 << 20;

/// A job that aborts the process: under [`ADDRESS_SPACE_CAP`] the paper planner's setup
/// for 256 UAVs on 500 x 500 cells (about 275 MiB measured) fails to allocate, and Rust
/// aborts the process.
fn culprit_mission() -> Value {
    serde_json::json!({
        "map": { "rows": vec![".".repeat(500); 500] },
        "uavs": 256,
        "planner": "paper",
        "ga": { "population": 2, "generations": 1, "tournament_size": 2, "elites": 1 },
    })
}

/// An innocent job: a paper mission that would run for hours, stopped by its 30 s time
/// limit, after which it succeeds with its best plan. The limit leaves the culprit beside
/// it time to reach its failing allocation on a loaded machine: with 10 s the innocents
/// sometimes finished first, and the culprit crashed alone from the start.
fn innocent_mission() -> Value {
    let mut mission = endless_mission();
    mission["time_limit_s"] = serde_json::json!(30);
    mission
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_that_aborts_the_process_is_charged_alone_and_its_neighbours_succeed() {
    let dir = tempfile::tempdir().unwrap();
    let command = || {
        // prlimit execs the server, so the child is the server itself.
        let mut command = Command::new("prlimit");
        command
            .arg(format!("--as={ADDRESS_SPACE_CAP}"))
            .arg("--")
            .arg(env!("CARGO_BIN_EXE_gaswarm"))
            .args(["serve", "--workers", "3", "--max-attempts", "3"])
            .env("MALLOC_ARENA_MAX", "2");
        command
    };
    let mut server = Server::start_with(command(), dir.path()).await;
    // Two innocents first, so they are running when the culprit starts beside them.
    let mut innocents = Vec::new();
    for _ in 0..2 {
        let id = server.app.submit(&innocent_mission()).await["id"]
            .as_str()
            .unwrap()
            .to_owned();
        server
            .app
            .wait_for_job(&id, |job| job["status"] == "running")
            .await;
        innocents.push(id);
    }
    let culprit = server.app.submit(&culprit_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let all: Vec<&String> = innocents.iter().chain([&culprit]).collect();
    // Restart the server whenever it dies, as a supervisor would, until every job is done.
    let mut crashes = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(300);
    loop {
        assert!(
            std::time::Instant::now() < deadline,
            "not done after {} crashes",
            crashes.len()
        );
        if let Some(status) = server.child.try_wait().unwrap() {
            crashes.push(status);
            assert!(crashes.len() <= 6, "crashes: {crashes:?}");
            server = loop {
                match Server::spawn(command(), dir.path()) {
                    Ok(server) => break server,
                    Err(status) => {
                        crashes.push(status);
                        assert!(crashes.len() <= 6, "crashes: {crashes:?}");
                    }
                }
            };
            continue;
        }
        let mut done = true;
        for id in &all {
            let Ok(response) = server
                .app
                .client
                .get(server.app.url(&format!("/v1/jobs/{id}")))
                .send()
                .await
            else {
                done = false;
                break;
            };
            let job: Value = response.json().await.unwrap_or_default();
            done &= matches!(
                job["status"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            );
        }
        if done {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    let app = &server.app;
    for id in &innocents {
        let job = app.job(id).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        // Given back after the crash they saw; then one run, alone.
        assert_eq!(job["attempts"], 1, "{job}");
        check_result(&job);
    }
    let job = app.job(&culprit).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(
        job["error"]["type"], "urn:gaswarm:problem:attempts-exhausted",
        "{job}"
    );
    assert_eq!(job["attempts"], 3, "{job}");
    // One crash beside the innocents (refunded), then three with the culprit alone.
    eprintln!("figures: {} crashes: {crashes:?}", crashes.len());
    assert_eq!(crashes.len(), 4, "{crashes:?}");
    assert!(
        crashes.iter().all(|status| !status.success()),
        "{crashes:?}"
    );
    drop(server);
}
