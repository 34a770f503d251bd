//! Starting the real binary: it refuses settings and data dirs it cannot serve safely, with
//! a message that says why, and warns about the risky ones it serves.

use std::io::{BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;

use crate::helpers::{DEADLINE, listening_base};

/// `gaswarm serve` on 127.0.0.1:0 with `data_dir` and the extra `args`, stdout and stderr
/// piped (so stderr is no terminal).
fn spawn_serve(data_dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_gaswarm"))
        .args(["serve", "--workers", "1", "--shutdown-grace-secs", "1"])
        .arg("--data-dir")
        .arg(data_dir)
        .args(args)
        .env("RUST_LOG", "info")
        .env_remove("GASWARM_API_TOKENS")
        .env_remove("GASWARM_API_TOKEN_FILE")
        .env_remove("GASWARM_ADDR")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the gaswarm binary starts")
}

/// Waits for `child` to exit, killing it and failing the test past [`DEADLINE`].
fn wait_exit(child: &mut Child) -> ExitStatus {
    let deadline = std::time::Instant::now() + DEADLINE;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("the server did not exit within {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs a server that is expected to refuse to start: its exit status and its stderr.
pub(crate) fn refused_start(data_dir: &Path, args: &[&str]) -> (ExitStatus, String) {
    let mut child = spawn_serve(data_dir, args);
    let status = wait_exit(&mut child);
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    assert!(
        !stdout.contains("gaswarm listening"),
        "a refused server said it listens: {stdout}"
    );
    (status, stderr)
}

/// A server that started: the child and the base URL it printed.
pub(crate) struct Running {
    pub child: Child,
    pub base: String,
}

/// Starts a server and reads the address it prints once it serves.
pub(crate) fn start(data_dir: &Path, args: &[&str]) -> Running {
    let mut child = spawn_serve(data_dir, args);
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let base = listening_base(&mut stdout);
    Running { child, base }
}

impl Running {
    /// The status line of a `GET path`, asked once, with no retry.
    pub(crate) fn status_line(&self, path: &str) -> String {
        use std::io::Write;
        let addr = self
            .base
            .trim_start_matches("http://")
            .replace("0.0.0.0", "127.0.0.1");
        let mut stream = std::net::TcpStream::connect(&addr).unwrap();
        stream.set_read_timeout(Some(DEADLINE)).unwrap();
        write!(
            stream,
            "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut answer = String::new();
        let _ = stream.read_to_string(&mut answer);
        answer.lines().next().unwrap_or("").to_owned()
    }

    /// Stops the server with SIGTERM; its exit status and everything it logged.
    pub(crate) fn stop(mut self) -> (ExitStatus, String) {
        // The crate denies unsafe code, so the signal goes through kill(1): the pid is our
        // own child, not yet reaped.
        let sent = std::process::Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success(), "kill -TERM failed");
        let status = wait_exit(&mut self.child);
        let mut stderr = String::new();
        self.child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut stderr)
            .unwrap();
        (status, stderr)
    }
}

#[test]
fn a_token_file_without_a_token_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tokens");
    for text in ["", "# the tokens go here\n\n   \n# none yet\n"] {
        std::fs::write(&file, text).unwrap();
        let (status, stderr) = refused_start(
            &dir.path().join("data"),
            &[
                "--addr",
                "127.0.0.1:0",
                "--api-token-file",
                file.to_str().unwrap(),
            ],
        );
        assert!(!status.success(), "{status}: {stderr}");
        assert!(stderr.contains("holds no token"), "{stderr}");
        assert!(stderr.contains("refusing to start"), "{stderr}");
    }
}

#[test]
fn an_open_api_beyond_loopback_is_served_with_a_warning_and_plain_logs() {
    let dir = tempfile::tempdir().unwrap();
    let open = start(dir.path(), &["--addr", "0.0.0.0:0"]);
    // The address is printed once the server serves: the first request is answered.
    assert_eq!(open.status_line("/readyz"), "HTTP/1.1 200 OK");
    let (status, stderr) = open.stop();
    assert!(status.success(), "{status}: {stderr}");
    assert!(stderr.contains("THE API IS OPEN"), "{stderr}");
    // Logs to a pipe carry no colour codes.
    assert!(!stderr.contains('\u{1b}'), "{stderr:?}");

    // On loopback, or with a token, there is nothing to warn about.
    for args in [
        &["--addr", "127.0.0.1:0"][..],
        &["--addr", "0.0.0.0:0", "--api-token", "secret-1"][..],
    ] {
        let (status, stderr) = start(dir.path(), args).stop();
        assert!(status.success(), "{status}: {stderr}");
        assert!(!stderr.contains("THE API IS OPEN"), "{stderr}");
    }
}

#[test]
fn a_store_that_cannot_open_is_reported_before_any_address() {
    let dir = tempfile::tempdir().unwrap();
    let not_a_dir = dir.path().join("file");
    std::fs::write(&not_a_dir, "").unwrap();
    let (status, stderr) = refused_start(&not_a_dir, &["--addr", "127.0.0.1:0"]);
    assert!(!status.success(), "{status}: {stderr}");
    assert!(stderr.contains("data dir"), "{stderr}");
}

#[test]
fn a_second_server_on_the_same_data_dir_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let first = start(dir.path(), &["--addr", "127.0.0.1:0"]);
    let (status, stderr) = refused_start(dir.path(), &["--addr", "127.0.0.1:0"]);
    assert!(!status.success(), "{status}: {stderr}");
    assert!(
        stderr.contains("in use by another gaswarm server"),
        "{stderr}"
    );
    // The first is unharmed, and once it stops the dir is free again.
    assert_eq!(first.status_line("/readyz"), "HTTP/1.1 200 OK");
    let (status, stderr) = first.stop();
    assert!(status.success(), "{status}: {stderr}");
    let (status, stderr) = start(dir.path(), &["--addr", "127.0.0.1:0"]).stop();
    assert!(status.success(), "{status}: {stderr}");
}

#[test]
fn a_store_with_a_newer_schema_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let conn = rusqlite::Connection::open(dir.path().join("gaswarm.db")).unwrap();
    conn.execute_batch("PRAGMA user_version = 99").unwrap();
    drop(conn);
    let (status, stderr) = refused_start(dir.path(), &["--addr", "127.0.0.1:0"]);
    assert!(!status.success(), "{status}: {stderr}");
    assert!(stderr.contains("schema version is 99"), "{stderr}");
}

#[test]
fn a_store_that_starts_empty_after_holding_jobs_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    // A first run leaves a store (and its lock file) behind.
    let (status, stderr) = start(dir.path(), &["--addr", "127.0.0.1:0"]).stop();
    assert!(status.success(), "{status}: {stderr}");
    assert!(!stderr.contains("starting with no jobs"), "{stderr}");
    let db = dir.path().join("gaswarm.db");
    for damage in ["truncated", "deleted"] {
        match damage {
            "truncated" => std::fs::write(&db, "").unwrap(),
            _ => std::fs::remove_file(&db).unwrap(),
        }
        let (status, stderr) = start(dir.path(), &["--addr", "127.0.0.1:0"]).stop();
        assert!(status.success(), "{status}: {stderr}");
        assert!(
            stderr.contains("starting with no jobs"),
            "{damage}: {stderr}"
        );
    }
}
