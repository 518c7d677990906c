//! Clients that stop reading, or stop answering pings, are closed after
//! `--ws-send-timeout` and counted; their places are freed, so the idle
//! reaper can stop the session; clients that keep up stay.

use crate::common;
use crate::common::ws_raw;

use std::time::{Duration, Instant};

use common::metric;
use futures_util::StreamExt;
use ws_raw::{CLOSE, PING, RawWs};

/// Poll `GET /metrics` until `name` reaches `at_least`, within `limit`;
/// the time it took.
async fn metric_reaches(
    client: &reqwest::Client,
    base: &str,
    name: &str,
    at_least: f64,
    limit: Duration,
) -> Duration {
    let start = Instant::now();
    loop {
        let v = metric(client, base, name).await;
        if v >= at_least {
            return start.elapsed();
        }
        assert!(
            start.elapsed() < limit,
            "{name} is {v} after {limit:?}, expected at least {at_least}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_never_reads_is_closed_counted_and_its_session_reaped() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (mut child, base) = common::spawn_server_with(
        data.path(),
        &[
            "--ws-send-timeout",
            "1",
            "--idle-timeout",
            "1",
            "--max-clients",
            "1",
        ],
    );
    let addr = base.trim_start_matches("http://").to_string();
    let client = reqwest::Client::new();
    // 64 x 64 particles: frames of 64 KiB, 30 a second, into a socket that
    // buffers a few KiB.
    let id = ws_raw::realtime_session(&client, &base, 64, 30.0).await;
    let url = format!("{base}/api/v1/sessions/{id}");
    assert_eq!(
        metric(&client, &base, "telar_frames_dropped_total").await,
        0.0
    );

    let connected = Instant::now();
    let mut stalled = RawWs::connect(&addr, &id, Some(4096)).await;
    // It holds the session's only place while the server waits on it.
    let second =
        tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/sessions/{id}/stream")).await;
    match second {
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => assert_eq!(r.status(), 429),
        other => panic!("a second client gets 429 while the first holds the place: {other:?}"),
    }

    // Closed once a send has waited 1 s, and counted.
    let waited = metric_reaches(
        &client,
        &base,
        "telar_ws_slow_clients_closed_total",
        1.0,
        Duration::from_secs(15),
    )
    .await;
    let since_connect = connected.elapsed();
    assert!(
        since_connect >= Duration::from_secs(1),
        "closed {since_connect:?} after connecting, before the 1 s deadline"
    );
    assert!(
        waited < Duration::from_secs(15),
        "closed within the deadline and the socket's buffers"
    );
    // The frames published while it blocked, and never sent, count as
    // dropped.
    let dropped = metric(&client, &base, "telar_frames_dropped_total").await;
    assert!(dropped > 0.0, "telar_frames_dropped_total is {dropped}");
    // Its place is freed as it ends.
    let deadline = Instant::now() + Duration::from_secs(2);
    while metric(&client, &base, "telar_websocket_clients").await != 0.0 {
        assert!(Instant::now() < deadline, "its place is freed");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // The server ended the connection: reading now gets what the buffers
    // held, then the end.
    assert!(
        stalled.ends_within(Duration::from_secs(10)).await,
        "the stalled connection was closed by the server"
    );

    // No one holds the session now: the idle reaper stops it (it looks
    // every 5 s; the idle timeout is 1 s).
    let start = Instant::now();
    loop {
        let r = client.get(&url).send().await.expect("get");
        if r.status() == 404 {
            break;
        }
        assert_eq!(r.status(), 200);
        let v: serde_json::Value = r.json().await.expect("json");
        assert_eq!(v["clients"], 0, "{v}");
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the session is reaped once idle: {v}"
        );
        // Asking about the session is activity too: look less often than
        // the idle timeout.
        tokio::time::sleep(Duration::from_millis(1500)).await;
    }
    let _ = child.kill();
    let _ = child.wait();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_answers_no_ping_is_closed_with_1008_and_one_that_does_stays() {
    let _serial = common::SERIAL.lock().await;
    let data = tempfile::tempdir().expect("tempdir");
    let (mut child, base) = common::spawn_server_with(
        data.path(),
        &["--ws-send-timeout", "1", "--ws-ping-interval", "1"],
    );
    let addr = base.trim_start_matches("http://").to_string();
    let client = reqwest::Client::new();
    let id = ws_raw::realtime_session(&client, &base, 4, 10.0).await;

    // A client that reads everything (pings included) and answers none.
    let started = Instant::now();
    let mut mute = RawWs::connect(&addr, &id, None).await;
    // A client that reads, and so answers the pings (tungstenite does).
    let (mut polite, _) =
        tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/sessions/{id}/stream"))
            .await
            .expect("connect");

    let reader = tokio::spawn(async move {
        let mut frames = 0u32;
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            match tokio::time::timeout(Duration::from_millis(200), polite.next()).await {
                Ok(Some(Ok(tokio_tungstenite::tungstenite::Message::Binary(_)))) => frames += 1,
                Ok(Some(Ok(tokio_tungstenite::tungstenite::Message::Close(c)))) => {
                    panic!("the client that answers pings was closed: {c:?}")
                }
                Ok(Some(Ok(_))) | Err(_) => {}
                Ok(other) => panic!("the client that answers pings lost its stream: {other:?}"),
            }
        }
        frames
    });

    let ping = mute
        .next_of(PING, Duration::from_secs(5))
        .await
        .expect("a ping");
    assert!(ping.fin && ping.payload.len() <= 125, "{ping:?}");
    let (code, reason) = mute
        .next_of(CLOSE, Duration::from_secs(5))
        .await
        .expect("a close frame, not 1006")
        .close();
    let after = started.elapsed();
    assert_eq!(code, 1008, "{reason}");
    assert!(reason.contains("pong"), "{reason}");
    assert!(
        after >= Duration::from_secs(2),
        "closed after the first ping (1 s) and its deadline (1 s more), not {after:?} after connecting"
    );
    assert!(mute.ends_within(Duration::from_secs(5)).await);
    assert_eq!(
        metric(&client, &base, "telar_ws_slow_clients_closed_total").await,
        1.0
    );

    // The other one was pinged at least four times over 5 s, kept
    // streaming and was never closed.
    let frames = reader.await.expect("reader");
    assert!(frames >= 20, "{frames} frames in 5 s at 10 a second");
    assert_eq!(
        metric(&client, &base, "telar_ws_slow_clients_closed_total").await,
        1.0
    );
    // Gone with its task: its place is freed.
    let deadline = Instant::now() + Duration::from_secs(5);
    while metric(&client, &base, "telar_websocket_clients").await != 0.0 {
        assert!(Instant::now() < deadline, "every place is freed");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let _ = child.kill();
    let _ = child.wait();
}
