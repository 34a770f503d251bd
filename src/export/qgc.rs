//! One UAV's mission as a QGroundControl `.plan` file (JSON, plan `version` 1, mission
//! `version` 2), as QGC's loader (`MissionController::_loadJsonMissionFileV2`) and Mission
//! Planner's (`MissionFile.cs`) read it.
//!
//! The items are [`super::mission`]'s: take-off, speed, the waypoints with their holds, the
//! end action; each a `SimpleItem` with `doJumpId` counting from 1.
//! Items with a position carry QGC's `AltitudeMode` 1 (relative), `Altitude` and a null
//! `AMSLAltAboveTerrain`, as QGC writes them.
//!
//! Mission Planner reads the file with Newtonsoft.Json into declared types: `params` is a
//! list of doubles (a `null` fails) and `cruiseSpeed`/`hoverSpeed` are integers (a fraction
//! fails). So an ArduPilot file has no null anywhere (a waypoint's yaw is 0, which ArduCopter
//! does not use) and both speeds are whole metres per second (they only feed the ground
//! station's time estimates; the vehicle gets `DO_CHANGE_SPEED`).
//! A PX4 file keeps QGC's `null` (NaN) yaw, which keeps PX4's heading mode.
//!
//! `geoFence` holds the UAV's fence (QGC `GeoFenceController`, version 2): the inclusion
//! polygon and the exclusion polygons of [`super::mission::Fence`].
//! The member `gaswarm` (ignored by both loaders) names the job, its label, the UAV, its
//! vehicle and altitude, and the notes on timing.
//! `plannedHomePosition` is the centre of the UAV's start cell at altitude 0: the ground's
//! height above mean sea level is not known here, and every item is relative to home.

use serde::Serialize;

use super::ExportError;
use super::drift::UavDrift;
use super::mission::{Fence, FlownPlan, FreeArea, Item, UavMission, VEHICLE_TYPE, uav_mission};
use crate::geo::LatLon;

/// QGC's `AltMode` "Relative", the counterpart of frame 3.
const ALTITUDE_MODE_RELATIVE: u32 = 1;

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
struct PlanFile<'a> {
    file_type: &'static str,
    version: u32,
    ground_station: &'static str,
    mission: Mission,
    geo_fence: GeoFence,
    rally_points: RallyPoints,
    gaswarm: About<'a>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
struct Mission {
    version: u32,
    firmware_type: u32,
    vehicle_type: u32,
    cruise_speed: u32,
    hover_speed: u32,
    global_plan_altitude_mode: u32,
    items: Vec<SimpleItem>,
    /// `[lat, lon, altitude AMSL]`.
    planned_home_position: [f64; 3],
}

#[derive(Debug, Serialize)]
struct SimpleItem {
    #[serde(rename = "type")]
    kind: &'static str,
    command: u32,
    frame: u32,
    #[serde(rename = "autoContinue")]
    auto_continue: bool,
    #[serde(rename = "doJumpId")]
    do_jump_id: usize,
    /// param1..4, lat, lon, alt; `None` is QGC's `null` (NaN).
    params: [Option<f64>; 7],
    #[serde(rename = "AltitudeMode", skip_serializing_if = "Option::is_none")]
    altitude_mode: Option<u32>,
    #[serde(rename = "Altitude", skip_serializing_if = "Option::is_none")]
    altitude: Option<f64>,
    /// Written (as null) only beside `Altitude`.
    #[serde(
        rename = "AMSLAltAboveTerrain",
        skip_serializing_if = "Option::is_none"
    )]
    amsl_alt_above_terrain: Option<Option<f64>>,
}

#[derive(Debug, Serialize)]
struct GeoFence {
    circles: [(); 0],
    polygons: Vec<FencePolygon>,
    version: u32,
}

#[derive(Debug, Serialize)]
struct FencePolygon {
    inclusion: bool,
    /// `[lat, lon]` pairs, an open ring.
    polygon: Vec<[f64; 2]>,
    version: u32,
}

#[derive(Debug, Serialize)]
struct RallyPoints {
    points: [(); 0],
    version: u32,
}

#[derive(Debug, Serialize)]
struct About<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    job: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    label: Option<&'a str>,
    uav: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    vehicle: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sysid: Option<u8>,
    firmware: &'static str,
    altitude_m: f64,
    speed_m_s: f64,
    end_action: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    start_time: Option<String>,
    hold_deviation_s: f64,
    /// The part of the first waypoint's hold that waits for the climb of the UAVs beside it
    /// (see `export::mission`).
    climb_hold_s: f64,
    /// How late the UAV can be at its end (see `export::drift`).
    #[serde(skip_serializing_if = "Option::is_none")]
    expected_drift_s: Option<f64>,
    /// The time margin to the nearest UAV on its altitude; absent on a layer of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    margin_s: Option<f64>,
    drift_warning: bool,
    notes: Vec<&'a str>,
}

/// The `.plan` file of UAV `uav` (numbered as in the plan JSON, from 0), pretty-printed.
///
/// # Errors
/// As [`uav_mission`].
pub fn mission_plan(flown: &FlownPlan<'_>, uav: usize) -> Result<String, ExportError> {
    let mission = uav_mission(flown, uav)?;
    let geo = super::require_geo(flown.geo)?;
    let start = super::uav_path(flown.plan, flown.grid, uav)?.cells[0];
    let fence = FreeArea::new(flown.grid).fence(geo, start);
    let report = super::drift::plan_report(flown)?;
    Ok(plan_text(flown, &mission, &fence, report.uav(uav)))
}

/// The `.plan` text of a built mission with its fence and its drift.
pub(crate) fn plan_text(
    flown: &FlownPlan<'_>,
    mission: &UavMission,
    fence: &Fence,
    drift: Option<&UavDrift>,
) -> String {
    let flight = flown.flight;
    let vehicle = flight.vehicle(mission.uav);
    // Whole metres per second for Mission Planner's integer fields, at least 1.
    let estimate_speed = mission.speed_m_s.round().max(1.0) as u32;
    let pair = |p: &LatLon| [p.lat, p.lon];
    let mut polygons: Vec<FencePolygon> = fence
        .inclusion
        .iter()
        .map(|ring| FencePolygon {
            inclusion: true,
            polygon: ring.iter().map(pair).collect(),
            version: 1,
        })
        .collect();
    polygons.extend(fence.exclusion.iter().map(|ring| FencePolygon {
        inclusion: false,
        polygon: ring.iter().map(pair).collect(),
        version: 1,
    }));
    let file = PlanFile {
        file_type: "Plan",
        version: 1,
        ground_station: "gaswarm",
        mission: Mission {
            version: 2,
            firmware_type: flight.firmware().mav_autopilot(),
            vehicle_type: VEHICLE_TYPE,
            cruise_speed: estimate_speed,
            hover_speed: estimate_speed,
            global_plan_altitude_mode: ALTITUDE_MODE_RELATIVE,
            items: mission
                .items
                .iter()
                .enumerate()
                .map(|(idx, item)| simple_item(item, idx + 1))
                .collect(),
            planned_home_position: [mission.home.lat, mission.home.lon, 0.0],
        },
        geo_fence: GeoFence {
            circles: [],
            polygons,
            version: 2,
        },
        rally_points: RallyPoints {
            points: [],
            version: 2,
        },
        gaswarm: About {
            job: flown.job,
            label: flown.label,
            uav: mission.uav,
            vehicle: vehicle.and_then(|v| v.name.as_deref()),
            sysid: vehicle.map(|v| v.sysid),
            firmware: flight.firmware().name(),
            altitude_m: mission.altitude_m,
            speed_m_s: mission.speed_m_s,
            end_action: flight.end_action().name(),
            start_time: flight
                .start_time()
                .map(|t| humantime::format_rfc3339_seconds(t).to_string()),
            hold_deviation_s: (mission.hold_deviation_s * 1000.0).round() / 1000.0,
            climb_hold_s: (mission.climb_hold_s * 1000.0).round() / 1000.0,
            expected_drift_s: drift.map(|d| d.expected_drift_s),
            margin_s: drift.and_then(|d| d.margin_s),
            drift_warning: drift.is_some_and(|d| d.warning),
            notes: mission
                .notes
                .iter()
                .chain(&fence.notes)
                .map(String::as_str)
                .collect(),
        },
    };
    serde_json::to_string_pretty(&file).expect(".plan values serialize")
}

fn simple_item(item: &Item, do_jump_id: usize) -> SimpleItem {
    let positioned = item.has_position();
    let altitude = item.params[6];
    SimpleItem {
        kind: "SimpleItem",
        command: item.command,
        frame: item.frame,
        auto_continue: true,
        do_jump_id,
        params: item.params.map(|p| p.is_finite().then_some(p)),
        altitude_mode: positioned.then_some(ALTITUDE_MODE_RELATIVE),
        altitude: positioned.then_some(altitude),
        amsl_alt_above_terrain: positioned.then_some(None),
    }
}

#[cfg(test)]
mod tests {
    use serde_json::Value;

    use super::*;
    use crate::export::tests::{fixture, flown, geo, plan_view};
    use crate::flight::{Firmware, Flight, FlightParts};
    use crate::plan::{Cell, Grid};

    /// QGC's required-key rules for a plan file, as its loader applies them.
    fn assert_loads_in_qgc(plan: &Value) {
        assert_eq!(plan["fileType"], "Plan");
        assert_eq!(plan["version"], 1);
        let mission = &plan["mission"];
        assert!((1..=2).contains(&mission["version"].as_u64().unwrap()));
        assert!(mission["firmwareType"].is_u64());
        let home = mission["plannedHomePosition"].as_array().unwrap();
        assert_eq!(home.len(), 3);
        assert!(home.iter().all(Value::is_number));
        let items = mission["items"].as_array().unwrap();
        assert!(!items.is_empty());
        for item in items {
            assert_eq!(item["type"], "SimpleItem");
            assert!(item["frame"].is_u64() && item["command"].is_u64());
            assert!(item["autoContinue"].is_boolean());
            let params = item["params"].as_array().unwrap();
            assert_eq!(params.len(), 7);
            assert!(params.iter().all(|p| p.is_number() || p.is_null()));
        }
        for polygon in plan["geoFence"]["polygons"].as_array().unwrap() {
            assert!(polygon["inclusion"].is_boolean() && polygon["version"].is_u64());
            assert!(polygon["polygon"].as_array().unwrap().len() >= 3);
        }
    }

    /// Mission Planner's declared types (`MissionFile.cs`): integer speeds and ids, params a
    /// list of doubles without nulls.
    fn assert_loads_in_mission_planner(plan: &Value) {
        let mission = &plan["mission"];
        for key in [
            "cruiseSpeed",
            "hoverSpeed",
            "firmwareType",
            "vehicleType",
            "version",
        ] {
            assert!(mission[key].is_u64(), "{key}: {}", mission[key]);
        }
        for item in mission["items"].as_array().unwrap() {
            assert!(item["doJumpId"].is_u64() && item["frame"].is_u64());
            assert!(
                item["params"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .all(Value::is_number),
                "{item}"
            );
        }
    }

    fn parsed(uav: usize, rotation: f64, parts: FlightParts) -> Value {
        let (grid, plan) = fixture();
        let flight = Flight::new(parts, 2).unwrap();
        let geo = geo(rotation);
        let flown = FlownPlan {
            plan: &plan,
            grid: &grid,
            geo: Some(&geo),
            flight: &flight,
            job: Some("job-1"),
            label: Some("north field"),
        };
        serde_json::from_str(&mission_plan(&flown, uav).unwrap()).unwrap()
    }

    #[test]
    fn a_valid_plan_from_take_off_to_landing() {
        let plan = parsed(0, 0.0, FlightParts::default());
        assert_loads_in_qgc(&plan);
        assert_loads_in_mission_planner(&plan);
        assert_eq!(plan["groundStation"], "gaswarm");
        assert_eq!(plan["gaswarm"]["job"], "job-1");
        assert_eq!(plan["gaswarm"]["label"], "north field");
        let mission = &plan["mission"];
        assert_eq!(mission["firmwareType"], 3);
        assert_eq!(mission["vehicleType"], 2);
        assert_eq!(mission["cruiseSpeed"], 5);
        assert_eq!(mission["globalPlanAltitudeMode"], 1);
        let items = mission["items"].as_array().unwrap();
        let commands: Vec<u64> = items
            .iter()
            .map(|i| i["command"].as_u64().unwrap())
            .collect();
        assert_eq!(commands, [22, 178, 16, 16, 16, 21]);
        let geo = geo(0.0);
        let waypoints: Vec<&Value> = items.iter().filter(|i| i["command"] == 16).collect();
        for (item, cell) in
            waypoints
                .iter()
                .zip([Cell::new(0, 0), Cell::new(0, 3), Cell::new(2, 3)])
        {
            assert_eq!(item["frame"], 3);
            assert_eq!(item["AltitudeMode"], 1);
            assert_eq!(item["Altitude"], 30.0);
            assert_eq!(item["AMSLAltAboveTerrain"], Value::Null);
            let params = item["params"].as_array().unwrap();
            assert_eq!(params[0], 0.0, "no hold");
            // Latitude first in .plan files.
            let centre = geo.cell_centre(cell);
            assert_eq!(params[4], super::super::round_deg(centre.lat));
            assert_eq!(params[5], super::super::round_deg(centre.lon));
            assert_eq!(params[6], 30.0);
        }
        for (idx, item) in items.iter().enumerate() {
            assert_eq!(item["doJumpId"], idx + 1);
        }
        assert!(
            items[1].get("Altitude").is_none(),
            "no altitude on DO_CHANGE_SPEED"
        );
        let home = &mission["plannedHomePosition"];
        assert_eq!(home[0], waypoints[0]["params"][4]);
        let polygons = plan["geoFence"]["polygons"].as_array().unwrap();
        assert_eq!(polygons.len(), 2);
        assert_eq!(polygons[0]["inclusion"], true);
        assert_eq!(polygons[1]["inclusion"], false);
        // UAV 1 flies 3 m higher.
        let second = parsed(1, 90.0, FlightParts::default());
        assert_loads_in_qgc(&second);
        assert_eq!(second["mission"]["items"][0]["params"][6], 33.0);
    }

    #[test]
    fn px4_keeps_the_null_yaw() {
        let plan = parsed(
            0,
            0.0,
            FlightParts {
                firmware: Firmware::Px4,
                ..FlightParts::default()
            },
        );
        assert_loads_in_qgc(&plan);
        assert_eq!(plan["mission"]["firmwareType"], 12);
        assert_eq!(plan["mission"]["items"][2]["params"][3], Value::Null);
    }

    #[test]
    fn waits_hold_for_their_epochs() {
        let grid = Grid::parse(crate::export::tests::MAP).unwrap();
        // UAV 0 waits 2 epochs at [0, 1] while UAV 1 passes; 2 s epochs → 4 s.
        let plan = plan_view(&[
            &[[0, 0], [0, 1], [0, 1], [0, 1], [0, 2]],
            &[[2, 0], [2, 1], [2, 2], [2, 3], [2, 3]],
        ]);
        let flight = Flight::default();
        let geo = geo(0.0);
        let flown = flown(&plan, &grid, Some(&geo), &flight);
        let value: Value = serde_json::from_str(&mission_plan(&flown, 0).unwrap()).unwrap();
        assert_loads_in_qgc(&value);
        let holds: Vec<f64> = value["mission"]["items"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|item| item["command"] == 16)
            .map(|item| item["params"][0].as_f64().unwrap())
            .collect();
        assert_eq!(holds, vec![0.0, 4.0, 0.0]);
    }

    #[test]
    fn errors() {
        let (grid, plan) = fixture();
        let flight = Flight::default();
        let mut flown = flown(&plan, &grid, None, &flight);
        assert_eq!(mission_plan(&flown, 0), Err(ExportError::GeoMissing));
        let geo = geo(0.0);
        flown.geo = Some(&geo);
        assert_eq!(
            mission_plan(&flown, 5),
            Err(ExportError::UnknownUav { uav: 5, uavs: 2 })
        );
    }
}
