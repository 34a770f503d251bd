//! The submission rate: `--max-submissions-per-minute` missions a minute per client (its
//! token's client, or with an open API its peer address), kept by `governor`'s keyed GCRA
//! limiter, with a minute's worth as the burst. Past it, `POST /v1/jobs` answers 429 with
//! the seconds until the next one is allowed as `Retry-After`, before the body is read.

use std::num::NonZeroU32;

use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::request::Parts;
use governor::clock::{Clock, DefaultClock};
use governor::{DefaultKeyedRateLimiter, Quota};

use super::auth::Client;
use super::error::ApiError;
use super::state::AppState;

/// Past this many keys, keys idle long enough to be fresh again are dropped: the limiter's
/// memory stays bounded however many peers an open API sees.
const PRUNE_ABOVE_KEYS: usize = 10_000;

/// One limiter shared by every request.
pub(crate) struct SubmissionRate {
    per_minute: NonZeroU32,
    limiter: DefaultKeyedRateLimiter<String>,
}

impl std::fmt::Debug for SubmissionRate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SubmissionRate({}/min)", self.per_minute)
    }
}

impl SubmissionRate {
    pub(crate) fn new(per_minute: NonZeroU32) -> SubmissionRate {
        SubmissionRate {
            per_minute,
            limiter: DefaultKeyedRateLimiter::keyed(Quota::per_minute(per_minute)),
        }
    }

    /// Counts one submission of `key`; `Err(seconds)` until it may submit again.
    fn admit(&self, key: &str) -> Result<(), u64> {
        if self.limiter.len() > PRUNE_ABOVE_KEYS {
            self.limiter.retain_recent();
        }
        self.limiter
            .check_key(&key.to_owned())
            .map_err(|not_until| {
                let wait = not_until.wait_time_from(DefaultClock::default().now());
                wait.as_secs() + u64::from(wait.subsec_nanos() > 0)
            })
    }
}

/// An extractor that admits a submission under the rate, or refuses it with 429. Listed
/// before the body, so a refused mission is never read.
pub(crate) struct Admitted;

impl FromRequestParts<AppState> for Admitted {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let Some(rate) = &state.submission_rate else {
            return Ok(Admitted);
        };
        let client = parts
            .extensions
            .get::<Client>()
            .cloned()
            .unwrap_or_default();
        let key = if client.id.is_empty() {
            parts
                .extensions
                .get::<ConnectInfo<std::net::SocketAddr>>()
                .map(|peer| peer.0.ip().to_string())
                .unwrap_or_default()
        } else {
            client.id
        };
        rate.admit(&key)
            .map(|()| Admitted)
            .map_err(|retry_after| ApiError::QuotaExceeded {
                detail: format!(
                    "this client sent more than {} missions in a minute, the most one client \
                     may (--max-submissions-per-minute); retry in {retry_after} s",
                    rate.per_minute
                ),
                retry_after,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_client_past_its_minute_waits_and_others_do_not() {
        let rate = SubmissionRate::new(NonZeroU32::new(3).unwrap());
        for _ in 0..3 {
            rate.admit("alpha").unwrap();
        }
        let wait = rate.admit("alpha").unwrap_err();
        assert!((1..=20).contains(&wait), "{wait}");
        rate.admit("beta").unwrap();
    }
}
