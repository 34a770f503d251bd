//! A bounded load test on loopback: starts the `gaswarm` binary on a fresh data dir, submits
//! small missions from many concurrent clients while they also poll job status, waits for
//! every accepted job, re-checks each plan with the independent checker, and prints the
//! figures (accepted, rejected with 429/503, latencies, the server's peak memory).
//!
//! ```sh
//! scripts/load.sh                       # 2000 missions, 50 clients
//! cargo run --profile test --example load -- --jobs 200 --clients 10
//! ```
//!
//! It stops by itself: every wait has a deadline, and the server is stopped at the end.
//! Exits non-zero when a job is lost, fails, or returns a plan the checker refuses.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use gaswarm::plan::check::check_plan;
use gaswarm::wire::{CreateJobRequest, PlanView, plan_from_view};
use serde_json::{Value, json};
use tokio::sync::Mutex;

struct Args {
    bin: String,
    jobs: usize,
    clients: usize,
    queue_capacity: usize,
    workers: usize,
}

fn args() -> Args {
    let mut args = Args {
        bin: std::env::var("GASWARM_BIN").unwrap_or_else(|_| "target/debug/gaswarm".to_owned()),
        jobs: 2000,
        clients: 50,
        queue_capacity: 64,
        workers: 2,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--bin" => args.bin = value,
            "--jobs" => args.jobs = value.parse().expect("--jobs N"),
            "--clients" => args.clients = value.parse().expect("--clients N"),
            "--queue-capacity" => args.queue_capacity = value.parse().expect("--queue-capacity N"),
            "--workers" => args.workers = value.parse().expect("--workers N"),
            other => panic!("unknown flag {other}"),
        }
    }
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
    let data_dir = tempfile::tempdir().expect("a temp dir");
    let mut child = Command::new(&args.bin)
        .args(["serve", "--addr", "127.0.0.1:0"])
        .args(["--workers", &args.workers.to_string()])
        .args(["--queue-capacity", &args.queue_capacity.to_string()])
        .arg("--data-dir")
        .arg(data_dir.path())
        // tower-http's trace layer logs every 5xx, the expected 503s of a full queue
        // included, at ERROR; those lines are noise here (the refusals are counted below).
        .env("RUST_LOG", "warn,tower_http::trace::on_failure=off")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|err| panic!("cannot start {}: {err}", args.bin));
    let pid = child.id();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout
        .read_line(&mut line)
        .expect("the server prints its address");
    let base = line
        .trim()
        .strip_prefix("gaswarm listening on ")
        .expect("an address")
        .to_owned();
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(30))
        .pool_max_idle_per_host(args.clients)
        .build()
        .unwrap();
    while client.get(format!("{base}/readyz")).send().await.is_err() {
        assert!(Instant::now() < deadline, "the server never got ready");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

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
    let hwm = vm_hwm_kib(pid);
    // SIGTERM: a graceful stop.
    #[cfg(unix)]
    unsafe {
        libc::kill(pid as i32, libc::SIGTERM);
    }
    let _ = child.wait();

    tally.post.sort();
    tally.get.sort();
    let ms = |d: Duration| format!("{:.1} ms", d.as_secs_f64() * 1000.0);
    println!("| figure | value |");
    println!("|---|---|");
    println!("| missions | {} from {} clients |", args.jobs, args.clients);
    println!(
        "| server | {} workers, queue capacity {} |",
        args.workers, args.queue_capacity
    );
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
