//! The one mapping from errors to HTTP: [`ApiError`] → `application/problem+json`
//! (RFC 9457), and the extractor wrappers that turn malformed JSON, bad path parameters and
//! bad query strings into problems too.

use axum::body::Bytes;
use axum::extract::rejection::{PathRejection, QueryRejection};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header, request::Parts};
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use tracing::{debug, error};

use crate::export::ExportError;
use crate::jobs::QueueError;
use crate::jobs::{StoreError, SubmitError};
use crate::wire::{FieldPath, InputError, ProblemKind, ProblemView};

/// Every error a handler can answer.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON (syntax) — 400.
    #[error("{detail}")]
    InvalidJson { detail: String },
    /// A bad path parameter or query string — 400.
    #[error("{detail}")]
    InvalidRequest {
        detail: String,
        field: Option<String>,
    },
    /// JSON of the wrong shape or a mission that is not valid — 422.
    #[error("{0}")]
    InvalidMission(InputError),
    #[error("{detail}")]
    UnsupportedMediaType { detail: String },
    #[error("the request body is larger than the server's limit (--max-body-bytes)")]
    BodyTooLarge,
    #[error("{detail}")]
    NotFound { detail: String },
    #[error("no route for {path}")]
    NoRoute { path: String },
    #[error("method not allowed")]
    MethodNotAllowed,
    /// Cancelling a job that already succeeded or failed — 409.
    #[error("{detail}")]
    JobFinished { detail: String },
    /// Exporting the plan of a job that has none (yet) — 409.
    #[error("{detail}")]
    NoPlan { detail: String },
    /// A geographic export of a job submitted without `geo` — 409.
    #[error("{detail}")]
    GeoMissing { detail: String },
    #[error("the job queue is full ({capacity} jobs wait)")]
    QueueFull { capacity: usize, retry_after: u64 },
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error("{detail}")]
    NotReady { detail: String },
    /// No valid bearer token on a guarded route — 401 with `WWW-Authenticate: Bearer`.
    #[error("{detail}")]
    Unauthorized { detail: String },
    /// An `Idempotency-Key` reused with another body — 422.
    #[error("{detail}")]
    IdempotencyConflict { detail: String },
    /// Every event-stream slot is taken — 429 with `Retry-After`.
    #[error("{limit} event streams are open, the most this server keeps (--max-event-streams)")]
    TooManyStreams { limit: usize, retry_after: u64 },
    /// One client's share of the queue or of the event streams is taken — 429 with
    /// `Retry-After`.
    #[error("{detail}")]
    QuotaExceeded { detail: String, retry_after: u64 },
    /// Every export slot stayed busy past the wait — 503 (not ready) with `Retry-After`.
    #[error("{detail}")]
    Busy { detail: String, retry_after: u64 },
    /// The store is at its cap or its disk nearly full — 507 with `Retry-After`.
    #[error("{detail}")]
    StorageFull { detail: String, retry_after: u64 },
    /// The store cannot be reached or written; the cause is logged, the client gets a
    /// generic detail and `Retry-After` — 503. Nothing was accepted.
    #[error("{0}")]
    StoreUnavailable(String),
    /// A server fault; the cause is logged, the client gets a generic detail — 500.
    #[error("{0}")]
    Internal(String),
}

impl ApiError {
    /// The kind of problem this error answers: its `type`, title and status.
    pub(crate) fn kind(&self) -> ProblemKind {
        match self {
            ApiError::InvalidJson { .. } => ProblemKind::InvalidJson,
            ApiError::InvalidRequest { .. } => ProblemKind::InvalidRequest,
            ApiError::InvalidMission(_) => ProblemKind::InvalidMission,
            ApiError::UnsupportedMediaType { .. } => ProblemKind::UnsupportedMediaType,
            ApiError::BodyTooLarge => ProblemKind::BodyTooLarge,
            ApiError::NotFound { .. } => ProblemKind::NotFound,
            ApiError::NoRoute { .. } => ProblemKind::NoRoute,
            ApiError::MethodNotAllowed => ProblemKind::MethodNotAllowed,
            ApiError::JobFinished { .. } => ProblemKind::JobFinished,
            ApiError::NoPlan { .. } => ProblemKind::NoPlan,
            ApiError::GeoMissing { .. } => ProblemKind::GeoMissing,
            ApiError::QueueFull { .. } => ProblemKind::QueueFull,
            ApiError::ShuttingDown => ProblemKind::ShuttingDown,
            ApiError::NotReady { .. } => ProblemKind::NotReady,
            ApiError::Unauthorized { .. } => ProblemKind::Unauthorized,
            ApiError::IdempotencyConflict { .. } => ProblemKind::IdempotencyConflict,
            ApiError::TooManyStreams { .. } => ProblemKind::TooManyStreams,
            ApiError::QuotaExceeded { .. } => ProblemKind::QuotaExceeded,
            ApiError::StorageFull { .. } => ProblemKind::StorageFull,
            ApiError::Busy { .. } => ProblemKind::NotReady,
            ApiError::StoreUnavailable(_) => ProblemKind::StoreUnavailable,
            ApiError::Internal(_) => ProblemKind::Internal,
        }
    }

    pub(crate) fn status(&self) -> StatusCode {
        // Every status in the table is a valid one (a test says so).
        StatusCode::from_u16(self.kind().status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }

    /// The problem body.
    pub(crate) fn problem(&self) -> ProblemView {
        let detail = match self {
            ApiError::Internal(_) => "an internal error occurred; it has been logged".to_owned(),
            ApiError::StoreUnavailable(_) => format!(
                "the job store is unavailable (it cannot be reached or written); nothing was \
                 changed: retry in {STORE_RETRY_AFTER_SECS} s"
            ),
            other => other.to_string(),
        };
        let (field, pointer) = match self {
            ApiError::InvalidMission(err) => (Some(err.field()), Some(err.pointer())),
            ApiError::GeoMissing { .. } => {
                let geo = FieldPath::new("geo");
                (Some(geo.to_string()), Some(geo.pointer()))
            }
            // Parameters and headers are no place in the body: a field without a pointer.
            ApiError::InvalidRequest { field, .. } => (field.clone(), None),
            ApiError::IdempotencyConflict { .. } => (Some("Idempotency-Key".to_owned()), None),
            _ => (None, None),
        };
        ProblemView {
            field,
            pointer,
            ..self.kind().problem(detail)
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status();
        if status.is_server_error()
            && !matches!(
                self,
                ApiError::QueueFull { .. }
                    | ApiError::ShuttingDown
                    | ApiError::NotReady { .. }
                    | ApiError::StorageFull { .. }
                    | ApiError::Busy { .. }
            )
        {
            error!(error = %self, "request failed");
        } else {
            debug!(status = status.as_u16(), error = %self, "request refused");
        }
        let mut headers = HeaderMap::new();
        headers.insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if let ApiError::QueueFull { retry_after, .. }
        | ApiError::TooManyStreams { retry_after, .. }
        | ApiError::QuotaExceeded { retry_after, .. }
        | ApiError::StorageFull { retry_after, .. }
        | ApiError::Busy { retry_after, .. } = self
        {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(retry_after));
        }
        if matches!(self, ApiError::Unauthorized { .. }) {
            headers.insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"gaswarm\""),
            );
        }
        if matches!(self, ApiError::BodyTooLarge) {
            // The rest of the body is never read, so the connection cannot carry another
            // request: say so, or a client may reuse it and lose its next request.
            headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        if matches!(self, ApiError::StoreUnavailable(_)) {
            headers.insert(
                header::RETRY_AFTER,
                HeaderValue::from(STORE_RETRY_AFTER_SECS),
            );
        }
        if matches!(self, ApiError::ShuttingDown) {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(5u64));
        }
        let body = serde_json::to_vec(&self.problem()).expect("a problem serialises");
        (status, headers, body).into_response()
    }
}

/// The `Retry-After` of a store outage, in seconds.
const STORE_RETRY_AFTER_SECS: u64 = 2;

impl From<StoreError> for ApiError {
    /// An unreachable, slow, full or read-only store is a 503 the client may retry; a
    /// damaged row is a server fault.
    fn from(err: StoreError) -> Self {
        if err.is_unavailable() {
            ApiError::StoreUnavailable(format!("store: {err}"))
        } else {
            ApiError::Internal(format!("store: {err}"))
        }
    }
}

impl From<ExportError> for ApiError {
    /// A missing `geo` is the client's conflict (409), an unknown UAV a missing resource
    /// (404); a stored plan that does not fit its stored map is a server fault.
    fn from(err: ExportError) -> Self {
        match err {
            ExportError::GeoMissing => ApiError::GeoMissing {
                detail: err.to_string(),
            },
            ExportError::UnknownUav { .. } => ApiError::NotFound {
                detail: err.to_string(),
            },
            ExportError::EmptyPath { .. } | ExportError::OutsideGrid { .. } => {
                ApiError::Internal(format!("export: {err}"))
            }
        }
    }
}

impl ApiError {
    /// The error of a failed submission; `retry_after` is the full queue's `Retry-After`.
    pub(crate) fn from_submit(err: SubmitError, retry_after: u64) -> ApiError {
        match err {
            SubmitError::Queue(QueueError::Full { capacity }) => ApiError::QueueFull {
                capacity,
                retry_after,
            },
            SubmitError::Queue(err @ QueueError::ClientFull { .. }) => ApiError::QuotaExceeded {
                detail: err.to_string(),
                retry_after,
            },
            SubmitError::Queue(QueueError::Closed) => ApiError::ShuttingDown,
            SubmitError::Store(err) => err.into(),
            // Room comes back as retention sweeps, about once a minute.
            SubmitError::Storage(detail) => ApiError::StorageFull {
                detail,
                retry_after: 60,
            },
            SubmitError::Task(err) => ApiError::Internal(format!("submission task: {err}")),
            SubmitError::KeyConflict { id } => ApiError::IdempotencyConflict {
                detail: format!(
                    "Idempotency-Key: this key was already used for job {id} with a different \
                     request body; use a new key for a new mission"
                ),
            },
        }
    }
}

/// A JSON body: `application/json` (or `+json`), parsed with the path of a bad field kept.
pub(crate) struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .and_then(|value| value.to_str().ok())
            .unwrap_or("");
        let essence = content_type
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase();
        if essence != "application/json"
            && !(essence.starts_with("application/") && essence.ends_with("+json"))
        {
            return Err(ApiError::UnsupportedMediaType {
                detail: format!(
                    "the body must be JSON sent with content-type application/json, got {:?}",
                    content_type
                ),
            });
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::BodyTooLarge
            } else if timed_out(&rejection) {
                ApiError::InvalidRequest {
                    detail: "the request body did not arrive within the server's body \
                             timeout (--body-timeout)"
                        .to_owned(),
                    field: None,
                }
            } else {
                ApiError::InvalidJson {
                    detail: format!("cannot read the body: {}", rejection.body_text()),
                }
            }
        })?;
        decode_json(&bytes).map(ApiJson)
    }
}

/// Whether `value`, if it reads as a whole number, is written the one plain way.
fn plain_if_number(value: &str) -> bool {
    let digits = value.trim_start_matches(['+', '-']);
    let number = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit());
    !number || (digits.len() == value.len() && (digits == "0" || !digits.starts_with('0')))
}

/// Whether reading the body failed because its deadline passed.
fn timed_out(rejection: &(dyn std::error::Error + 'static)) -> bool {
    std::iter::successors(Some(rejection), |err| err.source())
        .any(|err| err.is::<tower_http::timeout::TimeoutError>())
}

/// Parses JSON, naming the field at fault: syntax errors are 400, wrong shapes 422.
///
/// # Errors
/// [`ApiError::InvalidJson`] or [`ApiError::InvalidMission`].
pub fn decode_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let value: Result<T, _> = serde_path_to_error::deserialize(&mut deserializer);
    if value.is_ok() {
        deserializer.end().map_err(|err| ApiError::InvalidJson {
            detail: format!("the body is not valid JSON: {err}"),
        })?;
    }
    value.map_err(|err| {
        let inner = err.inner();
        let message = inner.to_string();
        // serde_json reports some shape faults of valid JSON (an array longer than a
        // fixed-size tuple: "trailing characters") as syntax; valid JSON is a 422.
        let syntax = match inner.classify() {
            serde_json::error::Category::Syntax => {
                serde_json::from_slice::<serde::de::IgnoredAny>(bytes).is_err()
            }
            serde_json::error::Category::Eof | serde_json::error::Category::Io => true,
            serde_json::error::Category::Data => false,
        };
        match syntax {
            true => ApiError::InvalidJson {
                detail: format!("the body is not valid JSON: {message}"),
            },
            false => {
                let mut path =
                    err.path()
                        .iter()
                        .fold(FieldPath::root(), |path, segment| match segment {
                            serde_path_to_error::Segment::Seq { index } => path.index(*index),
                            serde_path_to_error::Segment::Map { key } => path.key(key.clone()),
                            serde_path_to_error::Segment::Enum { variant } => {
                                path.key(variant.clone())
                            }
                            serde_path_to_error::Segment::Unknown => path,
                        });
                // A missing field is reported on its parent: name the field.
                if let Some(rest) = message.strip_prefix("missing field `")
                    && let Some(name) = rest.split('`').next()
                {
                    path = path.key(name.to_owned());
                }
                let message = message.split(" at line ").next().unwrap_or(&message);
                ApiError::InvalidMission(InputError::at(path, message))
            }
        }
    })
}

/// Path parameters, with a bad one answered as a problem.
pub(crate) struct ApiPath<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiPath<T>
where
    S: Send + Sync,
    T: DeserializeOwned + Send,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        let raw = axum::extract::RawPathParams::from_request_parts(parts, state)
            .await
            .map_err(|rejection| ApiError::InvalidRequest {
                detail: rejection.body_text(),
                field: None,
            })?;
        // A number has one spelling in a path (`1`, not `+1` or `01`), so that two paths
        // never name one resource.
        if let Some((name, value)) = raw.iter().find(|(_, value)| !plain_if_number(value)) {
            return Err(ApiError::InvalidRequest {
                detail: format!(
                    "{name}: {value:?} is not a number as the API writes it (no sign, no \
                     leading zero)"
                ),
                field: Some(name.to_owned()),
            });
        }
        axum::extract::Path::<T>::from_request_parts(parts, state)
            .await
            .map(|axum::extract::Path(value)| ApiPath(value))
            .map_err(|rejection: PathRejection| ApiError::InvalidRequest {
                detail: rejection.body_text(),
                field: None,
            })
    }
}

/// A query string, with a bad one answered as a problem.
pub(crate) struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        axum::extract::Query::<T>::from_request_parts(parts, state)
            .await
            .map(|axum::extract::Query(value)| ApiQuery(value))
            .map_err(|rejection: QueryRejection| ApiError::InvalidRequest {
                detail: rejection.body_text(),
                field: None,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The status and `type` of an error's answer.
    fn check(err: ApiError) -> (u16, String) {
        let problem = err.problem();
        assert_eq!(problem.status, err.status().as_u16(), "{err:?}");
        (problem.status, problem.problem_type)
    }

    #[test]
    fn every_problem_kind_has_a_valid_http_status() {
        for kind in ProblemKind::ALL {
            let status = StatusCode::from_u16(kind.status()).unwrap();
            assert!(
                status.is_client_error() || status.is_server_error(),
                "{kind:?}"
            );
        }
    }

    #[test]
    fn each_error_answers_its_status_and_type() {
        let detail = || "x".to_owned();
        let cases = [
            (
                ApiError::InvalidJson { detail: detail() },
                400,
                "invalid-json",
            ),
            (
                ApiError::InvalidRequest {
                    detail: detail(),
                    field: None,
                },
                400,
                "invalid-request",
            ),
            (
                ApiError::UnsupportedMediaType { detail: detail() },
                415,
                "unsupported-media-type",
            ),
            (ApiError::BodyTooLarge, 413, "body-too-large"),
            (ApiError::NotFound { detail: detail() }, 404, "not-found"),
            (ApiError::NoRoute { path: detail() }, 404, "no-route"),
            (ApiError::MethodNotAllowed, 405, "method-not-allowed"),
            (
                ApiError::JobFinished { detail: detail() },
                409,
                "job-finished",
            ),
            (ApiError::NoPlan { detail: detail() }, 409, "no-plan"),
            (
                ApiError::GeoMissing { detail: detail() },
                409,
                "geo-missing",
            ),
            (
                ApiError::QueueFull {
                    capacity: 1,
                    retry_after: 1,
                },
                503,
                "queue-full",
            ),
            (ApiError::ShuttingDown, 503, "shutting-down"),
            (ApiError::NotReady { detail: detail() }, 503, "not-ready"),
            (
                ApiError::StoreUnavailable(detail()),
                503,
                "store-unavailable",
            ),
            (
                ApiError::Unauthorized { detail: detail() },
                401,
                "unauthorized",
            ),
            (
                ApiError::IdempotencyConflict { detail: detail() },
                422,
                "idempotency-conflict",
            ),
            (
                ApiError::TooManyStreams {
                    limit: 1,
                    retry_after: 1,
                },
                429,
                "too-many-streams",
            ),
            (ApiError::Internal(detail()), 500, "internal"),
        ];
        for (err, status, name) in cases {
            let expected = (status, format!("urn:gaswarm:problem:{name}"));
            assert_eq!(check(err), expected);
        }
    }

    /// The field, pointer and detail of the problem a body gets from the JSON decoder.
    fn decode(body: &str) -> (Option<String>, Option<String>, String) {
        let err = decode_json::<crate::wire::CreateJobRequest>(body.as_bytes()).unwrap_err();
        let problem = err.problem();
        (problem.field, problem.pointer, problem.detail)
    }

    #[test]
    fn a_body_of_the_wrong_shape_names_the_field() {
        let named = |field: &str, pointer: &str| (Some(field.to_owned()), Some(pointer.to_owned()));
        let fault = |body| {
            let (field, pointer, _) = decode(body);
            (field, pointer)
        };
        assert_eq!(
            fault(r#"{"map": {"name": "map1"}, "uavs": 1, "ga": {"population": "x"}}"#),
            named("ga.population", "/ga/population")
        );
        assert_eq!(
            fault(r#"{"map": {"name": "map1"}, "uavs": 1, "starts": [[0, 0], [0]]}"#),
            named("starts[1]", "/starts/1")
        );
        assert_eq!(
            fault(r#"{"map": {"name": "map1"}}"#),
            named("uavs", "/uavs")
        );
        assert_eq!(
            fault(r#"{"map": {"name": "map1"}, "uavs": 1, "a/b": 1}"#),
            named("a/b", "/a~1b")
        );
        assert_eq!(
            fault(r#"{"map": {"name": "map1"}, "uavs": 1, "0": 1}"#),
            named("0", "/0")
        );
        assert_eq!(fault("[]"), (Some("body".to_owned()), Some(String::new())));
        let (_, _, detail) = decode(r#"{"map": {"name": "map1"}, "uavs": "2"}"#);
        assert_eq!(detail, "uavs: invalid type: string \"2\", expected usize");
        let (field, pointer, detail) =
            decode(r#"{"map": {"name": "map1"}, "uavs": 1, "planner": "annealing"}"#);
        assert_eq!((field, pointer), named("planner", "/planner"));
        assert_eq!(
            detail,
            "planner: unknown variant `annealing`, expected one of `paper`, `revisit`, `greedy`"
        );
        let syntax = decode_json::<crate::wire::CreateJobRequest>(b"{").unwrap_err();
        assert_eq!(syntax.kind(), ProblemKind::InvalidJson);
    }

    #[test]
    fn an_internal_error_keeps_its_cause_out_of_the_answer() {
        let problem = ApiError::Internal("store: disk on fire".to_owned()).problem();
        assert_eq!(
            problem.detail,
            "an internal error occurred; it has been logged"
        );
        assert_eq!(problem.title, "Internal error");
    }
}
