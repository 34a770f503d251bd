//! Webhooks: a real receiver (an axum server on 127.0.0.1, port 0, allowed by name) that
//! checks every signature itself, sees one delivery per job end, and sees the retries when
//! it answers 500; the outcome on the job; and the callback URLs refused at submission.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use hmac::{Hmac, KeyInit, Mac};
use serde_json::{Value, json};
use sha2::Sha256;

use crate::helpers::{
    DEADLINE, TestApp, assert_problem, assert_schema, endless_mission, small_mission,
    spawn_app_with,
};
use gaswarm::webhook::{AllowList, WebhookConfig};

/// The signing secret's bytes; the server gets them as `whsec_` and base64.
pub(crate) const SECRET: &[u8] = b"a test secret of thirty-two byte";

pub(crate) fn secret_flag() -> String {
    format!("whsec_{}", STANDARD.encode(SECRET))
}

/// Webhook settings allowing `hosts` exactly, with `attempts` attempts.
fn config(hosts: &[&str], attempts: u32) -> WebhookConfig {
    WebhookConfig::new(
        Some(secret_flag().parse().unwrap()),
        AllowList::new(hosts.iter().map(|host| host.parse().unwrap()).collect()),
        attempts,
        Duration::from_secs(5),
        Duration::from_secs(3600),
    )
    .unwrap()
}

/// One request the receiver got, its signature already checked.
#[derive(Clone, Debug)]
pub(crate) struct Delivery {
    pub path: String,
    pub id: String,
    pub body: Value,
    pub raw: Vec<u8>,
    pub at: Instant,
}

/// The receiver: `POST /ok/...` answers 200; `/flaky/...` answers 500 to the first two
/// requests of each webhook id, then 204; `/fail/...` always 500.
pub(crate) struct Receiver {
    pub base: String,
    seen: Arc<Mutex<Vec<Delivery>>>,
    _server: tokio::task::JoinHandle<()>,
}

#[derive(Clone, Default)]
struct Seen {
    deliveries: Arc<Mutex<Vec<Delivery>>>,
}

impl Receiver {
    pub(crate) async fn start() -> Receiver {
        let seen = Seen::default();
        let router = axum::Router::new()
            .route("/{*path}", axum::routing::post(receive))
            .with_state(seen.clone());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let server = tokio::spawn(async move {
            axum::serve(listener, router).await.unwrap();
        });
        Receiver {
            base,
            seen: seen.deliveries,
            _server: server,
        }
    }

    pub(crate) fn deliveries(&self) -> Vec<Delivery> {
        self.seen.lock().unwrap().clone()
    }

    /// The deliveries of job `id`.
    pub(crate) fn of(&self, id: &str) -> Vec<Delivery> {
        self.deliveries()
            .into_iter()
            .filter(|delivery| delivery.id == id)
            .collect()
    }
}

/// Checks the Standard Webhooks headers independently of the server's code, records the
/// delivery, and answers as its path says.
async fn receive(
    State(seen): State<Seen>,
    Path(path): Path<String>,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> StatusCode {
    let header = |name: &str| {
        headers
            .get(name)
            .unwrap_or_else(|| panic!("the webhook carries {name}"))
            .to_str()
            .unwrap()
            .to_owned()
    };
    let id = header("webhook-id");
    let timestamp = header("webhook-timestamp");
    let signature = header("webhook-signature");
    assert_eq!(header("content-type"), "application/json");
    let mut mac = Hmac::<Sha256>::new_from_slice(SECRET).unwrap();
    mac.update(format!("{id}.{timestamp}.").as_bytes());
    mac.update(&body);
    let expected = format!("v1,{}", STANDARD.encode(mac.finalize().into_bytes()));
    assert_eq!(signature, expected, "the signature verifies");
    let sent: i64 = timestamp.parse().unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs() as i64;
    assert!(
        (now - sent).abs() <= 60,
        "a fresh timestamp: {sent} at {now}"
    );
    let json: Value = serde_json::from_slice(&body).expect("a JSON body");
    let mut deliveries = seen.deliveries.lock().unwrap();
    let earlier = deliveries.iter().filter(|d| d.id == id).count();
    deliveries.push(Delivery {
        path: path.clone(),
        id,
        body: json,
        raw: body.to_vec(),
        at: Instant::now(),
    });
    match path.split('/').next() {
        Some("flaky") if earlier < 2 => StatusCode::INTERNAL_SERVER_ERROR,
        Some("flaky") => StatusCode::NO_CONTENT,
        Some("fail") => StatusCode::INTERNAL_SERVER_ERROR,
        _ => StatusCode::OK,
    }
}

/// Polls the job until its webhook is `delivered` or `failed`; returns the job.
pub(crate) async fn wait_webhook_done(app: &TestApp, id: &str) -> Value {
    app.wait_for_job(id, |job| {
        matches!(
            job["webhook"]["status"].as_str(),
            Some("delivered" | "failed")
        )
    })
    .await
}

/// The mission with a callback to `url`.
fn with_callback(mut mission: Value, url: &str) -> Value {
    mission["callback_url"] = json!(url);
    mission
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_end_is_posted_once_signed_and_its_outcome_is_on_the_job() {
    let receiver = Receiver::start().await;
    let app = spawn_app_with(|settings| settings.webhooks = config(&["127.0.0.1"], 3)).await;
    let done = app
        .submit(&with_callback(
            small_mission(3),
            &format!("{}/ok/done", receiver.base),
        ))
        .await;
    assert_eq!(done["webhook"]["status"], "waiting", "{done}");
    let endless = app
        .submit(&with_callback(
            endless_mission(),
            &format!("{}/ok/cancelled?tag=1", receiver.base),
        ))
        .await;
    let plain = app.submit(&small_mission(4)).await;
    let endless_id = endless["id"].as_str().unwrap();
    app.wait_running(endless_id).await;
    app.cancel(endless_id).await;

    for (job, status, path) in [
        (&done, "succeeded", "ok/done"),
        (&endless, "cancelled", "ok/cancelled"),
    ] {
        let id = job["id"].as_str().unwrap();
        let ended = wait_webhook_done(&app, id).await;
        assert_eq!(ended["status"], status);
        let webhook = &ended["webhook"];
        assert_eq!(
            (
                webhook["status"].as_str(),
                webhook["attempts"].as_u64(),
                webhook["last_status_code"].as_u64()
            ),
            (Some("delivered"), Some(1), Some(200)),
            "{ended}"
        );
        assert!(webhook["delivered_at"].is_string());
        let deliveries = receiver.of(id);
        assert_eq!(deliveries.len(), 1, "one delivery of {id}");
        let delivery = &deliveries[0];
        assert_eq!(delivery.path, path);
        assert_schema("WebhookEvent", &delivery.body);
        assert_eq!(delivery.body["type"], format!("job.{status}"));
        assert_eq!(delivery.body["timestamp"], ended["finished_at"]);
        let data = &delivery.body["data"];
        assert_eq!(
            (data["id"].as_str(), data["status"].as_str()),
            (Some(id), Some(status))
        );
        assert_eq!(data["result"], ended["result"], "the job as GET gives it");
        assert!(data.get("webhook").is_none());
    }
    let plain = app.wait_finished(plain["id"].as_str().unwrap()).await;
    assert!(plain.get("webhook").is_none(), "{plain}");
    // No second delivery turns up later (the deliverer polls every half second).
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert_eq!(
        receiver.deliveries().len(),
        2,
        "{:?}",
        receiver.deliveries()
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_receiver_that_answers_500_gets_the_same_message_again_until_the_attempts_run_out() {
    let receiver = Receiver::start().await;
    let app = spawn_app_with(|settings| settings.webhooks = config(&["127.0.0.1"], 3)).await;
    let flaky = app
        .submit(&with_callback(
            small_mission(5),
            &format!("{}/flaky/1", receiver.base),
        ))
        .await;
    let failing = app
        .submit(&with_callback(
            small_mission(6),
            &format!("{}/fail/1", receiver.base),
        ))
        .await;
    // https to a receiver that speaks plain HTTP: the TLS handshake fails, every time.
    let plain_http = receiver.base.replace("http://", "https://");
    let tls = app
        .submit(&with_callback(
            small_mission(7),
            &format!("{plain_http}/ok/tls"),
        ))
        .await;
    let flaky_id = flaky["id"].as_str().unwrap();
    let failing_id = failing["id"].as_str().unwrap();

    // While it is retried, the job shows the last answer and the next attempt.
    let pending = app
        .wait_for_job(flaky_id, |job| {
            job["webhook"]["status"] == "pending"
                && job["webhook"]["attempts"] == 1
                && job["webhook"]["last_status_code"] == 500
        })
        .await;
    assert!(
        pending["webhook"]["next_attempt_at"].is_string(),
        "{pending}"
    );

    let flaky = wait_webhook_done(&app, flaky_id).await;
    let webhook = &flaky["webhook"];
    assert_eq!(
        (
            webhook["status"].as_str(),
            webhook["attempts"].as_u64(),
            webhook["last_status_code"].as_u64()
        ),
        (Some("delivered"), Some(3), Some(204)),
        "{flaky}"
    );
    let failing = wait_webhook_done(&app, failing_id).await;
    let webhook = &failing["webhook"];
    assert_eq!(
        (
            webhook["status"].as_str(),
            webhook["attempts"].as_u64(),
            webhook["last_status_code"].as_u64()
        ),
        (Some("failed"), Some(3), Some(500)),
        "{failing}"
    );
    assert!(webhook.get("next_attempt_at").is_none());
    let tls = wait_webhook_done(&app, tls["id"].as_str().unwrap()).await;
    let webhook = &tls["webhook"];
    assert_eq!(webhook["status"], "failed", "{tls}");
    assert!(webhook.get("last_status_code").is_none(), "{tls}");
    assert!(
        webhook["last_error"]
            .as_str()
            .unwrap()
            .contains("TLS handshake failed"),
        "{tls}"
    );

    for id in [flaky_id, failing_id] {
        let deliveries = receiver.of(id);
        assert_eq!(deliveries.len(), 3, "three attempts of {id}");
        // The same message every time: a receiver can tell repeats apart by webhook-id.
        assert!(deliveries.iter().all(|d| d.raw == deliveries[0].raw));
        let gaps: Vec<Duration> = deliveries
            .windows(2)
            .map(|pair| pair[1].at - pair[0].at)
            .collect();
        println!("webhook retries of {id}: waits {gaps:?} (backoff 1 s, 2 s, jitter 0.5 to 1)");
        assert!(gaps[0] >= Duration::from_millis(500) && gaps[1] >= Duration::from_millis(1000));
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn callback_urls_the_server_does_not_allow_are_refused_with_422() {
    let app = spawn_app_with(|settings| {
        settings.webhooks = config(&["127.0.0.1", "*.example.com"], 3);
    })
    .await;
    let long = format!("https://a.example.com/{}", "x".repeat(2048));
    for (url, says) in [
        ("https://10.0.0.1/hook", "not one this server allows"),
        (
            "https://169.254.169.254/latest/meta-data",
            "not one this server allows",
        ),
        ("https://[::1]/hook", "not one this server allows"),
        ("https://localhost/hook", "not one this server allows"),
        ("http://a.example.com/hook", "plain http"),
        (
            "https://[::ffff:127.0.0.1]/hook",
            "not one this server allows",
        ),
        ("https://user:pw@a.example.com/hook", "credentials"),
        ("ftp://a.example.com/hook", "scheme"),
        ("hooks", "not a URL"),
        (long.as_str(), "at most 2048"),
    ] {
        let response = app
            .post_json("/v1/jobs", &with_callback(small_mission(1), url))
            .await;
        let problem = assert_problem(response, 422, Some("callback_url")).await;
        assert_eq!(problem["pointer"], "/callback_url");
        let detail = problem["detail"].as_str().unwrap();
        assert!(detail.contains(says), "{url}: {detail}");
    }
    app.stop().await;

    // Without a secret, no callback at all.
    let app = spawn_app_with(|_| {}).await;
    let response = app
        .post_json(
            "/v1/jobs",
            &with_callback(small_mission(1), "https://hooks.example.com/x"),
        )
        .await;
    let problem = assert_problem(response, 422, Some("callback_url")).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("--webhook-secret"),
        "{problem}"
    );
    app.stop().await;
}

/// Waits until every job of `ids` has its webhook delivered on `app`.
pub(crate) async fn wait_all_delivered(app: &TestApp, ids: &[String]) -> HashMap<String, Value> {
    let deadline = Instant::now() + DEADLINE;
    let mut jobs = HashMap::new();
    for id in ids {
        let job = wait_webhook_done(app, id).await;
        assert_eq!(job["webhook"]["status"], "delivered", "{job}");
        jobs.insert(id.clone(), job);
        assert!(Instant::now() < deadline);
    }
    jobs
}
