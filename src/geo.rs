//! Georeferencing a cell grid: where cell `[row, col]` lies on Earth (WGS 84 latitude and
//! longitude), from a validated [`GeoRef`].
//!
//! No I/O and no serde here; the JSON form is `wire::GeoView`.
//!
//! # The grid on Earth
//!
//! The origin is the outer north-west corner of cell `[0, 0]`.
//! Before rotation, rows run south and columns run east, each cell `cell_size_m` wide.
//! `rotation_deg` turns the whole grid clockwise about the origin: it is the azimuth (from true
//! north, clockwise) of the grid's "up" direction, the direction of decreasing rows.
//!
//! # The formula
//!
//! A grid point `(row, col)`, in cells from the origin corner (a cell centre is
//! `(row + 0.5, col + 0.5)`), goes to local metres with `u` along the columns and `v` against
//! the rows, then rotates into north and east by `θ = rotation_deg`:
//!
//! ```text
//! u = col·s                  v = −row·s
//! N = v·cosθ − u·sinθ        E = v·sinθ + u·cosθ
//! ```
//!
//! North and east metres become degrees with the WGS 84 radii of curvature at the origin
//! latitude `φ0` (a = 6 378 137 m, f = 1/298.257223563, e² = f(2 − f)):
//!
//! ```text
//! M  = a(1 − e²) / (1 − e² sin²φ0)^{3/2}     meridian radius
//! Nr = a / √(1 − e² sin²φ0)                   prime-vertical radius
//! lat = φ0 + N / M        lon = λ0 + E / (Nr·cosφ0)        (radians)
//! ```
//!
//! # Its error
//!
//! This is a local tangent-plane (equirectangular) approximation: it holds the radii fixed at
//! the origin, so its error grows with the square of the distance `d` from the origin and with
//! the latitude, as `1.15·d²·tanφ0 / (2R)` (R ≈ 6371 km) in the worst direction.
//! Measured against the exact geodesic (GeographicLib's direct problem, worst bearing), it is
//! 0.09 m at 1 km and 0.36 m at 2 km at 45°, 0.62 m at 2 km at 60°, 0.98 m at 2 km at 70°,
//! and 2 to 6 m at 5 km; it vanishes at the equator.
//! So it is well under a metre over fields up to about 2 km from the origin below 60°, which is
//! the scale of a swarm coverage mission; beyond about 5 km, or near the poles, it is not.
//! [`GeoRef::check_extent`] therefore refuses a grid whose far corner the estimate puts more
//! than a tenth of a cell off, pointing at the geodesic frame below, and every grid that
//! reaches past 85° of latitude.
//! The tests in this module check these figures against GeographicLib.
//! [`GeoRef::error_estimate_m`] gives the estimate for a distance.
//!
//! # The geodesic frame
//!
//! A grid derived from a field ([`crate::field`]) is placed with [`GeoRef::with_centre`]
//! instead: its local metres are the plane of an azimuthal equidistant projection about the
//! field's centre, computed on the WGS 84 ellipsoid with GeographicLib's geodesics
//! ([`LocalFrame`]).
//! Distances and azimuths from the centre are exact there, and every other distance in the
//! plane differs from the ground by about a relative `s²/(6R²)` at `s` from the centre
//! (under 1 mm per km within 20 km).
//! Measured against GeographicLib's inverse problem at 60° N over a 28 km square (40 km
//! corner to corner), the worst distance between two points differs by 2.3 cm, far below the
//! smallest cell (10 cm); the field tests assert under 5 cm.
//!
//! A grid in the frame may reach [`MAX_FRAME_DISTANCE_M`] from its centre.
//!
//! Longitudes are normalised into [-180, 180); a grid that straddles the antimeridian keeps
//! its cells in range and its GeoJSON bbox runs west to east across it (west > east, RFC 7946
//! §5.2), but its lines are not split (RFC 7946 §3.1.9 would ask for that).

use std::fmt;
use std::sync::LazyLock;

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};

use crate::plan::Cell;

/// The WGS 84 ellipsoid's geodesics, set up once.
static WGS84: LazyLock<Geodesic> = LazyLock::new(Geodesic::wgs84);

/// A local metric plane about a centre: the azimuthal equidistant projection on the WGS 84
/// ellipsoid, exact along every geodesic from the centre (see the module documentation for
/// the error elsewhere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    centre: LatLon,
}

impl LocalFrame {
    /// The plane about `centre` (a valid latitude and longitude).
    pub fn new(centre: LatLon) -> LocalFrame {
        LocalFrame { centre }
    }

    pub fn centre(&self) -> LatLon {
        self.centre
    }

    /// The east and north metres of `position` in the plane.
    pub fn forward(&self, position: LatLon) -> (f64, f64) {
        let (distance, azimuth, _, _): (f64, f64, f64, f64) =
            WGS84.inverse(self.centre.lat, self.centre.lon, position.lat, position.lon);
        let (sin, cos) = azimuth.to_radians().sin_cos();
        (distance * sin, distance * cos)
    }

    /// The position of the point `east`, `north` metres from the centre in the plane.
    pub fn inverse(&self, east: f64, north: f64) -> LatLon {
        let distance = east.hypot(north);
        if distance == 0.0 {
            return self.centre;
        }
        let azimuth = east.atan2(north).to_degrees();
        let (lat, lon) = WGS84.direct(self.centre.lat, self.centre.lon, azimuth, distance);
        LatLon {
            lat,
            lon: normalise_lon(lon),
        }
    }
}

/// The geodesic distance between two positions, in metres.
pub fn distance_m(from: LatLon, to: LatLon) -> f64 {
    WGS84.inverse(from.lat, from.lon, to.lat, to.lon)
}

/// WGS 84 semi-major axis, in metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS 84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// The largest accepted distance of the origin from the equator, in degrees.
///
/// Within 5° of a pole `cos φ0` is so small that the east-west scale, and so the
/// approximation's error, blow up; and a grid over a pole has no sensible "north".
pub const MAX_ORIGIN_LAT_DEG: f64 = 85.0;
/// The smallest accepted cell side, in metres.
///
/// Below 10 cm a cell is no UAV's footprint, and exports round positions to 1e-7° (about
/// 1 cm), which would squash such cells.
pub const MIN_CELL_SIZE_M: f64 = 0.1;
/// The largest accepted cell side, in metres.
///
/// A UAV's sensor footprint, which is what a cell stands for, is metres to tens of metres;
/// 1 km cells would put even small grids far outside the approximation's sub-metre range.
pub const MAX_CELL_SIZE_M: f64 = 1000.0;
/// The largest accepted flight altitude above home, in metres.
///
/// Small-UAV rules cap flight at about 120 m above ground in most jurisdictions; 500 m leaves
/// room for special permits while catching unit slips (feet, centimetres).
pub const MAX_ALTITUDE_M: f64 = 500.0;
/// The largest accepted ground speed, in metres per second (180 km/h).
pub const MAX_SPEED_M_S: f64 = 50.0;

/// A WGS 84 position in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatLon {
    pub lat: f64,
    pub lon: f64,
}

/// A field of the georeference, named as in the mission JSON.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GeoField {
    OriginLat,
    OriginLon,
    CellSize,
    Rotation,
    Altitude,
    Speed,
}

impl GeoField {
    /// The field as a JSON Pointer into a mission request, e.g. `/geo/origin/lat`
    /// (for RFC 9457 `errors[].pointer`).
    pub fn pointer(self) -> &'static str {
        match self {
            GeoField::OriginLat => "/geo/origin/lat",
            GeoField::OriginLon => "/geo/origin/lon",
            GeoField::CellSize => "/geo/cell_size_m",
            GeoField::Rotation => "/geo/rotation_deg",
            GeoField::Altitude => "/geo/altitude_m",
            GeoField::Speed => "/geo/speed_m_s",
        }
    }
}

impl fmt::Display for GeoField {
    /// The dotted JSON path, e.g. `geo.origin.lat`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = &self.pointer()[1..];
        f.write_str(&path.replace('/', "."))
    }
}

/// An invalid georeference: which field, and what is wrong with it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeoError {
    #[error("{field} must be a finite number")]
    NotFinite { field: GeoField },
    #[error("{field} is {value}; it must be {expected}")]
    OutOfRange {
        field: GeoField,
        value: f64,
        /// The accepted range, in words.
        expected: &'static str,
    },
}

impl GeoError {
    /// The field at fault.
    pub fn field(&self) -> GeoField {
        match self {
            GeoError::NotFinite { field } | GeoError::OutOfRange { field, .. } => *field,
        }
    }
}

/// Where a grid lies on Earth and how it is flown: a validated georeference.
///
/// Invariants (checked by [`GeoRef::new`]): every value is finite;
/// `|origin.lat| <= MAX_ORIGIN_LAT_DEG`; `origin.lon` in [-180, 180];
/// `MIN_CELL_SIZE_M <= cell_size_m <= MAX_CELL_SIZE_M`; `rotation_deg` in [0, 360);
/// `0 < altitude_m <= MAX_ALTITUDE_M`; `0 < speed_m_s <= MAX_SPEED_M_S`.
#[derive(Clone, Debug, PartialEq)]
pub struct GeoRef {
    origin: LatLon,
    cell_size_m: f64,
    rotation_deg: f64,
    altitude_m: f64,
    speed_m_s: f64,
    /// Metres per radian of latitude at the origin (M).
    meridian_radius_m: f64,
    /// Metres per radian of longitude at the origin (Nr·cosφ0).
    parallel_radius_m: f64,
    /// sin and cos of the rotation, computed once.
    rotation_sin: f64,
    rotation_cos: f64,
    /// The geodesic frame, when the grid is placed with [`GeoRef::with_centre`], and the
    /// origin's east and north metres in it.
    frame: Option<(LocalFrame, f64, f64)>,
}

impl GeoRef {
    /// Validates a georeference.
    ///
    /// - `origin`: the outer north-west corner of cell `[0, 0]`; latitude in [-90, 90] and at
    ///   most [`MAX_ORIGIN_LAT_DEG`] from the equator, longitude in [-180, 180].
    /// - `cell_size_m`: the side of a cell, in [[`MIN_CELL_SIZE_M`], [`MAX_CELL_SIZE_M`]].
    /// - `rotation_deg`: clockwise from true north, any finite value, normalised into [0, 360).
    /// - `altitude_m`: flight altitude above home (the ground at the take-off point), in
    ///   (0, [`MAX_ALTITUDE_M`]].
    /// - `speed_m_s`: ground speed, in (0, [`MAX_SPEED_M_S`]].
    ///
    /// # Errors
    /// A [`GeoError`] naming the first field at fault, in the order above.
    pub fn new(
        origin: LatLon,
        cell_size_m: f64,
        rotation_deg: f64,
        altitude_m: f64,
        speed_m_s: f64,
    ) -> Result<GeoRef, GeoError> {
        let finite = |field, value: f64| {
            if value.is_finite() {
                Ok(value)
            } else {
                Err(GeoError::NotFinite { field })
            }
        };
        let out = |field, value, expected| GeoError::OutOfRange {
            field,
            value,
            expected,
        };
        let lat = finite(GeoField::OriginLat, origin.lat)?;
        if !(-90.0..=90.0).contains(&lat) {
            return Err(out(GeoField::OriginLat, lat, "a latitude in [-90, 90]"));
        }
        if lat.abs() > MAX_ORIGIN_LAT_DEG {
            return Err(out(
                GeoField::OriginLat,
                lat,
                "within [-85, 85]: near the poles the tangent-plane conversion breaks down",
            ));
        }
        let lon = finite(GeoField::OriginLon, origin.lon)?;
        if !(-180.0..=180.0).contains(&lon) {
            return Err(out(GeoField::OriginLon, lon, "a longitude in [-180, 180]"));
        }
        let cell_size_m = finite(GeoField::CellSize, cell_size_m)?;
        if !(MIN_CELL_SIZE_M..=MAX_CELL_SIZE_M).contains(&cell_size_m) {
            return Err(out(
                GeoField::CellSize,
                cell_size_m,
                "between 0.1 and 1000 metres",
            ));
        }
        let rotation_deg = finite(GeoField::Rotation, rotation_deg)?;
        let altitude_m = finite(GeoField::Altitude, altitude_m)?;
        if !(altitude_m > 0.0 && altitude_m <= MAX_ALTITUDE_M) {
            return Err(out(
                GeoField::Altitude,
                altitude_m,
                "more than 0 and at most 500 metres above home",
            ));
        }
        let speed_m_s = finite(GeoField::Speed, speed_m_s)?;
        if !(speed_m_s > 0.0 && speed_m_s <= MAX_SPEED_M_S) {
            return Err(out(
                GeoField::Speed,
                speed_m_s,
                "more than 0 and at most 50 metres per second",
            ));
        }

        // rem_euclid can round a tiny negative angle up to exactly 360.0.
        let mut rotation_deg = rotation_deg.rem_euclid(360.0);
        if rotation_deg >= 360.0 {
            rotation_deg = 0.0;
        }
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let sin_lat = lat.to_radians().sin();
        let w2 = 1.0 - e2 * sin_lat * sin_lat;
        let meridian_radius_m = WGS84_A * (1.0 - e2) / (w2 * w2.sqrt());
        let prime_vertical_radius_m = WGS84_A / w2.sqrt();
        let parallel_radius_m = prime_vertical_radius_m * lat.to_radians().cos();
        let (rotation_sin, rotation_cos) = rotation_deg.to_radians().sin_cos();
        Ok(GeoRef {
            origin: LatLon { lat, lon },
            cell_size_m,
            rotation_deg,
            altitude_m,
            speed_m_s,
            meridian_radius_m,
            parallel_radius_m,
            rotation_sin,
            rotation_cos,
            frame: None,
        })
    }

    /// The same grid placed in the geodesic frame about `centre` (see the module
    /// documentation) rather than the tangent plane at the origin.
    ///
    /// # Errors
    /// [`GeoError::OutOfRange`] for a centre that is not a latitude in [-90, 90] and a
    /// longitude in [-180, 180] (named as the origin's fields), or [`GeoError::NotFinite`].
    pub fn with_centre(mut self, centre: LatLon) -> Result<GeoRef, GeoError> {
        if !centre.lat.is_finite() {
            return Err(GeoError::NotFinite {
                field: GeoField::OriginLat,
            });
        }
        if !centre.lon.is_finite() {
            return Err(GeoError::NotFinite {
                field: GeoField::OriginLon,
            });
        }
        if !(-90.0..=90.0).contains(&centre.lat) {
            return Err(GeoError::OutOfRange {
                field: GeoField::OriginLat,
                value: centre.lat,
                expected: "a centre latitude in [-90, 90]",
            });
        }
        if !(-180.0..=180.0).contains(&centre.lon) {
            return Err(GeoError::OutOfRange {
                field: GeoField::OriginLon,
                value: centre.lon,
                expected: "a centre longitude in [-180, 180]",
            });
        }
        let frame = LocalFrame::new(centre);
        let (east, north) = frame.forward(self.origin);
        self.frame = Some((frame, east, north));
        Ok(self)
    }

    /// The centre of the geodesic frame, when the grid is placed in one.
    pub fn centre(&self) -> Option<LatLon> {
        self.frame.map(|(frame, _, _)| frame.centre())
    }

    pub fn origin(&self) -> LatLon {
        self.origin
    }

    pub fn cell_size_m(&self) -> f64 {
        self.cell_size_m
    }

    /// The rotation, normalised into [0, 360).
    pub fn rotation_deg(&self) -> f64 {
        self.rotation_deg
    }

    pub fn altitude_m(&self) -> f64 {
        self.altitude_m
    }

    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// The duration of one epoch when flown, in seconds: one cell at `speed_m_s`.
    ///
    /// In the plan every UAV moves at most one cell per epoch, so flying each cell in this time
    /// keeps the swarm in the plan's lockstep.
    pub fn epoch_s(&self) -> f64 {
        self.cell_size_m / self.speed_m_s
    }

    /// The local north and east offsets, in metres from the origin, of a grid point given in
    /// cells from the origin corner (fractions allowed; `(0, 0)` is the origin).
    pub fn local_m(&self, row: f64, col: f64) -> (f64, f64) {
        let u = col * self.cell_size_m;
        let v = -row * self.cell_size_m;
        let north = v * self.rotation_cos - u * self.rotation_sin;
        let east = v * self.rotation_sin + u * self.rotation_cos;
        (north, east)
    }

    /// The position of a grid point given in cells from the origin corner
    /// (see the module documentation for the formula).
    pub fn point(&self, row: f64, col: f64) -> LatLon {
        let (north, east) = self.local_m(row, col);
        if let Some((frame, origin_east, origin_north)) = &self.frame {
            return frame.inverse(origin_east + east, origin_north + north);
        }
        let lat = self.origin.lat + (north / self.meridian_radius_m).to_degrees();
        let lon = self.origin.lon + (east / self.parallel_radius_m).to_degrees();
        LatLon {
            lat,
            lon: normalise_lon(lon),
        }
    }

    /// The position of the centre of `cell`.
    pub fn cell_centre(&self, cell: Cell) -> LatLon {
        self.point(cell.row as f64 + 0.5, cell.col as f64 + 0.5)
    }

    /// The position of the north-west corner of `cell` before rotation, i.e. grid point
    /// `(row, col)`; corner `(height, width)` is the grid's far corner.
    pub fn corner(&self, row: usize, col: usize) -> LatLon {
        self.point(row as f64, col as f64)
    }

    /// The inverse of [`GeoRef::point`]: the grid point `(row, col)`, in cells from the origin
    /// corner, of a position. Exact up to rounding (it inverts the same linear map).
    pub fn grid_point(&self, position: LatLon) -> (f64, f64) {
        let (north, east) = match &self.frame {
            Some((frame, origin_east, origin_north)) => {
                let (east, north) = frame.forward(position);
                (north - origin_north, east - origin_east)
            }
            None => (
                (position.lat - self.origin.lat).to_radians() * self.meridian_radius_m,
                normalise_lon(position.lon - self.origin.lon).to_radians() * self.parallel_radius_m,
            ),
        };
        // The rotation is orthonormal: its inverse is its transpose.
        let v = north * self.rotation_cos + east * self.rotation_sin;
        let u = -north * self.rotation_sin + east * self.rotation_cos;
        (-v / self.cell_size_m, u / self.cell_size_m)
    }

    /// The estimated worst-case error, in metres, of the conversion at `distance_m` from the
    /// origin, over all bearings.
    ///
    /// The leading term is `1.15·d²·tanφ0 / (2R)`: a straight line east curves away from the
    /// parallel by `d²·tanφ0 / (2R)`, and the worst bearing (not due east) mixes in the change
    /// of the east-west scale with latitude, which GeographicLib puts at a steady factor of
    /// 1.1455. The `d³/R²` term covers the equator, where the leading term vanishes.
    /// R is the mean of the two radii of curvature at the origin.
    pub fn error_estimate_m(&self, distance_m: f64) -> f64 {
        let lat = self.origin.lat.to_radians();
        let radius = 0.5 * (self.meridian_radius_m + self.parallel_radius_m / lat.cos());
        let d2 = distance_m * distance_m;
        1.15 * d2 * lat.tan().abs() / (2.0 * radius) + d2 * distance_m / (radius * radius)
    }
}

/// The largest error the tangent-plane conversion may make anywhere on a grid, as a part of
/// its cell: a waypoint stays within a tenth of a cell of its cell's centre.
pub const MAX_TANGENT_ERROR_CELLS: f64 = 0.1;

/// The farthest a grid corner may lie from the centre of its geodesic frame (the extent a
/// field may have, too).
pub const MAX_FRAME_DISTANCE_M: f64 = 100_000.0;

/// A grid that reaches where its conversion to the Earth is not accurate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExtentError {
    #[error(
        "the grid's far corner lies {distance_km:.1} km from geo.origin, where the tangent-plane \
         conversion is off by up to {error_m:.2} m, more than a tenth of a cell ({limit_m:.2} m); \
         give geo.projection_centre (a point near the grid's middle) to place it in a geodesic \
         frame, or use smaller cells or a smaller map"
    )]
    TangentPlane {
        distance_km: f64,
        error_m: f64,
        limit_m: f64,
    },
    #[error(
        "the grid's corner lies {distance_km:.1} km from geo.projection_centre; at most {max_km} \
         km is accepted"
    )]
    Frame { distance_km: f64, max_km: f64 },
    #[error(
        "the grid reaches latitude {lat:.4}, beyond ±{MAX_ORIGIN_LAT_DEG}°: a grid near the \
         poles cannot be flown as a cell grid"
    )]
    Pole { lat: f64 },
}

impl GeoRef {
    /// Checks that a grid of `height` x `width` cells stays where this georeference is
    /// accurate: every corner within ±[`MAX_ORIGIN_LAT_DEG`] of latitude, and the
    /// conversion's error under [`MAX_TANGENT_ERROR_CELLS`] of a cell (the tangent plane) or
    /// every corner within [`MAX_FRAME_DISTANCE_M`] of the frame's centre (a geodesic
    /// frame). Longitudes need no check: they are normalised, across the antimeridian too.
    ///
    /// # Errors
    /// The [`ExtentError`] of the first bound the grid breaks.
    pub fn check_extent(&self, height: usize, width: usize) -> Result<(), ExtentError> {
        let corners = [(0, 0), (0, width), (height, 0), (height, width)];
        let local = corners.map(|(row, col)| self.local_m(row as f64, col as f64));
        match &self.frame {
            None => {
                let distance_m = local
                    .iter()
                    .map(|(north, east)| north.hypot(*east))
                    .fold(0.0, f64::max);
                let error_m = self.error_estimate_m(distance_m);
                let limit_m = MAX_TANGENT_ERROR_CELLS * self.cell_size_m;
                if error_m > limit_m {
                    return Err(ExtentError::TangentPlane {
                        distance_km: distance_m / 1000.0,
                        error_m,
                        limit_m,
                    });
                }
            }
            Some((_, origin_east, origin_north)) => {
                let distance_m = local
                    .iter()
                    .map(|(north, east)| (origin_north + north).hypot(origin_east + east))
                    .fold(0.0, f64::max);
                if distance_m > MAX_FRAME_DISTANCE_M {
                    return Err(ExtentError::Frame {
                        distance_km: distance_m / 1000.0,
                        max_km: MAX_FRAME_DISTANCE_M / 1000.0,
                    });
                }
            }
        }
        for (row, col) in corners {
            let lat = self.corner(row, col).lat;
            if lat.is_nan() || lat.abs() > MAX_ORIGIN_LAT_DEG {
                return Err(ExtentError::Pole { lat });
            }
        }
        Ok(())
    }
}

/// Brings a longitude into [-180, 180).
pub fn normalise_lon(lon: f64) -> f64 {
    if (-180.0..180.0).contains(&lon) {
        lon
    } else {
        let wrapped = (lon + 180.0).rem_euclid(360.0) - 180.0;
        if wrapped >= 180.0 {
            wrapped - 360.0
        } else {
            wrapped
        }
    }
}

#[cfg(test)]
mod tests;
