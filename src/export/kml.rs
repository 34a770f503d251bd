//! The plan as KML for Google Earth: per UAV a `gx:Track` with its altitude and the plan's
//! time at every position, so Google Earth's time slider plays the swarm.
//!
//! Positions are the route's waypoints with their times, as in [`super::geojson`] (a wait
//! appears twice, arriving and leaving); between them a UAV flies straight at a constant
//! speed, which is how Google Earth interpolates a track.
//! Altitudes are `relativeToGround`, the closest KML has to the missions' "above home".
//! With a `start_time` the times are UTC; without one the plan's timing is relative, and the
//! track starts at 1970-01-01T00:00:00Z, as the document's description says.

use std::fmt::Write as _;
use std::time::{Duration, SystemTime};

use super::mission::FlownPlan;
use super::timed_route;
use super::{ExportError, require_geo, round_deg, uav_colour};

/// `Content-Type` of [`plan_kml`].
pub const KML_CONTENT_TYPE: &str = "application/vnd.google-earth.kml+xml";

/// Escapes text for XML character data and attributes.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A `#rrggbb` colour as KML's `aabbggrr`, opaque.
fn kml_colour(hex: &str) -> String {
    let (r, g, b) = (&hex[1..3], &hex[3..5], &hex[5..7]);
    format!("ff{b}{g}{r}")
}

/// The plan as a KML document.
///
/// # Errors
/// [`ExportError::GeoMissing`] without a georeference; [`ExportError::EmptyPath`] or
/// [`ExportError::OutsideGrid`] when the plan does not fit the grid.
pub fn plan_kml(flown: &FlownPlan<'_>) -> Result<String, ExportError> {
    let geo = require_geo(flown.geo)?;
    let paths = super::uav_paths(flown.plan, flown.grid)?;
    let flight = flown.flight;
    let epoch_s = flown.epoch_s(geo);
    let start = flight.start_time().unwrap_or(SystemTime::UNIX_EPOCH);
    let name = match (flown.label, flown.job) {
        (Some(label), _) => format!("gaswarm: {label}"),
        (None, Some(job)) => format!("gaswarm job {job}"),
        (None, None) => "gaswarm plan".to_owned(),
    };
    let timing = if flight.start_time().is_some() {
        "Times are UTC from the mission's start_time."
    } else {
        "The mission has no start_time: times are relative to the take-off, counted from 1970-01-01T00:00:00Z."
    };
    let mut kml = String::new();
    let mut line = |text: String| {
        kml.push_str(&text);
        kml.push('\n');
    };
    line(r#"<?xml version="1.0" encoding="UTF-8"?>"#.to_owned());
    line(r#"<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2">"#.to_owned());
    line("<Document>".to_owned());
    line(format!("<name>{}</name>", escape(&name)));
    line(format!(
        "<description>{} UAVs, {} epochs of {:.3} s. {timing}</description>",
        paths.len(),
        flown.plan.epochs,
        epoch_s
    ));
    for path in &paths {
        let colour = kml_colour(uav_colour(path.uav));
        line(format!(
            r#"<Style id="uav-{uav}"><IconStyle><color>{colour}</color></IconStyle><LineStyle><color>{colour}</color><width>3</width></LineStyle></Style>"#,
            uav = path.uav
        ));
    }
    for path in &paths {
        let altitude = flight.altitude_m(path.uav);
        let vehicle = flight
            .vehicle(path.uav)
            .and_then(|v| v.name.as_deref())
            .map(|name| format!(" ({})", escape(name)))
            .unwrap_or_default();
        let mut track = String::new();
        let stops = timed_route(&path.cells, flown.period(path.uav));
        let mut timed = Vec::new();
        for stop in &stops {
            timed.push((stop.cell, stop.epoch));
            if stop.hold_epochs > 0 {
                timed.push((stop.cell, stop.epoch + stop.hold_epochs));
            }
        }
        for &(_, epoch) in &timed {
            let when = start + Duration::from_secs_f64(epoch as f64 * epoch_s);
            writeln!(
                track,
                "<when>{}</when>",
                humantime::format_rfc3339_millis(when)
            )
            .expect("writing to a String cannot fail");
        }
        for &(cell, _) in &timed {
            let p = geo.cell_centre(cell);
            writeln!(
                track,
                "<gx:coord>{} {} {altitude}</gx:coord>",
                round_deg(p.lon),
                round_deg(p.lat)
            )
            .expect("writing to a String cannot fail");
        }
        line("<Placemark>".to_owned());
        line(format!(
            "<name>UAV {uav}{vehicle} at {altitude} m</name>",
            uav = path.uav
        ));
        line(format!("<styleUrl>#uav-{}</styleUrl>", path.uav));
        line("<gx:Track>".to_owned());
        line("<altitudeMode>relativeToGround</altitudeMode>".to_owned());
        line(track.trim_end().to_owned());
        line("</gx:Track>".to_owned());
        line("</Placemark>".to_owned());
    }
    line("</Document>".to_owned());
    line("</kml>".to_owned());
    Ok(kml)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tests::{fixture, geo};
    use crate::flight::{Flight, FlightParts};

    #[test]
    fn a_track_per_uav_with_times_and_altitudes() {
        let (grid, plan) = fixture();
        let flight = Flight::new(
            FlightParts {
                start_time: Some(humantime::parse_rfc3339("2026-12-15T07:30:00Z").unwrap()),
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
            label: Some("a <field> & more"),
        };
        let kml = plan_kml(&flown).unwrap();
        let document = roxmltree::Document::parse(&kml).unwrap();
        let gx = "http://www.google.com/kml/ext/2.2";
        let tracks: Vec<_> = document
            .descendants()
            .filter(|n| n.has_tag_name((gx, "Track")))
            .collect();
        assert_eq!(tracks.len(), 2);
        let whens: Vec<&str> = tracks[0]
            .children()
            .filter(|n| n.has_tag_name("when"))
            .map(|n| n.text().unwrap())
            .collect();
        // UAV 0 reaches [0, 0], [0, 3] and [2, 3] at epochs 0, 3 and 5 of 2 s.
        assert_eq!(
            whens,
            [
                "2026-12-15T07:30:00.000Z",
                "2026-12-15T07:30:06.000Z",
                "2026-12-15T07:30:10.000Z"
            ]
        );
        let coords: Vec<&str> = tracks[1]
            .children()
            .filter(|n| n.has_tag_name((gx, "coord")))
            .map(|n| n.text().unwrap())
            .collect();
        assert_eq!(coords.len(), 1);
        assert!(coords[0].ends_with(" 33"), "UAV 1 on its layer: {coords:?}");
        assert!(kml.contains("a &lt;field&gt; &amp; more"));
        assert_eq!(kml_colour("#4e79a7"), "ffa7794e");
    }
}
