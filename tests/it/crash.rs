//! A real crash: the `gaswarm` binary is killed with SIGKILL while jobs run, restarted on
//! the same data dir, killed again, and restarted once more. Every accepted job must reach
//! a terminal state: queued ones run, interrupted ones run again until `--max-attempts`
//! and then fail with a problem, finished ones read back byte for byte.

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
        let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
            .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
            .args(["--max-attempts", "2", "--shutdown-grace-secs", "1"])
            .arg("--data-dir")
            .arg(data_dir)
            .env("RUST_LOG", "warn")
            .env_remove("GASWARM_API_TOKENS")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the gaswarm binary starts");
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

    // Second life: the interrupted jobs run again (their second attempt), oldest first,
    // ahead of the batch; then a second crash.
    let server = Server::start(dir.path()).await;
    let app = &server.app;
    assert_eq!(raw_job(app, &done).await, done_before, "byte for byte");
    for id in &endless {
        let job = app.wait_running(id).await;
        assert_eq!(job["attempts"], 2, "{job}");
    }
    for id in &batch {
        assert_eq!(app.job(id).await["status"], "queued");
    }
    server.kill();

    // Third life: the interrupted jobs used their 2 attempts and fail with a problem; the
    // batch runs to completion once each.
    let server = Server::start(dir.path()).await;
    let app = &server.app;
    for id in &endless {
        let job = app.wait_finished(id).await;
        assert_eq!(job["status"], "failed", "{job}");
        assert_eq!(
            job["error"]["type"], "urn:gaswarm:problem:attempts-exhausted",
            "{job}"
        );
    }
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
