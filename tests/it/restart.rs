//! Results survive a restart; queued and interrupted jobs are picked up again.

use reqwest::StatusCode;

use crate::helpers::{check_result, endless_mission, small_mission, spawn_app_in, spawn_app_with};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_survive_a_restart_and_unfinished_jobs_run_again() {
    let app = spawn_app_with(|s| s.jobs.workers = 1).await;
    let done = app.submit(&small_mission(8)).await;
    let done_id = done["id"].as_str().unwrap().to_owned();
    app.wait_finished(&done_id).await;
    let before = app
        .client
        .get(app.url(&format!("/v1/jobs/{done_id}")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();

    // One job running (interrupted by the shutdown), one waiting behind it.
    let interrupted = app.submit(&endless_mission()).await;
    let interrupted_id = interrupted["id"].as_str().unwrap().to_owned();
    app.wait_running(&interrupted_id).await;
    let waiting = app.submit(&small_mission(9)).await;
    let waiting_id = waiting["id"].as_str().unwrap().to_owned();
    let data_dir = app.data_dir.clone();
    let dir = app.stop().await;

    let app = spawn_app_in(&data_dir, |s| s.jobs.workers = 2).await;
    let after = app
        .client
        .get(app.url(&format!("/v1/jobs/{done_id}")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(before, after, "a finished job reads back byte for byte");
    check_result(&serde_json::from_str(&after).unwrap());

    let waiting = app.wait_finished(&waiting_id).await;
    assert_eq!(waiting["status"], "succeeded");
    check_result(&waiting);
    // The interrupted job runs again; its interrupted attempt was given back.
    let running = app.wait_running(&interrupted_id).await;
    assert_eq!(running["attempts"], 1);
    app.cancel(&interrupted_id).await;
    assert_eq!(
        app.wait_finished(&interrupted_id).await["status"],
        "cancelled"
    );

    let list = app.get_json("/v1/jobs", StatusCode::OK).await;
    assert_eq!(list["items"].as_array().unwrap().len(), 3);
    app.stop().await;
    drop(dir);
}
