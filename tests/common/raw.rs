//! HTTP/1.1 over a raw TCP socket, for requests no HTTP client would send
//! as written: any `Host`, undecodable paths, unknown methods.
#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// An answer: status, headers (names in lower case), body.
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl Answer {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// The body as JSON (`Null` if it is not JSON).
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.body).unwrap_or(serde_json::Value::Null)
    }

    /// Problems of an error answer against `status`/`code`: the status, a
    /// JSON content type, the `{"error": {"code", "message"}}` shape.
    pub fn error_problems(&self, status: u16, code: &str) -> Vec<String> {
        let mut wrong = Vec::new();
        if self.status != status {
            wrong.push(format!("status {}, want {status}", self.status));
        }
        if !self
            .header("content-type")
            .is_some_and(|c| c.starts_with("application/json"))
        {
            wrong.push(format!("content type {:?}", self.header("content-type")));
        }
        let v = self.json();
        if v["error"]["code"] != code {
            wrong.push(format!("code {}, want {code:?}", v["error"]["code"]));
        }
        if v["error"]["message"].as_str().is_none_or(str::is_empty) {
            wrong.push("no message".into());
        }
        wrong
    }
}

/// Send `method path` to `addr` with `headers` (each `Name: value`) and
/// `body`; `Host` is the address unless `headers` has one. The connection
/// is closed after the answer.
pub fn request(addr: &str, method: &str, path: &str, headers: &[&str], body: &[u8]) -> Answer {
    let mut s = TcpStream::connect(addr).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(20)))
        .expect("timeout");
    let mut head = format!("{method} {path} HTTP/1.1\r\n");
    if !headers
        .iter()
        .any(|h| h.to_ascii_lowercase().starts_with("host:"))
    {
        head.push_str(&format!("Host: {addr}\r\n"));
    }
    for h in headers {
        head.push_str(h);
        head.push_str("\r\n");
    }
    if !body.is_empty() {
        head.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    head.push_str("Connection: close\r\n\r\n");
    s.write_all(head.as_bytes()).expect("write");
    s.write_all(body).expect("write body");
    let mut raw = Vec::new();
    // A WebSocket upgrade that succeeds keeps the socket open: read what
    // comes until the head is complete, then stop.
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                raw.extend_from_slice(&buf[..n]);
                if raw.starts_with(b"HTTP/1.1 101") && find(&raw, b"\r\n\r\n").is_some() {
                    break;
                }
            }
            Err(e) => panic!("{method} {path}: read: {e}"),
        }
    }
    parse(&raw)
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn parse(raw: &[u8]) -> Answer {
    let end = find(raw, b"\r\n\r\n").expect("a whole answer head");
    let head = String::from_utf8_lossy(&raw[..end]);
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|c| c.parse().ok())
        .expect("status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let rest = &raw[end + 4..];
    let chunked = headers
        .iter()
        .any(|(n, v)| n == "transfer-encoding" && v.contains("chunked"));
    let body = if chunked {
        dechunk(rest)
    } else {
        rest.to_vec()
    };
    Answer {
        status,
        headers,
        body: String::from_utf8_lossy(&body).into_owned(),
    }
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = find(b, b"\r\n") {
        let size =
            usize::from_str_radix(String::from_utf8_lossy(&b[..eol]).trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        let start = eol + 2;
        out.extend_from_slice(&b[start..(start + size).min(b.len())]);
        b = &b[(start + size + 2).min(b.len())..];
    }
    out
}
