//! Argument pieces that several subcommands share: the planner name, the GA and revisit
//! parameters, where to write exports with their georeference, and the output folder of
//! the experiments.
//!
//! Every default comes from the library's constant or `Default` impl, so `--help` and the
//! API cannot drift apart.

use std::path::PathBuf;

use clap::Args;

use anyhow::{Result, anyhow};
use gaswarm::flight::{EndAction, Firmware, Flight, FlightField, FlightParts};
use gaswarm::geo::{GeoError, GeoRef, LatLon};

use gaswarm::plan::{
    ConfigError, GaConfig, GaParameters, Planner, RevisitConfig, RevisitParameters,
};
use gaswarm::wire::GeoView;

/// Where `experiment` and `scale` write their reports unless told otherwise.
pub(crate) const DEFAULT_OUT_DIR: &str = "experiment-out";

/// Parses a planner name (`paper`, `revisit`, `greedy`).
pub(crate) fn parse_planner(name: &str) -> Result<Planner, String> {
    Planner::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Planner::ALL.iter().map(|p| p.name()).collect();
        format!(
            "unknown planner {name:?}; choose one of {}",
            names.join(", ")
        )
    })
}

/// GA parameters; every default is [`GaParameters::default`].
#[derive(Debug, Args, Clone)]
pub(crate) struct GaArgs {
    /// Seed of every random choice.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Individuals per generation.
    #[arg(long, default_value_t = GaParameters::default().population)]
    pub population: usize,
    /// Generation limit.
    #[arg(long, default_value_t = GaParameters::default().generations)]
    pub generations: u32,
    /// Probability of crossover per child.
    #[arg(long, default_value_t = GaParameters::default().crossover_rate)]
    pub crossover_rate: f64,
    /// Probability of mutation per gene on a flown path.
    #[arg(long, default_value_t = GaParameters::default().mutation_rate)]
    pub mutation_rate: f64,
    /// Tournament size.
    #[arg(long, default_value_t = GaParameters::default().tournament_size)]
    pub tournament_size: usize,
    /// Elites kept per generation.
    #[arg(long, default_value_t = GaParameters::default().elites)]
    pub elites: usize,
    /// Simulation epoch limit [default: 2 x the count bound].
    #[arg(long)]
    pub max_epochs: Option<u32>,
    /// Turn off the memetic hill-climbing of each new best individual.
    #[arg(long)]
    pub no_local_search: bool,
    /// Generations without improvement before a restart (0: never).
    #[arg(long, default_value_t = GaParameters::default().stagnation)]
    pub stagnation: u32,
    /// Turn off the repair of genes that would trap a UAV on its own trail.
    #[arg(long)]
    pub no_repair: bool,
}

/// A parameter out of range, named by its flag (`--tournament-size`).
fn flag_error(err: &ConfigError) -> anyhow::Error {
    anyhow!("--{}: {}", err.field.replace('_', "-"), err.problem)
}

impl GaArgs {
    /// The parameters given, over [`GaParameters::default`], not yet validated.
    pub(crate) fn parameters(&self) -> GaParameters {
        let defaults = GaParameters::default();
        GaParameters {
            population: self.population,
            generations: self.generations,
            crossover_rate: self.crossover_rate,
            mutation_rate: self.mutation_rate,
            tournament_size: self.tournament_size,
            elites: self.elites,
            seed: self.seed.unwrap_or(defaults.seed),
            max_epochs: self.max_epochs.or(defaults.max_epochs),
            local_search: defaults.local_search && !self.no_local_search,
            repair: defaults.repair && !self.no_repair,
            stagnation: self.stagnation,
        }
    }

    /// The validated configuration.
    ///
    /// # Errors
    /// A parameter out of range, named by its flag.
    pub(crate) fn config(&self) -> Result<GaConfig> {
        GaConfig::new(self.parameters()).map_err(|err| flag_error(&err))
    }
}

/// Revisit planner parameters; every default is [`RevisitParameters::default`].
#[derive(Debug, Args, Clone)]
pub(crate) struct RevisitArgs {
    /// Revisit planner: starting partitions searched.
    #[arg(long, default_value_t = RevisitParameters::default().restarts)]
    pub restarts: u32,
    /// Revisit planner: route evaluations per restart's local search (up to 8 UAVs; (k/8)² times
    /// as many with k > 8 UAVs, in routes of at most 1000 x budget cells).
    #[arg(long, default_value_t = RevisitParameters::default().budget)]
    pub budget: u64,
    /// Revisit planner: the decoder GA's population on small maps.
    #[arg(long, default_value_t = RevisitParameters::default().decoder_population)]
    pub decoder_population: usize,
    /// Revisit planner: the decoder GA's generation limit on small maps.
    #[arg(long, default_value_t = RevisitParameters::default().decoder_generations)]
    pub decoder_generations: u32,
}

impl RevisitArgs {
    /// The validated configuration: the given parameters over
    /// [`RevisitParameters::default`].
    ///
    /// # Errors
    /// A parameter out of range, named by its flag.
    pub(crate) fn config(&self) -> Result<RevisitConfig> {
        RevisitConfig::new(RevisitParameters {
            restarts: self.restarts,
            budget: self.budget,
            decoder_population: self.decoder_population,
            decoder_generations: self.decoder_generations,
            ..RevisitParameters::default()
        })
        .map_err(|mut err| {
            // The decoder GA names its own fields; here they have the decoder's flags.
            err.field = match err.field {
                "population" => "decoder_population",
                "generations" => "decoder_generations",
                field => field,
            };
            flag_error(&err)
        })
    }
}

/// Where to write the exports, and the georeference the geographic ones need.
#[derive(Debug, Args)]
pub(crate) struct ExportArgs {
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
    /// Side of a cell, in metres (with --geo-lat, or with `plan --field`).
    #[arg(long)]
    pub cell_size: Option<f64>,
    /// Azimuth of the grid's "up" (decreasing rows), clockwise from true north, in degrees.
    #[arg(
        long,
        requires = "geo_lat",
        allow_negative_numbers = true,
        default_value_t = GeoView::DEFAULT_ROTATION_DEG
    )]
    pub rotation: f64,
    /// Flight altitude above home, in metres.
    #[arg(long, requires = "geo_lat", default_value_t = GeoView::DEFAULT_ALTITUDE_M)]
    pub altitude: f64,
    /// Ground speed, in metres per second; an epoch lasts cell size / speed.
    #[arg(long, requires = "geo_lat", default_value_t = GeoView::DEFAULT_SPEED_M_S)]
    pub speed: f64,
    /// Altitude step between UAVs, in metres (UAV i flies at altitude + i x step); 0 flies
    /// every UAV at one altitude. Default 3 (0 for one UAV).
    #[arg(long, requires = "dir")]
    pub altitude_step: Option<f64>,
    /// What each UAV does after its last cell.
    #[arg(long, requires = "dir", value_enum, default_value_t = EndActionArg::Land)]
    pub end_action: EndActionArg,
    /// The autopilot the mission files are for.
    #[arg(long, requires = "dir", value_enum, default_value_t = FirmwareArg::Ardupilot)]
    pub firmware: FirmwareArg,
    /// Common start, UTC in RFC 3339 (e.g. 2026-12-15T07:30:00Z): ArduPilot missions wait
    /// for it after take-off.
    #[arg(long, requires = "dir", value_parser = humantime::parse_rfc3339)]
    pub start_time: Option<std::time::SystemTime>,
    /// Camera trigger distance, in metres (the gimbal points down).
    #[arg(long, requires = "dir")]
    pub trigger_distance: Option<f64>,
}

/// `--end-action`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum EndActionArg {
    Land,
    Rtl,
    Loiter,
}

/// `--firmware`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum FirmwareArg {
    Ardupilot,
    Px4,
}

/// Why the command line's georeference is unusable.
#[derive(Debug, thiserror::Error)]
pub(crate) enum GeoArgsError {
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
    #[error("--cell-size needs --geo-lat and --geo-lon (or, for `plan`, --field)")]
    CellSizeAlone,
}

impl ExportArgs {
    /// How the mission is flown, for `n_uavs` UAVs; altitude and speed from `geo` when there
    /// is one (a `--geo` file carries its own), else from the flags.
    ///
    /// # Errors
    /// A setting out of range, naming its flag.
    pub(crate) fn flight(&self, n_uavs: usize, geo: Option<&GeoRef>) -> Result<Flight> {
        let parts = FlightParts {
            altitude_m: geo.map_or(self.altitude, GeoRef::altitude_m),
            altitude_step_m: self.altitude_step,
            speed_m_s: geo.map_or(self.speed, GeoRef::speed_m_s),
            end_action: match self.end_action {
                EndActionArg::Land => EndAction::Land,
                EndActionArg::Rtl => EndAction::Rtl,
                EndActionArg::Loiter => EndAction::Loiter,
            },
            firmware: match self.firmware {
                FirmwareArg::Ardupilot => Firmware::ArduPilot,
                FirmwareArg::Px4 => Firmware::Px4,
            },
            start_time: self.start_time,
            trigger_distance_m: self.trigger_distance,
            vehicles: Vec::new(),
        };
        Flight::new(parts, n_uavs).map_err(|err| {
            let flag = match err.field {
                FlightField::Altitude => "--altitude",
                FlightField::AltitudeStep => "--altitude-step",
                FlightField::Speed => "--speed",
                FlightField::StartTime => "--start-time",
                FlightField::TriggerDistance => "--trigger-distance",
                FlightField::Vehicle { .. } => "vehicles",
            };
            anyhow!("{flag}: {err}")
        })
    }

    /// The georeference given by `--geo FILE` or by the `--geo-*` flags, if any, validated.
    ///
    /// # Errors
    /// A [`GeoArgsError`] when the file cannot be read or parsed, or a value is out of range.
    pub(crate) fn geo(&self) -> Result<Option<GeoRef>, GeoArgsError> {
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
        if self.geo_lat.is_none() && self.cell_size.is_some() {
            return Err(GeoArgsError::CellSizeAlone);
        }
        let (Some(lat), Some(lon), Some(cell_size_m)) =
            (self.geo_lat, self.geo_lon, self.cell_size)
        else {
            return Ok(None);
        };
        Ok(Some(GeoRef::new(
            LatLon { lat, lon },
            cell_size_m,
            self.rotation,
            self.altitude,
            self.speed,
        )?))
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command};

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
}
