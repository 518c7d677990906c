//! `telar replay ID` on a data directory a server left: every frame
//! agrees (exit 0, "0 differ"), on 2 threads too; a log tampered with does
//! not (exit 1); an unknown id is a clear error (exit 2).

use std::process::Command;
use std::time::Duration;

use serde_json::json;

use crate::common;

fn replay(data: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_telar"))
        .arg("replay")
        .args(args)
        .arg("--data-dir")
        .arg(data)
        .output()
        .expect("run telar replay");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_replays_from_its_data_directory() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &[]);
    let mut child = common::Guard(child);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let v: serde_json::Value = client
        .post(&sessions)
        .json(&json!({ "spec": common::live_spec(12), "fps": 50 }))
        .send()
        .await
        .expect("post")
        .json()
        .await
        .expect("json");
    let id = v["id"].as_str().expect("id").to_string();
    for (path, body) in [
        ("wind", json!({ "velocity": [1.5, 0.0, 0.5] })),
        (
            "drag",
            json!({ "i": 6, "j": 6, "target": [0.3, -0.2, 0.2] }),
        ),
    ] {
        tokio::time::sleep(Duration::from_millis(200)).await;
        let url = format!("{sessions}/{id}/{path}");
        let r = if path == "wind" {
            client.put(url)
        } else {
            client.post(url)
        };
        assert_eq!(r.json(&body).send().await.expect("control").status(), 200);
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    common::sigterm_exits_zero_within(&mut child.0, Duration::from_secs(5));

    for threads in ["1", "2"] {
        let (code, out, err) = replay(data.path(), &[&id, "--threads", threads]);
        assert_eq!(code, 0, "{out}{err}");
        assert!(out.contains(" 0 differ"), "{out}");
        assert!(out.contains("times as fast"), "{out}");
    }

    let log = data
        .path()
        .join("sessions")
        .join(&id)
        .join("controls.jsonl");
    let text = std::fs::read_to_string(&log).expect("log");
    // The drag's target moved (the wind does nothing here: no viscosity).
    let tampered = text.replacen("[0.3,", "[0.35,", 1);
    assert_ne!(tampered, text, "{text}");
    std::fs::write(&log, tampered).expect("write");
    let (code, out, err) = replay(data.path(), &[&id]);
    assert_eq!(code, 1, "a changed log gives other frames: {out}{err}");
    assert!(out.contains("the first at step"), "{out}");

    let (code, _, err) = replay(data.path(), &["s999"]);
    assert_eq!(code, 2);
    assert!(err.contains("s999"), "{err}");
}
