//! Who may do what (`--auth tokens`): every request under `/api/v1`
//! (but `GET /api/v1/replica`, which peers ask) carries `Authorization:
//! Bearer <token>`, checked against the catalogue's hashes
//! (`store::tokens`); the stream takes a single-use ticket in its query
//! instead, since a browser cannot set headers on a WebSocket upgrade. A
//! request about a session, study or run of another token is answered 404,
//! as if it did not exist (an admin token sees all). Without auth
//! (`--auth none`, loopback only unless `--insecure-no-auth`) every request
//! is [`Principal::anyone`].
//!
//! Tokens are never written anywhere but the answer to `telar token
//! create`: not to logs (this module logs token ids only), not to errors,
//! not to metrics.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{FromRequestParts, Request, State};
use axum::http::request::Parts;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::listen::Peer;
use super::{ApiError, AppState};
use crate::store::Principal;

/// Whether requests need a token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum AuthMode {
    /// No tokens: everyone may do everything (a laptop).
    #[default]
    None,
    /// API tokens from `telar token create` (or `TELAR_ADMIN_TOKEN`).
    Tokens,
}

/// A value never to be printed: its `Debug` is a placeholder.
#[derive(Clone, PartialEq, Eq)]
pub struct Secret(pub String);

impl std::fmt::Debug for Secret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Secret(hidden)")
    }
}

/// Requests per second allowed each address and each token (`--rate-limit`),
/// with bursts of twice that; past it, 429 with `Retry-After`.
#[derive(Debug)]
pub struct RateLimits {
    per_second: u32,
    by_address: governor::DefaultKeyedRateLimiter<std::net::IpAddr>,
    by_token: governor::DefaultKeyedRateLimiter<String>,
}

impl RateLimits {
    /// `per_second` requests a second (0: no limit).
    pub fn new(per_second: u32) -> Option<Self> {
        let rate = std::num::NonZeroU32::new(per_second)?;
        let burst = std::num::NonZeroU32::new(per_second.saturating_mul(2)).unwrap_or(rate);
        let quota = governor::Quota::per_second(rate).allow_burst(burst);
        Some(Self {
            per_second,
            by_address: governor::RateLimiter::keyed(quota),
            by_token: governor::RateLimiter::keyed(quota),
        })
    }

    fn refused(&self, who: &str, wait: Duration) -> Response {
        let seconds = wait.as_secs() + u64::from(wait.subsec_nanos() > 0);
        let mut r = ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "rate_limited",
            format!(
                "more than {} requests a second from this {who} (--rate-limit); try again in {} s",
                self.per_second,
                seconds.max(1)
            ),
        )
        .into_response();
        if let Ok(v) = HeaderValue::from_str(&seconds.max(1).to_string()) {
            r.headers_mut().insert(header::RETRY_AFTER, v);
        }
        r
    }

    fn check_address(&self, ip: std::net::IpAddr) -> Result<(), Response> {
        self.by_address.check_key(&ip).map_err(|not_until| {
            let wait = not_until.wait_time_from(governor::clock::Clock::now(
                &governor::clock::DefaultClock::default(),
            ));
            self.refused("address", wait)
        })
    }

    fn check_token(&self, owner: &str) -> Result<(), Response> {
        self.by_token
            .check_key(&owner.to_string())
            .map_err(|not_until| {
                let wait = not_until.wait_time_from(governor::clock::Clock::now(
                    &governor::clock::DefaultClock::default(),
                ));
                self.refused("token", wait)
            })
    }

    /// Forget keys that have been quiet (called now and then).
    pub fn shrink(&self) {
        self.by_address.retain_recent();
        self.by_token.retain_recent();
    }
}

/// How long a stream ticket lasts.
pub const TICKET_LIFETIME: Duration = Duration::from_secs(30);
/// Tickets held at once (past it the oldest go).
const MAX_TICKETS: usize = 10_000;

#[derive(Debug, Clone)]
struct Ticket {
    session: String,
    who: Principal,
    expires: Instant,
}

/// Single-use stream tickets, in memory.
#[derive(Debug, Default)]
pub struct Tickets {
    held: Mutex<HashMap<String, Ticket>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Tickets {
    /// A ticket for `who` to open session `session`'s stream once, within
    /// [`TICKET_LIFETIME`].
    pub fn issue(&self, session: &str, who: &Principal) -> Result<String, ApiError> {
        let mut bytes = [0u8; 24];
        getrandom::fill(&mut bytes).map_err(|_| {
            ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "unavailable",
                "no random numbers for a ticket",
            )
        })?;
        let ticket: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        let now = Instant::now();
        let mut held = lock(&self.held);
        held.retain(|_, t| t.expires > now);
        if held.len() >= MAX_TICKETS {
            let oldest = held
                .iter()
                .min_by_key(|(_, t)| t.expires)
                .map(|(k, _)| k.clone());
            if let Some(k) = oldest {
                held.remove(&k);
            }
        }
        held.insert(
            ticket.clone(),
            Ticket {
                session: session.to_string(),
                who: who.clone(),
                expires: now + TICKET_LIFETIME,
            },
        );
        Ok(ticket)
    }

    /// Use `ticket` for session `session`'s stream: who it was issued to,
    /// or why not. Used or not, it is gone.
    fn redeem(&self, ticket: &str, session: &str) -> Result<Principal, &'static str> {
        let t = lock(&self.held)
            .remove(ticket)
            .ok_or("the ticket is unknown, used already or expired")?;
        if t.expires <= Instant::now() {
            return Err("the ticket is unknown, used already or expired");
        }
        if t.session != session {
            return Err("the ticket is for another session's stream");
        }
        Ok(t.who)
    }
}

/// The caller, as the auth middleware found it (401 if it found none).
#[derive(Debug, Clone)]
pub struct Who(pub Principal);

impl<S: Send + Sync> FromRequestParts<S> for Who {
    type Rejection = Response;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        parts
            .extensions
            .get::<Principal>()
            .cloned()
            .map(Who)
            .ok_or_else(|| unauthorized("this request needs a token"))
    }
}

/// 401 with the challenge and the JSON error.
pub fn unauthorized(message: &str) -> Response {
    let mut r = ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", message).into_response();
    r.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static("Bearer realm=\"telar\""),
    );
    r
}

/// Paths that need no token: the viewer's files, health, metrics, and
/// the replica's name (which peers ask).
fn open(path: &str) -> bool {
    !path.starts_with("/api/") || path == "/api/v1/replica"
}

/// The token of an `Authorization: Bearer` header; `Ok(None)` if there is
/// no such header, `Err` if it is there and malformed.
fn bearer(headers: &HeaderMap) -> Result<Option<&str>, &'static str> {
    let mut values = headers.get_all(header::AUTHORIZATION).iter();
    let Some(v) = values.next() else {
        return Ok(None);
    };
    if values.next().is_some() {
        return Err("send one Authorization header");
    }
    let v = v
        .to_str()
        .map_err(|_| "the Authorization header is not text")?;
    let (scheme, token) = v
        .split_once(' ')
        .ok_or("Authorization must read Bearer <token>")?;
    if !scheme.eq_ignore_ascii_case("bearer") || token.trim().is_empty() {
        return Err("Authorization must read Bearer <token>");
    }
    Ok(Some(token.trim()))
}

/// The `ticket` of a query string.
fn ticket_in(query: Option<&str>) -> Option<&str> {
    query?
        .split('&')
        .find_map(|kv| kv.strip_prefix("ticket="))
        .filter(|t| !t.is_empty())
}

/// What a path is about: `("session", id)` for `/api/v1/sessions/{id}...`,
/// and so for studies and runs.
fn subject(path: &str) -> Option<(&'static str, &str)> {
    for (prefix, kind) in [
        ("/api/v1/sessions/", "session"),
        ("/api/v1/studies/", "study"),
        ("/api/v1/runs/", "run"),
    ] {
        if let Some(rest) = path.strip_prefix(prefix) {
            let id = rest.split('/').next()?;
            return (!id.is_empty()).then_some((kind, id));
        }
    }
    None
}

/// The owner of session, study or run `id`, if there is one.
async fn owner_of(state: &AppState, id: &str) -> Result<Option<String>, ApiError> {
    if let Some(s) = state.registry.get(id) {
        return Ok(Some(s.owner.clone()));
    }
    if let Some(s) = state.studies.get(id) {
        return Ok(Some(s.owner.clone()));
    }
    let store = Arc::clone(&state.store);
    let id = id.to_string();
    let row = tokio::task::spawn_blocking(move || store.get(&id))
        .await
        .map_err(|_| store_down())?
        .map_err(|_| store_down())?;
    Ok(row.map(|r| r.owner))
}

fn store_down() -> ApiError {
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "store_unavailable",
        "the run store cannot be read",
    )
}

/// Middleware: find who is asking (a token, a stream ticket, or anyone
/// without auth), refuse what they may not see, and pass the
/// [`Principal`] on to the handlers.
pub async fn authenticate(State(state): State<AppState>, mut req: Request, next: Next) -> Response {
    let path = req.uri().path().to_string();
    if open(&path) {
        return next.run(req).await;
    }
    let limits = state.rate_limits.as_deref();
    if let (Some(limits), Some(peer)) = (limits, req.extensions().get::<Peer>())
        && let Err(r) = limits.check_address(peer.0.ip())
    {
        return r;
    }
    let who = match state.auth {
        AuthMode::None => Principal::anyone(),
        AuthMode::Tokens => {
            let token = bearer(req.headers()).map(|t| t.map(str::to_string));
            let ticket = ticket_in(req.uri().query()).map(str::to_string);
            match identify(&state, token, ticket, &path).await {
                Ok(who) => {
                    if let Some(Err(r)) = limits.map(|l| l.check_token(&who.owner)) {
                        return r;
                    }
                    who
                }
                Err(r) => return r,
            }
        }
    };
    if let Some((kind, id)) = subject(&path) {
        match owner_of(&state, id).await {
            Ok(Some(owner)) if !who.may_see(&owner) => {
                return ApiError::not_found(format!("no {kind} {id}"))
                    .with_field("id")
                    .into_response();
            }
            Ok(_) => {}
            Err(e) => return e.into_response(),
        }
    }
    req.extensions_mut().insert(who);
    next.run(req).await
}

/// The principal of a request with `--auth tokens`, or the 401.
async fn identify(
    state: &AppState,
    token: Result<Option<String>, &'static str>,
    ticket: Option<String>,
    path: &str,
) -> Result<Principal, Response> {
    let token = token.map_err(unauthorized)?;
    let Some(token) = token else {
        // A stream's upgrade may carry a ticket instead.
        if let (Some(("session", id)), Some(ticket)) = (subject(path), ticket)
            && path.ends_with("/stream")
        {
            return state.tickets.redeem(&ticket, id).map_err(unauthorized);
        }
        return Err(unauthorized(
            "this server needs a token: Authorization: Bearer <token> (telar token create)",
        ));
    };
    let store = Arc::clone(&state.store);
    let found = tokio::task::spawn_blocking(move || store.verify_token(&token))
        .await
        .map_err(|_| store_down().into_response())?
        .map_err(|_| store_down().into_response())?;
    found.ok_or_else(|| unauthorized("the token is not valid: unknown, revoked or mistyped"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_and_the_query_are_read_strictly() {
        let mut h = HeaderMap::new();
        assert_eq!(bearer(&h), Ok(None));
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("Bearer abc"),
        );
        assert_eq!(bearer(&h), Ok(Some("abc")));
        h.insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("bearer  abc "),
        );
        assert_eq!(bearer(&h), Ok(Some("abc")));
        for bad in ["Basic abc", "Bearer", "Bearer ", "abc"] {
            h.insert(header::AUTHORIZATION, HeaderValue::from_static(bad));
            assert!(bearer(&h).is_err(), "{bad}");
        }
        h.append(header::AUTHORIZATION, HeaderValue::from_static("Bearer x"));
        assert!(bearer(&h).is_err(), "two headers");
        assert_eq!(ticket_in(Some("a=1&ticket=xyz")), Some("xyz"));
        assert_eq!(ticket_in(Some("ticket=")), None);
        assert_eq!(
            subject("/api/v1/sessions/s1/stream"),
            Some(("session", "s1"))
        );
        assert_eq!(subject("/api/v1/runs/st2"), Some(("run", "st2")));
        assert_eq!(subject("/api/v1/sessions"), None);
        assert!(open("/healthz") && open("/static/app.js") && open("/api/v1/replica"));
        assert!(!open("/api/v1/sessions"));
    }

    #[test]
    fn a_ticket_is_for_one_session_and_one_use() {
        let t = Tickets::default();
        let who = Principal::anyone();
        let a = t.issue("s1", &who).expect("ticket");
        assert!(t.redeem(&a, "s2").is_err(), "another session");
        assert!(t.redeem(&a, "s1").is_err(), "gone after one try");
        let b = t.issue("s1", &who).expect("ticket");
        assert_eq!(t.redeem(&b, "s1"), Ok(who));
        assert!(t.redeem(&b, "s1").is_err(), "used");
    }
}
