//! The WebSocket stream of a session (protocol: `api/stream.md`).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::watch;

use super::json_body::parse_body;
use super::{ApiError, AppState, ws_close};
use crate::io::frame_codec;
use crate::session::{Control, Event, Frame, Session};

/// Version of the stream protocol (hello, messages, binary frame).
pub const PROTOCOL: u32 = 1;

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
    if !super::guard::origin_allowed(&headers, &state.allowed_origins) {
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
        self.state.registry.counters.ws_clients.dec();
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
        "extent": session.extent,
        "triangles": triangles,
        "pinned": live.pinned,
        "broken_springs": live.broken_springs,
        "status": live.status,
        "step": live.step,
        "spec": session.spec,
        "frame": { "magic": "TLRF", "version": frame_codec::VERSION, "header_bytes": frame_codec::HEADER_LEN },
    })
}

/// Why the stream of one client ended.
#[derive(Debug)]
enum Stop {
    /// The connection is gone, or the client closed it: nothing more to send.
    Gone,
    /// Send this close frame, then end.
    Close(CloseFrame),
    /// The client did not keep up (a message not taken, or a ping not
    /// answered, within the send timeout): counted, then closed (1008).
    Slow(String),
}

/// The sending half, each message taken within the send timeout.
struct Outbox {
    tx: SplitSink<WebSocket, Message>,
    timeout: Duration,
}

impl Outbox {
    async fn send(&mut self, msg: Message) -> Result<(), Stop> {
        match tokio::time::timeout(self.timeout, self.tx.send(msg)).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(_)) => Err(Stop::Gone),
            Err(_) => Err(Stop::Slow(format!(
                "the client took no message for {} s",
                self.timeout.as_secs_f64()
            ))),
        }
    }

    /// Send what the WebSocket layer has queued (the reply to a close).
    async fn flush(&mut self) {
        let _ = tokio::time::timeout(self.timeout, self.tx.flush()).await;
    }

    /// Send a close frame, waiting at most `wait` for the socket to take it.
    async fn close(&mut self, frame: CloseFrame, wait: Duration) {
        let _ = tokio::time::timeout(wait, self.tx.send(Message::Close(Some(frame)))).await;
    }
}

/// Sleep until `at`, or for ever when there is no `at`.
async fn sleep_until(at: Option<tokio::time::Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

async fn client(socket: WebSocket, session: Arc<Session>, state: AppState) {
    let counters = &state.registry.counters;
    counters.ws_clients.inc();
    let _guard = ClientGuard {
        session: Arc::clone(&session),
        state: state.clone(),
    };
    let limits = &state.registry.limits;
    let (tx, mut rx) = socket.split();
    let mut out = Outbox {
        tx,
        timeout: limits.ws_send_timeout,
    };
    let mut frames = session.subscribe_frames();
    // The latest frame this client has seen (sent or skipped by its
    // subscription), for counting the frames it never saw.
    let mut last_seq = None::<u64>;
    let stop = run(
        &mut out,
        &mut rx,
        &session,
        &state,
        &mut frames,
        &mut last_seq,
    )
    .await;
    match stop {
        Stop::Gone => {}
        Stop::Close(frame) => out.close(frame, limits.ws_send_timeout).await,
        Stop::Slow(reason) => {
            // The frames published since the last one this client saw were
            // skipped for it, as a slow client's are.
            let latest = frames.borrow().as_ref().map(|f| f.seq);
            if let (Some(prev), Some(latest)) = (last_seq, latest)
                && latest > prev
            {
                counters.frames_dropped.inc_by(latest - prev);
            }
            tracing::info!(session = %session.id, %reason, "closing a slow WebSocket client");
            // Its socket may take nothing more: the close frame gets out
            // only if the client reads again within a second.
            let wait = limits.ws_send_timeout.min(Duration::from_secs(1));
            out.close(ws_close::frame(ws_close::POLICY, reason), wait)
                .await;
            counters.ws_slow_clients_closed.inc();
        }
    }
}

/// Stream the session to one client until something ends it.
async fn run(
    out: &mut Outbox,
    rx: &mut SplitStream<WebSocket>,
    session: &Session,
    state: &AppState,
    frames: &mut watch::Receiver<Option<Arc<Frame>>>,
    last_seq: &mut Option<u64>,
) -> Stop {
    let limits = &state.registry.limits;
    let counters = &state.registry.counters;
    let mut events = session.subscribe_events();
    let mut shutdown = state.shutdown.clone();
    let mut sub = Subscription::default();
    if let Err(stop) = out.send(text(&hello(session))).await {
        return stop;
    }
    // The current frame, if any, right away.
    frames.mark_changed();
    // When the next frame is due under `max_fps`: a frame may come up to
    // half an interval early (frames arrive with some jitter around the
    // session's own rate); each one sent moves it an interval on, from
    // when it was due or from now if later, so the long-run rate never
    // passes `max_fps` and an idle spell earns no burst.
    let mut due = Instant::now();
    // The last status event sent, so the final one is not sent twice.
    let mut last_status: Option<Value> = None;
    let period = limits.ws_ping_interval;
    let mut ping = tokio::time::interval_at(tokio::time::Instant::now() + period, period);
    ping.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    // The ping awaiting its pong: its payload and when the pong is due.
    let mut pending_ping: Option<(Bytes, tokio::time::Instant)> = None;
    let mut pings = 0u64;
    loop {
        let pong_due = pending_ping.as_ref().map(|p| p.1);
        let sent = tokio::select! {
            changed = frames.changed() => {
                if changed.is_err() {
                    // The worker ended and is gone: its last status, in the
                    // event's own shape, unless that event was just sent.
                    let live = session.live();
                    let status = Event::Status { status: live.status, step: live.step, reason: live.reason };
                    let status = serde_json::to_value(&status).unwrap_or(Value::Null);
                    if last_status.as_ref().map(|s| &s["status"]) != Some(&status["status"])
                        && let Err(stop) = out.send(text(&status)).await
                    {
                        return stop;
                    }
                    return Stop::Close(ws_close::frame(ws_close::NORMAL, "session ended"));
                }
                let Some(frame) = frames.borrow_and_update().clone() else { continue };
                if let Some(prev) = *last_seq && frame.seq > prev + 1 {
                    counters.frames_dropped.inc_by(frame.seq - prev - 1);
                }
                *last_seq = Some(frame.seq);
                let now = Instant::now();
                if frame.seq % sub.every != 0 || now + sub.min_interval / 2 < due {
                    continue;
                }
                due = due.max(now) + sub.min_interval;
                let sent = send_frame(out, &frame, &sub).await;
                if sent.is_ok() {
                    counters.frames_sent.inc();
                }
                sent
            }
            event = events.recv() => {
                let msg = match event {
                    Ok(e) => serde_json::to_value(&e).unwrap_or(Value::Null),
                    Err(RecvError::Lagged(n)) => json!({"type": "error", "code": "lagged", "message": format!("skipped {n} events")}),
                    Err(RecvError::Closed) => continue,
                };
                if msg["type"] == "status" {
                    last_status = Some(msg.clone());
                }
                out.send(text(&msg)).await
            }
            incoming = rx.next() => {
                let msg = match incoming {
                    Some(Ok(msg)) => msg,
                    Some(Err(e)) => {
                        return ws_close::for_read_error(e, limits.max_ws_message_bytes)
                            .map_or(Stop::Gone, Stop::Close);
                    }
                    None => return Stop::Gone,
                };
                let limit = limits.max_ws_message_bytes;
                let size = match &msg {
                    Message::Text(t) => t.len(),
                    Message::Binary(b) => b.len(),
                    _ => 0,
                };
                if size > limit {
                    let reason = format!("message of {size} bytes is over the limit of {limit}");
                    return Stop::Close(ws_close::frame(ws_close::TOO_BIG, reason));
                }
                let reply = match msg {
                    Message::Text(t) => handle_text(session, &mut sub, t.as_str()).await,
                    Message::Binary(_) => Some(error_message(&ApiError::new(StatusCode::BAD_REQUEST, "binary_not_accepted", "send JSON text messages"), None)),
                    Message::Close(_) => {
                        // The WebSocket layer has queued the reply (an echo,
                        // or 1002 for a close code that may not be sent).
                        out.flush().await;
                        return Stop::Gone;
                    }
                    Message::Pong(payload) => {
                        if pending_ping.as_ref().is_some_and(|p| p.0 == payload) {
                            pending_ping = None;
                        }
                        None
                    }
                    Message::Ping(_) => None,
                };
                match reply {
                    Some(r) => out.send(r).await,
                    None => Ok(()),
                }
            }
            _ = ping.tick() => {
                if pending_ping.is_some() {
                    continue;
                }
                pings += 1;
                let payload = Bytes::copy_from_slice(&pings.to_be_bytes());
                let sent = out.send(Message::Ping(payload.clone())).await;
                pending_ping = Some((payload, tokio::time::Instant::now() + limits.ws_send_timeout));
                sent
            }
            _ = sleep_until(pong_due) => {
                return Stop::Slow(format!(
                    "no pong within {} s of a ping",
                    limits.ws_send_timeout.as_secs_f64()
                ));
            }
            _ = shutdown.changed() => {
                return Stop::Close(ws_close::frame(ws_close::GOING_AWAY, "server shutting down"));
            }
        };
        if let Err(stop) = sent {
            return stop;
        }
    }
}

async fn send_frame(out: &mut Outbox, frame: &Frame, sub: &Subscription) -> Result<(), Stop> {
    let mut fields = 0;
    if sub.positions {
        fields |= frame_codec::POSITIONS;
    }
    if sub.strain {
        fields |= frame_codec::STRAIN_ENERGY;
    }
    if let Some(binary) = binary_frame(frame, fields) {
        out.send(binary).await?;
    }
    if sub.observables {
        out.send(observables_message(frame)).await?;
    }
    Ok(())
}

/// Both fields of the binary frame: the default subscription's.
const BOTH_FIELDS: u16 = frame_codec::POSITIONS | frame_codec::STRAIN_ENERGY;

/// The binary message of `frame` with `fields`, none for no field. With
/// both fields it is the frame the simulation thread encoded, shared by
/// every such client (`Bytes` are counted references, not copies); with
/// one field it is encoded for this client.
fn binary_frame(frame: &Frame, fields: u16) -> Option<Message> {
    match fields {
        0 => None,
        BOTH_FIELDS => Some(Message::Binary(frame.encoded.clone())),
        _ => Some(Message::Binary(
            frame_codec::encode(
                frame.step,
                frame.time,
                &frame.positions,
                &frame.strain_energy,
                fields,
            )
            .into(),
        )),
    }
}

/// The `observables` message, encoded once on the simulation thread and
/// shared by every client.
fn observables_message(frame: &Frame) -> Message {
    match Utf8Bytes::try_from(frame.observables_json.clone()) {
        Ok(t) => Message::Text(t),
        // Not reached: the text was made from a `String`.
        Err(_) => {
            let mut v = serde_json::to_value(frame.observables).unwrap_or(Value::Null);
            v["type"] = json!("observables");
            text(&v)
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::Observables;

    fn frame() -> Frame {
        let o = Observables {
            step: 42,
            time: 0.125,
            kinetic: 1.5,
            elastic: 0.25,
            gravitational: -2.0,
            mechanical: -0.25,
            dissipated_drag: 0.0,
            dissipated_damper: 0.0,
            wind_work: 0.0,
            dissipated_limit: 0.0,
            dissipated_tearing: 0.0,
            energy_balance: 0.0,
            mean_separation: 0.1,
            max_strain: 0.0,
            strain_p95: 0.0,
            broken_springs: 0,
            cg_iterations: 0,
            force_internal: [0.0; 3],
            force_external: [0.0; 3],
            force_net: [0.0; 3],
            pin_reaction: [0.0; 3],
            wind_velocity: [0.0; 3],
            repulsion: 0.0,
            dissipated_contact: 0.0,
            contacts: 0,
            self_pairs: 0,
        };
        Frame::new(7, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], vec![0.5, 0.25], o, 0)
    }

    fn binary(m: Option<Message>) -> Bytes {
        match m {
            Some(Message::Binary(b)) => b,
            other => panic!("expected a binary message, got {other:?}"),
        }
    }

    /// Clients with both fields (the default) are sent the bytes encoded
    /// on the simulation thread, not a copy; one field gets its own frame.
    #[test]
    fn the_default_subscription_shares_the_encoded_frame() {
        let f = frame();
        let a = binary(binary_frame(&f, BOTH_FIELDS));
        let b = binary(binary_frame(&f, BOTH_FIELDS));
        assert_eq!(a.as_ptr(), f.encoded.as_ptr(), "shared, not copied");
        assert_eq!(b.as_ptr(), f.encoded.as_ptr(), "shared, not copied");
        let both = frame_codec::decode(&a).expect("decodes");
        assert_eq!((both.step, both.time, both.count), (42, 0.125, 2));
        assert_eq!(both.positions.as_deref(), Some(&f.positions[..]));
        assert_eq!(both.strain_energy.as_deref(), Some(&f.strain_energy[..]));

        let p = binary(binary_frame(&f, frame_codec::POSITIONS));
        assert_ne!(p.as_ptr(), f.encoded.as_ptr());
        let p = frame_codec::decode(&p).expect("decodes");
        assert_eq!(p.positions.as_deref(), Some(&f.positions[..]));
        assert_eq!(p.strain_energy, None);
        let s = binary(binary_frame(&f, frame_codec::STRAIN_ENERGY));
        let s = frame_codec::decode(&s).expect("decodes");
        assert_eq!(
            (s.positions, s.strain_energy),
            (None, Some(vec![0.5, 0.25]))
        );
        assert!(binary_frame(&f, 0).is_none());
    }

    /// The `observables` message is the text encoded once, shared.
    #[test]
    fn the_observables_message_is_shared() {
        let f = frame();
        let Message::Text(t) = observables_message(&f) else {
            panic!("expected a text message");
        };
        assert_eq!(
            t.as_ptr(),
            f.observables_json.as_ptr(),
            "shared, not copied"
        );
        let v: Value = serde_json::from_str(t.as_str()).expect("JSON");
        assert_eq!(v["type"], "observables");
        assert_eq!(v["step"], 42);
        assert_eq!(v["kinetic"], 1.5);
    }
}
