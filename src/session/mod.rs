//! Sessions as actors: each cloth steps on its own worker thread, owns its
//! [`Simulation`], takes commands on a bounded channel between steps, and
//! publishes frames latest-wins (a slow client skips frames; nothing
//! queues without bound) and events on a bounded broadcast (a client that
//! lags far behind is told so and skips ahead).
//!
//! [`Registry`] holds the sessions and the limits. Its lock is held only to
//! look up, insert or remove, never across an await or a blocking call.

pub mod checkpoints;
pub mod cluster_job;
mod cluster_studies;
pub mod counters;
mod frame;
pub mod realtime_estimate;
pub mod recovery;
pub mod retention;
pub mod run_log;
pub mod solves;
pub mod study_jobs;
mod worker;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tokio::sync::{broadcast, oneshot, watch};

pub use frame::{Event, Frame, Status, hex as frame_hash};

use crate::cloth::par::PARALLEL_MIN_PARTICLES;
use crate::cloth::{ClothSpec, Observables, Params, Simulation, SpecError};
use crate::store::{Principal, RunKind, RunQuery, RunRecord, Store};

pub use counters::Counters;
pub use realtime_estimate::RealtimeEstimate;

/// `who`'s `max_stored_bytes` quota against what its runs on `replica`
/// keep under `data_dir`.
pub fn check_stored(
    store: &Store,
    data_dir: &Path,
    replica: &str,
    who: &Principal,
) -> Result<(), SessionError> {
    let Some(max) = who.quotas.max_stored_bytes else {
        return Ok(());
    };
    let stored = stored_bytes(store, data_dir, replica, &who.owner)?;
    if stored >= max {
        return Err(SessionError::Quota {
            quota: "max_stored_bytes",
            message: format!(
                "this token's runs keep {stored} bytes here, its quota max_stored_bytes = {max}; \
                 delete some runs first"
            ),
        });
    }
    Ok(())
}

/// Bytes of the files that `owner`'s runs on `replica` keep under
/// `data_dir` (for its `max_stored_bytes` quota).
fn stored_bytes(
    store: &Store,
    data_dir: &Path,
    replica: &str,
    owner: &str,
) -> Result<u64, SessionError> {
    let q = RunQuery {
        owner: Some(owner.to_string()),
        replica: Some(replica.to_string()),
        limit: 100_000,
        ..RunQuery::default()
    };
    let rows = store
        .list(&q)
        .map_err(|e| SessionError::Store(e.to_string()))?;
    let mut total = 0;
    for dir in rows.iter().filter_map(|r| r.dir.as_ref()) {
        total += folder_bytes(&data_dir.join(dir));
    }
    Ok(total)
}

fn folder_bytes(dir: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => folder_bytes(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

/// Server limits. Every one is a command-line flag and an environment
/// variable of `telar serve`.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Sessions alive at once (running, paused or ended but not deleted).
    pub max_sessions: usize,
    /// Particles in one session.
    pub max_particles_per_session: usize,
    /// Particles over all live sessions.
    pub max_total_particles: usize,
    /// WebSocket clients of one session.
    pub max_clients_per_session: usize,
    /// Request body, bytes.
    pub max_body_bytes: usize,
    /// WebSocket message from a client, bytes.
    pub max_ws_message_bytes: usize,
    /// A session with no client and no request for this long is stopped
    /// (batch runs still in progress are spared).
    pub idle_timeout: Duration,
    /// Largest realtime speed factor.
    pub max_speed: f64,
    /// Equilibrium solves running at once (past it: 429).
    pub max_equilibrium_solves: usize,
    /// An equilibrium solve is stopped after this long and answered with
    /// the shape so far.
    pub equilibrium_timeout: Duration,
    /// A connection must send a request's headers within this long of
    /// opening or of its previous response (so this also closes idle
    /// keep-alive connections).
    pub header_timeout: Duration,
    /// Open connections, WebSocket streams included (past it new ones are
    /// answered 503 and closed).
    pub max_connections: usize,
    /// A WebSocket client whose socket takes no message for this long, or
    /// that answers no ping within it, is closed (1008).
    pub ws_send_timeout: Duration,
    /// How often the server pings each WebSocket client.
    pub ws_ping_interval: Duration,
    /// When sessions write checkpoints, and how many they keep.
    pub checkpoints: checkpoints::CheckpointPolicy,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 32,
            max_particles_per_session: 65_536,
            max_total_particles: 262_144,
            max_clients_per_session: 16,
            max_body_bytes: 1 << 20,
            max_ws_message_bytes: 64 << 10,
            idle_timeout: Duration::from_secs(600),
            max_speed: 100.0,
            max_equilibrium_solves: 2,
            equilibrium_timeout: Duration::from_secs(60),
            header_timeout: Duration::from_secs(10),
            max_connections: 1024,
            ws_send_timeout: Duration::from_secs(10),
            ws_ping_interval: Duration::from_secs(20),
            checkpoints: checkpoints::CheckpointPolicy::default(),
        }
    }
}

/// How a session steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Paced to the wall clock times `speed`, frames at `fps`.
    #[default]
    Realtime,
    /// As fast as possible for the spec's run length.
    Batch,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Realtime => "realtime",
            Mode::Batch => "batch",
        }
    }
}

/// The body of `POST /api/v1/sessions`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateRequest {
    pub spec: ClothSpec,
    #[serde(default)]
    pub mode: Mode,
    /// Realtime speed factor (simulated s per wall s). Default 1.
    #[serde(default = "one")]
    pub speed: f64,
    /// Realtime frames per second. Default 60.
    #[serde(default = "sixty")]
    pub fps: f64,
    /// Write trajectory.xyz, series.csv and summary.json to the session's
    /// folder: every frame of a batch session, a frame every
    /// `record_interval` of a realtime one. Default false.
    #[serde(default)]
    pub record: bool,
    /// Worker threads for stepping, 1 to 16. Default: by size
    /// ([`threads_for`]), one below 4096 particles and this server's
    /// cores (at most 16) from there up.
    #[serde(default)]
    pub threads: Option<usize>,
    /// A realtime session that cannot keep up (its realtime estimate) is
    /// refused (422 `cannot_keep_up`) instead of made with a warning.
    /// Default false.
    #[serde(default)]
    pub strict_realtime: bool,
}

/// The body of `POST /api/v1/sessions` that replays a session.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayRequest {
    /// The id of the session to replay.
    pub replay: String,
    /// `batch` runs a realtime original's frames as fast as they go;
    /// `realtime` (the default for a realtime original) paces them.
    #[serde(default)]
    pub mode: Option<Mode>,
    /// Worker threads (the bits do not depend on them). Default: the
    /// original's.
    #[serde(default)]
    pub threads: Option<usize>,
}

/// The body of `POST /api/v1/sessions/{id}/fork`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForkRequest {
    /// A step at which the original published a frame.
    pub at_step: u64,
    /// Default: the original's.
    #[serde(default)]
    pub mode: Option<Mode>,
    #[serde(default)]
    pub speed: Option<f64>,
    #[serde(default)]
    pub fps: Option<f64>,
    #[serde(default)]
    pub threads: Option<usize>,
}

/// The body of `POST /api/v1/sessions/{id}/restore`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestoreRequest {
    /// Default: the original's.
    #[serde(default)]
    pub mode: Option<Mode>,
    #[serde(default)]
    pub speed: Option<f64>,
    #[serde(default)]
    pub fps: Option<f64>,
    #[serde(default)]
    pub threads: Option<usize>,
}

/// How a replay compares with its original so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ReplayCheck {
    /// The original's frames.
    pub expected: usize,
    /// Frames compared.
    pub checked: usize,
    /// Frames whose step or state hash differ.
    pub mismatched: usize,
    /// The step of the first that differs.
    pub first_mismatch: Option<u64>,
}

fn one() -> f64 {
    1.0
}
fn sixty() -> f64 {
    60.0
}

/// The threads a session of `particles` steps on when its request names
/// none: one below [`PARALLEL_MIN_PARTICLES`] (where a second thread costs
/// more than it saves, and the step runs as one task anyway), else every
/// core of this machine, at most [`MAX_THREADS`].
pub fn threads_for(particles: usize) -> usize {
    if particles < PARALLEL_MIN_PARTICLES {
        1
    } else {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, MAX_THREADS)
    }
}

/// The most worker threads a session may ask for.
pub const MAX_THREADS: usize = 16;

/// A change of the wind: any of its velocity (m/s), viscosity (kg/s) and
/// gusts on or off (`PUT .../wind` and the stream's `wind` operation).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindChange {
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
    #[serde(default)]
    pub viscosity: Option<f64>,
    #[serde(default)]
    pub gusts: Option<bool>,
}

/// A particle by its grid indices (pin, unpin, release).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridPoint {
    pub i: u32,
    pub j: u32,
}

/// Pull particle (i, j) toward `target` (m) until released.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DragTo {
    pub i: u32,
    pub j: u32,
    pub target: [f64; 3],
}

/// A live control operation, applied between steps. REST routes and the
/// stream build the same values, and the worker checks them in one place
/// (by the spec's own rules).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Control {
    // Empty struct variants, not unit ones: serde's `deny_unknown_fields`
    // does not reach a unit variant of an internally tagged enum, and
    // `{"op": "pause", "extra": 1}` must be refused like any other.
    Pause {},
    Resume {},
    Reset {},
    Wind(WindChange),
    Pin(GridPoint),
    Unpin(GridPoint),
    Drag(DragTo),
    Release(GridPoint),
}

impl Control {
    /// The operation's name.
    pub fn name(&self) -> &'static str {
        match self {
            Control::Pause {} => "pause",
            Control::Resume {} => "resume",
            Control::Reset {} => "reset",
            Control::Wind(_) => "wind",
            Control::Pin(_) => "pin",
            Control::Unpin(_) => "unpin",
            Control::Drag(_) => "drag",
            Control::Release(_) => "release",
        }
    }
}

/// The answer to a control operation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ack {
    pub op: &'static str,
    /// The step before which it took effect.
    pub step: u64,
    pub status: Status,
}

/// Why a session could not be created or controlled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    #[error("{0}")]
    InvalidSpec(SpecError),
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    #[error("{0}")]
    Limit(String),
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error("session {0} has ended ({1})")]
    Ended(String, &'static str),
    #[error("session {0} is busy: too many control operations waiting")]
    Busy(String),
    #[error("session {0} did not answer")]
    Gone(String),
    #[error("{0}")]
    NotFound(String),
    /// The run store failed (the session was not started).
    #[error("the run store: {0}")]
    Store(String),
    /// A restore found nothing to restore.
    #[error("{0}")]
    NoCheckpoint(String),
    /// A realtime session that cannot keep up, asked with
    /// `strict_realtime`.
    #[error("strict_realtime: {0}")]
    CannotKeepUp(String),
    /// One of the token's quotas (named) would be passed.
    #[error("{message}")]
    Quota {
        quota: &'static str,
        message: String,
    },
}

/// The request of a session that starts again from `o`'s log (a replay,
/// a fork, a restore), with the settings given in place of the original's; it does
/// not record.
fn again(
    o: run_log::LoggedRequest,
    mode: Option<Mode>,
    speed: Option<f64>,
    fps: Option<f64>,
    threads: Option<usize>,
) -> CreateRequest {
    CreateRequest {
        spec: o.spec,
        mode: mode.unwrap_or(o.mode),
        speed: speed.unwrap_or(o.speed),
        fps: fps.unwrap_or(o.fps),
        record: false,
        threads: Some(threads.unwrap_or(o.threads)),
        strict_realtime: false,
    }
}

/// How a session starts, beyond its request: the state (a snapshot; none:
/// the spec's initial state), the script it follows, where it comes from.
#[derive(Debug, Default)]
struct Launch {
    replay_of: Option<String>,
    fork_of: Option<(String, u64)>,
    /// A fork's: the step it catches up from.
    fork_of_from: Option<u64>,
    restore_of: Option<(String, u64)>,
    unpaced: bool,
    script: worker::Script,
    start: Option<Vec<u8>>,
    /// Who asks.
    who: Option<Principal>,
}

pub(crate) struct Command {
    control: Control,
    reply: oneshot::Sender<Result<Ack, SessionError>>,
}

/// What changes while a session runs (behind a short-held lock).
#[derive(Debug, Clone, Serialize)]
pub struct Live {
    pub status: Status,
    pub step: u64,
    /// s.
    pub time: f64,
    /// Simulated seconds per wall second over the last second or so.
    pub realtime_factor: f64,
    pub steps_per_second: f64,
    pub latest: Option<Observables>,
    pub reason: Option<String>,
    /// Flat indices of the particles held fixed.
    pub pinned: Vec<usize>,
    /// The render mesh's triangles now (fewer once the cloth tears); sent
    /// in a stream's `hello`, not in REST views.
    #[serde(skip)]
    pub triangles: Vec<[u32; 3]>,
    /// Springs broken so far (REST views have it in `latest`).
    #[serde(skip)]
    pub broken_springs: usize,
    /// A replay's or fork's agreement with its original.
    pub replay: Option<ReplayCheck>,
}

/// One session: its fixed facts and handles to its worker.
#[derive(Debug)]
pub struct Session {
    pub id: String,
    /// A realtime session's estimate, made when it was created.
    pub realtime_estimate: Option<RealtimeEstimate>,
    pub spec: ClothSpec,
    pub mode: Mode,
    /// The worker threads it steps on (asked, or by size: [`threads_for`]).
    pub threads: usize,
    pub speed: f64,
    pub fps: f64,
    pub nx: usize,
    pub ny: usize,
    /// The cloth's largest side at rest, m.
    pub extent: f64,
    /// Where its recording goes, if it records.
    pub recording: Option<PathBuf>,
    /// `DATA_DIR/sessions/<id>/`: its log (and recording).
    pub folder: PathBuf,
    /// The session it replays.
    pub replay_of: Option<String>,
    /// The session it was forked from, and the step.
    pub fork_of: Option<(String, u64)>,
    /// The step of the original's checkpoint (or start) a fork caught up
    /// from.
    pub fork_from_step: Option<u64>,
    /// The session whose checkpoint it was restored from, and the step.
    pub restore_of: Option<(String, u64)>,
    /// The id of the token that made it (empty without auth).
    pub owner: String,
    commands: SyncSender<Command>,
    frames: watch::Receiver<Option<Arc<Frame>>>,
    events: broadcast::Sender<Event>,
    live: Arc<Mutex<Live>>,
    stop: Arc<AtomicBool>,
    worker: Mutex<Option<JoinHandle<()>>>,
    /// WebSocket clients now.
    pub clients: AtomicUsize,
    last_seen: Mutex<Instant>,
    /// Deleted or reaped: no longer listed or found, but its place is held
    /// (it counts against the limits) until its worker has stopped.
    retiring: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Session {
    /// Particles in the cloth.
    pub fn particles(&self) -> usize {
        self.nx * self.ny
    }

    /// A copy of the changing state.
    pub fn live(&self) -> Live {
        lock(&self.live).clone()
    }

    /// The latest frame, if any yet.
    pub fn latest_frame(&self) -> Option<Arc<Frame>> {
        self.frames.borrow().clone()
    }

    /// A receiver of frames (latest wins).
    pub fn subscribe_frames(&self) -> watch::Receiver<Option<Arc<Frame>>> {
        self.frames.clone()
    }

    /// A receiver of events.
    pub fn subscribe_events(&self) -> broadcast::Receiver<Event> {
        self.events.subscribe()
    }

    /// Note activity (a request or a client), for the idle timeout.
    pub fn touch(&self) {
        *lock(&self.last_seen) = Instant::now();
    }

    /// Time since the last activity, if no client is connected.
    pub fn idle_for(&self) -> Option<Duration> {
        (self.clients.load(Ordering::Relaxed) == 0).then(|| lock(&self.last_seen).elapsed())
    }

    /// Send a control operation and wait for its answer.
    pub async fn control(&self, control: Control) -> Result<Ack, SessionError> {
        self.touch();
        let status = lock(&self.live).status;
        if status.is_final() {
            return Err(SessionError::Ended(self.id.clone(), status.name()));
        }
        let (reply, answer) = oneshot::channel();
        match self.commands.try_send(Command { control, reply }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => return Err(SessionError::Busy(self.id.clone())),
            Err(TrySendError::Disconnected(_)) => {
                return Err(SessionError::Ended(
                    self.id.clone(),
                    lock(&self.live).status.name(),
                ));
            }
        }
        match tokio::time::timeout(Duration::from_secs(10), answer).await {
            Ok(Ok(result)) => result,
            _ => Err(SessionError::Gone(self.id.clone())),
        }
    }

    /// Whether the worker thread has ended (or never started).
    pub fn is_stopped(&self) -> bool {
        lock(&self.worker)
            .as_ref()
            .is_none_or(JoinHandle::is_finished)
    }

    /// Ask the worker to stop and wait for it (it finishes its recording).
    pub fn stop_and_join(&self) {
        self.stop.store(true, Ordering::Release);
        let handle = lock(&self.worker).take();
        if let Some(h) = handle {
            let _ = h.join();
        }
    }
}

/// All sessions, the limits and the data directory.
#[derive(Debug)]
pub struct Registry {
    sessions: Mutex<HashMap<String, Arc<Session>>>,
    pub limits: Limits,
    pub data_dir: PathBuf,
    /// Put before every id: this replica's name and a dot, or nothing.
    id_prefix: String,
    /// The catalogue every session is a row of.
    pub store: Arc<Store>,
    /// Held while a session is created (see `launch`).
    creating: Mutex<()>,
    /// This replica's name in the catalogue (empty when alone).
    replica: String,
    pub counters: Counters,
    shutting_down: AtomicBool,
}

impl Registry {
    /// A registry whose ids are `{replica}.s{n}` (or `s{n}` alone), `n`
    /// from the store's counter, so never one used before.
    pub fn new(limits: Limits, data_dir: &Path, replica: Option<&str>, store: Arc<Store>) -> Self {
        Self {
            sessions: Mutex::new(HashMap::new()),
            limits,
            data_dir: data_dir.to_path_buf(),
            id_prefix: replica.map(|r| format!("{r}.")).unwrap_or_default(),
            store,
            creating: Mutex::new(()),
            replica: replica.unwrap_or_default().to_string(),
            counters: Counters::default(),
            shutting_down: AtomicBool::new(false),
        }
    }

    /// Validate a request against the spec rules and the limits, then
    /// start its worker.
    pub fn create(
        &self,
        req: CreateRequest,
        who: &Principal,
    ) -> Result<Arc<Session>, SessionError> {
        let how = Launch {
            who: Some(who.clone()),
            ..Launch::default()
        };
        self.launch(req, how)
    }

    /// That `who` may see session `id` (its catalogue row's owner), or the
    /// answer for one that does not exist.
    fn owned(&self, id: &str, who: &Principal) -> Result<(), SessionError> {
        let owner = match self.get(id) {
            Some(s) => Some(s.owner.clone()),
            None => self
                .store
                .get(id)
                .map_err(|e| SessionError::Store(e.to_string()))?
                .map(|r| r.owner),
        };
        match owner {
            Some(o) if !who.may_see(&o) => Err(SessionError::NotFound(format!(
                "no session {id} with a log on this server"
            ))),
            _ => Ok(()),
        }
    }

    /// Session `id`'s folder, if `id` can be one.
    fn folder_of(&self, id: &str, field: &str) -> Result<PathBuf, SessionError> {
        let safe = !id.is_empty()
            && id
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'-' || b == b'_')
            && !id.starts_with('.');
        if !safe {
            return Err(SessionError::Invalid {
                field: field.into(),
                message: format!("{id:?} is not a session id"),
            });
        }
        Ok(self.data_dir.join("sessions").join(id))
    }

    /// Read the log of session `id` (live or ended, on this server's data
    /// directory).
    fn original(&self, id: &str, field: &str) -> Result<run_log::Log, SessionError> {
        let dir = self.folder_of(id, field)?;
        if !dir.join(run_log::REQUEST).exists() {
            return Err(SessionError::NotFound(format!(
                "no session {id} with a log on this server"
            )));
        }
        run_log::read(&dir).map_err(|e| SessionError::Invalid {
            field: field.into(),
            message: format!("the log of {id} cannot be read: {e}"),
        })
    }

    /// The state session `id` started from, if not its spec's initial one
    /// (its `start.ckpt`).
    fn start_of(&self, id: &str, spec: &ClothSpec) -> Result<Option<Vec<u8>>, SessionError> {
        let Some(path) = checkpoints::start_of(&self.folder_of(id, "id")?) else {
            return Ok(None);
        };
        checkpoints::load(&path, spec)
            .map(|(_, body)| Some(body))
            .map_err(|e| SessionError::Invalid {
                field: "id".into(),
                message: format!("session {id} started from a checkpoint that cannot be read: {e}"),
            })
    }

    /// Replay session `req.replay`: its spec again (or the state it started
    /// from), its controls at their steps and frames, each frame's state
    /// hash compared with the original's; it ends with the original's last
    /// frame.
    pub fn replay(
        &self,
        req: ReplayRequest,
        who: &Principal,
    ) -> Result<Arc<Session>, SessionError> {
        self.owned(&req.replay, who)?;
        let log = self.original(&req.replay, "replay")?;
        let o = log.request;
        let unpaced = match (o.mode, req.mode) {
            (Mode::Realtime, Some(Mode::Batch)) => true,
            (Mode::Batch, Some(Mode::Realtime)) => {
                return Err(SessionError::Invalid {
                    field: "mode".into(),
                    message: "a batch session replays as batch (its frames are its recording's)"
                        .into(),
                });
            }
            _ => o.unpaced,
        };
        let start = self.start_of(&req.replay, &o.spec)?;
        // The original's pace: a batch replay of a realtime one is unpaced.
        let create = again(o, None, None, None, req.threads);
        let script = worker::Script {
            controls: log.controls.into(),
            expected: log.frames,
            catch_up: None,
            ends: true,
        };
        let launch = Launch {
            replay_of: Some(req.replay),
            unpaced,
            script,
            start,
            who: Some(who.clone()),
            ..Launch::default()
        };
        self.launch(create, launch)
    }

    /// Fork session `id` at step `req.at_step`: from the original's newest
    /// checkpoint before that frame (or the state it started from), its
    /// controls from there up to that frame, stepped unseen, then a live
    /// session of its own whose first frame is the original's at that step.
    pub fn fork(
        &self,
        id: &str,
        req: ForkRequest,
        who: &Principal,
    ) -> Result<Arc<Session>, SessionError> {
        self.owned(id, who)?;
        let log = self.original(id, "id")?;
        let Some(k) = log.frames.iter().position(|f| f.step == req.at_step) else {
            let steps: Vec<String> = log
                .frames
                .iter()
                .take(5)
                .map(|f| f.step.to_string())
                .collect();
            return Err(SessionError::Invalid {
                field: "at_step".into(),
                message: format!(
                    "session {id} published no frame at step {}; its frames are at steps {}{} \
                     (its hashes.csv lists them all)",
                    req.at_step,
                    steps.join(", "),
                    if log.frames.len() > 5 { ", ..." } else { "" }
                ),
            });
        };
        let o = log.request;
        // The newest checkpoint that the frame comes after (or is just at);
        // a damaged one gives way to the one before.
        let folder = self.folder_of(id, "id")?;
        let frame = k as u64 + 1;
        let (found, _) = checkpoints::newest(&folder, &o.spec, |h| {
            h.frames < frame || (h.frames == frame && h.at_frame)
        });
        let (skip, start, from) = match found {
            Some((h, body)) => (h.controls as usize, Some(body), h.step),
            None => (0, self.start_of(id, &o.spec)?, o.start_step.unwrap_or(0)),
        };
        let create = again(o, req.mode, req.speed, req.fps, req.threads);
        // The controls applied after the checkpoint and before frame k + 1
        // was published.
        let controls = log
            .controls
            .into_iter()
            .skip(skip)
            .filter(|c| (c.frame as usize) <= k)
            .collect();
        let script = worker::Script {
            controls,
            expected: vec![log.frames[k]],
            catch_up: Some(req.at_step),
            ends: false,
        };
        let launch = Launch {
            fork_of: Some((id.to_string(), req.at_step)),
            fork_of_from: Some(from),
            script,
            start,
            who: Some(who.clone()),
            ..Launch::default()
        };
        self.launch(create, launch)
    }

    /// A new live session from session `id`'s newest checkpoint that reads
    /// (the one its worker wrote last: periodically, or when it stopped),
    /// for a session that was interrupted, stopped, or is still running.
    pub fn restore(
        &self,
        id: &str,
        req: RestoreRequest,
        who: &Principal,
    ) -> Result<Arc<Session>, SessionError> {
        self.owned(id, who)?;
        let log = self.original(id, "id")?;
        let o = log.request;
        let folder = self.folder_of(id, "id")?;
        let (found, errors) = checkpoints::newest(&folder, &o.spec, |_| true);
        let Some((header, body)) = found else {
            let why = if errors.is_empty() {
                "it wrote none (see --checkpoint-every-seconds and --checkpoint-every-steps)"
                    .to_string()
            } else {
                format!("none reads: {}", errors.join("; "))
            };
            return Err(SessionError::NoCheckpoint(format!(
                "session {id} has no checkpoint to restore: {why}"
            )));
        };
        let create = again(o, req.mode, req.speed, req.fps, req.threads);
        let launch = Launch {
            restore_of: Some((id.to_string(), header.step)),
            start: Some(body),
            who: Some(who.clone()),
            ..Launch::default()
        };
        self.launch(create, launch)
    }

    fn launch(
        &self,
        mut req: CreateRequest,
        mut how: Launch,
    ) -> Result<Arc<Session>, SessionError> {
        if self.shutting_down.load(Ordering::Acquire) {
            return Err(SessionError::ShuttingDown);
        }
        let params = Params::from_spec(&req.spec).map_err(SessionError::InvalidSpec)?;
        let invalid = |field: &str, message: String| SessionError::Invalid {
            field: field.into(),
            message,
        };
        if !(req.speed.is_finite() && req.speed > 0.0 && req.speed <= self.limits.max_speed) {
            return Err(invalid(
                "speed",
                format!(
                    "must be above 0 and at most {}, got {}",
                    self.limits.max_speed, req.speed
                ),
            ));
        }
        if !(req.fps.is_finite() && (1.0..=240.0).contains(&req.fps)) {
            return Err(invalid(
                "fps",
                format!("must be between 1 and 240, got {}", req.fps),
            ));
        }
        let n = params.particles();
        let threads = req.threads.unwrap_or_else(|| threads_for(n));
        if !(1..=MAX_THREADS).contains(&threads) {
            return Err(invalid(
                "threads",
                format!("must be between 1 and {MAX_THREADS}, got {threads}"),
            ));
        }
        req.threads = Some(threads);
        if n > self.limits.max_particles_per_session {
            return Err(invalid(
                "spec.grid",
                format!(
                    "{} x {} = {n} particles is more than this server's limit of {} per session",
                    params.nx, params.ny, self.limits.max_particles_per_session
                ),
            ));
        }
        // Measured before the session exists: its copy steps alone.
        let estimate = (req.mode == Mode::Realtime)
            .then(|| realtime_estimate::estimate(&params, threads, req.speed))
            .flatten();
        if let Some(e) = &estimate
            && req.strict_realtime
            && let Some(warning) = e.warning()
        {
            return Err(SessionError::CannotKeepUp(warning));
        }
        let from_state = how.start.is_some() || how.script.catch_up.is_some();
        let sim = match how.start.take() {
            None => Simulation::new(params, threads),
            Some(body) => Simulation::restore(params, threads, &body)
                .map_err(|e| invalid("id", format!("its checkpoint does not fit its spec: {e}")))?,
        };
        let id = self
            .store
            .fresh_id(
                "session",
                &format!("{}s", self.id_prefix),
                &self.data_dir.join("sessions"),
            )
            .map_err(|e| SessionError::Store(e.to_string()))?;
        let folder = self.data_dir.join("sessions").join(&id);
        // Creations one at a time, so that the limits checked here still
        // hold when the session is added; the map itself is locked only to
        // look and to add, never across the catalogue's write.
        let _creating = lock(&self.creating);
        let sessions = lock(&self.sessions);
        if sessions.len() >= self.limits.max_sessions {
            return Err(SessionError::Limit(format!(
                "{} sessions are open, the limit; delete one first",
                sessions.len()
            )));
        }
        let total: usize = sessions.values().map(|s| s.particles()).sum();
        if total + n > self.limits.max_total_particles {
            return Err(SessionError::Limit(format!(
                "{total} particles are in use and this session adds {n}, over the limit of {}",
                self.limits.max_total_particles
            )));
        }
        let who = how.who.clone().unwrap_or_else(Principal::anyone);
        let own: Vec<&Arc<Session>> = sessions.values().filter(|s| s.owner == who.owner).collect();
        let q = who.quotas;
        if let Some(max) = q.max_sessions
            && own.len() as u64 >= max
        {
            return Err(SessionError::Quota {
                quota: "max_sessions",
                message: format!(
                    "this token has {} sessions, its quota max_sessions = {max}; delete one first",
                    own.len()
                ),
            });
        }
        let mine: usize = own.iter().map(|s| s.particles()).sum();
        if let Some(max) = q.max_particles
            && (mine + n) as u64 > max
        {
            return Err(SessionError::Quota {
                quota: "max_particles",
                message: format!(
                    "this token's sessions hold {mine} particles and this one adds {n}, over its \
                     quota max_particles = {max}"
                ),
            });
        }
        drop(sessions);
        check_stored(&self.store, &self.data_dir, &self.replica, &who)?;
        let row = RunRecord::started(
            &id,
            RunKind::Session,
            Some(req.mode.name()),
            "",
            serde_json::to_value(&req.spec).unwrap_or_default(),
            &self.replica,
            Some(format!("sessions/{id}")),
        )
        .owned_by(&who.owner);
        self.store
            .insert(&row)
            .map_err(|e| SessionError::Store(e.to_string()))?;
        let logged = run_log::LoggedRequest {
            spec: req.spec.clone(),
            mode: req.mode,
            speed: req.speed,
            fps: req.fps,
            threads,
            unpaced: how.unpaced,
            replay_of: how.replay_of,
            fork_of: how.fork_of,
            fork_from_step: how.fork_of_from,
            restore_of: how.restore_of,
            start_step: None,
        };
        let session = worker::start(worker::Start {
            id: id.clone(),
            req,
            sim,
            from_state,
            folder,
            store: Arc::clone(&self.store),
            logged,
            script: how.script,
            checkpoints: self.limits.checkpoints,
            owner: who.owner.clone(),
            step_seconds: self.counters.step_seconds.clone(),
            realtime_estimate: estimate,
        });
        lock(&self.sessions).insert(id, Arc::clone(&session));
        self.counters.sessions_created.inc();
        Ok(session)
    }

    /// The session `id`, unless it is being retired.
    pub fn get(&self, id: &str) -> Option<Arc<Session>> {
        lock(&self.sessions)
            .get(id)
            .filter(|s| !s.retiring.load(Ordering::Acquire))
            .cloned()
    }

    /// Sessions, oldest first (not those being retired).
    pub fn list(&self) -> Vec<Arc<Session>> {
        let mut v: Vec<Arc<Session>> = lock(&self.sessions)
            .values()
            .filter(|s| !s.retiring.load(Ordering::Acquire))
            .cloned()
            .collect();
        v.sort_by_key(|s| {
            s.id[self.id_prefix.len()..]
                .trim_start_matches('s')
                .parse::<u64>()
                .unwrap_or(u64::MAX)
        });
        v
    }

    /// Start retiring session `id` (a DELETE, or the idle reaper): from now
    /// on it is neither listed nor found, its worker is told to stop, and
    /// its place still counts against the limits until
    /// [`Registry::finish_retiring`] has seen the worker end. `None` if there
    /// is no such session or it is already being retired.
    pub fn retire(&self, id: &str) -> Option<Arc<Session>> {
        let s = lock(&self.sessions).get(id).cloned()?;
        s.retiring
            .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
            .ok()?;
        s.stop.store(true, Ordering::Release);
        Some(s)
    }

    /// Wait for a retiring session's worker to end (blocking), then free its
    /// place.
    pub fn finish_retiring(&self, s: &Session) {
        s.stop_and_join();
        lock(&self.sessions).remove(&s.id);
    }

    /// Refuse new sessions from now on.
    pub fn begin_shutdown(&self) {
        self.shutting_down.store(true, Ordering::Release);
    }

    pub fn is_shutting_down(&self) -> bool {
        self.shutting_down.load(Ordering::Acquire)
    }

    /// Stop every worker (recordings end as interrupted) and wait for them.
    pub fn stop_all(&self) {
        let all: Vec<Arc<Session>> = lock(&self.sessions).values().cloned().collect();
        for s in &all {
            s.stop.store(true, Ordering::Release);
        }
        for s in &all {
            s.stop_and_join();
        }
    }
}
