//! The RFC 9457 problem JSON and the `type` URIs of the problems gaswarm answers and stores.

use serde::{Deserialize, Serialize};

/// An RFC 9457 problem: `type`, `title`, `status`, `detail`, and for input faults the
/// `field` and its JSON `pointer` into the request.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProblemView {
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

/// The `type` URIs of the problems gaswarm answers and stores.
pub mod problem_types {
    pub const INVALID_JSON: &str = "urn:gaswarm:problem:invalid-json";
    pub const INVALID_REQUEST: &str = "urn:gaswarm:problem:invalid-request";
    pub const INVALID_MISSION: &str = "urn:gaswarm:problem:invalid-mission";
    pub const UNSUPPORTED_MEDIA_TYPE: &str = "urn:gaswarm:problem:unsupported-media-type";
    pub const BODY_TOO_LARGE: &str = "urn:gaswarm:problem:body-too-large";
    pub const NOT_FOUND: &str = "urn:gaswarm:problem:not-found";
    pub const NO_ROUTE: &str = "urn:gaswarm:problem:no-route";
    pub const METHOD_NOT_ALLOWED: &str = "urn:gaswarm:problem:method-not-allowed";
    pub const JOB_FINISHED: &str = "urn:gaswarm:problem:job-finished";
    pub const NO_PLAN: &str = "urn:gaswarm:problem:no-plan";
    pub const GEO_MISSING: &str = "urn:gaswarm:problem:geo-missing";
    pub const QUEUE_FULL: &str = "urn:gaswarm:problem:queue-full";
    pub const SHUTTING_DOWN: &str = "urn:gaswarm:problem:shutting-down";
    pub const NOT_READY: &str = "urn:gaswarm:problem:not-ready";
    pub const INTERNAL: &str = "urn:gaswarm:problem:internal";
    pub const PLANNER_FAILED: &str = "urn:gaswarm:problem:planner-failed";
    pub const ATTEMPTS_EXHAUSTED: &str = "urn:gaswarm:problem:attempts-exhausted";
    pub const JOB_TIMEOUT: &str = "urn:gaswarm:problem:job-timeout";
    pub const UNAUTHORIZED: &str = "urn:gaswarm:problem:unauthorized";
    pub const IDEMPOTENCY_CONFLICT: &str = "urn:gaswarm:problem:idempotency-conflict";
    pub const TOO_MANY_STREAMS: &str = "urn:gaswarm:problem:too-many-streams";
}
