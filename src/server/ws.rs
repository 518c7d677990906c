//! The WebSocket stream of a session (protocol: `api/stream.md`).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::sync::broadcast::error::RecvError;

use super::json::parse_body;
use super::{ApiError, AppState};
use crate::io::frame_codec;
use crate::session::{Control, Frame, Session};

/// Version of the stream protocol (hello, messages, binary frame).
pub const PROTOCOL: u32 = 1;

/// Close code when the server shuts down ("going away").
const CLOSE_GOING_AWAY: u16 = 1001;
/// Close code when the session has ended or was deleted.
const CLOSE_NORMAL: u16 = 1000;
/// Close code for a client message over the size limit.
const CLOSE_TOO_BIG: u16 = 1009;

/// What a client may subscribe to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum FieldName {
    Positions,
    StrainEnergy,
    Observables,
}

/// `{"type": "subscribe", ...}`: which frames to receive: every n-th, at
/// most `max_fps` a second, with these fields.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SubscribeMessage {
    #[serde(rename = "type")]
    _type: String,
    #[serde(default)]
    every: Option<u32>,
    #[serde(default)]
    max_fps: Option<f64>,
    #[serde(default)]
    fields: Option<Vec<FieldName>>,
}

/// `{"type": "control", "id": ..., "control": {...}}`: a control operation;
/// the answer echoes `id`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControlMessage {
    #[serde(rename = "type")]
    _type: String,
    #[serde(default)]
    id: Option<Value>,
    control: Control,
}

/// Messages from a client.
#[derive(Debug)]
enum ClientMessage {
    Subscribe(SubscribeMessage),
    Control(ControlMessage),
}

/// Parse a client message: its `type` first, then the message as that type
/// (so errors keep their field path and position).
fn parse_client_message(text: &str) -> Result<ClientMessage, ApiError> {
    let head: serde_json::Map<String, Value> = parse_body(text)?;
    let invalid = |message: String| {
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", message).with_field("type")
    };
    match head.get("type") {
        Some(Value::String(t)) if t == "subscribe" => {
            parse_body(text).map(ClientMessage::Subscribe)
        }
        Some(Value::String(t)) if t == "control" => parse_body(text).map(ClientMessage::Control),
        Some(Value::String(t)) => Err(invalid(format!(
            "type: unknown message type {t:?}; expected \"subscribe\" or \"control\""
        ))),
        Some(other) => Err(invalid(format!("type: must be a string, got {other}"))),
        None => Err(invalid("type: is required but missing".into())),
    }
}

#[derive(Debug, Clone)]
struct Subscription {
    every: u64,
    min_interval: Duration,
    /// The cap as the client gave it, for the answer.
    max_fps: Option<f64>,
    positions: bool,
    strain: bool,
    observables: bool,
}

impl Default for Subscription {
    fn default() -> Self {
        Self {
            every: 1,
            min_interval: Duration::ZERO,
            max_fps: None,
            positions: true,
            strain: true,
            observables: true,
        }
    }
}

fn origin_allowed(headers: &HeaderMap, allowed: &[String]) -> bool {
    let Some(origin) = headers.get(header::ORIGIN).and_then(|o| o.to_str().ok()) else {
        return true; // not a browser: no Origin header
    };
    if allowed
        .iter()
        .any(|a| a == "*" || a.eq_ignore_ascii_case(origin))
    {
        return true;
    }
    let host = headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    let bare = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
        .unwrap_or("");
    !host.is_empty() && bare.eq_ignore_ascii_case(host)
}

/// `GET /api/v1/sessions/{id}/stream`: upgrade to the stream.
pub async fn stream(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Response {
    let Some(session) = state.registry.get(&id) else {
        return ApiError::not_found(format!("no session {id}"))
            .with_field("id")
            .into_response();
    };
    if !origin_allowed(&headers, &state.allowed_origins) {
        return ApiError::new(
            StatusCode::FORBIDDEN,
            "forbidden_origin",
            "this origin may not open the stream; start the server with --allow-origin to allow it",
        )
        .into_response();
    }
    let upgrade = match upgrade {
        Ok(u) => u,
        Err(e) => {
            return ApiError::new(
                StatusCode::BAD_REQUEST,
                "not_websocket",
                format!("expected a WebSocket upgrade: {e}"),
            )
            .into_response();
        }
    };
    let limit = state.registry.limits.max_clients_per_session;
    let joined = session
        .clients
        .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
            (n < limit).then_some(n + 1)
        });
    if joined.is_err() {
        return ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "limit_reached",
            format!("session {id} already has {limit} clients, the limit"),
        )
        .into_response();
    }
    session.touch();
    // The protocol layer takes up to 4x the limit so that a message over the
    // limit gets a proper close (1009) from `client`, not a dropped socket.
    let max = state.registry.limits.max_ws_message_bytes.saturating_mul(4);
    upgrade
        .max_message_size(max)
        .max_frame_size(max)
        .on_upgrade(move |socket| client(socket, session, state))
        .into_response()
}

/// Leaves the client counts right however the connection ends.
struct ClientGuard {
    session: Arc<Session>,
    state: AppState,
}

impl Drop for ClientGuard {
    fn drop(&mut self) {
        self.session.clients.fetch_sub(1, Ordering::AcqRel);
        self.session.touch();
        self.state
            .registry
            .counters
            .ws_clients
            .fetch_sub(1, Ordering::AcqRel);
    }
}

fn text(v: &Value) -> Message {
    Message::Text(Utf8Bytes::from(v.to_string()))
}

fn error_message(e: &ApiError, id: Option<&Value>) -> Message {
    let mut v = json!({ "type": "error", "code": e.code, "message": e.message });
    if let Some(f) = &e.field {
        v["field"] = json!(f);
    }
    if let Some(id) = id {
        v["id"] = id.clone();
    }
    text(&v)
}

fn hello(session: &Session) -> Value {
    let live = session.live();
    let triangles: Vec<u32> = live.triangles.iter().flatten().copied().collect();
    json!({
        "type": "hello",
        "protocol": PROTOCOL,
        "session": session.id,
        "mode": session.mode,
        "grid": { "nx": session.nx, "ny": session.ny },
        "particles": session.particles(),
        "triangles": triangles,
        "pinned": live.pinned,
        "broken_springs": live.broken_springs,
        "status": live.status,
        "step": live.step,
        "spec": session.spec,
        "frame": { "magic": "TLRF", "version": frame_codec::VERSION, "header_bytes": frame_codec::HEADER_LEN },
    })
}

async fn client(socket: WebSocket, session: Arc<Session>, state: AppState) {
    state
        .registry
        .counters
        .ws_clients
        .fetch_add(1, Ordering::AcqRel);
    let _guard = ClientGuard {
        session: Arc::clone(&session),
        state: state.clone(),
    };
    let (mut tx, mut rx) = socket.split();
    let mut frames = session.subscribe_frames();
    let mut events = session.subscribe_events();
    let mut shutdown = state.shutdown.clone();
    let mut sub = Subscription::default();
    if tx.send(text(&hello(&session))).await.is_err() {
        return;
    }
    // The current frame, if any, right away.
    frames.mark_changed();
    let (mut last_seq, mut last_sent) = (None::<u64>, Instant::now() - Duration::from_secs(1));
    let counters = &state.registry.counters;
    loop {
        tokio::select! {
            changed = frames.changed() => {
                if changed.is_err() {
                    // The worker ended and is gone.
                    let live = session.live();
                    let _ = tx.send(text(&json!({"type": "status", "status": live.status, "step": live.step, "reason": live.reason}))).await;
                    let _ = tx.send(Message::Close(Some(CloseFrame { code: CLOSE_NORMAL, reason: "session ended".into() }))).await;
                    return;
                }
                let Some(frame) = frames.borrow_and_update().clone() else { continue };
                if let Some(prev) = last_seq && frame.seq > prev + 1 {
                    counters.frames_dropped.fetch_add(frame.seq - prev - 1, Ordering::Relaxed);
                }
                if frame.seq % sub.every != 0 || last_sent.elapsed() < sub.min_interval {
                    last_seq = Some(frame.seq);
                    continue;
                }
                last_seq = Some(frame.seq);
                last_sent = Instant::now();
                if send_frame(&mut tx, &frame, &sub).await.is_err() {
                    return;
                }
                counters.frames_sent.fetch_add(1, Ordering::Relaxed);
            }
            event = events.recv() => {
                let msg = match event {
                    Ok(e) => serde_json::to_value(&e).unwrap_or(Value::Null),
                    Err(RecvError::Lagged(n)) => json!({"type": "error", "code": "lagged", "message": format!("skipped {n} events")}),
                    Err(RecvError::Closed) => continue,
                };
                if tx.send(text(&msg)).await.is_err() {
                    return;
                }
            }
            incoming = rx.next() => {
                let Some(Ok(msg)) = incoming else { return };
                let limit = state.registry.limits.max_ws_message_bytes;
                let size = match &msg {
                    Message::Text(t) => t.len(),
                    Message::Binary(b) => b.len(),
                    _ => 0,
                };
                if size > limit {
                    let reason = format!("message of {size} bytes is over the limit of {limit}");
                    let _ = tx.send(Message::Close(Some(CloseFrame { code: CLOSE_TOO_BIG, reason: reason.into() }))).await;
                    return;
                }
                let reply = match msg {
                    Message::Text(t) => handle_text(&session, &mut sub, t.as_str()).await,
                    Message::Binary(_) => Some(error_message(&ApiError::new(StatusCode::BAD_REQUEST, "binary_not_accepted", "send JSON text messages"), None)),
                    Message::Close(_) => return,
                    Message::Ping(_) | Message::Pong(_) => None,
                };
                if let Some(r) = reply && tx.send(r).await.is_err() {
                    return;
                }
            }
            _ = shutdown.changed() => {
                let _ = tx.send(Message::Close(Some(CloseFrame { code: CLOSE_GOING_AWAY, reason: "server shutting down".into() }))).await;
                return;
            }
        }
    }
}

async fn send_frame<S>(tx: &mut S, frame: &Frame, sub: &Subscription) -> Result<(), axum::Error>
where
    S: SinkExt<Message, Error = axum::Error> + Unpin,
{
    let mut fields = 0;
    if sub.positions {
        fields |= frame_codec::POSITIONS;
    }
    if sub.strain {
        fields |= frame_codec::STRAIN_ENERGY;
    }
    if fields != 0 {
        let bytes = frame_codec::encode(
            frame.step,
            frame.time,
            &frame.positions,
            &frame.strain_energy,
            fields,
        );
        tx.send(Message::Binary(bytes.into())).await?;
    }
    if sub.observables {
        let mut v = serde_json::to_value(frame.observables).unwrap_or(Value::Null);
        v["type"] = json!("observables");
        tx.send(text(&v)).await?;
    }
    Ok(())
}

async fn handle_text(session: &Session, sub: &mut Subscription, t: &str) -> Option<Message> {
    let msg = match parse_client_message(t) {
        Ok(m) => m,
        Err(e) => return Some(error_message(&e, None)),
    };
    match msg {
        ClientMessage::Subscribe(SubscribeMessage {
            every,
            max_fps,
            fields,
            ..
        }) => {
            if let Some(n) = every {
                if n == 0 {
                    let e = ApiError::new(
                        StatusCode::UNPROCESSABLE_ENTITY,
                        "invalid_value",
                        "every: must be at least 1, got 0",
                    )
                    .with_field("every");
                    return Some(error_message(&e, None));
                }
                sub.every = u64::from(n);
            }
            if let Some(f) = max_fps {
                if !(f.is_finite() && f > 0.0) {
                    let e = ApiError::new(
                        StatusCode::UNPROCESSABLE_ENTITY,
                        "invalid_value",
                        format!("max_fps: must be above 0, got {f}"),
                    )
                    .with_field("max_fps");
                    return Some(error_message(&e, None));
                }
                sub.min_interval = Duration::from_secs_f64(1.0 / f);
                sub.max_fps = Some(f);
            }
            if let Some(fs) = fields {
                sub.positions = fs.contains(&FieldName::Positions);
                sub.strain = fs.contains(&FieldName::StrainEnergy);
                sub.observables = fs.contains(&FieldName::Observables);
            }
            let names: Vec<&str> = [
                sub.positions.then_some("positions"),
                sub.strain.then_some("strain_energy"),
                sub.observables.then_some("observables"),
            ]
            .into_iter()
            .flatten()
            .collect();
            Some(text(&json!({
                "type": "subscribed",
                "every": sub.every,
                "max_fps": sub.max_fps,
                "fields": names,
            })))
        }
        ClientMessage::Control(ControlMessage { id, control, .. }) => {
            match session.control(control).await {
                Ok(ack) => {
                    let mut v = json!({ "type": "ack", "op": ack.op, "step": ack.step, "status": ack.status });
                    if let Some(id) = id {
                        v["id"] = id;
                    }
                    Some(text(&v))
                }
                Err(e) => Some(error_message(&ApiError::from(e), id.as_ref())),
            }
        }
    }
}
