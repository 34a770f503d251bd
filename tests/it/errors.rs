//! Bad input gets a problem naming the field at fault, never a 5xx, and nothing is stored.

use serde_json::{Value, json};

use crate::helpers::{assert_problem, small_mission, spawn_app};

/// A georeference of 10 m cells flown at 4 m/s: 2.5 s an epoch.
fn geo() -> Value {
    json!({ "origin": { "lat": 47.3977, "lon": 8.5456 }, "cell_size_m": 10, "altitude_m": 25, "speed_m_s": 4 })
}

fn mission(patch: impl FnOnce(&mut Value)) -> Value {
    let mut mission = json!({
        "map": { "rows": ["....", ".#..", "...."] },
        "uavs": 2,
        "ga": { "population": 20, "generations": 2 }
    });
    patch(&mut mission);
    mission
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_missions_get_a_problem_that_names_the_field() {
    let app = spawn_app().await;
    let cases: Vec<(&str, Value, u16, &str)> = vec![
        (
            "wrong type",
            mission(|m| m["uavs"] = json!("2")),
            422,
            "uavs",
        ),
        (
            "missing field",
            json!({ "map": { "name": "map1" } }),
            422,
            "uavs",
        ),
        (
            "unknown field",
            mission(|m| m["colour"] = json!("red")),
            422,
            "colour",
        ),
        (
            "unknown GA field",
            mission(|m| m["ga"]["populaton"] = json!(3)),
            422,
            "ga.populaton",
        ),
        (
            "huge number",
            mission(|m| m["uavs"] = json!(1e30)),
            422,
            "uavs",
        ),
        (
            "negative seed",
            mission(|m| m["ga"]["seed"] = json!(-1)),
            422,
            "ga.seed",
        ),
        (
            "ragged rows",
            mission(|m| m["map"]["rows"] = json!(["....", "..."])),
            422,
            "map.rows[1]",
        ),
        (
            "unknown character",
            mission(|m| m["map"]["rows"] = json!(["..x."])),
            422,
            "map.rows[0]",
        ),
        (
            "empty map",
            mission(|m| m["map"]["rows"] = json!([])),
            422,
            "map.rows",
        ),
        (
            "no free cell",
            mission(|m| m["map"]["rows"] = json!(["##"])),
            422,
            "map.rows",
        ),
        (
            "rows and name",
            mission(|m| m["map"]["name"] = json!("map1")),
            422,
            "map",
        ),
        ("no map form", mission(|m| m["map"] = json!({})), 422, "map"),
        (
            "unknown built-in",
            json!({ "map": { "name": "map9" }, "uavs": 1 }),
            422,
            "map.name",
        ),
        (
            "unreachable cells",
            mission(|m| m["map"]["rows"] = json!(["....", ".#..", "#.#.", ".#.."])),
            422,
            "map",
        ),
        ("zero UAVs", mission(|m| m["uavs"] = json!(0)), 422, "uavs"),
        (
            "too many UAVs",
            mission(|m| m["uavs"] = json!(100_000)),
            422,
            "uavs",
        ),
        (
            "start on obstacle",
            mission(|m| m["starts"] = json!([[1, 1]])),
            422,
            "starts[0]",
        ),
        (
            "start out of bounds",
            mission(|m| m["starts"] = json!([[0, 0], [9, 9]])),
            422,
            "starts[1]",
        ),
        (
            "duplicate start",
            mission(|m| m["starts"] = json!([[0, 0], [0, 0]])),
            422,
            "starts[1]",
        ),
        (
            "more starts than UAVs",
            mission(|m| m["starts"] = json!([[0, 0], [0, 1], [0, 2]])),
            422,
            "starts",
        ),
        (
            "bad cell",
            mission(|m| m["starts"] = json!([[0]])),
            422,
            "starts[0]",
        ),
        (
            "population too small",
            mission(|m| m["ga"]["population"] = json!(1)),
            422,
            "ga.population",
        ),
        (
            "rate out of range",
            mission(|m| m["ga"]["mutation_rate"] = json!(1.5)),
            422,
            "ga.mutation_rate",
        ),
        (
            "unknown planner",
            mission(|m| m["planner"] = json!("annealing")),
            422,
            "planner",
        ),
        (
            "return to start with the paper planner",
            mission(|m| {
                m["planner"] = json!("paper");
                m["return_to_start"] = json!(true);
            }),
            422,
            "return_to_start",
        ),
        (
            "a separation with the paper planner",
            mission(|m| {
                m["planner"] = json!("paper");
                m["separation_epochs"] = json!(2);
            }),
            422,
            "separation_epochs",
        ),
        (
            "a separation past its limit",
            mission(|m| m["separation_epochs"] = json!(17)),
            422,
            "separation_epochs",
        ),
        (
            "a negative separation",
            mission(|m| m["separation_epochs"] = json!(-1)),
            422,
            "separation_epochs",
        ),
        (
            "a speed that is not 1/p",
            mission(|m| m["speeds"] = json!([1, 0.3])),
            422,
            "speeds[1]",
        ),
        (
            "more speeds than UAVs",
            mission(|m| m["speeds"] = json!([1, 1, 1, 1, 1, 1, 1, 1, 1])),
            422,
            "speeds",
        ),
        (
            "sorties with the paper planner",
            mission(|m| {
                m["planner"] = json!("paper");
                m["sortie_epochs"] = json!(40);
            }),
            422,
            "sortie_epochs",
        ),
        (
            "a sortie too short to reach a cell and come back",
            mission(|m| m["sortie_epochs"] = json!(3)),
            422,
            "sortie_epochs",
        ),
        (
            "a sortie of one epoch",
            mission(|m| m["sortie_epochs"] = json!(1)),
            422,
            "sortie_epochs",
        ),
        (
            "sortie limits for more UAVs than fly",
            mission(|m| m["sortie_epochs"] = json!([40, 40, 40])),
            422,
            "sortie_epochs",
        ),
        (
            "a sortie limit that is not a number",
            mission(|m| m["sortie_epochs"] = json!("long")),
            422,
            "sortie_epochs",
        ),
        (
            "a swap without a sortie limit",
            mission(|m| m["swap_epochs"] = json!(5)),
            422,
            "swap_epochs",
        ),
        (
            "an endurance in seconds without a georeference",
            mission(|m| m["endurance_s"] = json!(600)),
            422,
            "endurance_s",
        ),
        (
            "an endurance in seconds and in epochs that disagree",
            mission(|m| {
                m["geo"] = geo();
                m["sortie_epochs"] = json!(30);
                // 10 m cells at 4 m/s: 2.5 s an epoch, so 50 s is 20 epochs.
                m["endurance_s"] = json!(50);
            }),
            422,
            "endurance_s",
        ),
        (
            "a swap in seconds and in epochs that disagree",
            mission(|m| {
                m["geo"] = geo();
                m["endurance_s"] = json!(50);
                m["swap_epochs"] = json!(2);
                m["swap_s"] = json!(10);
            }),
            422,
            "swap_s",
        ),
        (
            "a negative endurance in seconds",
            mission(|m| {
                m["geo"] = geo();
                m["endurance_s"] = json!(-5);
            }),
            422,
            "endurance_s",
        ),
        (
            "zero revisit restarts",
            mission(|m| m["revisit"] = json!({ "restarts": 0 })),
            422,
            "revisit.restarts",
        ),
        (
            "long label",
            mission(|m| m["label"] = json!("x".repeat(201))),
            422,
            "label",
        ),
        (
            "negative UAVs",
            mission(|m| m["uavs"] = json!(-1)),
            422,
            "uavs",
        ),
        (
            "fractional UAVs",
            mission(|m| m["uavs"] = json!(2.5)),
            422,
            "uavs",
        ),
        (
            "null UAVs",
            mission(|m| m["uavs"] = json!(null)),
            422,
            "uavs",
        ),
        (
            "rows not an array",
            mission(|m| m["map"]["rows"] = json!("....")),
            422,
            "map.rows",
        ),
        (
            "a row that is a number",
            mission(|m| m["map"]["rows"] = json!(["....", 7])),
            422,
            "map.rows[1]",
        ),
        (
            "map not an object",
            mission(|m| m["map"] = json!("map1")),
            422,
            "map",
        ),
        (
            "negative start",
            mission(|m| m["starts"] = json!([[-1, 0]])),
            422,
            "starts[0][0]",
        ),
        (
            "start with three coordinates",
            mission(|m| m["starts"] = json!([[0, 0, 0]])),
            422,
            "starts[0]",
        ),
        (
            "negative crossover rate",
            mission(|m| m["ga"]["crossover_rate"] = json!(-0.1)),
            422,
            "ga.crossover_rate",
        ),
        (
            "crossover rate above 1",
            mission(|m| m["ga"]["crossover_rate"] = json!(1.01)),
            422,
            "ga.crossover_rate",
        ),
        (
            "negative mutation rate",
            mission(|m| m["ga"]["mutation_rate"] = json!(-1e-9)),
            422,
            "ga.mutation_rate",
        ),
        (
            "a rate that is a string",
            mission(|m| m["ga"]["mutation_rate"] = json!("NaN")),
            422,
            "ga.mutation_rate",
        ),
        (
            "huge population",
            mission(|m| m["ga"]["population"] = json!(1_000_000)),
            422,
            "ga.population",
        ),
        (
            "generations beyond u32",
            mission(|m| m["ga"]["generations"] = json!(5_000_000_000u64)),
            422,
            "ga.generations",
        ),
        (
            "seed beyond u64",
            mission(|m| m["ga"]["seed"] = json!(1e20)),
            422,
            "ga.seed",
        ),
        (
            "zero tournament",
            mission(|m| m["ga"]["tournament_size"] = json!(0)),
            422,
            "ga.tournament_size",
        ),
        (
            "zero max epochs",
            mission(|m| m["ga"]["max_epochs"] = json!(0)),
            422,
            "ga.max_epochs",
        ),
        (
            "ga not an object",
            mission(|m| m["ga"] = json!([20, 2])),
            422,
            "ga",
        ),
        (
            "zero speed",
            mission(|m| m["speeds"] = json!([0])),
            422,
            "speeds[0]",
        ),
        (
            "negative speed",
            mission(|m| m["speeds"] = json!([-0.5])),
            422,
            "speeds[0]",
        ),
        (
            "null planner",
            mission(|m| m["planner"] = json!(null)),
            422,
            "planner",
        ),
        (
            "label that is a number",
            mission(|m| m["label"] = json!(42)),
            422,
            "label",
        ),
        (
            "huge revisit budget",
            mission(|m| m["revisit"] = json!({ "budget": 1u64 << 40 })),
            422,
            "revisit.budget",
        ),
        (
            "revisit population of one",
            mission(|m| m["revisit"] = json!({ "population": 1 })),
            422,
            "revisit.population",
        ),
        (
            "map too large",
            mission(|m| m["map"]["rows"] = json!([".".repeat(1025)])),
            422,
            "map.rows",
        ),
    ];
    assert!(cases.len() >= 40, "the table has {} cases", cases.len());
    for (name, body, status, field) in cases {
        let response = app.post_json("/v1/jobs", &body).await;
        assert_eq!(response.status().as_u16(), status, "{name}");
        let problem = assert_problem(response, status, Some(field)).await;
        assert_eq!(
            problem["type"], "urn:gaswarm:problem:invalid-mission",
            "{name}: {problem}"
        );
        assert!(
            problem["pointer"].as_str().unwrap().starts_with('/'),
            "{name}: {problem}"
        );
    }
    // Nothing was accepted.
    let list: Value = app.get_json("/v1/jobs", reqwest::StatusCode::OK).await;
    assert_eq!(list["items"], json!([]));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_bodies_paths_and_queries_get_problems() {
    let app = spawn_app().await;
    let raw = |body: &'static str, content_type: &'static str| {
        app.client
            .post(app.url("/v1/jobs"))
            .header("content-type", content_type)
            .body(body)
            .send()
    };
    for (body, content_type, status) in [
        ("", "application/json", 400),
        ("{\"uavs\": NaN}", "application/json", 400),
        ("{\"uavs\": 2,}", "application/json", 400),
        ("\u{feff}{}", "application/json", 400),
        ("{}", "application/xml", 415),
        ("{}", "", 415),
    ] {
        let response = raw(body, content_type).await.unwrap();
        assert_problem(response, status, None).await;
    }
    let problem = assert_problem(raw("{", "application/json").await.unwrap(), 400, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:invalid-json");
    let trailing = r#"{"map":{"name":"map1"},"uavs":1} {}"#;
    assert_problem(raw(trailing, "application/json").await.unwrap(), 400, None).await;
    assert_problem(
        raw("uavs=2", "application/x-www-form-urlencoded")
            .await
            .unwrap(),
        415,
        None,
    )
    .await;
    assert_problem(raw("{}", "text/plain").await.unwrap(), 415, None).await;

    let huge = format!("{{\"label\": \"{}\"}}", "x".repeat(2 * 1024 * 1024));
    let response = app
        .client
        .post(app.url("/v1/jobs"))
        .header("content-type", "application/json")
        .body(huge)
        .send()
        .await
        .unwrap();
    // The unread rest of the body leaves the connection unusable; the answer says so.
    assert_eq!(response.headers()["connection"], "close");
    assert_problem(response, 413, None).await;

    let get = |path: &'static str| app.client.get(app.url(path)).send();
    assert_problem(get("/v1/jobs/not-a-uuid").await.unwrap(), 400, Some("id")).await;
    assert_problem(
        get("/v1/jobs/not-a-uuid/events").await.unwrap(),
        400,
        Some("id"),
    )
    .await;
    let unknown = "/v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9";
    let problem = assert_problem(get(unknown).await.unwrap(), 404, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:not-found");
    assert_problem(
        get("/v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9/events")
            .await
            .unwrap(),
        404,
        None,
    )
    .await;
    assert_problem(
        app.cancel("01a2722a-f5a8-72e1-a620-669d3c31beb9").await,
        404,
        None,
    )
    .await;
    assert_problem(get("/v1/jobs?limit=0").await.unwrap(), 400, Some("limit")).await;
    assert_problem(get("/v1/jobs?limit=abc").await.unwrap(), 400, Some("limit")).await;
    assert_problem(
        get("/v1/jobs?status=done").await.unwrap(),
        400,
        Some("status"),
    )
    .await;
    assert_problem(
        get("/v1/jobs?cursor=xyz").await.unwrap(),
        400,
        Some("cursor"),
    )
    .await;
    assert_problem(get("/v1/jobs?sort=asc").await.unwrap(), 400, None).await;
    assert_problem(get("/v1/maps/map9").await.unwrap(), 404, None).await;
    let problem = assert_problem(get("/v2/jobs").await.unwrap(), 404, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:no-route");
    let delete = app.client.delete(app.url("/v1/jobs")).send().await.unwrap();
    assert_problem(delete, 405, None).await;

    // Still serving.
    app.get_json("/healthz", reqwest::StatusCode::OK).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn numbers_in_paths_have_one_spelling_and_labels_no_control_characters() {
    let app = spawn_app().await;
    let id = "0198f0a0-0000-7000-8000-000000000000";
    for uav in ["+1", "01", "-0", "00"] {
        let path = format!("/v1/jobs/{id}/uavs/{uav}/mission.plan");
        let response = app.client.get(app.url(&path)).send().await.unwrap();
        assert_problem(response, 400, Some("uav")).await;
    }
    // The plain spelling reaches the lookup: no such job.
    let path = format!("/v1/jobs/{id}/uavs/0/mission.plan");
    let response = app.client.get(app.url(&path)).send().await.unwrap();
    assert_problem(response, 404, None).await;

    for label in ["red \u{1b}[31malert", "two\nlines", "tab\there", "nul\u{0}"] {
        let mut mission = small_mission(1);
        mission["label"] = json!(label);
        let response = app.post_json("/v1/jobs", &mission).await;
        assert_problem(response, 422, Some("label")).await;
    }
    let listed = app.get_json("/v1/jobs", reqwest::StatusCode::OK).await;
    assert_eq!(listed["items"].as_array().unwrap().len(), 0, "{listed}");
    app.stop().await;
}
