//! SIGTERM mid-run: the built server exits 0 within 5 s, leaving whole XYZ
//! frames and a summary marked interrupted at the last step.

use crate::common;

use std::time::{Duration, Instant};

use serde_json::{Value, json};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_ends_a_recording_session_whole_and_exits_zero_within_five_seconds() {
    let data = tempfile::tempdir().expect("tempdir");
    let (mut child, base) = common::spawn_server(data.path());
    let client = reqwest::Client::new();
    let body = json!({
        "mode": "batch",
        "record": true,
        "spec": {
            "version": 1,
            "grid": { "nx": 12, "ny": 12, "orientation": "vertical" },
            "springs": { "stiffness": 10000 },
            "damping": 0.5,
            "pins": { "preset": "top_corners" },
            "integrator": { "method": "beeman", "dt": 1e-5 },
            "run": { "duration": 500.0, "record_interval": 0.01 }
        }
    });
    let r = client
        .post(format!("{base}/api/v1/sessions"))
        .json(&body)
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.expect("json")["id"]
        .as_str()
        .expect("id")
        .to_string();
    // Let it record a few frames.
    let start = Instant::now();
    loop {
        let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
        if info["step"].as_u64().unwrap_or(0) >= 3000 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the session advances"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    common::sigterm_exits_zero_within(&mut child, Duration::from_secs(5));

    let dir = data.path().join("sessions").join(&id);
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["status"], "interrupted");
    let steps = summary["steps"].as_u64().expect("steps");
    assert!(steps >= 3000);
    let xyz = std::fs::read_to_string(dir.join("trajectory.xyz")).expect("xyz");
    let lines: Vec<&str> = xyz.lines().collect();
    assert_eq!(lines.len() % 146, 0, "whole frames of 2 + 144 lines");
    let frames = lines.len() / 146;
    assert_eq!(frames as u64, summary["frames"].as_u64().expect("frames"));
    // The last whole frame is the last recorded step, at or before the last step taken.
    let last_header = lines[lines.len() - 145];
    let last_step: u64 = last_header
        .split_whitespace()
        .find_map(|kv| kv.strip_prefix("Step="))
        .and_then(|v| v.parse().ok())
        .expect("Step= in the header");
    assert!(
        last_step <= steps && steps - last_step <= 1000,
        "last frame at {last_step}, stopped at {steps}"
    );
    let csv = std::fs::read_to_string(dir.join("series.csv")).expect("csv");
    assert_eq!(csv.lines().count(), frames + 1, "a CSV row per frame");
}
