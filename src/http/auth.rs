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
use subtle::ConstantTimeEq;

use super::error::ApiError;
use super::state::AppState;
use crate::config::ApiToken;
use crate::jobs::Scope;

/// One configured token: its digest and the client it names.
#[derive(Clone)]
struct Entry {
    digest: [u8; 32],
    client: String,
    admin: bool,
}

/// The configured tokens, as digests. Empty: access is open.
#[derive(Clone, Default)]
pub(crate) struct ApiTokens {
    entries: Vec<Entry>,
}

impl std::fmt::Debug for ApiTokens {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ApiTokens({} configured)", self.entries.len())
    }
}

/// Who a request comes from, and so which jobs it sees: its client id (a token's name, or
/// for an unnamed token 16 hex digits of a second digest of it; empty when access is open)
/// and whether it is an operator. The id also scopes idempotency keys.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Client {
    pub id: String,
    pub admin: bool,
}

impl Client {
    /// The jobs this client sees: an operator every client's, anyone else its own.
    pub(crate) fn scope(&self) -> Scope {
        if self.admin {
            Scope::All
        } else {
            Scope::Client(self.id.clone())
        }
    }
}

/// The client the middleware recorded; the open default where it did not run.
impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Client {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        _state: &S,
    ) -> Result<Self, Self::Rejection> {
        Ok(parts
            .extensions
            .get::<Client>()
            .cloned()
            .unwrap_or_default())
    }
}

fn digest(token: &[u8]) -> [u8; 32] {
    Sha256::digest(token).into()
}

/// The id of an unnamed token's client: 8 bytes of a second digest, enough to keep clients
/// apart and useless to guess the token from.
fn unnamed_client(token: &[u8]) -> String {
    digest(&digest(token))[..8]
        .iter()
        .map(|byte| format!("{byte:02x}"))
        .collect()
}

impl ApiTokens {
    /// Keeps the digests of `tokens`, each with its client.
    pub(crate) fn new<'a>(tokens: impl IntoIterator<Item = &'a ApiToken>) -> ApiTokens {
        ApiTokens {
            entries: tokens
                .into_iter()
                .map(|token| Entry {
                    digest: digest(token.token.as_bytes()),
                    client: token
                        .client
                        .clone()
                        .unwrap_or_else(|| unnamed_client(token.token.as_bytes())),
                    admin: token.admin,
                })
                .collect(),
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }

    /// The client of `token` when it is one of the configured tokens; every digest is
    /// compared, in constant time each, without stopping at a match.
    pub(crate) fn client(&self, token: &[u8]) -> Option<Client> {
        let presented = digest(token);
        let mut found = None;
        for entry in &self.entries {
            let matched: bool = entry.digest.ct_eq(&presented).into();
            if matched {
                found = Some(Client {
                    id: entry.client.clone(),
                    admin: entry.admin,
                });
            }
        }
        found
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
        let client = token.and_then(|token| state.tokens.client(token));
        match client {
            Some(client) => client,
            None if guarded(request.uri().path(), state.metrics_public) => {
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
            None => Client::default(),
        }
    };
    request.extensions_mut().insert(client);
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn token(line: &str) -> ApiToken {
        ApiToken::from_line(line).unwrap()
    }

    #[test]
    fn every_configured_token_is_accepted_with_its_client_and_nothing_else() {
        let configured = [
            token("alpha-1"),
            token("beta beta-2"),
            token("ops ops-3 admin"),
        ];
        let tokens = ApiTokens::new(&configured);
        assert_eq!(tokens.len(), 3);
        let alpha = tokens.client(b"alpha-1").unwrap();
        assert_eq!(alpha.id, unnamed_client(b"alpha-1"));
        assert_eq!(alpha.id.len(), 16);
        assert!(!alpha.admin);
        assert_eq!(
            tokens.client(b"beta-2"),
            Some(Client {
                id: "beta".to_owned(),
                admin: false
            })
        );
        let ops = tokens.client(b"ops-3").unwrap();
        assert!(ops.admin);
        assert_eq!(ops.scope(), Scope::All);
        assert_eq!(alpha.scope(), Scope::Client(alpha.id.clone()));
        for wrong in [
            &b"alpha-"[..],
            b"alpha-10",
            b"",
            b"ALPHA-1",
            b"beta-2 ",
            b"beta",
        ] {
            assert!(tokens.client(wrong).is_none(), "{wrong:?}");
        }
        assert!(ApiTokens::default().client(b"alpha-1").is_none());
        assert_eq!(format!("{tokens:?}"), "ApiTokens(3 configured)");
    }

    #[test]
    fn token_lines_name_their_faults() {
        for (line, fault) in [
            ("ops t1 root", "the only role"),
            ("a b c d", "write TOKEN"),
            ("9lives t1", "starting with a letter"),
            ("bad/name t1", "letters, digits"),
        ] {
            let err = ApiToken::from_line(line).unwrap_err();
            assert!(err.contains(fault), "{line}: {err}");
        }
        assert!(!format!("{:?}", token("beta secret-2")).contains("secret-2"));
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
