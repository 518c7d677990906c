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
