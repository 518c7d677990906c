//! Many replicas: a session lives on the replica that made it, and a request
//! that reaches another replica is led to it (`src/server/replica.rs`).
//! Two servers in this process, replicas `a` and `b`, each the other's peer;
//! and two `telar serve` processes that share a PostgreSQL catalogue and
//! find each other in it, with no peers given.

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
    common::tiny_session()
}

/// A session made on the server at `base`: its view.
async fn create(client: &reqwest::Client, base: &str) -> Value {
    let r = client
        .post(format!("{base}/api/v1/sessions"))
        .json(&spec())
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    r.json().await.expect("json")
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
    let s = create(&raw, &url_a).await;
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

/// A free loopback port (bound, then let go).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replicas_sharing_a_postgres_catalogue_find_each_other_there() {
    let pg = common::postgres::Postgres::start();
    let url = pg.new_database("replicas");
    let raw = no_follow();
    let (port_a, port_b) = (free_port(), free_port());
    let (url_a, url_b) = (
        format!("http://127.0.0.1:{port_a}"),
        format!("http://127.0.0.1:{port_b}"),
    );
    let (data_a, data_b) = (
        tempfile::tempdir().expect("tempdir"),
        tempfile::tempdir().expect("tempdir"),
    );
    // No --peers: each knows only the catalogue.
    let start = |name: &str, port: u16, own: &str, data: &std::path::Path| {
        let args = [
            "--database",
            &url,
            "--replica",
            name,
            "--advertise-url",
            own,
        ];
        common::spawn_server_at(&format!("127.0.0.1:{port}"), data, &args).0
    };
    let mut a = common::Guard(start("a", port_a, &url_a, data_a.path()));
    let _b = common::Guard(start("b", port_b, &url_b, data_b.path()));

    let id = create(&raw, &url_a).await["id"]
        .as_str()
        .expect("id")
        .to_string();
    // b lists it (one catalogue) and sends its requests to a.
    let runs = common::get_json(&raw, format!("{url_b}/api/v1/runs")).await;
    assert_eq!(runs["runs"][0]["id"], id.as_str(), "{runs}");
    let path = format!("/api/v1/sessions/{id}/frame");
    let r = raw.get(format!("{url_b}{path}")).send().await.expect("get");
    assert_eq!(r.status(), 307);
    assert_eq!(r.headers()["location"], format!("{url_a}{path}").as_str());

    // a shuts down and withdraws: b says it is gone.
    common::sigterm_exits_zero_within(&mut a.0, std::time::Duration::from_secs(5));
    let r = raw.get(format!("{url_b}{path}")).send().await.expect("get");
    assert_eq!(r.status(), 404);
    let body: Value = r.json().await.expect("json");
    assert_eq!(body["error"]["code"], "replica_gone", "{body}");
}
