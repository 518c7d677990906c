//! Many replicas: a session lives on the replica that made it, and a request
//! that reaches another replica is led to it (`src/server/replica.rs`).
//! Two servers in this process, replicas `a` and `b`, each the other's peer.

use crate::common;

use futures_util::StreamExt;
use serde_json::{Value, json};
use telar::io::frame_codec;
use telar::server::ReplicaConfig;
use telar::session::Limits;
use tokio::net::TcpListener;
use tokio_tungstenite::tungstenite::Message;

async fn bind() -> (TcpListener, String) {
    let l = TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let url = format!("http://{}", l.local_addr().expect("addr"));
    (l, url)
}

fn replica(name: &str, url: &str, peers: Vec<String>) -> ReplicaConfig {
    ReplicaConfig {
        name: Some(name.into()),
        advertise_url: Some(url.into()),
        peers,
    }
}

fn spec() -> Value {
    json!({
        "spec": {
            "version": 1,
            "grid": { "nx": 5, "ny": 5, "spacing": 0.1, "orientation": "vertical" },
            "springs": { "topology": 8, "stiffness": 500 },
            "damping": 0.5,
            "pins": { "preset": "top_edge" },
            "integrator": { "method": "beeman", "dt": 1e-3 },
            "run": { "duration": 100.0, "record_interval": 0.01 }
        }
    })
}

/// A client that does not follow redirects, to look at them.
fn no_follow() -> reqwest::Client {
    reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .build()
        .expect("client")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_that_reaches_the_wrong_replica_is_led_to_the_right_one() {
    let (la, url_a) = bind().await;
    let (lb, url_b) = bind().await;
    let port_a = la.local_addr().expect("addr").port();
    let _a = common::serve_on(
        la,
        Limits::default(),
        replica("a", &url_a, vec![url_b.clone()]),
    );
    // b finds a through DNS, as through a headless Service.
    let _b = common::serve_on(
        lb,
        Limits::default(),
        replica("b", &url_b, vec![format!("dns:localhost:{port_a}")]),
    );
    let raw = no_follow();

    // Made on a: the id, the views and the stream URL name a.
    let r = raw
        .post(format!("{url_a}/api/v1/sessions"))
        .json(&spec())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let s: Value = r.json().await.expect("json");
    let id = s["id"].as_str().expect("id").to_string();
    assert!(id.starts_with("a."), "{id}");
    assert_eq!(s["replica"], "a");
    assert_eq!(s["url"], format!("{url_a}/api/v1/sessions/{id}"));
    let stream_url = s["stream_url"].as_str().expect("stream_url");
    assert_eq!(
        stream_url,
        format!("ws://{}/api/v1/sessions/{id}/stream", &url_a[7..])
    );
    let me: Value = common::get_json(&raw, format!("{url_b}/api/v1/replica")).await;
    assert_eq!(me["name"], "b");
    assert_eq!(me["url"], url_b.as_str());

    // Asked of b, the session, its stream and a control are sent to a: same path and query.
    for path in [
        format!("/api/v1/sessions/{id}?x=1"),
        format!("/api/v1/sessions/{id}/stream"),
        "/api/v1/studies/a.st1".to_string(),
    ] {
        let r = raw.get(format!("{url_b}{path}")).send().await.expect("get");
        assert_eq!(r.status(), 307, "{path}");
        let location = r.headers()["location"]
            .to_str()
            .expect("location")
            .to_string();
        assert_eq!(location, format!("{url_a}{path}"));
        let body: Value = r.json().await.expect("json");
        assert_eq!(body["error"]["code"], "elsewhere", "{body}");
        assert_eq!(body["replica"], "a");
        assert_eq!(body["location"], location.as_str());
    }
    // A client that follows redirects (307 keeps POST) pauses it on a through b.
    let follow = reqwest::Client::new();
    let r = follow
        .post(format!("{url_b}/api/v1/sessions/{id}/pause"))
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 200, "{:?}", r.text().await);
    let on_a: Value = common::get_json(&follow, format!("{url_a}/api/v1/sessions/{id}")).await;
    assert_eq!(on_a["status"], "paused", "{on_a}");
    // b holds nothing: its own list is empty.
    let on_b: Value = common::get_json(&follow, format!("{url_b}/api/v1/sessions")).await;
    assert_eq!(on_b["sessions"], json!([]));

    // The stream URL the session gave streams frames from a.
    let (mut ws, _) = tokio_tungstenite::connect_async(stream_url)
        .await
        .expect("connect");
    let frame = tokio::time::timeout(std::time::Duration::from_secs(20), async {
        while let Some(m) = ws.next().await {
            if let Message::Binary(b) = m.expect("message") {
                return frame_codec::decode(&b).expect("frame");
            }
        }
        panic!("the stream ended without a frame");
    })
    .await
    .expect("a frame within 20 s");
    assert_eq!(frame.positions.expect("positions").len(), 25 * 3);

    // An id of a replica that no peer answers to: gone, said so; b's own
    // id that it does not hold: the ordinary 404.
    for (id, code) in [("c.s1", "replica_gone"), ("b.s9", "not_found")] {
        let r = raw
            .get(format!("{url_b}/api/v1/sessions/{id}"))
            .send()
            .await
            .expect("get");
        assert_eq!(r.status(), 404, "{id}");
        let body: Value = r.json().await.expect("json");
        assert_eq!(body["error"]["code"], code, "{body}");
    }
}

#[tokio::test]
async fn a_server_alone_keeps_short_ids_and_no_absolute_urls() {
    let srv = common::serve_in_process(Limits::default()).await;
    let r = reqwest::Client::new()
        .post(format!("http://{}/api/v1/sessions", srv.addr))
        .json(&spec())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let s: Value = r.json().await.expect("json");
    assert_eq!(s["id"], "s1");
    assert_eq!(s["replica"], Value::Null);
    assert_eq!(s["stream_url"], Value::Null);
    // A dotted id on a server alone is just an unknown session.
    let r = reqwest::get(format!("http://{}/api/v1/sessions/x.s1", srv.addr))
        .await
        .expect("get");
    assert_eq!(r.status(), 404);
}
