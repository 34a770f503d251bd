//! `gaswarm scale`: plans random fields of growing size and UAV count and reports the
//! makespan against the lower bound, the time to plan and the peak memory, as Markdown, CSV
//! and SVG plots (`plot`). This is I/O, so it lives outside `plan`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use gaswarm::plan::generate::{maze_field, pad_starts, random_field, spread_starts, top_middle};
use gaswarm::plan::{
    Cell, GaConfig, Grid, Mission, PlanOptions, Planner, Settings, check::check_plan, solve,
};

use super::args::{DEFAULT_OUT_DIR, RevisitArgs, parse_planner};
use super::plot::{Figure, Run, Scale, scatter};

#[derive(Debug, Args)]
pub(crate) struct ScaleArgs {
    /// Field sides (square fields), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "32,64,128")]
    pub sizes: Vec<usize>,
    /// UAV counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4,8,16")]
    pub uavs: Vec<usize>,
    /// Random fields per (size, UAVs); field `f` uses seed `f`, with an obstacle share
    /// between 10% and 30% drawn from it (or `--obstacles`).
    #[arg(long, default_value_t = 3)]
    pub fields: u64,
    /// What the fields look like: random obstacles (blobs and walls), open (no obstacle:
    /// every field of a size is the same) or a maze.
    #[arg(long, value_enum, default_value_t = FieldKind::Random)]
    pub field_kind: FieldKind,
    /// Random fields: the share of blocked cells in percent (0 to 60) instead of the
    /// 10% to 30% drawn from each field's seed.
    #[arg(long, value_name = "PCT", value_parser = parse_obstacles)]
    pub obstacles: Option<f64>,
    /// Every UAV flies back to its start: the plans are closed tours and the gap is to the
    /// lower bound with the return.
    #[arg(long, conflicts_with = "sortie_fraction")]
    pub return_to_start: bool,
    /// Planner.
    #[arg(long, default_value = gaswarm::wire::DEFAULT_PLANNER.name(), value_parser = parse_planner)]
    pub planner: Planner,
    #[command(flatten)]
    pub revisit: RevisitArgs,
    /// Where the UAVs start: spread along the border, or on a launch pad (the free cells
    /// nearest, by flight, the free cell nearest the middle of the top border).
    #[arg(long, value_enum, default_value_t = Starts::Border)]
    pub starts: Starts,
    /// Battery-limited sorties: each field is first planned with return to start, and its
    /// UAVs then get an endurance of this share of that single-sortie makespan (at least
    /// the round trip to their farthest cell).
    #[arg(long, value_name = "SHARE")]
    pub sortie_fraction: Option<f64>,
    /// With --sortie-fraction: the battery swap, in epochs.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        requires = "sortie_fraction"
    )]
    pub sortie_swap: u32,
    /// Output directory for scale.md, scale.csv and the plots against free cells,
    /// scale.svg (time to plan) and scale-gap.svg (gap to the lower bound).
    #[arg(long, default_value = DEFAULT_OUT_DIR)]
    pub out: PathBuf,
}

/// The kind of field a benchmark plans.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FieldKind {
    /// Blobs and walls (`generate::random_field`).
    Random,
    /// No obstacle.
    Open,
    /// A maze of corridors two cells wide between walls two cells thick, with one wall in
    /// ten between neighbouring corridors knocked out for loops (`generate::maze_field`).
    Maze,
}

/// Maze corridors and walls, in cells.
const MAZE_CORRIDOR: usize = 2;

/// The share of a maze's inner walls knocked out.
const MAZE_LOOPS: f64 = 0.1;

impl FieldKind {
    /// Field `field` of this kind, `size` x `size`.
    fn make(self, size: usize, field: u64, obstacles: Option<f64>) -> Grid {
        match self {
            FieldKind::Random => {
                let share = obstacles.unwrap_or_else(|| {
                    0.10 + 0.20 * ((field * 7919 + size as u64) % 101) as f64 / 100.0
                });
                random_field(size, size, share, field)
            }
            FieldKind::Open => random_field(size, size, 0.0, field),
            FieldKind::Maze => maze_field(size, size, MAZE_CORRIDOR, MAZE_LOOPS, field),
        }
    }

    fn describe(self, obstacles: Option<f64>) -> String {
        match (self, obstacles) {
            (FieldKind::Random, None) => "random fields".to_owned(),
            (FieldKind::Random, Some(share)) => {
                format!("random fields with {:.0}% obstacles", 100.0 * share)
            }
            (FieldKind::Open, _) => "open fields".to_owned(),
            (FieldKind::Maze, _) => "mazes".to_owned(),
        }
    }
}

fn parse_obstacles(text: &str) -> Result<f64, String> {
    let pct: f64 = text
        .parse()
        .map_err(|_| format!("not a number: {text:?}"))?;
    if (0.0..=60.0).contains(&pct) {
        Ok(pct / 100.0)
    } else {
        Err(format!(
            "the obstacle share must be from 0 to 60 percent, got {pct}"
        ))
    }
}

/// Where a benchmark's UAVs start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Starts {
    /// The default starts of the bare field, each moved to the nearest free cell.
    Border,
    /// The free cells nearest one point: the middle of the top border.
    Pad,
}

impl Starts {
    fn of(self, grid: &Grid, n_uavs: usize) -> Vec<Cell> {
        match self {
            Starts::Border => spread_starts(grid, n_uavs),
            Starts::Pad => pad_starts(grid, n_uavs, top_middle(grid)),
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Starts::Border => "starts spread along the border",
            Starts::Pad => {
                "starts on a launch pad (the free cells nearest the middle of the top border)"
            }
        }
    }
}

struct Row {
    size: usize,
    n_uavs: usize,
    field: u64,
    n_free: usize,
    lower: u32,
    epochs: u32,
    covered: bool,
    seconds: f64,
    /// Processor time of the whole process (every thread) during the run: on a shared
    /// machine a steadier measure of the work than the wall-clock `seconds`.
    cpu_seconds: Option<f64>,
    peak_mib: Option<f64>,
}

pub(crate) fn run(args: &ScaleArgs) -> Result<()> {
    let mut rows = Vec::new();
    for &size in &args.sizes {
        for &n_uavs in &args.uavs {
            for field in 0..args.fields {
                let grid = args.field_kind.make(size, field, args.obstacles);
                let starts = args.starts.of(&grid, n_uavs);
                if let Ok(dir) = std::env::var("GASWARM_SCALE_DUMP") {
                    // The field, with its starts as `gaswarm plan` arguments in a comment.
                    let args: Vec<String> = starts
                        .iter()
                        .map(|s| format!("--start {},{}", s.row, s.col))
                        .collect();
                    let text = format!("; {}\n{}", args.join(" "), grid.to_text());
                    let _ =
                        std::fs::write(format!("{dir}/field-{size}-{n_uavs}-{field}.txt"), text);
                }
                let mission = Mission::new(grid, n_uavs, &starts).context("random mission")?;
                let options = match args.sortie_fraction {
                    Some(share) => sortie_options(&mission, args, share)?,
                    None => PlanOptions::new(args.return_to_start, Vec::new())?,
                };
                let settings = Settings::new(
                    &mission,
                    args.planner,
                    options,
                    GaConfig::default(),
                    args.revisit.config()?,
                )?;
                reset_peak_memory();
                let cpu_before = cpu_seconds();
                let started = Instant::now();
                let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
                let seconds = started.elapsed().as_secs_f64();
                let cpu = cpu_seconds()
                    .zip(cpu_before)
                    .map(|(after, before)| after - before);
                check_plan(&mission, &plan).context("the plan breaks the rules")?;
                let row = Row {
                    size,
                    n_uavs,
                    field,
                    n_free: plan.n_free,
                    lower: plan.bounds.lower,
                    epochs: plan.epochs,
                    covered: plan.covered,
                    seconds,
                    cpu_seconds: cpu,
                    peak_mib: peak_memory_mib(),
                };
                eprintln!(
                    "{size}x{size} k={n_uavs} field {field}: {} epochs, lower bound {}, {seconds:.2} s \
                     ({} CPU s)",
                    row.epochs,
                    row.lower,
                    cpu.map_or_else(|| "-".to_owned(), |c| format!("{c:.2}"))
                );
                rows.push(row);
            }
        }
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let markdown = markdown(&rows, args);
    std::fs::write(args.out.join("scale.md"), &markdown)?;
    std::fs::write(args.out.join("scale.csv"), csv(&rows))?;
    let (time, gap) = figures(&rows, args)?;
    std::fs::write(args.out.join("scale.svg"), time)?;
    std::fs::write(args.out.join("scale-gap.svg"), gap)?;
    print!("{markdown}");
    Ok(())
}

/// Battery limits for `mission`: an endurance of `share` of its single-sortie makespan
/// (planned with return to start), at least the longest round trip any UAV needs.
fn sortie_options(mission: &Mission, args: &ScaleArgs, share: f64) -> Result<PlanOptions> {
    let single = Settings::new(
        mission,
        args.planner,
        PlanOptions::new(true, Vec::new())?,
        GaConfig::default(),
        args.revisit.config()?,
    )?;
    let makespan = solve(mission, &single, &AtomicBool::new(false), |_| {}).epochs;
    let mut endurance = ((f64::from(makespan) * share).floor() as u32).max(2);
    // The shortest endurance that still reaches every cell, as the settings check it.
    while let Err(gaswarm::plan::OptionsError::SortieReach { needed, .. }) = Settings::new(
        mission,
        args.planner,
        PlanOptions::default().with_sorties(vec![endurance], args.sortie_swap)?,
        GaConfig::default(),
        args.revisit.config()?,
    ) {
        endurance = u32::try_from(needed).unwrap_or(u32::MAX);
    }
    eprintln!("single-sortie makespan {makespan}, endurance {endurance}");
    Ok(PlanOptions::default().with_sorties(vec![endurance], args.sortie_swap)?)
}

fn gap(row: &Row) -> f64 {
    100.0 * (f64::from(row.epochs) - f64::from(row.lower)) / f64::from(row.lower.max(1))
}

fn markdown(rows: &[Row], args: &ScaleArgs) -> String {
    let mut text = format!(
        "{} planner on {} ({} per size and UAV count), {}{}{}, {} threads.\n\n\
         | field | UAVs | fields | free cells (mean) | lower bound (mean) | epochs (mean) | \
         gap % mean / max | covered | s to plan mean / max | CPU s mean | peak MiB max |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
        args.planner.name(),
        args.field_kind.describe(args.obstacles),
        args.fields,
        args.starts.describe(),
        if args.return_to_start {
            ", every UAV back at its start (closed tours; the bound counts the return)"
        } else {
            ""
        },
        args.sortie_fraction.map_or_else(String::new, |share| format!(
            ", battery-limited sorties (endurance {share} of the single-sortie makespan, a swap \
             of {} epochs)",
            args.sortie_swap
        )),
        rayon::current_num_threads()
    );
    for &size in &args.sizes {
        for &n_uavs in &args.uavs {
            let group: Vec<&Row> = rows
                .iter()
                .filter(|r| r.size == size && r.n_uavs == n_uavs)
                .collect();
            if group.is_empty() {
                continue;
            }
            let n = group.len() as f64;
            let mean = |f: &dyn Fn(&Row) -> f64| group.iter().map(|r| f(r)).sum::<f64>() / n;
            let max = |f: &dyn Fn(&Row) -> f64| group.iter().map(|r| f(r)).fold(f64::MIN, f64::max);
            let cpu: Option<f64> = group.iter().map(|r| r.cpu_seconds).sum();
            let peak = group
                .iter()
                .filter_map(|r| r.peak_mib)
                .fold(None, |acc: Option<f64>, v| {
                    Some(acc.map_or(v, |a| a.max(v)))
                });
            let _ = writeln!(
                text,
                "| {size}x{size} | {n_uavs} | {} | {:.0} | {:.1} | {:.1} | {:.1} / {:.1} | {}/{} | {:.2} / {:.2} | {} | {} |",
                group.len(),
                mean(&|r| r.n_free as f64),
                mean(&|r| f64::from(r.lower)),
                mean(&|r| f64::from(r.epochs)),
                mean(&gap),
                max(&gap),
                group.iter().filter(|r| r.covered).count(),
                group.len(),
                mean(&|r| r.seconds),
                max(&|r| r.seconds),
                cpu.map_or_else(|| "-".to_owned(), |c| format!("{:.2}", c / n)),
                peak.map_or_else(|| "-".to_owned(), |p| format!("{p:.0}")),
            );
        }
    }
    text
}

fn csv(rows: &[Row]) -> String {
    let mut text = String::from(
        "size,uavs,field,free_cells,lower_bound,epochs,gap_percent,covered,seconds,cpu_seconds,\
         peak_mib\n",
    );
    for r in rows {
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{:.2},{},{:.3},{},{}",
            r.size,
            r.n_uavs,
            r.field,
            r.n_free,
            r.lower,
            r.epochs,
            gap(r),
            r.covered,
            r.seconds,
            r.cpu_seconds.map_or(String::new(), |c| format!("{c:.2}")),
            r.peak_mib.map_or(String::new(), |p| format!("{p:.1}"))
        );
    }
    text
}

/// The two figures: time to plan (log) and gap to the lower bound against free cells.
fn figures(rows: &[Row], args: &ScaleArgs) -> Result<(String, String)> {
    let context = format!(
        "{} planner, {}, {}{}",
        args.planner.name(),
        args.field_kind.describe(args.obstacles),
        match args.starts {
            Starts::Border => "border starts",
            Starts::Pad => "pad starts",
        },
        if args.return_to_start {
            ", closed tours"
        } else {
            ""
        }
    );
    let runs = |value: &dyn Fn(&Row) -> f64| -> Vec<Run> {
        rows.iter()
            .map(|r| Run {
                size: r.size,
                n_uavs: r.n_uavs,
                n_free: r.n_free,
                value: value(r),
            })
            .collect()
    };
    let time = scatter(
        &runs(&|r| r.seconds),
        &args.uavs,
        &Figure {
            title: &format!("Time to plan against free cells ({context})"),
            y_title: "time to plan (s, log scale)",
            scale: Scale::Log,
        },
    )?;
    let gap = scatter(
        &runs(&gap),
        &args.uavs,
        &Figure {
            title: &format!("Gap to the lower bound against free cells ({context})"),
            y_title: "epochs above the lower bound (%)",
            scale: Scale::Linear,
        },
    )?;
    Ok((time, gap))
}

/// Resets the process's peak resident memory (Linux: `echo 5 > /proc/self/clear_refs`).
fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Processor time the process has used, user and system, over all its threads (Linux
/// `/proc/self/stat`, in the kernel's fixed 100 ticks a second).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name, which is in parentheses and may hold spaces:
    // utime and stime are the 14th and 15th fields of the line, so 12th and 13th here.
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace().skip(11);
    let user: f64 = fields.next()?.parse().ok()?;
    let system: f64 = fields.next()?.parse().ok()?;
    Some((user + system) / 100.0)
}

/// The process's peak resident memory since the last reset, in MiB (Linux `VmHWM`).
fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
