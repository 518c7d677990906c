//! `POST /api/v1/equilibrium` and implicit-Euler sessions on a real server.

use crate::common;

use serde_json::{Value, json};
use telar::session::Limits;

fn spec() -> Value {
    json!({
        "version": 1,
        "grid": { "nx": 5, "ny": 5, "spacing": 0.1, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 10000 },
        "damping": 1.0,
        "pins": { "preset": "top_corners" },
        "integrator": { "method": "implicit_euler", "dt": 1e-2 },
        "run": { "duration": 1.0, "record_interval": 0.01 }
    })
}

async fn start() -> (String, common::InProcess) {
    let server = common::serve_in_process(Limits {
        max_particles_per_session: 100,
        ..Limits::default()
    })
    .await;
    (format!("http://{}", server.addr), server)
}

async fn post(url: &str, body: &Value) -> (u16, Value) {
    let r = reqwest::Client::new()
        .post(url)
        .json(body)
        .send()
        .await
        .expect("request");
    let status = r.status().as_u16();
    (status, r.json().await.expect("a JSON answer"))
}

#[tokio::test]
async fn the_rest_shape_comes_back_with_its_energies_and_bad_input_names_the_field() {
    let (base, _server) = start().await;
    let url = format!("{base}/api/v1/equilibrium");
    let (status, v) = post(&url, &json!({ "spec": spec() })).await;
    assert_eq!(status, 200, "{v}");
    assert_eq!(v["converged"], true, "{v}");
    let e = &v["energy"];
    let total = e["total"].as_f64().expect("total");
    let sum = e["elastic"].as_f64().expect("elastic") + e["gravitational"].as_f64().expect("g");
    assert!(
        (total - sum).abs() < 1e-9 * total.abs() && total < 0.0,
        "{e}"
    );
    let xyz = v["xyz"].as_str().expect("xyz");
    assert!(
        xyz.starts_with("25\nProperties=species:S:1:pos:R:3"),
        "{xyz}"
    );
    assert_eq!(xyz.lines().count(), 27);

    let mut windy = spec();
    windy["wind"] = json!({ "viscosity": 0.5, "velocity": [0, 0, 1] });
    let cases = [
        (json!({ "spec": windy }), "spec.wind.viscosity"),
        (json!({ "spec": spec(), "tolerance": -1.0 }), "tolerance"),
        (
            json!({ "spec": spec(), "max_iterations": 0 }),
            "max_iterations",
        ),
        (json!({ "spec": { "version": 1 } }), "spec.springs"),
        (
            json!({ "spec": { "version": 1, "springs": { "stiffness": 10.0 } } }),
            "spec.grid",
        ),
        (json!({ "spec": spec(), "extra": 1 }), "extra"),
    ];
    for (body, field) in cases {
        let (status, v) = post(&url, &body).await;
        assert_eq!(status, 422, "{body}: {v}");
        assert_eq!(v["error"]["field"], field, "{body}: {v}");
    }
    let mut big = spec();
    big["grid"]["nx"] = json!(30);
    let (status, v) = post(&url, &json!({ "spec": big })).await;
    assert_eq!(
        (status, v["error"]["field"].clone()),
        (422, json!("spec.grid")),
        "{v}"
    );
}

#[tokio::test]
async fn a_session_may_step_with_implicit_euler_at_a_large_step() {
    let (base, _server) = start().await;
    let (status, v) = post(
        &format!("{base}/api/v1/sessions"),
        &json!({ "spec": spec(), "mode": "batch" }),
    )
    .await;
    assert_eq!(status, 201, "{v}");
    let id = v["id"].as_str().expect("id");
    let url = format!("{base}/api/v1/sessions/{id}");
    for _ in 0..200 {
        let v: Value = reqwest::get(&url)
            .await
            .expect("get")
            .json()
            .await
            .expect("json");
        if v["status"] == "finished" {
            assert!(v["step"].as_u64().expect("step") >= 100, "{v}");
            return;
        }
        assert_ne!(v["status"], "diverged", "{v}");
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    panic!("the session did not finish");
}
