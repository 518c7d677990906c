//! TLS: `telar serve --tls-cert --tls-key` with a certificate made at test
//! time (rcgen), a client that checks it (rustls with only that
//! certificate as its root) creates a session over HTTPS and reads its
//! frames over `wss://`; a client that does not trust the certificate
//! fails the handshake, and plain HTTP gets no answer.

use std::sync::Arc;

use futures_util::StreamExt;
use rustls::pki_types::{CertificateDer, ServerName};
use serde_json::Value;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;

use crate::common;

#[allow(deprecated)]
fn connector(roots: rustls::RootCertStore) -> tokio_rustls::TlsConnector {
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .expect("versions")
        .with_root_certificates(roots)
        .with_no_client_auth();
    tokio_rustls::TlsConnector::from(Arc::new(config))
}

async fn tls(
    c: &tokio_rustls::TlsConnector,
    port: u16,
) -> std::io::Result<tokio_rustls::client::TlsStream<TcpStream>> {
    let tcp = TcpStream::connect(("127.0.0.1", port)).await?;
    let name = ServerName::try_from("localhost").expect("name");
    c.connect(name, tcp).await
}

/// One HTTP/1.1 request over TLS: the status and the JSON body.
async fn https(
    c: &tokio_rustls::TlsConnector,
    port: u16,
    method: &str,
    path: &str,
    body: &Value,
) -> (u16, Value) {
    let mut s = tls(c, port).await.expect("TLS");
    let body = body.to_string();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: localhost:{port}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).await.expect("write");
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out).await;
    let text = String::from_utf8_lossy(&out);
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .expect("a status line");
    let json = text
        .split_once("\r\n\r\n")
        .and_then(|(_, b)| serde_json::from_str(b).ok())
        .unwrap_or(Value::Null);
    (status, json)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_stream_over_wss_to_a_client_that_checks_the_certificate() {
    let made =
        rcgen::generate_simple_self_signed(vec!["localhost".to_string()]).expect("a certificate");
    let dir = tempfile::tempdir().expect("tempdir");
    let (cert, key) = (dir.path().join("cert.pem"), dir.path().join("key.pem"));
    std::fs::write(&cert, made.cert.pem()).expect("cert");
    std::fs::write(&key, made.key_pair.serialize_pem()).expect("key");
    let data = tempfile::tempdir().expect("tempdir");
    let (cert_s, key_s) = (cert.to_string_lossy(), key.to_string_lossy());
    let (child, base) =
        common::spawn_server_with(data.path(), &["--tls-cert", &cert_s, "--tls-key", &key_s]);
    let _child = common::Guard(child);
    assert!(base.starts_with("https://"), "{base}");
    let port: u16 = base
        .rsplit(':')
        .next()
        .expect("port")
        .parse()
        .expect("port");

    let mut roots = rustls::RootCertStore::empty();
    roots
        .add(CertificateDer::from(made.cert.der().to_vec()))
        .expect("root");
    let trusting = connector(roots);
    let body = common::tiny_session();
    let (status, v) = https(&trusting, port, "POST", "/api/v1/sessions", &body).await;
    assert_eq!(status, 201, "{v}");
    let id = v["id"].as_str().expect("id").to_string();

    let stream = tls(&trusting, port).await.expect("TLS");
    let url = format!("wss://localhost:{port}/api/v1/sessions/{id}/stream");
    let (mut ws, _) = tokio_tungstenite::client_async(url, stream)
        .await
        .expect("the WebSocket over TLS");
    let frame = tokio::time::timeout(std::time::Duration::from_secs(20), async {
        while let Some(m) = ws.next().await {
            if let Message::Binary(b) = m.expect("message") {
                return telar::io::frame_codec::decode(&b).expect("a frame");
            }
        }
        panic!("the stream ended without a frame");
    })
    .await
    .expect("a frame within 20 s");
    assert_eq!(frame.positions.expect("positions").len(), 25 * 3);

    // A client that does not trust it stops at the handshake.
    let doubting = connector(rustls::RootCertStore::empty());
    let e = tls(&doubting, port)
        .await
        .expect_err("an untrusted certificate");
    assert!(e.to_string().to_lowercase().contains("certificate"), "{e}");
    // Plain HTTP gets no HTTP answer.
    let mut plain = TcpStream::connect(("127.0.0.1", port)).await.expect("tcp");
    plain
        .write_all(b"GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .await
        .expect("write");
    let mut out = Vec::new();
    let _ = tokio::time::timeout(
        std::time::Duration::from_secs(5),
        plain.read_to_end(&mut out),
    )
    .await;
    assert!(
        !out.starts_with(b"HTTP/1.1 200"),
        "{:?}",
        String::from_utf8_lossy(&out)
    );
}
