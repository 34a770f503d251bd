//! Every file an operator needs in one ZIP (`missions.zip`): each UAV's `.plan` and
//! `.waypoints` (with battery limits, one pair per sortie, `uav-N-sortie-M`), the GeoJSON, the KML and a short manifest (`manifest.json`: UAV to vehicle,
//! altitude, speed, flight time, start time, drift and margin, the warnings).
//!
//! Written into memory with the `zip` crate (deflate); entries carry the DOS epoch as their
//! time, so the same plan gives the same bytes.

use std::io::{Cursor, Write as _};

use serde::Serialize;

use super::drift::missions_report;
use super::mission::{FlownPlan, FreeArea, sortie_missions, uav_mission};
use super::{ExportError, geojson, kml, qgc, require_geo, wpl, write};

/// `Content-Type` of [`missions_zip`].
pub const ZIP_CONTENT_TYPE: &str = "application/zip";
/// The file name of [`missions_zip`].
pub const MISSIONS_ZIP_FILE: &str = "missions.zip";
/// The manifest's name inside the archive.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Climb and descent rates for the flight-time estimate: ArduCopter's `WPNAV_SPEED_UP` and
/// `WPNAV_SPEED_DN` defaults, in m/s.
const CLIMB_M_S: f64 = 2.5;
const DESCENT_M_S: f64 = 1.5;

#[derive(Debug, Serialize)]
struct Manifest<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    job: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    label: Option<&'a str>,
    firmware: &'static str,
    end_action: &'static str,
    /// UTC, RFC 3339; absent when the timing is relative to each take-off.
    #[serde(skip_serializing_if = "Option::is_none")]
    start_time: Option<String>,
    epoch_s: f64,
    separation_epochs: u32,
    uavs: Vec<ManifestUav>,
    warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
struct ManifestUav {
    uav: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    vehicle: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sysid: Option<u8>,
    altitude_m: f64,
    speed_m_s: f64,
    /// Take-off, the route with its holds, and the end action's descent (none for `loiter`
    /// and `rtl`, whose flight home is not planned), in seconds.
    flight_time_s: f64,
    /// The route alone, first waypoint to last, in seconds.
    route_s: f64,
    hold_deviation_s: f64,
    expected_drift_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    margin_s: Option<f64>,
    drift_warning: bool,
    plan_file: String,
    waypoints_file: String,
    /// With battery limits, one mission per sortie; `plan_file` and `waypoints_file` are
    /// then the first sortie's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    sorties: Vec<ManifestSortie>,
}

#[derive(Debug, Serialize)]
struct ManifestSortie {
    sortie: usize,
    first_epoch: u32,
    last_epoch: u32,
    /// After the swarm's start, in seconds.
    take_off_s: f64,
    route_s: f64,
    plan_file: String,
    waypoints_file: String,
}

/// The ZIP of every UAV's mission files, the GeoJSON, the KML and the manifest.
///
/// # Errors
/// As [`uav_mission`] for the first UAV whose mission cannot be made.
pub fn missions_zip(flown: &FlownPlan<'_>) -> Result<Vec<u8>, ExportError> {
    let geo = require_geo(flown.geo)?;
    let flight = flown.flight;
    let missions = flown
        .plan
        .paths
        .iter()
        .map(|path| uav_mission(flown, path.uav))
        .collect::<Result<Vec<_>, _>>()?;
    let epoch_s = flown.epoch_s(geo);
    let drift = missions_report(flown, &missions)?;
    let area = FreeArea::new(flown.grid);
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut uavs = Vec::new();
    for mission in &missions {
        let start = super::uav_path(flown.plan, flown.grid, mission.uav)?.cells[0];
        let fence = area.fence(geo, start);
        let entry = drift.uav(mission.uav);
        let mut plan_file = write::plan_file(flight, mission.uav);
        let mut waypoints_file = write::waypoints_file(flight, mission.uav);
        // With battery limits each sortie is its own mission, from take-off to landing.
        let mut sorties = Vec::new();
        for sortie in sortie_missions(flown, mission.uav)? {
            let stem = format!(
                "{}-sortie-{}",
                write::uav_stem(flight, mission.uav),
                sortie.sortie + 1
            );
            let (plan, waypoints) = (format!("{stem}.plan"), format!("{stem}.waypoints"));
            files.push((
                plan.clone(),
                qgc::plan_text(flown, &sortie.mission, &fence, entry).into_bytes(),
            ));
            files.push((
                waypoints.clone(),
                wpl::waypoints_text(&sortie.mission).into_bytes(),
            ));
            sorties.push(ManifestSortie {
                sortie: sortie.sortie,
                first_epoch: sortie.first_epoch,
                last_epoch: sortie.last_epoch,
                take_off_s: round_s(sortie.take_off_s),
                route_s: round_s(sortie.mission.route_s),
                plan_file: plan,
                waypoints_file: waypoints,
            });
        }
        if let Some(first) = sorties.first() {
            plan_file.clone_from(&first.plan_file);
            waypoints_file.clone_from(&first.waypoints_file);
        } else {
            files.push((
                plan_file.clone(),
                qgc::plan_text(flown, mission, &fence, entry).into_bytes(),
            ));
            files.push((
                waypoints_file.clone(),
                wpl::waypoints_text(mission).into_bytes(),
            ));
        }
        let descent_s = match flight.end_action() {
            crate::flight::EndAction::Land => mission.altitude_m / DESCENT_M_S,
            _ => 0.0,
        };
        let vehicle = flight.vehicle(mission.uav);
        uavs.push(ManifestUav {
            uav: mission.uav,
            vehicle: vehicle.and_then(|v| v.name.clone()),
            sysid: vehicle.map(|v| v.sysid),
            altitude_m: mission.altitude_m,
            speed_m_s: mission.speed_m_s,
            flight_time_s: round_s(mission.altitude_m / CLIMB_M_S + mission.route_s + descent_s),
            route_s: round_s(mission.route_s),
            hold_deviation_s: round_s(mission.hold_deviation_s),
            expected_drift_s: entry.map_or(0.0, |d| d.expected_drift_s),
            margin_s: entry.and_then(|d| d.margin_s),
            drift_warning: entry.is_some_and(|d| d.warning),
            plan_file,
            waypoints_file,
            sorties,
        });
    }
    files.push((
        write::GEOJSON_FILE.to_owned(),
        geojson::feature_collection(flown)?.into_bytes(),
    ));
    files.push((
        write::KML_FILE.to_owned(),
        kml::plan_kml(flown)?.into_bytes(),
    ));
    let manifest = Manifest {
        job: flown.job,
        label: flown.label,
        firmware: flight.firmware().name(),
        end_action: flight.end_action().name(),
        start_time: flight
            .start_time()
            .map(|t| humantime::format_rfc3339_seconds(t).to_string()),
        epoch_s: round_s(epoch_s),
        separation_epochs: drift.separation_epochs,
        uavs,
        warnings: drift.warnings.clone(),
    };
    files.push((
        MANIFEST_FILE.to_owned(),
        serde_json::to_vec_pretty(&manifest).expect("the manifest serializes"),
    ));
    Ok(archive(&files))
}

fn round_s(seconds: f64) -> f64 {
    (seconds * 1000.0).round() / 1000.0
}

/// The files as a deflated ZIP in memory.
fn archive(files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    // Writing into a Vec cannot fail but for a bug in the writer.
    for (name, body) in files {
        zip.start_file(name.as_str(), options)
            .expect("a ZIP entry starts in memory");
        zip.write_all(body)
            .expect("a ZIP entry is written in memory");
    }
    zip.finish()
        .expect("a ZIP in memory is finished")
        .into_inner()
}

#[cfg(test)]
mod tests {
    use std::io::Read as _;

    use super::*;
    use crate::export::tests::{fixture, geo};
    use crate::flight::{Flight, FlightParts};

    #[test]
    fn every_file_and_a_manifest_in_one_zip() {
        let (grid, plan) = fixture();
        let flight = Flight::new(
            FlightParts {
                vehicles: vec![(1, 12, Some("bravo".to_owned()))],
                ..FlightParts::default()
            },
            2,
        )
        .unwrap();
        let geo = geo(0.0);
        let flown = FlownPlan {
            plan: &plan,
            grid: &grid,
            geo: Some(&geo),
            flight: &flight,
            job: Some("j"),
            label: None,
        };
        let bytes = missions_zip(&flown).unwrap();
        assert_eq!(
            bytes,
            missions_zip(&flown).unwrap(),
            "the same bytes each time"
        );
        let mut archive = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        let mut names: Vec<String> = archive
            .file_names()
            .map(|name| name.unwrap().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "manifest.json",
                "plan.geojson",
                "plan.kml",
                "uav-0.plan",
                "uav-0.waypoints",
                "uav-1-bravo.plan",
                "uav-1-bravo.waypoints"
            ]
        );
        let mut text = String::new();
        archive
            .by_name("manifest.json")
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        let manifest: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(manifest["uavs"][1]["vehicle"], "bravo");
        assert_eq!(manifest["uavs"][1]["sysid"], 12);
        assert_eq!(manifest["uavs"][1]["altitude_m"], 33.0);
        // UAV 0: 30 m up at 2.5 m/s, 5 moves of 2 s, 20 s down at 1.5 m/s.
        assert_eq!(manifest["uavs"][0]["flight_time_s"], 12.0 + 10.0 + 20.0);
        assert_eq!(manifest["end_action"], "land");
    }
}
