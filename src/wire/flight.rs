//! The mission's `"flight"` object ([`FlightView`]): how the plan is flown, for a mission with
//! `map` + `geo` or with a `field` alike, parsed once into a [`Flight`].
//!
//! Altitude and speed may also come from their older places, `geo.altitude_m`/`geo.speed_m_s`
//! and `field.altitude_m`/`field.speed_m_s`; a setting given in two places with two values is
//! refused at the `flight` member.

use serde::{Deserialize, Serialize};

use super::field::{FieldPath, InputError};
use super::geo::GeoView;
use super::request::{CreateJobRequest, present};
use crate::flight::{
    DEFAULT_ALTITUDE_M, DEFAULT_SPEED_M_S, EndAction, Firmware, Flight, FlightField, FlightParts,
};
use crate::geo::GeoRef;

/// The mission's `"flight"` object; every member is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightView {
    /// UAV 0's altitude above home, in metres.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub altitude_m: Option<f64>,
    /// UAV `i` flies `i × altitude_step_m` above UAV 0.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub altitude_step_m: Option<f64>,
    /// The ground speed of a UAV of speed 1, in metres per second.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub speed_m_s: Option<f64>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub end_action: Option<EndActionView>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub firmware: Option<FirmwareView>,
    /// RFC 3339 in UTC, e.g. `2026-12-15T07:30:00Z`.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub start_time: Option<String>,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub camera: Option<CameraView>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vehicles: Vec<VehicleView>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EndActionView {
    Land,
    Rtl,
    Loiter,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FirmwareView {
    Ardupilot,
    Px4,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraView {
    /// Take a picture every this many metres (`DO_SET_CAM_TRIGG_DIST`).
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub trigger_distance_m: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleView {
    pub uav: usize,
    pub sysid: u64,
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub name: Option<String>,
}

impl From<EndActionView> for EndAction {
    fn from(view: EndActionView) -> EndAction {
        match view {
            EndActionView::Land => EndAction::Land,
            EndActionView::Rtl => EndAction::Rtl,
            EndActionView::Loiter => EndAction::Loiter,
        }
    }
}

impl From<FirmwareView> for Firmware {
    fn from(view: FirmwareView) -> Firmware {
        match view {
            FirmwareView::Ardupilot => Firmware::ArduPilot,
            FirmwareView::Px4 => Firmware::Px4,
        }
    }
}

/// One setting's value from the places that may give it: the first given, and where it was
/// given; two places that disagree are refused at the first.
fn merged(
    places: &[(FieldPath, Option<f64>)],
    default: f64,
) -> Result<(f64, Option<FieldPath>), InputError> {
    let mut given = places
        .iter()
        .filter_map(|(path, value)| value.map(|value| (path, value)));
    let Some((path, value)) = given.next() else {
        return Ok((default, None));
    };
    // A stored request went through JSON, whose decimal form may differ in the last bit.
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
    for (other_path, other) in given {
        if !close(value, other) {
            return Err(InputError::at(
                path.clone(),
                format!("is {value} but {other_path} is {other}; give it in one place"),
            ));
        }
    }
    Ok((value, Some(path.clone())))
}

impl CreateJobRequest {
    /// How the mission is flown, and its georeference (if any) flown at the flight's altitude
    /// and speed: what the ground-station exports are made from.
    ///
    /// # Errors
    /// As [`CreateJobRequest::flight`], or a `geo` member out of range.
    pub fn flown(&self) -> Result<(Flight, Option<GeoRef>), InputError> {
        let flight = self.flight()?;
        let geo = self.flown_geo(&flight)?;
        Ok((flight, geo))
    }

    /// The request's `geo`, flown at `flight`'s altitude and speed wherever they were given.
    pub(super) fn flown_geo(&self, flight: &Flight) -> Result<Option<GeoRef>, InputError> {
        self.geo
            .as_ref()
            .map(|view| {
                super::geo::geo_ref(&GeoView {
                    altitude_m: Some(flight.base_altitude_m()),
                    speed_m_s: Some(flight.speed_m_s()),
                    ..view.clone()
                })
            })
            .transpose()
    }

    /// How the mission is flown: `flight` over the older `geo` and `field` members.
    ///
    /// # Errors
    /// An [`InputError`] at the member at fault (`flight.altitude_step_m`,
    /// `flight.vehicles[0].sysid`, `geo.altitude_m` when the altitude came from there, ...).
    pub fn flight(&self) -> Result<Flight, InputError> {
        let view = self.flight.clone().unwrap_or_default();
        let flight = || FieldPath::new("flight");
        let geo = || FieldPath::new("geo");
        let field = || FieldPath::new("field");
        let (altitude_m, altitude_from) = merged(
            &[
                (flight().key("altitude_m"), view.altitude_m),
                (
                    geo().key("altitude_m"),
                    self.geo.as_ref().and_then(|g| g.altitude_m),
                ),
                (
                    field().key("altitude_m"),
                    self.field.as_ref().and_then(|f| f.altitude_m),
                ),
            ],
            DEFAULT_ALTITUDE_M,
        )?;
        let (speed_m_s, speed_from) = merged(
            &[
                (flight().key("speed_m_s"), view.speed_m_s),
                (
                    geo().key("speed_m_s"),
                    self.geo.as_ref().and_then(|g| g.speed_m_s),
                ),
                (
                    field().key("speed_m_s"),
                    self.field.as_ref().and_then(|f| f.speed_m_s),
                ),
            ],
            DEFAULT_SPEED_M_S,
        )?;
        let start_time = view
            .start_time
            .as_deref()
            .map(|text| {
                humantime::parse_rfc3339(text).map_err(|err| {
                    InputError::at(
                        flight().key("start_time"),
                        format!(
                            "{text:?} is not a UTC time in RFC 3339 (e.g. 2026-12-15T07:30:00Z): {err}"
                        ),
                    )
                })
            })
            .transpose()?;
        let parts = FlightParts {
            altitude_m,
            altitude_step_m: view.altitude_step_m,
            speed_m_s,
            end_action: view.end_action.map(EndAction::from).unwrap_or_default(),
            firmware: view.firmware.map(Firmware::from).unwrap_or_default(),
            start_time,
            trigger_distance_m: view.camera.as_ref().and_then(|c| c.trigger_distance_m),
            vehicles: view
                .vehicles
                .iter()
                .map(|v| (v.uav, v.sysid, v.name.clone()))
                .collect(),
        };
        Flight::new(parts, self.uavs).map_err(|err| {
            let path = match err.field {
                FlightField::Altitude => {
                    altitude_from.unwrap_or_else(|| flight().key("altitude_m"))
                }
                FlightField::Speed => speed_from.unwrap_or_else(|| flight().key("speed_m_s")),
                FlightField::AltitudeStep => flight().key("altitude_step_m"),
                FlightField::StartTime => flight().key("start_time"),
                FlightField::TriggerDistance => flight().key("camera").key("trigger_distance_m"),
                FlightField::Vehicle { index, key } => {
                    flight().key("vehicles").index(index).key(key)
                }
            };
            InputError::at(path, err.problem)
        })
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    /// The flight of a map-6 mission with `extra` members, or the field and pointer at fault.
    fn check(extra: serde_json::Value) -> Result<Flight, (String, String)> {
        let mut mission = json!({ "map": { "name": "map6" }, "uavs": 4 });
        for (key, value) in extra.as_object().unwrap() {
            mission[key] = value.clone();
        }
        let request: CreateJobRequest = serde_json::from_value(mission).unwrap();
        request.flight().map_err(|err| (err.field(), err.pointer()))
    }

    fn at(field: &str, pointer: &str) -> Result<Flight, (String, String)> {
        Err((field.to_owned(), pointer.to_owned()))
    }

    const GEO: &str = r#"{"origin": {"lat": 47.39, "lon": 8.54}, "cell_size_m": 10}"#;

    #[test]
    fn flight_and_the_old_places_give_one_setting() {
        let geo: serde_json::Value = serde_json::from_str(GEO).unwrap();
        let flight = check(json!({ "geo": geo })).unwrap();
        assert_eq!((flight.altitude_m(0), flight.speed_m_s()), (30.0, 5.0));
        assert_eq!(flight.altitude_m(3), 39.0);
        let mut old = geo.clone();
        old["altitude_m"] = json!(40);
        old["speed_m_s"] = json!(4);
        let flight = check(json!({ "geo": old })).unwrap();
        assert_eq!((flight.altitude_m(0), flight.speed_m_s()), (40.0, 4.0));
        let flight = check(
            json!({ "geo": old, "flight": { "altitude_m": 40, "altitude_step_m": 0,
                                   "end_action": "rtl", "firmware": "px4" } }),
        )
        .unwrap();
        assert_eq!(flight.altitude_m(3), 40.0);
        assert_eq!(flight.end_action(), EndAction::Rtl);
        assert_eq!(flight.firmware(), Firmware::Px4);
        assert_eq!(
            check(json!({ "geo": old, "flight": { "altitude_m": 50 } })).err(),
            at("flight.altitude_m", "/flight/altitude_m").err()
        );
        assert_eq!(
            check(json!({ "geo": old, "flight": { "speed_m_s": 6 } })).err(),
            at("flight.speed_m_s", "/flight/speed_m_s").err()
        );
        // A flight without geo is kept for the exports of a later georeference.
        assert!(check(json!({ "flight": { "speed_m_s": 6 } })).is_ok());
    }

    #[test]
    fn each_bad_flight_member_is_named() {
        let mut bad_geo: serde_json::Value = serde_json::from_str(GEO).unwrap();
        bad_geo["altitude_m"] = json!(900);
        assert_eq!(
            check(json!({ "geo": bad_geo })),
            at("geo.altitude_m", "/geo/altitude_m")
        );
        let cases = [
            (
                json!({ "altitude_m": -1 }),
                "flight.altitude_m",
                "/flight/altitude_m",
            ),
            (
                json!({ "altitude_step_m": 200 }),
                "flight.altitude_step_m",
                "/flight/altitude_step_m",
            ),
            (
                json!({ "speed_m_s": 0 }),
                "flight.speed_m_s",
                "/flight/speed_m_s",
            ),
            (
                json!({ "start_time": "07:30" }),
                "flight.start_time",
                "/flight/start_time",
            ),
            (
                json!({ "start_time": "2026-12-15T07:30:00+01:00" }),
                "flight.start_time",
                "/flight/start_time",
            ),
            (
                json!({ "camera": { "trigger_distance_m": -5 } }),
                "flight.camera.trigger_distance_m",
                "/flight/camera/trigger_distance_m",
            ),
            (
                json!({ "vehicles": [{ "uav": 4, "sysid": 11 }] }),
                "flight.vehicles[0].uav",
                "/flight/vehicles/0/uav",
            ),
            (
                json!({ "vehicles": [{ "uav": 0, "sysid": 11 }, { "uav": 1, "sysid": 300 }] }),
                "flight.vehicles[1].sysid",
                "/flight/vehicles/1/sysid",
            ),
            (
                json!({ "vehicles": [{ "uav": 0, "sysid": 11, "name": "al pha" }] }),
                "flight.vehicles[0].name",
                "/flight/vehicles/0/name",
            ),
        ];
        for (flight, field, pointer) in cases {
            assert_eq!(
                check(json!({ "flight": flight })),
                at(field, pointer),
                "{flight}"
            );
        }
        for bad in [
            json!({ "end_action": "crash" }),
            json!({ "firmware": "inav" }),
            json!({ "altitude": 3 }),
            json!({ "altitude_m": null }),
        ] {
            let request: Result<CreateJobRequest, _> = serde_json::from_value(
                json!({ "map": { "name": "map6" }, "uavs": 4, "flight": bad }),
            );
            assert!(request.is_err(), "{bad}");
        }
    }
}
