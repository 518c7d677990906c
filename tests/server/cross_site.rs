//! Cross-site requests against a real `telar serve`, over raw sockets (any
//! `Host`, any header): what a foreign web page can make a browser send —
//! simple-request POSTs (`text/plain`, forms, multipart) from a foreign
//! origin, `Origin: null`, `Sec-Fetch-Site: cross-site`, a DNS-rebinding
//! `Host`, a foreign-origin WebSocket upgrade — is refused with the JSON
//! error, and leaves the session as it was; the same requests from the
//! server's own origin and from an `--allow-origin` one succeed. Probes
//! answer whatever the `Host`; a server bound to 0.0.0.0 answers IP
//! literals and its `--advertise-url` and `--allow-host` names.

use crate::common;
use crate::common::raw;

use std::process::Child;
use std::time::Duration;

use raw::{Answer, request};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::{self, client::IntoClientRequest};

const ALLOWED: &str = "http://app.example";
const EVIL: &str = "http://evil.example";

/// A `telar serve` child, killed when dropped.
struct Server {
    child: Child,
    /// `127.0.0.1:PORT`, where to connect.
    addr: String,
    port: u16,
    _data: tempfile::TempDir,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `telar serve --addr ADDR` with `args`.
fn serve(addr: &str, args: &[&str]) -> Server {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_at(addr, data.path(), args);
    let listening = base.trim_start_matches("http://").to_string();
    let port: u16 = listening
        .rsplit_once(':')
        .and_then(|(_, p)| p.parse().ok())
        .expect("port");
    Server {
        child,
        addr: format!("127.0.0.1:{port}"),
        port,
        _data: data,
    }
}

fn spec() -> Value {
    common::live_spec(4)
}

fn create(s: &Server) -> String {
    let body = json!({ "spec": spec() }).to_string();
    let a = request(
        &s.addr,
        "POST",
        "/api/v1/sessions",
        &["Content-Type: application/json"],
        body.as_bytes(),
    );
    assert_eq!(a.status, 201, "{}", a.body);
    a.json()["id"].as_str().expect("id").to_string()
}

fn status_of(s: &Server, id: &str) -> Value {
    let a = request(&s.addr, "GET", &format!("/api/v1/sessions/{id}"), &[], b"");
    assert_eq!(a.status, 200, "{}", a.body);
    a.json()
}

/// One request of the corpus: what it is, and how it is sent.
struct Case {
    what: &'static str,
    method: &'static str,
    path: String,
    headers: Vec<String>,
    body: Vec<u8>,
}

fn case(
    what: &'static str,
    method: &'static str,
    path: String,
    headers: &[&str],
    body: &str,
) -> Case {
    Case {
        what,
        method,
        path,
        headers: headers.iter().map(|h| h.to_string()).collect(),
        body: body.as_bytes().to_vec(),
    }
}

fn send(s: &Server, c: &Case) -> Answer {
    let h: Vec<&str> = c.headers.iter().map(String::as_str).collect();
    request(&s.addr, c.method, &c.path, &h, &c.body)
}

/// The WebSocket upgrade headers, with `more`.
fn upgrade(more: &[&str]) -> Vec<String> {
    let mut h = vec![
        "Connection: Upgrade".to_string(),
        "Upgrade: websocket".to_string(),
        "Sec-WebSocket-Version: 13".to_string(),
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==".to_string(),
    ];
    h.extend(more.iter().map(|m| m.to_string()));
    h
}

/// A real WebSocket client's upgrade with `origin` and `host`: the status
/// of the answer (101 when it connected).
async fn ws_status(addr: &str, id: &str, origin: Option<&str>, host: Option<&str>) -> u16 {
    let mut req = format!("ws://{addr}/api/v1/sessions/{id}/stream")
        .into_client_request()
        .expect("ws request");
    if let Some(o) = origin {
        req.headers_mut()
            .insert("origin", o.parse().expect("origin"));
    }
    if let Some(h) = host {
        req.headers_mut().insert("host", h.parse().expect("host"));
    }
    match tokio_tungstenite::connect_async(req).await {
        Ok((mut ws, resp)) => {
            let _ = ws.close(None).await;
            resp.status().as_u16()
        }
        Err(tungstenite::Error::Http(resp)) => resp.status().as_u16(),
        Err(e) => panic!("ws: {e}"),
    }
}

#[tokio::test]
async fn foreign_pages_are_refused_and_own_and_allowed_origins_are_not() {
    let s = serve("127.0.0.1:0", &["--allow-origin", ALLOWED]);
    let id = create(&s);
    std::thread::sleep(Duration::from_millis(300));
    let step_before = status_of(&s, &id)["step"].as_u64().expect("step");
    let sp = |op: &str| format!("/api/v1/sessions/{id}/{op}");
    let rebound = format!("Host: evil.example:{}", s.port);
    let rebound_origin = format!("Origin: http://evil.example:{}", s.port);
    let spec_text = json!({ "spec": spec() }).to_string();
    let foreign = format!("Origin: {EVIL}");
    let f = foreign.as_str();

    // Each refused case: (request, status, code).
    let refused: Vec<(Case, u16, &str)> = vec![
        (
            case(
                "text/plain reset from a foreign origin",
                "POST",
                sp("reset"),
                &[f, "Content-Type: text/plain"],
                "x",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "form pause from a foreign origin",
                "POST",
                sp("pause"),
                &[f, "Content-Type: application/x-www-form-urlencoded"],
                "a=b",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "multipart resume from a foreign origin",
                "POST",
                sp("resume"),
                &[f, "Content-Type: multipart/form-data; boundary=x"],
                "--x--",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "body-less pause from a foreign origin",
                "POST",
                sp("pause"),
                &[f],
                "",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "text/plain session from a foreign origin",
                "POST",
                "/api/v1/sessions".into(),
                &[f, "Content-Type: text/plain"],
                &spec_text,
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "JSON wind from a foreign origin",
                "PUT",
                sp("wind"),
                &[f, "Content-Type: application/json"],
                r#"{"viscosity": 3}"#,
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "delete from a foreign origin",
                "DELETE",
                format!("/api/v1/sessions/{id}"),
                &[f],
                "",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "pause from Origin: null",
                "POST",
                sp("pause"),
                &["Origin: null"],
                "",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "pause from a cross-site fetch without Origin",
                "POST",
                sp("pause"),
                &["Sec-Fetch-Site: cross-site"],
                "",
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "a foreign origin's study",
                "POST",
                "/api/v1/studies".into(),
                &[f, "Content-Type: text/plain"],
                r#"{"builtin": "forces-over-time"}"#,
            ),
            403,
            "forbidden_origin",
        ),
        (
            case(
                "text/plain reset, no Origin",
                "POST",
                sp("reset"),
                &["Content-Type: text/plain"],
                "x",
            ),
            415,
            "unsupported_media_type",
        ),
        (
            case(
                "body-less text/plain pause, no Origin",
                "POST",
                sp("pause"),
                &["Content-Type: text/plain"],
                "",
            ),
            415,
            "unsupported_media_type",
        ),
        (
            case(
                "form session, no Origin",
                "POST",
                "/api/v1/sessions".into(),
                &["Content-Type: application/x-www-form-urlencoded"],
                &spec_text,
            ),
            415,
            "unsupported_media_type",
        ),
        (
            case(
                "a body without a content type",
                "POST",
                sp("reset"),
                &[],
                "{}",
            ),
            415,
            "unsupported_media_type",
        ),
        (
            case(
                "rebinding: JSON reset, Host = Origin = evil",
                "POST",
                sp("reset"),
                &[&rebound, &rebound_origin, "Content-Type: application/json"],
                "{}",
            ),
            403,
            "forbidden_host",
        ),
        (
            case(
                "rebinding: read the sessions",
                "GET",
                "/api/v1/sessions".into(),
                &[&rebound],
                "",
            ),
            403,
            "forbidden_host",
        ),
        (
            case(
                "rebinding: read the metrics",
                "GET",
                "/metrics".into(),
                &[&rebound],
                "",
            ),
            403,
            "forbidden_host",
        ),
        (
            case(
                "rebinding: the viewer page",
                "GET",
                "/".into(),
                &[&rebound],
                "",
            ),
            403,
            "forbidden_host",
        ),
        (
            Case {
                headers: upgrade(&[&rebound, &rebound_origin]),
                ..case("rebinding: upgrade", "GET", sp("stream"), &[], "")
            },
            403,
            "forbidden_host",
        ),
        (
            Case {
                headers: upgrade(&[f]),
                ..case("foreign-origin upgrade", "GET", sp("stream"), &[], "")
            },
            403,
            "forbidden_origin",
        ),
        (
            Case {
                headers: upgrade(&["Origin: null"]),
                ..case("Origin: null upgrade", "GET", sp("stream"), &[], "")
            },
            403,
            "forbidden_origin",
        ),
    ];
    let mut failures = Vec::new();
    for (c, status, code) in &refused {
        let a = send(&s, c);
        let wrong = a.error_problems(*status, code);
        if !wrong.is_empty() {
            failures.push(format!(
                "{}: {}; got {} {}",
                c.what,
                wrong.join(", "),
                a.status,
                a.body
            ));
        }
    }
    // A real WebSocket client, foreign origin and rebinding host.
    let evil_ws = ws_status(&s.addr, &id, Some(EVIL), None).await;
    if evil_ws != 403 {
        failures.push(format!("foreign-origin WebSocket client: {evil_ws}"));
    }
    let rebound_host = format!("evil.example:{}", s.port);
    let rebound_ws = ws_status(
        &s.addr,
        &id,
        Some(&format!("http://{rebound_host}")),
        Some(&rebound_host),
    )
    .await;
    if rebound_ws != 403 {
        failures.push(format!("rebinding WebSocket client: {rebound_ws}"));
    }
    assert!(
        failures.is_empty(),
        "{} of {} refusals wrong:\n{}",
        failures.len(),
        refused.len() + 2,
        failures.join("\n")
    );

    // None of them touched the session: still there, running (not
    // paused), not reset (its step went on from where it was).
    let v = status_of(&s, &id);
    assert_eq!(v["status"], "running", "{v}");
    assert!(
        v["step"].as_u64().expect("step") >= step_before,
        "reset: {v}"
    );
    let a = request(&s.addr, "GET", "/api/v1/sessions", &[], b"");
    assert_eq!(
        a.json()["sessions"].as_array().map(Vec::len),
        Some(1),
        "{}",
        a.body
    );

    // The same requests from the server's own origin, and from the allowed one.
    let own_ip = format!("Origin: http://{}", s.addr);
    let localhost = format!("Host: localhost:{}", s.port);
    let own_localhost = format!("Origin: http://localhost:{}", s.port);
    let allowed = format!("Origin: {ALLOWED}");
    let accepted: Vec<(Case, u16)> = vec![
        (
            case(
                "own origin (IP): pause",
                "POST",
                sp("pause"),
                &[&own_ip],
                "",
            ),
            200,
        ),
        (
            case(
                "own origin (IP): resume, JSON content type",
                "POST",
                sp("resume"),
                &[&own_ip, "Content-Type: application/json"],
                "",
            ),
            200,
        ),
        (
            case(
                "own origin (localhost): reset",
                "POST",
                sp("reset"),
                &[&localhost, &own_localhost],
                "",
            ),
            200,
        ),
        (
            case(
                "own origin (localhost): wind",
                "PUT",
                sp("wind"),
                &[&localhost, &own_localhost, "Content-Type: application/json"],
                r#"{"viscosity": 3}"#,
            ),
            200,
        ),
        (
            case(
                "same-origin fetch without Origin",
                "POST",
                sp("pause"),
                &["Sec-Fetch-Site: same-origin"],
                "",
            ),
            200,
        ),
        (
            case(
                "allowed origin: resume",
                "POST",
                sp("resume"),
                &[&allowed],
                "",
            ),
            200,
        ),
        (
            case(
                "allowed origin: JSON session",
                "POST",
                "/api/v1/sessions".into(),
                &[&allowed, "Content-Type: application/json; charset=utf-8"],
                &spec_text,
            ),
            201,
        ),
        (
            case("no Origin (curl): reset", "POST", sp("reset"), &[], ""),
            200,
        ),
        (
            case(
                "[::1] host",
                "GET",
                "/api/v1/sessions".into(),
                &["Host: [::1]:1"],
                "",
            ),
            200,
        ),
        (
            case(
                "probe with any Host: healthz",
                "GET",
                "/healthz".into(),
                &["Host: 10.9.8.7:8080"],
                "",
            ),
            200,
        ),
        (
            case(
                "probe with any Host: readyz",
                "GET",
                "/readyz".into(),
                &[&rebound],
                "",
            ),
            200,
        ),
    ];
    for (c, status) in &accepted {
        let a = send(&s, c);
        if a.status != *status {
            failures.push(format!("{}: {} {}", c.what, a.status, a.body));
        }
        if c.headers.iter().any(|h| h == &allowed)
            && a.header("access-control-allow-origin") != Some(ALLOWED)
        {
            failures.push(format!(
                "{}: no Access-Control-Allow-Origin: {:?}",
                c.what, a.headers
            ));
        }
    }
    // The allowed origin's preflight is answered; a foreign one's is not.
    let pre = |origin: &str| {
        request(
            &s.addr,
            "OPTIONS",
            &sp("wind"),
            &[
                &format!("Origin: {origin}"),
                "Access-Control-Request-Method: PUT",
                "Access-Control-Request-Headers: content-type",
            ],
            b"",
        )
    };
    let a = pre(ALLOWED);
    if a.status != 204
        || a.header("access-control-allow-origin") != Some(ALLOWED)
        || !a
            .header("access-control-allow-methods")
            .is_some_and(|m| m.contains("PUT"))
    {
        failures.push(format!("allowed preflight: {} {:?}", a.status, a.headers));
    }
    let a = pre(EVIL);
    if a.status == 204 || a.header("access-control-allow-origin").is_some() {
        failures.push(format!(
            "foreign preflight answered: {} {:?}",
            a.status, a.headers
        ));
    }
    // Upgrades: raw and with a real client, own and allowed origins.
    for (what, origin) in [("own", own_ip.as_str()), ("allowed", allowed.as_str())] {
        let c = Case {
            headers: upgrade(&[origin]),
            ..case("upgrade", "GET", sp("stream"), &[], "")
        };
        let a = send(&s, &c);
        if a.status != 101 {
            failures.push(format!(
                "{what}-origin raw upgrade: {} {}",
                a.status, a.body
            ));
        }
    }
    for origin in [format!("http://{}", s.addr), ALLOWED.to_string()] {
        let got = ws_status(&s.addr, &id, Some(&origin), None).await;
        if got != 101 {
            failures.push(format!("WebSocket client from {origin}: {got}"));
        }
    }
    let got = ws_status(
        &s.addr,
        &id,
        Some(&format!("http://localhost:{}", s.port)),
        Some(&format!("localhost:{}", s.port)),
    )
    .await;
    if got != 101 {
        failures.push(format!("WebSocket client from localhost: {got}"));
    }
    assert!(
        failures.is_empty(),
        "{} accepted cases wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn a_server_on_all_addresses_answers_ip_literals_and_named_hosts_only() {
    let s = serve(
        "0.0.0.0:0",
        &[
            "--insecure-no-auth",
            "--replica",
            "a",
            "--advertise-url",
            "http://telar-a.internal:8080",
            "--allow-host",
            "telar,*.svc.cluster.local",
        ],
    );
    let get =
        |host: &str, path: &str| request(&s.addr, "GET", path, &[&format!("Host: {host}")], b"");
    let mut failures = Vec::new();
    for host in [
        "10.42.0.17:8080",
        "[fd00::17]:8080",
        "127.0.0.1",
        "localhost",
        "telar-a.internal:8080",
        "telar",
        "telar.default.svc.cluster.local:80",
    ] {
        for path in ["/api/v1/replica", "/metrics", "/api/v1/sessions"] {
            let a = get(host, path);
            if a.status != 200 {
                failures.push(format!("{host} {path}: {} {}", a.status, a.body));
            }
        }
    }
    for host in [
        "evil.example",
        "telar.evil.example",
        "svc.cluster.local",
        "telar-b.internal:8080",
    ] {
        let a = get(host, "/api/v1/replica");
        let wrong = a.error_problems(403, "forbidden_host");
        if !wrong.is_empty() {
            failures.push(format!("{host}: {}; {}", wrong.join(", "), a.body));
        }
        if get(host, "/healthz").status != 200 || get(host, "/readyz").status != 200 {
            failures.push(format!("{host}: probes refused"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
