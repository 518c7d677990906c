//! The API contract against a real `telar serve`: every error is the JSON
//! error shape, the framework's own included (a path segment that is not
//! UTF-8 on every route with path parameters, an unknown route, an unknown
//! method), and the parser keeps to `api/openapi.yaml`: `null` is refused
//! for every request field (no request field is nullable; a WebSocket
//! control's `id` is, as `api/stream.md` says), integers are written
//! without a fraction (`1.0` is refused, as the document says), and
//! `random_pins.count` is at least 1.

use crate::common;
use crate::common::raw;

use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use raw::request;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

fn spec() -> Value {
    common::live_spec(4)
}

struct Server {
    child: std::process::Child,
    addr: String,
    _data: tempfile::TempDir,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start() -> Server {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, addr) = common::spawn_server(data.path());
    Server {
        child,
        addr: addr.trim_start_matches("http://").to_string(),
        _data: data,
    }
}

fn send_json(s: &Server, method: &str, path: &str, body: &Value) -> raw::Answer {
    request(
        &s.addr,
        method,
        path,
        &["Content-Type: application/json"],
        body.to_string().as_bytes(),
    )
}

/// A value for a path parameter that the route takes.
fn good(param: &str) -> &'static str {
    match param {
        "i" | "j" => "0",
        "name" => "summary.json",
        _ => "s1",
    }
}

#[test]
fn undecodable_paths_and_framework_errors_are_json() {
    let s = start();
    let mut failures = Vec::new();
    let mut checked = 0;
    for (method, route) in telar::server::route_table() {
        let segments: Vec<&str> = route.split('/').collect();
        let params: Vec<usize> = (0..segments.len())
            .filter(|&k| segments[k].starts_with('{'))
            .collect();
        for &bad in &params {
            let path: Vec<String> = segments
                .iter()
                .enumerate()
                .map(|(k, seg)| {
                    let name = seg.trim_matches(|c| c == '{' || c == '}');
                    if k == bad {
                        // Ill-formed UTF-8 in several ways.
                        ["%FF", "a%C3%28", "%ED%A0%80"][k % 3].to_string()
                    } else if seg.starts_with('{') {
                        good(name).to_string()
                    } else {
                        seg.to_string()
                    }
                })
                .collect();
            let path = path.join("/");
            let field = segments[bad].trim_matches(|c| c == '{' || c == '}');
            let m = method.to_ascii_uppercase();
            let a = if m == "POST" || m == "PUT" {
                request(
                    &s.addr,
                    &m,
                    &path,
                    &["Content-Type: application/json"],
                    b"{}",
                )
            } else {
                request(&s.addr, &m, &path, &[], b"")
            };
            checked += 1;
            let mut wrong = a.error_problems(400, "bad_path");
            if a.json()["error"]["field"] != field {
                wrong.push(format!(
                    "field {}, want {field:?}",
                    a.json()["error"]["field"]
                ));
            }
            if !wrong.is_empty() {
                failures.push(format!("{m} {path}: {}; {}", wrong.join(", "), a.body));
            }
        }
    }
    assert!(checked >= 16, "only {checked} routes with path parameters");
    // The framework's own answers.
    for (method, path, status, code) in [
        ("GET", "/nowhere", 404, "not_found"),
        ("GET", "/api/v1/%FF", 400, "bad_path"),
        ("FROB", "/api/v1/sessions", 405, "method_not_allowed"),
        ("PATCH", "/api/v1/sessions/s1", 405, "method_not_allowed"),
        ("DELETE", "/healthz", 405, "method_not_allowed"),
        (
            "GET",
            "/api/v1/sessions/s1/pins/0/0",
            405,
            "method_not_allowed",
        ),
        ("DELETE", "/api/v1/sessions/s1/pins/x/0", 400, "bad_path"),
        ("GET", "/api/v1/sessions/s1/stream", 404, "not_found"),
    ] {
        let a = request(&s.addr, method, path, &[], b"");
        let wrong = a.error_problems(status, code);
        if !wrong.is_empty() {
            failures.push(format!("{method} {path}: {}; {}", wrong.join(", "), a.body));
        }
    }
    assert!(
        failures.is_empty(),
        "{} wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[tokio::test]
async fn nulls_fractions_and_minimums_are_refused_as_documented() {
    let s = start();
    let a = send_json(&s, "POST", "/api/v1/sessions", &json!({ "spec": spec() }));
    assert_eq!(a.status, 201, "{}", a.body);
    let id = a.json()["id"].as_str().expect("id").to_string();
    let sp = |op: &str| format!("/api/v1/sessions/{id}/{op}");
    let with = |f: &dyn Fn(&mut Value)| {
        let mut s = spec();
        f(&mut s);
        s
    };
    let example = serde_json::to_value(telar::cloth::ClothSpec::example()).expect("example");
    let study = |random_pins: Value, repetitions: u32| {
        json!({ "spec": { "version": 1, "name": "x", "base": example.clone(),
            "random_pins": random_pins, "repetitions": repetitions } })
    };
    // (what, method, path, body, status, code, field)
    let cases: Vec<(&str, &str, String, Value, u16, &str, &str)> = vec![
        (
            "gusts null",
            "PUT",
            sp("wind"),
            json!({ "gusts": null }),
            422,
            "invalid_body",
            "gusts",
        ),
        (
            "viscosity null",
            "PUT",
            sp("wind"),
            json!({ "viscosity": null }),
            422,
            "invalid_body",
            "viscosity",
        ),
        (
            "velocity null",
            "PUT",
            sp("wind"),
            json!({ "velocity": null }),
            422,
            "invalid_body",
            "velocity",
        ),
        (
            "a velocity component null",
            "PUT",
            sp("wind"),
            json!({ "velocity": [1, null, 0] }),
            422,
            "invalid_body",
            "velocity[1]",
        ),
        (
            "pin index null",
            "POST",
            sp("pins"),
            json!({ "i": null, "j": 0 }),
            422,
            "invalid_body",
            "i",
        ),
        (
            "damping null",
            "POST",
            "/api/v1/sessions".into(),
            json!({ "spec": with(&|s| s["damping"] = Value::Null) }),
            422,
            "invalid_body",
            "spec.damping",
        ),
        (
            "record null",
            "POST",
            "/api/v1/sessions".into(),
            json!({ "spec": spec(), "record": null }),
            422,
            "invalid_body",
            "record",
        ),
        (
            "speed null",
            "POST",
            "/api/v1/sessions".into(),
            json!({ "spec": spec(), "speed": null }),
            422,
            "invalid_body",
            "speed",
        ),
        (
            "wind null in a spec",
            "POST",
            "/api/v1/sessions".into(),
            json!({ "spec": with(&|s| s["wind"] = Value::Null) }),
            422,
            "invalid_body",
            "spec.wind",
        ),
        (
            "tolerance null",
            "POST",
            "/api/v1/equilibrium".into(),
            json!({ "spec": spec(), "tolerance": null }),
            422,
            "invalid_body",
            "tolerance",
        ),
        (
            "pin index 1.0",
            "POST",
            sp("pins"),
            json!({ "i": 1.0, "j": 0 }),
            422,
            "invalid_body",
            "i",
        ),
        (
            "drag index 2.0",
            "POST",
            sp("drag"),
            json!({ "i": 0, "j": 2.0, "target": [0, 0, 0] }),
            422,
            "invalid_body",
            "j",
        ),
        (
            "grid.nx 4.0",
            "POST",
            "/api/v1/sessions".into(),
            json!({ "spec": with(&|s| s["grid"]["nx"] = json!(4.0)) }),
            422,
            "invalid_body",
            "spec.grid.nx",
        ),
        (
            "threads 1e0",
            "POST",
            "/api/v1/sessions".into(),
            serde_json::from_str(&format!(r#"{{"spec": {}, "threads": 1e0}}"#, spec()))
                .expect("json"),
            422,
            "invalid_body",
            "threads",
        ),
        (
            "random_pins.count 0",
            "POST",
            "/api/v1/studies".into(),
            study(json!({ "edge": "top", "count": 0 }), 1),
            422,
            "invalid_spec",
            "spec.random_pins.count",
        ),
    ];
    let mut failures = Vec::new();
    for (what, method, path, body, status, code, field) in &cases {
        let a = send_json(&s, method, path, body);
        let mut wrong = a.error_problems(*status, code);
        if a.json()["error"]["field"] != *field {
            wrong.push(format!(
                "field {}, want {field:?}",
                a.json()["error"]["field"]
            ));
        }
        let message = a.json()["error"]["message"]
            .as_str()
            .unwrap_or("")
            .to_string();
        if what.contains("null") && !message.contains("null") {
            wrong.push("the message does not say null".into());
        }
        if (what.contains(".0") || what.contains("1e0")) && !message.contains("integer") {
            wrong.push("the message does not say integer".into());
        }
        if !wrong.is_empty() {
            failures.push(format!("{what}: {}; {}", wrong.join(", "), a.body));
        }
    }
    // The same fields written as the document says are accepted.
    for (what, method, path, body, status) in [
        (
            "gusts false",
            "PUT",
            sp("wind"),
            json!({ "gusts": false, "viscosity": 0.5 }),
            200,
        ),
        (
            "pin index 1",
            "POST",
            sp("pins"),
            json!({ "i": 1, "j": 0 }),
            200,
        ),
    ] {
        let a = send_json(&s, method, &path, &body);
        if a.status != status {
            failures.push(format!("{what}: {} {}", a.status, a.body));
        }
    }
    // random_pins.count 1 passes its check: the study fails on another
    // field only.
    let a = send_json(
        &s,
        "POST",
        "/api/v1/studies",
        &study(json!({ "count": 1 }), 0),
    );
    if a.json()["error"]["field"] != "spec.repetitions" || a.body.contains("random_pins") {
        failures.push(format!("random_pins.count 1: {}", a.body));
    }
    // Over the stream: a control's `id` may be null (none); its fields not.
    let url = format!("ws://{}/api/v1/sessions/{id}/stream", s.addr);
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.expect("ws");
    let mut answer = async |msg: Value| -> Value {
        ws.send(Message::text(msg.to_string())).await.expect("send");
        let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
        loop {
            let m = tokio::time::timeout_at(deadline, ws.next())
                .await
                .expect("an answer in time")
                .expect("open")
                .expect("message");
            if let Message::Text(t) = m {
                let v: Value = serde_json::from_str(&t).expect("json");
                if v["type"] == "ack" || v["type"] == "error" {
                    return v;
                }
            }
        }
    };
    let v = answer(json!({ "type": "control", "id": null, "control": { "op": "pause" } })).await;
    if v["type"] != "ack" {
        failures.push(format!("control with id null: {v}"));
    }
    let v =
        answer(json!({ "type": "control", "id": 5, "control": { "op": "wind", "gusts": null } }))
            .await;
    if v["type"] != "error" || v["code"] != "invalid_body" || v["field"] != "control.gusts" {
        failures.push(format!("control with gusts null: {v}"));
    }
    let v =
        answer(json!({ "type": "control", "id": 6, "control": { "op": "pin", "i": 1.0, "j": 0 } }))
            .await;
    // (The operation's fields sit behind its `op` tag, so the field named
    // is `control`; the message says what is wrong.)
    let said = v["message"].as_str().unwrap_or("");
    if v["type"] != "error" || v["field"] != "control" || !said.contains("integer") {
        failures.push(format!("control with i 1.0: {v}"));
    }
    assert!(
        failures.is_empty(),
        "{} of {} wrong:\n{}",
        failures.len(),
        cases.len() + 6,
        failures.join("\n")
    );
}
