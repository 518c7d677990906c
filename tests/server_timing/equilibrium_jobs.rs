//! `POST /api/v1/equilibrium` as a bounded job on a real `telar serve`: a
//! client that leaves frees its core within 1 s (from the process's CPU
//! time), `--max-equilibrium-solves` refuses one more with 429, and
//! `--equilibrium-timeout` answers with the shape so far.

use crate::common;

use std::time::{Duration, Instant};

use serde_json::Value;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_leaves_a_long_solve_frees_its_core_within_a_second() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &[]);
    let child = common::Guard(child);
    let pid = child.0.id();
    let client = reqwest::Client::new();
    let url = format!("{base}/api/v1/equilibrium");
    let leaving = tokio::spawn({
        let client = client.clone();
        async move {
            client
                .post(url)
                .json(&common::long_solve())
                .timeout(Duration::from_secs(2))
                .send()
                .await
        }
    });
    common::wait_for_metric(&client, &base, "telar_equilibrium_solves", 1).await;
    let busy = common::cpu_load(pid, Duration::from_millis(600));
    assert!(busy > 0.2, "the solve is working: {busy} cores");
    let answer = leaving.await.expect("join");
    let left = Instant::now();
    assert!(
        answer.as_ref().is_err_and(|e| e.is_timeout()),
        "the client gave up: {answer:?}"
    );
    common::wait_for_metric(&client, &base, "telar_equilibrium_solves", 0).await;
    let freed = left.elapsed();
    assert!(
        freed < Duration::from_secs(1),
        "its place freed in {freed:?}"
    );
    let idle = common::cpu_load(pid, Duration::from_millis(600));
    assert!(
        idle < 0.2,
        "no core busy after the client left: {idle} cores"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn solves_past_the_limit_get_429_and_a_solve_past_its_time_answers_the_shape_so_far() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(
        data.path(),
        &[
            "--max-equilibrium-solves",
            "1",
            "--equilibrium-timeout",
            "1",
        ],
    );
    let _child = common::Guard(child);
    let client = reqwest::Client::new();
    let url = format!("{base}/api/v1/equilibrium");
    let first = tokio::spawn({
        let (client, url) = (client.clone(), url.clone());
        async move {
            let t = Instant::now();
            let r = client
                .post(url)
                .json(&common::long_solve())
                .send()
                .await
                .expect("post");
            let status = r.status().as_u16();
            (status, r.json::<Value>().await.expect("json"), t.elapsed())
        }
    });
    common::wait_for_metric(&client, &base, "telar_equilibrium_solves", 1).await;
    let r = client
        .post(&url)
        .json(&common::long_solve())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status().as_u16(), 429);
    let v: Value = r.json().await.expect("json");
    assert_eq!(v["error"]["code"], "limit_reached", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("--max-equilibrium-solves")),
        "{v}"
    );

    let (status, v, took) = first.await.expect("join");
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["stopped"], "time_limit", "{}", v["stopped"]);
    assert_eq!(v["converged"], false);
    assert_eq!(v["cancelled"], true);
    assert!(v["iterations"].as_u64().expect("iterations") >= 1);
    assert_eq!(
        v["xyz"].as_str().expect("xyz").lines().count(),
        64 * 64 + 2,
        "the shape so far, whole"
    );
    assert!(
        took >= Duration::from_secs(1) && took < Duration::from_secs(3),
        "answered at the time limit: {took:?}"
    );
    // The place is free again.
    common::wait_for_metric(&client, &base, "telar_equilibrium_solves", 0).await;
}
