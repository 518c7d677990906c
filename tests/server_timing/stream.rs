//! The server end to end: REST, the WebSocket stream, live control, a slow
//! client, deletion. A real server on 127.0.0.1:0.

use crate::common;

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use telar::io::frame_codec;
use telar::session::Limits;
use tokio_tungstenite::tungstenite::Message;

/// The app in process on 127.0.0.1:0, default limits.
async fn start() -> common::InProcess {
    common::serve_in_process(Limits::default()).await
}

fn spec(nx: u32) -> Value {
    common::live_spec(nx)
}

async fn create(client: &reqwest::Client, base: &str, body: Value) -> Value {
    let r = client
        .post(format!("{base}/api/v1/sessions"))
        .json(&body)
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201, "{:?}", r.text().await);
    r.json().await.expect("json")
}

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(addr: SocketAddr, id: &str) -> Ws {
    let (ws, _) =
        tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/sessions/{id}/stream"))
            .await
            .expect("connect");
    ws
}

/// The next message that satisfies `want`, within `limit`.
async fn next_matching<F: FnMut(&Message) -> bool>(
    ws: &mut Ws,
    limit: Duration,
    mut want: F,
) -> Message {
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let msg = tokio::time::timeout(left, ws.next())
            .await
            .expect("a message in time")
            .expect("stream open")
            .expect("a message");
        if want(&msg) {
            return msg;
        }
    }
}

fn json_of(m: &Message) -> Option<Value> {
    match m {
        Message::Text(t) => serde_json::from_str(t.as_str()).ok(),
        _ => None,
    }
}

fn is_type(m: &Message, t: &str) -> bool {
    json_of(m).is_some_and(|v| v["type"] == t)
}

async fn next_frame(ws: &mut Ws) -> frame_codec::Decoded {
    let m = next_matching(ws, Duration::from_secs(10), |m| {
        matches!(m, Message::Binary(_))
    })
    .await;
    let Message::Binary(b) = m else {
        unreachable!()
    };
    frame_codec::decode(&b).expect("a valid frame")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_session_streams_frames_and_obeys_live_control_until_deleted() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let s = create(
        &client,
        &base,
        json!({ "spec": spec(6), "mode": "realtime", "speed": 1.0, "fps": 60 }),
    )
    .await;
    let id = s["id"].as_str().expect("id").to_string();
    assert_eq!(s["particles"], 36);

    let mut ws = connect(server.addr, &id).await;
    let hello =
        json_of(&next_matching(&mut ws, Duration::from_secs(5), |m| is_type(m, "hello")).await)
            .expect("hello");
    assert_eq!(hello["protocol"], 1);
    assert_eq!(hello["grid"], json!({ "nx": 6, "ny": 6 }));
    assert_eq!(
        hello["triangles"].as_array().map(Vec::len),
        Some(2 * 5 * 5 * 3)
    );
    assert_eq!(hello["pinned"], json!([0, 1, 2, 3, 4, 5]));

    // Frames decode to 36 particles with advancing steps.
    let f1 = next_frame(&mut ws).await;
    let f2 = next_frame(&mut ws).await;
    assert_eq!(f1.count, 36);
    assert_eq!(f1.positions.as_ref().map(Vec::len), Some(108));
    assert_eq!(f1.strain_energy.as_ref().map(Vec::len), Some(36));
    assert!(f2.step > f1.step, "{} then {}", f1.step, f2.step);

    // Wind over the socket: acknowledged with a step; the cloth moves along +z.
    ws.send(Message::Text(
        json!({ "type": "control", "id": 7, "control": { "op": "wind", "velocity": [0.0, 0.0, 5.0], "viscosity": 3.0 } })
            .to_string()
            .into(),
    ))
    .await
    .expect("send");
    let ack = json_of(&next_matching(&mut ws, Duration::from_secs(5), |m| is_type(m, "ack")).await)
        .expect("ack");
    assert_eq!(ack["op"], "wind");
    assert_eq!(ack["id"], 7);
    let wind_step = ack["step"].as_u64().expect("step");
    let mut pushed = false;
    for _ in 0..200 {
        let f = next_frame(&mut ws).await;
        if f.step <= wind_step {
            continue;
        }
        let p = f.positions.expect("positions");
        let mean_z: f32 = p.chunks_exact(3).map(|c| c[2]).sum::<f32>() / 36.0;
        if mean_z > 0.005 {
            pushed = true;
            break;
        }
    }
    assert!(pushed, "the wind pushed the cloth along +z");

    // Pin the bottom corner over REST: acknowledged, announced, and held.
    let r = client
        .post(format!("{base}/api/v1/sessions/{id}/pins"))
        .json(&json!({ "i": 5, "j": 5 }))
        .send()
        .await
        .expect("pin");
    assert_eq!(r.status(), 200);
    let ack: Value = r.json().await.expect("json");
    assert_eq!(ack["op"], "pin");
    let pin_step = ack["step"].as_u64().expect("step");
    let pinned =
        json_of(&next_matching(&mut ws, Duration::from_secs(5), |m| is_type(m, "pinned")).await)
            .expect("pinned");
    assert!(
        pinned["pinned"]
            .as_array()
            .expect("list")
            .contains(&json!(35))
    );
    let mut held = None;
    for _ in 0..5 {
        let f = next_frame(&mut ws).await;
        if f.step > pin_step {
            let p = f.positions.expect("positions");
            let at = [p[105], p[106], p[107]];
            if let Some(prev) = held {
                assert_eq!(prev, at, "a pinned particle does not move");
            }
            held = Some(at);
        }
    }
    assert!(held.is_some());

    // Pause: steps stop advancing; resume: they go on.
    let r = client
        .post(format!("{base}/api/v1/sessions/{id}/pause"))
        .send()
        .await
        .expect("pause");
    assert_eq!(r.status(), 200);
    let paused_at: Value = r.json().await.expect("json");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
    assert_eq!(info["status"], "paused");
    assert_eq!(info["step"], paused_at["step"]);
    let r = client
        .post(format!("{base}/api/v1/sessions/{id}/resume"))
        .send()
        .await
        .expect("resume");
    assert_eq!(r.status(), 200);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
    assert_eq!(info["status"], "running");
    assert!(info["step"].as_u64() > paused_at["step"].as_u64());

    // The latest frame as JSON.
    let frame: Value =
        common::get_json(&client, format!("{base}/api/v1/sessions/{id}/frame")).await;
    assert_eq!(frame["positions"].as_array().map(Vec::len), Some(36));

    // Delete: the socket closes cleanly with 1000.
    let r = client
        .delete(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await
        .expect("delete");
    assert_eq!(r.status(), 200);
    let close = next_matching(&mut ws, Duration::from_secs(5), |m| {
        matches!(m, Message::Close(_))
    })
    .await;
    let Message::Close(Some(frame)) = close else {
        panic!("a close frame with a code")
    };
    assert_eq!(u16::from(frame.code), 1000);
    let r = client
        .get(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 404);
}

/// Resident memory of this process, bytes (Linux), or 0 where unknown.
fn resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Frames per second a reader gets over `secs`.
async fn read_rate(ws: &mut Ws, secs: f64) -> f64 {
    let start = Instant::now();
    let mut n = 0u32;
    while start.elapsed().as_secs_f64() < secs {
        if let Ok(Some(Ok(Message::Binary(_)))) =
            tokio::time::timeout(Duration::from_millis(200), ws.next()).await
        {
            n += 1;
        }
    }
    f64::from(n) / start.elapsed().as_secs_f64()
}

/// The reader's frame rate and the session's realtime factor, each the best
/// of up to three windows of 2 s, stopping early once both are within 10%
/// of `expected`; with the session's last state. Rates on a shared machine
/// are noisy, and the noise only ever slows them: a moment of load
/// elsewhere slows one window, while a real slow-down shows in all three.
async fn best_rates(
    reader: &mut Ws,
    client: &reqwest::Client,
    url: &str,
    expected: (f64, f64),
) -> (f64, f64, Value) {
    let (mut rate, mut factor) = (0.0f64, 0.0f64);
    let mut info = Value::Null;
    for _ in 0..3 {
        rate = rate.max(read_rate(reader, 2.0).await);
        info = common::get_json(client, url.to_string()).await;
        factor = factor.max(info["realtime_factor"].as_f64().expect("factor"));
        if near(rate, expected.0) && near(factor, expected.1) {
            break;
        }
    }
    (rate, factor, info)
}

/// Within 10% of `b`.
fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.1 * b
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_reading_slows_neither_the_session_nor_the_other_client() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let s = create(
        &client,
        &base,
        json!({ "spec": spec(24), "mode": "realtime", "speed": 0.5, "fps": 30 }),
    )
    .await;
    let id = s["id"].as_str().expect("id").to_string();

    let url = format!("{base}/api/v1/sessions/{id}");
    let mut reader = connect(server.addr, &id).await;
    let _ = read_rate(&mut reader, 0.5).await;
    // 30 frames a second at half speed, as asked.
    let (alone, f0, _) = best_rates(&mut reader, &client, &url, (30.0, 0.5)).await;
    // It holds its pace: within 20% of what was asked, the best of three
    // windows (load elsewhere only slows a window; a session stuck at
    // 5 fps, or at half its speed, fails).
    assert!(
        (24.0..=33.0).contains(&alone),
        "{alone:.1} frames/s, asked for 30"
    );
    assert!(
        (0.4..=0.55).contains(&f0),
        "realtime factor {f0}, asked for 0.5"
    );

    // A second client connects and never reads.
    let rss_before = resident_bytes();
    let stalled = connect(server.addr, &id).await;
    // Drain what queued for the reader while it was connecting the other,
    // then measure.
    let _ = read_rate(&mut reader, 1.0).await;
    let (with_stalled, f1, info) = best_rates(&mut reader, &client, &url, (alone, f0)).await;
    assert!(
        near(with_stalled, alone),
        "reader: {alone:.1} frames/s alone, {with_stalled:.1} with a stalled client"
    );
    assert!(
        near(f1, f0),
        "realtime factor {f0} alone, {f1} with a stalled client"
    );
    assert_eq!(info["clients"], 2);
    // Memory stays bounded: the stalled client holds at most what the
    // socket buffers; the session keeps only the latest frame.
    assert_eq!(
        common::metric(&client, &base, "telar_websocket_clients").await,
        2.0
    );
    // This process hosts the server: its memory grew by less than 64 MiB
    // while about 150 frames of 9 KiB were published to a client that
    // read none of them (whatever queues is bounded by the socket buffers).
    let grown = resident_bytes().saturating_sub(rss_before);
    assert!(grown < 64 << 20, "resident memory grew by {grown} bytes");
    drop(stalled);
    let _ = client
        .delete(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_diverging_session_says_so_with_the_reason_and_keeps_its_last_frame() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let mut runaway = spec(5);
    runaway["springs"]["stiffness"] = json!(20.0);
    runaway["run"]["divergence_stretch"] = json!(1.02);
    let s = create(&client, &base, json!({ "spec": runaway, "mode": "batch" })).await;
    let id = s["id"].as_str().expect("id").to_string();
    let mut ws = connect(server.addr, &id).await;
    let status = next_matching(&mut ws, Duration::from_secs(10), |m| {
        json_of(m).is_some_and(|v| v["type"] == "status" && v["status"] == "diverged")
    })
    .await;
    let v = json_of(&status).expect("json");
    assert!(
        v["reason"]
            .as_str()
            .is_some_and(|r| r.contains("divergence_stretch")),
        "{v}"
    );
    let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
    assert_eq!(info["status"], "diverged");
    assert!(
        info["reason"]
            .as_str()
            .is_some_and(|r| r.contains("particle (")),
        "{info}"
    );
    let frame: Value =
        common::get_json(&client, format!("{base}/api/v1/sessions/{id}/frame")).await;
    let positions = frame["positions"].as_array().expect("positions");
    assert_eq!(positions.len(), 25);
    assert!(
        positions
            .iter()
            .flat_map(|p| p.as_array().expect("xyz"))
            .all(|c| c.as_f64().is_some_and(f64::is_finite))
    );
    // Control of an ended session is refused with 409.
    let r = client
        .post(format!("{base}/api/v1/sessions/{id}/pause"))
        .send()
        .await
        .expect("pause");
    assert_eq!(r.status(), 409);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_recorded_batch_session_offers_its_three_files_once_finished() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let mut short = spec(4);
    short["run"]["duration"] = json!(0.2);
    short["run"]["record_interval"] = json!(0.02);
    let s = create(
        &client,
        &base,
        json!({ "spec": short, "mode": "batch", "record": true }),
    )
    .await;
    let id = s["id"].as_str().expect("id").to_string();
    let start = Instant::now();
    loop {
        let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
        if info["status"] == "finished" {
            assert_eq!(info["step"], 200);
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "finishes: {info}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let get = |name: &str| {
        client
            .get(format!("{base}/api/v1/sessions/{id}/files/{name}"))
            .send()
    };
    let summary: Value = get("summary.json")
        .await
        .expect("summary")
        .json()
        .await
        .expect("json");
    assert_eq!(summary["status"], "finished");
    assert_eq!(summary["frames"], 11);
    let csv = get("series.csv")
        .await
        .expect("csv")
        .text()
        .await
        .expect("text");
    assert_eq!(csv.lines().count(), 12);
    let r = get("trajectory.xyz").await.expect("xyz");
    assert_eq!(
        r.headers()["content-disposition"],
        format!("attachment; filename=\"{id}-trajectory.xyz\"")
    );
    let xyz = r.text().await.expect("text");
    assert_eq!(xyz.lines().count(), 11 * 18);
    let ready: Value = common::get_json(&client, format!("{base}/readyz")).await;
    assert_eq!(ready["status"], "ready");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_batch_session_that_stops_at_rest_finishes_early_without_recording() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let mut calm = spec(4);
    calm["damping"] = json!(20.0);
    calm["run"] = json!({ "duration": 50.0, "record_interval": 0.01, "stop_at_rest": true,
        "rest": { "kinetic_per_particle": 1e-8, "gravity_change": 1e-6, "window": 0.1 } });
    let s = create(&client, &base, json!({ "spec": calm, "mode": "batch" })).await;
    let id = s["id"].as_str().expect("id").to_string();
    let start = Instant::now();
    let info = loop {
        let info: Value = common::get_json(&client, format!("{base}/api/v1/sessions/{id}")).await;
        if info["status"] == "finished" {
            break info;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "finishes: {info}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let t = info["time"].as_f64().expect("time");
    assert!(
        t > 0.1 && t < 50.0,
        "stopped at rest at t = {t} s, before the 50 s duration"
    );
}

/// Binary frames `ws` receives in `secs` of wall time.
async fn count_frames(mut ws: Ws, secs: f64) -> u32 {
    let end = tokio::time::Instant::now() + Duration::from_secs_f64(secs);
    let mut n = 0;
    while let Ok(Some(Ok(m))) = tokio::time::timeout_at(end, ws.next()).await {
        if matches!(m, Message::Binary(_)) {
            n += 1;
        }
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn max_fps_at_the_sessions_own_rate_drops_nothing_and_below_it_caps() {
    let _serial = common::SERIAL.lock().await;
    let server = start().await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let s = create(
        &client,
        &base,
        json!({ "spec": spec(8), "mode": "realtime", "speed": 0.5, "fps": 30 }),
    )
    .await;
    let id = s["id"].as_str().expect("id").to_string();
    let mut clients = Vec::new();
    for max_fps in [None, Some(30.0), Some(10.0)] {
        let mut ws = connect(server.addr, &id).await;
        if let Some(f) = max_fps {
            let sub = json!({ "type": "subscribe", "max_fps": f }).to_string();
            ws.send(Message::Text(sub.into())).await.expect("send");
            next_matching(&mut ws, Duration::from_secs(10), |m| {
                is_type(m, "subscribed")
            })
            .await;
        }
        clients.push(ws);
    }
    let secs = 3.0;
    let counts: Vec<u32> =
        futures_util::future::join_all(clients.into_iter().map(|ws| count_frames(ws, secs))).await;
    let (all, at_30, at_10) = (counts[0], counts[1], counts[2]);
    // The session's 30 frames a second, less what load here costs it.
    assert!(all as f64 >= 0.6 * 30.0 * secs, "{all} frames in {secs} s");
    // A cap at the session's own rate lets (almost) every frame through:
    // frames a little early for it are not dropped.
    assert!(
        at_30 as f64 >= 0.9 * all as f64,
        "max_fps 30 got {at_30} of the session's {all} frames"
    );
    // A cap below it holds: at most one frame per interval (and the one
    // half an interval early the start allows), and not far fewer.
    assert!(
        at_10 as f64 <= 10.0 * secs + 1.5,
        "max_fps 10 got {at_10} frames in {secs} s"
    );
    assert!(
        at_10 as f64 >= 0.8 * (10.0 * secs).min(all as f64 / 3.0),
        "max_fps 10 got {at_10} frames in {secs} s (the session sent {all})"
    );
    let _ = client
        .delete(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await;
}
