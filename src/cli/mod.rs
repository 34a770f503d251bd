//! Command-line arguments: clap definitions that parse and hand over to the library.

pub mod bench;
pub mod experiment;
pub mod render;
pub mod scale;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use gaswarm::geo::{GeoError, GeoRef, LatLon};
use gaswarm::plan::{Cell, GaConfig, PlanOptions, Planner, RevisitConfig, Settings};
use gaswarm::wire::GeoView;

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
    /// Export a plan JSON (as printed by `plan`) for ground stations and maps, without planning.
    Export(ExportCommandArgs),
    /// Run a grid of (map, UAVs, population, generations) experiments and write Markdown and CSV.
    Experiment(experiment::ExperimentArgs),
    /// Plan random fields of growing size and UAV count; report gaps, time and memory.
    Scale(scale::ScaleArgs),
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
    #[arg(long, env = "GASWARM_ADDR", default_value = gaswarm::config::DEFAULT_ADDR)]
    pub addr: String,
    /// Worker threads for the GA, all jobs together [default: one per core].
    #[arg(long, env = "GASWARM_WORKERS")]
    pub workers: Option<usize>,
    /// Jobs planned at once; the workers are split evenly between them [default: one per worker].
    #[arg(long, env = "GASWARM_PARALLEL_JOBS")]
    pub parallel_jobs: Option<usize>,
    /// Jobs that may wait for a worker; beyond that, submissions get 503 with Retry-After.
    #[arg(long, env = "GASWARM_QUEUE_CAPACITY", default_value_t = gaswarm::config::DEFAULT_QUEUE_CAPACITY)]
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
    #[arg(long, env = "GASWARM_JOB_TIMEOUT", default_value = "1h", value_parser = humantime::parse_duration)]
    pub job_timeout: std::time::Duration,
    /// Finished jobs older than this are deleted with their idempotency keys (e.g. 7d, 24h).
    /// 0 keeps them forever.
    #[arg(long, env = "GASWARM_RETENTION", default_value = "7d", value_parser = humantime::parse_duration)]
    pub retention: std::time::Duration,
    /// Bearer token that opens /v1 (and /metrics unless --metrics-public); repeat for
    /// several (rotation). Without any token the API is open.
    #[arg(
        long = "api-token",
        env = "GASWARM_API_TOKENS",
        value_delimiter = ',',
        hide_env_values = true
    )]
    pub api_tokens: Vec<gaswarm::config::ApiToken>,
    /// File of bearer tokens, one a line (blank lines and lines starting with # skipped).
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
    /// Largest evaluation budget, population x generations x free cells (paper planner).
    #[arg(long, env = "GASWARM_MAX_EVALUATIONS", default_value_t = gaswarm::wire::Limits::default().max_evaluations)]
    pub max_evaluations: u64,
    /// Event streams (GET /v1/jobs/{id}/events) open at once; more get 429 with Retry-After.
    #[arg(long, env = "GASWARM_MAX_EVENT_STREAMS", default_value_t = gaswarm::config::DEFAULT_MAX_EVENT_STREAMS)]
    pub max_event_streams: usize,
}

impl ServeArgs {
    /// The settings these arguments ask for.
    ///
    /// # Errors
    /// When `--api-token-file` cannot be read or holds a bad token.
    pub fn settings(&self) -> Result<gaswarm::config::Settings, String> {
        let workers = self
            .workers
            .unwrap_or_else(gaswarm::config::default_workers)
            .max(1);
        let mut settings = gaswarm::config::Settings::new(self.data_dir.clone(), workers);
        settings.jobs.queue_capacity = self.queue_capacity;
        settings.jobs.parallel_jobs = self.parallel_jobs;
        settings.jobs.max_attempts = self.max_attempts.max(1);
        settings.cors_origins = self.cors_origins.clone();
        settings.body_limit = self.max_body_bytes;
        settings.shutdown_grace = std::time::Duration::from_secs(self.shutdown_grace_secs);
        let zero_is_off = |d: std::time::Duration| (!d.is_zero()).then_some(d);
        settings.jobs.job_timeout = zero_is_off(self.job_timeout);
        settings.jobs.retention = zero_is_off(self.retention);
        settings.api_tokens = self.api_tokens.clone();
        if let Some(path) = &self.api_token_file {
            let text = std::fs::read_to_string(path)
                .map_err(|err| format!("cannot read --api-token-file {}: {err}", path.display()))?;
            for (idx, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let token = line
                    .parse()
                    .map_err(|err| format!("{}, line {}: {err}", path.display(), idx + 1))?;
                settings.api_tokens.push(token);
            }
        }
        settings.metrics_public = self.metrics_public;
        settings.limits = gaswarm::wire::Limits {
            max_side: self.max_map_side,
            max_free_cells: self.max_free_cells,
            max_uavs: self.max_uavs,
            max_population: self.max_population,
            max_generations: self.max_generations,
            max_evaluations: self.max_evaluations,
        };
        settings.max_event_streams = self.max_event_streams;
        Ok(settings)
    }
}

#[derive(Debug, Args)]
pub struct HealthcheckArgs {
    /// Address of the server; an unspecified host (0.0.0.0, [::]) means this machine.
    #[arg(long, env = "GASWARM_ADDR", default_value = gaswarm::config::DEFAULT_ADDR)]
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
    #[arg(long, default_value = "revisit", value_parser = parse_planner)]
    pub planner: Planner,
    /// Start cell `row,col` of the next UAV; repeat once per UAV, in UAV order. UAVs without
    /// one take the default starts.
    #[arg(long = "start", value_parser = parse_cell)]
    pub starts: Vec<Cell>,
    #[command(flatten)]
    pub ga: GaArgs,
    /// Every UAV flies back to its start; the makespan includes the flight back.
    #[arg(long)]
    pub return_to_start: bool,
    /// Speed of the next UAV as `1/p` (it moves every p-th epoch) or `1`; repeat in UAV
    /// order; UAVs without one fly at speed 1.
    #[arg(long = "uav-speed", value_parser = parse_speed)]
    pub speeds: Vec<u32>,
    /// Revisit planner: starting partitions searched [default: 24].
    #[arg(long)]
    pub restarts: Option<u32>,
    /// Revisit planner: route evaluations per restart's local search [default: 4000].
    #[arg(long)]
    pub budget: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also draw the map and paths as text on stderr.
    #[arg(long)]
    pub render: bool,
    #[command(flatten)]
    pub export: ExportArgs,
}

impl PlanArgs {
    /// The planner settings these arguments ask for.
    pub fn settings(&self) -> Settings {
        let revisit_defaults = RevisitConfig::default();
        Settings {
            planner: self.planner,
            options: PlanOptions {
                return_to_start: self.return_to_start,
                periods: self.speeds.clone(),
            },
            ga: self.ga.config(),
            revisit: RevisitConfig {
                restarts: self.restarts.unwrap_or(revisit_defaults.restarts),
                budget: self.budget.unwrap_or(revisit_defaults.budget),
                ..revisit_defaults
            },
        }
    }
}

/// Parses a speed `1/p` or `1` into the period `p`.
pub fn parse_speed(text: &str) -> Result<u32, String> {
    let period = match text.trim().split_once('/') {
        None if text.trim() == "1" => Some(1),
        Some((one, period)) if one.trim() == "1" => period.trim().parse::<u32>().ok(),
        _ => None,
    };
    period
        .filter(|&p| p >= 1)
        .ok_or_else(|| format!("{text:?} is not a speed: write 1 or 1/p with a whole p >= 1"))
}

#[derive(Debug, Args)]
pub struct ExportCommandArgs {
    /// Plan JSON file, as printed by `gaswarm plan`.
    pub plan: PathBuf,
    /// The map file the plan was made on.
    #[arg(long)]
    pub map: PathBuf,
    #[command(flatten)]
    pub export: ExportArgs,
}

/// Where to write the exports, and the georeference the geographic ones need.
#[derive(Debug, Args, Default)]
pub struct ExportArgs {
    /// Write the exports into DIR: plan.svg always; with a georeference (--geo or
    /// --geo-lat/--geo-lon/--cell-size) also plan.geojson, uav-N.plan and uav-N.waypoints.
    #[arg(long = "export", value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Georeference as a JSON file holding the mission's "geo" object:
    /// {"origin": {"lat", "lon"}, "cell_size_m", "rotation_deg", "altitude_m", "speed_m_s"}.
    #[arg(
        long,
        value_name = "FILE",
        requires = "dir",
        conflicts_with = "geo_lat"
    )]
    pub geo: Option<PathBuf>,
    /// Latitude of the outer north-west corner of cell [0, 0], WGS 84 degrees.
    #[arg(long, requires_all = ["dir", "geo_lon", "cell_size"], allow_negative_numbers = true)]
    pub geo_lat: Option<f64>,
    /// Longitude of the outer north-west corner of cell [0, 0], WGS 84 degrees.
    #[arg(long, requires = "geo_lat", allow_negative_numbers = true)]
    pub geo_lon: Option<f64>,
    /// Side of a cell, in metres.
    #[arg(long, requires = "geo_lat")]
    pub cell_size: Option<f64>,
    /// Azimuth of the grid's "up" (decreasing rows), clockwise from true north, in degrees
    /// [default: 0].
    #[arg(long, requires = "geo_lat", allow_negative_numbers = true)]
    pub rotation: Option<f64>,
    /// Flight altitude above home, in metres [default: 30].
    #[arg(long, requires = "geo_lat")]
    pub altitude: Option<f64>,
    /// Ground speed, in metres per second; an epoch lasts cell size / speed [default: 5].
    #[arg(long, requires = "geo_lat")]
    pub speed: Option<f64>,
}

/// Why the command line's georeference is unusable.
#[derive(Debug, thiserror::Error)]
pub enum GeoArgsError {
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{} is not a \"geo\" object: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error(transparent)]
    Invalid(#[from] GeoError),
}

impl ExportArgs {
    /// The georeference given by `--geo FILE` or by the `--geo-*` flags, if any, validated.
    ///
    /// # Errors
    /// A [`GeoArgsError`] when the file cannot be read or parsed, or a value is out of range.
    pub fn geo(&self) -> Result<Option<GeoRef>, GeoArgsError> {
        if let Some(path) = &self.geo {
            let text = std::fs::read_to_string(path).map_err(|source| GeoArgsError::Read {
                path: path.clone(),
                source,
            })?;
            let view: GeoView =
                serde_json::from_str(&text).map_err(|source| GeoArgsError::Json {
                    path: path.clone(),
                    source,
                })?;
            return Ok(Some(GeoRef::try_from(&view)?));
        }
        let (Some(lat), Some(lon), Some(cell_size_m)) =
            (self.geo_lat, self.geo_lon, self.cell_size)
        else {
            return Ok(None);
        };
        Ok(Some(GeoRef::new(
            LatLon { lat, lon },
            cell_size_m,
            self.rotation.unwrap_or(0.0),
            self.altitude.unwrap_or(GeoView::DEFAULT_ALTITUDE_M),
            self.speed.unwrap_or(GeoView::DEFAULT_SPEED_M_S),
        )?))
    }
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
    /// Generations without improvement before a restart (0: never) [default: 50].
    #[arg(long)]
    pub stagnation: Option<u32>,
    /// Turn off the repair of genes that would trap a UAV on its own trail.
    #[arg(long)]
    pub no_repair: bool,
}

impl GaArgs {
    /// The configuration, through the same defaults as the API's `ga` object.
    pub fn config(&self) -> GaConfig {
        gaswarm::wire::GaParams {
            population: self.population,
            generations: self.generations,
            crossover_rate: self.crossover_rate,
            mutation_rate: self.mutation_rate,
            tournament_size: self.tournament_size,
            elites: self.elites,
            seed: self.seed,
            max_epochs: self.max_epochs,
            local_search: self.no_local_search.then_some(false),
            repair: self.no_repair.then_some(false),
            stagnation: self.stagnation,
        }
        .config()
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

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    fn export_args(args: &[&str]) -> Result<ExportArgs, clap::Error> {
        let mut argv = vec!["gaswarm", "plan", "map.txt", "--uavs", "2"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv)?.command {
            Command::Plan(plan) => Ok(plan.export),
            other => panic!("parsed {other:?}"),
        }
    }

    #[test]
    fn geo_flags() {
        let args = export_args(&[
            "--export",
            "out",
            "--geo-lat",
            "-33.9",
            "--geo-lon",
            "-70.6",
            "--cell-size",
            "10",
            "--rotation",
            "-90",
            "--speed",
            "2",
        ])
        .unwrap();
        let geo = args.geo().unwrap().unwrap();
        assert_eq!(
            geo.origin(),
            LatLon {
                lat: -33.9,
                lon: -70.6
            }
        );
        assert_eq!(geo.rotation_deg(), 270.0);
        assert_eq!(geo.altitude_m(), GeoView::DEFAULT_ALTITUDE_M);
        assert_eq!(geo.epoch_s(), 5.0);
        // No georeference: only the SVG.
        assert!(
            export_args(&["--export", "out"])
                .unwrap()
                .geo()
                .unwrap()
                .is_none()
        );
        assert!(export_args(&[]).unwrap().dir.is_none());
    }

    #[test]
    fn geo_flags_need_each_other_and_an_export_folder() {
        assert!(export_args(&["--export", "out", "--geo-lat", "1", "--geo-lon", "2"]).is_err());
        assert!(export_args(&["--geo-lat", "1", "--geo-lon", "2", "--cell-size", "3"]).is_err());
        assert!(export_args(&["--export", "out", "--speed", "3"]).is_err());
        assert!(
            export_args(&[
                "--export",
                "o",
                "--geo",
                "g.json",
                "--geo-lat",
                "1",
                "--geo-lon",
                "2",
                "--cell-size",
                "3"
            ])
            .is_err()
        );
        let bad = export_args(&[
            "--export",
            "out",
            "--geo-lat",
            "1",
            "--geo-lon",
            "2",
            "--cell-size",
            "3",
            "--altitude",
            "900",
        ])
        .unwrap();
        assert!(matches!(bad.geo(), Err(GeoArgsError::Invalid(_))));
    }

    #[test]
    fn geo_file() {
        let path = std::env::temp_dir().join(format!("gaswarm-geo-{}.json", std::process::id()));
        std::fs::write(
            &path,
            r#"{"origin": {"lat": 47.4, "lon": 8.5}, "cell_size_m": 20}"#,
        )
        .unwrap();
        let args = export_args(&["--export", "out", "--geo", path.to_str().unwrap()]).unwrap();
        assert_eq!(args.geo().unwrap().unwrap().cell_size_m(), 20.0);
        std::fs::write(&path, r#"{"origin": {"lat": 47.4}, "cell_size_m": 20}"#).unwrap();
        assert!(matches!(args.geo(), Err(GeoArgsError::Json { .. })));
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(args.geo(), Err(GeoArgsError::Read { .. })));
    }

    fn serve_settings(args: &[&str]) -> Result<gaswarm::config::Settings, String> {
        let mut argv = vec!["gaswarm", "serve"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv)
            .map_err(|err| err.to_string())?
            .command
        {
            Command::Serve(serve) => serve.settings(),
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
            "--metrics-public",
        ])
        .unwrap();
        let tokens: Vec<&str> = settings.api_tokens.iter().map(|t| t.0.as_str()).collect();
        assert_eq!(tokens, ["cli-token", "file-one", "file-two"]);
        assert_eq!(
            settings.jobs.job_timeout,
            Some(std::time::Duration::from_secs(90))
        );
        assert_eq!(settings.jobs.retention, None);
        assert_eq!(settings.limits.max_uavs, 8);
        assert_eq!(settings.limits.max_evaluations, 1000);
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
        std::fs::write(&file, "bad token\n").unwrap();
        let err = serve_settings(&["--api-token-file", file.to_str().unwrap()]).unwrap_err();
        assert!(err.contains("line 1"), "{err}");
    }
}
