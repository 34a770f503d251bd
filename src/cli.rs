//! Command-line arguments: clap definitions that parse and hand over to the library.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::plan::{Cell, GaConfig, Planner};

#[derive(Debug, Parser)]
#[command(
    name = "gaswarm",
    version,
    about = "Full-coverage path planning for UAV swarms"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan a mission on a map file and print the plan JSON on stdout.
    Plan(PlanArgs),
    /// Run a grid of (map, UAVs, population, generations) experiments and write Markdown and CSV.
    Experiment(crate::experiment::ExperimentArgs),
    /// Measure fitness evaluations per second and the paper's largest setting.
    Bench(BenchArgs),
    /// Run the planning service: the HTTP API, the job store and the worker pool.
    Serve(ServeArgs),
    /// Ask a running server's /healthz; exit 0 when it answers 200 (for container health checks).
    Healthcheck(HealthcheckArgs),
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on; port 0 picks a free port. The bound address is printed on stdout.
    #[arg(long, env = "GASWARM_ADDR", default_value = crate::config::DEFAULT_ADDR)]
    pub addr: String,
    /// Worker threads for the GA, all jobs together [default: one per core].
    #[arg(long, env = "GASWARM_WORKERS")]
    pub workers: Option<usize>,
    /// Jobs planned at once; the workers are split evenly between them [default: one per worker].
    #[arg(long, env = "GASWARM_PARALLEL_JOBS")]
    pub parallel_jobs: Option<usize>,
    /// Jobs that may wait for a worker; beyond that, submissions get 503 with Retry-After.
    #[arg(long, env = "GASWARM_QUEUE_CAPACITY", default_value_t = crate::config::DEFAULT_QUEUE_CAPACITY)]
    pub queue_capacity: usize,
    /// Directory of the job store (SQLite, created if missing).
    #[arg(long, env = "GASWARM_DATA_DIR", default_value = "./data")]
    pub data_dir: PathBuf,
    /// Origin allowed to call the API from a browser (CORS); repeat, or separate with commas.
    /// CORS is off without one.
    #[arg(
        long = "cors-origin",
        env = "GASWARM_CORS_ORIGIN",
        value_delimiter = ','
    )]
    pub cors_origins: Vec<String>,
    /// Log format on stderr (the level comes from RUST_LOG, default info).
    #[arg(long, env = "GASWARM_LOG_FORMAT", value_enum, default_value_t = crate::telemetry::LogFormat::Human)]
    pub log_format: crate::telemetry::LogFormat,
    /// Largest accepted request body, in bytes.
    #[arg(long, env = "GASWARM_MAX_BODY_BYTES", default_value_t = crate::config::DEFAULT_BODY_LIMIT)]
    pub max_body_bytes: usize,
    /// Runs a job may start (restarts after crashes included) before it is failed.
    #[arg(long, env = "GASWARM_MAX_ATTEMPTS", default_value_t = crate::config::DEFAULT_MAX_ATTEMPTS)]
    pub max_attempts: u32,
    /// Seconds each shutdown step may wait (running jobs, open connections).
    #[arg(long, env = "GASWARM_SHUTDOWN_GRACE_SECS", default_value_t = crate::config::DEFAULT_SHUTDOWN_GRACE_SECS)]
    pub shutdown_grace_secs: u64,
}

impl ServeArgs {
    pub fn settings(&self) -> crate::config::Settings {
        let workers = self
            .workers
            .unwrap_or_else(crate::config::default_workers)
            .max(1);
        let mut settings = crate::config::Settings::new(self.data_dir.clone(), workers);
        settings.jobs.queue_capacity = self.queue_capacity;
        settings.jobs.parallel_jobs = self.parallel_jobs;
        settings.jobs.max_attempts = self.max_attempts.max(1);
        settings.cors_origins = self.cors_origins.clone();
        settings.body_limit = self.max_body_bytes;
        settings.shutdown_grace = std::time::Duration::from_secs(self.shutdown_grace_secs);
        settings
    }
}

#[derive(Debug, Args)]
pub struct HealthcheckArgs {
    /// Address of the server; an unspecified host (0.0.0.0, [::]) means this machine.
    #[arg(long, env = "GASWARM_ADDR", default_value = crate::config::DEFAULT_ADDR)]
    pub addr: String,
    /// Seconds to wait for the answer.
    #[arg(long, default_value_t = 3)]
    pub timeout_secs: u64,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Map file: one row per line, `.` free, `#` obstacle, `;` comment lines.
    pub map: PathBuf,
    /// Number of UAVs.
    #[arg(long, short = 'k')]
    pub uavs: usize,
    /// Planner.
    #[arg(long, default_value = "paper", value_parser = parse_planner)]
    pub planner: Planner,
    /// Start cell `row,col` of the next UAV; repeat once per UAV, in UAV order. UAVs without
    /// one take the default starts.
    #[arg(long = "start", value_parser = parse_cell)]
    pub starts: Vec<Cell>,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also draw the map and paths as text on stderr.
    #[arg(long)]
    pub render: bool,
}

/// GA parameters; every default is [`GaConfig::default`].
#[derive(Debug, Args, Clone)]
pub struct GaArgs {
    /// Seed of every random choice.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Individuals per generation [default: 1000].
    #[arg(long)]
    pub population: Option<usize>,
    /// Generation limit [default: 500].
    #[arg(long)]
    pub generations: Option<u32>,
    /// Probability of crossover per child [default: 0.9].
    #[arg(long)]
    pub crossover_rate: Option<f64>,
    /// Probability of mutation per gene on a flown path [default: 0.02].
    #[arg(long)]
    pub mutation_rate: Option<f64>,
    /// Tournament size [default: 3].
    #[arg(long)]
    pub tournament_size: Option<usize>,
    /// Elites kept per generation [default: 2].
    #[arg(long)]
    pub elites: Option<usize>,
    /// Simulation epoch limit [default: 2 x the count bound].
    #[arg(long)]
    pub max_epochs: Option<u32>,
    /// Turn off the memetic hill-climbing of each new best individual.
    #[arg(long)]
    pub no_local_search: bool,
}

impl GaArgs {
    pub fn config(&self) -> GaConfig {
        let defaults = GaConfig::default();
        GaConfig {
            population: self.population.unwrap_or(defaults.population),
            generations: self.generations.unwrap_or(defaults.generations),
            crossover_rate: self.crossover_rate.unwrap_or(defaults.crossover_rate),
            mutation_rate: self.mutation_rate.unwrap_or(defaults.mutation_rate),
            tournament_size: self.tournament_size.unwrap_or(defaults.tournament_size),
            elites: self.elites.unwrap_or(defaults.elites),
            seed: self.seed.unwrap_or(defaults.seed),
            max_epochs: self.max_epochs.or(defaults.max_epochs),
            local_search: !self.no_local_search && defaults.local_search,
        }
    }
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Seconds to spend on each evaluations-per-second measurement.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Runs of the paper's largest setting to time.
    #[arg(long, default_value_t = 3)]
    pub runs: u64,
}

pub fn parse_planner(name: &str) -> Result<Planner, String> {
    Planner::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Planner::ALL.iter().map(|p| p.name()).collect();
        format!(
            "unknown planner {name:?}; choose one of {}",
            names.join(", ")
        )
    })
}

pub fn parse_cell(text: &str) -> Result<Cell, String> {
    let (row, col) = text
        .split_once(',')
        .ok_or_else(|| format!("{text:?} is not a cell: write row,col"))?;
    let number = |part: &str| {
        part.trim()
            .parse::<usize>()
            .map_err(|_| format!("{text:?} is not a cell: row and col are whole numbers"))
    };
    Ok(Cell::new(number(row)?, number(col)?))
}
