//! The event stream: progress events with the generation as id, then `done`, then the end.

use std::time::Duration;

use serde_json::Value;

use crate::helpers::{DEADLINE, assert_schema, endless_mission, small_mission, spawn_app};

/// Reads a whole event stream (until the server closes it) into (event, id, data) triples.
async fn read_events(response: reqwest::Response) -> Vec<(String, Option<String>, Value)> {
    assert_eq!(response.status(), 200);
    assert_eq!(
        response.headers().get("content-type").unwrap(),
        "text/event-stream"
    );
    let mut response = response;
    let mut text = String::new();
    tokio::time::timeout(DEADLINE, async {
        while let Some(chunk) = response.chunk().await.expect("the stream reads") {
            text.push_str(std::str::from_utf8(&chunk).unwrap());
        }
    })
    .await
    .expect("the stream ends within the deadline");
    text.split("\n\n")
        .filter_map(|block| {
            let mut event = None;
            let mut id = None;
            let mut data = String::new();
            for line in block.lines() {
                if let Some(rest) = line.strip_prefix("event:") {
                    event = Some(rest.trim().to_owned());
                } else if let Some(rest) = line.strip_prefix("id:") {
                    id = Some(rest.trim().to_owned());
                } else if let Some(rest) = line.strip_prefix("data:") {
                    data.push_str(rest.trim_start());
                }
            }
            event.map(|event| (event, id, serde_json::from_str(&data).expect("JSON data")))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stream_follows_a_job_to_its_end() {
    let app = spawn_app().await;
    let client = reqwest::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .unwrap();
    // A long job first, so the small one is followed from the start while it runs.
    let job = app.submit(&endless_mission()).await;
    let id = job["id"].as_str().unwrap();
    let stream = client
        .get(app.url(&format!("/v1/jobs/{id}/events")))
        .send()
        .await
        .unwrap();
    app.wait_running(id).await;
    app.cancel(id).await;
    let events = read_events(stream).await;

    let (last, rest) = events.split_last().expect("some events");
    assert_eq!(last.0, "done");
    assert_schema("Job", &last.2);
    assert_eq!(last.2["status"], "cancelled");
    assert!(!rest.is_empty(), "progress events before the end");
    let mut previous = None;
    for (event, id, data) in rest {
        assert_eq!(event, "progress");
        assert_schema("Progress", data);
        let generation = data["generation"].as_u64().unwrap();
        assert_eq!(id.as_deref(), Some(generation.to_string().as_str()));
        assert!(
            previous.is_none_or(|p| generation > p),
            "generations increase"
        );
        previous = Some(generation);
    }

    // A finished job's stream is one `done` event.
    let small = app.submit(&small_mission(4)).await;
    let small_id = small["id"].as_str().unwrap();
    let finished = app.wait_finished(small_id).await;
    let stream = client
        .get(app.url(&format!("/v1/jobs/{small_id}/events")))
        .send()
        .await
        .unwrap();
    let events = read_events(stream).await;
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].0, "done");
    assert_eq!(events[0].2, finished);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_shutdown_ends_open_streams_and_requeues_the_running_job() {
    let app = spawn_app().await;
    let job = app.submit(&endless_mission()).await;
    let id = job["id"].as_str().unwrap().to_owned();
    let stream = app
        .client
        .get(app.url(&format!("/v1/jobs/{id}/events")))
        .send()
        .await
        .unwrap();
    app.wait_running(&id).await;
    let data_dir = app.data_dir.clone();
    let reader = tokio::spawn(read_events(stream));
    let dir = app.stop().await;
    let events = reader.await.unwrap();
    assert!(
        events.iter().all(|(event, _, _)| event == "progress"),
        "no done: the job did not end"
    );

    // The interrupted job is queued again, its attempt given back.
    let app = crate::helpers::spawn_app_in(&data_dir, |s| s.jobs.workers = 1).await;
    let job = app.wait_running(&id).await;
    assert_eq!(job["attempts"], 1);
    app.cancel(&id).await;
    app.wait_finished(&id).await;
    app.stop().await;
    drop(dir);
}
