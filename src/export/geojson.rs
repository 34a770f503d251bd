//! The plan as an RFC 7946 GeoJSON FeatureCollection, for maps and dashboards.
//!
//! Features, in drawing order (areas below, paths on top):
//! - the grid's areas as Polygons, one Feature per rectangle of like cells (`kind` is
//!   `"covered"` for visited free cells, `"unvisited"` for free cells no UAV visits, `"obstacle"`);
//!   neighbouring rectangles share edges, which is valid for separate Features, whereas one
//!   MultiPolygon of them would not be;
//! - one Feature per UAV (`role` `"track"`): a LineString through the centres of its route's
//!   waypoints (start, turns, waits, end), or a Point when it never moves, with the UAV's
//!   altitude, speed, vehicle, expected drift and margin ([`super::drift`]); `coord_seconds`
//!   gives the plan's time of every position, in seconds from the start (a wait appears twice:
//!   arriving and leaving), and with a `start_time` `coordTimes` the same as UTC timestamps
//!   (the convention of togeojson and Mapbox). The UAV flies at a constant speed between
//!   them, so a dashboard replays every epoch by linear interpolation;
//! - per UAV its start and end as Points (`role` `"start"`, `"end"`) with their times.
//!
//! The collection's foreign member `flight` (RFC 7946 §6.1) is the plan's drift report: the
//! separation, the start spread assumed, the warnings.
//!
//! Positions are `[longitude, latitude]` (§3.1.1), rounded to 1e-7°; exterior rings run
//! counter-clockwise (§3.1.6). The flight altitude is above home, not the ellipsoid, so it is
//! a property and not a third coordinate. `stroke`/`fill` properties follow the simplestyle
//! convention that geojson.io and many viewers draw.

use serde::Serialize;

use super::drift::{DriftReport, UavDrift, plan_report};
use super::mission::FlownPlan;
use super::timed_route;
use super::{ExportError, UavCells, length_cells, require_geo, round_deg, uav_colour};
use crate::geo::{GeoRef, LatLon};
use crate::plan::{Cell, Grid};
use crate::wire::{CellView, cell_view};

/// A `[lon, lat]` position.
type Position = [f64; 2];

#[derive(Debug, Serialize)]
struct FeatureCollection {
    #[serde(rename = "type")]
    kind: &'static str,
    /// `[west, south, east, north]` of the grid.
    bbox: [f64; 4],
    features: Vec<Feature>,
    flight: FlightMember,
}

/// The drift report, as the collection's foreign member `flight`.
#[derive(Debug, Serialize)]
struct FlightMember {
    #[serde(skip_serializing_if = "Option::is_none")]
    start_time: Option<String>,
    epoch_s: f64,
    separation_epochs: u32,
    guaranteed_margin_s: f64,
    start_spread_s: f64,
    warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Feature {
    #[serde(rename = "type")]
    kind: &'static str,
    id: String,
    geometry: Geometry,
    properties: Properties,
}

#[derive(Debug, Serialize)]
#[serde(tag = "type")]
enum Geometry {
    Point { coordinates: Position },
    LineString { coordinates: Vec<Position> },
    Polygon { coordinates: Vec<Vec<Position>> },
}

#[derive(Debug, Serialize)]
#[serde(untagged)]
enum Properties {
    Uav(UavProperties),
    Marker(MarkerProperties),
    Area(AreaProperties),
}

/// A UAV's start or end.
#[derive(Debug, Serialize)]
struct MarkerProperties {
    uav: usize,
    role: &'static str,
    epoch: usize,
    time_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    time: Option<String>,
    #[serde(rename = "marker-color")]
    marker_colour: &'static str,
}

#[derive(Debug, Serialize)]
struct UavProperties {
    uav: usize,
    role: &'static str,
    start: CellView,
    /// Epochs in the plan: the path has `epochs + 1` cells.
    epochs: usize,
    /// Distinct cells visited.
    cells: usize,
    /// Points of the drawn line (start, turns, waits, end).
    waypoints: usize,
    length_m: f64,
    /// `epochs` epochs of `cell_size_m / speed_m_s` seconds.
    duration_s: f64,
    /// Above home: the UAV's own layer.
    altitude_m: f64,
    /// The UAV's own ground speed.
    speed_m_s: f64,
    period: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    vehicle: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    sysid: Option<u8>,
    expected_drift_s: f64,
    /// Absent on a layer of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    margin_s: Option<f64>,
    drift_warning: bool,
    /// The plan's time of each position of the geometry, seconds from the start.
    coord_seconds: Vec<f64>,
    #[serde(rename = "coordTimes", skip_serializing_if = "Option::is_none")]
    coord_times: Option<Vec<String>>,
    stroke: &'static str,
    #[serde(rename = "stroke-width")]
    stroke_width: u32,
}

#[derive(Debug, Serialize)]
struct AreaProperties {
    kind: AreaKind,
    /// Rows `rows[0]..rows[1]` and columns `cols[0]..cols[1]` (end excluded).
    rows: [usize; 2],
    cols: [usize; 2],
    cells: usize,
    area_m2: f64,
    fill: &'static str,
    #[serde(rename = "fill-opacity")]
    fill_opacity: f64,
    #[serde(rename = "stroke-width")]
    stroke_width: u32,
}

/// What a rectangle of cells is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaKind {
    Covered,
    Unvisited,
    Obstacle,
}

impl AreaKind {
    fn fill(self) -> &'static str {
        match self {
            AreaKind::Covered => "#a6d96a",
            AreaKind::Unvisited => "#fdae61",
            AreaKind::Obstacle => "#404040",
        }
    }
}

/// A rectangle of cells: rows `row0..row1`, columns `col0..col1` (ends excluded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub row0: usize,
    pub row1: usize,
    pub col0: usize,
    pub col1: usize,
}

impl Rect {
    pub fn cells(&self) -> usize {
        (self.row1 - self.row0) * (self.col1 - self.col0)
    }
}

/// Covers the `true` cells of a `height × width` row-major mask with disjoint rectangles:
/// maximal runs in each row, stacked while the next row has the very same run.
/// Not the fewest rectangles, but deterministic and few for the blocky maps planners see.
pub fn rectangles(height: usize, width: usize, mask: &[bool]) -> Vec<Rect> {
    assert_eq!(
        mask.len(),
        height * width,
        "mask size must be height * width"
    );
    let mut done = Vec::new();
    // Rectangles still growing downwards, in column order.
    let mut open: Vec<Rect> = Vec::new();
    for row in 0..=height {
        let mut runs = Vec::new();
        if row < height {
            let line = &mask[row * width..(row + 1) * width];
            let mut col = 0;
            while col < width {
                if line[col] {
                    let start = col;
                    while col < width && line[col] {
                        col += 1;
                    }
                    runs.push((start, col));
                } else {
                    col += 1;
                }
            }
        }
        let mut next_open = Vec::new();
        for (col0, col1) in runs {
            match open.iter().position(|r| r.col0 == col0 && r.col1 == col1) {
                Some(idx) => {
                    let mut rect = open.remove(idx);
                    rect.row1 = row + 1;
                    next_open.push(rect);
                }
                None => next_open.push(Rect {
                    row0: row,
                    row1: row + 1,
                    col0,
                    col1,
                }),
            }
        }
        done.append(&mut open);
        open = next_open;
    }
    done.sort_by_key(|r| (r.row0, r.col0));
    done
}

/// The plan as a GeoJSON FeatureCollection (pretty-printed).
///
/// # Errors
/// [`ExportError::GeoMissing`] without `geo`; [`ExportError::EmptyPath`] or
/// [`ExportError::OutsideGrid`] when the plan does not fit `grid`.
pub fn feature_collection(flown: &FlownPlan<'_>) -> Result<String, ExportError> {
    let geo = require_geo(flown.geo)?;
    let grid = flown.grid;
    let paths = super::uav_paths(flown.plan, grid)?;
    let report = plan_report(flown)?;
    let mut features = area_features(grid, &paths, geo);
    for path in &paths {
        features.extend(uav_features(flown, path, geo, &report));
    }
    let collection = FeatureCollection {
        kind: "FeatureCollection",
        bbox: bbox(grid, geo),
        features,
        flight: FlightMember {
            start_time: flown.flight.start_time().map(timestamp),
            epoch_s: report.epoch_s,
            separation_epochs: report.separation_epochs,
            guaranteed_margin_s: report.guaranteed_margin_s,
            start_spread_s: report.start_spread_s,
            warnings: report.warnings.clone(),
        },
    };
    Ok(serde_json::to_string_pretty(&collection).expect("GeoJSON values serialize"))
}

fn position(point: LatLon) -> Position {
    [round_deg(point.lon), round_deg(point.lat)]
}

fn timestamp(time: std::time::SystemTime) -> String {
    humantime::format_rfc3339_millis(time).to_string()
}

/// The UAV's track, then its start and end.
fn uav_features(
    flown: &FlownPlan<'_>,
    path: &UavCells,
    geo: &GeoRef,
    report: &DriftReport,
) -> [Feature; 3] {
    let flight = flown.flight;
    let period = flown.period(path.uav);
    let epoch_s = flown.epoch_s(geo);
    let stops = timed_route(&path.cells, period);
    // Every position with the epoch it is reached (and left, after a wait).
    let mut timed: Vec<(Cell, usize)> = Vec::new();
    for stop in &stops {
        timed.push((stop.cell, stop.epoch));
        if stop.hold_epochs > 0 {
            timed.push((stop.cell, stop.epoch + stop.hold_epochs));
        }
    }
    let seconds = |epoch: usize| (epoch as f64 * epoch_s * 1000.0).round() / 1000.0;
    let at_time = |epoch: usize| {
        flight.start_time().map(|start| {
            timestamp(start + std::time::Duration::from_secs_f64(epoch as f64 * epoch_s))
        })
    };
    let mut coordinates: Vec<Position> = timed
        .iter()
        .map(|&(cell, _)| position(geo.cell_centre(cell)))
        .collect();
    let mut coord_seconds: Vec<f64> = timed.iter().map(|&(_, epoch)| seconds(epoch)).collect();
    let mut coord_times: Option<Vec<String>> = flight.start_time().map(|_| {
        timed
            .iter()
            .filter_map(|&(_, epoch)| at_time(epoch))
            .collect()
    });
    let geometry = if stops.len() == 1 {
        coord_seconds.truncate(1);
        if let Some(times) = coord_times.as_mut() {
            times.truncate(1);
        }
        Geometry::Point {
            coordinates: coordinates.remove(0),
        }
    } else {
        Geometry::LineString { coordinates }
    };
    let mut distinct = path.cells.clone();
    distinct.sort_unstable();
    distinct.dedup();
    let epochs = path.cells.len() - 1;
    let vehicle = flight.vehicle(path.uav);
    let drift: Option<&UavDrift> = report.uav(path.uav);
    let end = stops.last().expect("a route has its start");
    let marker = |role: &'static str, cell: Cell, epoch: usize| Feature {
        kind: "Feature",
        id: format!("uav-{}-{role}", path.uav),
        geometry: Geometry::Point {
            coordinates: position(geo.cell_centre(cell)),
        },
        properties: Properties::Marker(MarkerProperties {
            uav: path.uav,
            role,
            epoch,
            time_s: seconds(epoch),
            time: at_time(epoch),
            marker_colour: uav_colour(path.uav),
        }),
    };
    [
        Feature {
            kind: "Feature",
            id: format!("uav-{}", path.uav),
            geometry,
            properties: Properties::Uav(UavProperties {
                uav: path.uav,
                role: "track",
                start: cell_view(path.cells[0]),
                epochs,
                cells: distinct.len(),
                waypoints: stops.len(),
                length_m: length_cells(&path.cells) * geo.cell_size_m(),
                duration_s: epochs as f64 * epoch_s,
                altitude_m: flight.altitude_m(path.uav),
                speed_m_s: flight.uav_speed_m_s(period),
                period,
                vehicle: vehicle.and_then(|v| v.name.clone()),
                sysid: vehicle.map(|v| v.sysid),
                expected_drift_s: drift.map_or(0.0, |d| d.expected_drift_s),
                margin_s: drift.and_then(|d| d.margin_s),
                drift_warning: drift.is_some_and(|d| d.warning),
                coord_seconds,
                coord_times,
                stroke: uav_colour(path.uav),
                stroke_width: 3,
            }),
        },
        marker("start", path.cells[0], 0),
        marker("end", end.cell, end.epoch),
    ]
}

fn area_features(grid: &Grid, paths: &[UavCells], geo: &GeoRef) -> Vec<Feature> {
    let (height, width) = (grid.height(), grid.width());
    let mut visited = vec![false; height * width];
    for path in paths {
        for &cell in &path.cells {
            visited[grid.index(cell)] = true;
        }
    }
    let kind_of = |cell: Cell| {
        if !grid.is_free(cell) {
            AreaKind::Obstacle
        } else if visited[grid.index(cell)] {
            AreaKind::Covered
        } else {
            AreaKind::Unvisited
        }
    };
    let mut features = Vec::new();
    for kind in [AreaKind::Covered, AreaKind::Unvisited, AreaKind::Obstacle] {
        let mask: Vec<bool> = (0..height * width)
            .map(|idx| kind_of(grid.cell(idx)) == kind)
            .collect();
        for (idx, rect) in rectangles(height, width, &mask).into_iter().enumerate() {
            features.push(Feature {
                kind: "Feature",
                id: format!("{}-{idx}", kind_name(kind)),
                geometry: Geometry::Polygon {
                    coordinates: vec![ring(&rect, geo)],
                },
                properties: Properties::Area(AreaProperties {
                    kind,
                    rows: [rect.row0, rect.row1],
                    cols: [rect.col0, rect.col1],
                    cells: rect.cells(),
                    area_m2: rect.cells() as f64 * geo.cell_size_m() * geo.cell_size_m(),
                    fill: kind.fill(),
                    fill_opacity: 0.5,
                    stroke_width: 0,
                }),
            });
        }
    }
    features
}

fn kind_name(kind: AreaKind) -> &'static str {
    match kind {
        AreaKind::Covered => "covered",
        AreaKind::Unvisited => "unvisited",
        AreaKind::Obstacle => "obstacle",
    }
}

/// The closed exterior ring of a rectangle, counter-clockwise in (lon, lat).
///
/// In the grid's own plane (u right, v up) the ring runs south-west, south-east, north-east,
/// north-west: counter-clockwise. Rotation and the tangent-plane scaling preserve orientation
/// (positive scales, a proper rotation), so the ring stays counter-clockwise on the map.
fn ring(rect: &Rect, geo: &GeoRef) -> Vec<Position> {
    let corners = [
        (rect.row1, rect.col0),
        (rect.row1, rect.col1),
        (rect.row0, rect.col1),
        (rect.row0, rect.col0),
        (rect.row1, rect.col0),
    ];
    corners
        .iter()
        .map(|&(row, col)| position(geo.corner(row, col)))
        .collect()
}

fn bbox(grid: &Grid, geo: &GeoRef) -> [f64; 4] {
    // The map from grid points to degrees is linear (or, in a geodesic frame, nearly so at
    // field scale), so the extremes are at the corners.
    let corners = [
        (0, 0),
        (0, grid.width()),
        (grid.height(), 0),
        (grid.height(), grid.width()),
    ]
    .map(|(row, col)| geo.corner(row, col));
    let south = corners.iter().map(|c| c.lat).fold(f64::INFINITY, f64::min);
    let north = corners
        .iter()
        .map(|c| c.lat)
        .fold(f64::NEG_INFINITY, f64::max);
    // Longitudes as offsets from the first corner, so a grid across the antimeridian spans
    // its few degrees and not the globe; then west > east, as RFC 7946 §5.2 writes it.
    let base = corners[0].lon;
    let offsets = corners.map(|c| crate::geo::normalise_lon(c.lon - base));
    let west = offsets.iter().copied().fold(f64::INFINITY, f64::min);
    let east = offsets.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    [
        round_deg(crate::geo::normalise_lon(base + west)),
        round_deg(south),
        round_deg(crate::geo::normalise_lon(base + east)),
        round_deg(north),
    ]
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use serde_json::Value;

    use super::*;
    use crate::export::tests::{fixture, geo, plan_view};
    use crate::flight::Flight;
    use crate::wire::PlanView;

    /// The collection of `plan` flown with the default flight.
    fn collection(
        plan: &PlanView,
        grid: &Grid,
        geo: Option<&GeoRef>,
    ) -> Result<String, ExportError> {
        let flight = Flight::new(crate::flight::FlightParts::default(), plan.uavs).unwrap();
        feature_collection(&FlownPlan {
            plan,
            grid,
            geo,
            flight: &flight,
            job: None,
            label: None,
        })
    }

    #[test]
    fn a_bbox_across_the_antimeridian_runs_west_to_east_over_it() {
        let grid = Grid::parse(&"....................\n".repeat(10)).unwrap();
        let geo = GeoRef::new(
            LatLon {
                lat: -16.0,
                lon: 179.99,
            },
            100.0,
            0.0,
            30.0,
            5.0,
        )
        .unwrap();
        let [west, south, east, north] = bbox(&grid, &geo);
        assert!(west > 179.9 && east < -179.9, "{west} {east}");
        assert!(south < north && north == -16.0, "{south} {north}");
        // An ordinary grid: west < east.
        let [west, _, east, _] = bbox(&grid, &geo_at(8.0));
        assert!(west < east);
    }

    fn geo_at(lon: f64) -> GeoRef {
        GeoRef::new(LatLon { lat: 47.0, lon }, 10.0, 0.0, 30.0, 5.0).unwrap()
    }

    /// The signed area of a ring in (lon, lat): positive when counter-clockwise.
    fn signed_area(ring: &[Value]) -> f64 {
        let point = |value: &Value| (value[0].as_f64().unwrap(), value[1].as_f64().unwrap());
        ring.windows(2)
            .map(|pair| {
                let (x0, y0) = point(&pair[0]);
                let (x1, y1) = point(&pair[1]);
                x0 * y1 - x1 * y0
            })
            .sum::<f64>()
            / 2.0
    }

    fn features_of(json: &str) -> Vec<Value> {
        let value: Value = serde_json::from_str(json).unwrap();
        assert_eq!(value["type"], "FeatureCollection");
        value["features"].as_array().unwrap().clone()
    }

    #[test]
    fn one_line_per_uav_in_lon_lat_order_through_the_turns() {
        let (grid, plan) = fixture();
        let geo = geo(0.0);
        let features = features_of(&collection(&plan, &grid, Some(&geo)).unwrap());
        let uavs: Vec<&Value> = features
            .iter()
            .filter(|f| f["properties"]["role"] == "track")
            .collect();
        assert_eq!(uavs.len(), 2);
        // UAV 0 flies [0,0] → [0,3] → [2,3]: three waypoints, 5 moves.
        let line = &uavs[0]["geometry"];
        assert_eq!(line["type"], "LineString");
        let coordinates = line["coordinates"].as_array().unwrap();
        assert_eq!(coordinates.len(), 3);
        let start = geo.cell_centre(Cell::new(0, 0));
        assert_eq!(coordinates[0][0].as_f64().unwrap(), round_deg(start.lon));
        assert_eq!(coordinates[0][1].as_f64().unwrap(), round_deg(start.lat));
        // Longitude first: the origin is at (47° N, 8° E).
        assert!((coordinates[0][0].as_f64().unwrap() - 8.0).abs() < 0.01);
        assert!((coordinates[0][1].as_f64().unwrap() - 47.0).abs() < 0.01);
        let properties = &uavs[0]["properties"];
        assert_eq!(properties["uav"], 0);
        assert_eq!(properties["epochs"], 6);
        assert_eq!(properties["cells"], 6);
        assert_eq!(properties["length_m"], 50.0);
        assert_eq!(properties["altitude_m"], 30.0);
        assert_eq!(properties["duration_s"], 12.0);
        // Arrivals at epochs 0, 3 and 5, 2 s each.
        assert_eq!(
            properties["coord_seconds"],
            serde_json::json!([0.0, 6.0, 10.0])
        );
        // UAV 1 never moves: a Point, on the next layer.
        assert_eq!(uavs[1]["geometry"]["type"], "Point");
        assert_eq!(uavs[1]["properties"]["length_m"], 0.0);
        assert_eq!(uavs[1]["properties"]["altitude_m"], 33.0);
        let ends: Vec<&Value> = features
            .iter()
            .filter(|f| f["properties"]["role"] == "end")
            .collect();
        assert_eq!(ends.len(), 2);
        assert_eq!(ends[0]["properties"]["time_s"], 10.0);
    }

    #[test]
    fn areas_are_ccw_rectangles_that_tile_the_grid() {
        let (grid, plan) = fixture();
        for rotation in [0.0, 37.0, 90.0, 180.0, 270.0, 333.0] {
            let geo = geo(rotation);
            let features = features_of(&collection(&plan, &grid, Some(&geo)).unwrap());
            let mut cells = [0usize; 3];
            for feature in features
                .iter()
                .filter(|f| f["geometry"]["type"] == "Polygon")
            {
                let rings = feature["geometry"]["coordinates"].as_array().unwrap();
                assert_eq!(rings.len(), 1);
                let ring = rings[0].as_array().unwrap();
                assert_eq!(ring.len(), 5);
                assert_eq!(ring[0], ring[4], "ring is closed");
                assert!(signed_area(ring) > 0.0, "counter-clockwise at {rotation}°");
                let kind = match feature["properties"]["kind"].as_str().unwrap() {
                    "covered" => 0,
                    "unvisited" => 1,
                    "obstacle" => 2,
                    other => panic!("unknown kind {other}"),
                };
                cells[kind] += feature["properties"]["cells"].as_u64().unwrap() as usize;
            }
            // The fixture: 12 cells, 1 obstacle, UAV 0 visits 6 cells and UAV 1 one more.
            assert_eq!(cells, [7, 4, 1]);
        }
    }

    #[test]
    fn bbox_holds_every_position() {
        let (grid, plan) = fixture();
        let value: Value =
            serde_json::from_str(&collection(&plan, &grid, Some(&geo(30.0))).unwrap()).unwrap();
        let bbox: Vec<f64> = value["bbox"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let mut positions = Vec::new();
        fn collect(value: &Value, out: &mut Vec<(f64, f64)>) {
            match value.as_array() {
                Some(items) if items.first().is_some_and(Value::is_number) => {
                    out.push((items[0].as_f64().unwrap(), items[1].as_f64().unwrap()))
                }
                Some(items) => items.iter().for_each(|item| collect(item, out)),
                None => {}
            }
        }
        for feature in value["features"].as_array().unwrap() {
            collect(&feature["geometry"]["coordinates"], &mut positions);
        }
        assert!(positions.len() > 10);
        for (lon, lat) in positions {
            assert!(lon >= bbox[0] && lat >= bbox[1] && lon <= bbox[2] && lat <= bbox[3]);
        }
    }

    #[test]
    fn needs_geo() {
        let (grid, plan) = fixture();
        assert_eq!(collection(&plan, &grid, None), Err(ExportError::GeoMissing));
    }

    #[test]
    fn rejects_a_plan_that_does_not_fit_the_grid() {
        let (grid, _) = fixture();
        let plan = plan_view(&[&[[0, 0], [0, 4]]]);
        assert!(matches!(
            collection(&plan, &grid, Some(&geo(0.0))),
            Err(ExportError::OutsideGrid {
                uav: 0,
                epoch: 1,
                col: 4,
                ..
            })
        ));
    }

    #[test]
    fn rectangles_of_a_cross() {
        let text = "\
.#.
###
.#.";
        let mask: Vec<bool> = text
            .lines()
            .flat_map(|line| line.chars().map(|c| c == '#'))
            .collect();
        let rect = |row0, row1, col0, col1| Rect {
            row0,
            row1,
            col0,
            col1,
        };
        assert_eq!(
            rectangles(3, 3, &mask),
            vec![rect(0, 1, 1, 2), rect(1, 2, 0, 3), rect(2, 3, 1, 2)]
        );
        let full = vec![true; 6];
        assert_eq!(rectangles(2, 3, &full), vec![rect(0, 2, 0, 3)]);
        assert_eq!(rectangles(2, 3, &[false; 6]), vec![]);
    }

    proptest! {
        /// On any map and rotation, every area polygon is a closed counter-clockwise ring and
        /// the areas hold every cell of the grid once.
        #[test]
        fn areas_tile_any_grid_counter_clockwise(
            (height, width, mask) in (1usize..7, 1usize..7).prop_flat_map(|(h, w)| {
                (Just(h), Just(w), proptest::collection::vec(any::<bool>(), h * w))
            }),
            rotation in -360.0..360.0f64,
        ) {
            let mut free = mask.clone();
            free[0] = true;
            let grid = Grid::from_mask(height, width, free).unwrap();
            let plan = plan_view(&[&[[0, 0]]]);
            let json = collection(&plan, &grid, Some(&geo(rotation))).unwrap();
            let mut cells = 0;
            for feature in features_of(&json) {
                if feature["geometry"]["type"] == "Polygon" {
                    let ring = feature["geometry"]["coordinates"][0].as_array().unwrap().clone();
                    prop_assert_eq!(&ring[0], &ring[4]);
                    prop_assert!(signed_area(&ring) > 0.0);
                    cells += feature["properties"]["cells"].as_u64().unwrap();
                } else {
                    prop_assert_eq!(&feature["geometry"]["type"], "Point");
                }
            }
            prop_assert_eq!(cells as usize, height * width);
        }

        #[test]
        fn rectangles_tile_the_mask_exactly(
            (height, width, mask) in (1usize..8, 1usize..8).prop_flat_map(|(h, w)| {
                (Just(h), Just(w), proptest::collection::vec(any::<bool>(), h * w))
            })
        ) {
            let mut count = vec![0u32; height * width];
            for rect in rectangles(height, width, &mask) {
                prop_assert!(rect.row0 < rect.row1 && rect.row1 <= height);
                prop_assert!(rect.col0 < rect.col1 && rect.col1 <= width);
                for row in rect.row0..rect.row1 {
                    for col in rect.col0..rect.col1 {
                        count[row * width + col] += 1;
                    }
                }
            }
            for (idx, &is_set) in mask.iter().enumerate() {
                prop_assert_eq!(count[idx], u32::from(is_set), "cell {}", idx);
            }
        }
    }
}
