//! One UAV's mission as a `QGC WPL 110` text file (`.waypoints`), read by Mission Planner,
//! ArduPilot tools, pymavlink and QGroundControl.
//!
//! ```text
//! QGC WPL 110
//! <index> <current> <frame> <command> <p1> <p2> <p3> <p4> <lat> <lon> <alt> <autocontinue>
//! ```
//! Fields are separated by single tabs (QGC rejects a line without exactly 12).
//! Row 0 is home, as ArduPilot keeps it in mission slot 0 and overwrites it at arming:
//! current 1, frame 0 (AMSL), at the start cell's centre, altitude 0 (unknown ground height,
//! as in [`super::qgc`]). Rows 1.. are the same items as the `.plan` file (take-off, speed,
//! waypoints with their holds, end action; see [`super::mission`]), except that a NaN
//! parameter (PX4's yaw) is written 0 as Mission Planner does, since this format has no NaN.
//! Latitude and longitude carry 8 decimals (about 1 mm). The format has no geofence.

use std::fmt::Write as _;

use super::ExportError;
use super::mission::{FlownPlan, NAV_WAYPOINT, UavMission, uav_mission};

/// The first line of the format.
pub const HEADER: &str = "QGC WPL 110";

/// The `.waypoints` file of UAV `uav` (numbered as in the plan JSON, from 0).
///
/// # Errors
/// As [`uav_mission`].
pub fn waypoints(flown: &FlownPlan<'_>, uav: usize) -> Result<String, ExportError> {
    Ok(waypoints_text(&uav_mission(flown, uav)?))
}

/// The `.waypoints` text of a built mission.
pub(crate) fn waypoints_text(mission: &UavMission) -> String {
    let mut text = format!("{HEADER}\n");
    let home = mission.home;
    row(
        &mut text,
        0,
        true,
        0,
        NAV_WAYPOINT,
        [0.0, 0.0, 0.0, 0.0, home.lat, home.lon, 0.0],
    );
    for (idx, item) in mission.items.iter().enumerate() {
        row(
            &mut text,
            idx + 1,
            false,
            item.frame,
            item.command,
            item.params,
        );
    }
    text
}

fn row(text: &mut String, index: usize, current: bool, frame: u32, command: u32, params: [f64; 7]) {
    let [p1, p2, p3, p4, lat, lon, altitude] = params.map(|p| if p.is_finite() { p } else { 0.0 });
    writeln!(
        text,
        "{index}\t{current}\t{frame}\t{command}\t{p1:.6}\t{p2:.6}\t{p3:.6}\t{p4:.6}\t{lat:.8}\t{lon:.8}\t{altitude:.6}\t1",
        current = u8::from(current),
    )
    .expect("writing to a String cannot fail");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{fixture, flown, geo, plan_view};
    use crate::flight::{Firmware, Flight, FlightParts};
    use crate::plan::{Cell, Grid};

    fn lines(uav: usize, parts: FlightParts) -> Vec<Vec<String>> {
        let (grid, plan) = fixture();
        let flight = Flight::new(parts, 2).unwrap();
        let geo = geo(0.0);
        let flown = flown(&plan, &grid, Some(&geo), &flight);
        let text = waypoints(&flown, uav).unwrap();
        assert!(text.ends_with('\n'));
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        lines
            .map(|line| line.split('\t').map(str::to_owned).collect())
            .collect()
    }

    #[test]
    fn twelve_tab_separated_fields_home_first() {
        let rows = lines(0, FlightParts::default());
        // Home, take-off, speed, three waypoints, land.
        assert_eq!(rows.len(), 7);
        for (idx, fields) in rows.iter().enumerate() {
            assert_eq!(fields.len(), 12, "row {idx}: {fields:?}");
            assert_eq!(fields[0], idx.to_string());
            assert_eq!(fields[11], "1");
            for number in &fields[4..11] {
                number.parse::<f64>().unwrap();
            }
            // At least 7 decimals of latitude and longitude.
            for degrees in &fields[8..10] {
                assert!(degrees.split_once('.').unwrap().1.len() >= 7);
            }
        }
        let commands: Vec<&str> = rows.iter().map(|f| f[3].as_str()).collect();
        assert_eq!(commands, ["16", "22", "178", "16", "16", "16", "21"]);
        assert_eq!(&rows[0][1..4], ["1", "0", "16"]);
        assert_eq!(rows[0][10], "0.000000");
        for fields in &rows[3..6] {
            assert_eq!(&fields[1..4], ["0", "3", "16"]);
            assert_eq!(fields[10], "30.000000");
        }
        assert_eq!(rows[2][5], "5.000000", "DO_CHANGE_SPEED at 5 m/s");
        let geo = geo(0.0);
        let turn = geo.cell_centre(Cell::new(0, 3));
        assert_eq!(
            rows[4][8],
            format!("{:.8}", crate::export::round_deg(turn.lat))
        );
        assert_eq!(
            rows[4][9],
            format!("{:.8}", crate::export::round_deg(turn.lon))
        );
        // Home is the start cell.
        assert_eq!(rows[0][8..10], rows[3][8..10]);
        // UAV 1 on the next layer; PX4's NaN yaw is written 0.
        let px4 = lines(
            1,
            FlightParts {
                firmware: Firmware::Px4,
                ..FlightParts::default()
            },
        );
        assert_eq!(px4[3][10], "33.000000");
        assert_eq!(px4[3][7], "0.000000");
    }

    #[test]
    fn holds_match_the_plan_file() {
        let grid = Grid::parse(crate::export::tests::MAP).unwrap();
        let plan = plan_view(&[&[[0, 0], [0, 0], [0, 0], [1, 0], [2, 0]]]);
        let flight = Flight::default();
        let geo = geo(0.0);
        let flown = flown(&plan, &grid, Some(&geo), &flight);
        let text = waypoints(&flown, 0).unwrap();
        let holds: Vec<&str> = text
            .lines()
            .skip(1)
            .filter(|line| line.split('\t').nth(3) == Some("16"))
            .map(|line| line.split('\t').nth(4).unwrap())
            .collect();
        // Home, the start held 2 epochs of 2 s, the end.
        assert_eq!(holds, ["0.000000", "4.000000", "0.000000"]);
    }

    #[test]
    fn needs_geo_and_a_known_uav() {
        let (grid, plan) = fixture();
        let flight = Flight::default();
        let mut flown = flown(&plan, &grid, None, &flight);
        assert_eq!(waypoints(&flown, 0), Err(ExportError::GeoMissing));
        let geo = geo(0.0);
        flown.geo = Some(&geo);
        assert!(matches!(
            waypoints(&flown, 9),
            Err(ExportError::UnknownUav { uav: 9, .. })
        ));
        assert_eq!(lines(1, FlightParts::default()).len(), 5);
    }
}
