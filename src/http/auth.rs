//! Optional bearer-token access: when tokens are configured, every `/v1` route (and
//! `/metrics` unless it is public) needs `Authorization: Bearer <token>`.
//!
//! Tokens are kept only as SHA-256 digests. A presented token is hashed and compared with
//! every configured digest in constant time, without stopping at a match, so neither the
//! answer's timing nor its length tells how much of a token was right. The `Authorization`
//! header is marked sensitive in `http::app`, so traces never print it.

use axum::extract::{Request, State};
use axum::http::header;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use subtle::{Choice, ConstantTimeEq};

use super::error::ApiError;
use super::state::AppState;

/// The configured tokens, as digests. Empty: access is open.
#[derive(Clone, Default)]
pub(crate) struct ApiTokens {
    digests: Vec<[u8; 32]>,
}

impl std::fmt::Debug for ApiTokens {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApiTokens({} configured)", self.digests.len())
    }
}

/// Who a request comes from: a short digest of its token (scopes idempotency keys), or
/// empty when access is open.
#[derive(Clone, Debug, Default)]
pub(crate) struct Client(pub String);

fn digest(token: &[u8]) -> [u8; 32] {
    Sha256::digest(token).into()
}

impl ApiTokens {
    /// Keeps the digests of `tokens`; empty tokens are skipped.
    pub(crate) fn new<'a>(tokens: impl IntoIterator<Item = &'a str>) -> ApiTokens {
        ApiTokens {
            digests: tokens
                .into_iter()
                .map(str::trim)
                .filter(|token| !token.is_empty())
                .map(|token| digest(token.as_bytes()))
                .collect(),
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.digests.is_empty()
    }

    pub(crate) fn len(&self) -> usize {
        self.digests.len()
    }

    /// Whether `token` is one of the configured tokens; every digest is compared.
    pub(crate) fn accepts(&self, token: &[u8]) -> bool {
        let presented = digest(token);
        let mut matched = Choice::from(0);
        for known in &self.digests {
            matched |= known.ct_eq(&presented);
        }
        bool::from(matched)
    }
}

/// The bearer token of a request, if it has one.
fn bearer(request: &Request) -> Option<&[u8]> {
    let value = request.headers().get(header::AUTHORIZATION)?.as_bytes();
    let (scheme, token) = value.split_at_checked(7)?;
    if !scheme.eq_ignore_ascii_case(b"bearer ") {
        return None;
    }
    let token = token.trim_ascii();
    (!token.is_empty()).then_some(token)
}

/// Whether a path needs a token when tokens are configured.
fn guarded(path: &str, metrics_public: bool) -> bool {
    path == "/v1" || path.starts_with("/v1/") || (path == "/metrics" && !metrics_public)
}

/// The middleware: answers 401 with `WWW-Authenticate: Bearer` and a problem when a guarded
/// route lacks a valid token; otherwise records the [`Client`] for the handlers.
pub(crate) async fn require_token(
    State(state): State<AppState>,
    mut request: Request,
    next: Next,
) -> Response {
    let client = if state.tokens.is_empty() {
        Client::default()
    } else {
        let token = bearer(&request);
        let accepted = token.is_some_and(|token| state.tokens.accepts(token));
        if !accepted && guarded(request.uri().path(), state.metrics_public) {
            let detail = if token.is_some() {
                "the bearer token is not valid"
            } else {
                "this route needs an Authorization: Bearer <token> header"
            };
            return ApiError::Unauthorized {
                detail: detail.to_owned(),
            }
            .into_response();
        }
        // 8 bytes of a second digest: enough to keep clients apart, and useless to guess
        // the token from.
        let scope = token
            .map(|token| digest(&digest(token)))
            .unwrap_or_default();
        Client(
            scope[..8]
                .iter()
                .map(|byte| format!("{byte:02x}"))
                .collect(),
        )
    };
    request.extensions_mut().insert(client);
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_configured_token_is_accepted_and_nothing_else() {
        let tokens = ApiTokens::new(["alpha-1", " beta-2 ", ""]);
        assert_eq!(tokens.len(), 2);
        assert!(tokens.accepts(b"alpha-1"));
        assert!(tokens.accepts(b"beta-2"));
        for wrong in [&b"alpha-"[..], b"alpha-10", b"", b"ALPHA-1", b"beta-2 "] {
            assert!(!tokens.accepts(wrong), "{wrong:?}");
        }
        assert!(!ApiTokens::default().accepts(b"alpha-1"));
        assert_eq!(format!("{tokens:?}"), "ApiTokens(2 configured)");
    }

    #[test]
    fn only_v1_and_private_metrics_are_guarded() {
        assert!(guarded("/v1/jobs", false));
        assert!(guarded("/v1", true));
        assert!(guarded("/metrics", false));
        assert!(!guarded("/metrics", true));
        assert!(!guarded("/healthz", false));
        assert!(!guarded("/readyz", false));
        assert!(!guarded("/v1x", false));
    }
}
