//! REST routes under `/api/v1`, health and metrics. The table in
//! [`routes`] is the router; `tests/server/openapi.rs` checks it against
//! `api/openapi.yaml`.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::Router;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{MethodRouter, delete, get, post, put};
use serde::Serialize;
use serde_json::{Value, json};

use super::auth::Who;
use super::json_body::{ApiJson, body_text, parse_body};
use super::offload::blocking;
use super::replica::ReplicaView;
use super::{ApiError, AppState, cache_route, equilibrium_route, runs_route, studies, ws};
use crate::session::run_log;
use crate::session::{
    Ack, Control, CreateRequest, DragTo, ForkRequest, GridPoint, Live, Mode, ReplayRequest,
    RestoreRequest, Session, WindChange,
};

/// Every route: method, path, handler. The router is built from this table.
pub fn routes() -> Vec<(&'static str, &'static str, MethodRouter<AppState>)> {
    vec![
        ("get", "/", get(super::assets::index)),
        ("get", "/static/{name}", get(super::assets::file)),
        ("get", "/healthz", get(healthz)),
        ("get", "/readyz", get(readyz)),
        ("get", "/metrics", get(super::metrics::metrics)),
        ("get", "/api/v1/replica", get(replica)),
        ("get", "/api/v1/sessions", get(list_sessions)),
        ("post", "/api/v1/sessions", post(create_session)),
        ("get", "/api/v1/sessions/{id}", get(get_session)),
        ("delete", "/api/v1/sessions/{id}", delete(delete_session)),
        ("post", "/api/v1/sessions/{id}/pause", post(pause)),
        ("post", "/api/v1/sessions/{id}/resume", post(resume)),
        ("post", "/api/v1/sessions/{id}/reset", post(reset)),
        ("put", "/api/v1/sessions/{id}/wind", put(wind)),
        ("post", "/api/v1/sessions/{id}/pins", post(pin)),
        (
            "delete",
            "/api/v1/sessions/{id}/pins/{i}/{j}",
            delete(unpin),
        ),
        ("post", "/api/v1/sessions/{id}/drag", post(drag)),
        (
            "delete",
            "/api/v1/sessions/{id}/drag/{i}/{j}",
            delete(release),
        ),
        ("get", "/api/v1/sessions/{id}/frame", get(frame)),
        ("post", "/api/v1/sessions/{id}/fork", post(fork_session)),
        ("post", "/api/v1/sessions/{id}/ticket", post(ticket)),
        (
            "post",
            "/api/v1/sessions/{id}/restore",
            post(restore_session),
        ),
        ("get", "/api/v1/sessions/{id}/files/{name}", get(file)),
        ("get", "/api/v1/sessions/{id}/stream", get(ws::stream)),
        (
            "post",
            "/api/v1/equilibrium",
            post(equilibrium_route::equilibrium),
        ),
        ("get", "/api/v1/runs", get(runs_route::list)),
        ("get", "/api/v1/runs/{id}", get(runs_route::get_one)),
        (
            "get",
            "/api/v1/runs/{id}/files/{name}",
            get(runs_route::file),
        ),
        (
            "get",
            "/api/v1/runs/{id}/cache/{name}",
            get(cache_route::cache),
        ),
        ("get", "/api/v1/studies", get(studies::list)),
        ("post", "/api/v1/studies", post(studies::create)),
        ("get", "/api/v1/studies/{id}", get(studies::get_one)),
        ("delete", "/api/v1/studies/{id}", delete(studies::delete)),
        (
            "get",
            "/api/v1/studies/{id}/files/{name}",
            get(studies::file),
        ),
    ]
}

pub fn router() -> Router<AppState> {
    let mut r = Router::new();
    for (_, path, handler) in routes() {
        r = r.route(path, handler);
    }
    r.fallback(|| async { ApiError::not_found("no such route") })
        .method_not_allowed_fallback(|| async {
            ApiError::new(
                StatusCode::METHOD_NOT_ALLOWED,
                "method_not_allowed",
                "this route does not take that method",
            )
        })
}

fn session(state: &AppState, id: &str) -> Result<Arc<Session>, ApiError> {
    let s = state
        .registry
        .get(id)
        .ok_or_else(|| ApiError::not_found(format!("no session {id}")).with_field("id"))?;
    s.touch();
    Ok(s)
}

/// A session as the API shows it.
#[derive(Debug, Serialize)]
pub struct SessionView {
    pub id: String,
    pub mode: Mode,
    pub speed: f64,
    pub fps: f64,
    /// The worker threads it steps on.
    pub threads: usize,
    pub nx: usize,
    pub ny: usize,
    pub particles: usize,
    pub clients: usize,
    pub recording: bool,
    /// The stream's path on this replica.
    pub stream: String,
    /// The replica that holds the session (null for a server alone).
    pub replica: Option<String>,
    /// The session's absolute URL on its replica, when the replica
    /// advertises its address.
    pub url: Option<String>,
    /// The stream's absolute URL (`ws://` or `wss://`) on its replica, when
    /// the replica advertises its address.
    pub stream_url: Option<String>,
    /// The session this one replays.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay_of: Option<String>,
    /// The session this one was forked from, and at which step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fork_of: Option<Value>,
    /// The session whose checkpoint this one was restored from, and its step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restore_of: Option<Value>,
    /// A realtime session's estimate, made when it was created, of whether
    /// it keeps up (absent for a batch session).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realtime_estimate: Option<crate::session::RealtimeEstimate>,
    /// What the client should know: a realtime session that cannot keep
    /// up says so here.
    pub warnings: Vec<String>,
    #[serde(flatten)]
    pub live: Live,
}

fn view(state: &AppState, s: &Session) -> SessionView {
    let path = format!("/api/v1/sessions/{}", s.id);
    let base = state.replica.advertise_url.as_deref();
    let ws_base = base.map(|b| {
        b.strip_prefix("https://").map_or_else(
            || format!("ws://{}", b.trim_start_matches("http://")),
            |rest| format!("wss://{rest}"),
        )
    });
    SessionView {
        id: s.id.clone(),
        mode: s.mode,
        speed: s.speed,
        fps: s.fps,
        threads: s.threads,
        nx: s.nx,
        ny: s.ny,
        particles: s.particles(),
        clients: s.clients.load(Ordering::Relaxed),
        recording: s.recording.is_some(),
        stream: format!("{path}/stream"),
        replica: state.replica.name.clone(),
        url: base.map(|b| format!("{b}{path}")),
        stream_url: ws_base.map(|b| format!("{b}{path}/stream")),
        replay_of: s.replay_of.clone(),
        fork_of: s
            .fork_of
            .as_ref()
            .map(|(id, step)| json!({ "id": id, "at_step": step, "from_step": s.fork_from_step })),
        restore_of: s
            .restore_of
            .as_ref()
            .map(|(id, step)| json!({ "id": id, "step": step })),
        realtime_estimate: s.realtime_estimate.clone(),
        warnings: s
            .realtime_estimate
            .as_ref()
            .and_then(|e| e.warning())
            .into_iter()
            .collect(),
        live: s.live(),
    }
}

async fn healthz() -> Json<Value> {
    Json(json!({ "status": "ok" }))
}

async fn readyz(State(state): State<AppState>) -> Response {
    if state.registry.is_shutting_down() {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "shutting_down",
            "the server is shutting down",
        )
        .into_response()
    } else {
        Json(json!({ "status": "ready" })).into_response()
    }
}

/// This replica's name, address and load, for its peers and for clients.
async fn replica(State(state): State<AppState>) -> Json<ReplicaView> {
    Json(ReplicaView {
        name: state.replica.name.clone(),
        url: state.replica.advertise_url.clone(),
        sessions: state.registry.list().len(),
        studies: state.studies.list().len(),
        ready: !state.registry.is_shutting_down(),
    })
}

async fn list_sessions(State(state): State<AppState>, Who(who): Who) -> Json<Value> {
    let v: Vec<SessionView> = state
        .registry
        .list()
        .iter()
        .filter(|s| who.may_see(&s.owner))
        .map(|s| view(&state, s))
        .collect();
    Json(json!({ "sessions": v }))
}

/// A new session from a spec, or (`{"replay": ID}`) a replay of one.
async fn create_session(
    State(state): State<AppState>,
    Who(who): Who,
    req: axum::extract::Request,
) -> Result<(StatusCode, Json<SessionView>), ApiError> {
    let text = body_text(req, &state).await?;
    let is_replay = serde_json::from_str::<Value>(&text).is_ok_and(|v| v.get("replay").is_some());
    let registry = Arc::clone(&state.registry);
    let s = if is_replay {
        let req: ReplayRequest = parse_body(&text)?;
        blocking(move || registry.replay(req, &who)).await??
    } else {
        let req: CreateRequest = parse_body(&text)?;
        blocking(move || registry.create(req, &who)).await??
    };
    Ok((StatusCode::CREATED, Json(view(&state, &s))))
}

/// A new live session from session `id`'s state at a step.
async fn fork_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Who(who): Who,
    ApiJson(req): ApiJson<ForkRequest>,
) -> Result<(StatusCode, Json<SessionView>), ApiError> {
    let registry = Arc::clone(&state.registry);
    let s = blocking(move || registry.fork(&id, req, &who)).await??;
    Ok((StatusCode::CREATED, Json(view(&state, &s))))
}

/// A new live session from session `id`'s newest checkpoint.
async fn restore_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Who(who): Who,
    ApiJson(req): ApiJson<RestoreRequest>,
) -> Result<(StatusCode, Json<SessionView>), ApiError> {
    let registry = Arc::clone(&state.registry);
    let s = blocking(move || registry.restore(&id, req, &who)).await??;
    Ok((StatusCode::CREATED, Json(view(&state, &s))))
}

/// A single-use ticket to open session `id`'s stream from a browser.
async fn ticket(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Who(who): Who,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let s = session(&state, &id)?;
    let ticket = state.tickets.issue(&s.id, &who)?;
    Ok((
        StatusCode::CREATED,
        Json(json!({
            "ticket": ticket,
            "expires_in": super::auth::TICKET_LIFETIME.as_secs(),
            "stream": format!("/api/v1/sessions/{}/stream?ticket={ticket}", s.id),
        })),
    ))
}

async fn get_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<SessionView>, ApiError> {
    let s = session(&state, &id)?;
    Ok(Json(view(&state, &s)))
}

/// How long `DELETE` waits for a session's worker to stop before it
/// answers 202 (the place is freed when the worker has stopped).
const DELETE_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

async fn delete_session(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let s = state
        .registry
        .retire(&id)
        .ok_or_else(|| ApiError::not_found(format!("no session {id}")).with_field("id"))?;
    let (registry, retired) = (Arc::clone(&state.registry), Arc::clone(&s));
    let stopping = tokio::task::spawn_blocking(move || registry.finish_retiring(&retired));
    let stopped = tokio::time::timeout(DELETE_WAIT, stopping).await.is_ok();
    let live = s.live();
    Ok(if stopped {
        Json(json!({ "id": id, "status": live.status, "step": live.step })).into_response()
    } else {
        (
            StatusCode::ACCEPTED,
            Json(json!({ "id": id, "status": "stopping", "step": live.step })),
        )
            .into_response()
    })
}

async fn control(state: &AppState, id: &str, c: Control) -> Result<Json<Ack>, ApiError> {
    Ok(Json(session(state, id)?.control(c).await?))
}

async fn pause(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Pause {}).await
}

async fn resume(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Resume {}).await
}

async fn reset(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Reset {}).await
}

async fn wind(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(b): ApiJson<WindChange>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Wind(b)).await
}

async fn pin(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(b): ApiJson<GridPoint>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Pin(b)).await
}

fn grid_index(i: &str, j: &str) -> Result<(u32, u32), ApiError> {
    let parse = |v: &str, name: &str| {
        v.parse::<u32>().map_err(|_| {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "bad_path",
                format!("{name}: must be a grid index (0 or more), got {v:?}"),
            )
            .with_field(name.to_string())
        })
    };
    Ok((parse(i, "i")?, parse(j, "j")?))
}

async fn unpin(
    State(state): State<AppState>,
    Path((id, i, j)): Path<(String, String, String)>,
) -> Result<Json<Ack>, ApiError> {
    let (i, j) = grid_index(&i, &j)?;
    control(&state, &id, Control::Unpin(GridPoint { i, j })).await
}

async fn drag(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(b): ApiJson<DragTo>,
) -> Result<Json<Ack>, ApiError> {
    control(&state, &id, Control::Drag(b)).await
}

async fn release(
    State(state): State<AppState>,
    Path((id, i, j)): Path<(String, String, String)>,
) -> Result<Json<Ack>, ApiError> {
    let (i, j) = grid_index(&i, &j)?;
    control(&state, &id, Control::Release(GridPoint { i, j })).await
}

async fn frame(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let s = session(&state, &id)?;
    let f = s
        .latest_frame()
        .ok_or_else(|| ApiError::not_found(format!("session {id} has no frame yet")))?;
    let positions: Vec<[f32; 3]> = f
        .positions
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(Json(json!({
        "step": f.step,
        "time": f.time,
        "positions": positions,
        "strain_energy": f.strain_energy,
        "observables": f.observables,
        "state_hash": crate::session::frame_hash(f.state_hash),
    })))
}

/// The files a recorded session may serve, by name (never a path from the
/// request); every session also serves its log.
const FILES: [&str; 3] = ["trajectory.xyz", "series.csv", "summary.json"];
const LOG_FILES: [&str; 3] = [run_log::REQUEST, run_log::CONTROLS, run_log::HASHES];

async fn file(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let s = session(&state, &id)?;
    if let Some(&name) = LOG_FILES.iter().find(|n| **n == name) {
        return super::file_download::send(&s.folder, &id, name).await;
    }
    let Some(&name) = FILES.iter().find(|n| **n == name) else {
        return Err(ApiError::not_found(format!(
            "no file {name:?}; the files are trajectory.xyz, series.csv and summary.json \
             (when it records) and {}",
            LOG_FILES.join(", ")
        ))
        .with_field("name"));
    };
    let dir = s
        .recording
        .clone()
        .ok_or_else(|| ApiError::not_found(format!("session {id} does not record")))?;
    if name == "summary.json" && !s.live().status.is_final() {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "not_ready",
            format!("summary.json is written when session {id} ends"),
        ));
    }
    super::file_download::send(&dir, &id, name).await
}
