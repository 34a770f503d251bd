//! Idempotent submission, bearer tokens, work limits, the wall-time limit and retention.

use std::time::Duration;

use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::helpers::{
    assert_problem, assert_schema, check_result, endless_mission, small_mission, spawn_app_with,
};

async fn post_with_key(
    app: &crate::helpers::TestApp,
    key: &str,
    body: &Value,
) -> reqwest::Response {
    app.client
        .post(app.url("/v1/jobs"))
        .header("idempotency-key", key)
        .json(body)
        .send()
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_idempotency_key_gives_one_job_per_body() {
    let app = spawn_app_with(|_| {}).await;
    let mission = small_mission(3);
    let first = post_with_key(&app, "\"order-7\"", &mission).await;
    assert_eq!(first.status(), StatusCode::ACCEPTED);
    let first: Value = first.json().await.unwrap();
    assert_schema("Job", &first);
    let id = first["id"].as_str().unwrap();

    // The same key, quoted or bare, with the same body (other spacing): the same job.
    for key in ["\"order-7\"", "order-7"] {
        let again = post_with_key(&app, key, &mission).await;
        assert_eq!(again.status(), StatusCode::OK, "{key}");
        assert_eq!(
            again.headers()["location"].to_str().unwrap(),
            format!("/v1/jobs/{id}")
        );
        assert_eq!(again.headers()["idempotent-replayed"], "true");
        let again: Value = again.json().await.unwrap();
        assert_schema("Job", &again);
        assert_eq!(again["id"], id);
    }
    // The same key with another body: refused, naming the conflict.
    let other = post_with_key(&app, "order-7", &small_mission(4)).await;
    let problem = assert_problem(other, 422, Some("Idempotency-Key")).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:idempotency-conflict");
    assert!(
        problem["detail"].as_str().unwrap().contains(id),
        "{problem}"
    );
    // Bad keys.
    for key in ["\"unterminated", "\"\"", &"k".repeat(256), "\"a\"b\""] {
        let bad = post_with_key(&app, key, &mission).await;
        assert_problem(bad, 400, Some("Idempotency-Key")).await;
    }
    // A new key is a new job; only two jobs exist.
    app.submit(&mission).await;
    let list = app.get_json("/v1/jobs", StatusCode::OK).await;
    assert_eq!(list["items"].as_array().unwrap().len(), 2);
    app.wait_finished(id).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn finished_jobs_and_their_keys_expire_after_the_retention() {
    let app = spawn_app_with(|s| {
        s.jobs.retention = Some(Duration::from_millis(1));
        s.jobs.retention_interval = Duration::from_millis(20);
    })
    .await;
    let mission = small_mission(5);
    let job: Value = post_with_key(&app, "daily", &mission)
        .await
        .json()
        .await
        .unwrap();
    let id = job["id"].as_str().unwrap().to_owned();
    app.wait_until(|| async {
        app.client
            .get(app.url(&format!("/v1/jobs/{id}")))
            .send()
            .await
            .is_ok_and(|r| r.status() == StatusCode::NOT_FOUND)
    })
    .await;
    // The key went with its job: it makes a new one.
    let again = post_with_key(&app, "daily", &mission).await;
    assert_eq!(again.status(), StatusCode::ACCEPTED);
    let again: Value = again.json().await.unwrap();
    assert_ne!(again["id"], json!(id));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_past_its_wall_time_fails_with_its_best_plan() {
    let app = spawn_app_with(|s| s.jobs.job_timeout = Some(Duration::from_millis(300))).await;
    let id = app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "failed", "{job}");
    assert_eq!(job["error"]["type"], "urn:gaswarm:problem:job-timeout");
    assert!(
        job["error"]["detail"]
            .as_str()
            .unwrap()
            .contains("--job-timeout")
    );
    assert_schema("Plan", &job["result"]);
    assert!(job["result"]["stats"]["generations"].as_u64().unwrap() >= 1);
    app.stop().await;
}

/// The time limit is the feature here, so its bound is asserted: the run lasts at least the
/// limit (the search was not cut short) and ends long before the job's wall-time limit
/// (generous slack for a loaded machine).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mission_past_its_time_limit_succeeds_with_its_best_plan() {
    let app = spawn_app_with(|s| s.jobs.job_timeout = Some(Duration::from_secs(600))).await;
    let mut mission = endless_mission();
    mission["time_limit_s"] = json!(1.5);
    let id = app.submit(&mission).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["error"], Value::Null, "{job}");
    assert_schema("Plan", &job["result"]);
    let view = check_result(&job);
    assert_eq!(job["result"]["stats"]["stop_reason"], "time_limit", "{job}");
    assert!(view.stats.generations >= 1, "{job}");
    // The job's own timestamps: the limit's timer starts after `started_at` is written and
    // a moment before the planner's clock on the pool, so `elapsed_ms` may be a little less.
    let millis = |field: &str| {
        humantime::parse_rfc3339(job[field].as_str().unwrap())
            .unwrap()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_millis()
    };
    let ran = millis("finished_at") - millis("started_at");
    assert!(ran >= 1500, "{ran} ms: {job}");
    assert!(ran < 100_000, "{ran} ms: {job}");
    assert!(view.stats.time_to_best_ms <= view.stats.elapsed_ms, "{job}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn budgets_out_of_range_are_refused_naming_them() {
    let app = spawn_app_with(|s| s.limits.max_time_limit = Duration::from_secs(10)).await;
    let with = |field: &str, value: Value| {
        let mut mission = small_mission(1);
        mission[field] = value;
        mission
    };
    let response = app
        .post_json("/v1/jobs", &with("time_limit_s", json!(10.5)))
        .await;
    let problem = assert_problem(response, 422, Some("time_limit_s")).await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(detail.contains("--max-time-limit"), "{problem}");
    assert!(detail.contains("at most 10 s"), "{problem}");
    for bad in [json!(0), json!(-1)] {
        let response = app.post_json("/v1/jobs", &with("time_limit_s", bad)).await;
        assert_problem(response, 422, Some("time_limit_s")).await;
    }
    for bad in [json!(-0.5), json!(1000.5)] {
        let response = app
            .post_json("/v1/jobs", &with("target_gap_pct", bad))
            .await;
        assert_problem(response, 422, Some("target_gap_pct")).await;
    }
    // At the limit it is accepted, and a small mission ends by itself, well before it.
    let mut mission = with("time_limit_s", json!(10));
    mission["target_gap_pct"] = json!(5);
    let id = app.submit(&mission).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let job = app.wait_finished(&id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    check_result(&job);
    assert_ne!(job["result"]["stats"]["stop_reason"], "time_limit", "{job}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bearer_tokens_guard_v1_and_leave_health_open() {
    let mut app = spawn_app_with(|s| {
        s.api_tokens = vec!["first-token".parse().unwrap(), "second".parse().unwrap()];
    })
    .await;
    let check_401 = |response: reqwest::Response| async move {
        let challenge = response
            .headers()
            .get("www-authenticate")
            .map(|v| v.to_str().unwrap().to_owned());
        assert!(challenge.unwrap().starts_with("Bearer"));
        let problem = assert_problem(response, 401, None).await;
        assert_eq!(problem["type"], "urn:gaswarm:problem:unauthorized");
    };
    for path in ["/v1/jobs", "/v1/maps", "/v1/maps/map1", "/metrics"] {
        check_401(app.client.get(app.url(path)).send().await.unwrap()).await;
        for wrong in ["Bearer first-toke", "Bearer first-token2", "Basic Zmlyc3Q="] {
            let response = app
                .client
                .get(app.url(path))
                .header("authorization", wrong)
                .send()
                .await
                .unwrap();
            check_401(response).await;
        }
    }
    check_401(app.post_json("/v1/jobs", &small_mission(1)).await).await;
    app.get_json("/healthz", StatusCode::OK).await;
    app.get_json("/readyz", StatusCode::OK).await;
    // Nothing was accepted without a token.
    app.use_token("second");
    let list = app.get_json("/v1/jobs", StatusCode::OK).await;
    assert_eq!(list["items"], json!([]));
    app.use_token("first-token");
    let id = app.submit(&small_mission(2)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_finished(&id).await;
    let metrics = app.client.get(app.url("/metrics")).send().await.unwrap();
    assert_eq!(metrics.status(), StatusCode::OK);
    // Idempotency keys are scoped by token: another client's key is its own.
    let mission = small_mission(6);
    let mine = post_with_key(&app, "shared-key", &mission).await;
    assert_eq!(mine.status(), StatusCode::ACCEPTED);
    let again = post_with_key(&app, "shared-key", &mission).await;
    assert_eq!(again.status(), StatusCode::OK);
    app.use_token("second");
    let theirs = post_with_key(&app, "shared-key", &mission).await;
    assert_eq!(theirs.status(), StatusCode::ACCEPTED);
    app.stop().await;

    let app = spawn_app_with(|s| {
        s.api_tokens = vec!["t".parse().unwrap()];
        s.metrics_public = true;
    })
    .await;
    let metrics = app.client.get(app.url("/metrics")).send().await.unwrap();
    assert_eq!(metrics.status(), StatusCode::OK);
    check_401(app.client.get(app.url("/v1/jobs")).send().await.unwrap()).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_work_limit_is_configurable_and_named() {
    let app = spawn_app_with(|s| {
        s.limits.max_side = 8;
        s.limits.max_free_cells = 30;
        s.limits.max_uavs = 3;
        s.limits.max_population = 100;
        s.limits.max_generations = 50;
        s.limits.max_evaluations = 20 * 40 * 19;
    })
    .await;
    let base = |patch: &dyn Fn(&mut Value)| {
        let mut mission = json!({
            "map": { "rows": [".....", "..#..", ".....", "....."] },
            "uavs": 2,
            "planner": "paper",
            "ga": { "population": 20, "generations": 10 }
        });
        patch(&mut mission);
        mission
    };
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            base(&|m| m["map"]["rows"] = json!([".........", "........."])),
            "map",
            "--max-map-side",
        ),
        (
            base(&|m| m["map"]["rows"] = json!(vec!["........"; 4])),
            "map",
            "--max-free-cells",
        ),
        (base(&|m| m["uavs"] = json!(4)), "uavs", "--max-uavs"),
        (
            base(&|m| m["ga"]["population"] = json!(101)),
            "ga.population",
            "--max-population",
        ),
        (
            base(&|m| m["ga"]["generations"] = json!(51)),
            "ga.generations",
            "--max-generations",
        ),
        (
            base(&|m| m["ga"] = json!({ "population": 20, "generations": 41 })),
            "ga.generations",
            "--max-evaluations",
        ),
    ];
    for (mission, field, flag) in cases {
        let response = app.post_json("/v1/jobs", &mission).await;
        let problem = assert_problem(response, 422, Some(field)).await;
        assert!(
            problem["detail"].as_str().unwrap().contains(flag),
            "{problem}"
        );
    }
    // At the limits it is accepted.
    let id = app
        .submit(&base(&|m| {
            m["ga"] = json!({ "population": 20, "generations": 40 })
        }))
        .await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_finished(&id).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn event_streams_beyond_the_limit_get_429() {
    let app = spawn_app_with(|s| s.max_event_streams = 1).await;
    let id = app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let events = format!("/v1/jobs/{id}/events");
    let open = app.client.get(app.url(&events)).send().await.unwrap();
    assert_eq!(open.status(), StatusCode::OK);
    let refused = app.client.get(app.url(&events)).send().await.unwrap();
    assert!(refused.headers().contains_key("retry-after"));
    let problem = assert_problem(refused, 429, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:too-many-streams");
    // Closing the stream frees its slot.
    drop(open);
    app.wait_until(|| async {
        app.client
            .get(app.url(&events))
            .send()
            .await
            .is_ok_and(|r| r.status() == StatusCode::OK)
    })
    .await;
    app.cancel(&id).await;
    app.wait_finished(&id).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mission_past_the_memory_limit_is_refused_naming_it() {
    let app = spawn_app_with(|s| s.limits.max_job_memory = 64 * gaswarm::wire::MIB).await;
    let crowded = |uavs: u32| {
        json!({
            "map": { "rows": vec![".".repeat(100); 100] },
            "uavs": uavs,
            "planner": "greedy"
        })
    };
    // 200 UAVs on 10,000 free cells: about 80 MiB by the estimate.
    let response = app.post_json("/v1/jobs", &crowded(200)).await;
    let problem = assert_problem(response, 422, Some("uavs")).await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(detail.contains("--max-job-memory"), "{problem}");
    assert!(detail.contains("at most 64 MiB"), "{problem}");
    // 100 UAVs: about 50 MiB, accepted and planned.
    let id = app.submit(&crowded(100)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    assert_eq!(app.wait_finished(&id).await["status"], "succeeded");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_waits_queued_while_the_running_ones_fill_the_memory_budget() {
    // Each endless mission is estimated at 17 MiB (the 16 MiB every job is charged, and its
    // arrays): a budget of 30 MiB holds one of them, though two worker slots are free.
    let app = spawn_app_with(|s| s.jobs.memory_budget_mib = Some(30)).await;
    let first = app.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_running(&first).await;
    let mut second = endless_mission();
    second["ga"]["seed"] = json!(2);
    let second = app.submit(&second).await["id"].as_str().unwrap().to_owned();
    // While the first has run twenty more generations, the second has stayed queued.
    app.wait_for_job(&first, |job| {
        job["progress"]["generation"]
            .as_u64()
            .is_some_and(|g| g >= 20)
    })
    .await;
    assert_eq!(app.job(&second).await["status"], "queued");
    // Once the first ends, its memory goes to the second.
    assert!(app.cancel(&first).await.status().is_success());
    assert_eq!(app.wait_finished(&first).await["status"], "cancelled");
    app.wait_running(&second).await;
    assert!(app.cancel(&second).await.status().is_success());
    assert_eq!(app.wait_finished(&second).await["status"], "cancelled");
    app.stop().await;
}
