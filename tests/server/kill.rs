//! SIGKILL at random moments while sessions record, 20 times over one
//! data directory: after each restart the store opens, nothing is left
//! `running`, every row's files are there and whole (extended XYZ frames
//! complete, CSV rows complete, JSON that parses), every checkpoint left
//! (they are written every 50 steps) is whole, passes its checksum and
//! restores into its session's spec, no half-written one is left, and every
//! folder has its row.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

use serde_json::{Value, json};

use crate::common;

fn spec() -> Value {
    json!({
        "version": 1,
        "grid": { "nx": 24, "ny": 20, "spacing": 0.05, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 0.5,
        "pins": { "preset": "top_edge" },
        "integrator": { "method": "beeman", "dt": 1e-3 },
        "run": { "duration": 20.0, "record_interval": 0.002 }
    })
}

/// Whether `text` is whole extended-XYZ frames of `n` particles.
fn whole_xyz(text: &str, n: usize) -> Result<usize, String> {
    if !text.is_empty() && !text.ends_with('\n') {
        return Err("the last line is cut".into());
    }
    let lines: Vec<&str> = text.lines().collect();
    if !lines.len().is_multiple_of(n + 2) {
        return Err(format!(
            "{} lines is not whole frames of {}",
            lines.len(),
            n + 2
        ));
    }
    for (k, frame) in lines.chunks(n + 2).enumerate() {
        if frame[0].trim() != n.to_string() || !frame[1].contains("Properties=") {
            return Err(format!(
                "frame {k} does not start with its count and comment"
            ));
        }
    }
    Ok(lines.len() / (n + 2))
}

fn whole_lines(text: &str, what: &str) -> Result<(), String> {
    if text.is_empty() || text.ends_with('\n') {
        Ok(())
    } else {
        Err(format!("{what}: the last line is cut"))
    }
}

/// Every check of one restart; the runs seen.
async fn check(
    client: &reqwest::Client,
    base: &str,
    data: &Path,
    checkpoints: &mut usize,
) -> usize {
    let list = common::get_json(client, format!("{base}/api/v1/runs?limit=500")).await;
    let runs = list["runs"].as_array().expect("runs");
    let mut ids = BTreeSet::new();
    for run in runs {
        let id = run["id"].as_str().expect("id");
        ids.insert(id.to_string());
        assert_ne!(
            run["status"], "running",
            "left running after a restart: {run}"
        );
        let files = run["files"].as_object().expect("files");
        assert!(files.contains_key("session.json"), "{run}");
        for (name, url) in files {
            let r = client
                .get(format!("{base}{}", url.as_str().expect("url")))
                .send()
                .await
                .expect("get");
            assert_eq!(r.status(), 200, "{id}/{name}");
            let text = r.text().await.expect("text");
            let whole = match name.as_str() {
                "trajectory.xyz" => whole_xyz(&text, 24 * 20).map(|_| ()),
                "series.csv" => whole_lines(&text, name).and_then(|()| {
                    let mut rows = text.lines();
                    let width = rows.next().map_or(0, |h| h.split(',').count());
                    match rows.find(|r| r.split(',').count() != width) {
                        Some(r) => Err(format!("a row of another width: {r}")),
                        None => Ok(()),
                    }
                }),
                "summary.json" | "session.json" => serde_json::from_str::<Value>(&text)
                    .map(|_| ())
                    .map_err(|e| e.to_string()),
                "controls.jsonl" => whole_lines(&text, name).and_then(|()| {
                    text.lines()
                        .try_for_each(|l| serde_json::from_str::<Value>(l).map(|_| ()))
                        .map_err(|e| e.to_string())
                }),
                "hashes.csv" => whole_lines(&text, name),
                other => Err(format!("a file no session writes: {other}")),
            };
            if let Err(e) = whole {
                panic!("{id}/{name} is not whole: {e}");
            }
        }
    }
    // Every folder has its row.
    let folders: BTreeSet<String> = std::fs::read_dir(data.join("sessions"))
        .map(|d| {
            d.map(|e| e.expect("entry").file_name().into_string().expect("utf-8"))
                .collect()
        })
        .unwrap_or_default();
    let orphans: Vec<&String> = folders.difference(&ids).collect();
    assert!(orphans.is_empty(), "folders without a row: {orphans:?}");
    let spec: telar::cloth::ClothSpec = serde_json::from_value(spec()).expect("spec");
    let params = telar::cloth::Params::from_spec(&spec).expect("valid");
    for id in &folders {
        let dir = data.join("sessions").join(id).join("checkpoints");
        for e in std::fs::read_dir(&dir).into_iter().flatten() {
            let path = e.expect("entry").path();
            let name = path
                .file_name()
                .expect("name")
                .to_string_lossy()
                .into_owned();
            assert!(
                name.ends_with(".ckpt") && !name.starts_with('.'),
                "{id}: a half-written checkpoint left: {name}"
            );
            let (_, body) = telar::session::checkpoints::load(&path, &spec)
                .unwrap_or_else(|e| panic!("{id}/{name}: {e}"));
            telar::cloth::Simulation::restore(params.clone(), 1, &body)
                .unwrap_or_else(|e| panic!("{id}/{name}: {e}"));
            *checkpoints += 1;
        }
    }
    runs.len()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigkill_at_random_moments_leaves_the_catalogue_and_files_agreeing() {
    let data = tempfile::tempdir().expect("tempdir");
    let client = reqwest::Client::new();
    let mut seen = 0;
    let mut checkpoints = 0;
    let args = ["--checkpoint-every-steps", "50"];
    // A fixed sequence of waits from 30 to 400 ms, so a failure repeats.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for round in 0..20 {
        let (child, base) = common::spawn_server_with(data.path(), &args);
        let mut child = common::Guard(child);
        let now = check(&client, &base, data.path(), &mut checkpoints).await;
        assert_eq!(
            now, seen,
            "round {round}: every run of the rounds before is listed"
        );
        let sessions = format!("{base}/api/v1/sessions");
        for body in [
            json!({ "spec": spec(), "mode": "batch", "record": true }),
            json!({ "spec": spec(), "record": true, "fps": 120 }),
        ] {
            let r = client
                .post(&sessions)
                .json(&body)
                .send()
                .await
                .expect("post");
            assert_eq!(r.status(), 201, "{:?}", r.text().await);
        }
        seen += 2;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        tokio::time::sleep(Duration::from_millis(30 + x % 370)).await;
        child.0.kill().expect("SIGKILL");
        child.0.wait().expect("wait");
    }
    let (child, base) = common::spawn_server_with(data.path(), &args);
    let _child = common::Guard(child);
    assert_eq!(
        check(&client, &base, data.path(), &mut checkpoints).await,
        seen
    );
    assert!(
        checkpoints > 20,
        "checkpoints were written: {checkpoints} checked"
    );
}
