//! Mesh sessions over the API: a builtin shape runs, its frame has every
//! vertex, a vertex is pinned by `(k, 0)`; bad meshes are 422 naming the
//! field; a mesh over the particle limit is refused.

use crate::common;

use serde_json::{Value, json};
use telar::session::Limits;

fn session(mesh: Value) -> Value {
    json!({
        "spec": {
            "version": 1,
            "mesh": mesh,
            "particle_mass": 0.005,
            "springs": { "stiffness": 100 },
            "damping": 0.01,
            "pins": { "groups": ["top"] },
            "integrator": { "method": "beeman", "dt": 1e-3 },
            "run": { "duration": 100.0, "record_interval": 0.01 }
        }
    })
}

async fn send(
    c: &reqwest::Client,
    method: reqwest::Method,
    url: String,
    body: Option<&Value>,
) -> (u16, Value) {
    let mut r = c.request(method, url);
    if let Some(b) = body {
        r = r.json(b);
    }
    let r = r.send().await.expect("request");
    let status = r.status().as_u16();
    (status, r.json().await.unwrap_or(Value::Null))
}

#[tokio::test]
async fn a_builtin_mesh_runs_as_a_session_and_bad_meshes_are_named() {
    let server = common::serve_in_process(Limits {
        max_particles_per_session: 1000,
        ..Limits::default()
    })
    .await;
    let base = format!("http://{}/api/v1", server.addr);
    let c = reqwest::Client::new();
    let tube = json!({ "builtin": "tube", "radius": 0.1, "length": 0.3, "spacing": 0.05 });
    let (status, made) = send(
        &c,
        reqwest::Method::POST,
        format!("{base}/sessions"),
        Some(&session(tube)),
    )
    .await;
    assert_eq!(status, 201, "{made}");
    let id = made["id"].as_str().expect("an id").to_string();
    let n = made["particles"].as_u64().expect("particles") as usize;
    assert_eq!(
        (made["nx"].as_u64(), made["ny"].as_u64()),
        (Some(n as u64), Some(1))
    );
    let mut frame = Value::Null;
    for _ in 0..100 {
        let url = format!("{base}/sessions/{id}/frame");
        let (status, f) = send(&c, reqwest::Method::GET, url, None).await;
        if status == 200 {
            frame = f;
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert_eq!(frame["positions"].as_array().expect("positions").len(), n);
    // Vertex n - 1 (on the bottom ring) pinned as the point (n - 1, 0).
    let (status, v) = send(
        &c,
        reqwest::Method::POST,
        format!("{base}/sessions/{id}/pins"),
        Some(&json!({"i": n - 1, "j": 0})),
    )
    .await;
    assert!(status == 200, "{status} {v}");
    let (_, s) = send(
        &c,
        reqwest::Method::GET,
        format!("{base}/sessions/{id}"),
        None,
    )
    .await;
    assert!(
        s["pinned"]
            .as_array()
            .expect("pinned")
            .contains(&json!(n - 1)),
        "{s}"
    );
    let (status, _) = send(
        &c,
        reqwest::Method::POST,
        format!("{base}/sessions/{id}/pins"),
        Some(&json!({"i": 0, "j": 1})),
    )
    .await;
    assert_eq!(status, 422, "a mesh has one row of vertices");

    for (mesh, field) in [
        (
            json!({ "vertices": [[0, 0, 0], [1, 0, 0], [0, 0, 1]], "triangles": [[0, 2, 9]] }),
            "spec.mesh.triangles[0]",
        ),
        (json!({ "obj": "v 0 0 0\nf 1 1 1 1\nq\n" }), "spec.mesh.obj"),
        (
            json!({ "builtin": "disc", "radius": 1.0, "spacing": 0.02 }),
            "spec",
        ),
    ] {
        let (status, v) = send(
            &c,
            reqwest::Method::POST,
            format!("{base}/sessions"),
            Some(&session(mesh.clone())),
        )
        .await;
        assert_eq!(status, 422, "{mesh}: {v}");
        let f = v["error"]["field"].as_str().unwrap_or_default();
        assert!(f.starts_with(field), "{mesh}: field {f} in {v}");
    }
    let _ = server.shutdown.send(true);
}

#[tokio::test]
async fn a_recorded_mesh_run_gives_its_caches_over_rest() {
    let server = common::serve_in_process(Limits::default()).await;
    let base = format!("http://{}/api/v1", server.addr);
    let c = reqwest::Client::new();
    let mut body = session(json!({ "builtin": "rectangle", "size": [0.3, 0.3], "spacing": 0.1 }));
    body["spec"]["run"] = json!({ "duration": 0.05, "record_interval": 0.01 });
    body["mode"] = json!("batch");
    body["record"] = json!(true);
    let (status, made) = send(
        &c,
        reqwest::Method::POST,
        format!("{base}/sessions"),
        Some(&body),
    )
    .await;
    assert_eq!(status, 201, "{made}");
    let id = made["id"].as_str().expect("an id").to_string();
    let url = |name: &str| format!("{base}/runs/{id}/cache/{name}");
    // Before it ends (or once it has), never a half-made cache.
    let mut ended = false;
    for _ in 0..200 {
        let r = c
            .get(format!("{base}/runs/{id}"))
            .send()
            .await
            .expect("get");
        let v: Value = r.json().await.unwrap_or(Value::Null);
        if v["status"] == "finished" {
            ended = true;
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert!(ended, "the run ends");
    let r = c.get(url("cloth.glb")).send().await.expect("glb");
    assert_eq!(r.status().as_u16(), 200);
    assert_eq!(r.headers()["content-type"], "model/gltf-binary");
    let glb = r.bytes().await.expect("bytes");
    assert_eq!(&glb[0..4], b"glTF");
    let usda = c
        .get(url("cloth.usda"))
        .send()
        .await
        .expect("usda")
        .text()
        .await
        .expect("text");
    assert_eq!(
        usda.matches(": [(").count(),
        6,
        "a time sample per frame: 0.05 s at 0.01 s"
    );
    let obj = c
        .get(url("frame-3.obj"))
        .send()
        .await
        .expect("obj")
        .text()
        .await
        .expect("text");
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("v ")).count(),
        16,
        "4 x 4 vertices"
    );
    for (name, status) in [("frame-99.obj", 404), ("cloth.fbx", 404)] {
        let r = c.get(url(name)).send().await.expect("get");
        assert_eq!(r.status().as_u16(), status, "{name}");
        let v: Value = r.json().await.expect("an error body");
        assert_eq!(v["error"]["field"], "name", "{name}: {v}");
    }
    let _ = server.shutdown.send(true);
}
