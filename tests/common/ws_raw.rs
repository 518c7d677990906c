//! A WebSocket client on a raw TCP socket, for the stream tests that need
//! to break the protocol or to stop reading: it does the upgrade by hand,
//! writes frames built byte by byte and reads the server's frames.
#![allow(dead_code)]

use std::time::Duration;

use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpSocket, TcpStream};

pub const CONTINUATION: u8 = 0x0;
pub const TEXT: u8 = 0x1;
pub const CLOSE: u8 = 0x8;
pub const PING: u8 = 0x9;
pub const PONG: u8 = 0xA;
pub const FIN: u8 = 0x80;
pub const RSV1: u8 = 0x40;

/// A frame from the server.
#[derive(Debug)]
pub struct ServerFrame {
    pub fin: bool,
    pub opcode: u8,
    pub payload: Vec<u8>,
}

impl ServerFrame {
    /// The code and reason of a close frame.
    pub fn close(&self) -> (u16, String) {
        assert_eq!(self.opcode, CLOSE, "a close frame");
        assert!(self.payload.len() >= 2, "the close frame has a code");
        let code = u16::from_be_bytes([self.payload[0], self.payload[1]]);
        let reason = String::from_utf8(self.payload[2..].to_vec()).expect("a UTF-8 reason");
        (code, reason)
    }
}

/// One frame: `first` is the first byte (FIN, RSV and opcode bits),
/// masked with a fixed key when `masked`.
pub fn frame(first: u8, payload: &[u8], masked: bool) -> Vec<u8> {
    let mut out = vec![first];
    let mask_bit = if masked { 0x80 } else { 0 };
    match payload.len() {
        n if n < 126 => out.push(mask_bit | n as u8),
        n if n <= 0xFFFF => {
            out.push(mask_bit | 126);
            out.extend_from_slice(&(n as u16).to_be_bytes());
        }
        n => {
            out.push(mask_bit | 127);
            out.extend_from_slice(&(n as u64).to_be_bytes());
        }
    }
    if masked {
        let key = [0x37, 0xfa, 0x21, 0x3d];
        out.extend_from_slice(&key);
        out.extend(payload.iter().enumerate().map(|(i, b)| b ^ key[i % 4]));
    } else {
        out.extend_from_slice(payload);
    }
    out
}

/// A masked text frame of `text`.
pub fn text(text: &str) -> Vec<u8> {
    frame(FIN | TEXT, text.as_bytes(), true)
}

pub struct RawWs {
    pub tcp: TcpStream,
    /// Bytes read past the upgrade answer, not yet parsed.
    buf: Vec<u8>,
}

impl RawWs {
    /// Connect to `addr` and upgrade to session `id`'s stream; with
    /// `recv_buffer`, the socket's receive buffer is set that small first.
    pub async fn connect(addr: &str, id: &str, recv_buffer: Option<u32>) -> RawWs {
        let socket = TcpSocket::new_v4().expect("socket");
        if let Some(size) = recv_buffer {
            socket.set_recv_buffer_size(size).expect("SO_RCVBUF");
        }
        let mut tcp = socket
            .connect(addr.parse().expect("a socket address"))
            .await
            .expect("connect");
        let request = format!(
            "GET /api/v1/sessions/{id}/stream HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
             Sec-WebSocket-Version: 13\r\n\r\n"
        );
        tcp.write_all(request.as_bytes()).await.expect("write");
        let mut buf = Vec::new();
        let end = loop {
            if let Some(at) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
                break at + 4;
            }
            let mut chunk = [0u8; 1024];
            let n = tokio::time::timeout(Duration::from_secs(10), tcp.read(&mut chunk))
                .await
                .expect("the upgrade answer in time")
                .expect("read");
            assert!(n > 0, "the server answered the upgrade");
            buf.extend_from_slice(&chunk[..n]);
        };
        let head = String::from_utf8_lossy(&buf[..end]).to_string();
        assert!(head.starts_with("HTTP/1.1 101"), "upgrade refused: {head}");
        buf.drain(..end);
        RawWs { tcp, buf }
    }

    pub async fn send(&mut self, bytes: &[u8]) {
        self.tcp.write_all(bytes).await.expect("write a frame");
    }

    async fn fill(&mut self, want: usize) -> bool {
        while self.buf.len() < want {
            let mut chunk = vec![0u8; 64 * 1024];
            match self.tcp.read(&mut chunk).await {
                Ok(0) | Err(_) => return false,
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
            }
        }
        true
    }

    /// The next frame from the server, or `None` once the connection has
    /// ended.
    pub async fn next_frame(&mut self) -> Option<ServerFrame> {
        if !self.fill(2).await {
            return None;
        }
        let (b0, b1) = (self.buf[0], self.buf[1]);
        assert_eq!(b1 & 0x80, 0, "frames from the server are not masked");
        let (len, head) = match b1 & 0x7f {
            126 => {
                if !self.fill(4).await {
                    return None;
                }
                (u64::from(u16::from_be_bytes([self.buf[2], self.buf[3]])), 4)
            }
            127 => {
                if !self.fill(10).await {
                    return None;
                }
                let mut b = [0u8; 8];
                b.copy_from_slice(&self.buf[2..10]);
                (u64::from_be_bytes(b), 10)
            }
            n => (u64::from(n), 2),
        };
        let total = head + usize::try_from(len).expect("a frame that fits memory");
        if !self.fill(total).await {
            return None;
        }
        let payload = self.buf[head..total].to_vec();
        self.buf.drain(..total);
        Some(ServerFrame {
            fin: b0 & FIN != 0,
            opcode: b0 & 0x0f,
            payload,
        })
    }

    /// The next frame with `opcode` within `limit`, skipping the others;
    /// `None` if the connection ended first.
    pub async fn next_of(&mut self, opcode: u8, limit: Duration) -> Option<ServerFrame> {
        tokio::time::timeout(limit, async {
            loop {
                let f = self.next_frame().await?;
                if f.opcode == opcode {
                    return Some(f);
                }
            }
        })
        .await
        .unwrap_or_else(|_| panic!("a frame of opcode {opcode} within {limit:?}"))
    }

    /// The server's close frame: its code and reason. Fails if the
    /// connection ends without one (what a browser reports as 1006).
    pub async fn close_frame(&mut self) -> (u16, String) {
        self.next_of(CLOSE, Duration::from_secs(10))
            .await
            .expect("a close frame before the connection ended, not 1006")
            .close()
    }

    /// Read and drop everything until the connection ends; false if it is
    /// still open after `limit`.
    pub async fn ends_within(&mut self, limit: Duration) -> bool {
        tokio::time::timeout(limit, async { while self.next_frame().await.is_some() {} })
            .await
            .is_ok()
    }
}

/// A realtime session of an `n x n` cloth at `fps`, slowed down; its id.
pub async fn realtime_session(client: &reqwest::Client, base: &str, n: u32, fps: f64) -> String {
    let spec = super::live_spec(n);
    let r = client
        .post(format!("{base}/api/v1/sessions"))
        .json(&json!({ "spec": spec, "mode": "realtime", "speed": 0.05, "fps": fps }))
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201, "{:?}", r.text().await);
    let v: Value = r.json().await.expect("json");
    v["id"].as_str().expect("id").to_string()
}
