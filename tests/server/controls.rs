//! Live controls against a real `telar serve`: a reset after the session
//! has measured its rates (every half second) leaves it stepping and
//! answering controls, with a realtime factor that is not negative.

use std::time::Duration;

use serde_json::json;

use crate::common;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reset_after_the_first_rate_window_keeps_the_session_stepping() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server(data.path());
    let _guard = common::Guard(child);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let r = client
        .post(&sessions)
        .json(&json!({ "spec": common::live_spec(8), "fps": 60 }))
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), 201);
    let v: serde_json::Value = r.json().await.expect("json");
    let url = format!("{sessions}/{}", v["id"].as_str().expect("id"));
    let limit = Duration::from_secs(30);
    // Past the first window of the rates (0.5 s of wall time).
    tokio::time::sleep(Duration::from_millis(800)).await;
    let before = common::poll_json(&client, &url, limit, |v| v["step"].as_u64() > Some(300)).await;
    let r = client
        .post(format!("{url}/reset"))
        .json(&json!({}))
        .send()
        .await
        .expect("reset");
    assert_eq!(r.status(), 200);
    let ack: serde_json::Value = r.json().await.expect("json");
    assert!(
        ack["step"].as_u64() < before["step"].as_u64(),
        "the step went back: {ack} after {before}"
    );
    // A rate window later it still steps, and its rates are measured again.
    tokio::time::sleep(Duration::from_millis(800)).await;
    let after = common::get_json(&client, url.clone()).await;
    let resumed = common::poll_json(&client, &url, limit, |v| {
        v["step"].as_u64() > after["step"].as_u64()
    })
    .await;
    assert_eq!(resumed["status"], "running", "{resumed}");
    let factor = resumed["realtime_factor"]
        .as_f64()
        .expect("realtime_factor");
    assert!(factor >= 0.0, "realtime factor after a reset: {resumed}");
    let r = client
        .post(format!("{url}/pause"))
        .json(&json!({}))
        .send()
        .await
        .expect("pause");
    assert_eq!(r.status(), 200, "a control after the reset");
}

/// A batch fork of a realtime session that has run past its spec's last
/// step has nothing left to take: it finishes at once where it starts
/// (its worker once panicked there, `steps - step` overflowing, and the
/// session stayed "running" for ever).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_batch_fork_past_the_last_step_finishes_at_once() {
    let server = common::serve_in_process(Default::default()).await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let mut spec = common::live_spec(5);
    // 50 steps; a realtime session goes on past them.
    spec["run"]["duration"] = json!(0.05);
    let r = client
        .post(&sessions)
        .json(&json!({ "spec": spec, "fps": 60 }))
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), 201);
    let v: serde_json::Value = r.json().await.expect("json");
    let url = format!("{sessions}/{}", v["id"].as_str().expect("id"));
    let limit = Duration::from_secs(30);
    let mut fork = None;
    for _ in 0..20 {
        let live =
            common::poll_json(&client, &url, limit, |v| v["step"].as_u64() > Some(200)).await;
        let at = live["step"].as_u64().expect("step");
        let r = client
            .post(format!("{url}/fork"))
            .json(&json!({ "at_step": at, "mode": "batch" }))
            .send()
            .await
            .expect("fork");
        // The frame may not be in the log yet: ask again at a later one.
        if r.status() == 201 {
            fork = Some((at, r.json::<serde_json::Value>().await.expect("json")));
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let (at, fork) = fork.expect("a fork made at a published frame");
    let fork_url = format!("{sessions}/{}", fork["id"].as_str().expect("id"));
    let done = common::poll_json(&client, &fork_url, limit, |v| v["status"] == "finished").await;
    assert_eq!(done["step"].as_u64(), Some(at), "{done}");
    let r = client.delete(&url).send().await.expect("delete");
    assert_eq!(r.status(), 200);
}
