//! Webhooks: when a job submitted with a `callback_url` ends, the job is POSTed there,
//! signed per the Standard Webhooks convention.
//!
//! The job's outbox row (see `jobs::Store`) is written with the job and made due in the same
//! transaction as its end, so no end goes unannounced. Every replica runs a [`Deliverer`]:
//! it claims due rows (one claimer per row, `SKIP LOCKED` on PostgreSQL), sends each within
//! a per-attempt timeout, and records the outcome on the row, conditional on its claim. A
//! failed attempt is tried again after an exponential backoff with jitter, up to
//! `max_attempts` attempts and `max_age` after the job's end; a claimer that dies leaves its
//! row to be claimed again once its claim expires. So a webhook is delivered at least once:
//! a receiver tells repeats apart by `webhook-id` (the job's id).
//!
//! `target` holds the SSRF rules, `sign` the signature, `send` the HTTP exchange.

mod send;
mod sign;
mod target;

use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use tokio::sync::Semaphore;
use tokio_util::sync::CancellationToken;
use tracing::{debug, info, warn};

use crate::jobs::{
    DeliveryClaim, DeliveryOutcome, DeliveryState, JobRecord, Store, StoreError, now_ms,
};
use crate::wire::{FieldPath, InputError};

pub use sign::{MIN_SECRET_BYTES, WebhookSecret};
pub use target::{AllowList, HostPattern, MAX_CALLBACK_URL_CHARS};

/// Attempts of one webhook, by default.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 8;
/// The per-attempt timeout (resolve, connect, TLS, request, answer), by default.
pub const DEFAULT_TIMEOUT_SECS: u64 = 10;
/// How long after a job's end its webhook is still tried, by default.
pub const DEFAULT_MAX_AGE_SECS: u64 = 24 * 3600;
/// The wait before the second attempt; each later wait doubles, up to [`MAX_BACKOFF`].
pub const RETRY_BASE: Duration = Duration::from_secs(1);
/// The longest wait between two attempts.
pub const MAX_BACKOFF: Duration = Duration::from_secs(600);
/// Webhooks one replica sends at once.
const CONCURRENCY: usize = 8;
/// How often an idle deliverer looks for due webhooks, besides when the store tells it
/// that a job changed.
const POLL_INTERVAL: Duration = Duration::from_millis(500);
/// How long a name lookup at submission may take.
const SUBMIT_LOOKUP_TIMEOUT: Duration = Duration::from_secs(2);
/// The longest `last_error` kept on a job.
const MAX_ERROR_CHARS: usize = 300;

/// The webhook settings; valid by construction. The default sends no webhooks (no secret,
/// no allowed host), and a mission with a `callback_url` is refused.
#[derive(Clone, Debug)]
pub struct WebhookConfig {
    secret: Option<WebhookSecret>,
    allow: AllowList,
    max_attempts: u32,
    timeout: Duration,
    max_age: Duration,
}

impl Default for WebhookConfig {
    /// No secret and no allowed host, with the default attempts, timeout and age.
    fn default() -> WebhookConfig {
        WebhookConfig {
            secret: None,
            allow: AllowList::default(),
            max_attempts: DEFAULT_MAX_ATTEMPTS,
            timeout: Duration::from_secs(DEFAULT_TIMEOUT_SECS),
            max_age: Duration::from_secs(DEFAULT_MAX_AGE_SECS),
        }
    }
}

impl WebhookConfig {
    /// Webhooks signed with `secret` (none: a `callback_url` is refused), to the hosts of
    /// `allow`.
    ///
    /// # Errors
    /// When `max_attempts` is 0, `timeout` is not within 1 s to 5 min, or `max_age` is zero.
    pub fn new(
        secret: Option<WebhookSecret>,
        allow: AllowList,
        max_attempts: u32,
        timeout: Duration,
        max_age: Duration,
    ) -> Result<WebhookConfig, String> {
        if max_attempts == 0 {
            return Err("--webhook-max-attempts is at least 1".to_owned());
        }
        if timeout < Duration::from_secs(1) || timeout > Duration::from_secs(300) {
            return Err("--webhook-timeout is 1 s to 5 min".to_owned());
        }
        if max_age.is_zero() {
            return Err("--webhook-max-age is more than 0".to_owned());
        }
        Ok(WebhookConfig {
            secret,
            allow,
            max_attempts,
            timeout,
            max_age,
        })
    }

    /// Whether this server sends webhooks at all.
    pub fn enabled(&self) -> bool {
        self.secret.is_some() && !self.allow.is_empty()
    }

    /// Checks a mission's `callback_url` at submission: the URL's form, the allow list, and
    /// (for a host allowed by a pattern) that its name does not resolve to a refused address
    /// now. Every attempt checks again.
    ///
    /// # Errors
    /// An [`InputError`] naming `callback_url`.
    pub(crate) async fn check_submission(&self, url: &str) -> Result<(), InputError> {
        let refuse = |why: String| InputError::at(FieldPath::new("callback_url"), why);
        if self.secret.is_none() {
            return Err(refuse(
                "this server sends no webhooks: the operator has set no --webhook-secret"
                    .to_owned(),
            ));
        }
        let target = target::check_url(url, &self.allow).map_err(refuse)?;
        if target.allowed == target::Allowed::ByPattern
            && target.host.parse::<std::net::IpAddr>().is_err()
        {
            // A lookup that fails or is slow is left to the attempts, which check again.
            if let Ok(Ok(addrs)) =
                tokio::time::timeout(SUBMIT_LOOKUP_TIMEOUT, target::resolve(&target)).await
            {
                target::checked(&target, addrs).map_err(refuse)?;
            }
        }
        Ok(())
    }
}

/// Makes the body of a job's webhook from its stored row (the HTTP layer's job view).
pub(crate) type Render = fn(JobRecord) -> Result<Vec<u8>, StoreError>;

/// What to do after a failed attempt.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Next {
    /// Try again at this time (ms).
    RetryAt(i64),
    GiveUp,
}

/// After failed attempt `attempt` (1 for the first) at `now`, of a job that ended at
/// `ended_at`: wait `RETRY_BASE * 2^(attempt-1)` (at most [`MAX_BACKOFF`]) scaled by
/// `jitter` (0.5 to 1, spreading the retries of many webhooks), unless the attempts are
/// used up or the next one would come past `max_age`. Pure.
pub(crate) fn next_attempt(
    attempt: u32,
    max_attempts: u32,
    now: i64,
    ended_at: i64,
    max_age: Duration,
    jitter: f64,
) -> Next {
    if attempt >= max_attempts {
        return Next::GiveUp;
    }
    let base = RETRY_BASE.as_millis() as f64;
    let backoff = (base * 2f64.powi(i32::try_from(attempt - 1).unwrap_or(30).min(30)))
        .min(MAX_BACKOFF.as_millis() as f64);
    let wait = (backoff * jitter.clamp(0.5, 1.0)) as i64;
    let at = now.saturating_add(wait.max(1));
    let deadline = ended_at.saturating_add(i64::try_from(max_age.as_millis()).unwrap_or(i64::MAX));
    if at > deadline {
        Next::GiveUp
    } else {
        Next::RetryAt(at)
    }
}

/// The deliverer of one replica.
pub struct Deliverer {
    store: Store,
    config: Arc<WebhookConfig>,
    render: Render,
    slots: Arc<Semaphore>,
}

impl Deliverer {
    pub(crate) fn new(store: Store, config: WebhookConfig, render: Render) -> Deliverer {
        Deliverer {
            store,
            config: Arc::new(config),
            render,
            slots: Arc::new(Semaphore::new(CONCURRENCY)),
        }
    }

    /// Claims and sends due webhooks until `stop`. An attempt cut short by the stop is
    /// claimed again (by any replica) once its claim expires.
    pub(crate) async fn run(self, stop: CancellationToken) {
        let mut changes = self.store.changes();
        let mut tasks = tokio::task::JoinSet::new();
        loop {
            // As many claims as free slots; an empty claim ends the round.
            loop {
                let Ok(permit) = Arc::clone(&self.slots).try_acquire_owned() else {
                    break;
                };
                let now = now_ms();
                // The claim outlasts the attempt's timeout, so it expires only if this
                // replica died or hung.
                let claim_for =
                    i64::try_from(self.config.timeout.as_millis()).unwrap_or(0) * 2 + 5_000;
                match self.store.claim_delivery(now, now + claim_for).await {
                    Ok(Some(claim)) => {
                        let attempt = Attempt {
                            store: self.store.clone(),
                            config: Arc::clone(&self.config),
                            render: self.render,
                        };
                        tasks.spawn(async move {
                            attempt.run(claim).await;
                            drop(permit);
                        });
                    }
                    Ok(None) => break,
                    Err(StoreError::Closed) => return,
                    Err(err) => {
                        debug!(error = %err, "cannot claim a webhook now");
                        break;
                    }
                }
            }
            while tasks.try_join_next().is_some() {}
            tokio::select! {
                () = tokio::time::sleep(POLL_INTERVAL) => {}
                () = changed(&mut changes) => {}
                Some(_) = tasks.join_next(), if !tasks.is_empty() => {}
                () = stop.cancelled() => {
                    tasks.abort_all();
                    return;
                }
            }
        }
    }
}

/// Waits for the store's next change notification; forever without them.
async fn changed(changes: &mut Option<tokio::sync::watch::Receiver<u64>>) {
    if let Some(receiver) = changes.as_mut()
        && receiver.changed().await.is_ok()
    {
        return;
    }
    *changes = None;
    std::future::pending::<()>().await;
}

/// One claimed attempt.
struct Attempt {
    store: Store,
    config: Arc<WebhookConfig>,
    render: Render,
}

impl Attempt {
    async fn run(self, claim: DeliveryClaim) {
        let id = claim.job_id;
        let outcome = self.send(&claim).await;
        let at = now_ms();
        let outcome = match outcome {
            Ok(status) if (200..300).contains(&status) => DeliveryOutcome {
                state: DeliveryState::Delivered,
                status: Some(status),
                error: None,
                next_attempt_at: None,
                at,
            },
            failed => {
                let (status, error) = match failed {
                    Ok(status) if (300..400).contains(&status) => {
                        (Some(status), Some("redirects are not followed".to_owned()))
                    }
                    Ok(status) => (Some(status), None),
                    Err(error) => (None, Some(truncate(error))),
                };
                let jitter = 0.5 + rand::random::<f64>() * 0.5;
                let next = next_attempt(
                    claim.attempt,
                    self.config.max_attempts,
                    at,
                    claim.ended_at,
                    self.config.max_age,
                    jitter,
                );
                let (state, next_attempt_at) = match next {
                    Next::RetryAt(when) => (DeliveryState::Pending, Some(when)),
                    Next::GiveUp => (DeliveryState::Failed, None),
                };
                DeliveryOutcome {
                    state,
                    status,
                    error,
                    next_attempt_at,
                    at,
                }
            }
        };
        match outcome.state {
            DeliveryState::Delivered => {
                info!(job_id = %id, attempt = claim.attempt, "webhook delivered");
            }
            DeliveryState::Failed => warn!(
                job_id = %id,
                attempt = claim.attempt,
                status = ?outcome.status,
                error = ?outcome.error,
                "webhook given up"
            ),
            _ => debug!(
                job_id = %id,
                attempt = claim.attempt,
                status = ?outcome.status,
                error = ?outcome.error,
                "webhook attempt failed; it is tried again"
            ),
        }
        match self.store.record_delivery(id, claim.attempt, outcome).await {
            Ok(true) => {}
            Ok(false) => debug!(job_id = %id, "a webhook attempt's claim was taken over"),
            // The row stays claimed until its claim expires, then is tried again.
            Err(err) => warn!(job_id = %id, error = %err, "cannot record a webhook attempt"),
        }
    }

    /// Renders, signs and sends the job; the status of the answer, or why none came.
    async fn send(&self, claim: &DeliveryClaim) -> Result<u16, String> {
        let secret = self
            .config
            .secret
            .as_ref()
            .ok_or("this server has no --webhook-secret now")?;
        // The allow list may have changed since the job was accepted: check again.
        let target = target::check_url(&claim.url, &self.config.allow)?;
        let record = self
            .store
            .get(claim.job_id)
            .await
            .map_err(|err| format!("cannot read the job: {err}"))?
            .ok_or("the job is gone")?;
        let body = (self.render)(record).map_err(|err| err.to_string())?;
        let id = claim.job_id.to_string();
        let timestamp = now_ms() / 1000;
        let signed = send::Signed {
            signature: secret.sign(&id, timestamp, &body),
            id,
            timestamp,
        };
        tokio::time::timeout(
            self.config.timeout,
            send::post(&target, &signed, Bytes::from(body)),
        )
        .await
        .map_err(|_| format!("no answer within {} s", self.config.timeout.as_secs()))?
    }
}

fn truncate(mut text: String) -> String {
    if text.chars().count() > MAX_ERROR_CHARS {
        text = text.chars().take(MAX_ERROR_CHARS).collect::<String>() + "...";
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    const DAY: Duration = Duration::from_secs(24 * 3600);

    #[test]
    fn retries_back_off_and_stop() {
        let at = |attempt, jitter| next_attempt(attempt, 8, 0, 0, DAY, jitter);
        assert_eq!(at(1, 1.0), Next::RetryAt(1_000));
        assert_eq!(at(2, 1.0), Next::RetryAt(2_000));
        assert_eq!(at(3, 0.5), Next::RetryAt(2_000));
        assert_eq!(at(7, 1.0), Next::RetryAt(64_000));
        assert_eq!(at(8, 1.0), Next::GiveUp);
        // The wait is capped, and jitter stays within [0.5, 1].
        assert_eq!(
            next_attempt(20, 30, 0, 0, DAY, 9.0),
            Next::RetryAt(MAX_BACKOFF.as_millis() as i64)
        );
        // Too old: the next attempt would come past the age limit.
        assert_eq!(
            next_attempt(2, 8, 59_000, 0, Duration::from_secs(60), 1.0),
            Next::GiveUp
        );
    }

    #[test]
    fn settings_are_checked() {
        let secret = || Some("a secret of enough bytes".parse().unwrap());
        let ok = WebhookConfig::new(
            secret(),
            AllowList::default(),
            3,
            Duration::from_secs(5),
            DAY,
        );
        assert!(ok.is_ok_and(|config| !config.enabled()));
        assert!(
            WebhookConfig::new(
                secret(),
                AllowList::default(),
                0,
                Duration::from_secs(5),
                DAY
            )
            .is_err()
        );
        assert!(
            WebhookConfig::new(secret(), AllowList::default(), 3, Duration::ZERO, DAY).is_err()
        );
        assert!(
            WebhookConfig::new(
                secret(),
                AllowList::default(),
                3,
                Duration::from_secs(5),
                Duration::ZERO
            )
            .is_err()
        );
    }

    #[tokio::test]
    async fn a_callback_is_refused_without_a_secret_or_an_allowed_host() {
        let none = WebhookConfig::default();
        let err = none
            .check_submission("https://hooks.example.org/")
            .await
            .unwrap_err();
        assert_eq!(err.field(), "callback_url");
        assert!(err.detail.contains("no --webhook-secret"), "{}", err.detail);
        let config = WebhookConfig::new(
            Some("a secret of enough bytes".parse().unwrap()),
            AllowList::new(vec!["*.example.org".parse().unwrap()]),
            3,
            Duration::from_secs(5),
            DAY,
        )
        .unwrap();
        for url in [
            "https://10.0.0.1/",
            "https://169.254.169.254/",
            "https://[::1]/",
            "https://localhost/",
        ] {
            let err = config.check_submission(url).await.unwrap_err();
            assert_eq!(err.pointer(), "/callback_url", "{url}");
        }
    }
}
