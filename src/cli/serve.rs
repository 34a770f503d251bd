//! `gaswarm serve` and `gaswarm healthcheck`: run the planning service, and ask a running
//! one whether it is healthy.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;

#[derive(Debug, Args)]
pub(crate) struct ServeArgs {
    /// Address to listen on; port 0 picks a free port. The bound address is printed on stdout.
    #[arg(long, env = "GASWARM_ADDR", default_value = gaswarm::config::DEFAULT_ADDR)]
    pub addr: String,
    /// Worker threads for the GA, all jobs together [default: one per core].
    #[arg(long, env = "GASWARM_WORKERS")]
    pub workers: Option<usize>,
    /// Jobs planned at once; the workers are split evenly between them [default: one per worker].
    #[arg(long, env = "GASWARM_PARALLEL_JOBS")]
    pub parallel_jobs: Option<usize>,
    /// Jobs that may wait for a worker; beyond that, submissions get 503 with Retry-After.
    /// With --database-url, the jobs queued on every replica count (give each the same value).
    #[arg(long, env = "GASWARM_QUEUE_CAPACITY", default_value_t = gaswarm::config::DEFAULT_QUEUE_CAPACITY)]
    pub queue_capacity: usize,
    /// Jobs one client (one token's name, or one unnamed token) may have waiting; beyond that
    /// its submissions get 429 with Retry-After. Clients' jobs are started in turn.
    #[arg(long, env = "GASWARM_MAX_QUEUED_PER_CLIENT", default_value_t = gaswarm::config::DEFAULT_MAX_QUEUED_PER_CLIENT)]
    pub max_queued_per_client: usize,
    /// Jobs of one client planned at once; 0: no cap (clients' jobs still start in turn).
    #[arg(long, env = "GASWARM_MAX_RUNNING_PER_CLIENT", default_value_t = 0)]
    pub max_running_per_client: usize,
    /// Directory of the job store (SQLite, created if missing).
    #[arg(long, env = "GASWARM_DATA_DIR", default_value = gaswarm::config::DEFAULT_DATA_DIR)]
    pub data_dir: PathBuf,
    /// PostgreSQL store shared by several replicas (postgres://user:password@host:port/db;
    /// ?sslmode=verify-full[&sslrootcert=FILE] or ?sslmode=require for TLS); without it, the
    /// SQLite store under --data-dir.
    #[arg(long, env = "GASWARM_DATABASE_URL", hide_env_values = true)]
    pub database_url: Option<gaswarm::jobs::DatabaseUrl>,
    /// With --database-url: how long a claim on a job lasts without a heartbeat (e.g. 30s);
    /// a job of a replica that died is claimed again by another after this.
    #[arg(long, env = "GASWARM_LEASE", default_value_t = seconds(gaswarm::config::DEFAULT_LEASE_SECS))]
    pub lease: humantime::Duration,
    /// Origin allowed to call the API from a browser (CORS); repeat, or separate with commas.
    /// CORS is off without one.
    #[arg(
        long = "cors-origin",
        env = "GASWARM_CORS_ORIGIN",
        value_delimiter = ','
    )]
    pub cors_origins: Vec<String>,
    /// Log format on stderr (the level comes from RUST_LOG, default info).
    #[arg(long, env = "GASWARM_LOG_FORMAT", value_enum, default_value_t = gaswarm::telemetry::LogFormat::Human)]
    pub log_format: gaswarm::telemetry::LogFormat,
    /// Largest accepted request body, in bytes.
    #[arg(long, env = "GASWARM_MAX_BODY_BYTES", default_value_t = gaswarm::config::DEFAULT_BODY_LIMIT)]
    pub max_body_bytes: usize,
    /// Runs a job may start (restarts after crashes included) before it is failed.
    #[arg(long, env = "GASWARM_MAX_ATTEMPTS", default_value_t = gaswarm::config::DEFAULT_MAX_ATTEMPTS)]
    pub max_attempts: u32,
    /// Seconds each shutdown step may wait (running jobs, open connections).
    #[arg(long, env = "GASWARM_SHUTDOWN_GRACE_SECS", default_value_t = gaswarm::config::DEFAULT_SHUTDOWN_GRACE_SECS)]
    pub shutdown_grace_secs: u64,
    /// Wall time one run of a job may take (e.g. 90s, 30m, 2h); past it the job is failed
    /// with its best plan so far. 0 turns the limit off.
    #[arg(long, env = "GASWARM_JOB_TIMEOUT", default_value_t = seconds(gaswarm::config::DEFAULT_JOB_TIMEOUT_SECS))]
    pub job_timeout: humantime::Duration,
    /// Finished jobs older than this are deleted with their idempotency keys (e.g. 7d, 24h).
    /// 0 keeps them forever.
    #[arg(long, env = "GASWARM_RETENTION", default_value_t = seconds(gaswarm::config::DEFAULT_RETENTION_SECS))]
    pub retention: humantime::Duration,
    /// Bearer token that opens /v1 (and /metrics unless --metrics-public); repeat for
    /// several (rotation). Without any token the API is open.
    #[arg(
        long = "api-token",
        env = "GASWARM_API_TOKENS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    pub api_tokens: Vec<gaswarm::config::ApiToken>,
    /// File of bearer tokens, one a line: TOKEN, NAME TOKEN, or NAME TOKEN admin (blank lines
    /// and lines starting with # skipped). A named client's jobs are its own; an admin sees
    /// every client's.
    #[arg(long, env = "GASWARM_API_TOKEN_FILE")]
    pub api_token_file: Option<PathBuf>,
    /// Serve /metrics without a token even when tokens are set.
    #[arg(long, env = "GASWARM_METRICS_PUBLIC")]
    pub metrics_public: bool,
    /// Largest map height and width, in cells.
    #[arg(long, env = "GASWARM_MAX_MAP_SIDE", default_value_t = gaswarm::wire::Limits::default().max_side)]
    pub max_map_side: usize,
    /// Most free cells of a map.
    #[arg(long, env = "GASWARM_MAX_FREE_CELLS", default_value_t = gaswarm::wire::Limits::default().max_free_cells)]
    pub max_free_cells: usize,
    /// Most UAVs of a mission.
    #[arg(long, env = "GASWARM_MAX_UAVS", default_value_t = gaswarm::wire::Limits::default().max_uavs)]
    pub max_uavs: usize,
    /// Largest GA population (paper planner).
    #[arg(long, env = "GASWARM_MAX_POPULATION", default_value_t = gaswarm::wire::Limits::default().max_population)]
    pub max_population: usize,
    /// Most GA generations (paper planner).
    #[arg(long, env = "GASWARM_MAX_GENERATIONS", default_value_t = gaswarm::wire::Limits::default().max_generations)]
    pub max_generations: u32,
    /// Largest evaluation budget, population x generations x free cells (paper planner, and
    /// the revisit planner's decoder GA on small maps).
    #[arg(long, env = "GASWARM_MAX_EVALUATIONS", default_value_t = gaswarm::wire::Limits::default().max_evaluations)]
    pub max_evaluations: u64,
    /// Most restarts (revisit.restarts) of the revisit planner.
    #[arg(long, env = "GASWARM_MAX_REVISIT_RESTARTS", default_value_t = gaswarm::wire::Limits::default().max_restarts)]
    pub max_revisit_restarts: u32,
    /// Largest local-search budget per restart (revisit.budget), in route evaluations.
    #[arg(long, env = "GASWARM_MAX_REVISIT_BUDGET", default_value_t = gaswarm::wire::Limits::default().max_budget)]
    pub max_revisit_budget: u64,
    /// Largest estimated peak memory of one job, in MiB; a mission estimated above it is
    /// refused with 422.
    #[arg(long, env = "GASWARM_MAX_JOB_MEMORY", default_value_t = gaswarm::wire::Limits::default().max_job_memory / gaswarm::wire::MIB)]
    pub max_job_memory: u64,
    /// Longest search time budget a mission may ask for (time_limit_s, e.g. 90s, 1h); a
    /// mission above it is refused with 422.
    #[arg(long, env = "GASWARM_MAX_TIME_LIMIT", default_value_t = seconds(gaswarm::wire::Limits::default().max_time_limit.as_secs()))]
    pub max_time_limit: humantime::Duration,
    /// Estimated memory of all running jobs together, in MiB: the oldest queued job waits
    /// until the running ones leave it room (0: no budget).
    #[arg(long, env = "GASWARM_JOBS_MEMORY", default_value_t = gaswarm::config::DEFAULT_MEMORY_BUDGET_MIB)]
    pub jobs_memory: u32,
    /// Event streams (GET /v1/jobs/{id}/events) open at once; more get 429 with Retry-After.
    #[arg(long, env = "GASWARM_MAX_EVENT_STREAMS", default_value_t = gaswarm::config::DEFAULT_MAX_EVENT_STREAMS)]
    pub max_event_streams: usize,
    /// Missions one client (one token's client; with an open API, one peer address) may
    /// submit a minute, a minute's worth at once; more get 429 with Retry-After. 0: no limit.
    #[arg(long, env = "GASWARM_MAX_SUBMISSIONS_PER_MINUTE", default_value_t = gaswarm::config::DEFAULT_MAX_SUBMISSIONS_PER_MINUTE)]
    pub max_submissions_per_minute: u32,
    /// The most bytes the job store may take (database and write-ahead log); past it, new
    /// missions get 507 until retention frees room. 0: no cap.
    #[arg(long, env = "GASWARM_MAX_STORE_BYTES", default_value_t = gaswarm::config::DEFAULT_MAX_STORE_BYTES)]
    pub max_store_bytes: u64,
    /// New missions get 507 while the data dir's disk has fewer free bytes than this.
    #[arg(long, env = "GASWARM_MIN_FREE_DISK", default_value_t = gaswarm::config::DEFAULT_MIN_FREE_DISK_BYTES)]
    pub min_free_disk: u64,
    /// Event streams one client may hold open at once; more get 429 with Retry-After.
    #[arg(long, env = "GASWARM_MAX_EVENT_STREAMS_PER_CLIENT", default_value_t = gaswarm::config::DEFAULT_MAX_EVENT_STREAMS_PER_CLIENT)]
    pub max_event_streams_per_client: usize,
    /// Time a client has to send a whole request head (e.g. 10s); a kept-alive connection
    /// idle this long is closed too.
    #[arg(long, env = "GASWARM_HEADER_TIMEOUT", default_value_t = seconds(gaswarm::config::DEFAULT_HEADER_TIMEOUT_SECS))]
    pub header_timeout: humantime::Duration,
    /// Time a client has to send a whole request body, once its head has arrived.
    #[arg(long, env = "GASWARM_BODY_TIMEOUT", default_value_t = seconds(gaswarm::config::DEFAULT_BODY_TIMEOUT_SECS))]
    pub body_timeout: humantime::Duration,
    /// Connections open at once; more get 503 and are closed. Keep it below the file-descriptor
    /// limit (ulimit -n).
    #[arg(long, env = "GASWARM_MAX_CONNECTIONS", default_value_t = gaswarm::config::DEFAULT_MAX_CONNECTIONS)]
    pub max_connections: usize,
    /// Connections open at once from one IP address (a reverse proxy is one address).
    #[arg(long, env = "GASWARM_MAX_CONNECTIONS_PER_PEER", default_value_t = gaswarm::config::DEFAULT_MAX_CONNECTIONS_PER_PEER)]
    pub max_connections_per_peer: usize,
    /// The most bytes the rendered exports of finished jobs may take on disk (the least
    /// recently used go first); each export is rendered once and served from its file.
    /// 0 keeps none.
    #[arg(long, env = "GASWARM_EXPORT_CACHE_BYTES", default_value_t = gaswarm::config::DEFAULT_EXPORT_CACHE_BYTES)]
    pub export_cache_bytes: u64,
    /// Maps of more cells (height x width) than this get a simplified plan.svg: cells drawn
    /// as runs, no per-cell titles, epoch ticks, numbers or waits.
    #[arg(long, env = "GASWARM_MAX_SVG_DETAIL_CELLS", default_value_t = gaswarm::config::DEFAULT_MAX_SVG_DETAIL_CELLS)]
    pub max_svg_detail_cells: usize,
    /// Largest request head (request line and headers) in bytes, at least 8192; a larger one
    /// gets 431.
    #[arg(long, env = "GASWARM_MAX_HEADER_BYTES", default_value_t = gaswarm::config::DEFAULT_MAX_HEADER_BYTES)]
    pub max_header_bytes: usize,
    /// The secret that signs webhooks (Standard Webhooks: whsec_ and base64, or any text of
    /// 16 bytes or more). Without it a mission's callback_url is refused.
    #[arg(long, env = "GASWARM_WEBHOOK_SECRET", hide_env_values = true)]
    pub webhook_secret: Option<gaswarm::webhook::WebhookSecret>,
    /// A host webhooks may go to: a name or address (plain http and private addresses
    /// allowed for it), *.example.com (its subdomains, https and public addresses only) or *;
    /// repeat, or separate with commas. Without one a mission's callback_url is refused.
    #[arg(
        long = "webhook-allow-host",
        env = "GASWARM_WEBHOOK_ALLOW_HOSTS",
        value_delimiter = ','
    )]
    pub webhook_allow_hosts: Vec<gaswarm::webhook::HostPattern>,
    /// Attempts of one webhook before it is given up.
    #[arg(long, env = "GASWARM_WEBHOOK_MAX_ATTEMPTS", default_value_t = gaswarm::webhook::DEFAULT_MAX_ATTEMPTS)]
    pub webhook_max_attempts: u32,
    /// Time one webhook attempt may take, from the name lookup to the answer (1s to 5m).
    #[arg(long, env = "GASWARM_WEBHOOK_TIMEOUT", default_value_t = seconds(gaswarm::webhook::DEFAULT_TIMEOUT_SECS))]
    pub webhook_timeout: humantime::Duration,
    /// How long after a job's end its webhook is still tried (e.g. 24h).
    #[arg(long, env = "GASWARM_WEBHOOK_MAX_AGE", default_value_t = seconds(gaswarm::webhook::DEFAULT_MAX_AGE_SECS))]
    pub webhook_max_age: humantime::Duration,
}

impl ServeArgs {
    /// The settings these arguments ask for.
    ///
    /// # Errors
    /// When `--api-token-file` cannot be read or holds a bad token.
    pub(crate) fn settings(&self) -> Result<gaswarm::config::Settings> {
        let workers = self
            .workers
            .unwrap_or_else(gaswarm::config::default_workers)
            .max(1);
        let mut settings = gaswarm::config::Settings::new(self.data_dir.clone(), workers);
        settings.jobs.queue_capacity = self.queue_capacity;
        settings.jobs.max_queued_per_client = self.max_queued_per_client;
        settings.jobs.max_running_per_client = match self.max_running_per_client {
            0 => usize::MAX,
            cap => cap,
        };
        settings.jobs.parallel_jobs = self.parallel_jobs;
        settings.jobs.max_attempts = self.max_attempts.max(1);
        settings.database = self.database_url.clone();
        settings.jobs.lease = (*self.lease).max(std::time::Duration::from_millis(100));
        settings.cors_origins = self.cors_origins.clone();
        settings.body_limit = self.max_body_bytes;
        settings.shutdown_grace = std::time::Duration::from_secs(self.shutdown_grace_secs);
        let zero_is_off = |d: std::time::Duration| (!d.is_zero()).then_some(d);
        settings.jobs.job_timeout = zero_is_off(*self.job_timeout);
        settings.jobs.retention = zero_is_off(*self.retention);
        settings.jobs.memory_budget_mib = (self.jobs_memory > 0).then_some(self.jobs_memory);
        settings.api_tokens = self.api_tokens.clone();
        if let Some(path) = &self.api_token_file {
            let text = std::fs::read_to_string(path)
                .map_err(|err| anyhow!("cannot read --api-token-file {}: {err}", path.display()))?;
            let before = settings.api_tokens.len();
            for (idx, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let token = gaswarm::config::ApiToken::from_line(line)
                    .map_err(|err| anyhow!("{}, line {}: {err}", path.display(), idx + 1))?;
                settings.api_tokens.push(token);
            }
            // An operator who names a token file means to close the API: a file without a
            // token (empty, or comments only) must not leave it open.
            if settings.api_tokens.len() == before {
                bail!(
                    "--api-token-file {} holds no token (it is empty or only comments); \
                     refusing to start with the API open",
                    path.display()
                );
            }
        }
        if let Some(token) = gaswarm::config::conflicting_token(&settings.api_tokens) {
            bail!(
                "a token is given twice for different clients or roles (the second time for {}); \
                 give each client its own token",
                token.client.as_deref().unwrap_or("an unnamed client")
            );
        }
        settings.metrics_public = self.metrics_public;
        settings.webhooks = gaswarm::webhook::WebhookConfig::new(
            self.webhook_secret.clone(),
            gaswarm::webhook::AllowList::new(self.webhook_allow_hosts.clone()),
            self.webhook_max_attempts,
            *self.webhook_timeout,
            *self.webhook_max_age,
        )
        .map_err(|err| anyhow!(err))?;
        settings.limits = gaswarm::wire::Limits {
            max_side: self.max_map_side,
            max_free_cells: self.max_free_cells,
            max_uavs: self.max_uavs,
            max_population: self.max_population,
            max_generations: self.max_generations,
            max_evaluations: self.max_evaluations,
            max_restarts: self.max_revisit_restarts,
            max_budget: self.max_revisit_budget,
            max_job_memory: self.max_job_memory.saturating_mul(gaswarm::wire::MIB),
            max_time_limit: *self.max_time_limit,
        };
        settings.max_event_streams = self.max_event_streams;
        settings.max_event_streams_per_client = self.max_event_streams_per_client;
        settings.max_submissions_per_minute =
            std::num::NonZeroU32::new(self.max_submissions_per_minute);
        settings.jobs.max_store_bytes = self.max_store_bytes;
        settings.jobs.min_free_disk_bytes = self.min_free_disk;
        settings.export_cache_bytes = self.export_cache_bytes;
        settings.max_svg_detail_cells = self.max_svg_detail_cells;
        let positive = |d: std::time::Duration| d.max(std::time::Duration::from_millis(1));
        settings.connections = gaswarm::config::ConnectionLimits {
            header_timeout: positive(*self.header_timeout),
            body_timeout: positive(*self.body_timeout),
            max_connections: self.max_connections.max(1),
            max_connections_per_peer: self.max_connections_per_peer.max(1),
            max_header_bytes: self
                .max_header_bytes
                .max(gaswarm::config::MIN_MAX_HEADER_BYTES),
        };
        Ok(settings)
    }
}

/// A whole number of seconds as a duration that parses and prints like `90s`, `1h`, `7days`.
fn seconds(secs: u64) -> humantime::Duration {
    std::time::Duration::from_secs(secs).into()
}

#[derive(Debug, Args)]
pub(crate) struct HealthcheckArgs {
    /// Address of the server; an unspecified host (0.0.0.0, [::]) means this machine.
    #[arg(long, env = "GASWARM_ADDR", default_value = gaswarm::config::DEFAULT_ADDR)]
    pub addr: String,
    /// Seconds to wait for the answer.
    #[arg(long, default_value_t = 3)]
    pub timeout_secs: u64,
}

/// `gaswarm serve`: binds the address, prints it, and serves until SIGINT or SIGTERM.
pub(crate) fn serve(args: &ServeArgs) -> Result<()> {
    gaswarm::telemetry::init(args.log_format);
    let settings = args.settings()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("gaswarm-io")
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(&args.addr)
            .await
            .with_context(|| format!("cannot listen on {}", args.addr))?;
        let addr = listener.local_addr()?;
        if settings.api_tokens.is_empty() && !addr.ip().is_loopback() {
            tracing::warn!(
                %addr,
                "THE API IS OPEN: no bearer token is set and the server listens beyond this \
                 machine, so anyone who reaches {addr} can submit, read and cancel jobs; set \
                 --api-token or --api-token-file"
            );
        }
        // Signals are caught from here on, so a stop sent once the address is out is graceful.
        let shutdown = shutdown_signal()?;
        gaswarm::server::serve_then(listener, settings, shutdown, || {
            // Tests and scripts that bind port 0 read the address from this line; it comes
            // once the store is open and the server answers.
            println!("gaswarm listening on http://{addr}");
            let _ = std::io::Write::flush(&mut std::io::stdout());
        })
        .await
        .context("the server failed")
    })
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM (what container runtimes send). The handlers are
/// installed now, not when the future is first polled.
///
/// # Errors
/// When a signal handler cannot be installed.
fn shutdown_signal() -> Result<impl std::future::Future<Output = ()> + Send + 'static> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let mut interrupt = signal(SignalKind::interrupt()).context("cannot catch SIGINT")?;
        let mut terminate = signal(SignalKind::terminate()).context("cannot catch SIGTERM")?;
        Ok(async move {
            tokio::select! {
                _ = interrupt.recv() => {}
                _ = terminate.recv() => {}
            }
        })
    }
    #[cfg(not(unix))]
    {
        Ok(async {
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        })
    }
}

/// GETs /healthz with a plain HTTP/1.1 request, so the container image needs no curl.
pub(crate) fn healthcheck(args: &HealthcheckArgs) -> Result<()> {
    use std::io::{Read, Write};
    use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
    use std::time::Duration;

    let mut addr: SocketAddr = args
        .addr
        .to_socket_addrs()
        .with_context(|| format!("invalid address {}", args.addr))?
        .next()
        .with_context(|| format!("{} resolves to nothing", args.addr))?;
    if addr.ip().is_unspecified() {
        addr.set_ip(match addr {
            SocketAddr::V4(_) => std::net::Ipv4Addr::LOCALHOST.into(),
            SocketAddr::V6(_) => std::net::Ipv6Addr::LOCALHOST.into(),
        });
    }
    let timeout = Duration::from_secs(args.timeout_secs.max(1));
    let mut stream = TcpStream::connect_timeout(&addr, timeout)
        .with_context(|| format!("cannot connect to {addr}"))?;
    stream.set_read_timeout(Some(timeout))?;
    stream.set_write_timeout(Some(timeout))?;
    write!(
        stream,
        "GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )?;
    let mut head = [0u8; 64];
    let read = stream.read(&mut head)?;
    let status_line = String::from_utf8_lossy(&head[..read]);
    if status_line.starts_with("HTTP/1.1 200") || status_line.starts_with("HTTP/1.0 200") {
        println!("healthy: {addr}");
        Ok(())
    } else {
        bail!(
            "unhealthy: {addr} answered {:?}",
            status_line.lines().next().unwrap_or("")
        )
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use crate::cli::{Cli, Command};

    fn serve_settings(args: &[&str]) -> Result<gaswarm::config::Settings, String> {
        let mut argv = vec!["gaswarm", "serve"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv)
            .map_err(|err| err.to_string())?
            .command
        {
            Command::Serve(serve) => serve.settings().map_err(|err| err.to_string()),
            other => panic!("parsed {other:?}"),
        }
    }

    #[test]
    fn serve_hardening_flags() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("tokens");
        std::fs::write(&file, "# rotation\nfile-one\n\n  file-two  \n").unwrap();
        let settings = serve_settings(&[
            "--api-token",
            "cli-token",
            "--api-token-file",
            file.to_str().unwrap(),
            "--job-timeout",
            "90s",
            "--retention",
            "0",
            "--max-uavs",
            "8",
            "--max-evaluations",
            "1000",
            "--max-revisit-budget",
            "500",
            "--metrics-public",
        ])
        .unwrap();
        let tokens: Vec<&str> = settings
            .api_tokens
            .iter()
            .map(|t| t.token.as_str())
            .collect();
        assert_eq!(tokens, ["cli-token", "file-one", "file-two"]);
        assert_eq!(
            settings.jobs.job_timeout,
            Some(std::time::Duration::from_secs(90))
        );
        assert_eq!(settings.jobs.retention, None);
        assert_eq!(settings.limits.max_uavs, 8);
        assert_eq!(settings.limits.max_evaluations, 1000);
        assert_eq!(settings.limits.max_budget, 500);
        assert!(settings.metrics_public);
        // Tokens never show in a settings dump.
        let dump = format!("{settings:?}");
        for token in tokens {
            assert!(!dump.contains(token), "{dump}");
        }

        let defaults = serve_settings(&[]).unwrap();
        assert_eq!(
            defaults.jobs.job_timeout,
            Some(std::time::Duration::from_secs(
                gaswarm::config::DEFAULT_JOB_TIMEOUT_SECS
            ))
        );
        assert_eq!(
            defaults.jobs.retention,
            Some(std::time::Duration::from_secs(
                gaswarm::config::DEFAULT_RETENTION_SECS
            ))
        );
        assert!(defaults.api_tokens.is_empty() || std::env::var("GASWARM_API_TOKENS").is_ok());
        for empty in ["", "# only a comment\n\n   \n"] {
            std::fs::write(&file, empty).unwrap();
            let err = serve_settings(&["--api-token-file", file.to_str().unwrap()]).unwrap_err();
            assert!(err.contains("holds no token"), "{err}");
        }
        std::fs::write(&file, "# clients\nbad token root\n").unwrap();
        let err = serve_settings(&["--api-token-file", file.to_str().unwrap()]).unwrap_err();
        assert!(err.contains("line 2") && err.contains("admin"), "{err}");
        std::fs::write(&file, "alpha t-1\nalpha t-2\nops t-3 admin\n").unwrap();
        let named = serve_settings(&["--api-token-file", file.to_str().unwrap()]).unwrap();
        let clients: Vec<(Option<&str>, bool)> = named
            .api_tokens
            .iter()
            .map(|t| (t.client.as_deref(), t.admin))
            .collect();
        assert_eq!(
            clients,
            [
                (Some("alpha"), false),
                (Some("alpha"), false),
                (Some("ops"), true)
            ]
        );
        std::fs::write(&file, "alpha t-1\nbeta t-1\n").unwrap();
        let err = serve_settings(&["--api-token-file", file.to_str().unwrap()]).unwrap_err();
        assert!(err.contains("twice") && err.contains("beta"), "{err}");
    }

    #[test]
    fn serve_defaults_are_the_library_defaults() {
        let defaults = gaswarm::config::Settings::new(
            gaswarm::config::DEFAULT_DATA_DIR.into(),
            gaswarm::config::default_workers(),
        );
        // Settings has no PartialEq (its tokens are secret); the dump shows every field.
        assert_eq!(
            format!("{:?}", serve_settings(&[]).unwrap()),
            format!("{defaults:?}")
        );
    }
}
