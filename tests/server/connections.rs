//! Connection hygiene on a real `telar serve`: 200 slowloris connections
//! (headers a line at a time, never finished) are all closed by the
//! header timeout while `/healthz` answers throughout; a keep-alive
//! connection idle past the timeout is closed; past `--max-connections` a
//! new connection gets a 503 and is closed, and the open ones carry on.

use crate::common;

use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Open a connection that sends one more header line every 300 ms and
/// never ends its headers; how long after opening the server closed it.
async fn slowloris(addr: String) -> Duration {
    let opened = Instant::now();
    let mut s = TcpStream::connect(&addr).await.expect("connect");
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n")
        .await
        .expect("write");
    let mut buf = [0u8; 512];
    let mut n = 0u32;
    loop {
        tokio::select! {
            r = s.read(&mut buf) => match r {
                Ok(0) | Err(_) => return opened.elapsed(),
                Ok(_) => {}
            },
            () = tokio::time::sleep(Duration::from_millis(300)) => {
                n += 1;
                if s.write_all(format!("x-slow-{n}: 1\r\n").as_bytes()).await.is_err() {
                    return opened.elapsed();
                }
            }
        }
        assert!(opened.elapsed() < Duration::from_secs(20), "never closed");
    }
}

/// A whole `GET /healthz` on `s`; the status line of the answer.
async fn healthz_on(s: &mut TcpStream) -> String {
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .await
        .expect("write");
    let mut buf = vec![0u8; 4096];
    let n = tokio::time::timeout(Duration::from_secs(5), s.read(&mut buf))
        .await
        .expect("an answer within 5 s")
        .expect("read");
    String::from_utf8_lossy(&buf[..n])
        .lines()
        .next()
        .unwrap_or_default()
        .to_string()
}

/// Read until the peer closes; everything it sent.
async fn read_to_close(s: &mut TcpStream, limit: Duration) -> (String, Duration) {
    let t = Instant::now();
    let mut all = Vec::new();
    let mut buf = [0u8; 1024];
    loop {
        match tokio::time::timeout(limit, s.read(&mut buf)).await {
            Err(_) => panic!("still open after {limit:?}"),
            Ok(Ok(0)) | Ok(Err(_)) => break,
            Ok(Ok(n)) => all.extend_from_slice(&buf[..n]),
        }
    }
    (String::from_utf8_lossy(&all).into_owned(), t.elapsed())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_slowloris_connections_are_closed_while_healthz_answers() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &["--header-timeout", "2"]);
    let _child = common::Guard(child);
    let addr = base.trim_start_matches("http://").to_string();
    let attackers: Vec<_> = (0..200)
        .map(|_| tokio::spawn(slowloris(addr.clone())))
        .collect();
    // /healthz answers throughout, each on a fresh connection, within the
    // 2 s request timeout (the 200 connections open at once at the start).
    let client = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .build()
        .expect("client");
    let start = Instant::now();
    let mut answered = 0;
    while start.elapsed() < Duration::from_secs(3) {
        let t = Instant::now();
        let r = client
            .get(format!("{base}/healthz"))
            .timeout(Duration::from_secs(2))
            .send()
            .await
            .expect("/healthz answers while 200 connections stall");
        assert_eq!(r.status(), 200, "after {:?}", t.elapsed());
        answered += 1;
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert!(answered >= 10, "{answered}");
    for a in attackers {
        let closed = a.await.expect("join");
        assert!(
            closed >= Duration::from_millis(1500) && closed < Duration::from_secs(5),
            "a slowloris connection closed after {closed:?} (header timeout 2 s)"
        );
    }
    // An idle keep-alive connection is closed by the same timer.
    let mut s = TcpStream::connect(&addr).await.expect("connect");
    assert_eq!(healthz_on(&mut s).await, "HTTP/1.1 200 OK");
    let (_, idle) = read_to_close(&mut s, Duration::from_secs(10)).await;
    assert!(
        idle >= Duration::from_millis(1500) && idle < Duration::from_secs(5),
        "idle keep-alive closed after {idle:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn past_the_connection_cap_a_new_connection_gets_503_and_the_others_carry_on() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server_with(data.path(), &["--max-connections", "8"]);
    let _child = common::Guard(child);
    let addr = base.trim_start_matches("http://").to_string();
    let mut open = Vec::new();
    for _ in 0..8 {
        let mut s = TcpStream::connect(&addr).await.expect("connect");
        assert_eq!(healthz_on(&mut s).await, "HTTP/1.1 200 OK");
        open.push(s);
    }
    let mut ninth = TcpStream::connect(&addr).await.expect("the kernel accepts");
    let (answer, _) = read_to_close(&mut ninth, Duration::from_secs(5)).await;
    assert!(
        answer.starts_with("HTTP/1.1 503"),
        "refused with 503: {answer:?}"
    );
    let body = answer.split("\r\n\r\n").nth(1).expect("a body");
    let v: serde_json::Value = serde_json::from_str(body).expect("JSON error");
    assert_eq!(v["error"]["code"], "limit_reached", "{v}");
    // The open ones are undisturbed.
    for s in &mut open {
        assert_eq!(healthz_on(s).await, "HTTP/1.1 200 OK");
    }
    // A place freed is a place taken.
    drop(open.pop());
    let start = Instant::now();
    loop {
        let mut s = TcpStream::connect(&addr).await.expect("connect");
        s.write_all(b"GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
            .await
            .expect("write");
        let (answer, _) = read_to_close(&mut s, Duration::from_secs(5)).await;
        if answer.starts_with("HTTP/1.1 200") {
            let refused: u64 = answer
                .lines()
                .find_map(|l| l.strip_prefix("telar_connections_refused_total "))
                .and_then(|n| n.trim().parse().ok())
                .expect("the refused counter");
            assert!(refused >= 1, "the refusal is counted: {answer}");
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the freed place is taken again"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}
