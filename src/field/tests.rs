use ::geo::{Contains, Intersects};

use super::*;
use crate::geo::distance_m;

/// A closed ring from (east, north) metre offsets about `centre`.
fn ring(centre: LatLon, offsets: &[(f64, f64)]) -> Vec<LatLon> {
    let frame = LocalFrame::new(centre);
    let mut ring: Vec<LatLon> = offsets.iter().map(|&(e, n)| frame.inverse(e, n)).collect();
    ring.push(ring[0]);
    ring
}

fn square(centre: LatLon, east: f64, north: f64, half: f64) -> Vec<LatLon> {
    ring(
        centre,
        &[
            (east - half, north - half),
            (east + half, north - half),
            (east + half, north + half),
            (east - half, north + half),
        ],
    )
}

fn settings(cell_size_m: f64) -> Settings {
    Settings {
        cell_size_m,
        rotation: Rotation::Fixed(0.0),
        margin_m: 0.0,
        rule: Rule::Centre,
        altitude_m: 30.0,
        speed_m_s: 5.0,
    }
}

/// A polygon in longitude and latitude for the `geo` crate, unwrapped about `reference`.
fn geo_polygon(polygon: &Polygon, reference: f64) -> ::geo::Polygon<f64> {
    let line = |ring: &Vec<LatLon>| {
        ::geo::LineString::from(
            ring.iter()
                .map(|p| (reference + normalise_lon(p.lon - reference), p.lat))
                .collect::<Vec<_>>(),
        )
    };
    ::geo::Polygon::new(
        line(&polygon.exterior),
        polygon.holes.iter().map(line).collect(),
    )
}

/// Checks, with the `geo` crate in longitude and latitude, that every free cell's centre lies
/// inside the field and outside every no-go zone, and that the starts are free and distinct.
fn check_placed(shape: &Shape, raster: &Rasterised) {
    let reference = shape.boundary[0].exterior[0].lon;
    let boundary: Vec<_> = shape
        .boundary
        .iter()
        .map(|p| geo_polygon(p, reference))
        .collect();
    let no_go: Vec<_> = shape
        .no_go
        .iter()
        .flatten()
        .map(|p| geo_polygon(p, reference))
        .collect();
    for cell in raster.grid.free_cells() {
        let p = raster.geo.cell_centre(cell);
        let point = ::geo::Point::new(reference + normalise_lon(p.lon - reference), p.lat);
        assert!(
            boundary.iter().any(|poly| poly.contains(&point)),
            "cell {cell} at {p:?} is outside the field"
        );
        assert!(
            !no_go.iter().any(|poly| poly.contains(&point)),
            "cell {cell} at {p:?} is in a no-go zone"
        );
    }
    for (idx, start) in raster.starts.iter().enumerate() {
        assert!(
            raster.grid.is_free(*start),
            "start {idx} {start} is not free"
        );
        assert!(
            !raster.starts[..idx].contains(start),
            "start {idx} is shared"
        );
    }
}

const ZURICH: LatLon = LatLon {
    lat: 47.39,
    lon: 8.54,
};

#[test]
fn the_geodesic_plane_keeps_distances_over_a_40_km_field() {
    // Points up to 20 km from the centre, at 60 degrees north where a tangent plane would be
    // tens of metres off; the plane's distances against GeographicLib's geodesics.
    let centre = LatLon {
        lat: 60.0,
        lon: 10.0,
    };
    let frame = LocalFrame::new(centre);
    let mut points = Vec::new();
    for i in -4..=4 {
        for j in -4..=4 {
            let (east, north) = (i as f64 * 3535.0, j as f64 * 3535.0);
            let p = frame.inverse(east, north);
            let (e2, n2) = frame.forward(p);
            assert!(
                (e2 - east).hypot(n2 - north) < 1e-6,
                "round trip at {east}, {north}"
            );
            points.push(((east, north), p));
        }
    }
    let mut worst: f64 = 0.0;
    for (a_plane, a) in &points {
        for (b_plane, b) in &points {
            let plane = (a_plane.0 - b_plane.0).hypot(a_plane.1 - b_plane.1);
            worst = worst.max((plane - distance_m(*a, *b)).abs());
        }
    }
    // The bound in `crate::geo`: under 5 cm over the whole field, against 10 cm cells at the
    // very smallest.
    assert!(worst < 0.05, "worst distance error {worst} m");
}

#[test]
fn a_concave_field_with_a_hole_and_a_no_go_zone() {
    // An L-shaped field 400 m x 300 m with a pond (hole) and a house (no-go zone).
    let exterior = ring(
        ZURICH,
        &[
            (-200.0, -150.0),
            (200.0, -150.0),
            (200.0, 0.0),
            (0.0, 0.0),
            (0.0, 150.0),
            (-200.0, 150.0),
        ],
    );
    let pond = square(ZURICH, -100.0, 70.0, 30.0);
    let house = vec![Polygon {
        exterior: square(ZURICH, 122.0, -82.0, 25.0),
        holes: vec![],
    }];
    let shape = Shape {
        boundary: vec![Polygon {
            exterior,
            holes: vec![pond],
        }],
        no_go: vec![house],
    };
    let launch = [ring(ZURICH, &[(-150.0, -100.0)])[0]];
    let raster = rasterise(&shape, &settings(10.0), &launch, Some(3)).unwrap();
    check_placed(&shape, &raster);
    // 400 x 300 less the missing quarter, the pond and the house: 90 000 - 3600 - 2500 m².
    let expected = (90_000.0 - 3600.0 - 2500.0) / 100.0;
    let free = raster.grid.n_free() as f64;
    assert!(
        (free - expected).abs() < 0.03 * expected,
        "{free} free cells"
    );
    assert_eq!(raster.starts.len(), 3);
    assert!(raster.dropped.is_empty());

    // A margin keeps cells off every edge; the stricter rule keeps whole cells out of the
    // no-go zones.
    let strict = Settings {
        margin_m: 5.0,
        rule: Rule::CellClear,
        ..settings(10.0)
    };
    let raster = rasterise(&shape, &strict, &launch, Some(3)).unwrap();
    check_placed(&shape, &raster);
    let reference = shape.boundary[0].exterior[0].lon;
    let zones = [
        geo_polygon(&shape.no_go[0][0], reference),
        geo_polygon(
            &Polygon {
                exterior: shape.boundary[0].holes[0].clone(),
                holes: vec![],
            },
            reference,
        ),
    ];
    for cell in raster.grid.free_cells() {
        let corners: Vec<(f64, f64)> = [(0, 0), (0, 1), (1, 1), (1, 0), (0, 0)]
            .iter()
            .map(|&(dr, dc)| {
                let p = raster.geo.corner(cell.row + dr, cell.col + dc);
                (p.lon, p.lat)
            })
            .collect();
        let square = ::geo::Polygon::new(::geo::LineString::from(corners), vec![]);
        for zone in &zones {
            assert!(!square.intersects(zone), "cell {cell} touches a no-go zone");
        }
    }
}

#[test]
fn two_parcels_joined_through_the_boundary_are_one_grid() {
    let west = Polygon {
        exterior: square(ZURICH, -100.0, 0.0, 100.0),
        holes: vec![],
    };
    let east = Polygon {
        exterior: square(ZURICH, 100.0, 50.0, 100.0),
        holes: vec![],
    };
    let shape = Shape {
        boundary: vec![west, east],
        no_go: vec![],
    };
    let launch = [ring(ZURICH, &[(-150.0, 0.0)])[0]];
    let raster = rasterise(&shape, &settings(10.0), &launch, Some(2)).unwrap();
    check_placed(&shape, &raster);
    assert!(raster.dropped.is_empty(), "{:?}", raster.dropped);
    assert_eq!(raster.grid.n_free(), 800);
}

#[test]
fn cells_cut_off_from_every_launch_point_are_dropped_and_reported() {
    let near = Polygon {
        exterior: square(ZURICH, -100.0, 0.0, 50.0),
        holes: vec![],
    };
    let far = Polygon {
        exterior: square(ZURICH, 100.0, 0.0, 50.0),
        holes: vec![],
    };
    let shape = Shape {
        boundary: vec![near, far],
        no_go: vec![],
    };
    let launch = [ring(ZURICH, &[(-100.0, 0.0)])[0]];
    let raster = rasterise(&shape, &settings(10.0), &launch, Some(1)).unwrap();
    assert_eq!(raster.grid.n_free(), 100);
    assert_eq!(raster.dropped.len(), 100);
    assert!(
        raster
            .dropped
            .iter()
            .all(|cell| !raster.grid.is_free(*cell))
    );
}

#[test]
fn a_field_across_the_antimeridian_and_one_at_high_latitude() {
    for centre in [
        LatLon {
            lat: -16.5,
            lon: 179.999,
        },
        LatLon {
            lat: 78.2,
            lon: 15.6,
        },
    ] {
        let shape = Shape {
            boundary: vec![Polygon {
                exterior: square(centre, 0.0, 0.0, 500.0),
                holes: vec![square(centre, 0.0, 0.0, 100.0)],
            }],
            no_go: vec![],
        };
        let launch = [ring(centre, &[(-300.0, -300.0)])[0]];
        let raster = rasterise(&shape, &settings(20.0), &launch, Some(4)).unwrap();
        check_placed(&shape, &raster);
        assert_eq!(raster.grid.n_free(), 2500 - 100, "at {centre:?}");
        // The grid's far corner is 1000 m east and south of its origin, on the ground.
        let side = distance_m(raster.geo.corner(0, 0), raster.geo.corner(0, 50));
        assert!((side - 1000.0).abs() < 0.01, "{side} m at {centre:?}");
    }
}

#[test]
fn auto_rotation_follows_the_field() {
    // A 600 m x 100 m strip turned 30 degrees clockwise from east.
    let (sin, cos) = 30f64.to_radians().sin_cos();
    let corners: Vec<(f64, f64)> = [
        (-300.0, -50.0),
        (300.0, -50.0),
        (300.0, 50.0),
        (-300.0, 50.0),
    ]
    .iter()
    .map(|&(x, y)| (x * cos + y * sin, -x * sin + y * cos))
    .collect();
    let shape = Shape {
        boundary: vec![Polygon {
            exterior: ring(ZURICH, &corners),
            holes: vec![],
        }],
        no_go: vec![],
    };
    let launch = [ZURICH];
    let auto = Settings {
        rotation: Rotation::Auto,
        ..settings(10.0)
    };
    let raster = rasterise(&shape, &auto, &launch, Some(1)).unwrap();
    assert!(
        (raster.rotation_deg - 30.0).abs() < 0.01 || (raster.rotation_deg - 60.0).abs() < 0.01,
        "{}",
        raster.rotation_deg
    );
    assert!(raster.grid.height() * raster.grid.width() <= 61 * 11);
    check_placed(&shape, &raster);
    let fixed = rasterise(&shape, &settings(10.0), &launch, Some(1)).unwrap();
    assert!(
        fixed.grid.height() * fixed.grid.width() > 2 * raster.grid.height() * raster.grid.width()
    );
}

const QGC_KML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2">
    <Document>
        <name>QGroundControl Plan KML</name>
        <open>1</open>
        <Placemark>
            <name>Survey Polygon</name>
            <Polygon>
                <extrude>1</extrude>
                <altitudeMode>clampToGround</altitudeMode>
                <outerBoundaryIs>
                    <LinearRing>
                        <coordinates>8.5400000000,47.3900000000,0 8.5440000000,47.3900000000,0 8.5440000000,47.3920000000,0 8.5400000000,47.3920000000,0 8.5400000000,47.3900000000,0 </coordinates>
                    </LinearRing>
                </outerBoundaryIs>
            </Polygon>
        </Placemark>
    </Document>
</kml>
"#;

const GOOGLE_EARTH_KML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2" xmlns:kml="http://www.opengis.net/kml/2.2" xmlns:atom="http://www.w3.org/2005/Atom">
<Document>
	<name>field.kml</name>
	<Style id="s_ylw-pushpin"><LineStyle><color>ff0000ff</color></LineStyle></Style>
	<Folder>
		<name>Farm</name>
		<Placemark>
			<name>North parcel</name>
			<styleUrl>#s_ylw-pushpin</styleUrl>
			<MultiGeometry>
				<Polygon>
					<tessellate>1</tessellate>
					<outerBoundaryIs>
						<LinearRing>
							<coordinates>
								8.54,47.39,0 8.544,47.39,0 8.544,47.392,0 8.54,47.392,0 8.54,47.39,0 
							</coordinates>
						</LinearRing>
					</outerBoundaryIs>
					<innerBoundaryIs>
						<LinearRing>
							<coordinates>
								8.541,47.3905,0 8.5415,47.3905,0 8.5415,47.391,0 8.541,47.391,0 8.541,47.3905,0 
							</coordinates>
						</LinearRing>
					</innerBoundaryIs>
				</Polygon>
			</MultiGeometry>
		</Placemark>
	</Folder>
</Document>
</kml>
"#;

#[test]
fn kml_as_qgroundcontrol_and_google_earth_write_it() {
    let launch = [LatLon {
        lat: 47.3915,
        lon: 8.543,
    }];
    let qgc = kml::parcels(QGC_KML).unwrap();
    assert_eq!(qgc.len(), 1);
    let shape = Shape {
        boundary: qgc,
        no_go: vec![],
    };
    let plain = rasterise(&shape, &settings(10.0), &launch, Some(2)).unwrap();
    check_placed(&shape, &plain);
    let earth = kml::parcels(GOOGLE_EARTH_KML).unwrap();
    assert_eq!(earth[0].holes.len(), 1);
    let shape = Shape {
        boundary: earth,
        no_go: vec![],
    };
    let holed = rasterise(&shape, &settings(10.0), &launch, Some(2)).unwrap();
    check_placed(&shape, &holed);
    assert!(holed.grid.n_free() < plain.grid.n_free());
    assert_eq!(
        kml::parcels("<kml xmlns=\"http://www.opengis.net/kml/2.2\"><Placemark><Point><coordinates>8,47</coordinates></Point></Placemark></kml>").unwrap_err(),
        FieldError::KmlNoPolygon
    );
}

/// The error of rasterising a 200 m square at Zurich, changed by `edit`.
fn fault(edit: impl FnOnce(&mut Shape, &mut Settings, &mut Vec<LatLon>)) -> FieldError {
    let mut shape = Shape {
        boundary: vec![Polygon {
            exterior: square(ZURICH, 0.0, 0.0, 100.0),
            holes: vec![],
        }],
        no_go: vec![vec![Polygon {
            exterior: square(ZURICH, 50.0, 50.0, 20.0),
            holes: vec![],
        }]],
    };
    let mut settings = settings(10.0);
    let mut launch = vec![ZURICH];
    edit(&mut shape, &mut settings, &mut launch);
    rasterise(&shape, &settings, &launch, Some(2)).unwrap_err()
}

#[test]
fn bad_fields_name_the_part_at_fault() {
    let boundary_ring = |ring| Part {
        layer: Layer::Boundary,
        polygon: 0,
        ring,
    };
    assert!(matches!(
        fault(|s, _, _| { s.boundary[0].exterior.pop(); }),
        FieldError::NotClosed { part, .. } if part == boundary_ring(0)
    ));
    let bowtie = ring(
        ZURICH,
        &[
            (-100.0, -100.0),
            (100.0, 100.0),
            (100.0, -100.0),
            (-100.0, 100.0),
        ],
    );
    assert!(matches!(
        fault(|s, _, _| s.boundary[0].exterior = bowtie),
        FieldError::Invalid { layer: Layer::Boundary, polygon: 0, ref problem } if problem.contains("self-intersection")
    ));
    let err = fault(|s, _, _| {
        s.boundary[0].exterior[2] = LatLon {
            lat: 100.0,
            lon: 8.5,
        }
    });
    assert!(
        matches!(err, FieldError::OutOfRange { position: 2, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("swapped"), "{err}");
    assert!(matches!(
        fault(|_, _, l| l[0] = LatLon { lat: 8.54, lon: 47.39 }),
        FieldError::LaunchFar { launch: 0, hint, .. } if hint.contains("swapped")
    ));
    let outside = fault(|_, _, l| l.push(ring(ZURICH, &[(0.0, 150.0)])[0]));
    match outside {
        FieldError::LaunchOutside {
            launch: 1,
            distance_m,
        } => {
            assert!((distance_m - 50.0).abs() < 0.5, "{distance_m}")
        }
        other => panic!("{other}"),
    }
    assert!(matches!(
        fault(|_, _, l| l[0] = ring(ZURICH, &[(50.0, 50.0)])[0]),
        FieldError::LaunchInNoGo { launch: 0, ref zone, depth_m } if zone == "no_go[0]" && (depth_m - 20.0).abs() < 0.5
    ));
    assert!(matches!(
        fault(|_, s, _| s.cell_size_m = 500.0),
        FieldError::SmallerThanCell { .. }
    ));
    match fault(|_, s, _| s.cell_size_m = 0.1) {
        FieldError::GridTooLarge {
            height,
            suggested_cell_size_m,
            ..
        } => {
            assert!((2000..=2001).contains(&height), "{height}");
            assert!(
                (0.19..=0.21).contains(&suggested_cell_size_m),
                "{suggested_cell_size_m}"
            );
        }
        other => panic!("{other}"),
    }
    assert!(matches!(
        fault(|_, s, _| s.margin_m = 150.0),
        FieldError::NoFreeCell { .. }
    ));
    assert!(matches!(
        fault(|s, _, _| s.boundary[0].exterior = ring(ZURICH, &vec![(0.0, 0.0); MAX_VERTICES])),
        FieldError::TooManyVertices { .. }
    ));
    assert!(matches!(
        fault(|_, _, l| *l = vec![ZURICH; 3]),
        FieldError::TooManyLaunchPoints { given: 3, uavs: 2 }
    ));
    assert!(matches!(
        fault(|_, s, _| s.rotation = Rotation::Fixed(f64::NAN)),
        FieldError::Setting {
            name: "rotation_deg",
            ..
        }
    ));
}
