//! Missions with a field on the Earth: planned from GeoJSON and KML, stored with their derived
//! grid, exported with every waypoint inside the field and outside every no-go zone, previewed
//! without planning, and refused with a problem that names the part at fault.

use geo::{Contains, LineString, Point, Polygon};
use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::helpers::{
    TestApp, assert_problem, assert_schema, check_result, spawn_app, spawn_app_with,
};

/// An L-shaped field near Zurich (about 300 m x 220 m, the north-east quarter missing) with a
/// pond as a hole.
fn l_field() -> Value {
    json!({
        "type": "Polygon",
        "coordinates": [
            [[8.540, 47.390], [8.544, 47.390], [8.544, 47.391], [8.542, 47.391],
             [8.542, 47.392], [8.540, 47.392], [8.540, 47.390]],
            [[8.5405, 47.3903], [8.5405, 47.3907], [8.5412, 47.3907], [8.5412, 47.3903],
             [8.5405, 47.3903]]
        ]
    })
}

/// A house: an extra no-go zone, as a Feature.
fn house() -> Value {
    json!({
        "type": "Feature",
        "properties": { "name": "house" },
        "geometry": { "type": "Polygon", "coordinates": [[
            [8.5425, 47.3903], [8.5432, 47.3903], [8.5432, 47.3907], [8.5425, 47.3907],
            [8.5425, 47.3903]
        ]] }
    })
}

fn field_mission() -> Value {
    json!({
        "field": {
            "boundary": { "type": "FeatureCollection", "features": [
                { "type": "Feature", "properties": {}, "geometry": l_field() }
            ] },
            "no_go": [house()],
            "margin_m": 2,
            "cell_size_m": 10,
            "rotation_deg": "auto",
            "rule": "cell_clear"
        },
        "launch": [{ "lat": 47.3915, "lon": 8.5410 }],
        "uavs": 3,
        "revisit": { "restarts": 2, "generations": 20 },
        "label": "L field"
    })
}

fn ring(coords: &Value) -> LineString<f64> {
    LineString::from(
        coords
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect::<Vec<_>>(),
    )
}

/// The field and the no-go zones of `field_mission`, for the `geo` crate.
fn shapes() -> (Polygon<f64>, Vec<Polygon<f64>>) {
    let field = l_field();
    let rings = field["coordinates"].as_array().unwrap();
    let boundary = Polygon::new(ring(&rings[0]), vec![]);
    let pond = Polygon::new(ring(&rings[1]), vec![]);
    let house = Polygon::new(ring(&house()["geometry"]["coordinates"][0]), vec![]);
    (boundary, vec![pond, house])
}

fn assert_placed(boundary: &Polygon<f64>, no_go: &[Polygon<f64>], lon: f64, lat: f64, what: &str) {
    let point = Point::new(lon, lat);
    assert!(
        boundary.contains(&point),
        "{what}: [{lon}, {lat}] is outside the field"
    );
    for zone in no_go {
        assert!(
            !zone.contains(&point),
            "{what}: [{lon}, {lat}] is in a no-go zone"
        );
    }
}

async fn get_text(app: &TestApp, path: &str) -> String {
    let response = app.client.get(app.url(path)).send().await.expect("sent");
    assert_eq!(response.status(), StatusCode::OK, "GET {path}");
    response.text().await.expect("a body")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_field_with_a_hole_and_a_no_go_zone_is_planned_and_exported_inside_it() {
    let app = spawn_app().await;
    let job = app.submit(&field_mission()).await;
    let id = job["id"].as_str().unwrap().to_owned();
    // The accepted job shows what the field became.
    let request = &job["request"];
    let rows = request["map"]["rows"].as_array().expect("derived rows");
    assert_eq!(request["starts"].as_array().unwrap().len(), 3);
    assert!(request["geo"]["projection_centre"].is_object(), "{request}");
    assert_eq!(request["derived"]["dropped"]["count"], 0, "{request}");
    let free: usize = rows
        .iter()
        .map(|row| row.as_str().unwrap().matches('.').count())
        .sum();
    assert_eq!(request["derived"]["free_cells"], free);
    assert!(free > 250, "{free} free cells");

    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let plan = check_result(&job);
    assert!(plan.covered, "every free cell is covered");

    let (boundary, no_go) = shapes();
    let geojson: Value =
        serde_json::from_str(&get_text(&app, &format!("/v1/jobs/{id}/plan.geojson")).await)
            .unwrap();
    let mut checked = 0;
    for feature in geojson["features"].as_array().unwrap() {
        let geometry = &feature["geometry"];
        let points: Vec<&Value> = match geometry["type"].as_str().unwrap() {
            "Point" => vec![&geometry["coordinates"]],
            "LineString" => geometry["coordinates"].as_array().unwrap().iter().collect(),
            _ => continue,
        };
        for p in points {
            assert_placed(
                &boundary,
                &no_go,
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                "GeoJSON",
            );
            checked += 1;
        }
    }
    assert!(checked > 3, "{geojson}");
    for uav in 0..3 {
        let text = get_text(&app, &format!("/v1/jobs/{id}/uavs/{uav}/mission.waypoints")).await;
        for line in text.lines().skip(1) {
            let columns: Vec<&str> = line.split('\t').collect();
            let (lat, lon): (f64, f64) = (columns[8].parse().unwrap(), columns[9].parse().unwrap());
            if lat != 0.0 || lon != 0.0 {
                assert_placed(&boundary, &no_go, lon, lat, "WPL");
            }
        }
        let qgc: Value = serde_json::from_str(
            &get_text(&app, &format!("/v1/jobs/{id}/uavs/{uav}/mission.plan")).await,
        )
        .unwrap();
        let home = &qgc["mission"]["plannedHomePosition"];
        assert_placed(
            &boundary,
            &no_go,
            home[1].as_f64().unwrap(),
            home[0].as_f64().unwrap(),
            "home",
        );
        for item in qgc["mission"]["items"].as_array().unwrap() {
            let params = item["params"].as_array().unwrap();
            if let (Some(lat), Some(lon)) = (params[4].as_f64(), params[5].as_f64())
                && (lat != 0.0 || lon != 0.0)
            {
                assert_placed(&boundary, &no_go, lon, lat, ".plan");
            }
        }
    }
    let svg = get_text(&app, &format!("/v1/jobs/{id}/plan.svg")).await;
    assert!(svg.contains("<svg"), "{svg}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_preview_reports_the_grid_the_rotation_and_the_dropped_cells() {
    let app = spawn_app().await;
    // Two parcels 200 m apart, launched from the western one: the eastern one is dropped.
    let body = json!({
        "field": {
            "boundary": { "type": "MultiPolygon", "coordinates": [
                [[[8.540, 47.390], [8.541, 47.390], [8.541, 47.391], [8.540, 47.391], [8.540, 47.390]]],
                [[[8.544, 47.390], [8.545, 47.390], [8.545, 47.391], [8.544, 47.391], [8.544, 47.390]]]
            ] },
            "cell_size_m": 10,
            "rotation_deg": "auto"
        },
        "launch": [{ "lat": 47.3905, "lon": 8.5405 }],
        "uavs": 2
    });
    let response = app.post_json("/v1/fields/preview", &body).await;
    assert_eq!(response.status(), StatusCode::OK);
    let preview: Value = response.json().await.unwrap();
    assert_schema("FieldPreview", &preview);
    assert_eq!(preview["starts"].as_array().unwrap().len(), 2);
    let dropped = preview["dropped"]["count"].as_u64().unwrap();
    let free = preview["free_cells"].as_u64().unwrap();
    assert!(dropped > 50 && free > 50, "{preview}");
    assert!(
        (dropped as f64 / free as f64 - 1.0).abs() < 0.2,
        "{preview}"
    );
    let position = &preview["dropped"]["positions"][0];
    assert!(position["lon"].as_f64().unwrap() > 8.5435, "{preview}");

    // The same field as QGroundControl writes it in KML.
    let kml = r#"<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><name>QGroundControl Plan KML</name>
<Placemark><name>Survey Polygon</name><Polygon><outerBoundaryIs><LinearRing><coordinates>8.5400000000,47.3900000000,0 8.5410000000,47.3900000000,0 8.5410000000,47.3910000000,0 8.5400000000,47.3910000000,0 8.5400000000,47.3900000000,0 </coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
</Document></kml>"#;
    let body = json!({ "field": { "kml": kml, "cell_size_m": 10 }, "launch": [{ "lat": 47.3905, "lon": 8.5405 }] });
    let response = app.post_json("/v1/fields/preview", &body).await;
    assert_eq!(response.status(), StatusCode::OK);
    let preview: Value = response.json().await.unwrap();
    assert_schema("FieldPreview", &preview);
    assert_eq!(preview["dropped"]["count"], 0);
    assert_eq!(preview["rotation_deg"], 0.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_fields_answer_problems_naming_the_part_at_fault() {
    let app = spawn_app_with(|settings| settings.limits.max_free_cells = 100).await;
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut mission = field_mission();
        edit(&mut mission);
        mission
    };
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            with(
                &|m| m["field"]["boundary"] = json!({ "type": "Polygon", "coordinates": [[[8.54, 47.39], [8.55, 47.39], [8.55, 47.40], [8.54, 47.40]]] }),
            ),
            "field.boundary",
            "not closed",
        ),
        (
            with(
                &|m| m["field"]["boundary"] = json!({ "type": "Polygon", "coordinates": [[[8.54, 47.39], [8.55, 47.40], [8.55, 47.39], [8.54, 47.40], [8.54, 47.39]]] }),
            ),
            "field.boundary",
            "self-intersection",
        ),
        (
            with(
                &|m| m["field"]["boundary"] = json!({ "type": "Polygon", "coordinates": [[[47.39, 98.54], [47.40, 98.54], [47.40, 98.55], [47.39, 98.54]]] }),
            ),
            "field.boundary",
            "swapped",
        ),
        (
            with(&|m| m["launch"] = json!([{ "lat": 8.541, "lon": 47.3915 }])),
            "launch[0]",
            "swapped",
        ),
        (
            with(&|m| m["launch"] = json!([{ "lat": 47.3905, "lon": 8.5428 }])),
            "launch[0]",
            "no-go zone",
        ),
        (
            with(&|m| m["launch"] = json!([{ "lat": 47.3925, "lon": 8.541 }])),
            "launch[0]",
            "outside the field",
        ),
        (
            with(&|m| m["field"]["cell_size_m"] = json!(400)),
            "field.cell_size_m",
            "smaller than one",
        ),
        (
            with(&|m| m["field"]["cell_size_m"] = json!(0.2)),
            "field.cell_size_m",
            "would fit",
        ),
        // Over this server's --max-free-cells of 100.
        (
            with(&|m| m["field"]["cell_size_m"] = json!(5)),
            "field.cell_size_m",
            "would fit",
        ),
        (
            with(&|m| m["field"]["margin_m"] = json!(200)),
            "field",
            "no free cell",
        ),
        (
            with(&|m| {
                m["field"].as_object_mut().unwrap().remove("boundary");
                m["field"]["kml"] = json!(
                    "<kml xmlns=\"http://www.opengis.net/kml/2.2\"><Placemark><Point><coordinates>8.54,47.39</coordinates></Point></Placemark></kml>"
                );
            }),
            "field.kml",
            "no Polygon",
        ),
        (
            with(&|m| m["map"] = json!({ "rows": ["..."] })),
            "map",
            "derived from field",
        ),
    ];
    for (mission, field, words) in cases {
        let response = app.post_json("/v1/jobs", &mission).await;
        let problem = assert_problem(response, 422, Some(field)).await;
        let detail = problem["detail"].as_str().unwrap();
        assert!(detail.contains(words), "{field}: {detail}");
    }
}
