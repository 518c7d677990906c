//! Runs outlive the process, against a real `telar serve` on SQLite and on
//! PostgreSQL: a recorded batch run, a realtime run with control
//! operations and a study, then a restart on the same data directory. All
//! three are listed with their files byte-identical; a new run gets a new
//! id and touches none of the old files. A study killed part-way resumes
//! at the next start with the runs it had finished, and ends with the
//! files of a study never interrupted.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use serde_json::{Value, json};

use crate::common;
use crate::common::postgres::Postgres;

fn batch_spec() -> Value {
    json!({
        "version": 1,
        "grid": { "nx": 6, "ny": 5, "spacing": 0.1, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 0.5,
        "pins": { "preset": "top_edge" },
        "integrator": { "method": "beeman", "dt": 1e-3 },
        "run": { "duration": 0.2, "record_interval": 0.05 }
    })
}

/// A two-run study of a small cloth.
fn small_study() -> Value {
    let mut base = batch_spec();
    base["run"]["duration"] = json!(0.1);
    json!({
        "version": 1,
        "name": "tiny",
        "base": base,
        "vary": [{ "parameter": "damping", "values": [0.2, 0.8] }]
    })
}

async fn post(client: &reqwest::Client, url: String, body: Value) -> Value {
    let r = client.post(&url).json(&body).send().await.expect("post");
    let status = r.status();
    let v: Value = r.json().await.expect("json");
    assert!(status.is_success(), "POST {url}: {status} {v}");
    v
}

/// Poll `url` until its `status` is `want` (20 s at most).
async fn wait_status(client: &reqwest::Client, url: &str, want: &str) -> Value {
    common::poll_json(client, url, Duration::from_secs(20), |v| {
        v["status"] == want
    })
    .await
}

/// Every run's files, downloaded through `/api/v1/runs`.
async fn downloads(client: &reqwest::Client, base: &str) -> BTreeMap<String, Vec<u8>> {
    let list = common::get_json(client, format!("{base}/api/v1/runs")).await;
    let mut out = BTreeMap::new();
    for run in list["runs"].as_array().expect("runs") {
        for (name, url) in run["files"].as_object().expect("files") {
            let r = client
                .get(format!("{base}{}", url.as_str().expect("url")))
                .send()
                .await
                .expect("get");
            assert_eq!(r.status(), 200, "{url}");
            let id = run["id"].as_str().expect("id");
            out.insert(
                format!("{id}/{name}"),
                r.bytes().await.expect("bytes").to_vec(),
            );
        }
    }
    out
}

/// Every file under `dir/sessions` and `dir/studies`, by path.
fn files_on_disk(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut todo = vec![dir.join("sessions"), dir.join("studies")];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.expect("a directory entry").path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let rel = p
                    .strip_prefix(dir)
                    .expect("under dir")
                    .display()
                    .to_string();
                out.insert(rel, std::fs::read(&p).expect("read"));
            }
        }
    }
    out
}

fn listed(list: &Value) -> BTreeMap<String, String> {
    list["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| {
            (
                r["id"].as_str().expect("id").to_string(),
                r["status"].as_str().expect("status").to_string(),
            )
        })
        .collect()
}

/// `embedded`: whether the catalogue is the data directory's SQLite file.
async fn restart_keeps_every_run(args: &[&str], embedded: bool) {
    let data = tempfile::tempdir().expect("tempdir");
    let client = reqwest::Client::new();
    let (child, base) = common::spawn_server_with(data.path(), args);
    let mut child = common::Guard(child);

    let sessions = format!("{base}/api/v1/sessions");
    let batch = post(
        &client,
        sessions.clone(),
        json!({ "spec": batch_spec(), "mode": "batch", "record": true }),
    )
    .await;
    let batch_id = batch["id"].as_str().expect("id").to_string();
    let live = post(
        &client,
        sessions.clone(),
        json!({ "spec": batch_spec(), "speed": 0.5, "record": true }),
    )
    .await;
    let live_id = live["id"].as_str().expect("id").to_string();
    let control = |op: &str| format!("{sessions}/{live_id}/{op}");
    post(&client, control("pause"), json!({})).await;
    let paused = common::get_json(&client, format!("{base}/api/v1/runs/{live_id}")).await;
    assert_eq!(
        paused["status"], "paused",
        "a live session's status now: {paused}"
    );
    post(&client, control("resume"), json!({})).await;
    let r = client
        .put(control("wind"))
        .json(&json!({ "velocity": [1.0, 0.0, 0.5] }))
        .send()
        .await
        .expect("wind");
    assert_eq!(r.status(), 200);
    post(
        &client,
        control("drag"),
        json!({ "i": 2, "j": 0, "target": [0.2, 0.1, 0.3] }),
    )
    .await;
    let study = post(
        &client,
        format!("{base}/api/v1/studies"),
        json!({ "spec": small_study() }),
    )
    .await;
    let study_id = study["id"].as_str().expect("id").to_string();

    wait_status(&client, &format!("{sessions}/{batch_id}"), "finished").await;
    wait_status(
        &client,
        &format!("{base}/api/v1/studies/{study_id}"),
        "done",
    )
    .await;
    // The catalogue has the batch run's end once its worker has written it.
    wait_status(
        &client,
        &format!("{base}/api/v1/runs/{batch_id}"),
        "finished",
    )
    .await;

    let before = common::get_json(&client, format!("{base}/api/v1/runs")).await;
    let before_ids = listed(&before);
    assert_eq!(
        before_ids.keys().cloned().collect::<Vec<_>>(),
        {
            let mut v = vec![batch_id.clone(), live_id.clone(), study_id.clone()];
            v.sort();
            v
        },
        "{before}"
    );
    let got_before = downloads(&client, &base).await;
    assert!(
        got_before.contains_key(&format!("{batch_id}/trajectory.xyz")),
        "{got_before:?}"
    );
    assert!(
        got_before.contains_key(&format!("{study_id}/report.md")),
        "{:?}",
        got_before.keys()
    );

    common::sigterm_exits_zero_within(&mut child.0, Duration::from_secs(5));
    let disk = files_on_disk(data.path());

    let (child, base) = common::spawn_server_with(data.path(), args);
    let _child = common::Guard(child);
    let after = common::get_json(&client, format!("{base}/api/v1/runs")).await;
    let after_ids = listed(&after);
    assert_eq!(after_ids.len(), 3, "{after}");
    assert_eq!(after_ids[&batch_id], "finished");
    assert_eq!(after_ids[&study_id], "done");
    assert_eq!(
        after_ids[&live_id], "stopped",
        "ended by the shutdown: {after}"
    );
    let got_after = downloads(&client, &base).await;
    for (k, v) in &got_before {
        assert!(
            got_after.get(k) == Some(v),
            "{k} changed across the restart"
        );
    }
    // The realtime run's files are listed once it has ended: its log, with
    // the four controls, and its recording.
    let controls =
        String::from_utf8(got_after[&format!("{live_id}/controls.jsonl")].clone()).expect("utf-8");
    let ops: Vec<&str> = controls
        .lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("a JSON line");
            match v["control"]["op"].as_str() {
                Some("pause") => "pause",
                Some("resume") => "resume",
                Some("wind") => "wind",
                Some("drag") => "drag",
                other => panic!("unexpected control {other:?}"),
            }
        })
        .collect();
    assert_eq!(ops, ["pause", "resume", "wind", "drag"], "{controls}");
    let xyz = &got_after[&format!("{live_id}/trajectory.xyz")];
    assert!(
        xyz.starts_with(b"30\n"),
        "a realtime recording of 30 particles"
    );
    for name in ["hashes.csv", "session.json", "series.csv", "summary.json"] {
        assert!(
            got_after.contains_key(&format!("{live_id}/{name}")),
            "{name}"
        );
    }
    let one = common::get_json(&client, format!("{base}/api/v1/runs/{batch_id}")).await;
    assert_eq!(one["spec"]["grid"]["nx"], 6, "{one}");
    assert_eq!(one["observables"]["step"], 200, "{one}");

    // New runs get new ids and leave the old files alone.
    let sessions = format!("{base}/api/v1/sessions");
    let fresh = post(
        &client,
        sessions.clone(),
        json!({ "spec": batch_spec(), "mode": "batch", "record": true }),
    )
    .await;
    let fresh_id = fresh["id"].as_str().expect("id").to_string();
    let fresh_study = post(
        &client,
        format!("{base}/api/v1/studies"),
        json!({ "spec": small_study() }),
    )
    .await;
    let fresh_study_id = fresh_study["id"].as_str().expect("id").to_string();
    for old in [&batch_id, &live_id, &study_id] {
        assert_ne!(&fresh_id, old);
        assert_ne!(&fresh_study_id, old);
    }
    wait_status(&client, &format!("{sessions}/{fresh_id}"), "finished").await;
    wait_status(
        &client,
        &format!("{base}/api/v1/studies/{fresh_study_id}"),
        "done",
    )
    .await;
    let now = files_on_disk(data.path());
    for (k, v) in &disk {
        assert!(now.get(k) == Some(v), "{k} was touched by a new run");
    }
    assert!(
        now.len() > disk.len(),
        "the new runs wrote files of their own"
    );
    assert_eq!(
        data.path().join("telar.db").exists(),
        embedded,
        "the catalogue is where --database says"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn runs_outlive_a_restart_on_sqlite() {
    restart_keeps_every_run(&[], true).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn runs_outlive_a_restart_on_postgres() {
    let pg = Postgres::start();
    let url = pg.new_database("restart");
    restart_keeps_every_run(&["--database", &url], false).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keep_runs_removes_the_oldest_ended_runs_with_their_files() {
    let data = tempfile::tempdir().expect("tempdir");
    let client = reqwest::Client::new();
    let (child, base) = common::spawn_server_with(data.path(), &[]);
    let mut child = common::Guard(child);
    let sessions = format!("{base}/api/v1/sessions");
    let mut ids = Vec::new();
    for _ in 0..4 {
        let v = post(
            &client,
            sessions.clone(),
            json!({ "spec": batch_spec(), "mode": "batch", "record": true }),
        )
        .await;
        let id = v["id"].as_str().expect("id").to_string();
        wait_status(&client, &format!("{base}/api/v1/runs/{id}"), "finished").await;
        ids.push(id);
    }
    common::sigterm_exits_zero_within(&mut child.0, Duration::from_secs(5));

    let (child, base) = common::spawn_server_with(data.path(), &["--keep-runs", "2"]);
    let _child = common::Guard(child);
    let list = common::get_json(&client, format!("{base}/api/v1/runs")).await;
    let kept: Vec<&str> = list["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| r["id"].as_str().expect("id"))
        .collect();
    assert_eq!(
        kept,
        [ids[3].as_str(), ids[2].as_str()],
        "the two newest: {list}"
    );
    for (k, id) in ids.iter().enumerate() {
        let folder = data.path().join("sessions").join(id);
        assert_eq!(folder.exists(), k >= 2, "{id}'s folder");
    }
}

/// The files of a done study, with `runs.csv`'s wall-time column cut.
fn study_results(dir: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).expect("study folder").flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.ends_with(".csv")) {
            continue;
        }
        let text = std::fs::read_to_string(e.path()).expect("read");
        let text = if name == "runs.csv" {
            let wall = text
                .lines()
                .next()
                .and_then(|h| h.split(',').position(|c| c == "wall_time"))
                .expect("a wall_time column");
            text.lines()
                .map(|l| {
                    let mut f: Vec<&str> = l.split(',').collect();
                    f.remove(wall);
                    f.join(",")
                })
                .collect::<Vec<_>>()
                .join("\n")
        } else {
            text
        };
        out.insert(name, text);
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_interrupted_study_resumes_its_remaining_runs() {
    let mut base_spec = batch_spec();
    base_spec["grid"] = json!({ "nx": 32, "ny": 32, "spacing": 0.05, "orientation": "vertical" });
    base_spec["run"]["duration"] = json!(4.0);
    let study = json!({
        "version": 1,
        "name": "resumed",
        "base": base_spec,
        "vary": [{ "parameter": "damping", "values": [0.1, 0.2, 0.4, 0.8, 1.6, 3.2] }]
    });
    let args = ["--study-threads", "1"];
    let client = reqwest::Client::new();

    // Uninterrupted, for comparison.
    let whole = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(whole.path(), &args);
    let _whole_child = common::Guard(child);
    let v = post(
        &client,
        format!("{base}/api/v1/studies"),
        json!({ "spec": study }),
    )
    .await;
    let whole_id = v["id"].as_str().expect("id").to_string();
    common::poll_json(
        &client,
        &format!("{base}/api/v1/studies/{whole_id}"),
        Duration::from_secs(120),
        |v| v["status"] == "done",
    )
    .await;

    // Killed after some of its runs, then resumed by a restart.
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &args);
    let mut child = common::Guard(child);
    let v = post(
        &client,
        format!("{base}/api/v1/studies"),
        json!({ "spec": study }),
    )
    .await;
    let id = v["id"].as_str().expect("id").to_string();
    let seen = common::poll_json(
        &client,
        &format!("{base}/api/v1/studies/{id}"),
        Duration::from_secs(120),
        |v| v["progress"]["runs_done"].as_u64().is_some_and(|n| n >= 2),
    )
    .await;
    child.0.kill().expect("SIGKILL");
    child.0.wait().expect("wait");
    let done_before = seen["progress"]["runs_done"].as_u64().expect("runs_done");
    assert!(done_before < 6, "killed with runs left: {seen}");
    let kept = std::fs::read_to_string(data.path().join("studies").join(&id).join("runs.jsonl"))
        .expect("runs.jsonl");
    let kept = kept.lines().count();
    assert!((2..6).contains(&kept), "{kept} runs kept");

    let (child, base) = common::spawn_server_with(data.path(), &args);
    let mut child = common::Guard(child);
    let v = common::get_json(&client, format!("{base}/api/v1/studies/{id}")).await;
    assert_eq!(v["status"], "running", "resumed under its own id: {v}");
    let done = common::poll_json(
        &client,
        &format!("{base}/api/v1/studies/{id}"),
        Duration::from_secs(120),
        |v| v["status"] == "done",
    )
    .await;
    assert_eq!(done["progress"]["runs_done"], 6, "{done}");
    let row = common::get_json(&client, format!("{base}/api/v1/runs/{id}")).await;
    assert_eq!(row["status"], "done", "{row}");
    let runs = std::fs::read_to_string(data.path().join("studies").join(&id).join("runs.jsonl"))
        .expect("runs.jsonl");
    assert_eq!(
        runs.lines().count(),
        6,
        "each run once: the kept ones were not run again"
    );
    let (resumed, never) = (
        study_results(&data.path().join("studies").join(&id)),
        study_results(&whole.path().join("studies").join(&whole_id)),
    );
    assert_eq!(
        resumed.keys().collect::<Vec<_>>(),
        never.keys().collect::<Vec<_>>()
    );
    for (name, text) in &resumed {
        let other = &never[name];
        let differ = text.lines().zip(other.lines()).find(|(a, b)| a != b);
        assert!(
            differ.is_none() && text.lines().count() == other.lines().count(),
            "{name}: the same as a study never interrupted; first difference {differ:?}"
        );
    }

    // A graceful shutdown leaves a running study interrupted, not
    // cancelled, and the next start resumes it too.
    let v = post(
        &client,
        format!("{base}/api/v1/studies"),
        json!({ "spec": study }),
    )
    .await;
    let second = v["id"].as_str().expect("id").to_string();
    common::poll_json(
        &client,
        &format!("{base}/api/v1/studies/{second}"),
        Duration::from_secs(120),
        |v| v["progress"]["runs_done"].as_u64().is_some_and(|n| n >= 1),
    )
    .await;
    common::sigterm_exits_zero_within(&mut child.0, Duration::from_secs(5));
    let store = telar::store::Store::open(&telar::store::Database::Embedded, data.path())
        .expect("the catalogue");
    let row = store.get(&second).expect("get").expect("the row");
    assert_eq!(row.status, "interrupted", "{row:?}");
    drop(store);
    let (child, base) = common::spawn_server_with(data.path(), &args);
    let _child = common::Guard(child);
    let done = common::poll_json(
        &client,
        &format!("{base}/api/v1/studies/{second}"),
        Duration::from_secs(120),
        |v| v["status"] == "done",
    )
    .await;
    assert_eq!(done["progress"]["runs_done"], 6, "{done}");
}
