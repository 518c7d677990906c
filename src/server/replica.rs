//! Many replicas behind one Service: which replica owns a session, and how
//! a request that reached the wrong one is sent on.
//!
//! A session, and a study, lives in the memory of the replica that created
//! it. A replica started with a name (`--replica`, in Kubernetes the pod's
//! name) puts that name into every id it hands out: `NAME.s3`, `NAME.st2`.
//! A request for `/api/v1/sessions/{id}/...` or `/api/v1/studies/{id}/...`
//! whose id names another replica never reaches a handler here:
//!
//! - if a peer answers to that name, the answer is `307 Temporary Redirect`
//!   to the same path and query on the peer's advertised URL (307 keeps the
//!   method and body, so a `POST .../pause` is repeated there), with a JSON
//!   body of code `elsewhere` that names the replica and the location;
//! - if none does, `404` with code `replica_gone`: the replica stopped, and
//!   its sessions ended with it (drained replicas end their sessions as
//!   interrupted, with whole recordings).
//!
//! Replicas learn each other's names by asking `GET /api/v1/replica` of
//! each peer (`--peers`: base URLs, or `dns:HOST:PORT`, which resolves
//! `HOST` to all its addresses, as a headless Service does). The answers
//! are kept: looked up again when a name is missing (at most once a second)
//! and when they are older than five seconds. A named replica that
//! advertises its URL also announces it in the run catalogue, at start
//! and once a minute, and withdraws it at shutdown: replicas that share a
//! PostgreSQL catalogue find a name no peer answers to there (an
//! announcement counts for three minutes), with no `--peers` at all.
//!
//! Every session view carries `replica` and, where the replica knows its
//! own address (`--advertise-url`), an absolute `stream_url` and `url`, so
//! a client that created a session talks to its replica directly from then
//! on; the redirect is the backstop for clients that come through the
//! Service.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use axum::Json;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde_json::json;

use super::{ApiError, AppState};

/// How this replica names itself and finds the others.
#[derive(Debug, Clone, Default)]
pub struct ReplicaConfig {
    /// This replica's name (lower-case letters, digits, `-`: a pod name), put into every id; `None` for a
    /// server that runs alone (ids `s1`, `st1`).
    pub name: Option<String>,
    /// This replica's own base URL as clients reach it
    /// (`http://10.1.2.3:8080`).
    pub advertise_url: Option<String>,
    /// Where the other replicas are: base URLs, or `dns:HOST:PORT`.
    pub peers: Vec<String>,
}

impl ReplicaConfig {
    /// Check the settings; the message names the one that is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(name) = &self.name
            && !is_replica_name(name)
        {
            return Err(format!(
                "--replica {name:?}: a replica name is 1 to 253 lower-case letters, digits and \
                 '-', not starting or ending with '-'"
            ));
        }
        if let Some(url) = &self.advertise_url
            && !is_base_url(url)
        {
            return Err(format!(
                "--advertise-url {url:?}: give http://HOST[:PORT] or https://HOST[:PORT], no path"
            ));
        }
        for p in &self.peers {
            let ok = match p.strip_prefix("dns:") {
                Some(hp) => hp.rsplit_once(':').is_some_and(|(h, port)| {
                    !h.is_empty() && port.parse::<u16>().is_ok_and(|n| n > 0)
                }),
                None => is_base_url(p),
            };
            if !ok {
                return Err(format!(
                    "--peers {p:?}: give http://HOST[:PORT] or dns:HOST:PORT"
                ));
            }
        }
        if !self.peers.is_empty() && self.name.is_none() {
            return Err("--peers needs --replica: ids must name their replica".into());
        }
        Ok(())
    }

    /// The prefix of every id this replica hands out (`NAME.` or empty).
    pub fn id_prefix(&self) -> String {
        self.name
            .as_ref()
            .map(|n| format!("{n}."))
            .unwrap_or_default()
    }
}

fn is_replica_name(s: &str) -> bool {
    (1..=253).contains(&s.len())
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
        && !s.starts_with('-')
        && !s.ends_with('-')
}

fn is_base_url(s: &str) -> bool {
    let rest = s
        .strip_prefix("http://")
        .or_else(|| s.strip_prefix("https://"));
    rest.is_some_and(|r| {
        !r.is_empty()
            && !r.contains('/')
            && !r.contains('?')
            && !r.contains('#')
            && !r.contains(char::is_whitespace)
    })
}

/// The replica an id names, if it names one (`NAME.s3` → `NAME`).
pub fn owner_of(id: &str) -> Option<&str> {
    id.rsplit_once('.').map(|(name, _)| name)
}

/// What `GET /api/v1/replica` answers.
#[derive(Debug, Clone, Serialize)]
pub struct ReplicaView {
    pub name: Option<String>,
    pub url: Option<String>,
    pub sessions: usize,
    pub studies: usize,
    pub ready: bool,
}

/// The peers' names and URLs, as last asked.
#[derive(Debug, Default)]
pub struct Peers {
    known: Mutex<Known>,
}

#[derive(Debug, Default)]
struct Known {
    by_name: HashMap<String, String>,
    asked: Option<Instant>,
}

const ASK_AGAIN_AFTER: Duration = Duration::from_secs(5);
const ASK_AT_MOST_EVERY: Duration = Duration::from_secs(1);
const PEER_TIMEOUT: Duration = Duration::from_secs(2);

fn lock(m: &Mutex<Known>) -> std::sync::MutexGuard<'_, Known> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Peers {
    /// The base URL of the peer called `name`, asking the peers again when
    /// the answers are missing it or old.
    pub async fn url_of(&self, config: &ReplicaConfig, name: &str) -> Option<String> {
        let (hit, stale, may_ask) = {
            let k = lock(&self.known);
            let age = k.asked.map(|t| t.elapsed());
            (
                k.by_name.get(name).cloned(),
                age.is_none_or(|a| a > ASK_AGAIN_AFTER),
                age.is_none_or(|a| a > ASK_AT_MOST_EVERY),
            )
        };
        // A fresh answer, or none allowed yet: use what is known.
        if (hit.is_some() && !stale) || !may_ask {
            return hit;
        }
        let by_name = ask_peers(&config.peers).await;
        let url = by_name.get(name).cloned();
        let mut k = lock(&self.known);
        k.by_name = by_name;
        k.asked = Some(Instant::now());
        url
    }
}

/// Ask every peer its name: name → advertised URL (or the URL it was
/// reached at, when it advertises none).
async fn ask_peers(peers: &[String]) -> HashMap<String, String> {
    let mut urls = Vec::new();
    for p in peers {
        match p.strip_prefix("dns:") {
            Some(host_port) => match tokio::net::lookup_host(host_port).await {
                Ok(addrs) => urls.extend(addrs.map(|a| format!("http://{a}"))),
                Err(e) => tracing::warn!(peers = %p, error = %e, "cannot resolve peers"),
            },
            None => urls.push(p.trim_end_matches('/').to_string()),
        }
    }
    let client = match reqwest::Client::builder().timeout(PEER_TIMEOUT).build() {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!(error = %e, "no HTTP client for peers");
            return HashMap::new();
        }
    };
    let asks = urls.into_iter().map(|base| {
        let client = client.clone();
        async move {
            let answer = client
                .get(format!("{base}/api/v1/replica"))
                .send()
                .await
                .ok()?
                .json::<serde_json::Value>()
                .await
                .ok()?;
            let name = answer.get("name")?.as_str()?.to_string();
            let url = answer
                .get("url")
                .and_then(|u| u.as_str())
                .map_or(base, str::to_string);
            Some((name, url))
        }
    });
    futures_util::future::join_all(asks)
        .await
        .into_iter()
        .flatten()
        .collect()
}

/// The id in a session's or a study's path, or in the path of a run's
/// file (the file is on its replica's disk; the run's row, in a shared
/// catalogue, any replica answers), if this is one.
fn id_in_path(path: &str) -> Option<&str> {
    let rest = path
        .strip_prefix("/api/v1/sessions/")
        .or_else(|| path.strip_prefix("/api/v1/studies/"))
        .or_else(|| {
            path.strip_prefix("/api/v1/runs/")
                .filter(|rest| rest.contains("/files/"))
        })?;
    let id = rest.split('/').next()?;
    (!id.is_empty()).then_some(id)
}

/// How long a replica's announcement in the catalogue counts (it is
/// renewed once a minute).
const ANNOUNCED_FOR: Duration = Duration::from_secs(180);

/// The URL replica `name` announced in the catalogue lately, if it did
/// (replicas that share a PostgreSQL catalogue find each other so, with
/// no `--peers`).
async fn announced_url(state: &AppState, name: &str) -> Option<String> {
    let store = std::sync::Arc::clone(&state.store);
    let name = name.to_string();
    let since = crate::io::timestamp::unix_ms(std::time::SystemTime::now())
        - ANNOUNCED_FOR.as_millis() as i64;
    let found = tokio::task::spawn_blocking(move || store.replica_url(&name, since)).await;
    match found {
        Ok(Ok(url)) => url,
        Ok(Err(e)) => {
            tracing::warn!("cannot look up a replica in the catalogue: {e}");
            None
        }
        Err(_) => None,
    }
}

/// Middleware: send a request for another replica's session or study there.
pub async fn route_to_owner(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let Some(me) = state.replica.name.as_deref() else {
        return next.run(req).await;
    };
    let Some(id) = id_in_path(req.uri().path()) else {
        return next.run(req).await;
    };
    let Some(owner) = owner_of(id) else {
        return next.run(req).await;
    };
    if owner == me {
        return next.run(req).await;
    }
    let (id, owner) = (id.to_string(), owner.to_string());
    let url = match state.peers.url_of(&state.replica, &owner).await {
        Some(url) => Some(url),
        None => announced_url(&state, &owner).await,
    };
    match url {
        Some(base) => {
            let path = req
                .uri()
                .path_and_query()
                .map_or(req.uri().path(), |pq| pq.as_str());
            let location = format!("{base}{path}");
            let body = json!({
                "error": {
                    "code": "elsewhere",
                    "message": format!("{id} lives on replica {owner}, at {base}"),
                    "field": "id",
                },
                "replica": owner,
                "location": location,
            });
            let mut r = (StatusCode::TEMPORARY_REDIRECT, Json(body)).into_response();
            match HeaderValue::from_str(&location) {
                Ok(v) => {
                    r.headers_mut().insert(header::LOCATION, v);
                    r
                }
                Err(_) => ApiError::new(
                    StatusCode::BAD_GATEWAY,
                    "bad_peer",
                    format!("replica {owner} advertises an unusable URL"),
                )
                .into_response(),
            }
        }
        None => ApiError::new(
            StatusCode::NOT_FOUND,
            "replica_gone",
            format!(
                "{id} lived on replica {owner}, which no peer knows now: it has stopped, and its \
                 sessions ended with it"
            ),
        )
        .with_field("id")
        .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_name_their_replica() {
        assert_eq!(owner_of("telar-5d8f-x2v.s3"), Some("telar-5d8f-x2v"));
        assert_eq!(owner_of("s3"), None);
        assert_eq!(id_in_path("/api/v1/sessions/a.s1/stream"), Some("a.s1"));
        assert_eq!(id_in_path("/api/v1/studies/a.st2"), Some("a.st2"));
        assert_eq!(id_in_path("/api/v1/sessions"), None);
        assert_eq!(id_in_path("/api/v1/sessions/"), None);
        assert_eq!(id_in_path("/healthz"), None);
        assert_eq!(
            id_in_path("/api/v1/runs/b.s3/files/series.csv"),
            Some("b.s3")
        );
        assert_eq!(
            id_in_path("/api/v1/runs/b.s3"),
            None,
            "a shared catalogue answers"
        );
        assert_eq!(id_in_path("/api/v1/runs"), None);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |c: ReplicaConfig, what: &str| {
            let e = c.validate().expect_err(what);
            assert!(e.contains(what), "{e}");
        };
        bad(
            ReplicaConfig {
                name: Some("Has.Dot".into()),
                ..Default::default()
            },
            "--replica",
        );
        bad(
            ReplicaConfig {
                name: Some("a".into()),
                advertise_url: Some("10.0.0.1:8080".into()),
                ..Default::default()
            },
            "--advertise-url",
        );
        bad(
            ReplicaConfig {
                name: Some("a".into()),
                peers: vec!["dns:telar-peers".into()],
                ..Default::default()
            },
            "--peers",
        );
        bad(
            ReplicaConfig {
                peers: vec!["http://b:8080".into()],
                ..Default::default()
            },
            "--replica",
        );
        let good = ReplicaConfig {
            name: Some("telar-7c9-abcde".into()),
            advertise_url: Some("http://10.0.0.1:8080".into()),
            peers: vec![
                "dns:telar-peers.default.svc:8080".into(),
                "http://b:1".into(),
            ],
        };
        assert_eq!(good.validate(), Ok(()));
        assert_eq!(good.id_prefix(), "telar-7c9-abcde.");
    }
}
