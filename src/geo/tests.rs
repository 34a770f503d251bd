use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use proptest::prelude::*;

use super::*;

fn geo(lat: f64, lon: f64, cell_size_m: f64, rotation_deg: f64) -> GeoRef {
    GeoRef::new(LatLon { lat, lon }, cell_size_m, rotation_deg, 30.0, 5.0).unwrap()
}

/// Asserts that grid point `(row, col)` converts to `(lat, lon)` within `tolerance_deg`.
#[track_caller]
fn check(geo: &GeoRef, row: f64, col: f64, lat: f64, lon: f64, tolerance_deg: f64) {
    let got = geo.point(row, col);
    assert!(
        (got.lat - lat).abs() <= tolerance_deg && (got.lon - lon).abs() <= tolerance_deg,
        "point ({row}, {col}) is {got:?}, expected ({lat}, {lon})"
    );
}

/// The distance in metres between the formula's point and GeographicLib's exact point
/// `distance_m` away from the origin at `bearing_deg`.
fn error_m(lat0: f64, bearing_deg: f64, distance_m: f64) -> f64 {
    let geo = geo(lat0, 10.0, 1.0, 0.0);
    let (sin, cos) = bearing_deg.to_radians().sin_cos();
    // With 1 m cells and no rotation, row = −north and col = east.
    let ours = geo.point(-distance_m * cos, distance_m * sin);
    let wgs84 = Geodesic::wgs84();
    let (lat, lon): (f64, f64) = wgs84.direct(lat0, 10.0, bearing_deg, distance_m);
    wgs84.inverse(ours.lat, ours.lon, lat, lon)
}

/// The worst error over 24 bearings.
fn worst_error_m(lat0: f64, distance_m: f64) -> f64 {
    (0..24)
        .map(|step| error_m(lat0, f64::from(step) * 15.0, distance_m))
        .fold(0.0, f64::max)
}

#[test]
fn hand_computed_points_at_the_equator() {
    // At the equator M = a(1 − e²) = 6 335 439.327 m and Nr·cosφ0 = a, so 1 km is
    // 1000/a rad of longitude and 1000/M rad of latitude.
    let equator = geo(0.0, 0.0, 1000.0, 0.0);
    check(&equator, 0.0, 0.0, 0.0, 0.0, 1e-12);
    check(&equator, 0.0, 1.0, 0.0, 0.008_983_152_841_195_215, 1e-12);
    check(&equator, 1.0, 0.0, -0.009_043_694_770_503_822, 0.0, 1e-12);
    check(
        &equator,
        0.5,
        0.5,
        -0.009_043_694_770_503_822 / 2.0,
        0.008_983_152_841_195_215 / 2.0,
        1e-12,
    );
}

#[test]
fn hand_computed_points_at_45_degrees() {
    // M = a(1 − e²)/w³, Nr = a/w with w² = 1 − e² sin²45°.
    let mid = geo(45.0, 7.0, 500.0, 0.0);
    check(&mid, -1.0, 0.0, 45.004_499_163_170_37, 7.0, 1e-11);
    check(&mid, 0.0, 1.0, 45.0, 7.0 + 0.006_341_408_623_491_944, 1e-11);
}

#[test]
fn cell_centres_and_corners() {
    let g = geo(47.0, 8.0, 10.0, 0.0);
    assert_eq!(g.cell_centre(Cell::new(2, 3)), g.point(2.5, 3.5));
    assert_eq!(g.corner(2, 3), g.point(2.0, 3.0));
    assert_eq!(
        g.corner(0, 0),
        LatLon {
            lat: 47.0,
            lon: 8.0
        }
    );
}

#[test]
fn rotation_turns_the_grid_clockwise() {
    // One cell right of the origin and one cell down, in local metres (north, east).
    let close = |(north, east): (f64, f64), expected: (f64, f64)| {
        assert!(
            (north - expected.0).abs() < 1e-9 && (east - expected.1).abs() < 1e-9,
            "got ({north}, {east}), expected {expected:?}"
        );
    };
    let right_and_down = |rotation| {
        let g = geo(45.0, 7.0, 100.0, rotation);
        (g.local_m(0.0, 1.0), g.local_m(1.0, 0.0))
    };
    // 0°: columns east, rows south.
    let (right, down) = right_and_down(0.0);
    close(right, (0.0, 100.0));
    close(down, (-100.0, 0.0));
    // 90°: "up" points east, so columns run south and rows run west.
    let (right, down) = right_and_down(90.0);
    close(right, (-100.0, 0.0));
    close(down, (0.0, -100.0));
    // 180°: the grid is upside down.
    let (right, down) = right_and_down(180.0);
    close(right, (0.0, -100.0));
    close(down, (100.0, 0.0));
    // −90° is 270°: "up" points west, columns run north.
    let (right, down) = right_and_down(-90.0);
    close(right, (100.0, 0.0));
    close(down, (0.0, 100.0));
}

#[test]
fn rotation_is_normalised() {
    let rotation = |deg| geo(0.0, 0.0, 1.0, deg).rotation_deg();
    assert_eq!(rotation(0.0), 0.0);
    assert_eq!(rotation(-90.0), 270.0);
    assert_eq!(rotation(720.0), 0.0);
    assert_eq!(rotation(450.5), 90.5);
    // rem_euclid rounds this up to 360.0, which must not survive.
    assert_eq!(rotation(-1e-20), 0.0);
}

#[test]
fn error_against_geographiclib_matches_the_documented_table() {
    // (origin latitude, distance, documented worst error, with a little slack).
    let table = [
        (0.0, 2000.0, 0.01),
        (45.0, 1000.0, 0.10),
        (45.0, 2000.0, 0.37),
        (60.0, 2000.0, 0.63),
        (70.0, 2000.0, 0.99),
        (-45.0, 2000.0, 0.37),
        (45.0, 5000.0, 2.3),
    ];
    for (lat0, distance_m, documented_m) in table {
        let worst = worst_error_m(lat0, distance_m);
        assert!(
            worst <= documented_m,
            "at {lat0}° and {distance_m} m the error is {worst} m, documented {documented_m} m"
        );
    }
    // The headline claim: under a metre up to 2 km below 70°.
    for lat0 in [-70.0, -30.0, 10.0, 35.0, 52.5, 69.0] {
        assert!(worst_error_m(lat0, 2000.0) < 1.0, "at {lat0}°");
    }
    // And it does grow: the claim is not trivially true.
    assert!(worst_error_m(70.0, 5000.0) > 5.0);
}

#[test]
fn error_estimate_bounds_the_measured_error() {
    for lat0 in [0.0, 20.0, 45.0, 60.0, 75.0, 85.0] {
        for distance_m in [100.0, 1000.0, 2000.0, 5000.0, 10_000.0] {
            let estimate = geo(lat0, 10.0, 1.0, 0.0).error_estimate_m(distance_m);
            let measured = worst_error_m(lat0, distance_m);
            assert!(
                measured <= estimate,
                "at {lat0}°, {distance_m} m: measured {measured}, estimated {estimate}"
            );
            assert!(
                estimate <= measured * 1.05 + 0.03,
                "at {lat0}°, {distance_m} m: estimate {estimate} far above {measured}"
            );
        }
    }
}

#[test]
fn adjacent_cell_centres_are_one_cell_apart_on_the_ellipsoid() {
    let wgs84 = Geodesic::wgs84();
    for rotation in [0.0, 30.0, 90.0, 200.0] {
        let g = geo(-33.9, 151.2, 25.0, rotation);
        let a = g.cell_centre(Cell::new(10, 10));
        for b in [Cell::new(10, 11), Cell::new(11, 10)] {
            let b = g.cell_centre(b);
            let distance: f64 = wgs84.inverse(a.lat, a.lon, b.lat, b.lon);
            assert!(
                (distance - 25.0).abs() < 0.01,
                "{distance} m at {rotation}°"
            );
        }
    }
}

#[test]
fn longitudes_wrap_at_the_antimeridian() {
    let g = geo(0.0, 179.999, 100.0, 0.0);
    let east = g.corner(0, 10);
    assert!(east.lon < -179.99 && east.lon >= -180.0, "{east:?}");
    let (row, col) = g.grid_point(east);
    assert!(row.abs() < 1e-9 && (col - 10.0).abs() < 1e-9);
    assert_eq!(normalise_lon(180.0), -180.0);
    assert_eq!(normalise_lon(-180.0), -180.0);
    assert_eq!(normalise_lon(540.5), -179.5);
}

#[test]
fn validation_names_the_field() {
    let ok = (
        LatLon {
            lat: 45.0,
            lon: 7.0,
        },
        10.0,
        0.0,
        30.0,
        5.0,
    );
    let field = |(origin, cell, rotation, altitude, speed): (LatLon, f64, f64, f64, f64)| {
        GeoRef::new(origin, cell, rotation, altitude, speed)
            .err()
            .map(|err| err.field())
    };
    assert_eq!(field(ok), None);
    let at = |lat, lon| LatLon { lat, lon };
    let cases = [
        ((at(90.5, 7.0), 10.0, 0.0, 30.0, 5.0), GeoField::OriginLat),
        ((at(-91.0, 7.0), 10.0, 0.0, 30.0, 5.0), GeoField::OriginLat),
        ((at(86.0, 7.0), 10.0, 0.0, 30.0, 5.0), GeoField::OriginLat),
        (
            (at(f64::NAN, 7.0), 10.0, 0.0, 30.0, 5.0),
            GeoField::OriginLat,
        ),
        ((at(45.0, 180.5), 10.0, 0.0, 30.0, 5.0), GeoField::OriginLon),
        (
            (at(45.0, f64::INFINITY), 10.0, 0.0, 30.0, 5.0),
            GeoField::OriginLon,
        ),
        ((at(45.0, 7.0), 0.0, 0.0, 30.0, 5.0), GeoField::CellSize),
        ((at(45.0, 7.0), -2.0, 0.0, 30.0, 5.0), GeoField::CellSize),
        ((at(45.0, 7.0), 1000.5, 0.0, 30.0, 5.0), GeoField::CellSize),
        ((at(45.0, 7.0), 0.09, 0.0, 30.0, 5.0), GeoField::CellSize),
        (
            (at(45.0, 7.0), 10.0, f64::NAN, 30.0, 5.0),
            GeoField::Rotation,
        ),
        ((at(45.0, 7.0), 10.0, 0.0, 0.0, 5.0), GeoField::Altitude),
        ((at(45.0, 7.0), 10.0, 0.0, 501.0, 5.0), GeoField::Altitude),
        ((at(45.0, 7.0), 10.0, 0.0, 30.0, 0.0), GeoField::Speed),
        ((at(45.0, 7.0), 10.0, 0.0, 30.0, 51.0), GeoField::Speed),
        (
            (at(45.0, 7.0), 10.0, 0.0, 30.0, f64::NEG_INFINITY),
            GeoField::Speed,
        ),
    ];
    for (input, expected) in cases {
        assert_eq!(field(input), Some(expected), "{input:?}");
    }
    // The extremes of each range are accepted.
    for input in [
        (at(85.0, 180.0), 1000.0, -1e6, 500.0, 50.0),
        (at(-85.0, -180.0), 0.1, 1e6, 0.1, 0.1),
    ] {
        assert_eq!(field(input), None, "{input:?}");
    }
}

#[test]
fn messages_name_the_field_and_the_range() {
    let err = GeoRef::new(
        LatLon {
            lat: 95.0,
            lon: 0.0,
        },
        10.0,
        0.0,
        30.0,
        5.0,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "geo.origin.lat is 95; it must be a latitude in [-90, 90]"
    );
    let err = GeoRef::new(LatLon { lat: 0.0, lon: 0.0 }, f64::NAN, 0.0, 30.0, 5.0).unwrap_err();
    assert_eq!(err.to_string(), "geo.cell_size_m must be a finite number");
    assert_eq!(err.field().pointer(), "/geo/cell_size_m");
}

#[test]
fn epoch_is_one_cell_at_the_cruise_speed() {
    let g = GeoRef::new(LatLon { lat: 0.0, lon: 0.0 }, 12.0, 0.0, 30.0, 4.0).unwrap();
    assert_eq!(g.epoch_s(), 3.0);
}

proptest! {
    #[test]
    fn grid_point_inverts_point(
        lat in -85.0..85.0f64,
        lon in -180.0..180.0f64,
        cell in 0.1..100.0f64,
        rotation in -720.0..720.0f64,
        row in -50.0..1100.0f64,
        col in -50.0..1100.0f64,
    ) {
        let g = geo(lat, lon, cell, rotation);
        let (back_row, back_col) = g.grid_point(g.point(row, col));
        // Degrees carry ~1e-14 relative rounding; that is under a micrometre here.
        let tolerance_cells = 1e-6 / cell.min(1.0) + 1e-9 * (row.abs() + col.abs());
        prop_assert!((back_row - row).abs() < tolerance_cells, "row {row} -> {back_row}");
        prop_assert!((back_col - col).abs() < tolerance_cells, "col {col} -> {back_col}");
    }

    #[test]
    fn unrotated_grids_are_monotone(
        lat in -85.0..85.0f64,
        lon in -179.0..179.0f64,
        cell in 0.1..10.0f64,
        row in 0usize..1000,
        col in 0usize..1000,
    ) {
        // 1000 cells of at most 10 m stay within 10 km, well clear of the antimeridian.
        let g = geo(lat, lon, cell, 0.0);
        let here = g.cell_centre(Cell::new(row, col));
        let right = g.cell_centre(Cell::new(row, col + 1));
        let below = g.cell_centre(Cell::new(row + 1, col));
        prop_assert!(right.lon > here.lon);
        prop_assert!((right.lat - here.lat).abs() < 1e-12);
        prop_assert!(below.lat < here.lat);
        prop_assert!((below.lon - here.lon).abs() < 1e-12);
    }

    #[test]
    fn rotation_preserves_distances(
        lat in -60.0..60.0f64,
        rotation in 0.0..360.0f64,
        row in -100.0..100.0f64,
        col in -100.0..100.0f64,
    ) {
        let g = geo(lat, 0.0, 3.0, rotation);
        let (north, east) = g.local_m(row, col);
        let expected = 3.0 * (row * row + col * col).sqrt();
        prop_assert!(((north * north + east * east).sqrt() - expected).abs() < 1e-9);
    }
}

#[test]
fn a_grid_must_stay_where_its_conversion_is_accurate() {
    // 100 x 100 cells of 10 m at 47° N: 1.4 km, an error of a few centimetres.
    geo(47.0, 8.0, 10.0, 0.0).check_extent(100, 100).unwrap();
    // 1024 x 1024 cells of 10 m: 14.5 km to the far corner, about 19 m off.
    let err = geo(47.0, 8.0, 10.0, 0.0)
        .check_extent(1024, 1024)
        .unwrap_err();
    let ExtentError::TangentPlane { error_m, .. } = err else {
        panic!("{err:?}")
    };
    assert!(error_m > 10.0, "{error_m}");
    assert!(err.to_string().contains("geo.projection_centre"), "{err}");
    // The same grid in a geodesic frame about its middle is accurate.
    let framed = geo(47.0, 8.0, 10.0, 0.0)
        .with_centre(geo(47.0, 8.0, 10.0, 0.0).point(512.0, 512.0))
        .unwrap();
    framed.check_extent(1024, 1024).unwrap();
    // But not 150 km of it.
    assert!(matches!(
        framed.check_extent(15_000, 15_000),
        Err(ExtentError::Frame { .. })
    ));
    // A grid that runs north past 85°, in a frame (the tangent plane fails before).
    let north = geo(84.99, 8.0, 10.0, 180.0);
    let framed = north.clone().with_centre(north.origin()).unwrap();
    let err = framed.check_extent(300, 10).unwrap_err();
    assert!(
        matches!(err, ExtentError::Pole { lat } if lat > 85.0),
        "{err:?}"
    );
    assert!(north.check_extent(300, 10).is_err());
}

#[test]
fn a_grid_across_the_antimeridian_keeps_its_longitudes_in_range() {
    let geo = geo(10.0, 179.99, 100.0, 0.0);
    geo.check_extent(10, 20).unwrap();
    for col in 0..=20 {
        let lon = geo.point(5.0, f64::from(col)).lon;
        assert!((-180.0..180.0).contains(&lon), "{lon}");
    }
    assert!(geo.point(0.0, 20.0).lon < -179.9);
}
