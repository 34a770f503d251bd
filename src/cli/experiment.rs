//! `gaswarm experiment`: the paper's experiment grid, run on all cores, written as Markdown
//! and CSV. This is I/O, so it lives outside `plan`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use rayon::prelude::*;

use super::args::{DEFAULT_OUT_DIR, GaArgs, parse_planner};
use gaswarm::maps::{BUILTIN, BuiltinMap, builtin};
use gaswarm::plan::{
    GaConfig, GaParameters, Mission, PlanOptions, Planner, RevisitConfig, Settings, solve,
};

/// The paper's best share of successful runs over all GA settings, per map and 1..=4 UAVs.
const PAPER_SUCCESS: [[u32; 4]; 6] = [
    [78, 100, 100, 100],
    [0, 100, 100, 100],
    [0, 100, 100, 100],
    [0, 100, 100, 100],
    [0, 0, 30, 100],
    [0, 0, 0, 100],
];

/// The paper's fewest epochs found in any of 1250 runs (`None`: never covered).
const PAPER_FEWEST: [[Option<u32>; 4]; 6] = [
    [Some(48), Some(24), Some(16), Some(12)],
    [None, Some(13), Some(9), Some(7)],
    [None, Some(13), Some(9), Some(6)],
    [None, Some(23), Some(15), Some(11)],
    [None, None, Some(23), Some(15)],
    [None, None, None, Some(15)],
];

#[derive(Debug, Args)]
pub(crate) struct ExperimentArgs {
    /// Built-in maps to run, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "map1,map2,map3,map4,map5,map6"
    )]
    pub maps: Vec<String>,
    /// UAV counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4")]
    pub uavs: Vec<usize>,
    /// Population sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [GaParameters::default().population])]
    pub populations: Vec<usize>,
    /// Generation limits, comma-separated.
    #[arg(
        long = "generation-limits",
        value_delimiter = ',',
        default_values_t = [GaParameters::default().generations]
    )]
    pub generation_limits: Vec<u32>,
    /// Independent runs per configuration; run r uses seed `seed + r`.
    #[arg(long, default_value_t = 50)]
    pub runs: u64,
    /// The paper's full grid: populations 1000..=5000 and generations 100..=500 (30,000 runs
    /// over six maps and four UAV counts with 50 runs).
    #[arg(long)]
    pub paper_grid: bool,
    /// Planner: paper (the paper's experiment), revisit or greedy; the optimum column is
    /// the paper-rule optimum for paper and the revisit optimum for the others.
    #[arg(long, default_value = Planner::Paper.name(), value_parser = parse_planner)]
    pub planner: Planner,
    /// Other GA parameters (population and generations come from the grid above).
    #[command(flatten)]
    pub ga: GaArgs,
    /// Output directory for experiment.md and experiment.csv.
    #[arg(long, default_value = DEFAULT_OUT_DIR)]
    pub out: PathBuf,
}

/// One run's outcome.
#[derive(Clone, Debug)]
struct RunRecord {
    covered: bool,
    epochs: u32,
    at_optimum: bool,
    seconds: f64,
    seconds_to_best: f64,
}

#[derive(Clone, Debug)]
struct Configuration {
    map: BuiltinMap,
    map_idx: usize,
    n_uavs: usize,
    population: usize,
    generations: u32,
    /// The GA run with this population and generation limit, validated once.
    ga: GaConfig,
}

pub(crate) fn run(args: &ExperimentArgs) -> Result<()> {
    let (populations, generation_limits) = if args.paper_grid {
        (
            vec![1000, 2000, 3000, 4000, 5000],
            vec![100, 200, 300, 400, 500],
        )
    } else {
        (args.populations.clone(), args.generation_limits.clone())
    };
    let base = args.ga.parameters();
    let mut configurations = Vec::new();
    for name in &args.maps {
        let Some(map) = builtin(name) else {
            bail!("unknown built-in map {name:?}");
        };
        let map_idx = BUILTIN.iter().position(|m| m.name == map.name).unwrap_or(0);
        for &n_uavs in &args.uavs {
            if !(1..=4).contains(&n_uavs) {
                bail!("the paper's experiment uses 1 to 4 UAVs, got {n_uavs}");
            }
            for &population in &populations {
                for &generations in &generation_limits {
                    let ga = GaConfig::new(GaParameters {
                        population,
                        generations,
                        ..base.clone()
                    })
                    .context("invalid GA parameters")?;
                    configurations.push(Configuration {
                        map,
                        map_idx,
                        n_uavs,
                        population,
                        generations,
                        ga,
                    });
                }
            }
        }
    }
    let jobs: Vec<(usize, u64)> = (0..configurations.len())
        .flat_map(|config_idx| (0..args.runs).map(move |run| (config_idx, run)))
        .collect();
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let started = Instant::now();
    eprintln!(
        "gaswarm experiment: {} configurations x {} runs on {} threads",
        configurations.len(),
        args.runs,
        rayon::current_num_threads()
    );
    let last_report = Mutex::new(Instant::now());
    let records: Vec<(usize, RunRecord)> = jobs
        .par_iter()
        .map(|&(config_idx, run)| {
            let configuration = &configurations[config_idx];
            let config = configuration
                .ga
                .clone()
                .with_seed(base.seed.wrapping_add(run));
            let record = run_one(configuration, args.planner, &config);
            let finished = done.fetch_add(1, Ordering::Relaxed) + 1;
            let mut last = last_report.lock().expect("progress lock");
            if last.elapsed().as_secs_f64() > 2.0 || finished == total {
                *last = Instant::now();
                eprintln!(
                    "  {finished}/{total} runs, {:.0} s",
                    started.elapsed().as_secs_f64()
                );
            }
            (config_idx, record)
        })
        .collect();

    let mut per_config: Vec<Vec<RunRecord>> = vec![Vec::new(); configurations.len()];
    for (config_idx, record) in records {
        per_config[config_idx].push(record);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let markdown = markdown(
        &configurations,
        &per_config,
        args,
        started.elapsed().as_secs_f64(),
    );
    let csv = csv(&configurations, &per_config, args.planner);
    let md_path = args.out.join("experiment.md");
    let csv_path = args.out.join("experiment.csv");
    std::fs::write(&md_path, &markdown)
        .with_context(|| format!("cannot write {}", md_path.display()))?;
    std::fs::write(&csv_path, csv)
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    print!("{markdown}");
    eprintln!("wrote {} and {}", md_path.display(), csv_path.display());
    Ok(())
}

fn run_one(configuration: &Configuration, planner: Planner, config: &GaConfig) -> RunRecord {
    let grid = configuration.map.grid().expect("built-in maps parse");
    let mission =
        Mission::new(grid, configuration.n_uavs, &[]).expect("built-in missions are valid");
    let started = Instant::now();
    let mut best_seen = u32::MAX;
    let mut seconds_to_best = 0.0;
    let cancel = AtomicBool::new(false);
    let settings = Settings::new(
        &mission,
        planner,
        PlanOptions::default(),
        config.clone(),
        RevisitConfig::default(),
    )
    .expect("the default options fit every planner");
    let plan = solve(&mission, &settings, &cancel, |progress| {
        if progress.best_fitness < best_seen {
            best_seen = progress.best_fitness;
            seconds_to_best = started.elapsed().as_secs_f64();
        }
    });
    let seconds = started.elapsed().as_secs_f64();
    let optimum = optimum_of(configuration, planner);
    RunRecord {
        covered: plan.covered,
        epochs: plan.epochs,
        at_optimum: plan.covered && Some(plan.epochs) == optimum,
        seconds,
        seconds_to_best,
    }
}

/// The proven optimum the runs are compared with.
fn optimum_of(configuration: &Configuration, planner: Planner) -> Option<u32> {
    let k = configuration.n_uavs - 1;
    match planner {
        Planner::Paper => configuration.map.paper_optimum[k],
        _ => Some(configuration.map.revisit_optimum[k]),
    }
}

struct Summary {
    runs: usize,
    successes: usize,
    min: Option<u32>,
    mean: Option<f64>,
    max: Option<u32>,
    at_optimum: usize,
    mean_seconds: f64,
    mean_seconds_to_best: f64,
}

fn summarize(records: &[RunRecord]) -> Summary {
    let successful: Vec<u32> = records
        .iter()
        .filter(|r| r.covered)
        .map(|r| r.epochs)
        .collect();
    let n = records.len().max(1) as f64;
    Summary {
        runs: records.len(),
        successes: successful.len(),
        min: successful.iter().copied().min(),
        mean: (!successful.is_empty()).then(|| {
            successful.iter().map(|&e| f64::from(e)).sum::<f64>() / successful.len() as f64
        }),
        max: successful.iter().copied().max(),
        at_optimum: records.iter().filter(|r| r.at_optimum).count(),
        mean_seconds: records.iter().map(|r| r.seconds).sum::<f64>() / n,
        mean_seconds_to_best: records.iter().map(|r| r.seconds_to_best).sum::<f64>() / n,
    }
}

fn opt_text<T: std::fmt::Display>(value: Option<T>) -> String {
    value.map_or_else(|| "-".to_owned(), |v| v.to_string())
}

fn markdown(
    configurations: &[Configuration],
    per_config: &[Vec<RunRecord>],
    args: &ExperimentArgs,
    seconds: f64,
) -> String {
    let mut text = String::new();
    let base = args.ga.parameters();
    let _ = writeln!(
        text,
        "{} planner, {} runs per configuration, {} threads, {:.0} s in all. \
         GA: crossover {}, mutation {}, tournament {}, elites {}, local search {}, seeds {}..{}.\n",
        args.planner.name(),
        args.runs,
        rayon::current_num_threads(),
        seconds,
        base.crossover_rate,
        base.mutation_rate,
        base.tournament_size,
        base.elites,
        if base.local_search { "on" } else { "off" },
        base.seed,
        base.seed + args.runs.saturating_sub(1),
    );
    text.push_str(
        "| map | UAVs | population | generations | success | min / mean / max epochs | \
         optimum | at optimum | paper: best success | paper: fewest epochs | \
         s per run | s to best |\n",
    );
    text.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (configuration, records) in configurations.iter().zip(per_config) {
        let s = summarize(records);
        let k = configuration.n_uavs - 1;
        let _ = writeln!(
            text,
            "| {} | {} | {} | {} | {:.0}% | {} / {} / {} | {} | {:.0}% | {}% | {} | {:.3} | {:.3} |",
            configuration.map.name,
            configuration.n_uavs,
            configuration.population,
            configuration.generations,
            100.0 * s.successes as f64 / s.runs.max(1) as f64,
            opt_text(s.min),
            s.mean.map_or_else(|| "-".to_owned(), |m| format!("{m:.2}")),
            opt_text(s.max),
            optimum_of(configuration, args.planner)
                .map_or_else(|| "infeasible".to_owned(), |o| o.to_string()),
            100.0 * s.at_optimum as f64 / s.runs.max(1) as f64,
            PAPER_SUCCESS[configuration.map_idx][k],
            opt_text(PAPER_FEWEST[configuration.map_idx][k]),
            s.mean_seconds,
            s.mean_seconds_to_best,
        );
    }
    text
}

fn csv(
    configurations: &[Configuration],
    per_config: &[Vec<RunRecord>],
    planner: Planner,
) -> String {
    let mut text = String::from(
        "map,uavs,population,generations,runs,successes,min_epochs,mean_epochs,max_epochs,\
         optimum,at_optimum,mean_seconds,mean_seconds_to_best\n",
    );
    for (configuration, records) in configurations.iter().zip(per_config) {
        let s = summarize(records);
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{},{},{:.4},{:.4}",
            configuration.map.name,
            configuration.n_uavs,
            configuration.population,
            configuration.generations,
            s.runs,
            s.successes,
            s.min.map_or(String::new(), |v| v.to_string()),
            s.mean.map_or(String::new(), |v| format!("{v:.3}")),
            s.max.map_or(String::new(), |v| v.to_string()),
            optimum_of(configuration, planner).map_or(String::new(), |v| v.to_string()),
            s.at_optimum,
            s.mean_seconds,
            s.mean_seconds_to_best,
        );
    }
    text
}
