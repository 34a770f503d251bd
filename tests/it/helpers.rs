//! The test harness: a real server on 127.0.0.1:0 with a temporary data dir, a client, the
//! contract (`openapi.yaml`) to validate every JSON answer against, and bounded waits.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use gaswarm::config::Settings;
use gaswarm::plan::Mission;
use gaswarm::plan::check::check_plan;
use gaswarm::wire::{CreateJobRequest, PlanView, plan_from_view};
use reqwest::StatusCode;
use serde_json::{Value, json};
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// How long any wait for a job may take before the test fails.
pub(crate) const DEADLINE: Duration = Duration::from_secs(120);

/// A running server.
pub(crate) struct TestApp {
    /// `http://127.0.0.1:PORT`
    pub base: String,
    pub client: reqwest::Client,
    pub data_dir: PathBuf,
    /// Keeps the temporary dir alive for as long as any app uses it.
    _dir: Option<Arc<tempfile::TempDir>>,
    shutdown: Option<oneshot::Sender<()>>,
    handle: Option<JoinHandle<Result<(), gaswarm::server::ServeError>>>,
}

/// A server with 2 workers on a fresh data dir.
pub(crate) async fn spawn_app() -> TestApp {
    spawn_app_with(|_| {}).await
}

/// A server on a fresh data dir, with settings adjusted by `adjust`.
pub(crate) async fn spawn_app_with(adjust: impl FnOnce(&mut Settings)) -> TestApp {
    let dir = Arc::new(tempfile::tempdir().expect("a temp dir"));
    let mut app = spawn_app_in(dir.path(), adjust).await;
    app._dir = Some(dir);
    app
}

/// A server on `data_dir` (e.g. a restart on an earlier app's dir).
pub(crate) async fn spawn_app_in(data_dir: &Path, adjust: impl FnOnce(&mut Settings)) -> TestApp {
    let mut settings = Settings::new(data_dir.to_owned(), 2);
    settings.shutdown_grace = Duration::from_secs(20);
    adjust(&mut settings);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind 127.0.0.1:0");
    let addr = listener.local_addr().unwrap();
    let (shutdown, stop) = oneshot::channel::<()>();
    let handle = tokio::spawn(gaswarm::server::serve(listener, settings, async move {
        let _ = stop.await;
    }));
    let app = TestApp {
        base: format!("http://{addr}"),
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .build()
            .unwrap(),
        data_dir: data_dir.to_owned(),
        _dir: None,
        shutdown: Some(shutdown),
        handle: Some(handle),
    };
    // The store opens inside `serve`; wait until the server answers.
    app.wait_until(|| async {
        app.client
            .get(app.url("/readyz"))
            .send()
            .await
            .is_ok_and(|r| r.status() == 200)
    })
    .await;
    app
}

impl TestApp {
    /// A handle on a server this test did not start in-process (e.g. the real binary);
    /// it cannot be stopped through the handle.
    pub(crate) fn attach(base: String, data_dir: PathBuf) -> TestApp {
        TestApp {
            base,
            client: reqwest::Client::builder()
                .timeout(Duration::from_secs(30))
                .build()
                .unwrap(),
            data_dir,
            _dir: None,
            shutdown: None,
            handle: None,
        }
    }

    /// Sends `Authorization: Bearer <token>` with every later request of `self.client`.
    pub(crate) fn use_token(&mut self, token: &str) {
        let mut headers = reqwest::header::HeaderMap::new();
        headers.insert(
            reqwest::header::AUTHORIZATION,
            format!("Bearer {token}").parse().unwrap(),
        );
        self.client = reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .default_headers(headers)
            .build()
            .unwrap();
    }

    pub(crate) fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// Shuts the server down (gracefully) and waits for it; returns the temp dir so a
    /// restart can use it.
    pub(crate) async fn stop(mut self) -> Option<Arc<tempfile::TempDir>> {
        let _ = self.shutdown.take().unwrap().send(());
        let result = tokio::time::timeout(DEADLINE, self.handle.take().unwrap())
            .await
            .expect("the server stops within the deadline")
            .expect("the server task does not panic");
        result.expect("the server shuts down cleanly");
        self._dir.take()
    }

    /// Polls `check` until it holds, failing after [`DEADLINE`].
    pub(crate) async fn wait_until<F, Fut>(&self, mut check: F)
    where
        F: FnMut() -> Fut,
        Fut: std::future::Future<Output = bool>,
    {
        let deadline = tokio::time::Instant::now() + DEADLINE;
        loop {
            if check().await {
                return;
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "condition not met within {DEADLINE:?}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    pub(crate) async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .expect("the request is sent")
    }

    /// GETs `path`, asserts the status, and returns the JSON body.
    pub(crate) async fn get_json(&self, path: &str, status: StatusCode) -> Value {
        let response = self.client.get(self.url(path)).send().await.expect("sent");
        assert_eq!(response.status(), status, "GET {path}");
        response.json().await.expect("a JSON body")
    }

    /// Submits a mission, asserts 202 + Location + a valid Job, and returns the job.
    pub(crate) async fn submit(&self, mission: &Value) -> Value {
        let response = self.post_json("/v1/jobs", mission).await;
        let status = response.status();
        let location = response
            .headers()
            .get("location")
            .map(|v| v.to_str().unwrap().to_owned());
        let body: Value = response.json().await.expect("a JSON body");
        assert_eq!(status, StatusCode::ACCEPTED, "submit answered {body}");
        assert_schema("Job", &body);
        let id = body["id"].as_str().unwrap();
        assert_eq!(location.as_deref(), Some(format!("/v1/jobs/{id}").as_str()));
        body
    }

    /// The job, validated against the contract.
    pub(crate) async fn job(&self, id: &str) -> Value {
        let job = self
            .get_json(&format!("/v1/jobs/{id}"), StatusCode::OK)
            .await;
        assert_schema("Job", &job);
        job
    }

    /// Polls the job until `done` holds for it; returns it.
    pub(crate) async fn wait_for_job(&self, id: &str, done: impl Fn(&Value) -> bool) -> Value {
        let deadline = tokio::time::Instant::now() + DEADLINE;
        loop {
            let job = self.job(id).await;
            if done(&job) {
                return job;
            }
            assert!(
                tokio::time::Instant::now() < deadline,
                "job {id} did not get there within {DEADLINE:?}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// Polls until the job is finished (succeeded, failed or cancelled).
    pub(crate) async fn wait_finished(&self, id: &str) -> Value {
        self.wait_for_job(id, |job| {
            matches!(
                job["status"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            )
        })
        .await
    }

    /// Polls until the job runs and has completed at least one generation.
    pub(crate) async fn wait_running(&self, id: &str) -> Value {
        self.wait_for_job(id, |job| {
            job["status"] == "running"
                && job["progress"]["generation"]
                    .as_u64()
                    .is_some_and(|g| g >= 1)
        })
        .await
    }

    pub(crate) async fn cancel(&self, id: &str) -> reqwest::Response {
        self.client
            .post(self.url(&format!("/v1/jobs/{id}/cancel")))
            .send()
            .await
            .expect("sent")
    }
}

/// A small mission: a 4 x 5 map with one obstacle, 2 UAVs, a small GA.
pub(crate) fn small_mission(seed: u64) -> Value {
    json!({
        "map": { "rows": [".....", "..#..", ".....", "....."] },
        "uavs": 2,
        "planner": "paper",
        "ga": { "population": 50, "generations": 20, "seed": seed },
        "label": "small"
    })
}

/// A mission that runs until cancelled: one UAV cannot cover map6 under the paper's rules,
/// so the GA never reaches the lower bound and has a million generations to go.
pub(crate) fn endless_mission() -> Value {
    json!({
        "map": { "name": "map6" },
        "uavs": 1,
        "planner": "paper",
        "ga": { "population": 30, "generations": 1_000_000, "seed": 1, "local_search": false },
        "label": "endless"
    })
}

/// Re-simulates a served plan with the independent checker, against the job's own request.
pub(crate) fn check_result(job: &Value) -> PlanView {
    let request: CreateJobRequest = serde_json::from_value(job["request"].clone()).unwrap();
    let input = request.to_input().expect("the stored request is valid");
    let view: PlanView = serde_json::from_value(job["result"].clone()).expect("a plan");
    let plan = plan_from_view(&view, input.mission.grid().n_free()).unwrap();
    let mission: &Mission = &input.mission;
    check_plan(mission, &plan)
        .unwrap_or_else(|violation| panic!("the checker refuses the plan: {violation}"));
    view
}

/// The contract as JSON.
pub(crate) fn contract() -> &'static Value {
    static CONTRACT: OnceLock<Value> = OnceLock::new();
    CONTRACT.get_or_init(|| {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml"))
            .expect("openapi.yaml");
        serde_norway::from_str(&text).expect("openapi.yaml is YAML")
    })
}

/// Asserts that `instance` validates against `#/components/schemas/{name}` of `openapi.yaml`.
pub(crate) fn assert_schema(name: &str, instance: &Value) {
    static VALIDATORS: OnceLock<Mutex<HashMap<String, Arc<jsonschema::Validator>>>> =
        OnceLock::new();
    let validators = VALIDATORS.get_or_init(|| Mutex::new(HashMap::new()));
    let validator = {
        let mut validators = validators.lock().unwrap();
        Arc::clone(validators.entry(name.to_owned()).or_insert_with(|| {
            // The whole document is the root, so `#/components/schemas/...` references resolve.
            let mut root = contract().clone();
            root["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
            root["$ref"] = json!(format!("#/components/schemas/{name}"));
            Arc::new(
                jsonschema::validator_for(&root)
                    .unwrap_or_else(|err| panic!("schema {name}: {err}")),
            )
        }))
    };
    let errors: Vec<String> = validator
        .iter_errors(instance)
        .map(|err| format!("{} at {}", err, err.instance_path))
        .collect();
    assert!(
        errors.is_empty(),
        "not a valid {name}: {errors:?}\n{instance}"
    );
}

/// Asserts a problem answer: the status, `application/problem+json`, a valid Problem, and
/// (if given) the field it names. Returns the problem.
pub(crate) async fn assert_problem(
    response: reqwest::Response,
    status: u16,
    field: Option<&str>,
) -> Value {
    assert_eq!(response.status().as_u16(), status, "status");
    let content_type = response
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_owned());
    let problem: Value = response.json().await.expect("a JSON problem");
    assert_eq!(
        content_type.as_deref(),
        Some("application/problem+json"),
        "{problem}"
    );
    assert_schema("Problem", &problem);
    assert_eq!(problem["status"], status, "{problem}");
    if let Some(field) = field {
        assert_eq!(problem["field"], field, "{problem}");
        assert!(
            problem["detail"].as_str().unwrap().contains(field),
            "{problem}"
        );
    }
    problem
}

/// Reads the first line a `gaswarm serve` child prints, `gaswarm listening on http://ADDR`,
/// and returns its base URL.
///
/// # Panics
/// When the child prints anything else first, or nothing.
pub(crate) fn listening_base(stdout: &mut impl std::io::BufRead) -> String {
    let mut line = String::new();
    stdout.read_line(&mut line).expect("the server prints");
    line.trim()
        .strip_prefix("gaswarm listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned()
}
