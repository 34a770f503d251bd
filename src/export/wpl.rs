//! One UAV's route as a `QGC WPL 110` text file (`.waypoints`), read by Mission Planner,
//! ArduPilot tools, pymavlink and QGroundControl.
//!
//! ```text
//! QGC WPL 110
//! <index> <current> <frame> <command> <p1> <p2> <p3> <p4> <lat> <lon> <alt> <autocontinue>
//! ```
//! Fields are separated by single tabs (QGC rejects a line without exactly 12).
//! Row 0 is home, as ArduPilot keeps it in mission slot 0 and overwrites it at arming:
//! current 1, frame 0 (AMSL), at the start cell's centre, altitude 0 (unknown ground height,
//! as in [`super::qgc`]). Rows 1.. are the route's waypoints, the same items as the `.plan`
//! file: MAV_CMD_NAV_WAYPOINT in frame 3 with the hold time in param1, except that param4
//! (yaw) is written 0 as Mission Planner does, since this format has no NaN.
//! Latitude and longitude carry 8 decimals (about 1 mm).

use std::fmt::Write as _;

use super::qgc::{FRAME_RELATIVE_ALT, NAV_WAYPOINT};
use super::{ExportError, require_geo, route};
use crate::geo::GeoRef;
use crate::plan::Grid;
use crate::wire::PlanView;

/// The first line of the format.
pub const HEADER: &str = "QGC WPL 110";

/// The `.waypoints` file of UAV `uav` (numbered as in the plan JSON, from 0).
///
/// # Errors
/// As [`super::qgc::mission_plan`].
pub fn waypoints(
    plan: &PlanView,
    grid: &Grid,
    geo: Option<&GeoRef>,
    uav: usize,
) -> Result<String, ExportError> {
    let geo = require_geo(geo)?;
    let path = super::uav_path(plan, grid, uav)?;
    let home = geo.cell_centre(path.cells[0]);
    let mut text = format!("{HEADER}\n");
    row(&mut text, 0, true, 0, [0.0; 4], home.lat, home.lon, 0.0);
    for (idx, waypoint) in route(&path.cells).iter().enumerate() {
        let position = geo.cell_centre(waypoint.cell);
        row(
            &mut text,
            idx + 1,
            false,
            FRAME_RELATIVE_ALT,
            [waypoint.hold_s(geo), 0.0, 0.0, 0.0],
            position.lat,
            position.lon,
            geo.altitude_m(),
        );
    }
    Ok(text)
}

#[allow(clippy::too_many_arguments)] // One argument per column of the format.
fn row(
    text: &mut String,
    index: usize,
    current: bool,
    frame: u32,
    params: [f64; 4],
    lat: f64,
    lon: f64,
    altitude: f64,
) {
    let [p1, p2, p3, p4] = params;
    writeln!(
        text,
        "{index}\t{current}\t{frame}\t{NAV_WAYPOINT}\t{p1:.6}\t{p2:.6}\t{p3:.6}\t{p4:.6}\t{lat:.8}\t{lon:.8}\t{altitude:.6}\t1",
        current = u8::from(current),
    )
    .expect("writing to a String cannot fail");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{fixture, geo, plan_view};
    use crate::plan::Cell;

    fn lines(uav: usize) -> Vec<Vec<String>> {
        let (grid, plan) = fixture();
        let text = waypoints(&plan, &grid, Some(&geo(0.0)), uav).unwrap();
        assert!(text.ends_with('\n'));
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        lines
            .map(|line| line.split('\t').map(str::to_owned).collect())
            .collect()
    }

    #[test]
    fn twelve_tab_separated_fields_home_first() {
        let rows = lines(0);
        // Home and three waypoints.
        assert_eq!(rows.len(), 4);
        for (idx, fields) in rows.iter().enumerate() {
            assert_eq!(fields.len(), 12, "row {idx}: {fields:?}");
            assert_eq!(fields[0], idx.to_string());
            assert_eq!(fields[3], "16");
            assert_eq!(fields[11], "1");
            for number in &fields[4..11] {
                number.parse::<f64>().unwrap();
            }
            // At least 7 decimals of latitude and longitude.
            for degrees in &fields[8..10] {
                assert!(degrees.split_once('.').unwrap().1.len() >= 7);
            }
        }
        assert_eq!(&rows[0][1..4], ["1", "0", "16"]);
        assert_eq!(rows[0][10], "0.000000");
        for fields in &rows[1..] {
            assert_eq!(&fields[1..4], ["0", "3", "16"]);
            assert_eq!(fields[10], "30.000000");
        }
        let geo = geo(0.0);
        let turn = geo.cell_centre(Cell::new(0, 3));
        assert_eq!(rows[2][8], format!("{:.8}", turn.lat));
        assert_eq!(rows[2][9], format!("{:.8}", turn.lon));
        // Home is the start cell.
        assert_eq!(rows[0][8..10], rows[1][8..10]);
    }

    #[test]
    fn holds_match_the_plan_file() {
        let grid = crate::plan::Grid::parse(crate::export::tests::MAP).unwrap();
        let plan = plan_view(&[&[[0, 0], [0, 0], [0, 0], [1, 0], [2, 0]]]);
        let text = waypoints(&plan, &grid, Some(&geo(0.0)), 0).unwrap();
        let holds: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|line| line.split('\t').nth(4).unwrap())
            .collect();
        // Home, the start held 2 epochs of 2 s, the end.
        assert_eq!(holds, ["0.000000", "4.000000", "0.000000"]);
    }

    #[test]
    fn needs_geo_and_a_known_uav() {
        let (grid, plan) = fixture();
        assert_eq!(
            waypoints(&plan, &grid, None, 0),
            Err(ExportError::GeoMissing)
        );
        assert!(matches!(
            waypoints(&plan, &grid, Some(&geo(0.0)), 9),
            Err(ExportError::UnknownUav { uav: 9, .. })
        ));
        assert_eq!(lines(1).len(), 2);
    }
}
