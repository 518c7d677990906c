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
