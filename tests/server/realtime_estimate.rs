//! A realtime session says at creation whether it can keep up: the steps a
//! second it needs (speed / dt) against those a copy of its cloth took on
//! this server, with a warning when it cannot, and a 422 instead when the
//! client asks for `strict_realtime`.

use serde_json::{Value, json};

use crate::common;

fn spec(n: u32, dt: f64) -> Value {
    let mut s = common::live_spec(n);
    s["integrator"]["dt"] = json!(dt);
    s
}

/// Delete session `v` (a realtime session steps until it is deleted, and
/// an in-process server's sessions outlive the test otherwise).
async fn delete(client: &reqwest::Client, base: &str, v: &Value) {
    let id = v["id"].as_str().expect("id");
    let r = client
        .delete(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status(), 200, "delete {id}");
}

async fn create(client: &reqwest::Client, base: &str, body: Value) -> (u16, Value) {
    common::post_json(client, format!("{base}/api/v1/sessions"), &body).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_that_cannot_keep_up_is_warned_or_refused_and_one_that_can_is_not() {
    let server = common::serve_in_process(Default::default()).await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();

    // 25 particles at dt = 1 ms: 1000 steps a second, a tiny fraction of
    // what any machine steps.
    let (status, easy) = create(
        &client,
        &base,
        json!({ "spec": spec(5, 1e-3), "mode": "realtime" }),
    )
    .await;
    assert_eq!(status, 201, "{easy}");
    let e = &easy["realtime_estimate"];
    assert_eq!(e["needed_steps_per_second"], 1000.0);
    assert_eq!(e["needed_particle_steps_per_second"], 25_000.0);
    assert_eq!(e["threads"], 1);
    assert_eq!(e["keeps_up"], true, "{e}");
    let (measured, factor) = (
        e["measured_steps_per_second"].as_f64().expect("measured"),
        e["factor"].as_f64().expect("factor"),
    );
    assert!((factor - measured / 1000.0).abs() <= 1e-9 * factor, "{e}");
    assert!(factor > 1.0, "{e}");
    assert_eq!(easy["warnings"], json!([]));
    // The view keeps it.
    let again = common::get_json(
        &client,
        format!(
            "{base}/api/v1/sessions/{}",
            easy["id"].as_str().expect("id")
        ),
    )
    .await;
    assert_eq!(again["realtime_estimate"], easy["realtime_estimate"]);

    // 2304 particles at dt = 1 us, at speed 1: a million steps (2.3e9
    // particle-steps) a second, hundreds of times what one core steps.
    let hard = json!({ "spec": spec(48, 1e-6), "mode": "realtime" });
    let (status, warned) = create(&client, &base, hard.clone()).await;
    assert_eq!(status, 201, "{warned}");
    // It steps flat out on a core: gone before anything else is measured.
    delete(&client, &base, &warned).await;
    let e = &warned["realtime_estimate"];
    assert_eq!(e["keeps_up"], false, "{e}");
    assert!(e["factor"].as_f64().expect("factor") < 0.5, "{e}");
    let w = warned["warnings"].as_array().expect("warnings");
    assert_eq!(w.len(), 1, "{warned}");
    let w = w[0].as_str().expect("text");
    assert!(w.contains("needs 1.000e6 steps a second"), "{w}");
    assert!(w.contains("of the speed asked"), "{w}");

    // Strict: refused, naming the field, and no session made.
    let mut strict = hard;
    strict["strict_realtime"] = json!(true);
    let before = common::get_json(&client, format!("{base}/api/v1/sessions")).await["sessions"]
        .as_array()
        .expect("sessions")
        .len();
    let (status, refused) = create(&client, &base, strict).await;
    assert_eq!(status, 422, "{refused}");
    assert_eq!(refused["error"]["code"], "cannot_keep_up");
    assert_eq!(refused["error"]["field"], "strict_realtime");
    let message = refused["error"]["message"].as_str().expect("message");
    assert!(
        message.contains("needs 1.000e6 steps a second"),
        "{message}"
    );
    let after = common::get_json(&client, format!("{base}/api/v1/sessions")).await["sessions"]
        .as_array()
        .expect("sessions")
        .len();
    assert_eq!(after, before);

    // Strict and able to keep up: made, without a warning.
    let (status, fine) = create(
        &client,
        &base,
        json!({ "spec": spec(5, 1e-3), "mode": "realtime", "strict_realtime": true }),
    )
    .await;
    assert_eq!(status, 201, "{fine}");
    assert_eq!(fine["warnings"], json!([]));
    delete(&client, &base, &fine).await;
    delete(&client, &base, &easy).await;

    // A batch session runs as fast as it goes: no estimate.
    let (status, batch) = create(
        &client,
        &base,
        json!({ "spec": spec(5, 1e-3), "mode": "batch" }),
    )
    .await;
    assert_eq!(status, 201, "{batch}");
    assert!(batch.get("realtime_estimate").is_none(), "{batch}");
    assert_eq!(batch["warnings"], json!([]));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_large_session_steps_on_every_core_by_default_and_a_small_one_on_one() {
    let server = common::serve_in_process(Default::default()).await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // 64 x 64 = 4096 particles: the size from which a step splits.
    for (n, threads, want) in [
        (64, None, cores.min(16)),
        (63, None, 1),
        (64, Some(1), 1),
        (8, Some(2), 2),
    ] {
        let mut body = json!({ "spec": spec(n, 1e-3), "mode": "realtime" });
        if let Some(t) = threads {
            body["threads"] = json!(t);
        }
        let (status, v) = create(&client, &base, body).await;
        assert_eq!(status, 201, "{v}");
        delete(&client, &base, &v).await;
        assert_eq!(v["threads"], want, "{n} x {n}, asked {threads:?}: {v}");
        assert_eq!(v["realtime_estimate"]["threads"], want, "{v}");
    }
}
