//! Studies placed on the cluster (`"placement": "cluster"`), without a
//! cluster: the server talks to a stand-in of the Kubernetes API's Job
//! routes (create, read, delete, as `kubectl proxy` serves them) on
//! 127.0.0.1:0. The Job it creates is checked against the recorded
//! expectation `tests/server/expected/cluster-job.json` (which the
//! container check also validates against Kubernetes' schemas); its pods
//! are played by running the Job's own container arguments as processes,
//! each with its `JOB_COMPLETION_INDEX`; the study then ends with the
//! files of `telar study` run locally. A Job that fails fails its study,
//! a DELETE deletes the Job, and placements this server cannot give are
//! refused with the field named.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Json;
use axum::extract::{Path as UrlPath, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde_json::{Value, json};
use telar::session::cluster_job::ClusterConfig;
use telar::session::study_jobs::StudyLimits;

/// What the stand-in API holds and saw.
#[derive(Default)]
struct Api {
    jobs: Mutex<BTreeMap<String, Value>>,
    created: Mutex<Vec<(String, Value)>>,
    deleted: Mutex<Vec<String>>,
}

type Shared = Arc<Api>;

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A Kubernetes `Status` answer.
fn status(code: StatusCode, reason: &str, message: String) -> Response {
    let body = json!({
        "kind": "Status", "apiVersion": "v1", "metadata": {},
        "status": "Failure", "message": message, "reason": reason, "code": code.as_u16()
    });
    (code, Json(body)).into_response()
}

async fn create(
    State(api): State<Shared>,
    UrlPath(ns): UrlPath<String>,
    Json(job): Json<Value>,
) -> Response {
    let name = job["metadata"]["name"].as_str().unwrap_or("").to_string();
    lock(&api.created).push((ns.clone(), job.clone()));
    let key = format!("{ns}/{name}");
    let mut jobs = lock(&api.jobs);
    if jobs.contains_key(&key) {
        return status(
            StatusCode::CONFLICT,
            "AlreadyExists",
            format!("jobs.batch \"{name}\" already exists"),
        );
    }
    jobs.insert(key, job.clone());
    (StatusCode::CREATED, Json(job)).into_response()
}

async fn read(
    State(api): State<Shared>,
    UrlPath((ns, name)): UrlPath<(String, String)>,
) -> Response {
    match lock(&api.jobs).get(&format!("{ns}/{name}")) {
        Some(job) => Json(job.clone()).into_response(),
        None => status(
            StatusCode::NOT_FOUND,
            "NotFound",
            format!("jobs.batch \"{name}\" not found"),
        ),
    }
}

async fn remove(
    State(api): State<Shared>,
    UrlPath((ns, name)): UrlPath<(String, String)>,
) -> Response {
    match lock(&api.jobs).remove(&format!("{ns}/{name}")) {
        Some(job) => {
            lock(&api.deleted).push(name);
            Json(job).into_response()
        }
        None => status(
            StatusCode::NOT_FOUND,
            "NotFound",
            format!("jobs.batch \"{name}\" not found"),
        ),
    }
}

/// The stand-in on 127.0.0.1:0: its URL and its state.
async fn stand_in() -> (String, Shared) {
    let api = Shared::default();
    let app = axum::Router::new()
        .route(
            "/apis/batch/v1/namespaces/{ns}/jobs",
            axum::routing::post(create),
        )
        .route(
            "/apis/batch/v1/namespaces/{ns}/jobs/{name}",
            get(read).delete(remove),
        )
        .with_state(Arc::clone(&api));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let url = format!("http://{}", listener.local_addr().expect("addr"));
    tokio::spawn(async move { axum::serve(listener, app).await });
    (url, api)
}

fn cluster(api: &str, volume: &Path) -> ClusterConfig {
    ClusterConfig {
        image: "registry.example/telar:0.1.0".into(),
        namespace: "studies".into(),
        studies_dir: volume.to_path_buf(),
        volume_claim: "telar-studies".into(),
        slices: 4,
        slice_threads: 1,
        slice_cpu: "1".into(),
        slice_memory: "512Mi".into(),
        deadline_seconds: 3600,
        api: Some(api.into()),
    }
}

async fn server(cluster: Option<ClusterConfig>) -> String {
    let s = common::serve_studies_in_process(StudyLimits {
        max_running: 1,
        threads: 2,
        cluster,
        ..StudyLimits::default()
    })
    .await;
    let base = format!("http://{}", s.addr);
    // The server lives as long as the test binary (its folder too).
    std::mem::forget(s);
    base
}

/// 8 runs (2 x 2 points, 2 repetitions) of a 10 x 10 cloth for 0.4 s.
fn sweep() -> Value {
    common::study_files::sweep(10, 0.4, 2, 7)
}

async fn post(client: &reqwest::Client, base: &str, body: Value) -> (u16, Value) {
    common::post_json(client, format!("{base}/api/v1/studies"), &body).await
}

/// Start the sweep on the cluster: its id and its Job's name, once the
/// stand-in has the Job.
async fn on_cluster(client: &reqwest::Client, base: &str, api: &Api) -> (String, String) {
    let (code, v) = post(
        client,
        base,
        json!({ "spec": sweep(), "placement": "cluster" }),
    )
    .await;
    assert_eq!(code, 201, "{v}");
    let id = v["id"].as_str().expect("an id").to_string();
    let name = format!("telar-study-{id}");
    job_sent(api, &name).await;
    (id, name)
}

/// The Job the stand-in was sent for `name`, waited for.
async fn job_sent(api: &Api, name: &str) -> Value {
    for _ in 0..400 {
        if let Some((_, job)) = lock(&api.created)
            .iter()
            .find(|(_, j)| j["metadata"]["name"] == name)
        {
            return job.clone();
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("the server sent no Job {name}");
}

/// The recorded expectation, with the volume's path where it has
/// `/studies`.
fn expected_job(volume: &Path) -> Value {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/server/expected/cluster-job.json");
    let text = std::fs::read_to_string(&path).expect("the recorded Job");
    let volume = volume.to_str().expect("a UTF-8 path");
    serde_json::from_str(&text.replace("\"/studies", &format!("\"{volume}")))
        .expect("the recorded Job is JSON")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_study_on_the_cluster_runs_as_its_job_and_gives_the_local_files() {
    let _serial = common::SERIAL.lock().await;
    let tmp = tempfile::tempdir().expect("tempdir");
    let volume = tmp.path().join("volume");
    std::fs::create_dir_all(&volume).expect("the volume");
    let (api_url, api) = stand_in().await;
    let base = server(Some(cluster(&api_url, &volume))).await;
    let client = reqwest::Client::new();

    let (code, v) = post(
        &client,
        &base,
        json!({ "spec": sweep(), "placement": "cluster", "slices": 3 }),
    )
    .await;
    assert_eq!(code, 201, "{v}");
    let id = v["id"].as_str().expect("an id").to_string();
    assert_eq!(v["placement"], "cluster", "{v}");
    assert_eq!(
        v["cluster"],
        json!({ "job": format!("telar-study-{id}"), "namespace": "studies", "slices": 3 }),
        "{v}"
    );

    // The Job, as recorded: 3 indexes, the image, the volume, the limits.
    let job = job_sent(&api, &format!("telar-study-{id}")).await;
    assert_eq!(lock(&api.created)[0].0, "studies");
    let dir = volume.join(&id);
    assert_eq!(
        job,
        expected_job(&volume),
        "the Job differs from tests/server/expected/cluster-job.json: {}",
        serde_json::to_string_pretty(&job).unwrap_or_default()
    );
    assert!(dir.join("plan.json").is_file(), "no plan on the volume");

    // The pods: the Job's container run as it says, one process per index.
    let pod = &job["spec"]["template"]["spec"]["containers"][0];
    let args: Vec<String> = pod["args"]
        .as_array()
        .expect("args")
        .iter()
        .map(|a| a.as_str().expect("a string").to_string())
        .collect();
    let pods: Vec<_> = (0..3)
        .map(|i| {
            std::process::Command::new(env!("CARGO_BIN_EXE_telar"))
                .args(&args)
                .env("JOB_COMPLETION_INDEX", i.to_string())
                .spawn()
                .expect("start a slice")
        })
        .collect();
    let pods = tokio::task::spawn_blocking(move || {
        pods.into_iter()
            .map(|mut p| p.wait().expect("wait for a slice"))
            .collect::<Vec<_>>()
    })
    .await
    .expect("the slices");
    assert!(pods.iter().all(|s| s.success()), "{pods:?}");

    // The server sees the runs on the volume and aggregates them.
    let url = format!("{base}/api/v1/studies/{id}");
    let v = common::poll_json(&client, &url, Duration::from_secs(60), |v| {
        v["status"] != "running"
    })
    .await;
    assert_eq!(v["status"], "done", "{v}");
    assert_eq!(v["runs"], 8, "{v}");
    assert_eq!(v["progress"]["runs_done"], 8, "{v}");
    let report = client
        .get(format!("{url}/files/report.md"))
        .send()
        .await
        .expect("report");
    assert_eq!(report.status().as_u16(), 200);
    assert!(
        report.text().await.expect("text").contains("in 3 slices"),
        "the report does not say it ran in slices"
    );

    // The same files as `telar study` on this machine.
    let local = tmp.path().join("local");
    let spec = tmp.path().join("sweep.json");
    std::fs::write(&spec, sweep().to_string()).expect("the sweep");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_telar"))
        .args([
            "study",
            spec.to_str().expect("path"),
            "--quiet",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&local)
        .output()
        .expect("telar study");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    common::study_files::same_files(&local.join("sweep"), &dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_failed_job_fails_its_study_and_delete_deletes_the_job() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (api_url, api) = stand_in().await;
    let base = server(Some(cluster(&api_url, tmp.path()))).await;
    let client = reqwest::Client::new();

    // Placements refused, each naming its field.
    for (body, field) in [
        (json!({ "spec": sweep(), "slices": 2 }), "slices"),
        (
            json!({ "spec": sweep(), "placement": "cluster", "slices": 0 }),
            "slices",
        ),
        (
            json!({ "spec": sweep(), "placement": "cluster", "slices": 9 }),
            "slices",
        ),
        (json!({ "spec": sweep(), "placement": "moon" }), "placement"),
    ] {
        let (code, v) = post(&client, &base, body.clone()).await;
        assert_eq!(code, 422, "{body}: {v}");
        assert_eq!(v["error"]["field"], field, "{body}: {v}");
    }

    // The Job fails (a slice past its retries): so does the study.
    let (id, name) = on_cluster(&client, &base, &api).await;
    let url = format!("{base}/api/v1/studies/{id}");
    let v = common::get_json(&client, url.clone()).await;
    assert_eq!(v["cluster"]["slices"], 4, "the server's default: {v}");
    if let Some(job) = lock(&api.jobs).get_mut(&format!("studies/{name}")) {
        job["status"] = json!({
            "failed": 3,
            "failedIndexes": "1",
            "conditions": [{
                "type": "Failed", "status": "True", "reason": "FailedIndexes",
                "message": "Job has failed indexes"
            }]
        });
    }
    let v = common::poll_json(&client, &url, Duration::from_secs(20), |v| {
        v["status"] != "running"
    })
    .await;
    assert_eq!(v["status"], "failed", "{v}");
    let error = v["error"].as_str().unwrap_or("");
    assert!(
        error.contains(&name)
            && error.contains("failed slices: 1")
            && error.contains("0 of 8 runs"),
        "{v}"
    );

    // A DELETE of a running study deletes its Job.
    let (id, name) = on_cluster(&client, &base, &api).await;
    let r = client
        .delete(format!("{base}/api/v1/studies/{id}"))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status().as_u16(), 200);
    let v: Value = r.json().await.expect("json");
    assert_eq!(v["status"], "cancelled", "{v}");
    assert_eq!(*lock(&api.deleted), vec![name.clone()]);
    assert!(!lock(&api.jobs).contains_key(&format!("studies/{name}")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn placements_this_server_cannot_give_are_refused_or_fail_clearly() {
    let client = reqwest::Client::new();
    // No cluster: 422 naming placement.
    let base = server(None).await;
    let (code, v) = post(
        &client,
        &base,
        json!({ "spec": sweep(), "placement": "cluster" }),
    )
    .await;
    assert_eq!(code, 422, "{v}");
    assert_eq!(v["error"]["field"], "placement", "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("--cluster-image")),
        "{v}"
    );
    let (code, v) = post(
        &client,
        &base,
        json!({ "spec": sweep(), "placement": "local" }),
    )
    .await;
    assert_eq!(code, 201, "{v}");
    assert_eq!(v["placement"], "local", "{v}");
    assert!(v.get("cluster").is_none(), "{v}");

    // A cluster whose API does not answer: the study fails, saying so.
    let tmp = tempfile::tempdir().expect("tempdir");
    let closed = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        format!("http://{}", l.local_addr().expect("addr"))
    };
    let base = server(Some(cluster(&closed, tmp.path()))).await;
    let (code, v) = post(
        &client,
        &base,
        json!({ "spec": sweep(), "placement": "cluster" }),
    )
    .await;
    assert_eq!(code, 201, "{v}");
    let url = format!("{base}/api/v1/studies/{}", v["id"].as_str().expect("id"));
    let v = common::poll_json(&client, &url, Duration::from_secs(40), |v| {
        v["status"] != "running"
    })
    .await;
    assert_eq!(v["status"], "failed", "{v}");
    assert!(
        v["error"]
            .as_str()
            .is_some_and(|e| e.contains("did not create the Job")),
        "{v}"
    );
}
