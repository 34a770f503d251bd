//! The exports of a job's plan: GeoJSON, QGroundControl `.plan`, `QGC WPL 110`, SVG, KML and
//! the missions ZIP, and
//! the problems of a job without a plan, without `geo`, or without the UAV asked for.

use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::helpers::{
    TestApp, assert_problem, assert_schema, check_result, endless_mission, small_mission, spawn_app,
};

/// Map 6 with 4 UAVs, placed near Zurich with 10 m cells.
fn map6_with_geo() -> Value {
    json!({
        "map": { "name": "map6" },
        "uavs": 4,
        "geo": { "origin": { "lat": 47.3977, "lon": 8.5456 }, "cell_size_m": 10, "altitude_m": 25, "speed_m_s": 4 },
        "flight": { "vehicles": [{ "uav": 3, "sysid": 14, "name": "delta" }] },
        "label": "map6 on Earth"
    })
}

/// GETs an export, asserts 200, its content type and a `Content-Disposition` naming
/// `file_name`; returns the body.
async fn export(app: &TestApp, path: &str, content_type: &str, file_name: &str) -> String {
    let response = app.client.get(app.url(path)).send().await.expect("sent");
    assert_eq!(response.status(), StatusCode::OK, "GET {path}");
    let header = |name: &str| {
        response
            .headers()
            .get(name)
            .map(|value| value.to_str().unwrap().to_owned())
            .unwrap_or_default()
    };
    assert_eq!(header("content-type"), content_type, "GET {path}");
    let disposition = header("content-disposition");
    assert!(
        disposition.ends_with(&format!("filename=\"{file_name}\"")),
        "GET {path}: {disposition}"
    );
    response.text().await.expect("a body")
}

async fn succeeded(app: &TestApp, mission: &Value) -> String {
    let job = app.submit(mission).await;
    let id = job["id"].as_str().unwrap().to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    id
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map6_with_four_uavs_and_a_geo_exports_in_every_format() {
    let app = spawn_app().await;
    let id = succeeded(&app, &map6_with_geo()).await;
    let job = app.job(&id).await;
    assert_eq!(job["request"]["geo"]["cell_size_m"], 10.0);

    let geojson = export(
        &app,
        &format!("/v1/jobs/{id}/plan.geojson"),
        "application/geo+json",
        &format!("gaswarm-{id}-plan.geojson"),
    )
    .await;
    let geojson: Value = serde_json::from_str(&geojson).expect("GeoJSON is JSON");
    assert_eq!(geojson["type"], "FeatureCollection");
    let lines: Vec<&Value> = geojson["features"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|feature| feature["geometry"]["type"] == "LineString")
        .collect();
    assert_eq!(lines.len(), 4, "one LineString per UAV: {geojson}");
    for (uav, line) in lines.iter().enumerate() {
        assert_eq!(line["properties"]["uav"], uav);
        // Longitude first (RFC 7946), within a few hundred metres of the origin.
        let first = &line["geometry"]["coordinates"][0];
        assert!(
            (first[0].as_f64().unwrap() - 8.5456).abs() < 0.01,
            "{first}"
        );
        assert!(
            (first[1].as_f64().unwrap() - 47.3977).abs() < 0.01,
            "{first}"
        );
    }
    assert!(
        geojson["features"]
            .as_array()
            .unwrap()
            .iter()
            .any(|feature| feature["geometry"]["type"] == "Polygon"),
        "the area and obstacles are polygons"
    );

    for uav in 0..4 {
        let stem = if uav == 3 {
            "uav-3-delta".to_owned()
        } else {
            format!("uav-{uav}")
        };
        let plan = export(
            &app,
            &format!("/v1/jobs/{id}/uavs/{uav}/mission.plan"),
            "application/json",
            &format!("gaswarm-{id}-{stem}.plan"),
        )
        .await;
        let plan: Value = serde_json::from_str(&plan).expect("a .plan is JSON");
        // The keys QGroundControl's loader requires.
        assert_eq!(plan["fileType"], "Plan");
        assert_eq!(plan["version"], 1);
        assert!(plan["groundStation"].is_string());
        let mission = &plan["mission"];
        assert_eq!(mission["version"], 2);
        assert!(mission["firmwareType"].is_u64());
        assert_eq!(mission["plannedHomePosition"].as_array().unwrap().len(), 3);
        let items = mission["items"].as_array().unwrap();
        assert!(!items.is_empty());
        // UAV i flies on its own layer, 3 m above UAV i - 1.
        let altitude = 25.0 + 3.0 * uav as f64;
        for item in items {
            assert_eq!(item["type"], "SimpleItem", "{item}");
            assert!(item["frame"].is_u64(), "{item}");
            assert!(item["autoContinue"].is_boolean(), "{item}");
            let params = item["params"].as_array().unwrap();
            assert_eq!(params.len(), 7, "{item}");
            assert!(
                params.iter().all(Value::is_number),
                "Mission Planner reads no null: {item}"
            );
            if item["command"] == 16 {
                assert_eq!(params[6], altitude, "at the UAV's altitude: {item}");
            }
        }
        // Take-off to the UAV's altitude, its speed, the waypoints, then it lands.
        assert_eq!(items[0]["command"], 22, "{plan}");
        assert_eq!(items[0]["params"][6], altitude, "{plan}");
        assert_eq!(items[1]["command"], 178, "{plan}");
        assert_eq!(items[1]["params"][1], 4.0, "{plan}");
        assert_eq!(items.last().unwrap()["command"], 21, "{plan}");
        assert_eq!(plan["gaswarm"]["job"], id.as_str());
        assert_eq!(plan["gaswarm"]["label"], "map6 on Earth");
        assert!(
            !plan["geoFence"]["polygons"].as_array().unwrap().is_empty(),
            "a geofence: {plan}"
        );

        let waypoints = export(
            &app,
            &format!("/v1/jobs/{id}/uavs/{uav}/mission.waypoints"),
            "text/plain; charset=utf-8",
            &format!("gaswarm-{id}-{stem}.waypoints"),
        )
        .await;
        let mut lines = waypoints.lines();
        assert_eq!(lines.next(), Some("QGC WPL 110"));
        let rows: Vec<&str> = lines.collect();
        // Home, then the same items as the .plan.
        assert_eq!(rows.len(), items.len() + 1, "{waypoints}");
        for (index, row) in rows.iter().enumerate() {
            let fields: Vec<&str> = row.split('\t').collect();
            assert_eq!(fields.len(), 12, "12 tab-separated fields: {row:?}");
            assert_eq!(fields[0], index.to_string(), "{row:?}");
        }
    }

    let svg = export(
        &app,
        &format!("/v1/jobs/{id}/plan.svg"),
        "image/svg+xml",
        &format!("gaswarm-{id}-plan.svg"),
    )
    .await;
    assert!(svg.contains("<svg"), "{svg}");
    assert_eq!(svg.matches(r#"<polyline class="path""#).count(), 4);

    // KML for Google Earth: a gx:Track per UAV, as many times as positions.
    let kml = export(
        &app,
        &format!("/v1/jobs/{id}/plan.kml"),
        "application/vnd.google-earth.kml+xml",
        &format!("gaswarm-{id}-plan.kml"),
    )
    .await;
    let document = roxmltree::Document::parse(&kml).expect("KML is XML");
    let tracks: Vec<_> = document
        .descendants()
        .filter(|n| n.has_tag_name(("http://www.google.com/kml/ext/2.2", "Track")))
        .collect();
    assert_eq!(tracks.len(), 4, "{kml}");
    for track in tracks {
        let count = |name: &str| {
            track
                .children()
                .filter(|n| n.tag_name().name() == name)
                .count()
        };
        assert!(
            count("when") >= 1 && count("when") == count("coord"),
            "{kml}"
        );
    }

    // One download: every UAV's files, the GeoJSON, the KML and the manifest.
    let response = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/missions.zip")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(response.headers()["content-type"], "application/zip");
    assert!(
        response.headers()["content-disposition"]
            .to_str()
            .unwrap()
            .ends_with(&format!("filename=\"gaswarm-{id}-missions.zip\"")),
    );
    let bytes = response.bytes().await.unwrap();
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes.to_vec())).expect("a ZIP");
    let mut names: Vec<String> = archive
        .file_names()
        .map(|name| name.unwrap().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "manifest.json",
            "plan.geojson",
            "plan.kml",
            "uav-0.plan",
            "uav-0.waypoints",
            "uav-1.plan",
            "uav-1.waypoints",
            "uav-2.plan",
            "uav-2.waypoints",
            "uav-3-delta.plan",
            "uav-3-delta.waypoints"
        ]
    );
    let mut text = String::new();
    std::io::Read::read_to_string(&mut archive.by_name("manifest.json").unwrap(), &mut text)
        .unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(manifest["job"], id.as_str());
    assert_eq!(manifest["label"], "map6 on Earth");
    let uavs = manifest["uavs"].as_array().unwrap();
    assert_eq!(uavs.len(), 4);
    assert_eq!(uavs[3]["vehicle"], "delta");
    assert_eq!(uavs[3]["sysid"], 14);
    for (uav, entry) in uavs.iter().enumerate() {
        assert_eq!(entry["altitude_m"], 25.0 + 3.0 * uav as f64, "{entry}");
        assert_eq!(entry["speed_m_s"], 4.0, "{entry}");
        assert!(entry["flight_time_s"].as_f64().unwrap() > entry["route_s"].as_f64().unwrap());
    }

    // A UAV the plan does not have, and one that is no number.
    let response = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/uavs/4/mission.plan")))
        .send()
        .await
        .unwrap();
    let problem = assert_problem(response, 404, None).await;
    assert!(
        problem["detail"].as_str().unwrap().contains("no UAV 4"),
        "{problem}"
    );
    let response = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/uavs/first/mission.waypoints")))
        .send()
        .await
        .unwrap();
    assert_problem(response, 400, Some("uav")).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_separated_plan_on_one_layer_reports_its_drift_and_keeps_its_margin() {
    let app = spawn_app().await;
    for separation in [0u32, 2] {
        // Two rooms and a door, the swarm in the west one: UAVs cross each other's cells.
        let mut mission = map6_with_geo();
        mission["map"] = json!({ "rows": [
            ".....#.....", ".....#.....", "...........", ".....#.....", ".....#....."
        ] });
        mission["starts"] = json!([[0, 0], [1, 0], [2, 0], [3, 0]]);
        mission["separation_epochs"] = json!(separation);
        mission["flight"]["altitude_step_m"] = json!(0);
        let id = succeeded(&app, &mission).await;
        let job = app.job(&id).await;
        assert_schema("Job", &job);
        // The checker holds the plan to its separation.
        let view = check_result(&job);
        assert_eq!(view.separation_epochs, separation);
        let drift = view.drift.expect("a georeferenced plan reports its drift");
        assert_eq!(drift.separation_epochs, separation);
        // 10 m cells at 4 m/s: 2.5 s an epoch.
        assert_eq!(drift.epoch_s, 2.5);
        assert_eq!(drift.guaranteed_margin_s, f64::from(separation) * 2.5);
        assert_eq!(drift.uavs.len(), 4);
        assert!(
            drift.uavs.iter().any(|uav| uav.margin_s.is_some()),
            "{drift:?}"
        );
        for uav in &drift.uavs {
            assert_eq!(uav.altitude_m, 25.0, "one layer");
            // No margin: no other UAV ever flies a cell of this one's.
            if let Some(margin) = uav.margin_s {
                assert!(
                    margin >= drift.guaranteed_margin_s,
                    "UAV {}: margin {margin} s under the separation's {} s",
                    uav.uav,
                    drift.guaranteed_margin_s
                );
            }
            assert!(uav.expected_drift_s > 0.0);
        }
        assert_eq!(
            drift.warnings.len(),
            drift.uavs.iter().filter(|uav| uav.warning).count()
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_geo_the_geographic_exports_say_geo_is_needed_and_the_svg_is_served() {
    let app = spawn_app().await;
    let id = succeeded(&app, &small_mission(4)).await;
    for path in [
        format!("/v1/jobs/{id}/plan.geojson"),
        format!("/v1/jobs/{id}/uavs/0/mission.plan"),
        format!("/v1/jobs/{id}/uavs/1/mission.waypoints"),
        format!("/v1/jobs/{id}/plan.kml"),
        format!("/v1/jobs/{id}/missions.zip"),
    ] {
        let response = app.client.get(app.url(&path)).send().await.unwrap();
        let problem = assert_problem(response, 409, Some("geo")).await;
        assert_eq!(problem["type"], "urn:gaswarm:problem:geo-missing", "{path}");
        assert_eq!(problem["pointer"], "/geo", "{path}");
    }
    let svg = export(
        &app,
        &format!("/v1/jobs/{id}/plan.svg"),
        "image/svg+xml",
        &format!("gaswarm-{id}-plan.svg"),
    )
    .await;
    assert_eq!(svg.matches(r#"<polyline class="path""#).count(), 2);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_without_a_plan_has_no_exports_and_an_unknown_job_is_not_found() {
    let app = spawn_app().await;
    let mut mission = endless_mission();
    mission["geo"] = json!({ "origin": { "lat": 0, "lon": 0 }, "cell_size_m": 5 });
    let job = app.submit(&mission).await;
    let id = job["id"].as_str().unwrap();
    app.wait_running(id).await;
    for path in [
        format!("/v1/jobs/{id}/plan.svg"),
        format!("/v1/jobs/{id}/plan.geojson"),
        format!("/v1/jobs/{id}/uavs/0/mission.plan"),
    ] {
        let response = app.client.get(app.url(&path)).send().await.unwrap();
        let problem = assert_problem(response, 409, None).await;
        assert_eq!(problem["type"], "urn:gaswarm:problem:no-plan", "{path}");
    }
    app.cancel(id).await;
    app.wait_finished(id).await;

    let response = app
        .client
        .get(app.url("/v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9/plan.svg"))
        .send()
        .await
        .unwrap();
    assert_problem(response, 404, None).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bad_geo_is_refused_naming_the_field() {
    let app = spawn_app().await;
    let mut mission = map6_with_geo();
    mission["geo"]["origin"]["lat"] = json!(91);
    let response = app.post_json("/v1/jobs", &mission).await;
    let problem = assert_problem(response, 422, Some("geo.origin.lat")).await;
    assert_eq!(problem["pointer"], "/geo/origin/lat");
    let mut mission = map6_with_geo();
    mission["geo"]["speed_m_s"] = json!(0);
    let response = app.post_json("/v1/jobs", &mission).await;
    assert_problem(response, 422, Some("geo.speed_m_s")).await;
    // A grid that reaches past 85° (rows run north with a rotation of 180°), and one so large
    // that the tangent plane is off by more than a tenth of a cell: refused, naming geo.
    let mut mission = map6_with_geo();
    mission["geo"] = json!({ "origin": { "lat": 84.9999, "lon": 8.0 }, "cell_size_m": 100, "rotation_deg": 180, "projection_centre": { "lat": 84.9999, "lon": 8.0 } });
    let problem = assert_problem(app.post_json("/v1/jobs", &mission).await, 422, Some("geo")).await;
    assert!(
        problem["detail"].as_str().unwrap().contains("latitude"),
        "{problem}"
    );
    let rows = vec![".".repeat(1000); 1000];
    let mission = json!({ "map": { "rows": rows }, "uavs": 4, "geo": { "origin": { "lat": 60.0, "lon": 8.0 }, "cell_size_m": 10 } });
    let problem = assert_problem(app.post_json("/v1/jobs", &mission).await, 422, Some("geo")).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("projection_centre"),
        "{problem}"
    );
    // Across the antimeridian: accepted, and every longitude of the GeoJSON in range.
    let mut mission = map6_with_geo();
    mission["geo"] = json!({ "origin": { "lat": -16.5, "lon": 179.9995 }, "cell_size_m": 10 });
    let id = succeeded(&app, &mission).await;
    let text = export(
        &app,
        &format!("/v1/jobs/{id}/plan.geojson"),
        "application/geo+json",
        &format!("gaswarm-{id}-plan.geojson"),
    )
    .await;
    let geojson: Value = serde_json::from_str(&text).unwrap();
    let bbox = geojson["bbox"].as_array().unwrap();
    assert!(
        bbox[0].as_f64().unwrap() > bbox[2].as_f64().unwrap(),
        "west > east across the antimeridian: {bbox:?}"
    );
    for lon in text
        .split(['[', ','])
        .filter_map(|t| t.trim().parse::<f64>().ok())
    {
        assert!((-180.0..=180.0).contains(&lon), "{lon}");
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn head_answers_an_export_from_its_headers_without_a_body() {
    let app = spawn_app().await;
    let id = succeeded(&app, &map6_with_geo()).await;
    for (path, content_type) in [
        ("plan.svg", "image/svg+xml"),
        ("missions.zip", "application/zip"),
        ("uavs/0/mission.plan", "application/json"),
    ] {
        let response = app
            .client
            .head(app.url(&format!("/v1/jobs/{id}/{path}")))
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK, "HEAD {path}");
        let got = response.headers()["content-type"]
            .to_str()
            .unwrap()
            .to_owned();
        assert!(got.starts_with(content_type), "HEAD {path}: {got}");
        assert!(response.headers().contains_key("content-disposition"));
        assert!(response.bytes().await.unwrap().is_empty());
    }
    // HEAD of a job without a plan, or of another job, is refused as GET is.
    let head = app
        .client
        .head(app.url("/v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9/plan.svg"))
        .send()
        .await
        .unwrap();
    assert_eq!(head.status(), StatusCode::NOT_FOUND);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_battery_limited_mission_lists_every_uavs_sorties() {
    let app = spawn_app().await;
    // 10 m cells at 4 m/s: 2.5 s an epoch, so 75 s of endurance is 30 epochs and a swap of
    // 6 s takes 3 (rounded up).
    let mut mission = map6_with_geo();
    mission["map"] = json!({ "rows": vec!["........"; 8] });
    mission["uavs"] = json!(2);
    mission["starts"] = json!([[0, 0], [7, 7]]);
    mission.as_object_mut().unwrap().remove("flight");
    mission["endurance_s"] = json!(75);
    mission["swap_s"] = json!(6);
    let id = succeeded(&app, &mission).await;
    let job = app.job(&id).await;
    assert_schema("Job", &job);
    // The checker holds every sortie to its endurance, the swaps, and the UAVs to their
    // starts outside their sorties.
    let view = check_result(&job);
    assert!(view.covered);
    assert_eq!(view.sortie_epochs, vec![30]);
    assert_eq!(view.swap_epochs, Some(3));
    assert!(view.bounds.sortie > 0 && view.lower_bound >= view.bounds.sortie);
    // 62 cells to cover, at most 29 new ones a sortie: some UAV flies two or more.
    assert!(
        view.paths.iter().any(|path| path.sorties.len() >= 2),
        "{view:?}"
    );
    for path in &view.paths {
        assert!(path.sorties.iter().all(|[first, last]| last - first <= 30));
        let last = path.sorties.last().map_or(0, |s| s[1]);
        assert!(last <= view.epochs);
    }
    assert_eq!(
        view.paths
            .iter()
            .filter_map(|p| p.sorties.last())
            .map(|s| s[1])
            .max(),
        Some(view.epochs)
    );

    // The missions ZIP gives one mission per sortie, from take-off to landing on home.
    let response = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/missions.zip")))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let bytes = response.bytes().await.unwrap();
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes.to_vec())).expect("a ZIP");
    let names: Vec<String> = archive
        .file_names()
        .map(|name| name.unwrap().into_owned())
        .collect();
    let mut text = String::new();
    std::io::Read::read_to_string(&mut archive.by_name("manifest.json").unwrap(), &mut text)
        .unwrap();
    let manifest: Value = serde_json::from_str(&text).unwrap();
    for path in &view.paths {
        let entry = &manifest["uavs"][path.uav];
        let sorties = entry["sorties"].as_array().unwrap();
        assert_eq!(sorties.len(), path.sorties.len(), "{entry}");
        assert!(
            !names.contains(&format!("uav-{}.plan", path.uav)),
            "{names:?}"
        );
        for (k, (sortie, [first, last])) in sorties.iter().zip(&path.sorties).enumerate() {
            let plan_file = format!("uav-{}-sortie-{}.plan", path.uav, k + 1);
            assert_eq!(sortie["plan_file"], plan_file.as_str());
            assert!(names.contains(&plan_file), "{names:?}");
            assert!(names.contains(&format!("uav-{}-sortie-{}.waypoints", path.uav, k + 1)));
            assert_eq!(sortie["first_epoch"], *first);
            assert_eq!(sortie["last_epoch"], *last);
            // 2.5 s an epoch.
            assert_eq!(sortie["take_off_s"], f64::from(*first) * 2.5);
            // Each sortie's mission takes off from the UAV's start and lands on it.
            let mut text = String::new();
            std::io::Read::read_to_string(&mut archive.by_name(&plan_file).unwrap(), &mut text)
                .unwrap();
            let plan: Value = serde_json::from_str(&text).unwrap();
            let items = plan["mission"]["items"].as_array().unwrap();
            let (take_off, land) = (items.first().unwrap(), items.last().unwrap());
            assert_eq!(take_off["command"], 22, "{plan}");
            assert_eq!(land["command"], 21, "{plan}");
            let at = |item: &Value| {
                let params = item["params"].as_array().unwrap();
                (params[4].as_f64().unwrap(), params[5].as_f64().unwrap())
            };
            assert_eq!(at(take_off), at(land));
        }
    }
    app.stop().await;
}
