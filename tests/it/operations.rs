//! Maps, health, readiness, metrics, request ids and CORS.

use reqwest::StatusCode;

use crate::helpers::{assert_schema, small_mission, spawn_app, spawn_app_with};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn maps_health_readiness_and_metrics_answer() {
    let app = spawn_app().await;
    let maps = app.get_json("/v1/maps", StatusCode::OK).await;
    assert_schema("MapList", &maps);
    assert_eq!(maps["items"].as_array().unwrap().len(), 6);
    let map6 = app.get_json("/v1/maps/map6", StatusCode::OK).await;
    assert_schema("Map", &map6);
    assert_eq!(
        (map6["height"].as_u64(), map6["free_cells"].as_u64()),
        (Some(9), Some(60))
    );

    assert_schema("Health", &app.get_json("/healthz", StatusCode::OK).await);
    let ready = app.get_json("/readyz", StatusCode::OK).await;
    assert_schema("Ready", &ready);
    assert_eq!(ready["workers"], 2);

    let job = app.submit(&small_mission(1)).await;
    let id = job["id"].as_str().unwrap();
    app.wait_finished(id).await;
    let response = app.client.get(app.url("/metrics")).send().await.unwrap();
    assert!(
        response.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/plain")
    );
    let text = response.text().await.unwrap();
    for line in [
        "gaswarm_jobs{status=\"succeeded\"} 1",
        "gaswarm_queue_depth 0",
        "gaswarm_jobs_finished_total{status=\"succeeded\"} 1",
        "gaswarm_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"202\"} 1",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing {line:?} in\n{text}"
        );
    }
    assert!(text.contains("gaswarm_http_request_duration_seconds_bucket{method=\"GET\",route=\"/v1/jobs/{id}\",le=\"+Inf\"}"));
    let evaluations: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("gaswarm_evaluations_total "))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(
        evaluations,
        app.job(id).await["result"]["stats"]["evaluations"]
            .as_u64()
            .unwrap()
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_ids_are_kept_or_made() {
    let app = spawn_app().await;
    let response = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "ground-station-42")
        .send()
        .await
        .unwrap();
    assert_eq!(response.headers()["x-request-id"], "ground-station-42");
    let response = app
        .client
        .get(app.url("/v1/jobs/nope"))
        .send()
        .await
        .unwrap();
    assert_eq!(response.headers()["x-request-id"].len(), 36);
    // A huge id is refused with the rest of the oversized head.
    let response = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "a".repeat(400 * 1024))
        .send()
        .await
        .unwrap();
    assert_eq!(
        response.status(),
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE
    );
    // Long, odd or repeated ids are replaced by a made one, never echoed.
    let forged = "x\" level=ERROR msg=\"forged";
    for sent in [forged, "a b", &"b".repeat(65), &"c".repeat(8000)] {
        let response = app
            .client
            .get(app.url("/healthz"))
            .header("x-request-id", sent)
            .send()
            .await
            .unwrap();
        let made = response.headers()["x-request-id"].to_str().unwrap();
        assert_eq!(made.len(), 36, "{made}");
        assert_ne!(made, sent);
    }
    let response = app
        .client
        .get(app.url("/healthz"))
        .header("x-request-id", "one")
        .header("x-request-id", "two")
        .send()
        .await
        .unwrap();
    assert_eq!(response.headers()["x-request-id"].len(), 36);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invented_methods_and_paths_do_not_grow_metrics() {
    let app = spawn_app().await;
    let scrape = || async {
        app.client
            .get(app.url("/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    };
    let series = |text: &str| text.lines().filter(|l| !l.starts_with('#')).count();
    // One request of each kind first, so that every series they can make exists.
    let send = |method: String, path: String| {
        let request = app.client.request(
            reqwest::Method::from_bytes(method.as_bytes()).unwrap(),
            app.url(&path),
        );
        async move { request.send().await.unwrap().status() }
    };
    assert_eq!(
        send("INVENTED".into(), "/healthz".into()).await,
        StatusCode::METHOD_NOT_ALLOWED
    );
    assert_eq!(
        send("INVENTED".into(), "/nowhere".into()).await,
        StatusCode::NOT_FOUND
    );
    let before = scrape().await;
    for idx in 0..100 {
        send(format!("INVENTED{idx}"), "/healthz".into()).await;
        send(format!("X-{idx}"), format!("/nowhere/{idx}")).await;
    }
    let after = scrape().await;
    assert!(!after.contains("INVENTED"), "{after}");
    assert!(
        after.contains("method=\"other\",route=\"unmatched\""),
        "{after}"
    );
    // The only new series is the one /metrics itself adds by being scraped.
    let scrape_series = 2 + 15;
    assert!(
        series(&after) <= series(&before) + scrape_series,
        "{} series before, {} after",
        series(&before),
        series(&after)
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_is_off_by_default_and_allows_only_listed_origins() {
    let closed = spawn_app().await;
    let response = closed
        .client
        .get(closed.url("/v1/maps"))
        .header("origin", "https://dashboard.example")
        .send()
        .await
        .unwrap();
    assert!(
        response
            .headers()
            .get("access-control-allow-origin")
            .is_none()
    );
    closed.stop().await;

    let open =
        spawn_app_with(|s| s.cors_origins = vec!["https://dashboard.example".to_owned()]).await;
    let preflight = open
        .client
        .request(reqwest::Method::OPTIONS, open.url("/v1/jobs"))
        .header("origin", "https://dashboard.example")
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "content-type")
        .send()
        .await
        .unwrap();
    assert_eq!(
        preflight.headers()["access-control-allow-origin"],
        "https://dashboard.example"
    );
    let other = open
        .client
        .get(open.url("/v1/maps"))
        .header("origin", "https://evil.example")
        .send()
        .await
        .unwrap();
    assert!(other.headers().get("access-control-allow-origin").is_none());
    open.stop().await;
}
