//! `gaswarm scale`: plans random fields of growing size and UAV count and reports the
//! makespan against the lower bound, the time to plan and the peak memory, as Markdown, CSV
//! and an SVG plot. This is I/O, so it lives outside `plan`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use gaswarm::plan::generate::{pad_starts, random_field, spread_starts, top_middle};
use gaswarm::plan::{
    Cell, GaConfig, Grid, Mission, PlanOptions, Planner, Settings, check::check_plan, solve,
};

use super::args::{DEFAULT_OUT_DIR, RevisitArgs, parse_planner};

#[derive(Debug, Args)]
pub(crate) struct ScaleArgs {
    /// Field sides (square fields), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "32,64,128")]
    pub sizes: Vec<usize>,
    /// UAV counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "4,8,16")]
    pub uavs: Vec<usize>,
    /// Random fields per (size, UAVs); field `f` uses seed `f`, with an obstacle share
    /// between 10% and 30% drawn from it.
    #[arg(long, default_value_t = 3)]
    pub fields: u64,
    /// Planner.
    #[arg(long, default_value = gaswarm::wire::DEFAULT_PLANNER.name(), value_parser = parse_planner)]
    pub planner: Planner,
    #[command(flatten)]
    pub revisit: RevisitArgs,
    /// Where the UAVs start: spread along the border, or on a launch pad (the free cells
    /// nearest, by flight, the free cell nearest the middle of the top border).
    #[arg(long, value_enum, default_value_t = Starts::Border)]
    pub starts: Starts,
    /// Output directory for scale.md, scale.csv and scale.svg.
    #[arg(long, default_value = DEFAULT_OUT_DIR)]
    pub out: PathBuf,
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
    peak_mib: Option<f64>,
}

pub(crate) fn run(args: &ScaleArgs) -> Result<()> {
    let mut rows = Vec::new();
    for &size in &args.sizes {
        for &n_uavs in &args.uavs {
            for field in 0..args.fields {
                let share = 0.10 + 0.20 * ((field * 7919 + size as u64) % 101) as f64 / 100.0;
                let grid = random_field(size, size, share, field);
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
                let settings = Settings::new(
                    &mission,
                    args.planner,
                    PlanOptions::default(),
                    GaConfig::default(),
                    args.revisit.config()?,
                )?;
                reset_peak_memory();
                let started = Instant::now();
                let plan = solve(&mission, &settings, &AtomicBool::new(false), |_| {});
                let seconds = started.elapsed().as_secs_f64();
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
                    peak_mib: peak_memory_mib(),
                };
                eprintln!(
                    "{size}x{size} k={n_uavs} field {field}: {} epochs, lower bound {}, {seconds:.2} s",
                    row.epochs, row.lower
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
    std::fs::write(args.out.join("scale.svg"), svg(&rows, &args.uavs))?;
    print!("{markdown}");
    Ok(())
}

fn gap(row: &Row) -> f64 {
    100.0 * (f64::from(row.epochs) - f64::from(row.lower)) / f64::from(row.lower.max(1))
}

fn markdown(rows: &[Row], args: &ScaleArgs) -> String {
    let mut text = format!(
        "{} planner on random fields ({} per size and UAV count), {}, {} threads.\n\n\
         | field | UAVs | fields | free cells (mean) | lower bound (mean) | epochs (mean) | \
         gap % mean / max | covered | s to plan mean / max | peak MiB max |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        args.planner.name(),
        args.fields,
        args.starts.describe(),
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
            let peak = group
                .iter()
                .filter_map(|r| r.peak_mib)
                .fold(None, |acc: Option<f64>, v| {
                    Some(acc.map_or(v, |a| a.max(v)))
                });
            let _ = writeln!(
                text,
                "| {size}x{size} | {n_uavs} | {} | {:.0} | {:.1} | {:.1} | {:.1} / {:.1} | {}/{} | {:.2} / {:.2} | {} |",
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
                peak.map_or_else(|| "-".to_owned(), |p| format!("{p:.0}")),
            );
        }
    }
    text
}

fn csv(rows: &[Row]) -> String {
    let mut text = String::from(
        "size,uavs,field,free_cells,lower_bound,epochs,gap_percent,covered,seconds,peak_mib\n",
    );
    for r in rows {
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{:.2},{},{:.3},{}",
            r.size,
            r.n_uavs,
            r.field,
            r.n_free,
            r.lower,
            r.epochs,
            gap(r),
            r.covered,
            r.seconds,
            r.peak_mib.map_or(String::new(), |p| format!("{p:.1}"))
        );
    }
    text
}

/// A log-log plot of time to plan against free cells, one line per UAV count.
fn svg(rows: &[Row], uav_counts: &[usize]) -> String {
    let (width, height, margin) = (640.0, 420.0, 60.0);
    let xs: Vec<f64> = rows
        .iter()
        .map(|r| (r.n_free.max(1) as f64).log10())
        .collect();
    let ys: Vec<f64> = rows.iter().map(|r| r.seconds.max(1e-3).log10()).collect();
    let (x_min, x_max) = bounds(&xs);
    let (y_min, y_max) = bounds(&ys);
    let px = |x: f64| margin + (x - x_min) / (x_max - x_min).max(1e-9) * (width - 2.0 * margin);
    let py = |y: f64| {
        height - margin - (y - y_min) / (y_max - y_min).max(1e-9) * (height - 2.0 * margin)
    };
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"];
    let mut text = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"20\" text-anchor=\"middle\">time to plan (s, log) against free cells (log)</text>\n\
         <line x1=\"{margin}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n\
         <line x1=\"{margin}\" y1=\"{margin}\" x2=\"{margin}\" y2=\"{}\" stroke=\"black\"/>\n",
        width / 2.0,
        height - margin,
        width - margin,
        height - margin,
        height - margin
    );
    for (label, value) in [(x_min, x_min), (x_max, x_max)] {
        let _ = writeln!(
            text,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{:.0}</text>",
            px(value),
            height - margin + 16.0,
            10f64.powf(label)
        );
    }
    for value in [y_min, y_max] {
        let _ = writeln!(
            text,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{:.3}</text>",
            margin - 4.0,
            py(value) + 4.0,
            10f64.powf(value)
        );
    }
    for (idx, &n_uavs) in uav_counts.iter().enumerate() {
        let colour = colours[idx % colours.len()];
        let mut points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.n_uavs == n_uavs)
            .map(|r| {
                (
                    px((r.n_free.max(1) as f64).log10()),
                    py(r.seconds.max(1e-3).log10()),
                )
            })
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let path: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("{x:.1},{y:.1}"))
            .collect();
        let _ = writeln!(
            text,
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" points=\"{}\"/>",
            path.join(" ")
        );
        for (x, y) in &points {
            let _ = writeln!(
                text,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"3\" fill=\"{colour}\"/>"
            );
        }
        let _ = writeln!(
            text,
            "<text x=\"{}\" y=\"{}\" fill=\"{colour}\">{n_uavs} UAVs</text>",
            width - margin - 60.0,
            margin + 16.0 * idx as f64
        );
    }
    text.push_str("</svg>\n");
    text
}

fn bounds(values: &[f64]) -> (f64, f64) {
    let min = values.iter().copied().fold(f64::MAX, f64::min);
    let max = values.iter().copied().fold(f64::MIN, f64::max);
    if min > max { (0.0, 1.0) } else { (min, max) }
}

/// Resets the process's peak resident memory (Linux: `echo 5 > /proc/self/clear_refs`).
fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The process's peak resident memory since the last reset, in MiB (Linux `VmHWM`).
fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
