//! The gaswarm binary: parses arguments and calls the library.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Parser;

use gaswarm::cli::{Cli, Command, ExportCommandArgs, PlanArgs};
use gaswarm::plan::{Grid, Mission, solve};
use gaswarm::wire::PlanView;

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Plan(args) => plan(args),
        Command::Export(args) => export(args),
        Command::Experiment(args) => gaswarm::experiment::run(&args),
        Command::Bench(args) => gaswarm::bench::run(&args),
        Command::Scale(args) => gaswarm::scale::run(&args),
    }
}

fn plan(args: PlanArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.map)
        .with_context(|| format!("cannot read map file {}", args.map.display()))?;
    let grid = Grid::parse(&text).with_context(|| format!("invalid map {}", args.map.display()))?;
    let mission = Mission::new(grid, args.uavs, &args.starts).context("invalid mission")?;
    // Checked before planning, so a typo does not cost a GA run.
    let geo = args.export.geo().context("invalid georeference")?;
    let settings = args.settings();
    settings.validate(&mission).context("invalid settings")?;
    let pool = gaswarm::pool(args.threads)?;
    let started = Instant::now();
    let cancel = AtomicBool::new(false);
    let plan = pool
        .install(|| solve(&mission, &settings, &cancel, |_| {}))
        .context("invalid settings")?;
    let view = PlanView::new(&plan, started.elapsed().as_millis() as u64);
    if args.render {
        eprint!("{}", gaswarm::render::render(mission.grid(), &plan));
    }
    println!("{}", serde_json::to_string_pretty(&view)?);
    if let Some(dir) = &args.export.dir {
        if geo.is_none() {
            eprintln!(
                "no georeference (--geo, or --geo-lat, --geo-lon and --cell-size): only the SVG"
            );
        }
        for path in gaswarm::export::write::write_all(dir, &view, mission.grid(), geo.as_ref())? {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn export(args: ExportCommandArgs) -> Result<()> {
    let dir = args
        .export
        .dir
        .as_ref()
        .context("--export DIR is required")?;
    let geo = args.export.geo().context("invalid georeference")?;
    let text = std::fs::read_to_string(&args.map)
        .with_context(|| format!("cannot read map file {}", args.map.display()))?;
    let grid = Grid::parse(&text).with_context(|| format!("invalid map {}", args.map.display()))?;
    let plan = std::fs::read_to_string(&args.plan)
        .with_context(|| format!("cannot read plan file {}", args.plan.display()))?;
    let view: PlanView = serde_json::from_str(&plan)
        .with_context(|| format!("{} is not a plan JSON", args.plan.display()))?;
    for path in gaswarm::export::write::write_all(dir, &view, &grid, geo.as_ref())? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
