//! Stopping work on the real binary: a job timeout, a cancel and a shutdown (SIGTERM) end a
//! running job of every planner promptly, on the largest missions of the default limits
//! that a test can afford (for each planner its worst case: many free cells, many UAVs, and
//! for the revisit planner the most restarts and the largest budget admitted).
//!
//! The bound is the feature here, so these tests assert time, with generous slack for a
//! machine that other builds share: `docs/reliability.md` promises the end within about a
//! second of work after the stop (plus the store's write); the tests allow [`SLACK`].

use std::io::BufReader;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::helpers::{TestApp, check_result, listening_base};
use crate::startup::Running;

/// The job timeout of the timeout test.
const TIMEOUT: Duration = Duration::from_secs(2);

/// How long after a stop (the timeout, a cancel, SIGTERM) a job may take to end in these
/// tests: the stated bound with generous slack for a loaded test machine.
const SLACK: Duration = Duration::from_secs(20);

/// An open map of `side` x `side` cells, as JSON rows.
fn open_rows(side: usize) -> Value {
    json!(vec![".".repeat(side); side])
}

/// A comb of `side` x `side` cells: two free rows, then a wall with one gap, at the right
/// and the left end in turn. The UAVs crowd the gaps, so deconfliction works hard.
fn comb_rows(side: usize) -> Value {
    let rows: Vec<String> = (0..side)
        .map(|row| {
            if row % 3 != 2 {
                return ".".repeat(side);
            }
            let gap = if (row / 3) % 2 == 0 { side - 1 } else { 0 };
            (0..side)
                .map(|col| if col == gap { '.' } else { '#' })
                .collect()
        })
        .collect();
    json!(rows)
}

/// What a failed assertion shows of a job: not its request and plan, which are megabytes.
fn summary(job: &Value) -> Value {
    json!({
        "status": job["status"],
        "error": job["error"],
        "stats": job["result"]["stats"],
        "started_at": job["started_at"],
        "finished_at": job["finished_at"],
    })
}

/// For each planner, its worst case that a test can afford, each of which used to run for
/// minutes past a stop:
/// - paper: the default GA (population 1000, 500 generations) on 60 x 60 with 4 UAVs,
///   whose memetic step alone took minutes and checked nothing;
/// - revisit: 300 x 300 with 100 UAVs and the most restarts and the largest budget the
///   default limits admit (one round of restarts ran over a minute past a 20 s timeout);
/// - greedy: a 301 x 301 comb (60,601 free cells) with 184 UAVs, about the most UAVs the
///   planner's memory guard admits there, flying closed tours: about 10 s on one core (open
///   paths there plan in under a second since 2-opt searches only from the ends of jumps).
fn worst_missions() -> Vec<(&'static str, Value)> {
    vec![
        (
            "paper",
            json!({ "map": { "rows": open_rows(60) }, "uavs": 4, "planner": "paper" }),
        ),
        (
            "revisit",
            json!({
                "map": { "rows": open_rows(300) },
                "uavs": 100,
                "planner": "revisit",
                "revisit": { "restarts": 256, "budget": 100_000 }
            }),
        ),
        (
            "greedy",
            json!({
                "map": { "rows": comb_rows(301) },
                "uavs": 184,
                "planner": "greedy",
                "return_to_start": true
            }),
        ),
    ]
}

/// `gaswarm serve` on 127.0.0.1:0 and `dir`, with two job slots of one thread each and a
/// shutdown grace long enough that only the planners' own stopping bounds a shutdown; and
/// a client for it.
async fn serve(dir: &Path, args: &[&str]) -> (Running, TestApp) {
    let running = tokio::task::block_in_place(|| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
            .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
            .args(["--shutdown-grace-secs", "120"])
            .arg("--data-dir")
            .arg(dir)
            .args(args)
            .env("RUST_LOG", "info")
            .env_remove("GASWARM_API_TOKENS")
            .env_remove("GASWARM_API_TOKEN_FILE")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the gaswarm binary starts");
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let base = listening_base(&mut stdout);
        Running { child, base }
    });
    let app = TestApp::attach(running.base.clone(), dir.to_owned());
    (running, app)
}

/// The milliseconds since the epoch of a job's RFC 3339 timestamp.
fn millis(job: &Value, field: &str) -> u128 {
    let text = job[field]
        .as_str()
        .unwrap_or_else(|| panic!("no {field}: {job}"));
    humantime::parse_rfc3339(text)
        .unwrap()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis()
}

async fn submit_id(app: &TestApp, mission: &Value) -> String {
    app.submit(mission).await["id"].as_str().unwrap().to_owned()
}

async fn wait_status_running(app: &TestApp, id: &str) {
    app.wait_for_job(id, |job| job["status"] == "running").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_job_timeout_ends_the_worst_mission_of_every_planner_within_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let (running, app) = serve(dir.path(), &["--job-timeout", "2s"]).await;
    // Both slots work at once, as in service; the third job starts when one is free, and
    // its time runs from its start.
    let mut ids = Vec::new();
    for (planner, mission) in worst_missions() {
        ids.push((planner, submit_id(&app, &mission).await));
    }
    for (planner, id) in ids {
        let job = app.wait_finished(&id).await;
        assert_eq!(job["status"], "failed", "{planner}: {}", summary(&job));
        assert_eq!(
            job["error"]["type"], "urn:gaswarm:problem:job-timeout",
            "{planner}"
        );
        let ran = millis(&job, "finished_at") - millis(&job, "started_at");
        assert!(
            ran <= (TIMEOUT + SLACK).as_millis(),
            "{planner}: ran {ran} ms with a {TIMEOUT:?} timeout"
        );
        // The best plan found by then, which the independent checker accepts.
        check_result(&job);
    }
    let (status, _) = tokio::task::block_in_place(|| running.stop());
    assert!(status.success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancel_ends_the_worst_mission_of_every_planner_within_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    let (running, app) = serve(dir.path(), &[]).await;
    for (planner, mission) in worst_missions() {
        let id = submit_id(&app, &mission).await;
        wait_status_running(&app, &id).await;
        // Let it get into its search (the paper planner's first memetic step, the revisit
        // planner's first round of restarts) before the cancel.
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let asked = Instant::now();
        let answer = app.cancel(&id).await;
        assert!(
            answer.status().is_success(),
            "{planner}: {}",
            answer.status()
        );
        let job = app.wait_finished(&id).await;
        let took = asked.elapsed();
        assert_eq!(job["status"], "cancelled", "{planner}: {}", summary(&job));
        assert!(took <= SLACK, "{planner}: the cancel took {took:?}");
        assert_eq!(
            job["result"]["stats"]["stop_reason"], "cancelled",
            "{planner}"
        );
        check_result(&job);
    }
    let (status, _) = tokio::task::block_in_place(|| running.stop());
    assert!(status.success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shutdown_stops_the_worst_missions_promptly_and_queues_them_again() {
    let dir = tempfile::tempdir().unwrap();
    let (running, app) = serve(dir.path(), &[]).await;
    let missions = worst_missions();
    // The two slots run the paper and the revisit missions; the greedy one waits.
    let mut ids = Vec::new();
    for (_, mission) in &missions {
        ids.push(submit_id(&app, mission).await);
    }
    wait_status_running(&app, &ids[0]).await;
    wait_status_running(&app, &ids[1]).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let asked = Instant::now();
    let (status, stderr) = tokio::task::block_in_place(|| running.stop());
    let took = asked.elapsed();
    assert!(status.success(), "{stderr}");
    assert!(took <= SLACK, "the shutdown took {took:?}");
    assert_eq!(
        stderr
            .matches("job interrupted by shutdown, queued again")
            .count(),
        2,
        "{stderr}"
    );
    // Back on the same dir, nothing was lost: every job is queued or running again, on its
    // first attempt (a graceful stop gives the attempt back).
    let (running, app) = serve(dir.path(), &[]).await;
    for id in &ids {
        let job = app.job(id).await;
        assert!(
            matches!(job["status"].as_str(), Some("queued" | "running")),
            "{}",
            summary(&job)
        );
        assert!(job["attempts"].as_u64().unwrap() <= 1, "{}", summary(&job));
    }
    let (status, _) = tokio::task::block_in_place(|| running.stop());
    assert!(status.success());
}
