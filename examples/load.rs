//! A bounded load test on loopback against a running `gaswarm serve`: submits small missions
//! from many concurrent clients while they also poll job status, waits for every accepted
//! job, re-checks each plan with the independent checker, and prints the figures (accepted,
//! rejected with 429/503, latencies, the server's workers and queue capacity from `/metrics`,
//! and its peak memory when given its pid).
//!
//! `tests/load/run.sh` starts the server on port 0 with a temporary data dir, runs this
//! against it and stops it:
//!
//! ```sh
//! tests/load/run.sh                          # 2000 missions, 50 clients, 2 workers, queue 64
//! tests/load/run.sh --jobs 200 --clients 10  # --workers N --queue-capacity N go to the server
//! cargo run --profile test --example load -- --url http://127.0.0.1:8080 --server-pid PID
//! ```
//!
//! It stops by itself: every wait has a deadline.
//! Exits non-zero when a job is lost, fails, or returns a plan the checker refuses.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use gaswarm::plan::check::check_plan;
use gaswarm::wire::{CreateJobRequest, PlanView, plan_from_view};
use serde_json::{Value, json};
use tokio::sync::Mutex;

struct Args {
    /// The server's base URL, `http://ADDR`.
    url: String,
    /// The server's process id, to read its peak memory; none: "unknown".
    server_pid: Option<u32>,
    jobs: usize,
    clients: usize,
}

fn args() -> Args {
    let mut url = None;
    let mut args = Args {
        url: String::new(),
        server_pid: None,
        jobs: 2000,
        clients: 50,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--url" => url = Some(value.trim_end_matches('/').to_owned()),
            "--server-pid" => args.server_pid = Some(value.parse().expect("--server-pid PID")),
            "--jobs" => args.jobs = value.parse().expect("--jobs N"),
            "--clients" => args.clients = value.parse().expect("--clients N"),
            other => panic!("unknown flag {other}"),
        }
    }
    args.url =
        url.expect("--url http://ADDR of a running gaswarm serve (tests/load/run.sh starts one)");
    args
}

/// Mission `n`: a small map that varies with `n`, 1 to 3 UAVs, the greedy or revisit planner.
fn mission(n: usize) -> Value {
    let height = 3 + n % 4;
    let width = 4 + (n / 4) % 4;
    let rows: Vec<String> = (0..height)
        .map(|row| {
            (0..width)
                .map(|col| {
                    // A few obstacles inside, never on the corners (the default starts).
                    if row > 0
                        && row + 1 < height
                        && col > 0
                        && col + 1 < width
                        && (row * 7 + col * 3 + n).is_multiple_of(5)
                    {
                        '#'
                    } else {
                        '.'
                    }
                })
                .collect()
        })
        .collect();
    let planner = if n.is_multiple_of(10) {
        "revisit"
    } else {
        "greedy"
    };
    json!({
        "map": { "rows": rows },
        "uavs": 1 + n % 3,
        "planner": planner,
        "revisit": if planner == "revisit" { json!({ "restarts": 1, "budget": 200 }) } else { json!({}) },
        "label": format!("load-{n}")
    })
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    if sorted.is_empty() {
        return Duration::ZERO;
    }
    let idx = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[idx]
}

fn vm_hwm_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The value of an unlabelled Prometheus sample `name` in a `/metrics` body.
fn metric(body: &str, name: &str) -> Option<f64> {
    body.lines()
        .find_map(|line| line.strip_prefix(name)?.strip_prefix(' '))
        .and_then(|value| value.trim().parse().ok())
}

#[derive(Default)]
struct Tally {
    post: Vec<Duration>,
    get: Vec<Duration>,
    accepted: Vec<(usize, String)>,
    rejected_429: usize,
    rejected_503: usize,
    other: Vec<String>,
}

#[tokio::main]
async fn main() {
    let args = args();
    let deadline = Instant::now() + Duration::from_secs(600);
    let base = args.url.clone();
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(30))
        .pool_max_idle_per_host(args.clients)
        .build()
        .unwrap();
    while client.get(format!("{base}/readyz")).send().await.is_err() {
        assert!(Instant::now() < deadline, "the server never got ready");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let metrics = match client.get(format!("{base}/metrics")).send().await {
        Ok(r) => r.text().await.unwrap_or_default(),
        Err(_) => String::new(),
    };
    let server = match (
        metric(&metrics, "gaswarm_workers"),
        metric(&metrics, "gaswarm_queue_capacity"),
    ) {
        (Some(workers), Some(capacity)) => format!("{workers} workers, queue capacity {capacity}"),
        _ => "unknown (no /metrics)".to_owned(),
    };

    let started = Instant::now();
    let next = Arc::new(AtomicUsize::new(0));
    let tally = Arc::new(Mutex::new(Tally::default()));
    let mut clients = Vec::new();
    for _ in 0..args.clients {
        let (client, base, next, tally) = (
            client.clone(),
            base.clone(),
            Arc::clone(&next),
            Arc::clone(&tally),
        );
        let jobs = args.jobs;
        clients.push(tokio::spawn(async move {
            let mut mine: Vec<String> = Vec::new();
            loop {
                let n = next.fetch_add(1, Ordering::Relaxed);
                if n >= jobs {
                    return;
                }
                let body = mission(n);
                // Resubmit a refused mission after a short pause: a client that honours
                // Retry-After would wait longer; this one keeps the pressure on.
                loop {
                    assert!(Instant::now() < deadline, "the load run took too long");
                    let sent = Instant::now();
                    let response = client
                        .post(format!("{base}/v1/jobs"))
                        .json(&body)
                        .send()
                        .await;
                    let took = sent.elapsed();
                    let mut tally = tally.lock().await;
                    tally.post.push(took);
                    match response {
                        Ok(r) if r.status() == 202 => {
                            let job: Value = r.json().await.unwrap_or_default();
                            let id = job["id"].as_str().unwrap_or_default().to_owned();
                            tally.accepted.push((n, id.clone()));
                            mine.push(id);
                            break;
                        }
                        Ok(r) if r.status() == 429 || r.status() == 503 => {
                            if r.status() == 429 {
                                tally.rejected_429 += 1;
                            } else {
                                tally.rejected_503 += 1;
                            }
                            assert!(
                                r.headers().contains_key("retry-after"),
                                "a refusal without Retry-After"
                            );
                            drop(tally);
                            tokio::time::sleep(Duration::from_millis(25)).await;
                        }
                        Ok(r) => {
                            tally.other.push(format!("POST {}", r.status()));
                            break;
                        }
                        Err(err) => {
                            tally.other.push(format!("POST error {err}"));
                            break;
                        }
                    }
                }
                // A status poll of one of this client's jobs.
                if let Some(id) = mine.get(n % mine.len().max(1)) {
                    let sent = Instant::now();
                    let response = client.get(format!("{base}/v1/jobs/{id}")).send().await;
                    let took = sent.elapsed();
                    let mut tally = tally.lock().await;
                    tally.get.push(took);
                    match response {
                        Ok(r) if r.status() == 200 => {}
                        Ok(r) => tally.other.push(format!("GET {}", r.status())),
                        Err(err) => tally.other.push(format!("GET error {err}")),
                    }
                }
            }
        }));
    }
    for handle in clients {
        handle.await.expect("a client task");
    }
    let submit_time = started.elapsed();

    // Every accepted job must finish with a plan the checker accepts.
    let mut tally = Arc::try_unwrap(tally).ok().unwrap().into_inner();
    let mut lost = Vec::new();
    let mut checked = 0usize;
    for (n, id) in &tally.accepted {
        let job = loop {
            let job: Value = match client.get(format!("{base}/v1/jobs/{id}")).send().await {
                Ok(r) => r.json().await.unwrap_or_default(),
                Err(_) => Value::Null,
            };
            if matches!(
                job["status"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            ) {
                break job;
            }
            if Instant::now() > deadline {
                break job;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        };
        if job["status"] != "succeeded" {
            lost.push(format!("job {id} (mission {n}): {}", job["status"]));
            continue;
        }
        let request: CreateJobRequest = serde_json::from_value(job["request"].clone()).unwrap();
        let input = request.to_input().expect("a stored request is valid");
        let view: PlanView = serde_json::from_value(job["result"].clone()).expect("a plan");
        let plan = plan_from_view(&view, input.mission.grid().n_free()).unwrap();
        match check_plan(&input.mission, &plan) {
            Ok(_) if view.covered => checked += 1,
            Ok(_) => lost.push(format!("job {id}: not covered")),
            Err(violation) => lost.push(format!("job {id}: {violation}")),
        }
    }
    let total_time = started.elapsed();
    let hwm = args.server_pid.and_then(vm_hwm_kib);

    tally.post.sort();
    tally.get.sort();
    let ms = |d: Duration| format!("{:.1} ms", d.as_secs_f64() * 1000.0);
    println!("| figure | value |");
    println!("|---|---|");
    println!("| missions | {} from {} clients |", args.jobs, args.clients);
    println!("| server | {server} |");
    println!("| accepted (202) | {} |", tally.accepted.len());
    println!(
        "| refused, 429 / 503 (then retried) | {} / {} |",
        tally.rejected_429, tally.rejected_503
    );
    println!("| other answers | {} |", tally.other.len());
    println!(
        "| POST /v1/jobs p50 / p99 / max | {} / {} / {} |",
        ms(percentile(&tally.post, 0.5)),
        ms(percentile(&tally.post, 0.99)),
        ms(percentile(&tally.post, 1.0))
    );
    println!(
        "| GET /v1/jobs/{{id}} p50 / p99 / max ({} polls) | {} / {} / {} |",
        tally.get.len(),
        ms(percentile(&tally.get, 0.5)),
        ms(percentile(&tally.get, 0.99)),
        ms(percentile(&tally.get, 1.0))
    );
    println!(
        "| all submitted after | {:.1} s |",
        submit_time.as_secs_f64()
    );
    println!(
        "| all finished and checked after | {:.1} s |",
        total_time.as_secs_f64()
    );
    println!(
        "| finished with a valid covering plan | {checked} of {} |",
        tally.accepted.len()
    );
    println!(
        "| server peak memory (VmHWM) | {} |",
        hwm.map_or("unknown".to_owned(), |kib| format!(
            "{:.1} MiB",
            kib as f64 / 1024.0
        ))
    );
    for line in tally.other.iter().take(10).chain(lost.iter().take(10)) {
        eprintln!("{line}");
    }
    if !lost.is_empty() || !tally.other.is_empty() || tally.accepted.len() != args.jobs {
        eprintln!(
            "FAILED: {} lost or bad jobs, {} unexpected answers",
            lost.len(),
            tally.other.len()
        );
        std::process::exit(1);
    }
}
