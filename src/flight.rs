//! How a mission is flown: altitudes, speed, end action, firmware, common start, camera and
//! the vehicles that fly it ([`Flight`]), valid by construction.
//!
//! No I/O, no clock and no serde here; the JSON form is `wire::FlightView`, which also reads
//! the older places of altitude and speed (`geo`, `field`).
//!
//! # Altitude layers
//!
//! UAV `i` flies at `altitude_m + i × altitude_step_m` above home.
//! The default step, [`DEFAULT_ALTITUDE_STEP_M`], puts every UAV on its own layer, so drift
//! along the route can never bring two UAVs of the swarm together at one altitude; a step of
//! 0 flies them all at one altitude, where only the plan's timing keeps them apart.
//!
//! # The end of a mission
//!
//! [`EndAction::Land`] is the default: each UAV lands at its last cell (its start, with
//! `return_to_start`).
//! The plan keeps that cell to the UAV from its arrival to the end of the plan, so the descent
//! crosses nobody's path; it stays inside the geofence.
//! `rtl` flies a straight line home at the autopilot's return altitude, which can cross no-go
//! zones, the fence and the other UAVs' layers; `loiter` hovers until the operator acts.

use std::fmt;
use std::time::{Duration, SystemTime};

use crate::geo::{MAX_ALTITUDE_M, MAX_SPEED_M_S};

/// The default altitude of UAV 0: 30 m above home, clear of trees and buildings of a few
/// storeys and far below the usual 120 m ceiling.
pub const DEFAULT_ALTITUDE_M: f64 = 30.0;
/// The default ground speed of a UAV of speed 1: 5 m/s, a gentle survey speed for small
/// multirotors.
pub const DEFAULT_SPEED_M_S: f64 = 5.0;
/// The default altitude step between UAVs: 3 m, more than a multirotor's usual barometric
/// altitude error, so 16 UAVs fly from 30 m to 75 m; a swarm that 3 m steps would lift above
/// the 500 m ceiling gets the largest step that fits.
pub const DEFAULT_ALTITUDE_STEP_M: f64 = 3.0;
/// The largest accepted camera trigger distance, in metres.
pub const MAX_TRIGGER_DISTANCE_M: f64 = 1000.0;
/// The longest accepted vehicle name, in characters.
pub const MAX_VEHICLE_NAME_CHARS: usize = 32;

/// What a UAV does after its last cell.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EndAction {
    /// Land at the last cell (MAV_CMD_NAV_LAND).
    #[default]
    Land,
    /// Return to launch (MAV_CMD_NAV_RETURN_TO_LAUNCH).
    Rtl,
    /// Hover at the last cell until the operator acts (MAV_CMD_NAV_LOITER_UNLIM).
    Loiter,
}

impl EndAction {
    pub fn name(self) -> &'static str {
        match self {
            EndAction::Land => "land",
            EndAction::Rtl => "rtl",
            EndAction::Loiter => "loiter",
        }
    }
}

/// The autopilot the mission files are written for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Firmware {
    /// ArduPilot (ArduCopter): hold times are whole seconds, `NAV_DELAY` waits for a clock
    /// time, a waypoint's yaw is not used (`WP_YAW_BEHAVIOR` rules).
    #[default]
    ArduPilot,
    /// PX4: hold times keep their fraction, `NAV_DELAY` only waits a duration, and a yaw of
    /// NaN keeps the heading mode.
    Px4,
}

impl Firmware {
    pub fn name(self) -> &'static str {
        match self {
            Firmware::ArduPilot => "ardupilot",
            Firmware::Px4 => "px4",
        }
    }

    /// MAV_AUTOPILOT: 3 ArduPilot, 12 PX4 (`firmwareType` in a `.plan`).
    pub fn mav_autopilot(self) -> u32 {
        match self {
            Firmware::ArduPilot => 3,
            Firmware::Px4 => 12,
        }
    }

    /// Whether the firmware stores a waypoint's hold time as whole seconds (ArduPilot's
    /// `AP_Mission` keeps it in a 16-bit integer).
    pub fn whole_second_holds(self) -> bool {
        self == Firmware::ArduPilot
    }

    /// Whether `MAV_CMD_NAV_DELAY` can wait for a UTC clock time (ArduCopter) rather than only
    /// for a duration (PX4).
    pub fn waits_for_clock_time(self) -> bool {
        self == Firmware::ArduPilot
    }
}

/// A vehicle a UAV of the plan is flown by.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Vehicle {
    pub uav: usize,
    /// The MAVLink system id, 1 to 255.
    pub sysid: u8,
    /// Letters, digits, `-` and `_`, at most [`MAX_VEHICLE_NAME_CHARS`]; it goes into file
    /// names.
    pub name: Option<String>,
}

/// The parts of a [`Flight`], unchecked.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightParts {
    pub altitude_m: f64,
    /// `None`: [`DEFAULT_ALTITUDE_STEP_M`] (0 for a single UAV).
    pub altitude_step_m: Option<f64>,
    pub speed_m_s: f64,
    pub end_action: EndAction,
    pub firmware: Firmware,
    pub start_time: Option<SystemTime>,
    pub trigger_distance_m: Option<f64>,
    /// `(uav, sysid, name)` as given; `sysid` is checked to be 1 to 255.
    pub vehicles: Vec<(usize, u64, Option<String>)>,
}

impl Default for FlightParts {
    fn default() -> FlightParts {
        FlightParts {
            altitude_m: DEFAULT_ALTITUDE_M,
            altitude_step_m: None,
            speed_m_s: DEFAULT_SPEED_M_S,
            end_action: EndAction::default(),
            firmware: Firmware::default(),
            start_time: None,
            trigger_distance_m: None,
            vehicles: Vec::new(),
        }
    }
}

/// A flight setting, for errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FlightField {
    Altitude,
    AltitudeStep,
    Speed,
    StartTime,
    TriggerDistance,
    /// `vehicles[index]`, and the member at fault (`uav`, `sysid` or `name`).
    Vehicle {
        index: usize,
        key: &'static str,
    },
}

/// An invalid flight setting: which, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{problem}")]
pub struct FlightError {
    pub field: FlightField,
    pub problem: String,
}

/// How the mission is flown, valid by construction: every altitude in (0, 500] m, the speed
/// in (0, 50] m/s, vehicles naming distinct UAVs of the mission and distinct system ids.
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    altitude_m: f64,
    altitude_step_m: f64,
    speed_m_s: f64,
    end_action: EndAction,
    firmware: Firmware,
    start_time: Option<SystemTime>,
    trigger_distance_m: Option<f64>,
    /// Sorted by UAV.
    vehicles: Vec<Vehicle>,
}

impl Default for Flight {
    fn default() -> Flight {
        Flight::new(FlightParts::default(), 1).expect("the defaults are valid")
    }
}

impl Flight {
    /// Checks the parts for a mission of `n_uavs` UAVs.
    ///
    /// # Errors
    /// A [`FlightError`] naming the first setting at fault: a non-finite or out-of-range
    /// altitude, step (the top layer must stay at most 500 m up), speed or trigger distance;
    /// a vehicle for a UAV the mission does not have, a UAV or system id given twice, a
    /// system id outside 1 to 255, a bad name.
    pub fn new(parts: FlightParts, n_uavs: usize) -> Result<Flight, FlightError> {
        let fail = |field, problem: String| Err(FlightError { field, problem });
        let altitude_m = parts.altitude_m;
        if !(altitude_m.is_finite() && altitude_m > 0.0 && altitude_m <= MAX_ALTITUDE_M) {
            return fail(
                FlightField::Altitude,
                format!(
                    "is {altitude_m}; it must be more than 0 and at most {MAX_ALTITUDE_M} metres above home"
                ),
            );
        }
        let speed_m_s = parts.speed_m_s;
        if !(speed_m_s.is_finite() && speed_m_s > 0.0 && speed_m_s <= MAX_SPEED_M_S) {
            return fail(
                FlightField::Speed,
                format!(
                    "is {speed_m_s}; it must be more than 0 and at most {MAX_SPEED_M_S} metres per second"
                ),
            );
        }
        let altitude_step_m = match parts.altitude_step_m {
            Some(step) => step,
            None if n_uavs <= 1 => 0.0,
            // A swarm too large for 3 m layers under the ceiling gets the thinner layers that fit.
            None => DEFAULT_ALTITUDE_STEP_M
                .min((MAX_ALTITUDE_M - altitude_m) / (n_uavs - 1) as f64)
                .max(0.0),
        };
        if !(altitude_step_m.is_finite() && altitude_step_m >= 0.0) {
            return fail(
                FlightField::AltitudeStep,
                format!("is {altitude_step_m}; it must be 0 (one altitude) or more metres"),
            );
        }
        let top = altitude_m + n_uavs.saturating_sub(1) as f64 * altitude_step_m;
        // The default step fits by construction, up to rounding.
        if top > MAX_ALTITUDE_M + 1e-9 {
            return fail(
                FlightField::AltitudeStep,
                format!(
                    "a step of {altitude_step_m} m puts UAV {} at {top} m, above the {MAX_ALTITUDE_M} m ceiling; give a smaller altitude_step_m, or 0 to fly every UAV at altitude_m",
                    n_uavs - 1
                ),
            );
        }
        if let Some(distance) = parts.trigger_distance_m
            && !(distance.is_finite() && distance > 0.0 && distance <= MAX_TRIGGER_DISTANCE_M)
        {
            return fail(
                FlightField::TriggerDistance,
                format!(
                    "is {distance}; it must be more than 0 and at most {MAX_TRIGGER_DISTANCE_M} metres"
                ),
            );
        }
        let mut vehicles: Vec<Vehicle> = Vec::with_capacity(parts.vehicles.len());
        for (index, (uav, sysid, name)) in parts.vehicles.into_iter().enumerate() {
            let at = |key| FlightField::Vehicle { index, key };
            if uav >= n_uavs {
                return fail(
                    at("uav"),
                    format!("the mission has no UAV {uav}: it has {n_uavs}, numbered from 0"),
                );
            }
            if vehicles.iter().any(|v| v.uav == uav) {
                return fail(at("uav"), format!("UAV {uav} is given a vehicle twice"));
            }
            let Some(sysid) = u8::try_from(sysid).ok().filter(|&id| id >= 1) else {
                return fail(
                    at("sysid"),
                    format!("is {sysid}; a MAVLink system id is 1 to 255"),
                );
            };
            if vehicles.iter().any(|v| v.sysid == sysid) {
                return fail(
                    at("sysid"),
                    format!("system id {sysid} is given to two vehicles"),
                );
            }
            if let Some(name) = &name {
                let good = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
                if name.is_empty()
                    || name.chars().count() > MAX_VEHICLE_NAME_CHARS
                    || !name.chars().all(good)
                {
                    return fail(
                        at("name"),
                        format!(
                            "{name:?}: a vehicle name is 1 to {MAX_VEHICLE_NAME_CHARS} letters, digits, '-' or '_' (it goes into file names)"
                        ),
                    );
                }
            }
            vehicles.push(Vehicle { uav, sysid, name });
        }
        vehicles.sort_by_key(|v| v.uav);
        Ok(Flight {
            altitude_m,
            altitude_step_m,
            speed_m_s,
            end_action: parts.end_action,
            firmware: parts.firmware,
            start_time: parts.start_time,
            trigger_distance_m: parts.trigger_distance_m,
            vehicles,
        })
    }

    /// The altitude of UAV 0, in metres above home.
    pub fn base_altitude_m(&self) -> f64 {
        self.altitude_m
    }

    pub fn altitude_step_m(&self) -> f64 {
        self.altitude_step_m
    }

    /// The altitude of UAV `uav`: `altitude_m + uav × altitude_step_m`.
    pub fn altitude_m(&self, uav: usize) -> f64 {
        self.altitude_m + uav as f64 * self.altitude_step_m
    }

    /// The ground speed of a UAV of speed 1; a UAV of period `p` flies at `speed_m_s / p`.
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// The ground speed of a UAV of period `period` (speed `1/period`).
    pub fn uav_speed_m_s(&self, period: u32) -> f64 {
        self.speed_m_s / f64::from(period.max(1))
    }

    pub fn end_action(&self) -> EndAction {
        self.end_action
    }

    pub fn firmware(&self) -> Firmware {
        self.firmware
    }

    /// The common start, when the mission has one.
    pub fn start_time(&self) -> Option<SystemTime> {
        self.start_time
    }

    /// The common start as UTC hour, minute and second of the day, as `NAV_DELAY` takes it.
    /// Whether every UAV starts its route at one clock time: a start time the firmware
    /// waits for (`NAV_DELAY`), after every UAV has taken off.
    pub fn clock_start(&self) -> bool {
        self.start_time.is_some() && self.firmware.waits_for_clock_time()
    }

    pub fn start_time_of_day(&self) -> Option<(u32, u32, u32)> {
        let since_epoch = self
            .start_time?
            .duration_since(SystemTime::UNIX_EPOCH)
            .unwrap_or(Duration::ZERO)
            .as_secs();
        let of_day = (since_epoch % 86_400) as u32;
        Some((of_day / 3600, of_day / 60 % 60, of_day % 60))
    }

    pub fn trigger_distance_m(&self) -> Option<f64> {
        self.trigger_distance_m
    }

    /// The vehicle that flies UAV `uav`, if the mission names one.
    pub fn vehicle(&self, uav: usize) -> Option<&Vehicle> {
        self.vehicles.iter().find(|v| v.uav == uav)
    }

    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }
}

impl fmt::Display for FlightField {
    /// The member's name inside `flight`, e.g. `altitude_step_m`, `vehicles[0].sysid`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FlightField::Altitude => f.write_str("altitude_m"),
            FlightField::AltitudeStep => f.write_str("altitude_step_m"),
            FlightField::Speed => f.write_str("speed_m_s"),
            FlightField::StartTime => f.write_str("start_time"),
            FlightField::TriggerDistance => f.write_str("camera.trigger_distance_m"),
            FlightField::Vehicle { index, key } => write!(f, "vehicles[{index}].{key}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field at fault of `parts` for `n_uavs` UAVs, or the flight.
    fn check(parts: FlightParts, n_uavs: usize) -> Result<Flight, FlightField> {
        Flight::new(parts, n_uavs).map_err(|err| err.field)
    }

    #[test]
    fn defaults_put_every_uav_on_its_own_layer() {
        let flight = check(FlightParts::default(), 16).unwrap();
        let altitudes: Vec<f64> = (0..16).map(|uav| flight.altitude_m(uav)).collect();
        assert_eq!(altitudes[0], 30.0);
        assert_eq!(altitudes[15], 75.0);
        assert!(altitudes.windows(2).all(|pair| pair[1] - pair[0] == 3.0));
        assert_eq!(flight.end_action(), EndAction::Land);
        assert_eq!(flight.firmware(), Firmware::ArduPilot);
        assert_eq!(
            check(FlightParts::default(), 1).unwrap().altitude_step_m(),
            0.0
        );
        let one_layer = FlightParts {
            altitude_step_m: Some(0.0),
            ..FlightParts::default()
        };
        assert_eq!(check(one_layer, 8).unwrap().altitude_m(7), 30.0);
        assert_eq!(flight.uav_speed_m_s(2), 2.5);
    }

    #[test]
    fn each_bad_setting_is_named() {
        let with = |edit: &dyn Fn(&mut FlightParts), n_uavs| {
            let mut parts = FlightParts::default();
            edit(&mut parts);
            check(parts, n_uavs).err()
        };
        assert_eq!(
            with(&|p| p.altitude_m = 0.0, 2),
            Some(FlightField::Altitude)
        );
        assert_eq!(
            with(&|p| p.altitude_m = f64::NAN, 2),
            Some(FlightField::Altitude)
        );
        assert_eq!(with(&|p| p.speed_m_s = 51.0, 2), Some(FlightField::Speed));
        assert_eq!(
            with(&|p| p.altitude_step_m = Some(-1.0), 2),
            Some(FlightField::AltitudeStep)
        );
        // 256 UAVs 3 m apart would climb to 795 m; the default step shrinks to fit.
        assert_eq!(
            with(&|p| p.altitude_step_m = Some(3.0), 256),
            Some(FlightField::AltitudeStep)
        );
        let big = check(FlightParts::default(), 256).unwrap();
        assert!(big.altitude_step_m() > 1.8 && big.altitude_m(255) <= MAX_ALTITUDE_M);
        assert_eq!(with(&|p| p.altitude_step_m = Some(0.0), 256), None);
        assert_eq!(
            with(&|p| p.trigger_distance_m = Some(0.0), 2),
            Some(FlightField::TriggerDistance)
        );
        let vehicle = |index, key| Some(FlightField::Vehicle { index, key });
        assert_eq!(
            with(&|p| p.vehicles = vec![(2, 11, None)], 2),
            vehicle(0, "uav")
        );
        assert_eq!(
            with(&|p| p.vehicles = vec![(0, 11, None), (0, 12, None)], 2),
            vehicle(1, "uav")
        );
        assert_eq!(
            with(&|p| p.vehicles = vec![(0, 11, None), (1, 11, None)], 2),
            vehicle(1, "sysid")
        );
        assert_eq!(
            with(&|p| p.vehicles = vec![(0, 256, None)], 2),
            vehicle(0, "sysid")
        );
        assert_eq!(
            with(&|p| p.vehicles = vec![(0, 0, None)], 2),
            vehicle(0, "sysid")
        );
        assert_eq!(
            with(&|p| p.vehicles = vec![(0, 1, Some("a/b".to_owned()))], 2),
            vehicle(0, "name")
        );
        let named = FlightParts {
            vehicles: vec![(1, 12, Some("bravo".to_owned())), (0, 11, None)],
            ..FlightParts::default()
        };
        let flight = check(named, 2).unwrap();
        assert_eq!(flight.vehicle(1).unwrap().name.as_deref(), Some("bravo"));
        assert_eq!(flight.vehicles()[0].uav, 0);
    }

    #[test]
    fn the_start_is_read_as_a_utc_time_of_day() {
        let start = humantime::parse_rfc3339("2026-12-15T07:30:05Z").unwrap();
        let parts = FlightParts {
            start_time: Some(start),
            ..FlightParts::default()
        };
        assert_eq!(
            check(parts, 2).unwrap().start_time_of_day(),
            Some((7, 30, 5))
        );
    }
}
