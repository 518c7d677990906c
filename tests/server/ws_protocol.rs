//! Every way a client can break the WebSocket protocol gets the close code
//! RFC 6455 asks for, with a reason, instead of a dropped connection
//! (1006): hand-built frames over a raw socket after a real upgrade.

use crate::common;
use crate::common::ws_raw;

use ws_raw::{CLOSE, CONTINUATION, FIN, PING, RSV1, RawWs, TEXT, frame, text};

/// The server's message size limit in these tests.
const LIMIT: usize = 1024;

/// A subscribe message padded with spaces to `len` bytes: valid JSON.
fn padded(len: usize) -> String {
    let msg = r#"{"type":"subscribe","every":1}"#;
    format!("{msg}{}", " ".repeat(len - msg.len()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_protocol_error_gets_its_close_code_and_a_reason() {
    let data = tempfile::tempdir().expect("tempdir");
    let limit = LIMIT.to_string();
    let (mut child, addr) =
        common::spawn_server_with(data.path(), &["--max-ws-message-bytes", &limit]);
    let addr = addr.trim_start_matches("http://").to_string();
    let base = format!("http://{addr}");
    let client = reqwest::Client::new();
    let id = ws_raw::realtime_session(&client, &base, 4, 5.0).await;

    // A fragmented text message whose parts are each under the limit but
    // add up to more than four times it.
    let part = vec![b' '; 2 * LIMIT];
    let mut fragmented = frame(TEXT, br#"{"type":"subscribe"}"#, true);
    for _ in 0..3 {
        fragmented.extend(frame(CONTINUATION, &part, true));
    }
    fragmented.extend(frame(FIN | CONTINUATION, &part, true));

    let cases: Vec<(&str, Vec<u8>, u16)> = vec![
        (
            "a text message that is not UTF-8",
            frame(FIN | TEXT, &[b'"', 0xff, 0xfe, b'"'], true),
            1007,
        ),
        (
            "a fragmented text message that is not UTF-8",
            [
                frame(TEXT, b"\"caf", true),
                frame(FIN | CONTINUATION, &[0xc3, 0x28, b'"'], true),
            ]
            .concat(),
            1007,
        ),
        (
            "an unmasked frame",
            frame(FIN | TEXT, br#"{"type":"subscribe"}"#, false),
            1002,
        ),
        (
            "RSV1 set",
            frame(FIN | RSV1 | TEXT, br#"{"type":"subscribe"}"#, true),
            1002,
        ),
        ("opcode 3", frame(FIN | 0x3, b"x", true), 1002),
        ("opcode 11", frame(FIN | 0xB, b"x", true), 1002),
        (
            "a continuation with no message begun",
            frame(FIN | CONTINUATION, b"x", true),
            1002,
        ),
        ("a fragmented ping", frame(PING, b"x", true), 1002),
        (
            "a ping of 126 bytes",
            frame(FIN | PING, &[7; 126], true),
            1002,
        ),
        (
            "close code 999",
            frame(FIN | CLOSE, &999u16.to_be_bytes(), true),
            1002,
        ),
        (
            "a close frame of one byte",
            frame(FIN | CLOSE, &[3], true),
            1002,
        ),
        (
            "a text message over the limit",
            text(&padded(LIMIT + 1)),
            1009,
        ),
        (
            "a text message over four times the limit",
            text(&padded(4 * LIMIT + 1)),
            1009,
        ),
        (
            "a frame header announcing a message of 1 GiB",
            [
                &[FIN | TEXT, 0x80 | 127][..],
                &(1u64 << 30).to_be_bytes(),
                &[1, 2, 3, 4],
            ]
            .concat(),
            1009,
        ),
        (
            "a fragmented message over four times the limit",
            fragmented,
            1009,
        ),
    ];
    for (what, bytes, want) in cases {
        let mut ws = RawWs::connect(&addr, &id, None).await;
        ws.send(&bytes).await;
        let (code, reason) = ws
            .next_of(CLOSE, std::time::Duration::from_secs(10))
            .await
            .unwrap_or_else(|| panic!("{what}: the connection ended with no close frame (1006)"))
            .close();
        assert_eq!(code, want, "{what}: closed with {code} {reason:?}");
        assert!(!reason.is_empty(), "{what}: the close has a reason");
        // The server ends the connection after its close frame.
        assert!(
            ws.ends_within(std::time::Duration::from_secs(5)).await,
            "{what}: the connection ends after the close"
        );
    }

    // A message at the limit is taken; a proper close is answered with the
    // same code.
    let mut ws = RawWs::connect(&addr, &id, None).await;
    ws.send(&text(&padded(LIMIT))).await;
    let answer = ws
        .next_of(TEXT, std::time::Duration::from_secs(10))
        .await
        .expect("an answer");
    let mut answers = vec![answer];
    while !String::from_utf8_lossy(&answers[answers.len() - 1].payload).contains("subscribed") {
        answers.push(
            ws.next_of(TEXT, std::time::Duration::from_secs(10))
                .await
                .expect("the subscribed answer"),
        );
    }
    let mut close = 1000u16.to_be_bytes().to_vec();
    close.extend_from_slice(b"bye");
    ws.send(&frame(FIN | CLOSE, &close, true)).await;
    assert_eq!(ws.close_frame().await, (1000, "bye".to_string()));

    // The server is still well and every place was freed.
    let v: serde_json::Value = client
        .get(format!("{base}/api/v1/sessions/{id}"))
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(v["status"], "running", "{v}");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
    while common::metric(&client, &base, "telar_websocket_clients").await != 0.0 {
        assert!(
            std::time::Instant::now() < deadline,
            "every client's place is freed"
        );
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    let _ = child.kill();
    let _ = child.wait();
}
