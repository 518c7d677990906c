//! Bad requests against a real server on 127.0.0.1:0: each one is answered
//! with its exact status and the `{"error": {"code", "message", "field"}}`
//! shape, no request ever gets a 5xx, limits answer 429 or 413, and a
//! WebSocket client that sends bad messages hears a JSON `error` message and
//! stays connected.
//!
//! Every case is checked and the mismatches are reported together at the
//! end, so that one run shows every wrong answer.

use crate::common;

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use telar::session::Limits;
use tokio_tungstenite::tungstenite::{self, Message};

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

const MAX_SESSIONS: usize = 3;
const MAX_BODY: usize = 64 << 10;
const MAX_PARTICLES: usize = 2000;
const MAX_CLIENTS: usize = 2;

/// A small realtime cloth: 4 x 4, cheap to step at any speed.
fn spec() -> Value {
    common::live_spec(4)
}

/// `spec()` with `f` applied.
fn spec_with(f: impl FnOnce(&mut Value)) -> Value {
    let mut s = spec();
    f(&mut s);
    s
}

/// What a bad request must be answered with.
#[derive(Debug, Clone)]
struct Want {
    status: u16,
    code: &'static str,
    field: Option<&'static str>,
    /// Words the message must contain (case-insensitive) to be clear.
    mentions: Vec<&'static str>,
}

fn want(status: u16, code: &'static str) -> Want {
    Want {
        status,
        code,
        field: None,
        mentions: Vec::new(),
    }
}

impl Want {
    fn field(mut self, f: &'static str) -> Self {
        self.field = Some(f);
        self
    }

    fn mentions(mut self, words: &[&'static str]) -> Self {
        self.mentions.extend_from_slice(words);
        self
    }
}

/// The server, an HTTP client, and the tally of cases.
struct Probe {
    addr: SocketAddr,
    base: String,
    http: reqwest::Client,
    cases: Vec<String>,
    failures: Vec<String>,
    server_errors: Vec<String>,
    _server: common::InProcess,
}

impl Probe {
    async fn start() -> Self {
        let server = common::serve_in_process(Limits {
            max_sessions: MAX_SESSIONS,
            max_body_bytes: MAX_BODY,
            max_particles_per_session: MAX_PARTICLES,
            max_clients_per_session: MAX_CLIENTS,
            ..Limits::default()
        })
        .await;
        let addr = server.addr;
        Self {
            addr,
            base: format!("http://{addr}"),
            http: reqwest::Client::builder()
                .no_proxy()
                .timeout(Duration::from_secs(20))
                .build()
                .expect("client"),
            cases: Vec::new(),
            failures: Vec::new(),
            server_errors: Vec::new(),
            _server: server,
        }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn ws_url(&self, id: &str) -> String {
        format!("ws://{}/api/v1/sessions/{id}/stream", self.addr)
    }

    fn fail(&mut self, case: &str, why: String) {
        self.failures.push(format!("{case}: {why}"));
    }

    fn note_status(&mut self, case: &str, status: u16, body: &str) {
        if status >= 500 {
            self.server_errors
                .push(format!("{case}: {status} {}", short(body)));
        }
    }

    /// Send a request that is fine (a set-up step) and return its JSON.
    async fn ok(&mut self, what: &str, req: reqwest::RequestBuilder, status: u16) -> Value {
        let (got, body) = send(req).await;
        self.note_status(what, got, &body);
        assert_eq!(got, status, "{what}: {body}");
        serde_json::from_str(&body).unwrap_or(Value::Null)
    }

    /// One bad HTTP request and the answer it must get.
    async fn check(&mut self, case: &str, req: reqwest::RequestBuilder, w: Want) {
        self.cases.push(case.to_string());
        let (status, body) = send(req).await;
        self.note_status(case, status, &body);
        let mut wrong = Vec::new();
        if status != w.status {
            wrong.push(format!("status {status}, want {}", w.status));
        }
        if status == 201 {
            // A bad request made a session: take it away again so that it
            // does not use up the session limit.
            let v: Value = serde_json::from_str(&body).unwrap_or(Value::Null);
            if let Some(id) = v["id"].as_str() {
                let del = self
                    .http
                    .delete(self.url(&format!("/api/v1/sessions/{id}")));
                let _ = send(del).await;
            }
        }
        match serde_json::from_str::<Value>(&body) {
            Err(e) => wrong.push(format!("body is not JSON ({e})")),
            Ok(v) => wrong.extend(error_shape(&v["error"], &w)),
        }
        if !wrong.is_empty() {
            let why = format!(
                "{}; want {} {} field {:?}; got {status} {}",
                wrong.join(", "),
                w.status,
                w.code,
                w.field,
                short(&body)
            );
            self.fail(case, why);
        }
    }

    /// A WebSocket upgrade that must be refused with `w`: through a real
    /// WebSocket client (the status) and through a plain HTTP client
    /// sending the same upgrade headers (the status and the whole body).
    async fn check_upgrade(&mut self, case: &str, id: &str, origin: Option<&str>, w: Want) {
        let mut request =
            tungstenite::client::IntoClientRequest::into_client_request(self.ws_url(id).as_str())
                .expect("ws request");
        if let Some(o) = origin {
            request
                .headers_mut()
                .insert("origin", o.parse().expect("origin header"));
        }
        match tokio_tungstenite::connect_async(request).await {
            Ok((mut ws, _)) => {
                let _ = ws.close(None).await;
                self.fail(case, "the WebSocket upgrade was accepted".into());
            }
            Err(tungstenite::Error::Http(resp)) => {
                let status = resp.status().as_u16();
                let body = resp
                    .body()
                    .as_deref()
                    .map(String::from_utf8_lossy)
                    .unwrap_or_default()
                    .into_owned();
                self.note_status(case, status, &body);
                if status != w.status {
                    self.fail(
                        case,
                        format!(
                            "the WebSocket client got {status}, want {}: {}",
                            w.status,
                            short(&body)
                        ),
                    );
                }
            }
            Err(e) => self.fail(case, format!("the WebSocket client failed: {e}")),
        }
        let mut req = self
            .http
            .get(self.url(&format!("/api/v1/sessions/{id}/stream")))
            .header("connection", "upgrade")
            .header("upgrade", "websocket")
            .header("sec-websocket-version", "13")
            .header("sec-websocket-key", "dGhlIHNhbXBsZSBub25jZQ==");
        if let Some(o) = origin {
            req = req.header("origin", o);
        }
        self.check(case, req, w).await;
        // `check` counted it; one case, two clients.
    }

    /// Send one bad WebSocket message; the next answer must be an `error`
    /// message with `code` (and `field`, and `id` when given).
    async fn check_ws(
        &mut self,
        case: &str,
        ws: &mut Ws,
        msg: Message,
        w: Want,
        id: Option<Value>,
    ) {
        self.cases.push(case.to_string());
        if let Err(e) = ws.send(msg).await {
            self.fail(case, format!("cannot send: {e}"));
            return;
        }
        match next_answer(ws, Duration::from_secs(5)).await {
            Err(e) => self.fail(case, e),
            Ok(v) => {
                let mut wrong = Vec::new();
                if v["type"] != "error" {
                    wrong.push(format!("type {}, want \"error\"", v["type"]));
                }
                wrong.extend(error_shape(&v, &w));
                if let Some(id) = &id
                    && v["id"] != *id
                {
                    wrong.push(format!("id {}, want {id}", v["id"]));
                }
                if !wrong.is_empty() {
                    let why = format!("{}; got {v}", wrong.join(", "));
                    self.fail(case, why);
                }
            }
        }
    }

    /// Create a session that must be accepted.
    async fn create(&mut self, body: Value) -> String {
        let req = self.http.post(self.url("/api/v1/sessions")).json(&body);
        let v = self.ok("create a session", req, 201).await;
        v["id"].as_str().expect("session id").to_string()
    }

    /// The session as GET shows it.
    async fn session(&mut self, id: &str) -> Value {
        let req = self.http.get(self.url(&format!("/api/v1/sessions/{id}")));
        self.ok("get a session", req, 200).await
    }

    /// Wait until the session shows `clients` WebSocket clients.
    async fn wait_clients(&mut self, id: &str, clients: u64) -> bool {
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if self.session(id).await["clients"] == clients {
                return true;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        false
    }
}

/// Problems of an error object against what is wanted (no status).
fn error_shape(e: &Value, w: &Want) -> Vec<String> {
    let mut wrong = Vec::new();
    if e["code"] != w.code {
        wrong.push(format!("code {}, want {:?}", e["code"], w.code));
    }
    match e["message"].as_str() {
        Some(m) if !m.trim().is_empty() => {
            let lower = m.to_lowercase();
            if lower.contains("line 0 column 0") {
                wrong.push("message gives a made-up position (line 0 column 0)".into());
            }
            for word in &w.mentions {
                if !lower.contains(&word.to_lowercase()) {
                    wrong.push(format!("message does not mention {word:?}"));
                }
            }
        }
        _ => wrong.push("no message".into()),
    }
    if let Some(f) = w.field
        && e["field"] != f
    {
        wrong.push(format!("field {}, want {f:?}", e["field"]));
    }
    match &e["field"] {
        Value::Null => {}
        Value::String(f) if !f.is_empty() && !f.contains('?') => {}
        other => wrong.push(format!("field {other} is not a field path")),
    }
    wrong
}

async fn send(req: reqwest::RequestBuilder) -> (u16, String) {
    let resp = req.send().await.expect("the server answers");
    let status = resp.status().as_u16();
    let bytes = resp.bytes().await.expect("a body");
    (status, String::from_utf8_lossy(&bytes).into_owned())
}

fn short(body: &str) -> String {
    if body.is_empty() {
        return "(empty body)".into();
    }
    let mut s: String = body.chars().take(400).collect();
    if s.len() < body.len() {
        s.push_str("...");
    }
    s
}

async fn connect(url: &str, origin: Option<&str>) -> Result<Ws, String> {
    let mut request = tungstenite::client::IntoClientRequest::into_client_request(url)
        .map_err(|e| e.to_string())?;
    if let Some(o) = origin {
        request
            .headers_mut()
            .insert("origin", o.parse().map_err(|_| "bad origin".to_string())?);
    }
    let (mut ws, _) = tokio_tungstenite::connect_async(request)
        .await
        .map_err(|e| match e {
            tungstenite::Error::Http(r) => format!(
                "refused with {}: {}",
                r.status(),
                r.body()
                    .as_deref()
                    .map(String::from_utf8_lossy)
                    .unwrap_or_default()
            ),
            e => e.to_string(),
        })?;
    // The first message is the hello.
    let v = next_of(&mut ws, &["hello"], Duration::from_secs(5)).await?;
    if v["protocol"] != 1 {
        return Err(format!("odd hello: {v}"));
    }
    Ok(ws)
}

/// The next text message whose type is one of `types`, skipping frames.
async fn next_of(ws: &mut Ws, types: &[&str], limit: Duration) -> Result<Value, String> {
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let msg = match tokio::time::timeout(left, ws.next()).await {
            Err(_) => return Err(format!("no {types:?} message within {limit:?}")),
            Ok(None) => return Err("the connection ended".into()),
            Ok(Some(Err(e))) => return Err(format!("the connection failed: {e}")),
            Ok(Some(Ok(m))) => m,
        };
        match msg {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(t.as_str())
                    .map_err(|e| format!("a text message that is not JSON ({e}): {t}"))?;
                if types.iter().any(|ty| v["type"] == *ty) {
                    return Ok(v);
                }
            }
            Message::Close(c) => return Err(format!("the server closed the connection: {c:?}")),
            _ => {}
        }
    }
}

/// The server's answer to a client message: the next `error`, `ack` or
/// `subscribed` (frames, observables and events are skipped).
async fn next_answer(ws: &mut Ws, limit: Duration) -> Result<Value, String> {
    next_of(ws, &["error", "ack", "subscribed"], limit).await
}

#[tokio::test(flavor = "multi_thread")]
async fn bad_requests_get_clear_errors_and_never_a_server_error() {
    let mut p = Probe::start().await;
    let sessions = p.url("/api/v1/sessions");
    let good = json!({ "spec": spec() });

    // ---- POST /api/v1/sessions: the body itself ----
    let c = p.http.clone();
    let post_text = |ct: Option<&'static str>, body: Vec<u8>| {
        let r = c.post(&sessions).body(body);
        match ct {
            Some(ct) => r.header("content-type", ct),
            None => r,
        }
    };
    const JSON: Option<&str> = Some("application/json");
    p.check(
        "malformed JSON",
        post_text(JSON, br#"{"spec": {"version": 1,"#.to_vec()),
        want(400, "malformed_json").mentions(&["ends too early"]),
    )
    .await;
    p.check(
        "JSON with a syntax error",
        post_text(JSON, br#"{"spec" {}}"#.to_vec()),
        want(400, "malformed_json").mentions(&["line 1"]),
    )
    .await;
    p.check(
        "empty body",
        post_text(JSON, Vec::new()),
        want(400, "malformed_json")
            .field("body")
            .mentions(&["empty"]),
    )
    .await;
    let mut trailing = serde_json::to_vec(&good).expect("json");
    trailing.extend_from_slice(b" {}");
    p.check(
        "text after the JSON object",
        post_text(JSON, trailing),
        want(400, "malformed_json").mentions(&["after"]),
    )
    .await;
    p.check(
        "a body that is not UTF-8",
        post_text(JSON, b"{\"spec\": \"\xff\xfe\"}".to_vec()),
        want(400, "malformed_json").mentions(&["UTF-8"]),
    )
    .await;
    p.check(
        "wrong content type",
        post_text(Some("text/plain"), serde_json::to_vec(&good).expect("json")),
        want(415, "unsupported_media_type").mentions(&["application/json"]),
    )
    .await;
    p.check(
        "no content type",
        post_text(None, serde_json::to_vec(&good).expect("json")),
        want(415, "unsupported_media_type"),
    )
    .await;
    p.check(
        "nx as a string",
        p.http.post(&sessions).json(&json!({
            "spec": spec_with(|s| s["grid"]["nx"] = json!("4"))
        })),
        want(422, "invalid_body")
            .field("spec.grid.nx")
            .mentions(&["string"]),
    )
    .await;
    p.check(
        "unknown top-level field",
        p.http
            .post(&sessions)
            .json(&json!({ "spec": spec(), "colour": "red" })),
        want(422, "invalid_body")
            .field("colour")
            .mentions(&["not a field"]),
    )
    .await;
    p.check(
        "unknown nested spec field",
        p.http.post(&sessions).json(&json!({
            "spec": spec_with(|s| s["grid"]["colour"] = json!("red"))
        })),
        want(422, "invalid_body")
            .field("spec.grid.colour")
            .mentions(&["not a field"]),
    )
    .await;
    p.check(
        "no spec at all",
        p.http.post(&sessions).json(&json!({ "mode": "realtime" })),
        want(422, "invalid_body")
            .field("spec")
            .mentions(&["spec", "missing"]),
    )
    .await;
    p.check(
        "spec of the wrong type",
        p.http.post(&sessions).json(&json!({ "spec": 5 })),
        want(422, "invalid_body").field("spec"),
    )
    .await;
    p.check(
        "a body that is an array",
        p.http.post(&sessions).json(&json!([1, 2])),
        want(422, "invalid_body")
            .field("body")
            .mentions(&["object"]),
    )
    .await;
    // serde reads a struct from a JSON array too (fields by position); the
    // API documents objects only.
    p.check(
        "a valid request wrapped in an array",
        p.http.post(&sessions).json(&json!([spec()])),
        want(422, "invalid_body")
            .field("body")
            .mentions(&["object"]),
    )
    .await;
    p.check(
        "a spec given as an array",
        p.http.post(&sessions).json(&json!({
            "spec": [1, { "nx": 4, "ny": 4 }, 1.0, { "stiffness": 2000 }]
        })),
        want(422, "invalid_body")
            .field("spec")
            .mentions(&["object"]),
    )
    .await;
    p.check(
        "unknown mode",
        p.http
            .post(&sessions)
            .json(&json!({ "spec": spec(), "mode": "turbo" })),
        want(422, "invalid_body").field("mode").mentions(&["turbo"]),
    )
    .await;
    let mut huge = spec();
    huge["pins"]["points"] = json!(vec![[0, 0]; MAX_BODY / 4]);
    let huge = serde_json::to_vec(&json!({ "spec": huge })).expect("json");
    assert!(huge.len() > MAX_BODY);
    p.check(
        "oversized body",
        post_text(JSON, huge),
        want(413, "body_too_large").mentions(&["65536"]),
    )
    .await;
    p.check(
        "a number too large for a float",
        post_text(
            JSON,
            serde_json::to_string(&good)
                .expect("json")
                .replace("\"damping\":0.5", "\"damping\":1e999")
                .into_bytes(),
        ),
        want(400, "malformed_json")
            .field("spec.damping")
            .mentions(&["finite"]),
    )
    .await;

    // ---- POST /api/v1/sessions: spec rules (422 invalid_spec) ----
    for (case, s, field, words) in [
        (
            "nx 0",
            spec_with(|s| s["grid"]["nx"] = json!(0)),
            "spec.grid.nx",
            &["between 1 and"][..],
        ),
        (
            "negative mass",
            spec_with(|s| s["particle_mass"] = json!(-1.0)),
            "spec.particle_mass",
            &["greater than 0", "-1"][..],
        ),
        (
            "unstable dt",
            spec_with(|s| {
                s["springs"]["stiffness"] = json!(1e8);
                s["integrator"]["dt"] = json!(1e-3);
            }),
            "spec.integrator.dt",
            &["stability"][..],
        ),
        (
            "pin out of range in the spec",
            spec_with(|s| s["pins"]["points"] = json!([[4, 0]])),
            "spec.pins.points[0]",
            &["outside", "4 x 4"][..],
        ),
        (
            "spec version 2",
            spec_with(|s| s["version"] = json!(2)),
            "spec.version",
            &["must be 1"][..],
        ),
    ] {
        p.check(
            case,
            p.http.post(&sessions).json(&json!({ "spec": s })),
            want(422, "invalid_spec").field(field).mentions(words),
        )
        .await;
    }

    // ---- POST /api/v1/sessions: server limits and session options ----
    p.check(
        "particles over the per-session limit",
        p.http.post(&sessions).json(&json!({
            "spec": spec_with(|s| {
                s["grid"]["nx"] = json!(50);
                s["grid"]["ny"] = json!(50);
            })
        })),
        want(422, "invalid_value")
            .field("spec.grid")
            .mentions(&["2500", "2000"]),
    )
    .await;
    for (case, body, field) in [
        ("speed 0", json!({ "spec": spec(), "speed": 0 }), "speed"),
        (
            "speed 1e9",
            json!({ "spec": spec(), "speed": 1e9 }),
            "speed",
        ),
        ("fps 0", json!({ "spec": spec(), "fps": 0 }), "fps"),
        (
            "threads 0",
            json!({ "spec": spec(), "threads": 0 }),
            "threads",
        ),
    ] {
        p.check(
            case,
            p.http.post(&sessions).json(&body),
            want(422, "invalid_value").field(field),
        )
        .await;
    }

    // ---- a live session, and sessions that are not there ----
    let a = p.create(good.clone()).await;
    let sa = format!("/api/v1/sessions/{a}");
    for (case, req) in [
        (
            "GET an unknown session",
            p.http.get(p.url("/api/v1/sessions/nope")),
        ),
        (
            "DELETE an unknown session",
            p.http.delete(p.url("/api/v1/sessions/nope")),
        ),
        (
            "control of an unknown session",
            p.http.post(p.url("/api/v1/sessions/nope/pause")),
        ),
        (
            "wind of an unknown session",
            p.http
                .put(p.url("/api/v1/sessions/nope/wind"))
                .json(&json!({ "viscosity": 1.0 })),
        ),
        (
            "frame of an unknown session",
            p.http.get(p.url("/api/v1/sessions/nope/frame")),
        ),
        (
            "stream of an unknown session",
            p.http.get(p.url("/api/v1/sessions/nope/stream")),
        ),
        (
            "file of an unknown session",
            p.http.get(p.url("/api/v1/sessions/nope/files/series.csv")),
        ),
    ] {
        p.check(
            case,
            req,
            want(404, "not_found").field("id").mentions(&["nope"]),
        )
        .await;
    }
    p.check(
        "unknown route",
        p.http.get(p.url("/api/v1/nothing-here")),
        want(404, "not_found"),
    )
    .await;
    p.check(
        "a method the route does not have",
        p.http.put(p.url("/api/v1/sessions")),
        want(405, "method_not_allowed"),
    )
    .await;

    // ---- control bodies and path indices ----
    p.check(
        "pin out of the grid (i)",
        p.http
            .post(p.url(&format!("{sa}/pins")))
            .json(&json!({ "i": 4, "j": 0 })),
        want(422, "invalid_value").field("i").mentions(&["nx = 4"]),
    )
    .await;
    p.check(
        "pin out of the grid (j)",
        p.http
            .post(p.url(&format!("{sa}/pins")))
            .json(&json!({ "i": 0, "j": 99 })),
        want(422, "invalid_value")
            .field("j")
            .mentions(&["ny = 4", "99"]),
    )
    .await;
    p.check(
        "pin with a negative index",
        p.http
            .post(p.url(&format!("{sa}/pins")))
            .json(&json!({ "i": -1, "j": 0 })),
        want(422, "invalid_body").field("i"),
    )
    .await;
    p.check(
        "pin without j",
        p.http
            .post(p.url(&format!("{sa}/pins")))
            .json(&json!({ "i": 0 })),
        want(422, "invalid_body").field("j").mentions(&["missing"]),
    )
    .await;
    p.check(
        "drag of a particle out of the grid",
        p.http
            .post(p.url(&format!("{sa}/drag")))
            .json(&json!({ "i": 9, "j": 0, "target": [0, 0, 0] })),
        want(422, "invalid_value").field("i"),
    )
    .await;
    p.check(
        "drag to a target too far away",
        p.http
            .post(p.url(&format!("{sa}/drag")))
            .json(&json!({ "i": 0, "j": 3, "target": [1e7, 0, 0] })),
        want(422, "invalid_value").field("target[0]"),
    )
    .await;
    p.check(
        "non-numeric path index (i)",
        p.http.delete(p.url(&format!("{sa}/pins/x/0"))),
        want(400, "bad_path").field("i").mentions(&["\"x\""]),
    )
    .await;
    p.check(
        "non-numeric path index (j)",
        p.http.delete(p.url(&format!("{sa}/drag/0/y"))),
        want(400, "bad_path").field("j"),
    )
    .await;
    p.check(
        "path index past u32",
        p.http.delete(p.url(&format!("{sa}/pins/0/99999999999"))),
        want(400, "bad_path").field("j"),
    )
    .await;
    p.check(
        "unpin out of the grid",
        p.http.delete(p.url(&format!("{sa}/pins/0/4"))),
        want(422, "invalid_value").field("j"),
    )
    .await;
    p.check(
        "unknown file name",
        p.http.get(p.url(&format!("{sa}/files/passwd"))),
        want(404, "not_found")
            .field("name")
            .mentions(&["series.csv"]),
    )
    .await;
    p.check(
        "a path as file name",
        p.http
            .get(p.url(&format!("{sa}/files/..%2F..%2Fetc%2Fpasswd"))),
        want(404, "not_found").field("name"),
    )
    .await;
    p.check(
        "file of a session that does not record",
        p.http.get(p.url(&format!("{sa}/files/series.csv"))),
        want(404, "not_found").mentions(&["record"]),
    )
    .await;
    p.check(
        "wind with an unknown field",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "speed": 3.0 })),
        want(422, "invalid_body")
            .field("speed")
            .mentions(&["speed"]),
    )
    .await;
    p.check(
        "wind with NaN",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .header("content-type", "application/json")
            .body(r#"{"velocity": [NaN, 0, 0]}"#),
        want(400, "malformed_json").mentions(&["NaN"]),
    )
    .await;
    p.check(
        "wind with \"NaN\" as a string",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "viscosity": "NaN" })),
        want(422, "invalid_body").field("viscosity"),
    )
    .await;
    p.check(
        "wind with an infinite viscosity",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .header("content-type", "application/json")
            .body(r#"{"viscosity": 1e999}"#),
        want(400, "malformed_json")
            .field("viscosity")
            .mentions(&["finite"]),
    )
    .await;
    p.check(
        "wind faster than a spec allows",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "velocity": [0, 0, 1e10] })),
        want(422, "invalid_value").field("velocity[2]"),
    )
    .await;
    p.check(
        "wind viscous enough to make the step unstable",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "viscosity": 1e5 })),
        want(422, "invalid_value")
            .field("viscosity")
            .mentions(&["unstable", "dt"]),
    )
    .await;
    p.check(
        "negative wind viscosity",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "viscosity": -1.0 })),
        want(422, "invalid_value").field("viscosity"),
    )
    .await;
    p.check(
        "wind velocity with two components",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .json(&json!({ "velocity": [1.0, 2.0] })),
        want(422, "invalid_body").field("velocity"),
    )
    .await;
    p.check(
        "wind sent as a form",
        p.http
            .put(p.url(&format!("{sa}/wind")))
            .header("content-type", "application/x-www-form-urlencoded")
            .body("viscosity=1"),
        want(415, "unsupported_media_type"),
    )
    .await;

    // ---- the WebSocket stream: upgrade ----
    p.check(
        "plain GET of the stream",
        p.http.get(p.url(&format!("{sa}/stream"))),
        want(400, "not_websocket"),
    )
    .await;
    p.check_upgrade(
        "foreign Origin on the upgrade",
        &a,
        Some("http://evil.example"),
        want(403, "forbidden_origin"),
    )
    .await;
    p.check_upgrade(
        "Origin that only starts like the server's",
        &a,
        Some(&format!("http://{}.evil.example", p.addr)),
        want(403, "forbidden_origin"),
    )
    .await;
    let ws_url = p.ws_url(&a);
    let same_origin = format!("http://{}", p.addr);
    let mut first = match connect(&ws_url, None).await {
        Ok(ws) => Some(ws),
        Err(e) => {
            p.fail("no Origin is accepted", e);
            None
        }
    };
    let mut second = match connect(&ws_url, Some(&same_origin)).await {
        Ok(ws) => Some(ws),
        Err(e) => {
            p.fail("the server's own Origin is accepted", e);
            None
        }
    };
    if first.is_some() && second.is_some() {
        p.check_upgrade(
            "too many WebSocket clients",
            &a,
            None,
            want(429, "limit_reached").mentions(&["2 clients"]),
        )
        .await;
    } else {
        p.fail(
            "too many WebSocket clients",
            "could not open two first".into(),
        );
    }
    // A freed slot can be taken again.
    if let Some(mut ws) = second.take() {
        let _ = ws.close(None).await;
        drop(ws);
        if !p.wait_clients(&a, 1).await {
            let n = p.session(&a).await["clients"].clone();
            p.fail(
                "a closed client frees its slot",
                format!("clients {n}, want 1"),
            );
        }
        second = connect(&ws_url, Some(&same_origin)).await.ok();
        if second.is_none() {
            p.fail("a closed client frees its slot", "reconnect refused".into());
        }
    }

    // ---- the WebSocket stream: bad messages on an open connection ----
    if let Some(ws) = first.as_mut() {
        let text = |s: &str| Message::text(s.to_string());
        let cases: Vec<(&str, Message, Want, Option<Value>)> = vec![
            (
                "ws: not JSON",
                text("hello?"),
                want(400, "malformed_json"),
                None,
            ),
            (
                "ws: unknown type",
                text(r#"{"type": "teleport"}"#),
                want(422, "invalid_body").mentions(&["teleport"]),
                None,
            ),
            (
                "ws: no type",
                text(r#"{"every": 2}"#),
                want(422, "invalid_body").mentions(&["type"]),
                None,
            ),
            (
                "ws: control with a bad op",
                text(r#"{"type": "control", "id": 1, "control": {"op": "fly"}}"#),
                want(422, "invalid_body")
                    .field("control.op")
                    .mentions(&["fly"]),
                None,
            ),
            (
                "ws: pause with an unknown field",
                text(r#"{"type": "control", "id": 2, "control": {"op": "pause", "extra": 1}}"#),
                want(422, "invalid_body")
                    .field("control.extra")
                    .mentions(&["extra"]),
                None,
            ),
            (
                "ws: subscribe every=0",
                text(r#"{"type": "subscribe", "every": 0}"#),
                want(422, "invalid_value").field("every"),
                None,
            ),
            (
                "ws: subscribe max_fps=-1",
                text(r#"{"type": "subscribe", "max_fps": -1}"#),
                want(422, "invalid_value").field("max_fps"),
                None,
            ),
            (
                "ws: subscribe to an unknown field",
                text(r#"{"type": "subscribe", "fields": ["colour"]}"#),
                want(422, "invalid_body")
                    .field("fields[0]")
                    .mentions(&["colour"]),
                None,
            ),
            (
                "ws: binary message",
                Message::binary(vec![1u8, 2, 3]),
                want(400, "binary_not_accepted"),
                None,
            ),
            (
                "ws: pin out of the grid",
                text(r#"{"type": "control", "id": 7, "control": {"op": "pin", "i": 0, "j": 9}}"#),
                want(422, "invalid_value").field("j"),
                Some(json!(7)),
            ),
        ];
        for (case, msg, w, id) in cases {
            p.check_ws(case, ws, msg, w, id).await;
        }
        // Still open: a valid subscribe is answered.
        let _ = ws
            .send(Message::text(
                r#"{"type": "subscribe", "every": 2, "fields": ["observables"]}"#,
            ))
            .await;
        match next_answer(ws, Duration::from_secs(5)).await {
            Ok(v) if v["type"] == "subscribed" && v["every"] == 2 => {}
            Ok(v) => p.fail("ws: still open after bad messages", format!("got {v}")),
            Err(e) => p.fail("ws: still open after bad messages", e),
        }
    }

    // A message over the size limit may end that connection, but with a
    // close frame that says why (1009, message too big; RFC 6455 7.4.1),
    // not a bare reset; and its slot is freed.
    if let Some(mut ws) = second.take() {
        let case = "ws: oversized message";
        p.cases.push(case.into());
        let big = "x".repeat(Limits::default().max_ws_message_bytes + 1024);
        let _ = ws.send(Message::text(big)).await;
        let deadline = Instant::now() + Duration::from_secs(5);
        let outcome = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match tokio::time::timeout(left, ws.next()).await {
                Err(_) => break Err("neither an answer nor a close within 5 s".to_string()),
                Ok(None) => break Err("the connection ended without a close frame".into()),
                Ok(Some(Err(e))) => {
                    break Err(format!("the connection ended without a close frame: {e}"));
                }
                Ok(Some(Ok(Message::Close(Some(f))))) if u16::from(f.code) == 1009 => break Ok(()),
                Ok(Some(Ok(Message::Close(f)))) => {
                    break Err(format!("closed with {f:?}, want code 1009"));
                }
                Ok(Some(Ok(Message::Text(t)))) if t.as_str().contains(r#""type":"error""#) => {
                    break Ok(());
                }
                Ok(Some(Ok(_))) => {}
            }
        };
        if let Err(e) = outcome {
            p.fail(case, e);
        }
        if !p.wait_clients(&a, 1).await {
            let n = p.session(&a).await["clients"].clone();
            p.fail(
                "ws: oversized message",
                format!("its slot was not freed: clients {n}"),
            );
        }
    }

    // ---- a batch session that records and finishes ----
    let b = p
        .create(json!({
            "spec": spec_with(|s| s["run"]["duration"] = json!(0.05)),
            "mode": "batch",
            "record": true
        }))
        .await;
    let deadline = Instant::now() + Duration::from_secs(20);
    while p.session(&b).await["status"] != "finished" {
        assert!(Instant::now() < deadline, "the batch session finishes");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    p.check(
        "control of a finished session",
        p.http.post(p.url(&format!("/api/v1/sessions/{b}/pause"))),
        want(409, "session_ended").mentions(&["finished"]),
    )
    .await;
    p.check(
        "unknown file of a recording session",
        p.http
            .get(p.url(&format!("/api/v1/sessions/{b}/files/trajectory.csv"))),
        want(404, "not_found").field("name"),
    )
    .await;

    // ---- a deleted session ----
    let c = p.create(good.clone()).await;
    let sc = format!("/api/v1/sessions/{c}");
    let del = p.http.delete(p.url(&sc));
    p.ok("delete a session", del, 200).await;
    p.check(
        "control of a deleted session",
        p.http.post(p.url(&format!("{sc}/pause"))),
        want(404, "not_found").field("id"),
    )
    .await;
    p.check(
        "pin on a deleted session",
        p.http
            .post(p.url(&format!("{sc}/pins")))
            .json(&json!({ "i": 0, "j": 0 })),
        want(404, "not_found").field("id"),
    )
    .await;
    p.check(
        "DELETE a deleted session",
        p.http.delete(p.url(&sc)),
        want(404, "not_found").field("id"),
    )
    .await;
    p.check_upgrade(
        "stream of a deleted session",
        &c,
        None,
        want(404, "not_found").field("id"),
    )
    .await;

    // ---- too many sessions ----
    let d = p.create(good.clone()).await; // a, b, d: the limit
    p.check(
        "too many sessions",
        p.http.post(&sessions).json(&good),
        want(429, "limit_reached").mentions(&["3 sessions"]),
    )
    .await;

    // ---- clean up ----
    drop(first);
    drop(second);
    for id in [&a, &b, &d] {
        let req = p.http.delete(p.url(&format!("/api/v1/sessions/{id}")));
        p.ok("delete a session", req, 200).await;
    }
    let left = p.ok("list sessions", p.http.get(&sessions), 200).await;
    assert_eq!(left["sessions"], json!([]), "every session deleted");

    let n = p.cases.len();
    let mut distinct = p.cases.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), n, "case names are distinct");
    assert!(n >= 25, "{n} cases");
    assert!(
        p.server_errors.is_empty(),
        "5xx answers:\n{}",
        p.server_errors.join("\n")
    );
    assert!(
        p.failures.is_empty(),
        "{} of {n} cases answered wrongly:\n{}",
        p.failures.len(),
        p.failures.join("\n")
    );
}
