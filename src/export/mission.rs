//! One UAV's flyable mission, firmware by firmware: the items both `.plan` and `.waypoints`
//! files carry, its hold times as the firmware stores them, and its geofence.
//!
//! The item sequence (seq 0 is home, which `.plan` files keep in `plannedHomePosition`):
//! 1. `NAV_TAKEOFF` (22) to the UAV's altitude at its start cell;
//! 2. `DO_CHANGE_SPEED` (178) with the UAV's own ground speed (`speed_m_s / period`), so a
//!    UAV of speed 1/2 flies its legs at half the speed rather than stopping at every cell;
//! 3. with a camera, `DO_MOUNT_CONTROL` (205) pointing the gimbal straight down;
//! 4. with a `start_time` on ArduPilot, `NAV_DELAY` (93) until that UTC time of day, so the
//!    swarm's epochs line up (PX4's `NAV_DELAY` only waits a duration: its timing stays
//!    relative to each take-off, and the notes say so);
//! 5. `NAV_WAYPOINT` (16) at the start, every turn, every wait (with its hold time) and the
//!    end; with a camera, `DO_SET_CAM_TRIGG_DIST` (206) on after the first and off after the
//!    last;
//! 6. the end action: `NAV_LAND` (21) at the last cell, `NAV_RETURN_TO_LAUNCH` (20) or
//!    `NAV_LOITER_UNLIM` (17) at the last cell.
//!
//! # Holds
//!
//! A UAV of period `p` flies each leg in `p` epochs, so a cell it keeps for `L` epochs is a
//! hold of `L − p` epochs.
//!
//! # The climb
//!
//! Each UAV takes off straight up at its start cell, through the altitudes of the UAVs on
//! lower layers. Without a common clock start, the UAVs are started by hand a few seconds
//! apart and each flies its route as soon as it is up, so a UAV of a lower layer that flies
//! into the start cell of one of a higher layer early in its route (on a launch pad, often
//! right behind it) could meet it there while it still climbs. Such a UAV holds over its
//! start, before its route, until the other is above it whatever the spread of the starts
//! ([`climb_hold_s`]: the hand spread of [`VehicleModel::ARDUCOPTER`], plus the climb
//! through [`CLIMB_CLEARANCE_M`], less the time until it leaves for that cell); the hold is
//! the first waypoint's, and the `.plan` files' `gaswarm` member says how much of it it is
//! (`climb_hold_s`). With a common clock start every UAV is up before the clock time, and
//! there is none; nor for the sorties of battery-limited plans, whose later take-offs this
//! does not model.
//! ArduPilot stores a hold as whole seconds: each hold is rounded up from what is still owed,
//! carrying the rounding forward, so the UAV never leaves a waypoint before the plan says and
//! is late by less than a second at any point; the largest lateness is reported.
//!
//! # Geofence
//!
//! The inclusion polygon is the outline of the free cells the UAV's plan stays in (the union
//! of the grid's free cells, the part holding its start); obstacles and no-go zones inside it
//! are exclusion polygons.
//! Every cell a plan flies over is free, so the fence holds the whole mission.
//! A fence has at most [`MAX_FENCE_VERTICES`] vertices in all (autopilots keep fences in a
//! small store): past that the inclusion polygon becomes the part's convex hull, or its
//! bounding box, both of which still hold every cell, and exclusions are kept from the largest
//! down while they fit; what was simplified is said in the fence's notes.

use ::geo::{Area, BoundingRect, ConvexHull, Coord, LineString, MultiPolygon, Polygon, Rect};

use super::drift::VehicleModel;
use super::{ExportError, require_geo, round_deg, timed_route};
use crate::flight::{EndAction, Firmware, Flight};
use crate::geo::{GeoRef, LatLon};
use crate::plan::{Cell, Grid};
use crate::wire::PlanView;

/// MAV_CMD_NAV_WAYPOINT.
pub const NAV_WAYPOINT: u32 = 16;
/// MAV_CMD_NAV_LOITER_UNLIM.
pub const NAV_LOITER_UNLIM: u32 = 17;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const NAV_RETURN_TO_LAUNCH: u32 = 20;
/// MAV_CMD_NAV_LAND.
pub const NAV_LAND: u32 = 21;
/// MAV_CMD_NAV_TAKEOFF.
pub const NAV_TAKEOFF: u32 = 22;
/// MAV_CMD_NAV_DELAY.
pub const NAV_DELAY: u32 = 93;
/// MAV_CMD_DO_CHANGE_SPEED.
pub const DO_CHANGE_SPEED: u32 = 178;
/// MAV_CMD_DO_MOUNT_CONTROL.
pub const DO_MOUNT_CONTROL: u32 = 205;
/// MAV_CMD_DO_SET_CAM_TRIGG_DIST.
pub const DO_SET_CAM_TRIGG_DIST: u32 = 206;
/// MAV_FRAME_MISSION: an item without a position.
pub const FRAME_MISSION: u32 = 2;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT: altitude above home.
pub const FRAME_RELATIVE_ALT: u32 = 3;
/// MAV_TYPE_QUADROTOR.
pub const VEHICLE_TYPE: u32 = 2;

/// Everything a flyable export is made from.
#[derive(Clone, Copy, Debug)]
pub struct FlownPlan<'a> {
    pub plan: &'a PlanView,
    pub grid: &'a Grid,
    pub geo: Option<&'a GeoRef>,
    pub flight: &'a Flight,
    /// The job the plan belongs to, for the files' names and notes.
    pub job: Option<&'a str>,
    pub label: Option<&'a str>,
}

impl FlownPlan<'_> {
    /// The period of UAV `uav` (it moves every `period` epochs).
    pub fn period(&self, uav: usize) -> u32 {
        self.plan.periods.get(uav).copied().unwrap_or(1).max(1)
    }

    /// The seconds an epoch lasts: one cell at the speed of a UAV of speed 1.
    pub fn epoch_s(&self, geo: &GeoRef) -> f64 {
        geo.cell_size_m() / self.flight.speed_m_s()
    }
}

/// One mission item: a MAVLink command and its seven parameters (x, y, z last); a NaN is
/// written as `null` in a `.plan` (QGroundControl's form) and only for PX4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Item {
    pub command: u32,
    pub frame: u32,
    pub params: [f64; 7],
}

impl Item {
    /// Whether the item carries a position (its x, y are a latitude and longitude).
    pub fn has_position(&self) -> bool {
        self.frame == FRAME_RELATIVE_ALT && self.command != NAV_RETURN_TO_LAUNCH
    }
}

/// A geofence: inclusion polygons and exclusion polygons, each an open ring of positions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fence {
    pub inclusion: Vec<Vec<LatLon>>,
    pub exclusion: Vec<Vec<LatLon>>,
    /// What was simplified to keep within [`MAX_FENCE_VERTICES`].
    pub notes: Vec<String>,
}

/// The most vertices a UAV's fence has, inclusion and exclusions together.
pub const MAX_FENCE_VERTICES: usize = 100;

/// One UAV's mission, ready to be written as `.plan` or `.waypoints`.
#[derive(Clone, Debug, PartialEq)]
pub struct UavMission {
    pub uav: usize,
    pub period: u32,
    pub altitude_m: f64,
    /// Its ground speed, in metres per second.
    pub speed_m_s: f64,
    pub home: LatLon,
    pub items: Vec<Item>,
    /// The number of `NAV_WAYPOINT` items.
    pub waypoints: usize,
    /// The most the firmware's hold resolution makes the UAV late, in seconds (0 for PX4).
    pub hold_deviation_s: f64,
    /// The part of the first waypoint's hold that waits for the climb of the UAVs beside it
    /// (see the module's notes), in seconds.
    pub climb_hold_s: f64,
    /// The planned time from the first waypoint to the last, holds included, in seconds.
    pub route_s: f64,
    /// The epoch of the UAV's last move (its part of the plan ends there).
    pub last_move_epoch: usize,
    /// How many times the UAV stops or turns on its route (waypoints between the first and
    /// the last).
    pub stops: usize,
    /// What an operator should know about this mission's timing.
    pub notes: Vec<String>,
}

/// Hold times as the firmware stores them: ArduPilot's whole seconds, each rounded up from
/// what is still owed so the UAV is never early; returns the holds and the largest lateness.
pub fn firmware_holds(planned_s: &[f64], firmware: Firmware) -> (Vec<f64>, f64) {
    if !firmware.whole_second_holds() {
        return (planned_s.to_vec(), 0.0);
    }
    // `late_s` is how much later than planned the UAV leaves its latest waypoint, in [0, 1).
    let mut late_s: f64 = 0.0;
    let mut worst: f64 = 0.0;
    let holds = planned_s
        .iter()
        .map(|&planned| {
            // Tolerate the rounding noise of `epochs × epoch_s`.
            let owed = planned - late_s;
            let hold = if owed <= 1e-9 {
                0.0
            } else {
                (owed - 1e-9).ceil()
            };
            late_s += hold - planned;
            worst = worst.max(late_s);
            hold
        })
        .collect();
    (holds, worst)
}

/// One sortie of a battery-limited plan as its own mission: take-off from home, the
/// sortie's waypoints, the end action (land, for a UAV that must change its battery).
#[derive(Clone, Debug, PartialEq)]
pub struct SortieMission {
    /// Its number among the UAV's sorties, from 0.
    pub sortie: usize,
    /// The epochs of its take-off and landing in the plan.
    pub first_epoch: u32,
    pub last_epoch: u32,
    /// Its take-off after the swarm's start, in seconds.
    pub take_off_s: f64,
    pub mission: UavMission,
}

/// The missions of UAV `uav`'s sorties, one per sortie, in order; empty for a plan without
/// battery limits. Each flies the plan's cells from the sortie's take-off to its landing;
/// with a `start_time` on ArduPilot its `NAV_DELAY` waits until the sortie's own take-off
/// time (the start plus the epochs before it, rounded up to a whole second, so it is never
/// early).
///
/// # Errors
/// As [`uav_mission`].
pub fn sortie_missions(
    flown: &FlownPlan<'_>,
    uav: usize,
) -> Result<Vec<SortieMission>, ExportError> {
    let geo = require_geo(flown.geo)?;
    let path = super::uav_path(flown.plan, flown.grid, uav)?;
    let Some(view) = flown.plan.paths.iter().find(|p| p.uav == uav) else {
        return Ok(Vec::new());
    };
    let epoch_s = flown.epoch_s(geo);
    let n_sorties = view.sorties.len();
    let mut missions = Vec::with_capacity(n_sorties);
    for (sortie, &[first, last]) in view.sorties.iter().enumerate() {
        let (from, to) = (first as usize, (last as usize).min(path.cells.len() - 1));
        let mut plan = flown.plan.clone();
        for other in &mut plan.paths {
            if other.uav == uav {
                other.cells = other.cells[from.min(to)..=to].to_vec();
                other.sorties.clear();
            }
        }
        let part = FlownPlan {
            plan: &plan,
            ..*flown
        };
        let mut mission = uav_mission(&part, uav)?;
        let take_off_s = f64::from(first) * epoch_s;
        let shift = take_off_s.ceil() as u32;
        for item in &mut mission.items {
            if item.command == NAV_DELAY && item.params[0] < 0.0 {
                let of_day = (item.params[1] as u32 * 3600
                    + item.params[2] as u32 * 60
                    + item.params[3] as u32
                    + shift)
                    % 86_400;
                item.params[1] = f64::from(of_day / 3600);
                item.params[2] = f64::from(of_day / 60 % 60);
                item.params[3] = f64::from(of_day % 60);
            }
        }
        mission.notes.insert(
            0,
            format!(
                "sortie {} of {n_sorties}: takes off at epoch {first}, {take_off_s:.1} s after \
                 the start, and lands on its start at epoch {last}; change the battery before \
                 the next",
                sortie + 1
            ),
        );
        missions.push(SortieMission {
            sortie,
            first_epoch: first,
            last_epoch: last,
            take_off_s,
            mission,
        });
    }
    Ok(missions)
}

/// The mission of UAV `uav` (numbered as in the plan JSON).
///
/// # Errors
/// [`ExportError::GeoMissing`] without a georeference; [`ExportError::UnknownUav`],
/// [`ExportError::EmptyPath`] or [`ExportError::OutsideGrid`] as [`super::uav_path`].
pub fn uav_mission(flown: &FlownPlan<'_>, uav: usize) -> Result<UavMission, ExportError> {
    let geo = require_geo(flown.geo)?;
    let path = super::uav_path(flown.plan, flown.grid, uav)?;
    let flight = flown.flight;
    let firmware = flight.firmware();
    let period = flown.period(uav);
    let altitude_m = flight.altitude_m(uav);
    let speed_m_s = flight.uav_speed_m_s(period);
    let epoch_s = flown.epoch_s(geo);
    let stops = timed_route(&path.cells, period);
    let mut planned: Vec<f64> = stops
        .iter()
        .map(|stop| stop.hold_epochs as f64 * epoch_s)
        .collect();
    let climb_hold_s = climb_hold_s(flown, uav, &VehicleModel::ARDUCOPTER, epoch_s);
    planned[0] += climb_hold_s;
    let (holds, hold_deviation_s) = firmware_holds(&planned, firmware);
    // ArduCopter does not use a waypoint's yaw (WP_YAW_BEHAVIOR decides) and Mission Planner
    // reads no nulls, so 0; PX4's NaN keeps the heading mode.
    let yaw = match firmware {
        Firmware::ArduPilot => 0.0,
        Firmware::Px4 => f64::NAN,
    };
    let at = |cell: Cell| {
        let p = geo.cell_centre(cell);
        (round_deg(p.lat), round_deg(p.lon))
    };
    let start = path.cells[0];
    let end = stops.last().expect("a route has its start").cell;
    let (start_lat, start_lon) = at(start);
    let mut items = vec![
        Item {
            command: NAV_TAKEOFF,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, yaw, start_lat, start_lon, altitude_m],
        },
        Item {
            command: DO_CHANGE_SPEED,
            frame: FRAME_MISSION,
            // Ground speed, no throttle change.
            params: [1.0, speed_m_s, -1.0, 0.0, 0.0, 0.0, 0.0],
        },
    ];
    let camera = flight.trigger_distance_m();
    if camera.is_some() {
        items.push(Item {
            command: DO_MOUNT_CONTROL,
            frame: FRAME_MISSION,
            // Pitch -90 (straight down), roll 0, yaw 0; mode 2 MAV_MOUNT_MODE_MAVLINK_TARGETING.
            params: [-90.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0],
        });
    }
    let mut notes = Vec::new();
    if climb_hold_s > 0.0 {
        notes.push(format!(
            "holds {climb_hold_s:.1} s over its start before its route, so that the UAVs of higher layers that it follows out of their start cells have climbed above it"
        ));
    }
    match (flight.start_time_of_day(), firmware.waits_for_clock_time()) {
        (Some((hour, minute, second)), true) => items.push(Item {
            command: NAV_DELAY,
            frame: FRAME_MISSION,
            params: [
                -1.0,
                f64::from(hour),
                f64::from(minute),
                f64::from(second),
                0.0,
                0.0,
                0.0,
            ],
        }),
        (Some(_), false) => notes.push(format!(
            "{} cannot wait for a clock time: start every UAV together, the plan's timing is relative to each take-off",
            firmware.name()
        )),
        (None, _) => notes.push(
            "no start_time: the plan's timing is relative to each UAV's take-off; start them together".to_owned(),
        ),
    }
    for (idx, (stop, &hold)) in stops.iter().zip(&holds).enumerate() {
        let (lat, lon) = at(stop.cell);
        items.push(Item {
            command: NAV_WAYPOINT,
            frame: FRAME_RELATIVE_ALT,
            params: [hold, 0.0, 0.0, yaw, lat, lon, altitude_m],
        });
        if idx == 0
            && let Some(distance) = camera
        {
            items.push(Item {
                command: DO_SET_CAM_TRIGG_DIST,
                frame: FRAME_MISSION,
                // Trigger once now, then every `distance` metres.
                params: [distance, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            });
        }
    }
    if camera.is_some() {
        items.push(Item {
            command: DO_SET_CAM_TRIGG_DIST,
            frame: FRAME_MISSION,
            params: [0.0; 7],
        });
    }
    let (end_lat, end_lon) = at(end);
    items.push(match flight.end_action() {
        EndAction::Land => Item {
            command: NAV_LAND,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, yaw, end_lat, end_lon, 0.0],
        },
        EndAction::Rtl => Item {
            command: NAV_RETURN_TO_LAUNCH,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0; 7],
        },
        EndAction::Loiter => Item {
            command: NAV_LOITER_UNLIM,
            frame: FRAME_RELATIVE_ALT,
            params: [0.0, 0.0, 0.0, yaw, end_lat, end_lon, altitude_m],
        },
    });
    if hold_deviation_s > 0.0 {
        notes.push(format!(
            "{} holds are whole seconds: rounded up, the UAV is up to {hold_deviation_s:.2} s late, never early",
            firmware.name()
        ));
    }
    let last_move_epoch = path
        .cells
        .windows(2)
        .rposition(|pair| pair[0] != pair[1])
        .map_or(0, |idx| idx + 1);
    let moves = path
        .cells
        .windows(2)
        .filter(|pair| pair[0] != pair[1])
        .count();
    let route_s = moves as f64 * period as f64 * epoch_s + holds.iter().sum::<f64>();
    let home = geo.cell_centre(start);
    Ok(UavMission {
        uav,
        period,
        altitude_m,
        speed_m_s,
        home: LatLon {
            lat: round_deg(home.lat),
            lon: round_deg(home.lon),
        },
        waypoints: stops.len(),
        stops: stops.len().saturating_sub(2),
        items,
        hold_deviation_s,
        climb_hold_s,
        route_s,
        last_move_epoch,
        notes,
    })
}

/// The band of altitude within which two UAVs count as at one altitude: a climbing UAV must
/// be this far above another before that one may fly into its start cell.
pub const CLIMB_CLEARANCE_M: f64 = 1.0;

/// The seconds UAV `uav` holds over its start before its route (see the module's notes):
/// for each UAV of a higher layer whose start cell it enters at plan epoch `e`, the hand
/// spread of the starts plus the climb through [`CLIMB_CLEARANCE_M`], less the `e − 1`
/// epochs before it leaves for that cell (it climbs as fast as the other, so the other has
/// climbed past its altitude when it arrives, but for the spread); the largest of these, or
/// 0. None with a common clock start, or for plans flown in sorties.
pub fn climb_hold_s(flown: &FlownPlan<'_>, uav: usize, model: &VehicleModel, epoch_s: f64) -> f64 {
    let flight = flown.flight;
    let paths = &flown.plan.paths;
    let Some(path) = paths.iter().find(|p| p.uav == uav) else {
        return 0.0;
    };
    if flight.clock_start() || paths.iter().any(|p| !p.sorties.is_empty()) {
        return 0.0;
    }
    let altitude_m = flight.altitude_m(uav);
    let higher_starts: Vec<_> = paths
        .iter()
        .filter(|other| other.uav != uav && flight.altitude_m(other.uav) > altitude_m)
        .filter_map(|other| other.cells.first())
        .collect();
    // The hold shrinks as the entry comes later: the first entry into any of them decides.
    let needed_s = model.hand_start_spread_s + CLIMB_CLEARANCE_M / model.climb_m_s;
    // Only entries while the hold would still be positive matter.
    let window = (needed_s / epoch_s).ceil() as usize;
    path.cells
        .iter()
        .skip(1)
        .take(window)
        .position(|cell| higher_starts.contains(&cell))
        .map_or(0.0, |idx| (needed_s - idx as f64 * epoch_s).max(0.0))
}

/// The grid's free area as polygons in grid coordinates (x = column, y = row): made once per
/// plan, it gives each UAV its fence.
#[derive(Clone, Debug)]
pub struct FreeArea {
    parts: MultiPolygon<f64>,
}

impl FreeArea {
    /// The union of the free cells of `grid`.
    pub fn new(grid: &Grid) -> FreeArea {
        // One rectangle per horizontal run of free cells keeps the union small.
        let mut runs: Vec<Polygon<f64>> = Vec::new();
        for row in 0..grid.height() {
            let mut col = 0;
            while col < grid.width() {
                if !grid.is_free(Cell::new(row, col)) {
                    col += 1;
                    continue;
                }
                let first = col;
                while col < grid.width() && grid.is_free(Cell::new(row, col)) {
                    col += 1;
                }
                let corner = |x: usize, y: usize| Coord {
                    x: x as f64,
                    y: y as f64,
                };
                runs.push(Rect::new(corner(first, row), corner(col, row + 1)).to_polygon());
            }
        }
        FreeArea {
            parts: ::geo::unary_union(&runs),
        }
    }

    /// The fence of a UAV starting at `start`: the part of the free area holding it as the
    /// inclusion polygon, its holes (obstacles) as exclusions.
    pub fn fence(&self, geo: &GeoRef, start: Cell) -> Fence {
        let centre = ::geo::Point::new(start.col as f64 + 0.5, start.row as f64 + 0.5);
        let Some(part) = self
            .parts
            .0
            .iter()
            .find(|polygon| ::geo::Contains::contains(*polygon, &centre))
        else {
            return Fence::default();
        };
        let ring = |line: &LineString<f64>| -> Vec<LatLon> {
            let mut points: Vec<LatLon> = line
                .0
                .iter()
                .map(|c| {
                    let p = geo.point(c.y, c.x);
                    LatLon {
                        lat: round_deg(p.lat),
                        lon: round_deg(p.lon),
                    }
                })
                .collect();
            // Fences are open rings.
            if points.len() > 1 && points.first() == points.last() {
                points.pop();
            }
            points
        };
        let mut notes = Vec::new();
        // Rings here are closed: a ring of n vertices has n + 1 points.
        let vertices = |line: &LineString<f64>| line.0.len().saturating_sub(1);
        let mut outline = part.exterior().clone();
        if vertices(&outline) > MAX_FENCE_VERTICES {
            let hull = part.convex_hull().exterior().clone();
            let (what, simpler) = match part.bounding_rect() {
                Some(rect) if vertices(&hull) > MAX_FENCE_VERTICES => {
                    ("its bounding box", rect.to_polygon().exterior().clone())
                }
                _ => ("its convex hull", hull),
            };
            notes.push(format!(
                "the free area's outline has {} vertices, more than the fence's {MAX_FENCE_VERTICES}: \
                 the inclusion polygon is {what} ({} vertices), which still holds every cell",
                vertices(&outline),
                vertices(&simpler)
            ));
            outline = simpler;
        }
        let mut budget = MAX_FENCE_VERTICES - vertices(&outline);
        let mut holes: Vec<&LineString<f64>> = part.interiors().iter().collect();
        holes.sort_by(|a, b| {
            let area =
                |line: &LineString<f64>| Polygon::new((*line).clone(), vec![]).unsigned_area();
            area(b).total_cmp(&area(a))
        });
        let mut exclusion = Vec::new();
        let mut left_out = 0;
        for hole in holes {
            if vertices(hole) <= budget {
                budget -= vertices(hole);
                exclusion.push(ring(hole));
            } else {
                left_out += 1;
            }
        }
        if left_out > 0 {
            notes.push(format!(
                "{left_out} of the {} obstacles inside the fence are not exclusion polygons \
                 (the fence keeps at most {MAX_FENCE_VERTICES} vertices, the largest obstacles \
                 first); the mission never enters them",
                part.interiors().len()
            ));
        }
        Fence {
            inclusion: vec![ring(&outline)],
            exclusion,
            notes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{MAP, geo, plan_view};
    use crate::flight::FlightParts;
    use crate::wire::CellView;

    fn flight(edit: impl FnOnce(&mut FlightParts)) -> Flight {
        let mut parts = FlightParts::default();
        edit(&mut parts);
        Flight::new(parts, 2).unwrap()
    }

    fn mission(plan: &PlanView, flight: &Flight, uav: usize) -> UavMission {
        let grid = Grid::parse(MAP).unwrap();
        let geo = geo(0.0);
        let flown = FlownPlan {
            plan,
            grid: &grid,
            geo: Some(&geo),
            flight,
            job: None,
            label: None,
        };
        uav_mission(&flown, uav).unwrap()
    }

    fn commands(mission: &UavMission) -> Vec<u32> {
        mission.items.iter().map(|item| item.command).collect()
    }

    #[test]
    fn take_off_speed_waypoints_then_land_on_distinct_layers() {
        let plan = plan_view(&[
            &[[0, 0], [0, 1], [0, 2], [0, 3], [1, 3], [2, 3], [2, 3]],
            &[[2, 0]; 7],
        ]);
        let flight = flight(|_| ());
        let first = mission(&plan, &flight, 0);
        assert_eq!(commands(&first), [22, 178, 16, 16, 16, 21]);
        assert_eq!(first.items[0].params[6], 30.0);
        assert_eq!(first.items[1].params[..3], [1.0, 5.0, -1.0]);
        assert!(
            first
                .items
                .iter()
                .all(|i| i.params.iter().all(|p| p.is_finite()))
        );
        let second = mission(&plan, &flight, 1);
        assert_eq!(second.altitude_m, 33.0);
        assert_eq!(commands(&second), [22, 178, 16, 21]);
        // The fence is the free area: the 3 x 4 outline with the obstacle at [1, 1] as a hole.
        let fence = FreeArea::new(&Grid::parse(MAP).unwrap()).fence(&geo(0.0), Cell::new(0, 0));
        assert_eq!(fence.inclusion.len(), 1);
        assert_eq!(fence.inclusion[0].len(), 4);
        assert_eq!(fence.exclusion.len(), 1);
        assert_eq!(fence.exclusion[0].len(), 4);
        // Two parts: each UAV gets the one it starts in.
        let split = Grid::parse("..#..\n..#..").unwrap();
        let area = FreeArea::new(&split);
        let left = area.fence(&geo(0.0), Cell::new(0, 0));
        let right = area.fence(&geo(0.0), Cell::new(1, 4));
        assert_eq!((left.inclusion[0].len(), right.inclusion[0].len()), (4, 4));
        assert_ne!(left, right);
        assert!(left.notes.is_empty());
    }

    #[test]
    fn a_uav_that_follows_one_of_a_higher_layer_out_of_its_start_holds_for_its_climb() {
        // UAV 1 (33 m) leaves its start at epoch 1 and UAV 0 (30 m) flies in behind it; later
        // UAV 1 flies into UAV 0's start, climbed long before. Epochs of 2 s (10 m at 5 m/s).
        #[rustfmt::skip]
        let follow: &[CellView] = &[[0, 0], [0, 1], [0, 2], [0, 3], [1, 3], [2, 3], [2, 3], [2, 3]];
        #[rustfmt::skip]
        let ahead: &[CellView] = &[[0, 1], [0, 2], [1, 2], [2, 2], [2, 1], [2, 0], [1, 0], [0, 0]];
        let plan = plan_view(&[follow, ahead]);
        let flight = flight(|_| ());
        let first = mission(&plan, &flight, 0);
        // The hand spread (5 s) and the climb through 1 m at 2.5 m/s: 5.4 s, rounded up to whole
        // seconds for ArduPilot on the first waypoint.
        assert!((first.climb_hold_s - 5.4).abs() < 1e-9);
        assert_eq!(first.items[2].command, NAV_WAYPOINT);
        assert_eq!(first.items[2].params[0], 6.0);
        assert!(
            first
                .notes
                .iter()
                .any(|n| n.contains("holds 5.4 s over its start"))
        );
        assert_eq!(mission(&plan, &flight, 1).climb_hold_s, 0.0);
        // Two epochs of waiting at the start first: 4 s of the 5.4 s pass before it leaves.
        #[rustfmt::skip]
        let late: &[CellView] = &[[0, 0], [0, 0], [0, 0], [0, 1], [0, 2], [0, 3], [1, 3], [2, 3]];
        let first = mission(&plan_view(&[late, ahead]), &flight, 0);
        assert!((first.climb_hold_s - 1.4).abs() < 1e-9);
        // With a common clock start every UAV is up before the clock time: no hold.
        let clocked = self::flight(|p| p.start_time = Some(std::time::SystemTime::UNIX_EPOCH));
        assert_eq!(mission(&plan, &clocked, 0).climb_hold_s, 0.0);
    }

    /// Grid rows from a rule: `free(row, col)`.
    fn grid_of(height: usize, width: usize, free: impl Fn(usize, usize) -> bool) -> Grid {
        let rows: Vec<String> = (0..height)
            .map(|r| {
                (0..width)
                    .map(|c| if free(r, c) { '.' } else { '#' })
                    .collect()
            })
            .collect();
        Grid::parse(&rows.join("\n")).unwrap()
    }

    #[test]
    fn a_fence_keeps_within_its_vertex_cap_and_still_holds_every_cell() {
        // 81 one-cell obstacles (4 vertices each) in a square: 24 fit beside the outline.
        let pillars = grid_of(28, 28, |r, c| !(r % 3 == 1 && c % 3 == 1));
        let fence = FreeArea::new(&pillars).fence(&geo(0.0), Cell::new(0, 0));
        assert_eq!(fence.inclusion[0].len(), 4);
        assert_eq!(fence.exclusion.len(), 24);
        let total: usize = fence
            .inclusion
            .iter()
            .chain(&fence.exclusion)
            .map(Vec::len)
            .sum();
        assert_eq!(total, MAX_FENCE_VERTICES);
        assert_eq!(fence.notes.len(), 1, "{:?}", fence.notes);
        assert!(
            fence.notes[0].starts_with("57 of the 81 obstacles"),
            "{:?}",
            fence.notes
        );
        // A staircase of 60 steps: its outline has 121 vertices, its convex hull 3 + corners.
        let stairs = grid_of(60, 60, |r, c| c <= r);
        let area = FreeArea::new(&stairs);
        let fence = area.fence(&geo(0.0), Cell::new(0, 0));
        assert!(fence.inclusion[0].len() <= MAX_FENCE_VERTICES);
        assert!(fence.notes[0].contains("convex hull"), "{:?}", fence.notes);
        // Every free cell's centre is inside the simplified inclusion polygon.
        let g = geo(0.0);
        let polygon = Polygon::new(
            LineString::from(
                fence.inclusion[0]
                    .iter()
                    .map(|p| (p.lon, p.lat))
                    .collect::<Vec<_>>(),
            ),
            vec![],
        );
        for cell in stairs.free_cells() {
            let centre = g.point(cell.row as f64 + 0.5, cell.col as f64 + 0.5);
            assert!(
                ::geo::Contains::contains(&polygon, &::geo::Point::new(centre.lon, centre.lat)),
                "{cell} outside the fence"
            );
        }
    }

    #[test]
    fn a_slow_uav_flies_at_its_own_speed_without_stopping() {
        // Period 2: one cell every two epochs, then a real wait of two epochs at [0, 3].
        let mut plan = plan_view(&[&[
            [0, 0],
            [0, 0],
            [0, 1],
            [0, 1],
            [0, 2],
            [0, 2],
            [0, 3],
            [0, 3],
            [0, 3],
            [0, 3],
            [1, 3],
        ]]);
        plan.periods = vec![2];
        let flight = flight(|_| ());
        let slow = mission(&plan, &flight, 0);
        assert_eq!(slow.speed_m_s, 2.5);
        let holds: Vec<f64> = slow
            .items
            .iter()
            .filter(|i| i.command == NAV_WAYPOINT)
            .map(|i| i.params[0])
            .collect();
        // Start, the wait (and turn) at [0, 3] for 2 epochs of 2 s, the end.
        assert_eq!(holds, [0.0, 4.0, 0.0]);
        assert_eq!(slow.route_s, 4.0 * 4.0 + 4.0);
    }

    #[test]
    fn whole_second_holds_round_up_and_carry() {
        let (holds, late) = firmware_holds(&[3.3, 3.3, 3.3, 0.0], Firmware::ArduPilot);
        assert_eq!(holds, [4.0, 3.0, 3.0, 0.0]);
        assert!((late - 0.7).abs() < 1e-9, "{late}");
        let (holds, late) = firmware_holds(&[3.3, 0.0], Firmware::Px4);
        assert_eq!((holds, late), (vec![3.3, 0.0], 0.0));
        let (holds, _) = firmware_holds(&[4.0, 2.0], Firmware::ArduPilot);
        assert_eq!(holds, [4.0, 2.0]);
    }

    #[test]
    fn firmware_start_time_camera_and_end_actions() {
        let plan = plan_view(&[&[[0, 0], [0, 1], [0, 2]], &[[2, 0]; 3]]);
        let start = humantime::parse_rfc3339("2026-12-15T07:30:00Z").unwrap();
        let ardupilot = flight(|p| {
            p.start_time = Some(start);
            p.trigger_distance_m = Some(8.0);
            p.end_action = EndAction::Rtl;
        });
        let mission_ap = mission(&plan, &ardupilot, 0);
        assert_eq!(
            commands(&mission_ap),
            [22, 178, 205, 93, 16, 206, 16, 206, 20]
        );
        assert_eq!(mission_ap.items[3].params[..4], [-1.0, 7.0, 30.0, 0.0]);
        assert_eq!(mission_ap.items[5].params[0], 8.0);
        assert_eq!(mission_ap.items[7].params[0], 0.0);
        let px4 = flight(|p| {
            p.start_time = Some(start);
            p.firmware = Firmware::Px4;
            p.end_action = EndAction::Loiter;
        });
        let mission_px4 = mission(&plan, &px4, 0);
        assert_eq!(commands(&mission_px4), [22, 178, 16, 16, 17]);
        assert!(
            mission_px4.items[2].params[3].is_nan(),
            "PX4 keeps its heading mode"
        );
        assert!(mission_px4.notes[0].contains("relative"));
    }
}
