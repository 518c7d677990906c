//! Every session stops promptly whatever it is in the middle of, against a
//! real `telar serve`: a realtime session that owes 1e9 steps a frame (10 x
//! 10 at dt = 1e-7 s, speed 100, 1 fps) is paused, resumed, reset and
//! deleted, each answered within 1 s, and its place under `--max-sessions`
//! is held until its thread has stopped; SIGTERM with such a session, a
//! batch run inside a 1e10-step record chunk, a running study and a running
//! equilibrium solve exits 0 within 5 s and leaves whole files.

use crate::common;

use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// 1e9 steps a frame: about half an hour of work per frame here.
fn slow_frames() -> Value {
    json!({
        "spec": {
            "version": 1,
            "grid": { "nx": 10, "ny": 10 },
            "springs": { "stiffness": 1000 },
            "pins": { "preset": "top_corners" },
            "integrator": { "dt": 1e-7 }
        },
        "mode": "realtime",
        "speed": 100,
        "fps": 1
    })
}

/// Send and time a request; the status and JSON body.
async fn timed(r: reqwest::RequestBuilder) -> (u16, Value, Duration) {
    let t = Instant::now();
    let r = r.send().await.expect("request");
    let status = r.status().as_u16();
    let body = r.json().await.expect("a JSON answer");
    (status, body, t.elapsed())
}

fn ctl(client: &reqwest::Client, base: &str, id: &str, op: &str) -> reqwest::RequestBuilder {
    client
        .post(format!("{base}/api/v1/sessions/{id}/{op}"))
        .header("content-type", "application/json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_a_billion_steps_into_a_frame_answers_every_control_within_a_second() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &["--max-sessions", "1"]);
    let child = common::Guard(child);
    let pid = child.0.id();
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let (status, v, _) = timed(client.post(&sessions).json(&slow_frames())).await;
    assert_eq!(status, 201, "{v}");
    let id = v["id"].as_str().expect("id").to_string();
    // The worker is inside its first frame (the pause below says at which
    // step; stepping is shown by steps, not by CPU time, which other work
    // on the machine would take).
    tokio::time::sleep(Duration::from_millis(300)).await;

    let (status, v, took) = timed(ctl(&client, &base, &id, "pause")).await;
    assert_eq!(status, 200, "{v}");
    assert!(took < Duration::from_secs(1), "pause answered in {took:?}");
    let paused_at = v["step"].as_u64().expect("step");
    assert!(paused_at > 0, "paused inside the frame: {v}");
    let idle = common::cpu_load(pid, Duration::from_millis(600));
    assert!(idle < 0.2, "paused: the core is free, {idle} cores busy");
    let info: Value = common::get_json(&client, format!("{sessions}/{id}")).await;
    assert_eq!(info["status"], "paused", "{info}");

    let (status, v, took) = timed(ctl(&client, &base, &id, "resume")).await;
    assert_eq!(status, 200, "{v}");
    assert!(took < Duration::from_secs(1), "resume answered in {took:?}");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (status, v, took) = timed(ctl(&client, &base, &id, "pause")).await;
    assert_eq!(status, 200, "{v}");
    assert!(took < Duration::from_secs(1), "pause answered in {took:?}");
    let again = v["step"].as_u64().expect("step");
    assert!(
        again > paused_at,
        "stepping again after resume: {again} <= {paused_at}"
    );

    let (status, v, took) = timed(ctl(&client, &base, &id, "reset")).await;
    assert_eq!(status, 200, "{v}");
    assert!(took < Duration::from_secs(1), "reset answered in {took:?}");
    let info: Value = common::get_json(&client, format!("{sessions}/{id}")).await;
    assert!(
        info["step"].as_u64().expect("step") < paused_at,
        "reset went back to the start: {info}"
    );

    // Its thread runs: a second session is over --max-sessions 1.
    let (status, v, _) = timed(client.post(&sessions).json(&slow_frames())).await;
    assert_eq!(status, 429, "{v}");
    assert_eq!(v["error"]["code"], "limit_reached", "{v}");

    let (status, v, took) = timed(client.delete(format!("{sessions}/{id}"))).await;
    assert_eq!(status, 200, "{v}");
    assert!(took < Duration::from_secs(1), "delete answered in {took:?}");
    assert_eq!(v["status"], "stopped", "DELETE answers once stopped: {v}");
    let idle = common::cpu_load(pid, Duration::from_millis(600));
    assert!(
        idle < 0.2,
        "deleted: its thread has ended, {idle} cores busy"
    );
    // The place is free again.
    let (status, v, _) = timed(client.post(&sessions).json(&slow_frames())).await;
    assert_eq!(status, 201, "{v}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_with_everything_busy_exits_zero_within_five_seconds_leaving_whole_files() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &["--study-threads", "1"]);
    let mut child = common::Guard(child);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let (status, v, _) = timed(client.post(&sessions).json(&slow_frames())).await;
    assert_eq!(status, 201, "{v}");

    // A batch recording whose record chunks are 5e9 steps: frame 0 is
    // written at the start, the next would be hours away.
    let batch = json!({
        "mode": "batch",
        "record": true,
        "spec": {
            "version": 1,
            "grid": { "nx": 6, "ny": 6 },
            "springs": { "stiffness": 1000 },
            "pins": { "preset": "top_corners" },
            "integrator": { "dt": 1e-7 },
            "run": { "duration": 1000.0, "record_interval": 500.0 }
        }
    });
    let (status, v, _) = timed(client.post(&sessions).json(&batch)).await;
    assert_eq!(status, 201, "{v}");
    let batch_id = v["id"].as_str().expect("id").to_string();

    // A study whose runs have 1e8-step record chunks.
    let mut cloth = serde_json::to_value(telar::cloth::ClothSpec::example()).expect("example");
    cloth["integrator"]["dt"] = json!(1e-5);
    cloth["run"] = json!({ "duration": 2000.0, "record_interval": 1000.0 });
    let study = json!({ "spec": { "version": 1, "name": "long", "base": cloth } });
    let (status, v, _) = timed(client.post(format!("{base}/api/v1/studies")).json(&study)).await;
    assert_eq!(status, 201, "{v}");
    let study_id = v["id"].as_str().expect("id").to_string();

    // An equilibrium solve that would take minutes.
    let solve = tokio::spawn({
        let client = client.clone();
        let url = format!("{base}/api/v1/equilibrium");
        async move { client.post(url).json(&common::long_solve()).send().await }
    });
    common::wait_for_metric(&client, &base, "telar_equilibrium_solves", 1).await;
    let info: Value = common::get_json(&client, format!("{base}/api/v1/studies/{study_id}")).await;
    assert_eq!(info["status"], "running", "{info}");

    common::sigterm_exits_zero_within(&mut child.0, Duration::from_secs(5));
    let answer = solve.await.expect("join");
    if let Ok(r) = answer {
        assert_eq!(r.status().as_u16(), 503, "a solve cut by shutdown says so");
    }

    let dir = data.path().join("sessions").join(&batch_id);
    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary"))
            .expect("whole JSON");
    assert_eq!(summary["status"], "interrupted", "{summary}");
    assert!(summary["steps"].as_u64().expect("steps") > 0, "{summary}");
    let xyz = std::fs::read_to_string(dir.join("trajectory.xyz")).expect("xyz");
    assert_eq!(xyz.lines().count(), 38, "frame 0 whole: 2 + 36 lines");
    let csv = std::fs::read_to_string(dir.join("series.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 2, "a header and frame 0's row");
    assert!(csv.ends_with('\n'), "whole rows");
}

/// A batch recording paused and resumed over and over, mostly inside its
/// 50 000-step record chunks, records the same bytes as one left alone.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pausing_inside_record_chunks_leaves_the_recording_unchanged() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &[]);
    let _child = common::Guard(child);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let body = json!({
        "mode": "batch",
        "record": true,
        "spec": {
            "version": 1,
            "grid": { "nx": 6, "ny": 6 },
            "springs": { "stiffness": 1000 },
            "damping": 0.3,
            "pins": { "preset": "top_corners" },
            "wind": { "velocity": [0, 0, 2], "viscosity": 0.5,
                      "gusts": { "every_steps": 7, "step": [0.1, 0.1, 0.1], "max": [2, 1, 2] } },
            "integrator": { "dt": 1e-5 },
            "run": { "duration": 3.0, "record_interval": 0.5 }
        }
    });
    let mut ids = Vec::new();
    let mut pauses = 0;
    for interrupt in [false, true] {
        let (status, v, _) = timed(client.post(&sessions).json(&body)).await;
        assert_eq!(status, 201, "{v}");
        let id = v["id"].as_str().expect("id").to_string();
        let start = Instant::now();
        loop {
            let info: Value = common::get_json(&client, format!("{sessions}/{id}")).await;
            if info["status"] == "finished" {
                break;
            }
            assert!(start.elapsed() < Duration::from_secs(60), "{info}");
            if interrupt && info["status"] == "running" {
                let (status, v, _) = timed(ctl(&client, &base, &id, "pause")).await;
                if status == 200 {
                    pauses += 1;
                    tokio::time::sleep(Duration::from_millis(5)).await;
                    let (status, v, _) = timed(ctl(&client, &base, &id, "resume")).await;
                    assert!(status == 200 || status == 409, "{v}");
                } else {
                    assert_eq!(status, 409, "only an ended session refuses: {v}");
                }
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        ids.push(id);
    }
    assert!(pauses >= 3, "paused {pauses} times");
    for name in ["trajectory.xyz", "series.csv"] {
        let read = |id: &str| {
            std::fs::read(data.path().join("sessions").join(id).join(name)).expect("a file")
        };
        let (alone, paused) = (read(&ids[0]), read(&ids[1]));
        assert!(!alone.is_empty());
        if alone != paused {
            let (a, p) = (
                String::from_utf8_lossy(&alone),
                String::from_utf8_lossy(&paused),
            );
            let first = a.lines().zip(p.lines()).position(|(x, y)| x != y);
            let line = |t: &str| {
                first
                    .and_then(|i| t.lines().nth(i))
                    .unwrap_or("")
                    .to_string()
            };
            panic!(
                "{name} differs after {pauses} pauses, first at line {first:?}:\n{}\n{}",
                line(&a),
                line(&p)
            );
        }
    }
}
