//! `gaswarm plan` and `gaswarm export`: plan a mission on a map file, and export a plan for
//! ground stations and maps.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;

use gaswarm::plan::{Cell, Grid, Mission, PlanOptions, Planner, Settings, solve};
use gaswarm::wire::PlanView;

use super::args::{ExportArgs, GaArgs, RevisitArgs, parse_planner};

#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// Map file: one row per line, `.` free, `#` obstacle, `;` comment lines.
    pub map: PathBuf,
    /// Number of UAVs.
    #[arg(long, short = 'k')]
    pub uavs: usize,
    /// Planner.
    #[arg(long, default_value = gaswarm::wire::DEFAULT_PLANNER.name(), value_parser = parse_planner)]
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
    #[command(flatten)]
    pub revisit: RevisitArgs,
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
    /// The planner settings these arguments ask for, for `mission`.
    ///
    /// # Errors
    /// A parameter out of range, or options the mission or planner cannot take.
    pub(crate) fn settings(&self, mission: &Mission) -> Result<Settings> {
        let options =
            PlanOptions::new(self.return_to_start, self.speeds.clone()).context("--uav-speed")?;
        let settings = Settings::new(
            mission,
            self.planner,
            options,
            self.ga.config()?,
            self.revisit.config()?,
        )?;
        Ok(settings)
    }
}

/// Parses a speed `1/p` or `1` into the period `p`.
pub(crate) fn parse_speed(text: &str) -> Result<u32, String> {
    let period = match text.trim().split_once('/') {
        None if text.trim() == "1" => Some(1),
        Some((one, period)) if one.trim() == "1" => period.trim().parse::<u32>().ok(),
        _ => None,
    };
    period
        .filter(|&p| p >= 1)
        .ok_or_else(|| format!("{text:?} is not a speed: write 1 or 1/p with a whole p >= 1"))
}

/// Parses a cell `row,col`.
pub(crate) fn parse_cell(text: &str) -> Result<Cell, String> {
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

#[derive(Debug, Args)]
pub(crate) struct ExportCommandArgs {
    /// Plan JSON file, as printed by `gaswarm plan`.
    pub plan: PathBuf,
    /// The map file the plan was made on.
    #[arg(long)]
    pub map: PathBuf,
    #[command(flatten)]
    pub export: ExportArgs,
}

/// `gaswarm plan`: plans the mission, prints the plan JSON and writes the exports.
pub(crate) fn plan(args: &PlanArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.map)
        .with_context(|| format!("cannot read map file {}", args.map.display()))?;
    let grid = Grid::parse(&text).with_context(|| format!("invalid map {}", args.map.display()))?;
    let mission = Mission::new(grid, args.uavs, &args.starts).context("invalid mission")?;
    // Checked before planning, so a typo does not cost a GA run.
    let geo = args.export.geo().context("invalid georeference")?;
    let settings = args.settings(&mission).context("invalid settings")?;
    let pool = gaswarm::pool(args.threads)?;
    let started = Instant::now();
    let cancel = AtomicBool::new(false);
    let plan = pool.install(|| solve(&mission, &settings, &cancel, |_| {}));
    let view = PlanView::new(&plan, started.elapsed().as_millis() as u64);
    if args.render {
        eprint!("{}", super::render::render(mission.grid(), &plan));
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

/// `gaswarm export`: writes the exports of a saved plan JSON.
pub(crate) fn export(args: &ExportCommandArgs) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use clap::Parser;

    use gaswarm::plan::{GaConfig, GaParameters, RevisitConfig, RevisitParameters};

    use super::*;
    use crate::cli::{Cli, Command};

    fn mission() -> Mission {
        Mission::new(Grid::parse("....\n....\n").unwrap(), 2, &[]).unwrap()
    }

    fn settings(args: &[&str]) -> Result<Settings> {
        let mut argv = vec!["gaswarm", "plan", "map.txt", "--uavs", "2"];
        argv.extend_from_slice(args);
        match Cli::try_parse_from(argv).unwrap().command {
            Command::Plan(plan) => plan.settings(&mission()),
            other => panic!("parsed {other:?}"),
        }
    }

    #[test]
    fn defaults_are_the_library_defaults() {
        let expected = Settings::new(
            &mission(),
            gaswarm::wire::DEFAULT_PLANNER,
            PlanOptions::default(),
            GaConfig::default(),
            RevisitConfig::default(),
        )
        .unwrap();
        assert_eq!(settings(&[]).unwrap(), expected);
    }

    #[test]
    fn out_of_range_flags_are_named() {
        let err = settings(&["--tournament-size", "0"]).unwrap_err();
        assert!(format!("{err:#}").contains("--tournament-size"), "{err:#}");
        let err = settings(&["--restarts", "0"]).unwrap_err();
        assert!(format!("{err:#}").contains("--restarts"), "{err:#}");
        let err = settings(&["--planner", "paper", "--return-to-start"]).unwrap_err();
        assert!(format!("{err:#}").contains("return to start"), "{err:#}");
    }

    #[test]
    fn flags_set_the_settings() {
        let got = settings(&[
            "--planner",
            "revisit",
            "--seed",
            "7",
            "--population",
            "30",
            "--mutation-rate",
            "0.5",
            "--no-local-search",
            "--no-repair",
            "--max-epochs",
            "40",
            "--restarts",
            "3",
            "--budget",
            "10",
            "--uav-speed",
            "1/2",
            "--return-to-start",
        ])
        .unwrap();
        let expected = Settings::new(
            &mission(),
            Planner::Revisit,
            PlanOptions::new(true, vec![2]).unwrap(),
            GaConfig::new(GaParameters {
                seed: 7,
                population: 30,
                mutation_rate: 0.5,
                local_search: false,
                repair: false,
                max_epochs: Some(40),
                ..GaParameters::default()
            })
            .unwrap(),
            RevisitConfig::new(RevisitParameters {
                restarts: 3,
                budget: 10,
                ..RevisitParameters::default()
            })
            .unwrap(),
        )
        .unwrap();
        assert_eq!(got, expected);
    }
}
