//! Who may do what, against a real `telar serve --auth tokens`: a corpus
//! of requests, each with the status it must get and never a 5xx (no
//! token, malformed headers, wrong, unknown and revoked tokens, a token in
//! the wrong place, another owner's ids on every REST route and on the
//! stream, reused and misdirected tickets, a foreign origin with a valid
//! token, quotas just past their limit); run against a server logging text
//! and one logging JSON, after which no token or ticket is in either log
//! or in `/metrics`. Then the rate limit, and the refusal to serve an
//! outside address without auth.

use std::path::Path;
use std::time::Duration;

use reqwest::header::{AUTHORIZATION, HeaderMap};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

use crate::common;

fn spec(n: u32) -> Value {
    json!({
        "spec": {
            "version": 1,
            "grid": { "nx": n, "ny": n, "spacing": 0.1, "orientation": "vertical" },
            "springs": { "topology": 8, "stiffness": 500 },
            "damping": 0.5,
            "pins": { "preset": "top_edge" },
            "integrator": { "method": "beeman", "dt": 1e-3 },
            "run": { "duration": 100.0, "record_interval": 0.01 }
        },
        "fps": 10
    })
}

/// `telar token ARGS --data-dir DATA`: its stdout.
fn telar_token(data: &Path, args: &[&str]) -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_telar"))
        .arg("token")
        .args(args)
        .arg("--data-dir")
        .arg(data)
        .output()
        .expect("telar token");
    assert!(
        out.status.success(),
        "telar token {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("utf-8")
        .trim()
        .to_string()
}

struct Tokens {
    alice: String,
    bob: String,
    admin: String,
    carol: String,
    /// 100 particles at most.
    dave: String,
    /// 1 byte of files at most.
    eve: String,
}

impl Tokens {
    fn make(data: &Path) -> Self {
        let create = |name: &str, more: &[&str]| {
            let mut args = vec!["create", "--name", name];
            args.extend_from_slice(more);
            telar_token(data, &args)
        };
        Self {
            alice: create("alice", &["--max-sessions", "1", "--max-studies", "1"]),
            bob: create("bob", &[]),
            admin: create("root", &["--admin"]),
            carol: create("carol", &[]),
            dave: create("dave", &["--max-particles", "100"]),
            eve: create("eve", &["--max-stored-bytes", "1"]),
        }
    }

    fn secrets(&self) -> Vec<String> {
        [
            &self.alice,
            &self.bob,
            &self.admin,
            &self.carol,
            &self.dave,
            &self.eve,
        ]
        .iter()
        .map(|t| t.rsplit('_').next().expect("secret").to_string())
        .collect()
    }
}

fn id_of(token: &str) -> &str {
    token.split('_').nth(1).expect("id")
}

async fn send(r: reqwest::RequestBuilder) -> (u16, Value, HeaderMap) {
    let r = r.send().await.expect("send");
    let status = r.status().as_u16();
    let headers = r.headers().clone();
    (status, r.json().await.unwrap_or(Value::Null), headers)
}

/// The status a WebSocket upgrade to `url` gets (101 if it opens).
async fn ws_status(url: &str, headers: &[(&str, &str)]) -> u16 {
    let mut req = url.into_client_request().expect("request");
    for (k, v) in headers {
        req.headers_mut().insert(
            reqwest::header::HeaderName::from_bytes(k.as_bytes()).expect("name"),
            v.parse().expect("value"),
        );
    }
    match tokio_tungstenite::connect_async(req).await {
        Ok(_) => 101,
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => r.status().as_u16(),
        Err(e) => panic!("{url}: {e}"),
    }
}

/// Checks, each `(what, got, want)`.
#[derive(Default)]
struct Corpus {
    cases: Vec<(String, u16, u16)>,
}

impl Corpus {
    fn check(&mut self, what: impl Into<String>, got: u16, want: u16) {
        self.cases.push((what.into(), got, want));
    }

    fn assert_all(&self) {
        let wrong: Vec<String> = self
            .cases
            .iter()
            .filter(|(_, got, want)| got != want)
            .map(|(what, got, want)| format!("{what}: {got}, want {want}"))
            .collect();
        let server_errors: Vec<&String> = self
            .cases
            .iter()
            .filter(|(_, got, _)| *got >= 500)
            .map(|(what, _, _)| what)
            .collect();
        assert!(server_errors.is_empty(), "5xx: {server_errors:?}");
        assert!(
            wrong.is_empty(),
            "{} of {} cases:\n{}",
            wrong.len(),
            self.cases.len(),
            wrong.join("\n")
        );
        assert!(self.cases.len() >= 30, "{} cases", self.cases.len());
    }
}

/// The corpus against the server at `base`; the tickets it was given.
async fn corpus(base: &str, data: &Path, t: &Tokens) -> Vec<String> {
    let c = reqwest::Client::new();
    let mut k = Corpus::default();
    let bearer = |tok: &str| format!("Bearer {tok}");
    let api = |path: &str| format!("{base}/api/v1{path}");
    let mut tickets = Vec::new();

    // Open routes.
    for path in ["/healthz", "/readyz", "/", "/api/v1/replica", "/metrics"] {
        let (s, _, _) = send(c.get(format!("{base}{path}"))).await;
        k.check(format!("GET {path} without a token"), s, 200);
    }

    // No token, bad headers, bad tokens.
    let (s, v, h) = send(c.get(api("/sessions"))).await;
    k.check("no token", s, 401);
    assert_eq!(v["error"]["code"], "unauthorized", "{v}");
    assert!(h.get("www-authenticate").is_some(), "the challenge");
    let secret = t.alice.rsplit('_').next().expect("secret");
    let wrong_secret = format!("telar_{}_{}", id_of(&t.alice), "0".repeat(64));
    for (what, header) in [
        ("Bearer and nothing", "Bearer".to_string()),
        ("Bearer and a space", "Bearer ".to_string()),
        ("Basic scheme", format!("Basic {}", t.alice)),
        ("no scheme", t.alice.clone()),
        ("a token too short", "Bearer telar_t1_abc".to_string()),
        ("the secret alone", bearer(secret)),
        ("the right id, a wrong secret", bearer(&wrong_secret)),
        ("an unknown id", bearer(&format!("telar_t999_{secret}"))),
        ("not a token at all", bearer("hello")),
    ] {
        let (s, _, _) = send(c.get(api("/sessions")).header(AUTHORIZATION, header)).await;
        k.check(what, s, 401);
    }
    let (s, _, _) = send(
        c.get(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.alice))
            .header(AUTHORIZATION, bearer(&t.bob)),
    )
    .await;
    k.check("two Authorization headers", s, 401);
    // In the wrong place: the query, a cookie, another header.
    let (s, _, _) = send(c.get(api(&format!("/sessions?token={}", t.alice)))).await;
    k.check("a token in the query", s, 401);
    let (s, _, _) = send(
        c.get(api("/sessions"))
            .header("cookie", format!("token={}", t.alice)),
    )
    .await;
    k.check("a token in a cookie", s, 401);
    let (s, _, _) = send(c.get(api("/sessions")).header("x-api-key", &t.alice)).await;
    k.check("a token in another header", s, 401);

    // Alice's session; Bob may not see it on any route.
    let (s, v, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&spec(6)),
    )
    .await;
    k.check("alice creates a session", s, 201);
    let id = v["id"].as_str().expect("id").to_string();
    let (s, _, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&spec(6)),
    )
    .await;
    k.check("alice's second session, past max_sessions = 1", s, 429);
    let (s, v, _) = send(
        c.get(api(&format!("/sessions/{id}")))
            .header(AUTHORIZATION, bearer(&t.alice)),
    )
    .await;
    k.check("alice reads her session", s, 200);
    let _ = v;
    let sid = format!("/sessions/{id}");
    let bob_routes: Vec<(&str, String, Option<Value>)> = vec![
        ("GET", sid.clone(), None),
        ("DELETE", sid.clone(), None),
        ("POST", format!("{sid}/pause"), Some(json!({}))),
        ("POST", format!("{sid}/resume"), Some(json!({}))),
        ("POST", format!("{sid}/reset"), Some(json!({}))),
        (
            "PUT",
            format!("{sid}/wind"),
            Some(json!({ "velocity": [1, 0, 0] })),
        ),
        (
            "POST",
            format!("{sid}/pins"),
            Some(json!({ "i": 0, "j": 1 })),
        ),
        ("DELETE", format!("{sid}/pins/0/0"), None),
        (
            "POST",
            format!("{sid}/drag"),
            Some(json!({ "i": 1, "j": 1, "target": [0, 0, 0] })),
        ),
        ("DELETE", format!("{sid}/drag/1/1"), None),
        ("GET", format!("{sid}/frame"), None),
        ("POST", format!("{sid}/fork"), Some(json!({ "at_step": 0 }))),
        ("POST", format!("{sid}/restore"), Some(json!({}))),
        ("POST", format!("{sid}/ticket"), Some(json!({}))),
        ("GET", format!("{sid}/files/session.json"), None),
        ("GET", format!("/runs/{id}"), None),
        ("GET", format!("/runs/{id}/files/session.json"), None),
    ];
    for (method, path, body) in &bob_routes {
        let mut r = c
            .request(method.parse().expect("method"), api(path))
            .header(AUTHORIZATION, bearer(&t.bob));
        if let Some(b) = body {
            r = r.json(b);
        }
        let (s, v, _) = send(r).await;
        k.check(format!("bob: {method} {path}"), s, 404);
        if s == 404 {
            assert!(
                !v.to_string().contains(id_of(&t.alice)),
                "the owner is not named: {v}"
            );
        }
    }
    let (s, _, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.bob))
            .json(&json!({ "replay": id })),
    )
    .await;
    k.check("bob replays alice's session", s, 404);
    let (s, v, _) = send(
        c.get(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.bob)),
    )
    .await;
    k.check("bob lists sessions", s, 200);
    assert_eq!(v["sessions"], json!([]), "not alice's: {v}");
    let (s, v, _) = send(c.get(api("/runs")).header(AUTHORIZATION, bearer(&t.bob))).await;
    k.check("bob lists runs", s, 200);
    assert_eq!(v["runs"], json!([]), "not alice's: {v}");
    let (s, v, _) = send(c.get(api("/runs")).header(AUTHORIZATION, bearer(&t.admin))).await;
    k.check("the admin lists runs", s, 200);
    assert!(
        v["runs"]
            .as_array()
            .expect("runs")
            .iter()
            .any(|r| r["id"] == id.as_str()),
        "{v}"
    );
    let (s, _, _) = send(c.get(api(&sid)).header(AUTHORIZATION, bearer(&t.admin))).await;
    k.check("the admin reads alice's session", s, 200);

    // Revoked while the server runs.
    let (s, _, _) = send(
        c.get(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.carol)),
    )
    .await;
    k.check("carol before her revocation", s, 200);
    telar_token(data, &["revoke", id_of(&t.carol)]);
    let (s, _, _) = send(
        c.get(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.carol)),
    )
    .await;
    k.check("carol, revoked", s, 401);

    // A foreign origin, with a valid token.
    let (s, _, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.bob))
            .header("origin", "http://evil.example")
            .json(&spec(6)),
    )
    .await;
    k.check("a foreign origin with bob's token", s, 403);

    // The stream: a ticket, once, for its session only.
    let ws = base.replace("http://", "ws://");
    let stream = format!("{ws}/api/v1{sid}/stream");
    k.check(
        "the stream with nothing",
        ws_status(&stream, &[]).await,
        401,
    );
    let alice_auth = bearer(&t.alice);
    k.check(
        "the stream with alice's header",
        ws_status(&stream, &[("authorization", &alice_auth)]).await,
        101,
    );
    let bob_auth = bearer(&t.bob);
    k.check(
        "the stream with bob's header",
        ws_status(&stream, &[("authorization", &bob_auth)]).await,
        404,
    );
    let (s, v, _) = send(
        c.post(api(&format!("{sid}/ticket")))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&json!({})),
    )
    .await;
    k.check("alice's ticket", s, 201);
    let ticket = v["ticket"].as_str().expect("ticket").to_string();
    tickets.push(ticket.clone());
    let with_ticket = format!("{stream}?ticket={ticket}");
    k.check(
        "the stream with her ticket",
        ws_status(&with_ticket, &[]).await,
        101,
    );
    k.check(
        "the same ticket again",
        ws_status(&with_ticket, &[]).await,
        401,
    );
    k.check(
        "a made-up ticket",
        ws_status(&format!("{stream}?ticket={}", "ab".repeat(24)), &[]).await,
        401,
    );
    // Bob's ticket for his own session, used on alice's.
    let (_, v, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.bob))
            .json(&spec(6)),
    )
    .await;
    let bobs = v["id"].as_str().expect("id").to_string();
    let (_, v, _) = send(
        c.post(api(&format!("/sessions/{bobs}/ticket")))
            .header(AUTHORIZATION, bearer(&t.bob))
            .json(&json!({})),
    )
    .await;
    let bob_ticket = v["ticket"].as_str().expect("ticket").to_string();
    tickets.push(bob_ticket.clone());
    k.check(
        "bob's ticket on alice's stream",
        ws_status(&format!("{stream}?ticket={bob_ticket}"), &[]).await,
        401,
    );
    let (_, v, _) = send(
        c.post(api(&format!("{sid}/ticket")))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&json!({})),
    )
    .await;
    let t2 = v["ticket"].as_str().expect("ticket").to_string();
    tickets.push(t2.clone());
    k.check(
        "a foreign origin with a good ticket",
        ws_status(
            &format!("{stream}?ticket={t2}"),
            &[("origin", "http://evil.example")],
        )
        .await,
        403,
    );

    // Quotas just past their limits.
    let (s, _, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.dave))
            .json(&spec(8)),
    )
    .await;
    k.check("dave's 64 particles", s, 201);
    let (s, v, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.dave))
            .json(&spec(8)),
    )
    .await;
    k.check("dave's next 64, past max_particles = 100", s, 429);
    assert_eq!(v["error"]["code"], "quota_exceeded", "{v}");
    assert_eq!(v["error"]["field"], "max_particles", "{v}");
    let eve = |r: reqwest::RequestBuilder| r.header(AUTHORIZATION, bearer(&t.eve));
    let (s, v, _) = send(eve(c.post(api("/sessions"))).json(&spec(4))).await;
    k.check("eve's first session (nothing kept yet)", s, 201);
    let first = v["id"].as_str().expect("id").to_string();
    // Once it has published a frame its folder holds its log: past
    // max_stored_bytes = 1.
    for _ in 0..100 {
        let (_, v, _) = send(eve(c.get(api(&format!("/sessions/{first}"))))).await;
        if !v["latest"].is_null() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (s, v, _) = send(
        c.post(api("/sessions"))
            .header(AUTHORIZATION, bearer(&t.eve))
            .json(&spec(4)),
    )
    .await;
    k.check("eve's next session, past max_stored_bytes = 1", s, 429);
    assert_eq!(v["error"]["field"], "max_stored_bytes", "{v}");
    let study = json!({ "builtin": "damping-vs-kinetic-energy", "quick": true });
    let (s, v, _) = send(
        c.post(api("/studies"))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&study),
    )
    .await;
    k.check("alice's study", s, 201);
    let st = v["id"].as_str().expect("id").to_string();
    let (s, v, _) = send(
        c.post(api("/studies"))
            .header(AUTHORIZATION, bearer(&t.alice))
            .json(&study),
    )
    .await;
    k.check("alice's second study, past max_studies = 1", s, 429);
    assert_eq!(v["error"]["field"], "max_studies", "{v}");
    let (s, _, _) = send(
        c.get(api(&format!("/studies/{st}")))
            .header(AUTHORIZATION, bearer(&t.bob)),
    )
    .await;
    k.check("bob reads alice's study", s, 404);
    let (s, _, _) = send(
        c.delete(api(&format!("/studies/{st}")))
            .header(AUTHORIZATION, bearer(&t.bob)),
    )
    .await;
    k.check("bob deletes alice's study", s, 404);
    let (s, v, _) = send(c.get(api("/studies")).header(AUTHORIZATION, bearer(&t.bob))).await;
    k.check("bob lists studies", s, 200);
    assert_eq!(v["studies"], json!([]), "{v}");
    let (s, _, _) = send(
        c.delete(api(&format!("/studies/{st}")))
            .header(AUTHORIZATION, bearer(&t.alice)),
    )
    .await;
    k.check("alice cancels her study", s, 200);

    k.assert_all();
    tickets
}

/// `telar serve --auth tokens` on `data` with `args` (RUST_LOG=debug).
fn serve(data: &Path, args: &[&str]) -> (common::Guard, String, common::ServerLog) {
    let mut all = vec!["--auth", "tokens"];
    all.extend_from_slice(args);
    let (child, base, log) =
        common::spawn_server_logged("127.0.0.1:0", data, &all, &[("RUST_LOG", "debug")]);
    (common::Guard(child), base, log)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_auth_corpus_gets_its_statuses_and_no_secret_reaches_a_log() {
    for format in ["text", "json"] {
        let data = tempfile::tempdir().expect("tempdir");
        let tokens = Tokens::make(data.path());
        let args = [
            "--rate-limit",
            "0",
            "--max-studies-running",
            "4",
            "--log-format",
            format,
        ];
        let (_child, base, log) = serve(data.path(), &args);
        let tickets = corpus(&base, data.path(), &tokens).await;
        let metrics = reqwest::get(format!("{base}/metrics"))
            .await
            .expect("metrics")
            .text()
            .await
            .expect("text");
        let log = log.lock().expect("log").join("\n");
        assert!(
            log.lines().count() > 20,
            "{format}: the server logged: {log}"
        );
        for secret in tokens.secrets().iter().chain(&tickets) {
            assert!(
                !log.contains(secret.as_str()),
                "{format}: a secret in the log"
            );
            assert!(!metrics.contains(secret.as_str()), "a secret in /metrics");
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_the_rate_limit_requests_get_429_with_retry_after() {
    let data = tempfile::tempdir().expect("tempdir");
    let admin = format!("telar_admin_{}", "5a".repeat(32));
    let (child, base, _) = common::spawn_server_logged(
        "127.0.0.1:0",
        data.path(),
        &["--auth", "tokens", "--rate-limit", "3"],
        &[("TELAR_ADMIN_TOKEN", &admin)],
    );
    let _child = common::Guard(child);
    let c = reqwest::Client::new();
    let mut statuses = Vec::new();
    let mut retry = None;
    for _ in 0..12 {
        let (s, v, h) = send(
            c.get(format!("{base}/api/v1/sessions"))
                .header(AUTHORIZATION, format!("Bearer {admin}")),
        )
        .await;
        if s == 429 {
            assert_eq!(v["error"]["code"], "rate_limited", "{v}");
            retry = h
                .get("retry-after")
                .map(|v| v.to_str().expect("text").to_string());
        }
        statuses.push(s);
    }
    assert_eq!(
        statuses[0], 200,
        "the admin token of TELAR_ADMIN_TOKEN works: {statuses:?}"
    );
    assert!(statuses.contains(&429), "{statuses:?}");
    let retry: u64 = retry.expect("Retry-After").parse().expect("seconds");
    assert!((1..=2).contains(&retry), "{retry}");
    tokio::time::sleep(Duration::from_secs(retry)).await;
    let (s, _, _) = send(
        c.get(format!("{base}/api/v1/sessions"))
            .header(AUTHORIZATION, format!("Bearer {admin}")),
    )
    .await;
    assert_eq!(s, 200, "after Retry-After");
}

#[test]
fn an_outside_address_without_auth_is_refused_unless_insecure() {
    let data = tempfile::tempdir().expect("tempdir");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(["serve", "--addr", "0.0.0.0:0", "--data-dir"])
        .arg(data.path())
        .output()
        .expect("telar serve");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("without auth")
            && err.contains("--auth tokens")
            && err.contains("telar token create"),
        "{err}"
    );
    let (child, base, log) =
        common::spawn_server_logged("0.0.0.0:0", data.path(), &["--insecure-no-auth"], &[]);
    let _child = common::Guard(child);
    assert!(base.contains("0.0.0.0"), "{base}");
    let log = log.lock().expect("log").join("\n");
    assert!(log.contains("serving without auth"), "it warns: {log}");
}
