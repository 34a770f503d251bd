//! Service settings: everything `gaswarm serve` takes from flags and `GASWARM_*` variables,
//! with the defaults in one place.

use std::path::PathBuf;
use std::time::Duration;

use crate::jobs::JobsConfig;

/// Settings of a server.
#[derive(Clone, Debug)]
pub struct Settings {
    pub jobs: JobsConfig,
    /// Where the SQLite store lives.
    pub data_dir: PathBuf,
    /// Origins allowed by CORS; empty turns CORS off.
    pub cors_origins: Vec<String>,
    /// How long each shutdown step may wait (running jobs, open connections).
    pub shutdown_grace: Duration,
    /// Largest accepted request body, in bytes.
    pub body_limit: usize,
    /// The `Retry-After` of a full queue, in seconds.
    pub retry_after_secs: u64,
}

pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";
pub const DEFAULT_QUEUE_CAPACITY: usize = 64;
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;
pub const DEFAULT_BODY_LIMIT: usize = 1024 * 1024;
/// Three bounded waits of this length stay inside Docker's default 10 s stop timeout.
pub const DEFAULT_SHUTDOWN_GRACE_SECS: u64 = 3;

impl Settings {
    /// The defaults, with `workers` threads and the store under `data_dir`.
    pub fn new(data_dir: PathBuf, workers: usize) -> Settings {
        Settings {
            jobs: JobsConfig {
                workers,
                parallel_jobs: None,
                queue_capacity: DEFAULT_QUEUE_CAPACITY,
                max_attempts: DEFAULT_MAX_ATTEMPTS,
            },
            data_dir,
            cors_origins: Vec::new(),
            shutdown_grace: Duration::from_secs(DEFAULT_SHUTDOWN_GRACE_SECS),
            body_limit: DEFAULT_BODY_LIMIT,
            retry_after_secs: 5,
        }
    }
}

/// One worker per core (at least one).
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}
