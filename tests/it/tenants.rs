//! Tokens are tenants: each token's jobs are its own client's, an admin token sees all, and
//! one client can neither fill the queue nor starve another.

use reqwest::StatusCode;
use serde_json::Value;

use crate::helpers::{TestApp, assert_problem, endless_mission, small_mission, spawn_app_with};

fn tokens(lines: &[&str]) -> Vec<gaswarm::config::ApiToken> {
    lines
        .iter()
        .map(|line| gaswarm::config::ApiToken::from_line(line).unwrap())
        .collect()
}

/// The same server, as the client of `token`.
fn as_client(app: &TestApp, token: &str) -> TestApp {
    let mut client = TestApp::attach(app.base.clone(), app.data_dir.clone());
    client.use_token(token);
    client
}

fn ids(list: &Value) -> Vec<String> {
    list["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|job| job["id"].as_str().unwrap().to_owned())
        .collect()
}

/// Asserts a refusal a client should retry later: the status, `Retry-After`, the problem
/// type, and a detail that names the flag to change.
async fn assert_refused(response: reqwest::Response, status: u16, kind: &str, flag: &str) -> Value {
    assert!(response.headers().contains_key("retry-after"));
    let problem = assert_problem(response, status, None).await;
    assert_eq!(problem["type"], format!("urn:gaswarm:problem:{kind}"));
    assert!(
        problem["detail"].as_str().unwrap().contains(flag),
        "{problem}"
    );
    problem
}

async fn status_of(client: &TestApp, path: &str) -> u16 {
    client
        .client
        .get(client.url(path))
        .send()
        .await
        .unwrap()
        .status()
        .as_u16()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_sees_and_cancels_only_its_own_jobs_and_an_admin_sees_all() {
    let app = spawn_app_with(|s| {
        s.api_tokens = tokens(&[
            "alpha alpha-secret",
            "beta beta-secret",
            "ops ops-secret admin",
            "unnamed-secret",
        ]);
    })
    .await;
    let alpha = as_client(&app, "alpha-secret");
    let beta = as_client(&app, "beta-secret");
    let ops = as_client(&app, "ops-secret");
    let unnamed = as_client(&app, "unnamed-secret");

    let mine = alpha.submit(&small_mission(3)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    alpha.wait_finished(&mine).await;
    assert_eq!(
        ids(&alpha.get_json("/v1/jobs", StatusCode::OK).await),
        std::slice::from_ref(&mine)
    );
    // Every read, export, stream and cancel of another client's job: as if it did not exist.
    for other in [&beta, &unnamed] {
        assert!(ids(&other.get_json("/v1/jobs", StatusCode::OK).await).is_empty());
        assert!(
            ids(&other
                .get_json("/v1/jobs?status=succeeded", StatusCode::OK)
                .await)
            .is_empty()
        );
        for path in [
            format!("/v1/jobs/{mine}"),
            format!("/v1/jobs/{mine}/plan.svg"),
            format!("/v1/jobs/{mine}/plan.geojson"),
            format!("/v1/jobs/{mine}/uavs/0/mission.waypoints"),
            format!("/v1/jobs/{mine}/events"),
        ] {
            let response = other.client.get(other.url(&path)).send().await.unwrap();
            let problem = assert_problem(response, 404, None).await;
            assert_eq!(problem["type"], "urn:gaswarm:problem:not-found", "{path}");
        }
        assert_problem(other.cancel(&mine).await, 404, None).await;
    }
    // The operator sees it, and its owner can still read it.
    assert_eq!(
        ids(&ops.get_json("/v1/jobs", StatusCode::OK).await),
        std::slice::from_ref(&mine)
    );
    assert_eq!(ops.job(&mine).await["status"], "succeeded");
    assert_eq!(
        status_of(&alpha, &format!("/v1/jobs/{mine}/plan.svg")).await,
        200
    );

    // A running job of beta: alpha cannot stop it, the operator can.
    let theirs = beta.submit(&endless_mission()).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    beta.wait_running(&theirs).await;
    assert_problem(alpha.cancel(&theirs).await, 404, None).await;
    assert_eq!(beta.job(&theirs).await["status"], "running");
    // 202 while it stops, or 200 when it stopped before the answer was made.
    let stopped = ops.cancel(&theirs).await.status();
    assert!(
        [StatusCode::ACCEPTED, StatusCode::OK].contains(&stopped),
        "{stopped}"
    );
    assert_eq!(beta.wait_finished(&theirs).await["status"], "cancelled");
    let all = ids(&ops.get_json("/v1/jobs", StatusCode::OK).await);
    assert_eq!(all, [theirs.clone(), mine.clone()]);
    assert_eq!(
        ids(&beta.get_json("/v1/jobs", StatusCode::OK).await),
        [theirs]
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_can_neither_fill_the_queue_nor_starve_another() {
    let app = spawn_app_with(|s| {
        s.api_tokens = tokens(&["alpha alpha-secret", "beta beta-secret"]);
        s.jobs.workers = 1;
        s.jobs.max_queued_per_client = 2;
        s.max_event_streams_per_client = 1;
    })
    .await;
    let alpha = as_client(&app, "alpha-secret");
    let beta = as_client(&app, "beta-secret");
    let id = |job: Value| job["id"].as_str().unwrap().to_owned();

    // alpha's first job runs on the only worker; two more wait, a third is refused.
    let a1 = id(alpha.submit(&endless_mission()).await);
    alpha.wait_running(&a1).await;
    let a2 = id(alpha.submit(&endless_mission()).await);
    let a3 = id(alpha.submit(&endless_mission()).await);
    let refused = alpha.post_json("/v1/jobs", &endless_mission()).await;
    assert_refused(refused, 429, "quota-exceeded", "--max-queued-per-client").await;
    // beta still gets in, behind alpha's two.
    let b1 = id(beta.submit(&endless_mission()).await);

    // One event stream per client: alpha's second is refused, beta's first is not.
    let stream = alpha
        .client
        .get(alpha.url(&format!("/v1/jobs/{a1}/events")))
        .send()
        .await
        .unwrap();
    assert_eq!(stream.status(), StatusCode::OK);
    let second = alpha
        .client
        .get(alpha.url(&format!("/v1/jobs/{a1}/events")))
        .send()
        .await
        .unwrap();
    let problem = assert_problem(second, 429, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:quota-exceeded");
    let beta_stream = beta
        .client
        .get(beta.url(&format!("/v1/jobs/{b1}/events")))
        .send()
        .await
        .unwrap();
    assert_eq!(beta_stream.status(), StatusCode::OK);
    drop((stream, beta_stream));

    // The clients take turns: after alpha's a1 and a2, beta's b1 runs before alpha's a3,
    // though a3 was submitted first.
    alpha.cancel(&a1).await;
    alpha.wait_running(&a2).await;
    assert_eq!(alpha.job(&a3).await["status"], "queued");
    alpha.cancel(&a2).await;
    beta.wait_running(&b1).await;
    assert_eq!(alpha.job(&a3).await["status"], "queued");
    beta.cancel(&b1).await;
    alpha.wait_running(&a3).await;
    alpha.cancel(&a3).await;
    alpha.wait_finished(&a3).await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_past_its_submission_rate_gets_429_and_others_do_not() {
    let app = spawn_app_with(|s| {
        s.api_tokens = tokens(&["alpha alpha-secret", "beta beta-secret"]);
        s.max_submissions_per_minute = std::num::NonZeroU32::new(2);
    })
    .await;
    let alpha = as_client(&app, "alpha-secret");
    let beta = as_client(&app, "beta-secret");
    alpha.submit(&small_mission(1)).await;
    alpha.submit(&small_mission(2)).await;
    let refused = alpha.post_json("/v1/jobs", &small_mission(3)).await;
    let retry: u64 = refused.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..=60).contains(&retry), "{retry}");
    let problem = assert_problem(refused, 429, None).await;
    assert_eq!(problem["type"], "urn:gaswarm:problem:quota-exceeded");
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("--max-submissions-per-minute"),
        "{problem}"
    );
    beta.submit(&small_mission(4)).await;
    // A refused mission is not stored.
    assert_eq!(
        ids(&alpha.get_json("/v1/jobs", StatusCode::OK).await).len(),
        2
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_store_or_disk_refuses_new_jobs_with_507_and_keeps_the_accepted() {
    let app = spawn_app_with(|s| s.jobs.max_store_bytes = 1).await;
    let refused = app.post_json("/v1/jobs", &small_mission(1)).await;
    assert_refused(refused, 507, "storage-full", "--max-store-bytes").await;
    assert!(ids(&app.get_json("/v1/jobs", StatusCode::OK).await).is_empty());
    let dir = app.stop().await;

    // The same store with room: a job is accepted; then a disk "without room" refuses the
    // next, and the accepted job still runs to its end.
    let dir = dir.unwrap();
    let app = crate::helpers::spawn_app_in(dir.path(), |_| {}).await;
    let id = app.submit(&small_mission(2)).await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    app.wait_finished(&id).await;
    app.stop().await;
    let app = crate::helpers::spawn_app_in(dir.path(), |s| {
        s.jobs.min_free_disk_bytes = u64::MAX;
    })
    .await;
    let problem = assert_problem(
        app.post_json("/v1/jobs", &small_mission(3)).await,
        507,
        None,
    )
    .await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("--min-free-disk"),
        "{problem}"
    );
    assert_eq!(app.job(&id).await["status"], "succeeded");
    app.stop().await;
}
