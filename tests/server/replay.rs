//! Replay and fork, against a real `telar serve`: a 64 x 64 realtime
//! session (4096 particles: the parallel passes split) is driven with wind
//! changes, a pin, a drag, a release and a pause; its log replayed on 1
//! and on 2 threads gives every frame's state hash again, by the server's
//! own check and by the two `hashes.csv` files compared line by line. A
//! log tampered with shows as mismatches. A fork at a frame's step starts
//! from that frame's exact state, caught up from the original's newest
//! checkpoint before it; a different control from there gives a different
//! run, the original's files are unchanged, and the fork replays to the bit
//! from the state it started at. A session killed mid-run is restored from
//! its last checkpoint: the restored session's first frame is the
//! original's frame at that step, to the bit.

use std::time::Duration;

use serde_json::{Value, json};

use crate::common;

fn spec() -> Value {
    json!({
        "version": 1,
        "grid": { "nx": 64, "ny": 64, "spacing": 0.02, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 0.5,
        "pins": { "preset": "top_edge" },
        "wind": {
            "velocity": [0.0, 0.0, 1.0],
            "viscosity": 0.01,
            "gusts": { "every_steps": 50, "step": [0.2, 0.05, 0.3], "max": [2.0, 1.0, 2.0] }
        },
        "seed": 7,
        "integrator": { "method": "beeman", "dt": 1e-3 },
        "run": { "duration": 100.0, "record_interval": 0.01 }
    })
}

async fn send(r: reqwest::RequestBuilder) -> (u16, Value) {
    let r = r.send().await.expect("send");
    let status = r.status().as_u16();
    (status, r.json().await.unwrap_or(Value::Null))
}

/// Poll `url` until `done(view)` (60 s at most).
async fn wait(client: &reqwest::Client, url: &str, done: impl Fn(&Value) -> bool) -> Value {
    common::poll_json(client, url, Duration::from_secs(60), done).await
}

async fn text(client: &reqwest::Client, url: String) -> String {
    let r = client.get(&url).send().await.expect("get");
    assert_eq!(r.status(), 200, "{url}");
    r.text().await.expect("text")
}

/// Start a replay (`body`) and wait for it to finish: its id and view.
async fn replayed(client: &reqwest::Client, sessions: &str, body: &Value) -> (String, Value) {
    let (status, v) = send(client.post(sessions).json(body)).await;
    assert_eq!(status, 201, "{v}");
    let replay = v["id"].as_str().expect("id").to_string();
    let done = wait(client, &format!("{sessions}/{replay}"), |v| {
        v["status"] == "finished"
    })
    .await;
    (replay, done)
}

/// `(step, hash)` of each line of a `hashes.csv`.
fn frames(csv: &str) -> Vec<(u64, String)> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().expect("step"), f[2].to_string())
        })
        .collect()
}

/// A realtime session of [`spec`] at 30 fps; its id.
async fn start_live(client: &reqwest::Client, sessions: &str) -> String {
    let (status, v) = send(
        client
            .post(sessions)
            .json(&json!({ "spec": spec(), "fps": 30 })),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    v["id"].as_str().expect("id").to_string()
}

/// Drive a realtime session through every kind of control; its id.
async fn drive(client: &reqwest::Client, base: &str) -> String {
    let sessions = format!("{base}/api/v1/sessions");
    let id = start_live(client, &sessions).await;
    let at = |op: &str| format!("{sessions}/{id}/{op}");
    let pause = Duration::from_millis(250);
    let ops: Vec<reqwest::RequestBuilder> = vec![
        client
            .put(at("wind"))
            .json(&json!({ "velocity": [2.0, 0.0, 1.0] })),
        client.post(at("pins")).json(&json!({ "i": 10, "j": 40 })),
        client
            .post(at("drag"))
            .json(&json!({ "i": 32, "j": 63, "target": [0.6, -0.5, 0.4] })),
        client.post(at("pause")).json(&json!({})),
        client.post(at("resume")).json(&json!({})),
        client
            .put(at("wind"))
            .json(&json!({ "gusts": false, "viscosity": 0.05 })),
        client.delete(at("drag/32/63")),
        client.delete(at("pins/10/40")),
    ];
    let mut steps = Vec::new();
    for op in ops {
        tokio::time::sleep(pause).await;
        let (status, ack) = send(op.header("content-type", "application/json")).await;
        assert_eq!(status, 200, "{ack}");
        steps.push(ack["step"].as_u64().expect("step"));
    }
    tokio::time::sleep(pause).await;
    assert!(
        steps.windows(2).all(|w| w[0] <= w[1]),
        "acks in order: {steps:?}"
    );
    assert!(steps[0] > 0, "controls inside the run: {steps:?}");
    // Enough frames to compare, however slowly a loaded machine keeps up
    // with realtime: a frame every 1 / 30 s of simulated time, 33 or 34
    // steps at dt = 1 ms, so 40 frames by step 1400.
    let last = steps.last().copied().unwrap_or(0);
    wait(client, &format!("{sessions}/{id}"), |v| {
        v["step"]
            .as_u64()
            .is_some_and(|s| s >= (last + 100).max(1400))
    })
    .await;
    id
}

/// A server that has run [`drive`]'s session to its end.
struct Driven {
    data: tempfile::TempDir,
    _child: common::Guard,
    client: reqwest::Client,
    base: String,
    sessions: String,
    id: String,
}

/// Checkpoints every 300 steps (about 0.3 s of a realtime session).
const CHECKPOINTS: [&str; 4] = [
    "--checkpoint-every-steps",
    "300",
    "--checkpoints-kept",
    "20",
];

async fn driven() -> Driven {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &CHECKPOINTS);
    let client = reqwest::Client::new();
    let id = drive(&client, &base).await;
    let sessions = format!("{base}/api/v1/sessions");
    let (status, _) = send(client.delete(format!("{sessions}/{id}"))).await;
    assert_eq!(status, 200);
    Driven {
        data,
        _child: common::Guard(child),
        client,
        base,
        sessions,
        id,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replay_gives_every_frame_again_on_one_and_two_threads() {
    let Driven {
        data,
        _child,
        client,
        base,
        sessions,
        id,
    } = driven().await;
    let original = text(&client, format!("{base}/api/v1/runs/{id}/files/hashes.csv")).await;
    let controls = text(
        &client,
        format!("{base}/api/v1/runs/{id}/files/controls.jsonl"),
    )
    .await;
    assert_eq!(
        controls.lines().count(),
        8,
        "every control is logged: {controls}"
    );
    let original = frames(&original);
    assert!(original.len() > 30, "{} frames", original.len());

    for threads in [1, 2] {
        let body = json!({ "replay": id, "mode": "batch", "threads": threads });
        let (replay, done) = replayed(&client, &sessions, &body).await;
        assert_eq!(done["replay_of"], id.as_str(), "{done}");
        let check = &done["replay"];
        assert_eq!(check["expected"], original.len(), "{done}");
        assert_eq!(check["checked"], original.len(), "{done}");
        assert_eq!(check["mismatched"], 0, "{threads} threads: {done}");
        let again = text(&client, format!("{sessions}/{replay}/files/hashes.csv")).await;
        assert_eq!(
            frames(&again),
            original,
            "{threads} threads: the same frames, bit for bit"
        );
        let (status, _) = send(client.delete(format!("{sessions}/{replay}"))).await;
        assert_eq!(status, 200);
    }

    // The check can fail: a log whose wind was changed replays otherwise.
    let log = data
        .path()
        .join("sessions")
        .join(&id)
        .join("controls.jsonl");
    let tampered =
        std::fs::read_to_string(&log)
            .expect("log")
            .replacen("[2.0,0.0,1.0]", "[2.5,0.0,1.0]", 1);
    assert!(tampered.contains("[2.5,0.0,1.0]"), "{tampered}");
    std::fs::write(&log, tampered).expect("write");
    let (_, done) = replayed(
        &client,
        &sessions,
        &json!({ "replay": id, "mode": "batch" }),
    )
    .await;
    assert!(
        done["replay"]["mismatched"].as_u64().expect("mismatched") > 0,
        "{done}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fork_starts_from_the_frame_and_goes_its_own_way() {
    let Driven {
        data,
        _child,
        client,
        base,
        sessions,
        id,
    } = driven().await;
    let before =
        std::fs::read(data.path().join("sessions").join(&id).join("hashes.csv")).expect("read");
    let original = frames(&String::from_utf8(before.clone()).expect("utf-8"));
    // A frame after the drag and the pause.
    let (at_step, at_hash) = original[original.len() * 2 / 3].clone();

    let (status, v) = send(
        client
            .post(format!("{sessions}/{id}/fork"))
            .json(&json!({ "at_step": at_step + 1 })),
    )
    .await;
    assert_eq!(status, 422, "no frame at that step: {v}");
    assert_eq!(v["error"]["field"], "at_step", "{v}");

    let (status, v) = send(
        client
            .post(format!("{sessions}/{id}/fork"))
            .json(&json!({ "at_step": at_step, "threads": 2 })),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["fork_of"]["id"], id.as_str(), "{v}");
    let from = v["fork_of"]["from_step"].as_u64().expect("from_step");
    assert!(
        from > 0 && from <= at_step && at_step - from < 1000,
        "caught up from a checkpoint shortly before step {at_step}: {v}"
    );
    let fork = v["id"].as_str().expect("id").to_string();
    let first = wait(&client, &format!("{sessions}/{fork}"), |v| {
        v["replay"]["checked"] == 1
    })
    .await;
    assert_eq!(
        first["replay"]["mismatched"], 0,
        "the fork's first frame: {first}"
    );
    // A different control from there.
    let (status, ack) = send(
        client
            .put(format!("{sessions}/{fork}/wind"))
            .json(&json!({ "velocity": [-3.0, 0.0, 0.0] })),
    )
    .await;
    assert_eq!(status, 200, "{ack}");
    tokio::time::sleep(Duration::from_millis(600)).await;
    send(client.delete(format!("{sessions}/{fork}"))).await;
    let forked = frames(
        &text(
            &client,
            format!("{base}/api/v1/runs/{fork}/files/hashes.csv"),
        )
        .await,
    );
    assert_eq!(
        forked[0],
        (at_step, at_hash),
        "the fork's first frame is the original's"
    );
    let later: Vec<&(u64, String)> = forked
        .iter()
        .filter(|(s, _)| *s > ack["step"].as_u64().expect("step"))
        .collect();
    assert!(!later.is_empty(), "{forked:?}");
    for (step, hash) in later {
        if let Some((_, h)) = original.iter().find(|(s, _)| s == step) {
            assert_ne!(h, hash, "step {step}: the fork's own wind changed it");
        }
    }
    let after =
        std::fs::read(data.path().join("sessions").join(&id).join("hashes.csv")).expect("read");
    assert_eq!(before, after, "the original is untouched");

    // The fork replays from the state it started at, frame for frame.
    let body = json!({ "replay": fork, "mode": "batch" });
    let (_, done) = replayed(&client, &sessions, &body).await;
    assert_eq!(done["replay"]["checked"], forked.len(), "{done}");
    assert_eq!(done["replay"]["mismatched"], 0, "{done}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_killed_session_is_restored_from_its_last_checkpoint_to_the_bit() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &CHECKPOINTS);
    let mut child = common::Guard(child);
    let client = reqwest::Client::new();
    let sessions = format!("{base}/api/v1/sessions");
    let id = start_live(&client, &sessions).await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    let (status, _) = send(
        client
            .post(format!("{sessions}/{id}/drag"))
            .json(&json!({ "i": 32, "j": 63, "target": [0.6, -0.5, 0.4] })),
    )
    .await;
    assert_eq!(status, 200);
    // A batch session that ends before its first checkpoint.
    let mut short = spec();
    short["run"]["duration"] = json!(0.05);
    let (status, v) = send(
        client
            .post(&sessions)
            .json(&json!({ "spec": short, "mode": "batch" })),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    let finished = v["id"].as_str().expect("id").to_string();
    wait(&client, &format!("{sessions}/{finished}"), |v| {
        v["status"] == "finished"
    })
    .await;
    tokio::time::sleep(Duration::from_millis(1200)).await;
    child.0.kill().expect("SIGKILL");
    child.0.wait().expect("wait");

    let (child, base) = common::spawn_server_with(data.path(), &CHECKPOINTS);
    let _child = common::Guard(child);
    let sessions = format!("{base}/api/v1/sessions");
    let (status, run) = send(client.get(format!("{base}/api/v1/runs/{id}"))).await;
    assert_eq!(status, 200, "{run}");
    assert_eq!(run["status"], "interrupted", "{run}");
    let why = run["error"].as_str().expect("error");
    assert!(why.contains("last checkpoint is at step"), "{why}");

    let (status, v) = send(
        client
            .post(format!("{sessions}/{id}/restore"))
            .json(&json!({})),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    let step = v["restore_of"]["step"].as_u64().expect("step");
    assert_eq!(v["restore_of"]["id"], id.as_str(), "{v}");
    assert!(why.contains(&format!("step {step} ")), "{why} / {v}");
    assert!(step >= 300, "a periodic checkpoint, into the run: {v}");
    let restored = v["id"].as_str().expect("id").to_string();
    assert_ne!(restored, id);
    wait(&client, &format!("{sessions}/{restored}"), |v| {
        v["step"].as_u64().is_some_and(|s| s > step)
    })
    .await;
    send(client.delete(format!("{sessions}/{restored}"))).await;
    let original =
        frames(&text(&client, format!("{base}/api/v1/runs/{id}/files/hashes.csv")).await);
    let again = frames(
        &text(
            &client,
            format!("{base}/api/v1/runs/{restored}/files/hashes.csv"),
        )
        .await,
    );
    let at = original
        .iter()
        .find(|(s, _)| *s == step)
        .expect("the checkpoint is at one of the original's frames");
    assert_eq!(
        &again[0], at,
        "the restored first frame is the original's, bit for bit"
    );

    let (status, v) = send(
        client
            .post(format!("{sessions}/{finished}/restore"))
            .json(&json!({})),
    )
    .await;
    assert_eq!(status, 409, "{v}");
    assert_eq!(v["error"]["code"], "no_checkpoint", "{v}");
    let (status, v) = send(
        client
            .post(format!("{sessions}/nosuch/restore"))
            .json(&json!({})),
    )
    .await;
    assert_eq!(status, 404, "{v}");
}
