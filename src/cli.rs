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
    /// Generations without improvement before a restart (0: never) [default: 50].
    #[arg(long)]
    pub stagnation: Option<u32>,
    /// Turn off the repair of genes that would trap a UAV on its own trail.
    #[arg(long)]
    pub no_repair: bool,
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
            repair: !self.no_repair && defaults.repair,
            stagnation: self.stagnation.unwrap_or(defaults.stagnation),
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
