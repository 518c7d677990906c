//! Studies over REST against a real server on 127.0.0.1:0: a quick built-in
//! runs to `done` and every listed file downloads with its type; bad
//! requests name their field; the running limit refuses a second study;
//! DELETE cancels a running study and then removes it.

use crate::common;

use std::net::SocketAddr;

use std::time::{Duration, Instant};

use serde_json::{Value, json};
use telar::cloth::ClothSpec;
use telar::session::study_jobs::StudyLimits;

struct Server {
    addr: SocketAddr,
    data: tempfile::TempDir,
}

async fn start() -> Server {
    let server = common::serve_studies_in_process(StudyLimits {
        max_running: 1,
        threads: 2,
        ..StudyLimits::default()
    })
    .await;
    std::mem::forget(server.shutdown);
    Server {
        addr: server.addr,
        data: server.data,
    }
}

/// A study spec that runs far longer than the test (for the limit and
/// cancellation).
fn long_study() -> Value {
    let mut base = serde_json::to_value(ClothSpec::example()).expect("example");
    base["run"]["duration"] = json!(500.0);
    json!({ "version": 1, "name": "long", "base": base })
}

async fn post(client: &reqwest::Client, base: &str, body: Value) -> (u16, Value) {
    common::post_json(client, format!("{base}/api/v1/studies"), &body).await
}

async fn get(client: &reqwest::Client, url: String) -> (u16, Value) {
    let r = client.get(url).send().await.expect("get");
    let status = r.status().as_u16();
    (status, r.json().await.expect("json"))
}

async fn delete(client: &reqwest::Client, url: String) -> (u16, Value) {
    let r = client.delete(url).send().await.expect("delete");
    let status = r.status().as_u16();
    (status, r.json().await.expect("json"))
}

/// The error's field, after checking the shape.
fn field(v: &Value) -> &str {
    assert!(v["error"]["code"].is_string(), "not an error: {v}");
    assert!(v["error"]["message"].is_string(), "not an error: {v}");
    v["error"]["field"].as_str().unwrap_or("")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn studies_over_rest() {
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();

    // Bad requests, checked before anything starts.
    let (status, v) = post(&client, &base, json!({ "builtin": "nope" })).await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(field(&v), "builtin", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("forces-over-time")),
        "{v}"
    );
    let (status, v) = post(&client, &base, json!({})).await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(field(&v), "body", "{v}");
    let (status, v) = post(
        &client,
        &base,
        json!({ "builtin": "forces-over-time", "colour": 1 }),
    )
    .await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(field(&v), "colour", "{v}");
    let example = serde_json::to_value(ClothSpec::example()).expect("example");
    let bad = json!({ "spec": { "version": 1, "name": "x", "base": example, "repetitions": 0 } });
    let (status, v) = post(&client, &base, bad).await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(v["error"]["code"], "invalid_spec", "{v}");
    assert_eq!(field(&v), "spec.repetitions", "{v}");
    let mut wrong = example.clone();
    wrong["grid"]["nx"] = json!(0);
    let bad = json!({ "spec": { "version": 1, "name": "x", "base": wrong } });
    let (status, v) = post(&client, &base, bad).await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(field(&v), "spec.base.grid.nx", "{v}");
    // A vary list (objects in an array) is accepted as far as the limit.
    let many = json!({ "spec": {
        "version": 1, "name": "many", "base": example,
        "vary": [{ "parameter": "damping", "range": { "from": 0.1, "to": 1.0, "count": 10 } }],
        "repetitions": 500
    }});
    let (status, v) = post(&client, &base, many).await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(v["error"]["code"], "invalid_value", "{v}");
    assert_eq!(field(&v), "spec.repetitions", "{v}");
    let (status, v) = post(
        &client,
        &base,
        json!({ "spec": long_study(), "quick": true }),
    )
    .await;
    assert_eq!(status, 422, "{v}");
    assert_eq!(field(&v), "quick", "{v}");
    let (status, v) = get(&client, format!("{base}/api/v1/studies/nope")).await;
    assert_eq!(status, 404, "{v}");
    assert_eq!(field(&v), "id", "{v}");
    let (status, v) = delete(&client, format!("{base}/api/v1/studies/nope")).await;
    assert_eq!(status, 404, "{v}");
    assert_eq!(field(&v), "id", "{v}");

    // A long study takes the one running slot; a second is refused.
    let r = client
        .post(format!("{base}/api/v1/studies"))
        .json(&json!({ "spec": long_study() }))
        .send()
        .await
        .expect("post");
    if r.status() != 201 {
        panic!("{}: {:?}", r.status(), r.text().await);
    }
    let location = r
        .headers()
        .get("location")
        .and_then(|l| l.to_str().ok())
        .map(str::to_string)
        .expect("Location");
    let long: Value = r.json().await.expect("json");
    let long_id = long["id"].as_str().expect("id").to_string();
    assert_eq!(location, format!("/api/v1/studies/{long_id}"));
    assert_eq!(long["status"], "running", "{long}");
    assert_eq!(long["progress"]["runs_total"], 1, "{long}");
    let (status, v) = post(
        &client,
        &base,
        json!({ "builtin": "forces-over-time", "quick": true }),
    )
    .await;
    assert_eq!(status, 429, "{v}");
    assert_eq!(v["error"]["code"], "limit_reached", "{v}");
    let (status, v) = get(&client, format!("{base}{location}/files/report.md")).await;
    assert_eq!(status, 409, "{v}");
    let (status, v) = get(&client, format!("{base}/api/v1/studies")).await;
    assert_eq!(status, 200);
    assert_eq!(v["studies"].as_array().map(Vec::len), Some(1), "{v}");

    // DELETE cancels it; a second DELETE removes it.
    let (status, v) = delete(&client, format!("{base}{location}")).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["status"], "cancelled", "{v}");
    let (_, v) = get(&client, format!("{base}{location}")).await;
    assert_eq!(v["status"], "cancelled", "{v}");
    let (status, _) = delete(&client, format!("{base}{location}")).await;
    assert_eq!(status, 200);
    let (status, _) = get(&client, format!("{base}{location}")).await;
    assert_eq!(status, 404);

    // The quickest built-in, to the end.
    let (status, v) = post(
        &client,
        &base,
        json!({ "builtin": "forces-over-time", "quick": true }),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    let id = v["id"].as_str().expect("id").to_string();
    assert_eq!(v["name"], "forces-over-time");
    assert!(
        v["created"].as_str().is_some_and(|c| c.ends_with('Z')),
        "{v}"
    );
    let url = format!("{base}/api/v1/studies/{id}");
    let deadline = Instant::now() + Duration::from_secs(60);
    let done = loop {
        let (status, v) = get(&client, url.clone()).await;
        assert_eq!(status, 200, "{v}");
        match v["status"].as_str() {
            Some("running") => {
                let f = v["progress"]["fraction"].as_f64().expect("fraction");
                assert!((0.0..=1.0).contains(&f), "{v}");
            }
            Some("done") => break v,
            other => panic!("study ended {other:?}: {v}"),
        }
        assert!(Instant::now() < deadline, "not done in 60 s: {v}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(done["progress"]["fraction"], 1.0, "{done}");
    assert!(done["wall_time"].as_f64().is_some(), "{done}");
    let findings = done["findings"].as_array().expect("findings");
    assert!(!findings.is_empty(), "{done}");
    for f in findings {
        assert!(f["claim"].is_string() && f["holds"].is_boolean(), "{f}");
    }
    let files = done["files"].as_object().expect("files");
    for name in ["report.md", "summary.json", "runs.csv", "study.json"] {
        assert!(files.contains_key(name), "{name} missing: {done}");
    }
    assert!(files.keys().any(|n| n.ends_with(".svg")), "{done}");
    assert!(files.keys().any(|n| n.ends_with(".png")), "{done}");
    for (name, path) in files {
        assert_eq!(
            path.as_str(),
            Some(format!("/api/v1/studies/{id}/files/{name}").as_str())
        );
        let r = client
            .get(format!("{base}{}", path.as_str().expect("path")))
            .send()
            .await
            .expect("get file");
        assert_eq!(r.status(), 200, "{name}");
        let ct = r
            .headers()
            .get("content-type")
            .and_then(|c| c.to_str().ok())
            .unwrap_or("")
            .to_string();
        let want = match name.rsplit_once('.').map(|(_, e)| e) {
            Some("csv") => "text/csv",
            Some("svg") => "image/svg+xml",
            Some("png") => "image/png",
            Some("md") => "text/markdown",
            Some("json") => "application/json",
            other => panic!("unexpected file type {other:?} of {name}"),
        };
        assert!(ct.starts_with(want), "{name}: {ct}");
        let body = r.bytes().await.expect("body");
        assert!(!body.is_empty(), "{name} is empty");
        if name.ends_with(".csv") {
            let text = std::str::from_utf8(&body).expect("utf-8");
            let header = text.lines().next().unwrap_or("");
            assert!(
                header.contains(',') && header.chars().any(char::is_alphabetic),
                "{name}: no header line: {header:?}"
            );
        }
        if name.ends_with(".svg") {
            let text = std::str::from_utf8(&body).expect("utf-8");
            let t = text.trim_start();
            assert!(t.starts_with("<svg") || t.starts_with("<?xml"), "{name}");
        }
        if name.ends_with(".png") {
            assert!(body.starts_with(b"\x89PNG"), "{name}");
        }
        if name == "summary.json" {
            let v: Value = serde_json::from_slice(&body).expect("summary.json is JSON");
            assert_eq!(v["name"], "forces-over-time");
        }
    }
    assert!(
        server
            .data
            .path()
            .join("studies")
            .join(&id)
            .join("report.md")
            .is_file()
    );

    // Only listed names: anything else is 404 naming `name`.
    for name in ["nope.csv", "..%2Fstudy.json", "%2E%2E"] {
        let (status, v) = get(&client, format!("{url}/files/{name}")).await;
        assert_eq!(status, 404, "{name}: {v}");
    }
    let (_, v) = get(&client, format!("{url}/files/nope.csv")).await;
    assert_eq!(field(&v), "name", "{v}");

    // Listed; deleting a done study removes it and its folder.
    let (_, v) = get(&client, format!("{base}/api/v1/studies")).await;
    assert_eq!(v["studies"][0]["id"], id.as_str(), "{v}");
    let (status, v) = delete(&client, url.clone()).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["status"], "done", "{v}");
    let (status, _) = get(&client, url.clone()).await;
    assert_eq!(status, 404);
    assert!(!server.data.path().join("studies").join(&id).exists());
}

/// SIGTERM while a study runs: the built server cancels it and exits 0
/// within 5 s, writing nothing for it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_cancels_a_running_study() {
    let data = tempfile::tempdir().expect("tempdir");
    let (mut child, base) = common::spawn_server(data.path());
    let client = reqwest::Client::new();
    let (status, v) = post(&client, &base, json!({ "spec": long_study() })).await;
    assert_eq!(status, 201, "{v}");
    let id = v["id"].as_str().expect("id").to_string();
    let start = Instant::now();
    loop {
        let (_, v) = get(&client, format!("{base}/api/v1/studies/{id}")).await;
        assert_eq!(v["status"], "running", "{v}");
        if v["progress"]["fraction"].as_f64().unwrap_or(0.0) > 0.0 {
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "it advances");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    common::sigterm_exits_zero_within(&mut child, Duration::from_secs(5));
    let dir = data.path().join("studies").join(&id);
    assert!(!dir.join("summary.json").exists());
}
