//! The plan as an RFC 7946 GeoJSON FeatureCollection, for maps and dashboards.
//!
//! Features, in drawing order (areas below, paths on top):
//! - the grid's areas as Polygons, one Feature per rectangle of like cells (`kind` is
//!   `"covered"` for visited free cells, `"unvisited"` for free cells no UAV visits, `"obstacle"`);
//!   neighbouring rectangles share edges, which is valid for separate Features, whereas one
//!   MultiPolygon of them would not be;
//! - one Feature per UAV: a LineString through the centres of its route's waypoints (start,
//!   turns, waits, end), or a Point when it never moves.
//!
//! Positions are `[longitude, latitude]` (§3.1.1), rounded to 1e-7°; exterior rings run
//! counter-clockwise (§3.1.6). The flight altitude is above home, not the ellipsoid, so it is
//! a property and not a third coordinate. `stroke`/`fill` properties follow the simplestyle
//! convention that geojson.io and many viewers draw.

use serde::Serialize;

use super::{ExportError, UavCells, length_cells, require_geo, round_deg, route, uav_colour};
use crate::geo::{GeoRef, LatLon};
use crate::plan::{Cell, Grid};
use crate::wire::{CellView, PlanView, cell_view};

/// A `[lon, lat]` position.
type Position = [f64; 2];

#[derive(Debug, Serialize)]
struct FeatureCollection {
    #[serde(rename = "type")]
    kind: &'static str,
    /// `[west, south, east, north]` of the grid.
    bbox: [f64; 4],
    features: Vec<Feature>,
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
    Area(AreaProperties),
}

#[derive(Debug, Serialize)]
struct UavProperties {
    uav: usize,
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
    /// Above home.
    altitude_m: f64,
    speed_m_s: f64,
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
pub fn feature_collection(
    plan: &PlanView,
    grid: &Grid,
    geo: Option<&GeoRef>,
) -> Result<String, ExportError> {
    let geo = require_geo(geo)?;
    let paths = super::uav_paths(plan, grid)?;
    let mut features = area_features(grid, &paths, geo);
    features.extend(paths.iter().map(|path| uav_feature(path, geo)));
    let collection = FeatureCollection {
        kind: "FeatureCollection",
        bbox: bbox(grid, geo),
        features,
    };
    Ok(serde_json::to_string_pretty(&collection).expect("GeoJSON values serialize"))
}

fn position(point: LatLon) -> Position {
    [round_deg(point.lon), round_deg(point.lat)]
}

fn uav_feature(path: &UavCells, geo: &GeoRef) -> Feature {
    let waypoints = route(&path.cells);
    let mut coordinates: Vec<Position> = waypoints
        .iter()
        .map(|waypoint| position(geo.cell_centre(waypoint.cell)))
        .collect();
    let geometry = if coordinates.len() == 1 {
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
    Feature {
        kind: "Feature",
        id: format!("uav-{}", path.uav),
        geometry,
        properties: Properties::Uav(UavProperties {
            uav: path.uav,
            start: cell_view(path.cells[0]),
            epochs,
            cells: distinct.len(),
            waypoints: waypoints.len(),
            length_m: length_cells(&path.cells) * geo.cell_size_m(),
            duration_s: epochs as f64 * geo.epoch_s(),
            altitude_m: geo.altitude_m(),
            speed_m_s: geo.speed_m_s(),
            stroke: uav_colour(path.uav),
            stroke_width: 3,
        }),
    }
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
        let features = features_of(&feature_collection(&plan, &grid, Some(&geo)).unwrap());
        let uavs: Vec<&Value> = features
            .iter()
            .filter(|f| f["properties"].get("uav").is_some())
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
        // UAV 1 never moves: a Point.
        assert_eq!(uavs[1]["geometry"]["type"], "Point");
        assert_eq!(uavs[1]["properties"]["length_m"], 0.0);
    }

    #[test]
    fn areas_are_ccw_rectangles_that_tile_the_grid() {
        let (grid, plan) = fixture();
        for rotation in [0.0, 37.0, 90.0, 180.0, 270.0, 333.0] {
            let geo = geo(rotation);
            let features = features_of(&feature_collection(&plan, &grid, Some(&geo)).unwrap());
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
            serde_json::from_str(&feature_collection(&plan, &grid, Some(&geo(30.0))).unwrap())
                .unwrap();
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
        assert_eq!(
            feature_collection(&plan, &grid, None),
            Err(ExportError::GeoMissing)
        );
    }

    #[test]
    fn rejects_a_plan_that_does_not_fit_the_grid() {
        let (grid, _) = fixture();
        let plan = plan_view(&[&[[0, 0], [0, 4]]]);
        assert!(matches!(
            feature_collection(&plan, &grid, Some(&geo(0.0))),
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
            let json = feature_collection(&plan, &grid, Some(&geo(rotation))).unwrap();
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
