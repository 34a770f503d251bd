//! Service settings: everything `gaswarm serve` takes from flags and `GASWARM_*` variables,
//! with the defaults in one place.

use std::path::PathBuf;
use std::time::Duration;

use crate::jobs::{DatabaseUrl, JobsConfig};

/// Settings of a server.
#[derive(Clone, Debug)]
pub struct Settings {
    pub jobs: JobsConfig,
    /// Where the SQLite store lives.
    pub data_dir: PathBuf,
    /// The PostgreSQL store shared by replicas; `None`: SQLite under `data_dir`.
    pub database: Option<DatabaseUrl>,
    /// Origins allowed by CORS; empty turns CORS off.
    pub cors_origins: Vec<String>,
    /// How long each shutdown step may wait (running jobs, open connections).
    pub shutdown_grace: Duration,
    /// Largest accepted request body, in bytes.
    pub body_limit: usize,
    /// The `Retry-After` of a full queue, in seconds.
    pub retry_after_secs: u64,
    /// Bearer tokens that open `/v1`; empty leaves the API open. Never logged: the
    /// `Debug` of [`ApiToken`] hides it.
    pub api_tokens: Vec<ApiToken>,
    /// `/metrics` needs no token even when tokens are set.
    pub metrics_public: bool,
    /// Work limits of one mission.
    pub limits: crate::wire::Limits,
    /// Event streams open at once; more get 429 with `Retry-After`.
    pub max_event_streams: usize,
    /// Event streams one client may hold open at once.
    pub max_event_streams_per_client: usize,
    /// Missions one client (or, with an open API, one peer address) may submit a minute;
    /// more get 429 with `Retry-After`. `None`: no limit.
    pub max_submissions_per_minute: Option<std::num::NonZeroU32>,
    /// Bounds on connections: timeouts, counts and the header size.
    pub connections: ConnectionLimits,
    /// The most bytes the rendered exports of finished jobs may take on disk; 0 keeps none
    /// (every export is rendered on every request).
    pub export_cache_bytes: u64,
    /// Maps of more cells than this get a simplified `plan.svg` (runs of cells, no per-cell
    /// marks), so a picture's size follows its runs rather than its cells.
    pub max_svg_detail_cells: usize,
    /// Webhooks: the secret, the allowed hosts, the retries.
    pub webhooks: crate::webhook::WebhookConfig,
}

/// What one client connection may hold, and for how long.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConnectionLimits {
    /// Time to send a whole request head; it also bounds how long a kept-alive connection
    /// may sit idle between requests. A connection past it is closed.
    pub header_timeout: Duration,
    /// Time to send a whole request body, from the end of its head; past it the request fails.
    pub body_timeout: Duration,
    /// Connections open at once, all peers together; beyond it a new connection gets 503 and is
    /// closed. Keep it below the process's file-descriptor limit.
    pub max_connections: usize,
    /// Connections open at once from one IP address.
    pub max_connections_per_peer: usize,
    /// Largest request head (request line and headers), in bytes; at least 8 KiB.
    pub max_header_bytes: usize,
}

/// Ten seconds: a request head is one packet for every real client.
pub const DEFAULT_HEADER_TIMEOUT_SECS: u64 = 10;
/// One minute for the 1 MiB body limit: over 17 KB/s.
pub const DEFAULT_BODY_TIMEOUT_SECS: u64 = 60;
/// Half of the usual 1,024 file descriptors of a container, leaving room for the store.
pub const DEFAULT_MAX_CONNECTIONS: usize = 512;
pub const DEFAULT_MAX_CONNECTIONS_PER_PEER: usize = 64;
/// Twice what the API needs (a token, an idempotency key and the usual headers).
pub const DEFAULT_MAX_HEADER_BYTES: usize = 16 * 1024;
/// Hyper's smallest read buffer: a head limit below it is raised to it.
pub const MIN_MAX_HEADER_BYTES: usize = 8 * 1024;

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            header_timeout: Duration::from_secs(DEFAULT_HEADER_TIMEOUT_SECS),
            body_timeout: Duration::from_secs(DEFAULT_BODY_TIMEOUT_SECS),
            max_connections: DEFAULT_MAX_CONNECTIONS,
            max_connections_per_peer: DEFAULT_MAX_CONNECTIONS_PER_PEER,
            max_header_bytes: DEFAULT_MAX_HEADER_BYTES,
        }
    }
}

/// A bearer token, with a `Debug` that does not show it, and the client it names.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiToken {
    /// The secret.
    pub token: String,
    /// The client's name (its jobs are its own); `None`: the client is known by a digest of
    /// the token.
    pub client: Option<String>,
    /// An operator: sees and cancels every client's jobs.
    pub admin: bool,
}

impl std::fmt::Debug for ApiToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ApiToken")
            .field("token", &"<redacted>")
            .field("client", &self.client)
            .field("admin", &self.admin)
            .finish()
    }
}

/// The longest client name in a token file.
pub const MAX_CLIENT_NAME_CHARS: usize = 64;

impl ApiToken {
    fn secret(text: &str) -> Result<String, String> {
        if text.is_empty() || !text.bytes().all(|b| b.is_ascii_graphic()) {
            return Err("a token is one or more visible ASCII characters".to_owned());
        }
        Ok(text.to_owned())
    }

    /// One line of a token file: `TOKEN`, `NAME TOKEN` or `NAME TOKEN admin`, fields
    /// separated by blanks. A name is 1 to 64 letters, digits, `.`, `_` or `-`, starting
    /// with a letter.
    ///
    /// # Errors
    /// Naming the field at fault.
    pub fn from_line(line: &str) -> Result<ApiToken, String> {
        let fields: Vec<&str> = line.split_ascii_whitespace().collect();
        let (name, token, admin) = match fields.as_slice() {
            [token] => (None, *token, false),
            [name, token] => (Some(*name), *token, false),
            [name, token, "admin"] => (Some(*name), *token, true),
            [_, _, role] => {
                return Err(format!(
                    "the third field is {role:?}; the only role is \"admin\""
                ));
            }
            _ => {
                return Err(
                    "write TOKEN, NAME TOKEN or NAME TOKEN admin, separated by blanks".to_owned(),
                );
            }
        };
        if let Some(name) = name {
            let valid = name.len() <= MAX_CLIENT_NAME_CHARS
                && name.starts_with(|c: char| c.is_ascii_alphabetic())
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
            // 16 hex digits are the id of an unnamed token's client.
            let like_unnamed = name.len() == 16 && name.bytes().all(|b| b.is_ascii_hexdigit());
            if !valid || like_unnamed {
                return Err(format!(
                    "the client name {name:?} is not 1 to {MAX_CLIENT_NAME_CHARS} letters, digits, \
                     '.', '_' or '-' starting with a letter (and not 16 hex digits)"
                ));
            }
        }
        Ok(ApiToken {
            token: ApiToken::secret(token)?,
            client: name.map(str::to_owned),
            admin,
        })
    }
}

/// The first token given twice with different clients or roles, if any: the same secret
/// cannot be two clients.
pub fn conflicting_token(tokens: &[ApiToken]) -> Option<&ApiToken> {
    tokens.iter().enumerate().find_map(|(idx, token)| {
        tokens[..idx]
            .iter()
            .any(|earlier| {
                earlier.token == token.token
                    && (earlier.client != token.client || earlier.admin != token.admin)
            })
            .then_some(token)
    })
}

/// `--api-token` and `GASWARM_API_TOKENS`: bare tokens, each its own unnamed client.
impl std::str::FromStr for ApiToken {
    type Err = String;

    fn from_str(text: &str) -> Result<ApiToken, String> {
        Ok(ApiToken {
            token: ApiToken::secret(text.trim())?,
            client: None,
            admin: false,
        })
    }
}

pub const DEFAULT_ADDR: &str = "127.0.0.1:8080";
/// Relative to the working directory; the container image sets `/data`, its volume.
pub const DEFAULT_DATA_DIR: &str = "./data";
pub const DEFAULT_QUEUE_CAPACITY: usize = 64;
/// Half the queue: one client alone can never fill it.
pub const DEFAULT_MAX_QUEUED_PER_CLIENT: usize = DEFAULT_QUEUE_CAPACITY / 2;
/// Ten a second on average, with the minute's worth as the burst.
pub const DEFAULT_MAX_SUBMISSIONS_PER_MINUTE: u32 = 600;
/// The store may grow to this (its database and write-ahead log together); past it, new
/// missions get 507 until retention frees room.
pub const DEFAULT_MAX_STORE_BYTES: u64 = 4 << 30;
/// New missions get 507 when the data dir's disk has less free than this, well before it
/// is full, so running jobs can still write their results.
pub const DEFAULT_MIN_FREE_DISK_BYTES: u64 = 512 << 20;
/// An eighth of the streams: one client alone can never take them all.
pub const DEFAULT_MAX_EVENT_STREAMS_PER_CLIENT: usize = DEFAULT_MAX_EVENT_STREAMS / 8;
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;
/// The rendered exports kept on disk: a few hundred large plans' files.
pub const DEFAULT_EXPORT_CACHE_BYTES: u64 = 1 << 30;
/// 200 x 200 cells: the largest map whose `plan.svg` draws every cell (about 10 MB).
pub const DEFAULT_MAX_SVG_DETAIL_CELLS: usize = crate::export::svg::DEFAULT_MAX_DETAILED_CELLS;
pub const DEFAULT_BODY_LIMIT: usize = 1024 * 1024;

/// The estimated memory of all running jobs together, in MiB (`--jobs-memory`): two jobs
/// at the default `--max-job-memory`.
pub const DEFAULT_MEMORY_BUDGET_MIB: u32 = 2048;
/// One hour: a run of the paper's largest setting takes minutes on a few cores.
pub const DEFAULT_JOB_TIMEOUT_SECS: u64 = 3600;
/// Seven days: well past the 24 h clients are told results stay.
pub const DEFAULT_RETENTION_SECS: u64 = 7 * 24 * 3600;
pub const DEFAULT_MAX_EVENT_STREAMS: usize = 256;
/// A replica that stops renewing its claims (it died or hung) loses them after this long.
pub const DEFAULT_LEASE_SECS: u64 = 30;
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
                max_queued_per_client: DEFAULT_MAX_QUEUED_PER_CLIENT,
                max_running_per_client: usize::MAX,
                max_store_bytes: DEFAULT_MAX_STORE_BYTES,
                min_free_disk_bytes: DEFAULT_MIN_FREE_DISK_BYTES,
                max_attempts: DEFAULT_MAX_ATTEMPTS,
                job_timeout: Some(Duration::from_secs(DEFAULT_JOB_TIMEOUT_SECS)),
                retention: Some(Duration::from_secs(DEFAULT_RETENTION_SECS)),
                retention_interval: Duration::from_secs(60),
                memory_budget_mib: Some(DEFAULT_MEMORY_BUDGET_MIB),
                lease: Duration::from_secs(DEFAULT_LEASE_SECS),
            },
            data_dir,
            database: None,
            cors_origins: Vec::new(),
            shutdown_grace: Duration::from_secs(DEFAULT_SHUTDOWN_GRACE_SECS),
            body_limit: DEFAULT_BODY_LIMIT,
            retry_after_secs: 5,
            api_tokens: Vec::new(),
            metrics_public: false,
            limits: crate::wire::Limits::default(),
            max_event_streams: DEFAULT_MAX_EVENT_STREAMS,
            max_event_streams_per_client: DEFAULT_MAX_EVENT_STREAMS_PER_CLIENT,
            max_submissions_per_minute: std::num::NonZeroU32::new(
                DEFAULT_MAX_SUBMISSIONS_PER_MINUTE,
            ),
            connections: ConnectionLimits::default(),
            export_cache_bytes: DEFAULT_EXPORT_CACHE_BYTES,
            max_svg_detail_cells: DEFAULT_MAX_SVG_DETAIL_CELLS,
            webhooks: crate::webhook::WebhookConfig::default(),
        }
    }
}

/// One worker per core (at least one).
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}
