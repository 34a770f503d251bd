//! `gaswarm plan` and `gaswarm export`: plan a mission on a map file, and export a plan for
//! ground stations and maps.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;

use gaswarm::export::mission::FlownPlan;
use gaswarm::geo::GeoRef;
use gaswarm::plan::{Cell, Grid, Mission, PlanOptions, Planner, Settings, TargetGap, solve};
use gaswarm::wire::{FieldSpec, LatLonView, PlanView, RotationView, RuleView};

use super::args::{ExportArgs, GaArgs, RevisitArgs, parse_planner};

#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// Map file: one row per line, `.` free, `#` obstacle, `;` comment lines.
    #[arg(required_unless_present = "field")]
    pub map: Option<PathBuf>,
    /// A field on the Earth instead of a map: a GeoJSON Polygon or MultiPolygon (bare, a
    /// Feature or a FeatureCollection; holes are no-go zones) or a KML document; needs
    /// --cell-size and --launch. The grid, starts and georeference come from it.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["map", "starts", "geo", "geo_lat"], requires_all = ["cell_size", "launch"])]
    pub field: Option<PathBuf>,
    /// Launch point `LAT,LON` of the next UAV (with --field); UAVs beyond the last one start
    /// on the free cells nearest it.
    #[arg(long = "launch", value_parser = parse_lat_lon, allow_negative_numbers = true, requires = "field")]
    pub launch: Vec<LatLonView>,
    /// A GeoJSON no-go zone to keep out of (with --field); repeat for more.
    #[arg(long = "no-go", value_name = "FILE", requires = "field")]
    pub no_go: Vec<PathBuf>,
    /// Keep-out distance from every edge of the field and its no-go zones, in metres.
    #[arg(long, requires = "field")]
    pub margin: Option<f64>,
    /// The field grid's rotation in degrees clockwise from north, or `auto`.
    #[arg(long, requires = "field", value_parser = parse_rotation)]
    pub field_rotation: Option<RotationView>,
    /// Keep every part of a free cell out of the no-go zones, not only its centre.
    #[arg(long, requires = "field")]
    pub cell_clear: bool,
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
    /// No UAV enters a cell another UAV was in within the last K epochs (0: never two in one
    /// cell, no swaps); revisit and greedy planners.
    #[arg(long, value_name = "K", default_value_t = 0,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(gaswarm::plan::MAX_SEPARATION)))]
    pub separation_epochs: u32,
    /// Battery limits: the most epochs one sortie may last, take-off to landing; one number
    /// for every UAV, or a comma-separated list with one per UAV (revisit and greedy
    /// planners). Each UAV flies as many sorties from its start as it needs.
    #[arg(long, value_name = "N[,N...]", value_delimiter = ',')]
    pub sortie_epochs: Vec<u32>,
    /// Battery limits: the fewest epochs a UAV stays on its start between two sorties.
    #[arg(long, value_name = "N", requires = "sortie_epochs")]
    pub swap_epochs: Option<u32>,
    #[command(flatten)]
    pub revisit: RevisitArgs,
    /// End the search after this many seconds with the best plan found (stop reason
    /// time_limit).
    #[arg(long, value_name = "SECONDS", value_parser = parse_time_limit)]
    pub time_limit: Option<Duration>,
    /// End the search as soon as the plan is within this many percent of the lower bound
    /// (stop reason target_gap).
    #[arg(long, value_name = "PCT", value_parser = parse_target_gap)]
    pub target_gap: Option<TargetGap>,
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
        let options = PlanOptions::new(self.return_to_start, self.speeds.clone())
            .context("--uav-speed")?
            .with_separation(self.separation_epochs)
            .context("--separation-epochs")?;
        let options = if self.sortie_epochs.is_empty() {
            options
        } else {
            options
                .with_sorties(self.sortie_epochs.clone(), self.swap_epochs.unwrap_or(0))
                .context("--sortie-epochs")?
        };
        let settings = Settings::new(
            mission,
            self.planner,
            options,
            self.ga.config()?,
            self.revisit.config()?,
        )?;
        Ok(match self.target_gap {
            Some(target_gap) => settings.with_target_gap(target_gap),
            None => settings,
        })
    }
}

/// Parses `--time-limit`: a positive number of seconds.
pub(crate) fn parse_time_limit(text: &str) -> Result<Duration, String> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|&seconds| seconds > 0.0)
        .and_then(|seconds| Duration::try_from_secs_f64(seconds).ok())
        .ok_or_else(|| format!("{text:?} is not a time limit: write a number of seconds above 0"))
}

/// Parses `--target-gap`: a percentage of the lower bound.
pub(crate) fn parse_target_gap(text: &str) -> Result<TargetGap, String> {
    let pct = text
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("{text:?} is not a percentage"))?;
    TargetGap::new(pct).map_err(|err| err.to_string())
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

/// Parses a position `LAT,LON`.
pub(crate) fn parse_lat_lon(text: &str) -> Result<LatLonView, String> {
    let (lat, lon) = text
        .split_once(',')
        .ok_or_else(|| format!("{text:?} is not a position: write LAT,LON"))?;
    let number = |part: &str| {
        part.trim()
            .parse::<f64>()
            .map_err(|_| format!("{text:?} is not a position: LAT and LON are numbers"))
    };
    Ok(LatLonView {
        lat: number(lat)?,
        lon: number(lon)?,
    })
}

/// Parses a rotation: degrees or `auto`.
pub(crate) fn parse_rotation(text: &str) -> Result<RotationView, String> {
    if text.trim() == "auto" {
        return serde_json::from_str("\"auto\"").map_err(|err| err.to_string());
    }
    text.trim()
        .parse::<f64>()
        .map(RotationView::Degrees)
        .map_err(|_| format!("{text:?} is not a rotation: write degrees or auto"))
}

/// The grid, starts and georeference of `plan --field`.
fn field_mission(args: &PlanArgs, path: &PathBuf) -> Result<(Grid, Vec<Cell>, GeoRef)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read field file {}", path.display()))?;
    let (boundary, kml) = if text.trim_start().starts_with('<') {
        (None, Some(text))
    } else {
        let value = serde_json::from_str(&text)
            .with_context(|| format!("{} is neither GeoJSON nor KML", path.display()))?;
        (Some(value), None)
    };
    let no_go = args
        .no_go
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read no-go file {}", path.display()))?;
            serde_json::from_str(&text)
                .with_context(|| format!("{} is not GeoJSON", path.display()))
        })
        .collect::<Result<Vec<serde_json::Value>>>()?;
    let spec = FieldSpec {
        boundary,
        kml,
        no_go,
        margin_m: args.margin,
        cell_size_m: args.export.cell_size.context("--field needs --cell-size")?,
        rotation_deg: args.field_rotation,
        rule: args.cell_clear.then_some(RuleView::CellClear),
        altitude_m: Some(args.export.altitude),
        speed_m_s: Some(args.export.speed),
        // The flight flags go to the exports.
    };
    let raster = spec
        .rasterise(&args.launch, Some(args.uavs))
        .map_err(|err| anyhow::anyhow!("invalid field {}: {err}", path.display()))?;
    eprintln!(
        "field: {} x {} grid, {} free cells, rotation {} degrees",
        raster.grid.height(),
        raster.grid.width(),
        raster.grid.n_free(),
        raster.rotation_deg
    );
    if !raster.dropped.is_empty() {
        let sample: Vec<String> = raster
            .dropped
            .iter()
            .take(10)
            .map(Cell::to_string)
            .collect();
        eprintln!(
            "field: {} cells no launch point reaches were dropped (first: {})",
            raster.dropped.len(),
            sample.join(", ")
        );
    }
    Ok((raster.grid, raster.starts, raster.geo))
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
    let (mission, geo) = match (&args.field, &args.map) {
        (Some(field), _) => {
            let (grid, starts, geo) = field_mission(args, field)?;
            let mission = Mission::new(grid, args.uavs, &starts).context("invalid mission")?;
            (mission, Some(geo))
        }
        (None, Some(map)) => {
            let text = std::fs::read_to_string(map)
                .with_context(|| format!("cannot read map file {}", map.display()))?;
            let grid =
                Grid::parse(&text).with_context(|| format!("invalid map {}", map.display()))?;
            let mission = Mission::new(grid, args.uavs, &args.starts).context("invalid mission")?;
            // Checked before planning, so a typo does not cost a GA run.
            let geo = args.export.geo().context("invalid georeference")?;
            (mission, geo)
        }
        (None, None) => anyhow::bail!("give a map file or --field"),
    };
    let settings = args.settings(&mission).context("invalid settings")?;
    let pool = gaswarm::pool(args.threads)?;
    let started = Instant::now();
    let millis = || u64::try_from(started.elapsed().as_millis()).unwrap_or(u64::MAX);
    let cancel = AtomicBool::new(false);
    let time_up = AtomicBool::new(false);
    // Each progress report carries the best fitness so far: the last one that changed it
    // marks the time to the best plan (the core has no clock).
    let mut best_fitness = None;
    let mut best_ms = 0;
    let (done, finished) = mpsc::channel::<()>();
    let plan = std::thread::scope(|scope| {
        if let Some(limit) = args.time_limit {
            let (cancel, time_up) = (&cancel, &time_up);
            // Raises the stop at the deadline, unless the run ended first (its sender gone).
            scope.spawn(move || {
                if let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(limit) {
                    time_up.store(true, Ordering::SeqCst);
                    cancel.store(true, Ordering::SeqCst);
                }
            });
        }
        let plan = pool.install(|| {
            solve(&mission, &settings, &cancel, |progress| {
                if best_fitness != Some(progress.best_fitness) {
                    best_fitness = Some(progress.best_fitness);
                    best_ms = millis();
                }
            })
        });
        drop(done);
        plan
    });
    let plan = if time_up.load(Ordering::SeqCst) {
        plan.stopped_for_time()
    } else {
        plan
    };
    let view = PlanView::new(&plan, millis(), best_ms);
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
        let flight = args.export.flight(mission.n_uavs(), geo.as_ref())?;
        write_exports(dir, &view, mission.grid(), geo.as_ref(), &flight)?;
    }
    Ok(())
}

/// Writes the exports into `dir` and reports each UAV's altitude, drift and margin on stderr.
fn write_exports(
    dir: &std::path::Path,
    view: &PlanView,
    grid: &Grid,
    geo: Option<&GeoRef>,
    flight: &gaswarm::flight::Flight,
) -> Result<()> {
    let flown = FlownPlan {
        plan: view,
        grid,
        geo,
        flight,
        job: None,
        label: None,
    };
    for path in gaswarm::export::write::write_all(dir, &flown)? {
        eprintln!("wrote {}", path.display());
    }
    if geo.is_some() {
        let report = gaswarm::export::drift::plan_report(&flown)?;
        for uav in &report.uavs {
            let margin = uav
                .margin_s
                .map_or("none needed (own layer)".to_owned(), |m| {
                    format!("{m:.1} s")
                });
            eprintln!(
                "uav {}: {} m, drift up to {:.1} s, margin {margin}",
                uav.uav, uav.altitude_m, uav.expected_drift_s
            );
        }
        for warning in &report.warnings {
            eprintln!("warning: {warning}");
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
    let flight = args.export.flight(view.uavs, geo.as_ref())?;
    write_exports(dir, &view, &grid, geo.as_ref(), &flight)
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
    fn search_budgets_are_parsed_and_checked() {
        let got = settings(&["--target-gap", "5"]).unwrap();
        assert_eq!(got.target_gap(), TargetGap::new(5.0).unwrap());
        let argv = [
            "gaswarm",
            "plan",
            "map.txt",
            "--uavs",
            "2",
            "--time-limit",
            "2.5",
        ];
        match Cli::try_parse_from(argv).unwrap().command {
            Command::Plan(plan) => assert_eq!(plan.time_limit, Some(Duration::from_millis(2500))),
            other => panic!("parsed {other:?}"),
        }
        for (flag, bad) in [
            ("--time-limit", "0"),
            ("--time-limit", "soon"),
            ("--target-gap", "-1"),
        ] {
            let arg = format!("{flag}={bad}");
            let argv = ["gaswarm", "plan", "map.txt", "--uavs", "2", &arg];
            let err = Cli::try_parse_from(argv).unwrap_err().to_string();
            assert!(err.contains(flag), "{err}");
        }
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

    #[test]
    fn a_field_takes_launch_points_and_excludes_a_map() {
        let parse = |args: &[&str]| {
            let mut argv = vec!["gaswarm", "plan"];
            argv.extend_from_slice(args);
            Cli::try_parse_from(argv).map(|cli| match cli.command {
                Command::Plan(plan) => plan,
                other => panic!("parsed {other:?}"),
            })
        };
        let args = parse(&[
            "--field",
            "f.geojson",
            "--cell-size",
            "10",
            "--uavs",
            "2",
            "--launch",
            "47.39,-8.54",
            "--launch",
            "47.4, 8.5",
            "--field-rotation",
            "auto",
        ])
        .unwrap();
        assert_eq!(args.map, None);
        assert_eq!(args.export.cell_size, Some(10.0));
        assert_eq!(
            args.launch,
            [
                LatLonView {
                    lat: 47.39,
                    lon: -8.54
                },
                LatLonView {
                    lat: 47.4,
                    lon: 8.5
                }
            ]
        );
        assert!(matches!(args.field_rotation, Some(RotationView::Auto(_))));
        // A map and a field, a field without launch points, launch points without a field.
        assert!(
            parse(&[
                "m.txt",
                "--field",
                "f",
                "--cell-size",
                "10",
                "--launch",
                "1,2",
                "--uavs",
                "1"
            ])
            .is_err()
        );
        assert!(parse(&["--field", "f", "--cell-size", "10", "--uavs", "1"]).is_err());
        assert!(parse(&["m.txt", "--launch", "1,2", "--uavs", "1"]).is_err());
        assert!(parse_lat_lon("47.39").is_err());
        assert_eq!(parse_rotation("12.5"), Ok(RotationView::Degrees(12.5)));
    }
}
