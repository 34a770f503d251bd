//! The RFC 9457 problem JSON, and [`ProblemKind`]: the one table of the problems gaswarm
//! answers (through `http::ApiError`) and stores on failed jobs, each with its `type` URI,
//! title and status.

use serde::{Deserialize, Serialize};

/// An RFC 9457 problem: `type`, `title`, `status`, `detail`, and for input faults the
/// `field` and its JSON `pointer` into the request.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct ProblemView {
    #[serde(rename = "type")]
    pub problem_type: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
}

/// Every kind of problem gaswarm answers or stores. `openapi.yaml` documents each `type`;
/// a `type` URI, once published, never changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum ProblemKind {
    /// The body is not JSON.
    InvalidJson,
    /// A bad path parameter, query string or header.
    InvalidRequest,
    /// JSON of the wrong shape, or a mission that is not valid.
    InvalidMission,
    UnsupportedMediaType,
    BodyTooLarge,
    NotFound,
    NoRoute,
    MethodNotAllowed,
    /// Cancelling a job that already succeeded or failed.
    JobFinished,
    /// Exporting the plan of a job that has none (yet).
    NoPlan,
    /// A geographic export of a job submitted without `geo`.
    GeoMissing,
    QueueFull,
    ShuttingDown,
    NotReady,
    /// The job store cannot be reached or written (a database outage, a full disk).
    StoreUnavailable,
    Unauthorized,
    /// An `Idempotency-Key` reused with another body.
    IdempotencyConflict,
    TooManyStreams,
    /// One client's share of the queue or of the event streams is taken.
    QuotaExceeded,
    /// The store is at its size cap or its disk nearly full.
    StorageFull,
    /// A server fault.
    Internal,
    /// Stored on a job whose planner panicked.
    PlannerFailed,
    /// Stored on a job interrupted too often (crashes or restarts).
    AttemptsExhausted,
    /// Stored on a job that ran past its wall-time limit.
    JobTimeout,
}

impl ProblemKind {
    /// Every kind, for the tests that check the table.
    #[cfg(test)]
    pub(crate) const ALL: [ProblemKind; 24] = [
        ProblemKind::InvalidJson,
        ProblemKind::InvalidRequest,
        ProblemKind::InvalidMission,
        ProblemKind::UnsupportedMediaType,
        ProblemKind::BodyTooLarge,
        ProblemKind::NotFound,
        ProblemKind::NoRoute,
        ProblemKind::MethodNotAllowed,
        ProblemKind::JobFinished,
        ProblemKind::NoPlan,
        ProblemKind::GeoMissing,
        ProblemKind::QueueFull,
        ProblemKind::ShuttingDown,
        ProblemKind::NotReady,
        ProblemKind::StoreUnavailable,
        ProblemKind::Unauthorized,
        ProblemKind::IdempotencyConflict,
        ProblemKind::TooManyStreams,
        ProblemKind::QuotaExceeded,
        ProblemKind::StorageFull,
        ProblemKind::Internal,
        ProblemKind::PlannerFailed,
        ProblemKind::AttemptsExhausted,
        ProblemKind::JobTimeout,
    ];

    /// The table: `type` URI, title and HTTP status.
    const fn entry(self) -> (&'static str, &'static str, u16) {
        match self {
            ProblemKind::InvalidJson => ("urn:gaswarm:problem:invalid-json", "Invalid JSON", 400),
            ProblemKind::InvalidRequest => (
                "urn:gaswarm:problem:invalid-request",
                "Invalid request",
                400,
            ),
            ProblemKind::InvalidMission => (
                "urn:gaswarm:problem:invalid-mission",
                "Invalid mission",
                422,
            ),
            ProblemKind::UnsupportedMediaType => (
                "urn:gaswarm:problem:unsupported-media-type",
                "Unsupported media type",
                415,
            ),
            ProblemKind::BodyTooLarge => (
                "urn:gaswarm:problem:body-too-large",
                "Request body too large",
                413,
            ),
            ProblemKind::NotFound => ("urn:gaswarm:problem:not-found", "Not found", 404),
            ProblemKind::NoRoute => ("urn:gaswarm:problem:no-route", "No such route", 404),
            ProblemKind::MethodNotAllowed => (
                "urn:gaswarm:problem:method-not-allowed",
                "Method not allowed",
                405,
            ),
            ProblemKind::JobFinished => (
                "urn:gaswarm:problem:job-finished",
                "Job already finished",
                409,
            ),
            ProblemKind::NoPlan => ("urn:gaswarm:problem:no-plan", "No plan yet", 409),
            ProblemKind::GeoMissing => (
                "urn:gaswarm:problem:geo-missing",
                "Georeference needed",
                409,
            ),
            ProblemKind::QueueFull => ("urn:gaswarm:problem:queue-full", "Queue full", 503),
            ProblemKind::ShuttingDown => {
                ("urn:gaswarm:problem:shutting-down", "Shutting down", 503)
            }
            ProblemKind::NotReady => ("urn:gaswarm:problem:not-ready", "Not ready", 503),
            ProblemKind::StoreUnavailable => (
                "urn:gaswarm:problem:store-unavailable",
                "Store unavailable",
                503,
            ),
            ProblemKind::Unauthorized => ("urn:gaswarm:problem:unauthorized", "Unauthorized", 401),
            ProblemKind::IdempotencyConflict => (
                "urn:gaswarm:problem:idempotency-conflict",
                "Idempotency key conflict",
                422,
            ),
            ProblemKind::TooManyStreams => (
                "urn:gaswarm:problem:too-many-streams",
                "Too many event streams",
                429,
            ),
            ProblemKind::QuotaExceeded => (
                "urn:gaswarm:problem:quota-exceeded",
                "Client quota exceeded",
                429,
            ),
            ProblemKind::StorageFull => (
                "urn:gaswarm:problem:storage-full",
                "Insufficient storage",
                507,
            ),
            ProblemKind::Internal => ("urn:gaswarm:problem:internal", "Internal error", 500),
            ProblemKind::PlannerFailed => {
                ("urn:gaswarm:problem:planner-failed", "Planner failed", 500)
            }
            ProblemKind::AttemptsExhausted => (
                "urn:gaswarm:problem:attempts-exhausted",
                "Attempts exhausted",
                500,
            ),
            ProblemKind::JobTimeout => ("urn:gaswarm:problem:job-timeout", "Job timed out", 500),
        }
    }

    /// The `type` URI, e.g. `urn:gaswarm:problem:invalid-mission`.
    pub(crate) const fn type_uri(self) -> &'static str {
        self.entry().0
    }

    pub(crate) const fn title(self) -> &'static str {
        self.entry().1
    }

    /// The HTTP status, also the `status` member of a stored problem.
    pub(crate) const fn status(self) -> u16 {
        self.entry().2
    }

    /// A problem of this kind, with no `field` or `pointer`.
    pub(crate) fn problem(self, detail: impl Into<String>) -> ProblemView {
        ProblemView {
            problem_type: self.type_uri().to_owned(),
            title: self.title().to_owned(),
            status: self.status(),
            detail: detail.into(),
            field: None,
            pointer: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use super::*;

    #[test]
    fn every_kind_has_its_own_type_and_title_and_an_error_status() {
        let types: HashSet<&str> = ProblemKind::ALL.iter().map(|k| k.type_uri()).collect();
        let titles: HashSet<&str> = ProblemKind::ALL.iter().map(|k| k.title()).collect();
        assert_eq!(types.len(), ProblemKind::ALL.len());
        assert_eq!(titles.len(), ProblemKind::ALL.len());
        for kind in ProblemKind::ALL {
            assert!(
                kind.type_uri().starts_with("urn:gaswarm:problem:"),
                "{kind:?}"
            );
            assert!((400..600).contains(&kind.status()), "{kind:?}");
        }
    }

    #[test]
    fn a_problem_serialises_as_rfc_9457() {
        let problem = ProblemKind::NotFound.problem("no job x");
        assert_eq!(
            serde_json::to_string(&problem).unwrap(),
            r#"{"type":"urn:gaswarm:problem:not-found","title":"Not found","status":404,"detail":"no job x"}"#
        );
    }
}
