//! Export memory on the real binary: the exports of the largest plan the default limits admit,
//! asked for 32 times at once by GET and 32 times by HEAD each, are rendered once, served
//! byte for byte alike, and keep the server's peak memory under a stated bound.
//!
//! Memory is not wall-clock time: this bound is asserted. The figures are printed.

use std::collections::HashMap;
use std::io::BufReader;
use std::path::Path;
use std::process::{Child, Command, Stdio};

use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use crate::helpers::{TestApp, listening_base};

/// How often each export is asked for at once, by GET and by HEAD each.
const AT_ONCE: usize = 32;

/// The most the server's peak resident memory (VmHWM) may reach while serving them, in
/// MiB: the server's own memory, the stored job read and parsed once per render, and at
/// most two renders at once (two workers), each well under 100 MiB for this plan.
const PEAK_BOUND_MIB: u64 = 400;

/// A 1,000 x 1,000 map whose free cells are a 500 x 500 square (250,000, the most the
/// default limits admit) and whose other cells are obstacles, with a georeference of 1 m
/// cells near the equator (where the tangent plane is accurate over the whole grid), planned by the greedy planner with 16 UAVs starting along its top row.
fn largest_mission() -> Value {
    let rows: Vec<String> = (0..1000)
        .map(|row| {
            if row < 500 {
                format!("{}{}", ".".repeat(500), "#".repeat(500))
            } else {
                "#".repeat(1000)
            }
        })
        .collect();
    let starts: Vec<[usize; 2]> = (0..16).map(|uav| [0, uav * 31]).collect();
    json!({
        "map": { "rows": rows },
        "uavs": 16,
        "starts": starts,
        "planner": "greedy",
        "geo": { "origin": { "lat": 0.5, "lon": 8.5 }, "cell_size_m": 1, "altitude_m": 25, "speed_m_s": 4 },
    })
}

/// `gaswarm serve` on 127.0.0.1:0 and `dir`, logging into `log` (a pipe nobody reads would
/// fill and stall the server's logging).
fn serve(dir: &Path, log: &Path) -> (Child, TestApp) {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
        .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
        // Every request below on its own connection from one address.
        .args([
            "--max-connections",
            "600",
            "--max-connections-per-peer",
            "600",
        ])
        .arg("--data-dir")
        .arg(dir)
        .env("RUST_LOG", "info")
        .env_remove("GASWARM_API_TOKENS")
        .env_remove("GASWARM_API_TOKEN_FILE")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .expect("the gaswarm binary starts");
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let base = listening_base(&mut stdout);
    let app = TestApp::attach(base, dir.to_owned());
    (child, app)
}

/// Stops the server with SIGTERM and asserts a clean exit.
fn stop(mut child: Child) {
    let sent = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = std::time::Instant::now() + crate::helpers::DEADLINE;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the server did not stop");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert!(status.success(), "{status}");
}

/// Kills the server if the test fails before it stops it.
struct KillOnDrop(Option<Child>);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        if let Some(child) = &mut self.0 {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// A `VmHWM` or `VmRSS` line of `/proc/PID/status`, in KiB.
fn memory_kib(pid: u32, field: &str) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|line| line.strip_prefix(field)?.strip_prefix(':'))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or_else(|| panic!("no {field} in /proc/{pid}/status"))
}

/// One answer: its status, content type, and the SHA-256 and length of its body.
async fn ask(
    client: reqwest::Client,
    method: reqwest::Method,
    url: String,
) -> (u16, String, String, usize) {
    let response = client
        .request(method, &url)
        .send()
        .await
        .unwrap_or_else(|err| panic!("{url}: {err}"));
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_owned())
        .unwrap_or_default();
    let body = response.bytes().await.unwrap();
    (
        status,
        content_type,
        Sha256::digest(&body)
            .iter()
            .map(|byte| format!("{byte:02x}"))
            .collect::<String>(),
        body.len(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_export_of_the_largest_plan_asked_at_once_is_rendered_once_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let logs = tempfile::tempdir().unwrap();
    let log = logs.path().join("server.log");
    let (child, app) = tokio::task::block_in_place(|| serve(dir.path(), &log));
    let mut guard = KillOnDrop(Some(child));
    let id = app.submit(&largest_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{}", job["error"]);
    tokio::task::block_in_place(|| stop(guard.0.take().unwrap()));
    // A fresh server on the same store, so the planning's own peak is not in the figure.
    let (child, app) = tokio::task::block_in_place(|| serve(dir.path(), &log));
    let pid = child.id();
    guard.0 = Some(child);
    let before_kib = memory_kib(pid, "VmHWM");

    let exports = [
        "plan.svg",
        "plan.geojson",
        "plan.kml",
        "missions.zip",
        "uavs/0/mission.plan",
        "uavs/15/mission.waypoints",
    ];
    // One connection per request: no pooling, every request at once.
    let client = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .build()
        .unwrap();
    let started = std::time::Instant::now();
    let mut asked = Vec::new();
    for export in exports {
        let url = app.url(&format!("/v1/jobs/{id}/{export}"));
        for _ in 0..AT_ONCE {
            for method in [reqwest::Method::GET, reqwest::Method::HEAD] {
                let task = tokio::spawn(ask(client.clone(), method.clone(), url.clone()));
                asked.push((export, method, task));
            }
        }
    }
    let mut bodies: HashMap<&str, (String, usize)> = HashMap::new();
    for (export, method, task) in asked {
        let (status, content_type, digest, len) = task.await.unwrap();
        assert_eq!(status, 200, "{method} {export}");
        assert!(!content_type.is_empty(), "{method} {export}");
        if method == reqwest::Method::HEAD {
            assert_eq!(len, 0, "HEAD {export} has no body");
            continue;
        }
        let first = bodies.entry(export).or_insert((digest.clone(), len));
        assert_eq!(
            *first,
            (digest, len),
            "GET {export}: every answer the same bytes"
        );
    }
    let took = started.elapsed();
    let peak_kib = memory_kib(pid, "VmHWM");
    let rss_kib = memory_kib(pid, "VmRSS");

    // Each export was rendered once: one kept file per export.
    let kept = std::fs::read_dir(dir.path().join("exports"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|entry| entry.file_name().to_string_lossy().ends_with(".export"))
        .count();
    assert_eq!(kept, exports.len(), "one kept file per export");

    // The picture of a 1,000,000-cell map is the simplified one.
    let svg = reqwest::get(app.url(&format!("/v1/jobs/{id}/plan.svg")))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(svg.contains("class=\"simplified-note\""));
    roxmltree::Document::parse(&svg).expect("the simplified SVG is well formed");

    println!(
        "{} requests ({AT_ONCE} GET and {AT_ONCE} HEAD of each of {} exports) in {:.2} s",
        exports.len() * AT_ONCE * 2,
        exports.len(),
        took.as_secs_f64()
    );
    for export in exports {
        println!("  {export}: {} bytes", bodies[export].1);
    }
    println!(
        "server VmHWM: {:.1} MiB at start, {:.1} MiB after (VmRSS {:.1} MiB); bound {PEAK_BOUND_MIB} MiB",
        before_kib as f64 / 1024.0,
        peak_kib as f64 / 1024.0,
        rss_kib as f64 / 1024.0
    );
    assert!(
        peak_kib / 1024 < PEAK_BOUND_MIB,
        "peak {} MiB past the bound",
        peak_kib / 1024
    );
    tokio::task::block_in_place(|| stop(guard.0.take().unwrap()));
}
