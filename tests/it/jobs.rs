//! Submit, poll, check the plan; determinism; cancel; list and pagination; a full queue.

use reqwest::StatusCode;
use serde_json::{Value, json};

use crate::helpers::{
    assert_problem, assert_schema, check_result, endless_mission, small_mission, spawn_app,
    spawn_app_with,
};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_submitted_mission_succeeds_with_a_plan_the_checker_accepts() {
    let app = spawn_app().await;
    let job = app.submit(&small_mission(3)).await;
    assert_eq!(job["status"], "queued");
    assert_eq!(job["label"], "small");
    assert_eq!(job["request"]["planner"], "paper");
    assert!(job["result"].is_null());
    let id = job["id"].as_str().unwrap();

    let job = app.wait_finished(id).await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 1);
    assert!(job["started_at"].is_string() && job["finished_at"].is_string());
    assert!(job["error"].is_null());
    let plan = check_result(&job);
    assert_eq!(plan.uavs, 2);
    assert_eq!(plan.stats.seed, 3);
    assert_eq!(job["progress"]["generation"], plan.stats.generations);
    assert_eq!(job["progress"]["evaluations"], plan.stats.evaluations);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_default_revisit_planner_covers_a_map_the_paper_rules_cannot() {
    let app = spawn_app().await;
    // One UAV cannot cover map 2 without re-entering cells; the revisit planner can, and
    // flies back home when asked, the slower UAV moving every second epoch.
    for (uavs, extra) in [
        (1, json!({})),
        (2, json!({ "return_to_start": true, "speeds": [1, 0.5] })),
    ] {
        let mut mission = json!({ "map": { "name": "map2" }, "uavs": uavs });
        for (key, value) in extra.as_object().unwrap() {
            mission[key] = value.clone();
        }
        let job = app.submit(&mission).await;
        assert_eq!(job["request"]["planner"], "revisit");
        let job = app.wait_finished(job["id"].as_str().unwrap()).await;
        assert_eq!(job["status"], "succeeded", "{job}");
        let plan = check_result(&job);
        assert!(plan.covered, "{job}");
        assert_eq!(plan.planner, "revisit");
        if uavs == 1 {
            // The proven revisit optimum of map 2 with one UAV.
            assert_eq!(plan.epochs, 23);
        } else {
            assert!(plan.return_to_start);
            assert_eq!(plan.periods, vec![1, 2]);
        }
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_builtin_map_with_explicit_starts_plans_from_those_starts() {
    let app = spawn_app().await;
    let mission = json!({
        "map": { "name": "map2" },
        "uavs": 3,
        "starts": [[2, 2], [0, 4]],
        "ga": { "population": 40, "generations": 10, "seed": 5 }
    });
    let job = app.submit(&mission).await;
    let job = app.wait_finished(job["id"].as_str().unwrap()).await;
    assert_eq!(job["status"], "succeeded");
    let plan = check_result(&job);
    assert_eq!(plan.paths[0].start, [2, 2]);
    assert_eq!(plan.paths[1].start, [0, 4]);
    assert_eq!(plan.paths.len(), 3);
    app.stop().await;
}

/// The paths of a finished job's plan (its timing aside).
fn paths(job: &Value) -> (Value, Value) {
    (
        job["result"]["paths"].clone(),
        job["result"]["epochs"].clone(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_same_request_and_seed_give_the_same_paths_on_one_or_two_workers() {
    let one = spawn_app_with(|s| s.jobs.workers = 1).await;
    // Two threads for one job: its par_iter really runs on both.
    let two = spawn_app_with(|s| {
        s.jobs.workers = 2;
        s.jobs.parallel_jobs = Some(1);
    })
    .await;
    let mission = json!({
        "map": { "name": "map3" },
        "uavs": 2,
        "ga": { "population": 60, "generations": 15, "seed": 11 }
    });
    let a = one.submit(&mission).await;
    let b = two.submit(&mission).await;
    let c = two.submit(&mission).await;
    let a = one.wait_finished(a["id"].as_str().unwrap()).await;
    let b = two.wait_finished(b["id"].as_str().unwrap()).await;
    let c = two.wait_finished(c["id"].as_str().unwrap()).await;
    assert_eq!(a["status"], "succeeded");
    assert_eq!(paths(&a), paths(&b));
    assert_eq!(paths(&b), paths(&c));
    assert_eq!(
        a["result"]["stats"]["evaluations"],
        b["result"]["stats"]["evaluations"]
    );

    let other_seed = json!({
        "map": { "name": "map3" },
        "uavs": 2,
        "ga": { "population": 60, "generations": 15, "seed": 12 }
    });
    let d = two.submit(&other_seed).await;
    let d = two.wait_finished(d["id"].as_str().unwrap()).await;
    assert_eq!(d["result"]["stats"]["seed"], 12);
    one.stop().await;
    two.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_running_job_keeps_its_best_plan_so_far() {
    let app = spawn_app().await;
    let job = app.submit(&endless_mission()).await;
    let id = job["id"].as_str().unwrap();
    app.wait_running(id).await;

    let response = app.cancel(id).await;
    let status = response.status();
    let body: Value = response.json().await.unwrap();
    assert_schema("Job", &body);
    // 202 while it stops; 200 if it already had.
    assert!(
        status == StatusCode::ACCEPTED || status == StatusCode::OK,
        "{status} {body}"
    );
    assert_eq!(body["cancel_requested"], true);

    let job = app.wait_finished(id).await;
    assert_eq!(job["status"], "cancelled", "{job}");
    assert_eq!(job["result"]["stats"]["stop_reason"], "cancelled");
    let plan = check_result(&job);
    assert!(plan.stats.generations >= 1);
    assert!(plan.stats.generations < 1_000_000);

    // Idempotent: a second cancel answers the same cancelled job.
    let again = app.cancel(id).await;
    assert_eq!(again.status(), StatusCode::OK);
    let again: Value = again.json().await.unwrap();
    assert_eq!(again["status"], "cancelled");
    assert_eq!(again["result"], job["result"]);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_queued_job_is_cancelled_at_once_and_a_finished_one_cannot_be() {
    let app = spawn_app_with(|s| s.jobs.workers = 1).await;
    let running = app.submit(&endless_mission()).await;
    let running_id = running["id"].as_str().unwrap();
    app.wait_running(running_id).await;
    let queued = app.submit(&small_mission(1)).await;
    let queued_id = queued["id"].as_str().unwrap();

    let response = app.cancel(queued_id).await;
    assert_eq!(response.status(), StatusCode::OK);
    let job: Value = response.json().await.unwrap();
    assert_schema("Job", &job);
    assert_eq!(job["status"], "cancelled");
    assert!(job["result"].is_null());
    assert!(job["started_at"].is_null());

    app.cancel(running_id).await;
    assert_eq!(app.wait_finished(running_id).await["status"], "cancelled");

    let done = app.submit(&small_mission(2)).await;
    let done_id = done["id"].as_str().unwrap();
    assert_eq!(app.wait_finished(done_id).await["status"], "succeeded");
    let problem = assert_problem(app.cancel(done_id).await, 409, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:job-finished");
    // The cancelled queued job never ran.
    assert_eq!(app.job(queued_id).await["attempts"], 0);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_queue_answers_503_with_retry_after_and_stores_nothing() {
    let app = spawn_app_with(|s| {
        s.jobs.workers = 1;
        s.jobs.queue_capacity = 1;
    })
    .await;
    let running = app.submit(&endless_mission()).await;
    let running_id = running["id"].as_str().unwrap();
    app.wait_running(running_id).await;
    let waiting = app.submit(&small_mission(1)).await;

    let response = app.post_json("/v1/jobs", &small_mission(2)).await;
    assert_eq!(response.headers().get("retry-after").unwrap(), "5");
    let problem = assert_problem(response, 503, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:queue-full");
    let list = app.get_json("/v1/jobs", StatusCode::OK).await;
    assert_eq!(list["items"].as_array().unwrap().len(), 2);

    app.cancel(waiting["id"].as_str().unwrap()).await;
    app.cancel(running_id).await;
    app.wait_finished(running_id).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_list_pages_newest_first_and_filters_by_status() {
    let app = spawn_app_with(|s| s.jobs.workers = 1).await;
    let blocker = app.submit(&endless_mission()).await;
    let blocker_id = blocker["id"].as_str().unwrap().to_owned();
    let mut ids = vec![blocker_id.clone()];
    for seed in 0..4 {
        ids.push(
            app.submit(&small_mission(seed)).await["id"]
                .as_str()
                .unwrap()
                .to_owned(),
        );
    }
    let newest_first: Vec<String> = ids.iter().rev().cloned().collect();

    let mut seen = Vec::new();
    let mut path = "/v1/jobs?limit=2".to_owned();
    let mut pages = 0;
    loop {
        let page = app.get_json(&path, StatusCode::OK).await;
        assert_schema("JobList", &page);
        pages += 1;
        for item in page["items"].as_array().unwrap() {
            seen.push(item["id"].as_str().unwrap().to_owned());
        }
        match page["next_cursor"].as_str() {
            Some(cursor) => path = format!("/v1/jobs?limit=2&cursor={cursor}"),
            None => break,
        }
    }
    assert_eq!(seen, newest_first);
    assert_eq!(pages, 3);

    app.cancel(&ids[4]).await;
    let cancelled = app
        .get_json("/v1/jobs?status=cancelled", StatusCode::OK)
        .await;
    assert_schema("JobList", &cancelled);
    let cancelled: Vec<&str> = cancelled["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["id"].as_str().unwrap())
        .collect();
    assert_eq!(cancelled, vec![ids[4].as_str()]);
    let running = app
        .get_json("/v1/jobs?status=running", StatusCode::OK)
        .await;
    assert_eq!(running["items"][0]["id"], blocker_id.as_str());

    app.cancel(&blocker_id).await;
    for id in &ids[1..4] {
        assert_eq!(app.wait_finished(id).await["status"], "succeeded");
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_long_jobs_on_two_workers_both_make_progress() {
    // Each job has its own pool: neither can be swallowed by the other's par_iter waits.
    let app = spawn_app().await;
    let a = app.submit(&endless_mission()).await;
    let b = app.submit(&endless_mission()).await;
    let (a, b) = (a["id"].as_str().unwrap(), b["id"].as_str().unwrap());
    for id in [a, b] {
        app.wait_for_job(id, |job| {
            job["progress"]["generation"]
                .as_u64()
                .is_some_and(|g| g >= 3)
        })
        .await;
    }
    let list = app
        .get_json("/v1/jobs?status=running", StatusCode::OK)
        .await;
    assert_eq!(list["items"].as_array().unwrap().len(), 2);
    for id in [a, b] {
        app.cancel(id).await;
        assert_eq!(app.wait_finished(id).await["status"], "cancelled");
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_smallest_accepted_settings_plan() {
    let app = spawn_app().await;
    // The decoder GA of the revisit planner takes its tournament and elites from the
    // population it is given, so the smallest accepted population plans too.
    for mission in [
        json!({ "map": { "name": "map5" }, "uavs": 2, "revisit": { "population": 2, "restarts": 1 } }),
        json!({ "map": { "name": "map1" }, "uavs": 1, "revisit": { "population": 3, "restarts": 1, "budget": 0, "generations": 0 } }),
        json!({ "map": { "name": "map3" }, "uavs": 3, "planner": "paper", "ga": { "population": 2, "generations": 1, "tournament_size": 2, "elites": 1 } }),
    ] {
        let job = app.submit(&mission).await;
        let job = app.wait_finished(job["id"].as_str().unwrap()).await;
        assert_eq!(job["status"], "succeeded", "{mission}: {job}");
        check_result(&job);
    }
    app.stop().await;
}
