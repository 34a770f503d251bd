//! Export memory on the real binary: the exports of the largest plan the default limits admit,
//! asked for 32 times at once by GET and 32 times by HEAD each, are rendered once, served
//! byte for byte alike, and keep the server's peak memory under a stated bound.
//!
//! Memory is not wall-clock time: this bound is asserted. The figures are printed.

use std::collections::HashMap;
use std::io::BufReader;
use std::path::Path;
use std::process::{Command, Stdio};

use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use crate::helpers::{TestApp, listening_base};
use crate::startup::Running;

/// How often each export is asked for at once, by GET and by HEAD each.
const AT_ONCE: usize = 32;

/// The most the server's peak resident memory (VmHWM) may reach while serving them, in
/// MiB: the server's own memory, the stored job read and parsed once per render, and at
/// most two renders at once (two workers), each well under 100 MiB for this plan.
const PEAK_BOUND_MIB: u64 = 400;

/// A 1,000 x 1,000 map whose free cells are a 500 x 500 square (250,000, the most the
/// default limits admit) and whose other cells are obstacles, with a georeference of 1 m
/// cells, planned by the greedy planner with 16 UAVs.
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
    json!({
        "map": { "rows": rows },
        "uavs": 16,
        "planner": "greedy",
        "geo": { "origin": { "lat": 47.3977, "lon": 8.5456 }, "cell_size_m": 1, "altitude_m": 25, "speed_m_s": 4 },
    })
}

fn serve(dir: &Path) -> (Running, TestApp) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
        .args(["serve", "--addr", "127.0.0.1:0", "--workers", "2"])
        // Every request below on its own connection from one address.
        .args(["--max-connections", "600", "--max-connections-per-peer", "600"])
        .arg("--data-dir")
        .arg(dir)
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
    let app = TestApp::attach(base.clone(), dir.to_owned());
    (Running { child, base }, app)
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
        format!("{:x}", Sha256::digest(&body)),
        body.len(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_export_of_the_largest_plan_asked_at_once_is_rendered_once_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let (running, app) = tokio::task::block_in_place(|| serve(dir.path()));
    let id = app.submit(&largest_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{}", job["error"]);
    let (status, _) = tokio::task::block_in_place(|| running.stop());
    assert!(status.success());
    // A fresh server on the same store, so the planning's own peak is not in the figure.
    let (running, app) = tokio::task::block_in_place(|| serve(dir.path()));
    let pid = running.child.id();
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
    let (status, _) = tokio::task::block_in_place(|| running.stop());
    assert!(status.success());
}
