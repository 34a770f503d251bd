//! One UAV's route as a QGroundControl `.plan` file (JSON, plan `version` 1, mission
//! `version` 2), as QGC's loader (`MissionController::_loadJsonMissionFileV2`) reads it.
//!
//! The mission is the route's waypoints, each a `SimpleItem` MAV_CMD_NAV_WAYPOINT (16) in
//! frame 3 (MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home) at the mission altitude, with
//! the hold time in `param1` (see [`super`] for how holds keep the swarm in step).
//! `param4` (yaw) is `null`, QGC's form of NaN: keep the current heading mode.
//! Take-off, landing and return-to-launch are left to the operator, who adds them per vehicle.
//!
//! `firmwareType` is 3 (ArduPilot); PX4 (12) reads the same waypoint items, including the hold
//! time, and QGC converts the file for the vehicle it is connected to.
//! `plannedHomePosition` is the centre of the UAV's start cell at altitude 0: the ground's
//! height above mean sea level is not known here, and every item is relative to home, so the
//! vehicle's real home at arming is what counts.

use serde::Serialize;

use super::{ExportError, Waypoint, require_geo, round_deg, route};
use crate::geo::GeoRef;
use crate::plan::Grid;
use crate::wire::PlanView;

/// MAV_AUTOPILOT_ARDUPILOTMEGA.
pub const FIRMWARE_TYPE: u32 = 3;
/// MAV_TYPE_QUADROTOR.
pub const VEHICLE_TYPE: u32 = 2;
/// MAV_CMD_NAV_WAYPOINT.
pub const NAV_WAYPOINT: u32 = 16;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT.
pub const FRAME_RELATIVE_ALT: u32 = 3;
/// QGC's `AltMode` "Relative", the counterpart of frame 3.
const ALTITUDE_MODE_RELATIVE: u32 = 1;

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
struct PlanFile {
    file_type: &'static str,
    version: u32,
    ground_station: &'static str,
    mission: Mission,
    geo_fence: GeoFence,
    rally_points: RallyPoints,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "camelCase")]
struct Mission {
    version: u32,
    firmware_type: u32,
    vehicle_type: u32,
    cruise_speed: f64,
    hover_speed: f64,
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
    #[serde(rename = "AltitudeMode")]
    altitude_mode: u32,
    #[serde(rename = "Altitude")]
    altitude: f64,
    #[serde(rename = "AMSLAltAboveTerrain")]
    amsl_alt_above_terrain: Option<f64>,
}

#[derive(Debug, Serialize)]
struct GeoFence {
    circles: [(); 0],
    polygons: [(); 0],
    version: u32,
}

#[derive(Debug, Serialize)]
struct RallyPoints {
    points: [(); 0],
    version: u32,
}

/// The `.plan` file of UAV `uav` (numbered as in the plan JSON, from 0), pretty-printed.
///
/// # Errors
/// [`ExportError::GeoMissing`] without `geo`; [`ExportError::UnknownUav`] when the plan has
/// no such UAV; [`ExportError::EmptyPath`] or [`ExportError::OutsideGrid`] when the plan does
/// not fit `grid`.
pub fn mission_plan(
    plan: &PlanView,
    grid: &Grid,
    geo: Option<&GeoRef>,
    uav: usize,
) -> Result<String, ExportError> {
    let geo = require_geo(geo)?;
    let path = super::uav_path(plan, grid, uav)?;
    let waypoints = route(&path.cells);
    let home = geo.cell_centre(path.cells[0]);
    let file = PlanFile {
        file_type: "Plan",
        version: 1,
        ground_station: "gaswarm",
        mission: Mission {
            version: 2,
            firmware_type: FIRMWARE_TYPE,
            vehicle_type: VEHICLE_TYPE,
            cruise_speed: geo.speed_m_s(),
            hover_speed: geo.speed_m_s(),
            global_plan_altitude_mode: ALTITUDE_MODE_RELATIVE,
            items: waypoints
                .iter()
                .enumerate()
                .map(|(idx, waypoint)| item(waypoint, idx + 1, geo))
                .collect(),
            planned_home_position: [round_deg(home.lat), round_deg(home.lon), 0.0],
        },
        geo_fence: GeoFence {
            circles: [],
            polygons: [],
            version: 2,
        },
        rally_points: RallyPoints {
            points: [],
            version: 2,
        },
    };
    Ok(serde_json::to_string_pretty(&file).expect(".plan values serialize"))
}

fn item(waypoint: &Waypoint, do_jump_id: usize, geo: &GeoRef) -> SimpleItem {
    let position = geo.cell_centre(waypoint.cell);
    SimpleItem {
        kind: "SimpleItem",
        command: NAV_WAYPOINT,
        frame: FRAME_RELATIVE_ALT,
        auto_continue: true,
        do_jump_id,
        params: [
            Some(waypoint.hold_s(geo)),
            Some(0.0),
            Some(0.0),
            None,
            Some(round_deg(position.lat)),
            Some(round_deg(position.lon)),
            Some(geo.altitude_m()),
        ],
        altitude_mode: ALTITUDE_MODE_RELATIVE,
        altitude: geo.altitude_m(),
        amsl_alt_above_terrain: None,
    }
}

#[cfg(test)]
mod tests {
    use serde_json::Value;

    use super::*;
    use crate::export::tests::{fixture, geo, plan_view};
    use crate::plan::Cell;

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
    }

    fn parsed(uav: usize, rotation: f64) -> Value {
        let (grid, plan) = fixture();
        serde_json::from_str(&mission_plan(&plan, &grid, Some(&geo(rotation)), uav).unwrap())
            .unwrap()
    }

    #[test]
    fn a_valid_plan_of_turn_points() {
        let plan = parsed(0, 0.0);
        assert_loads_in_qgc(&plan);
        assert_eq!(plan["groundStation"], "gaswarm");
        let mission = &plan["mission"];
        assert_eq!(mission["firmwareType"], 3);
        assert_eq!(mission["vehicleType"], 2);
        assert_eq!(mission["cruiseSpeed"], 5.0);
        assert_eq!(mission["hoverSpeed"], 5.0);
        assert_eq!(mission["globalPlanAltitudeMode"], 1);
        assert_eq!(plan["geoFence"]["polygons"], Value::Array(vec![]));
        assert_eq!(plan["rallyPoints"]["version"], 2);
        let items = mission["items"].as_array().unwrap();
        // Start, the turn at [0, 3], the end at [2, 3].
        assert_eq!(items.len(), 3);
        let geo = geo(0.0);
        for (idx, (item, cell)) in items
            .iter()
            .zip([Cell::new(0, 0), Cell::new(0, 3), Cell::new(2, 3)])
            .enumerate()
        {
            assert_eq!(item["command"], 16);
            assert_eq!(item["frame"], 3);
            assert_eq!(item["doJumpId"], idx + 1);
            assert_eq!(item["autoContinue"], true);
            assert_eq!(item["AltitudeMode"], 1);
            assert_eq!(item["Altitude"], 30.0);
            assert_eq!(item["AMSLAltAboveTerrain"], Value::Null);
            let params = item["params"].as_array().unwrap();
            assert_eq!(params[0], 0.0, "no hold");
            assert_eq!(params[3], Value::Null);
            // Latitude first in .plan files.
            let centre = geo.cell_centre(cell);
            assert_eq!(params[4], round_deg(centre.lat));
            assert_eq!(params[5], round_deg(centre.lon));
            assert_eq!(params[6], 30.0);
        }
        let home = &mission["plannedHomePosition"];
        assert_eq!(home[0], items[0]["params"][4]);
        assert_eq!(home[1], items[0]["params"][5]);
    }

    #[test]
    fn waits_hold_for_their_epochs() {
        let grid = Grid::parse(crate::export::tests::MAP).unwrap();
        // UAV 0 waits 2 epochs at [0, 1] while UAV 1 passes; 2 s epochs → 4 s.
        let plan = plan_view(&[
            &[[0, 0], [0, 1], [0, 1], [0, 1], [0, 2]],
            &[[2, 0], [2, 1], [2, 2], [2, 3], [2, 3]],
        ]);
        let text = mission_plan(&plan, &grid, Some(&geo(0.0)), 0).unwrap();
        let value: Value = serde_json::from_str(&text).unwrap();
        assert_loads_in_qgc(&value);
        let holds: Vec<f64> = value["mission"]["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|item| item["params"][0].as_f64().unwrap())
            .collect();
        assert_eq!(holds, vec![0.0, 4.0, 0.0]);
    }

    #[test]
    fn a_uav_that_never_moves_gets_one_waypoint() {
        let plan = parsed(1, 90.0);
        assert_loads_in_qgc(&plan);
        assert_eq!(plan["mission"]["items"].as_array().unwrap().len(), 1);
    }

    #[test]
    fn errors() {
        let (grid, plan) = fixture();
        assert_eq!(
            mission_plan(&plan, &grid, None, 0),
            Err(ExportError::GeoMissing)
        );
        assert_eq!(
            mission_plan(&plan, &grid, Some(&geo(0.0)), 5),
            Err(ExportError::UnknownUav { uav: 5, uavs: 2 })
        );
    }
}
