//! A full disk under a running server, on the real binary: the data dir is a 32 MiB tmpfs
//! (mounting one needs root, as the test container has; without it the test fails), filled
//! to the last byte while jobs are queued and running. `/readyz` goes 503, submissions get
//! 503 with `Retry-After`, the server keeps running, no accepted job is lost, and once room
//! is freed it is ready again and every job finishes. (A read-only store cannot be made this
//! way: `chmod` is ignored by root and does not change a file the server holds open, and the
//! kernel refuses to remount a file system read-only while a file on it is open for writing.)

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use serde_json::{Value, json};

use crate::helpers::{TestApp, endless_mission, listening_base};

/// A tmpfs mounted for the test, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, size: &str) -> Tmpfs {
        let status = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir)
            .status()
            .expect("mount runs");
        assert!(
            status.success(),
            "cannot mount a tmpfs on {} (this test needs root): {status}",
            dir.display()
        );
        Tmpfs(dir.to_owned())
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// The server, killed when dropped.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn small() -> Value {
    json!({ "map": { "rows": [".....", ".....", ".....", "....."] }, "uavs": 2, "planner": "greedy" })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_makes_the_server_unready_and_loses_no_accepted_job() {
    let mount = tempfile::tempdir().unwrap();
    let _tmpfs = Tmpfs::mount(mount.path(), "32m");
    let data = mount.path().join("data");
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaswarm"))
        .args(["serve", "--addr", "127.0.0.1:0", "--workers", "1"])
        // No reserve: the store itself meets the full disk (the reserve's 507 is tested in
        // tests/it/tenants.rs).
        .args(["--min-free-disk", "0", "--shutdown-grace-secs", "1"])
        .arg("--data-dir")
        .arg(&data)
        .env("RUST_LOG", "warn")
        .env_remove("GASWARM_API_TOKENS")
        .env_remove("GASWARM_API_TOKEN_FILE")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the gaswarm binary starts");
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    let base = listening_base(&mut stdout);
    let mut server = Server(child);
    let app = TestApp::attach(base, data.clone());
    assert_eq!(
        app.client
            .get(app.url("/readyz"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );

    // One job runs (until cancelled) and three wait behind it on the one worker.
    let endless = app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_running(&endless).await;
    let mut ids = vec![endless.clone()];
    for _ in 0..3 {
        ids.push(
            app.submit(&small()).await["id"]
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }

    // Fill the disk to its last byte.
    let filler = mount.path().join("filler");
    let mut file = std::fs::File::create(&filler).unwrap();
    let chunk = vec![0u8; 64 * 1024];
    let mut written = 0u64;
    loop {
        match file.write(&chunk) {
            Ok(0) => break,
            Ok(n) => written += n as u64,
            Err(err) => {
                assert_eq!(err.raw_os_error(), Some(libc::ENOSPC), "{err}");
                break;
            }
        }
    }
    drop(file);
    println!("filled the disk with {} KiB", written / 1024);

    // Not ready, and every submission refused with 503 and Retry-After; the server runs on.
    let mut refused = 0;
    for _ in 0..3 {
        let ready = app.client.get(app.url("/readyz")).send().await.unwrap();
        assert_eq!(ready.status(), 503);
        let answer = app.post_json("/v1/jobs", &small()).await;
        assert_eq!(answer.status(), 503);
        assert!(answer.headers().contains_key("retry-after"));
        refused += 1;
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    assert!(
        server.0.try_wait().unwrap().is_none(),
        "the server still runs"
    );
    // Every accepted job is still there, where it was.
    for id in &ids {
        let job = app.job(id).await;
        let expected = if *id == endless { "running" } else { "queued" };
        assert_eq!(job["status"], expected, "{job}");
    }

    // Room again: ready, the waiting jobs run, the running one can be cancelled.
    std::fs::remove_file(&filler).unwrap();
    app.wait_until(|| async {
        app.client
            .get(app.url("/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 200)
    })
    .await;
    assert!(app.cancel(&endless).await.status().is_success());
    assert_eq!(app.wait_finished(&endless).await["status"], "cancelled");
    for id in &ids[1..] {
        assert_eq!(app.wait_finished(id).await["status"], "succeeded");
    }
    let later = app.submit(&small()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    assert_eq!(app.wait_finished(&later).await["status"], "succeeded");
    println!(
        "{refused} submissions refused while full; {} jobs kept and finished",
        ids.len()
    );

    drop(server);
}
