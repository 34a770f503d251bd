//! Fields on the Earth: a survey area given as polygons (with holes and extra no-go zones)
//! and launch points, turned into what a planner needs: a [`Grid`], the [`GeoRef`] that places
//! it, and the UAVs' start cells ([`rasterise`]).
//!
//! The steps: check the rings (closed, in range, valid, not too many vertices), project them
//! into the geodesic plane about the field's centre ([`LocalFrame`]), turn the plane by the
//! grid's rotation (given, or the minimum-area rectangle's), lay cells over the bounding box,
//! decide which cells are free, snap the launch points to free cells, and drop the free cells
//! that no launch cell can reach.
//!
//! # Which cells are free
//!
//! With [`Rule::Centre`] (the default), a cell is free when its centre lies inside the field,
//! outside every no-go zone (holes of the field are no-go zones), and at least `margin_m`
//! from every edge of the field and of the no-go zones.
//! [`Rule::CellClear`] adds that no part of the cell lies in a no-go zone: a cell that a no-go
//! edge crosses is blocked even when its centre is outside the zone, so a UAV flying over
//! whole cells never enters one.
//!
//! Edges are straight in longitude and latitude, as RFC 7946 reads them: each is split into
//! pieces of at most [`DENSIFY_M`] before projection, so the plane follows the same line to
//! well under a millimetre.
//!
//! No I/O and no serde here; the JSON form is `wire`'s, and KML text is read by [`kml`].

pub mod kml;
mod raster;

use std::fmt;

use ::geo::{Coord, LineString, MinimumRotatedRect, MultiPoint, Point, Validation};

use crate::geo::{GeoRef, LatLon, LocalFrame, MAX_CELL_SIZE_M, MIN_CELL_SIZE_M, normalise_lon};
use crate::plan::mission::MAX_UAVS;
use crate::plan::{Cell, Grid};

/// The most positions a field may have, boundary and no-go zones together.
pub const MAX_VERTICES: usize = 10_000;
/// The largest field, as the diagonal of its bounding box in metres.
///
/// The geodesic plane stays within 2 mm per km of the ground up to 50 km from the centre;
/// beyond that a single grid is no longer one swarm's field.
pub const MAX_EXTENT_M: f64 = 100_000.0;
/// The longest piece of an edge after densifying, in metres.
pub const DENSIFY_M: f64 = 100.0;
/// The largest accepted margin, in metres.
pub const MAX_MARGIN_M: f64 = 1000.0;
/// A launch point outside the field by more than this, in metres, is more likely a slip
/// (latitude and longitude swapped, a wrong sign) than a pad beside the field.
pub const FAR_M: f64 = 10_000.0;
/// The dropped cells a report lists (it always gives their count).
pub const DROPPED_SAMPLE: usize = 20;
/// The largest latitude of a field's centre.
pub const MAX_LAT_DEG: f64 = 84.0;

/// A polygon on the Earth: its exterior ring and its holes, each a closed ring of positions
/// (first equals last).
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub exterior: Vec<LatLon>,
    pub holes: Vec<Vec<LatLon>>,
}

/// A field: the parcels of the survey area and the no-go zones (each zone one or more
/// polygons, as given).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shape {
    pub boundary: Vec<Polygon>,
    pub no_go: Vec<Vec<Polygon>>,
}

/// A polygon in the plane or in grid units: its rings, the exterior first, each closed.
type PlanePolygon = Vec<Vec<(f64, f64)>>;

/// How the grid is turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rotation {
    /// The azimuth of the grid's up, clockwise from north, in degrees.
    Fixed(f64),
    /// The angle of the field's minimum-area bounding rectangle.
    Auto,
}

/// Which cells are free; see the module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rule {
    #[default]
    Centre,
    CellClear,
}

/// How to lay the grid and fly it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    pub cell_size_m: f64,
    pub rotation: Rotation,
    pub margin_m: f64,
    pub rule: Rule,
    pub altitude_m: f64,
    pub speed_m_s: f64,
}

/// Where a ring sits in the request: the boundary or a no-go zone, the polygon in it, the
/// ring in the polygon (0 the exterior, then the holes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Part {
    pub layer: Layer,
    pub polygon: usize,
    pub ring: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layer {
    Boundary,
    NoGo(usize),
}

impl fmt::Display for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "polygon {}, ", self.polygon)?;
        if self.ring == 0 {
            write!(f, "exterior ring")
        } else {
            write!(f, "hole {} (ring {})", self.ring - 1, self.ring)
        }
    }
}

/// A setting of [`Settings`], by its JSON name.
pub type SettingName = &'static str;

/// Why a field cannot be planned, naming the part at fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    #[error("{name}: {problem}")]
    Setting { name: SettingName, problem: String },
    #[error("the field has no polygon")]
    Empty { layer: Layer },
    #[error("not a KML document: {problem}")]
    Kml { problem: String },
    #[error("the KML document has no Polygon (a field is a Polygon or a MultiGeometry of them)")]
    KmlNoPolygon,
    #[error(
        "{part}: a ring needs at least 4 positions (3 corners and the first again), got {count}"
    )]
    TooFewPositions { part: Part, count: usize },
    #[error(
        "{part} is not closed: its first position [{}, {}] differs from its last [{}, {}]",
        first.lon, first.lat, last.lon, last.lat
    )]
    NotClosed {
        part: Part,
        first: LatLon,
        last: LatLon,
    },
    #[error(
        "{part}, position {position}: [{lon}, {lat}] is out of range; a position is [longitude, \
         latitude] with longitude in [-180, 180] and latitude in [-90, 90]{hint}",
        hint = if lon.abs() <= 90.0 && lat.abs() <= 180.0 { " (are they swapped?)" } else { "" }
    )]
    OutOfRange {
        part: Part,
        position: usize,
        lon: f64,
        lat: f64,
    },
    #[error("{part}, position {position}: coordinates must be finite numbers")]
    NotFinite { part: Part, position: usize },
    #[error("polygon {polygon}: {problem}")]
    Invalid {
        layer: Layer,
        polygon: usize,
        problem: String,
    },
    #[error("the field has {count} positions; at most {max} are accepted", max = MAX_VERTICES)]
    TooManyVertices { count: usize },
    #[error(
        "the field is {extent_km:.1} km across; at most {max} km is accepted",
        max = MAX_EXTENT_M / 1000.0
    )]
    TooLarge { extent_km: f64 },
    #[error(
        "the field's centre is at latitude {lat:.3}; fields within {} degrees of a pole are not accepted",
        90.0 - MAX_LAT_DEG
    )]
    NearPole { lat: f64 },
    #[error(
        "the field ({area_m2:.1} m²) is smaller than one {cell_size_m} m cell; use a smaller cell_size_m"
    )]
    SmallerThanCell { area_m2: f64, cell_size_m: f64 },
    #[error(
        "at {cell_size_m} m cells the field's grid is {height} x {width} cells ({cells} cells); \
         at most {max_side} x {max_side} is accepted{suggestion}",
        suggestion = suggest(*suggested_cell_size_m)
    )]
    GridTooLarge {
        height: usize,
        width: usize,
        cells: usize,
        cell_size_m: f64,
        max_side: usize,
        suggested_cell_size_m: f64,
    },
    #[error(
        "no free cell is left: of the {cells} cells over the field, none has its centre inside the \
         field, outside every no-go zone and at least margin_m from their edges"
    )]
    NoFreeCell { cells: usize },
    #[error("{given} launch points for {uavs} UAVs; give one per UAV or fewer")]
    TooManyLaunchPoints { given: usize, uavs: usize },
    #[error("give at least one launch point (lat, lon) with a field")]
    NoLaunchPoint,
    #[error("[{lat}, {lon}] is not a latitude in [-90, 90] and a longitude in [-180, 180]")]
    LaunchOutOfRange { launch: usize, lat: f64, lon: f64 },
    #[error("{distance_m:.1} m outside the field; a launch point must lie inside it")]
    LaunchOutside { launch: usize, distance_m: f64 },
    #[error("{distance_km:.1} km from the field{hint}")]
    LaunchFar {
        launch: usize,
        distance_km: f64,
        hint: &'static str,
    },
    #[error(
        "inside no-go zone {zone}, {depth_m:.1} m from its edge; a launch point must lie outside every no-go zone"
    )]
    LaunchInNoGo {
        launch: usize,
        zone: String,
        depth_m: f64,
    },
    #[error("no free cell is left for the launch point")]
    LaunchNoCell { launch: usize },
}

fn suggest(cell_size_m: f64) -> String {
    if cell_size_m.is_finite() && cell_size_m <= MAX_CELL_SIZE_M {
        format!("; a cell_size_m of {cell_size_m} or more would fit")
    } else {
        String::new()
    }
}

/// The smallest cell size, rounded up to a tidy value, that shrinks `size_m` by `factor`.
pub fn suggested_cell_size(size_m: f64, factor: f64) -> f64 {
    let raw = size_m * factor;
    // One decimal below 10 m, whole metres above: what people type.
    if raw < 10.0 {
        (raw * 10.0).ceil() / 10.0
    } else {
        raw.ceil()
    }
}

/// A field on a grid: what [`rasterise`] returns.
#[derive(Clone, Debug)]
pub struct Rasterised {
    pub grid: Grid,
    pub geo: GeoRef,
    /// The start cell of every UAV: the launch points' cells, then the free cells nearest the
    /// last launch point.
    pub starts: Vec<Cell>,
    /// Free cells that no launch cell can reach, in row-major order; no longer free in `grid`.
    pub dropped: Vec<Cell>,
    /// The grid's rotation, given or chosen, in [0, 360).
    pub rotation_deg: f64,
}

/// Lays a grid over a field; see the module documentation.
///
/// `launch` gives the launch points (at least one when `n_uavs` is given: a plan needs
/// starts); `n_uavs`, when given, the number of UAVs that need a start.
///
/// # Errors
/// A [`FieldError`] naming the setting, ring, position or launch point at fault.
pub fn rasterise(
    shape: &Shape,
    settings: &Settings,
    launch: &[LatLon],
    n_uavs: Option<usize>,
) -> Result<Rasterised, FieldError> {
    check_settings(settings)?;
    if shape.boundary.is_empty() {
        return Err(FieldError::Empty {
            layer: Layer::Boundary,
        });
    }
    for (zone, polygons) in shape.no_go.iter().enumerate() {
        if polygons.is_empty() {
            return Err(FieldError::Empty {
                layer: Layer::NoGo(zone),
            });
        }
    }
    let count: usize = layers(shape)
        .flat_map(|(_, polygons)| polygons)
        .map(|polygon| polygon.exterior.len() + polygon.holes.iter().map(Vec::len).sum::<usize>())
        .sum();
    if count > MAX_VERTICES {
        return Err(FieldError::TooManyVertices { count });
    }
    if let Some(uavs) = n_uavs {
        if launch.is_empty() {
            return Err(FieldError::NoLaunchPoint);
        }
        if launch.len() > uavs {
            return Err(FieldError::TooManyLaunchPoints {
                given: launch.len(),
                uavs,
            });
        }
    }
    for (idx, point) in launch.iter().enumerate() {
        let ok = point.lat.is_finite()
            && point.lon.is_finite()
            && (-90.0..=90.0).contains(&point.lat)
            && (-180.0..=180.0).contains(&point.lon);
        if !ok {
            return Err(FieldError::LaunchOutOfRange {
                launch: idx,
                lat: point.lat,
                lon: point.lon,
            });
        }
    }
    for (layer, polygons) in layers(shape) {
        for (polygon_idx, polygon) in polygons.iter().enumerate() {
            check_polygon(layer, polygon_idx, polygon)?;
        }
    }

    // Unwrap longitudes about the first position, so a field across the antimeridian stays in
    // one piece; the plane is computed from geodesics, which do not mind.
    let reference_lon = shape.boundary[0].exterior[0].lon;
    let unwrap = |p: LatLon| LatLon {
        lat: p.lat,
        lon: reference_lon + normalise_lon(p.lon - reference_lon),
    };
    let (mut lat_min, mut lat_max, mut lon_min, mut lon_max) = (90.0f64, -90.0f64, 1e9f64, -1e9f64);
    for polygon in &shape.boundary {
        for p in polygon.exterior.iter().copied().map(unwrap) {
            lat_min = lat_min.min(p.lat);
            lat_max = lat_max.max(p.lat);
            lon_min = lon_min.min(p.lon);
            lon_max = lon_max.max(p.lon);
        }
    }
    let centre = LatLon {
        lat: 0.5 * (lat_min + lat_max),
        lon: normalise_lon(0.5 * (lon_min + lon_max)),
    };
    if centre.lat.abs() > MAX_LAT_DEG {
        return Err(FieldError::NearPole { lat: centre.lat });
    }
    let frame = LocalFrame::new(centre);
    let extent_m = crate::geo::distance_m(
        LatLon {
            lat: lat_min,
            lon: normalise_lon(lon_min),
        },
        LatLon {
            lat: lat_max,
            lon: normalise_lon(lon_max),
        },
    );
    if extent_m > MAX_EXTENT_M {
        return Err(FieldError::TooLarge {
            extent_km: extent_m / 1000.0,
        });
    }

    // Project every ring, densified, into the plane (east, north).
    let project = |ring: &[LatLon]| -> Vec<(f64, f64)> {
        let ring: Vec<LatLon> = ring.iter().copied().map(unwrap).collect();
        let mut out = Vec::with_capacity(ring.len());
        for pair in ring.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let pieces = (crate::geo::distance_m(a, b) / DENSIFY_M).ceil().max(1.0) as usize;
            for step in 0..pieces {
                let t = step as f64 / pieces as f64;
                let p = LatLon {
                    lat: a.lat + t * (b.lat - a.lat),
                    lon: a.lon + t * (b.lon - a.lon),
                };
                out.push(frame.forward(p));
            }
        }
        out.push(out[0]);
        out
    };
    let project_polygon = |polygon: &Polygon| -> Vec<Vec<(f64, f64)>> {
        std::iter::once(&polygon.exterior)
            .chain(&polygon.holes)
            .map(|ring| project(ring))
            .collect()
    };
    let boundary: Vec<PlanePolygon> = shape.boundary.iter().map(project_polygon).collect();
    let no_go: Vec<Vec<PlanePolygon>> = shape
        .no_go
        .iter()
        .map(|zone| zone.iter().map(project_polygon).collect())
        .collect();

    let area_m2: f64 = boundary.iter().map(|rings| polygon_area(rings)).sum();
    let cell_area = settings.cell_size_m * settings.cell_size_m;
    if area_m2 < cell_area {
        return Err(FieldError::SmallerThanCell {
            area_m2,
            cell_size_m: settings.cell_size_m,
        });
    }

    let rotation_deg = match settings.rotation {
        Rotation::Fixed(deg) => deg,
        Rotation::Auto => auto_rotation(&boundary),
    };
    let rotation_deg = {
        let deg = rotation_deg.rem_euclid(360.0);
        if deg >= 360.0 { 0.0 } else { deg }
    };
    let layout = raster::Layout::new(&boundary, settings.cell_size_m, rotation_deg)?;
    // From here on, the polygons are in grid units (one unit a cell side).
    let boundary: Vec<PlanePolygon> = boundary
        .iter()
        .map(|rings| layout.polygon_to_grid(rings))
        .collect();
    let no_go: Vec<Vec<PlanePolygon>> = no_go
        .iter()
        .map(|zone| {
            zone.iter()
                .map(|rings| layout.polygon_to_grid(rings))
                .collect()
        })
        .collect();
    let mut free = raster::free_mask(&layout, &boundary, &no_go, settings);
    if !free.iter().any(|&f| f) {
        return Err(FieldError::NoFreeCell {
            cells: layout.height * layout.width,
        });
    }

    // Launch points: each must lie in the field and outside every no-go zone.
    let mut launch_cells: Vec<Cell> = Vec::new();
    let mut launch_points: Vec<(f64, f64)> = Vec::new();
    for (idx, point) in launch.iter().enumerate() {
        let plane = frame.forward(unwrap(*point));
        let grid_point = layout.to_grid(plane);
        let in_parcel = boundary
            .iter()
            .any(|rings| raster::inside(rings, grid_point));
        if !in_parcel {
            let distance_m = boundary
                .iter()
                .map(|rings| raster::distance_to_rings(rings, grid_point))
                .fold(f64::INFINITY, f64::min)
                * settings.cell_size_m;
            if distance_m > FAR_M {
                return Err(FieldError::LaunchFar {
                    launch: idx,
                    distance_km: distance_m / 1000.0,
                    hint: far_hint(shape, &boundary, &layout, &frame, *point, unwrap),
                });
            }
            return Err(FieldError::LaunchOutside {
                launch: idx,
                distance_m,
            });
        }
        // The field's holes are no-go zones too.
        for (polygon_idx, rings) in boundary.iter().enumerate() {
            for (hole_idx, hole) in rings.iter().enumerate().skip(1) {
                if raster::inside(std::slice::from_ref(hole), grid_point) {
                    return Err(FieldError::LaunchInNoGo {
                        launch: idx,
                        zone: format!(
                            "field.boundary polygon {polygon_idx}, hole {}",
                            hole_idx - 1
                        ),
                        depth_m: raster::distance_to_rings(std::slice::from_ref(hole), grid_point)
                            * settings.cell_size_m,
                    });
                }
            }
        }
        for (zone_idx, zone) in no_go.iter().enumerate() {
            for rings in zone {
                if raster::inside(rings, grid_point) {
                    return Err(FieldError::LaunchInNoGo {
                        launch: idx,
                        zone: format!("no_go[{zone_idx}]"),
                        depth_m: raster::distance_to_rings(rings, grid_point)
                            * settings.cell_size_m,
                    });
                }
            }
        }
        let cell = raster::nearest_free(&layout, &free, grid_point, &launch_cells)
            .ok_or(FieldError::LaunchNoCell { launch: idx })?;
        launch_cells.push(cell);
        launch_points.push(grid_point);
    }

    // Cells no launch cell reaches are dropped: a plan could never cover them.
    let dropped = if launch_cells.is_empty() {
        Vec::new()
    } else {
        raster::drop_unreachable(&layout, &mut free, &launch_cells)
    };

    // The other UAVs start on the free cells nearest the last launch point.
    let mut starts = launch_cells;
    if let (Some(uavs), Some(&last)) = (n_uavs, launch_points.last()) {
        let n_free = free.iter().filter(|&&f| f).count();
        let wanted = uavs.min(MAX_UAVS).min(n_free);
        while starts.len() < wanted {
            match raster::nearest_free(&layout, &free, last, &starts) {
                Some(cell) => starts.push(cell),
                None => break,
            }
        }
    }

    let grid =
        Grid::from_mask(layout.height, layout.width, free).map_err(|_| FieldError::NoFreeCell {
            cells: layout.height * layout.width,
        })?;
    let origin = frame.inverse(layout.origin_east, layout.origin_north);
    let geo = GeoRef::new(
        origin,
        settings.cell_size_m,
        rotation_deg,
        settings.altitude_m,
        settings.speed_m_s,
    )
    .and_then(|geo| geo.with_centre(centre))
    .map_err(|err| FieldError::Setting {
        name: match err.field() {
            crate::geo::GeoField::Altitude => "altitude_m",
            crate::geo::GeoField::Speed => "speed_m_s",
            crate::geo::GeoField::CellSize => "cell_size_m",
            _ => "boundary",
        },
        problem: err.to_string(),
    })?;
    Ok(Rasterised {
        grid,
        geo,
        starts,
        dropped,
        rotation_deg,
    })
}

fn check_settings(settings: &Settings) -> Result<(), FieldError> {
    let bad = |name, problem: String| Err(FieldError::Setting { name, problem });
    let size = settings.cell_size_m;
    if !(size.is_finite() && (MIN_CELL_SIZE_M..=MAX_CELL_SIZE_M).contains(&size)) {
        return bad(
            "cell_size_m",
            format!("{size} is not between {MIN_CELL_SIZE_M} and {MAX_CELL_SIZE_M} metres"),
        );
    }
    let margin = settings.margin_m;
    if !(margin.is_finite() && (0.0..=MAX_MARGIN_M).contains(&margin)) {
        return bad(
            "margin_m",
            format!("{margin} is not between 0 and {MAX_MARGIN_M} metres"),
        );
    }
    if let Rotation::Fixed(deg) = settings.rotation
        && !deg.is_finite()
    {
        return bad(
            "rotation_deg",
            "must be a finite number of degrees or \"auto\"".to_owned(),
        );
    }
    Ok(())
}

/// The layers of a shape: the boundary, then each no-go zone.
fn layers(shape: &Shape) -> impl Iterator<Item = (Layer, &Vec<Polygon>)> {
    std::iter::once((Layer::Boundary, &shape.boundary)).chain(
        shape
            .no_go
            .iter()
            .enumerate()
            .map(|(zone, polygons)| (Layer::NoGo(zone), polygons)),
    )
}

fn check_polygon(layer: Layer, polygon_idx: usize, polygon: &Polygon) -> Result<(), FieldError> {
    for (ring_idx, ring) in std::iter::once(&polygon.exterior)
        .chain(&polygon.holes)
        .enumerate()
    {
        let part = Part {
            layer,
            polygon: polygon_idx,
            ring: ring_idx,
        };
        for (position, p) in ring.iter().enumerate() {
            if !p.lat.is_finite() || !p.lon.is_finite() {
                return Err(FieldError::NotFinite { part, position });
            }
            if !(-90.0..=90.0).contains(&p.lat) || !(-180.0..=180.0).contains(&p.lon) {
                return Err(FieldError::OutOfRange {
                    part,
                    position,
                    lon: p.lon,
                    lat: p.lat,
                });
            }
        }
        if ring.len() < 4 {
            return Err(FieldError::TooFewPositions {
                part,
                count: ring.len(),
            });
        }
        let (first, last) = (ring[0], ring[ring.len() - 1]);
        if first != last {
            return Err(FieldError::NotClosed { part, first, last });
        }
    }
    // Validity (self-intersections, holes outside the exterior, crossing rings) in unwrapped
    // longitude and latitude, where RFC 7946's edges are straight.
    let reference = polygon.exterior[0].lon;
    let ring = |ring: &Vec<LatLon>| {
        LineString::from(
            ring.iter()
                .map(|p| Coord {
                    x: reference + normalise_lon(p.lon - reference),
                    y: p.lat,
                })
                .collect::<Vec<_>>(),
        )
    };
    let geo_polygon = ::geo::Polygon::new(
        ring(&polygon.exterior),
        polygon.holes.iter().map(ring).collect(),
    );
    if let Err(problem) = geo_polygon.check_validation() {
        return Err(FieldError::Invalid {
            layer,
            polygon: polygon_idx,
            problem: problem.to_string(),
        });
    }
    Ok(())
}

/// The area of a polygon in the plane: the exterior's less the holes'.
fn polygon_area(rings: &[Vec<(f64, f64)>]) -> f64 {
    let ring_area = |ring: &Vec<(f64, f64)>| {
        0.5 * ring
            .windows(2)
            .map(|w| w[0].0 * w[1].1 - w[1].0 * w[0].1)
            .sum::<f64>()
            .abs()
    };
    let exterior = ring_area(&rings[0]);
    let holes: f64 = rings[1..].iter().map(ring_area).sum();
    (exterior - holes).max(0.0)
}

/// The rotation whose grid axes follow the minimum-area rectangle around the field, in
/// [0, 90) degrees.
fn auto_rotation(boundary: &[PlanePolygon]) -> f64 {
    let points: MultiPoint<f64> = boundary
        .iter()
        .flat_map(|rings| rings[0].iter())
        .map(|&(east, north)| Point::new(east, north))
        .collect();
    let Some(rect) = points.minimum_rotated_rect() else {
        return 0.0;
    };
    let corners: Vec<Coord<f64>> = rect.exterior().coords().copied().collect();
    if corners.len() < 2 {
        return 0.0;
    }
    let (dx, dy) = (corners[1].x - corners[0].x, corners[1].y - corners[0].y);
    // The grid's columns run along (cos θ, −sin θ) in (east, north).
    let deg = (-dy).atan2(dx).to_degrees().rem_euclid(90.0);
    // Snap round-off to whole thousandths so a square field gives 0, not 89.9999.
    let deg = (deg * 1000.0).round() / 1000.0;
    if deg >= 90.0 { 0.0 } else { deg }
}

/// Why a launch point may be far from the field: the likely slip, in words.
fn far_hint(
    shape: &Shape,
    boundary: &[PlanePolygon],
    layout: &raster::Layout,
    frame: &LocalFrame,
    point: LatLon,
    unwrap: impl Fn(LatLon) -> LatLon,
) -> &'static str {
    let swapped = LatLon {
        lat: point.lon,
        lon: point.lat,
    };
    if swapped.lat.abs() <= 90.0 {
        let grid_point = layout.to_grid(frame.forward(unwrap(swapped)));
        let near = boundary.iter().any(|rings| {
            raster::inside(rings, grid_point)
                || raster::distance_to_rings(rings, grid_point) * layout.cell_size_m < FAR_M
        });
        if near {
            return "; its lat and lon look swapped";
        }
    }
    // The field's positions read as [lat, lon] would land near the point.
    let first = shape.boundary[0].exterior[0];
    if first.lon.abs() <= 90.0 {
        let field_swapped = LatLon {
            lat: first.lon,
            lon: first.lat,
        };
        if crate::geo::distance_m(field_swapped, point) < MAX_EXTENT_M {
            return "; the field's positions look like [latitude, longitude], but GeoJSON and KML positions are [longitude, latitude]";
        }
    }
    "; a launch point must lie inside the field"
}

#[cfg(test)]
mod tests;
