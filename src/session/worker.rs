//! A session's worker thread: owns the simulation, applies commands between
//! steps, paces realtime sessions, records batch ones, publishes frames.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use tokio::sync::{broadcast, watch};

use super::checkpoints::{self, CheckpointPolicy, Checkpointer};
use super::run_log::{LogWriter, LoggedControl, LoggedFrame, LoggedRequest};
use super::{
    Ack, Command, Control, CreateRequest, DragTo, Event, Frame, GridPoint, Live, Mode, ReplayCheck,
    Session, SessionError, Status, WindChange, lock,
};
use crate::batch::run::{Recorder, RunStatus};
use crate::cloth::checker::Checker;
use crate::cloth::{ClothSpec, Observer, Params, RestDetector, Simulation, Slicer};
use crate::store::{RunEnd, Store};

/// Control operations that may wait for a worker.
const COMMAND_QUEUE: usize = 64;
/// Events a client may fall behind by before it skips ahead.
const EVENT_QUEUE: usize = 256;

/// What a replay or a fork follows: the original's controls, and the
/// frames it published, to check against.
#[derive(Debug, Default)]
pub(super) struct Script {
    pub controls: VecDeque<LoggedControl>,
    pub expected: Vec<LoggedFrame>,
    /// A fork: step unseen, applying the controls by step, until this
    /// step; then publish and go on live.
    pub catch_up: Option<u64>,
    /// A replay: end once the original's frames are all published.
    pub ends: bool,
}

/// What a worker starts with.
pub(super) struct Start {
    pub id: String,
    pub req: CreateRequest,
    /// At its first state: the spec's initial one, or a checkpoint's.
    pub sim: Simulation,
    /// Whether that is not the spec's initial state (then, or after a
    /// fork's catch-up, it is written as `start.ckpt`).
    pub from_state: bool,
    pub folder: PathBuf,
    pub store: Arc<Store>,
    pub logged: LoggedRequest,
    pub script: Script,
    pub checkpoints: CheckpointPolicy,
    /// The id of the token that made it.
    pub owner: String,
    /// Where the wall time of its steps is observed (`/metrics`).
    pub step_seconds: prometheus::Histogram,
    /// A realtime session's estimate of whether it keeps up.
    pub realtime_estimate: Option<super::RealtimeEstimate>,
}

pub(super) fn start(start: Start) -> Arc<Session> {
    let Start {
        id,
        req,
        sim,
        from_state,
        folder,
        store,
        logged,
        script,
        checkpoints,
        owner,
        step_seconds,
        realtime_estimate,
    } = start;
    let params = sim.params().clone();
    let recording = req.record.then(|| folder.clone());
    let (tx, rx) = sync_channel(COMMAND_QUEUE);
    let (frame_tx, frame_rx) = watch::channel(None);
    let (event_tx, _) = broadcast::channel(EVENT_QUEUE);
    let pinned: Vec<usize> = (0..sim.mesh().particles())
        .filter(|&p| sim.pinned()[p])
        .collect();
    let live = Arc::new(Mutex::new(Live {
        status: Status::Running,
        step: sim.step_index(),
        time: sim.time(),
        realtime_factor: 0.0,
        steps_per_second: 0.0,
        latest: None,
        reason: None,
        pinned,
        triangles: sim.triangles().to_vec(),
        broken_springs: sim.broken_springs(),
        replay: (!script.expected.is_empty()).then(|| ReplayCheck {
            expected: script.expected.len(),
            ..ReplayCheck::default()
        }),
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let session = Arc::new(Session {
        id: id.clone(),
        realtime_estimate,
        spec: req.spec.clone(),
        mode: req.mode,
        threads: req.threads.unwrap_or(1),
        speed: req.speed,
        fps: req.fps,
        nx: params.nx,
        ny: params.ny,
        extent: params.extent(),
        recording: recording.clone(),
        folder: folder.clone(),
        replay_of: logged.replay_of.clone(),
        fork_of: logged.fork_of.clone(),
        fork_from_step: logged.fork_from_step,
        restore_of: logged.restore_of.clone(),
        owner,
        commands: tx,
        frames: frame_rx,
        events: event_tx.clone(),
        live: Arc::clone(&live),
        stop: Arc::clone(&stop),
        worker: Mutex::new(None),
        clients: AtomicUsize::new(0),
        last_seen: Mutex::new(Instant::now()),
        retiring: AtomicBool::new(false),
    });
    let rest = RestDetector::new(params.rest, params.particles());
    let checkpointer = Checkpointer::new(&folder, checkpoints, &req.spec, sim.step_index());
    let worker = Worker {
        id: id.clone(),
        spec: req.spec,
        params,
        observer: Observer::new(sim.mesh()),
        topology: sim.topology_generation(),
        sim,
        from_state,
        checkpointer,
        controls: 0,
        threads: req.threads.unwrap_or(1),
        mode: req.mode,
        speed: req.speed,
        fps: req.fps,
        commands: rx,
        frames: frame_tx,
        events: event_tx,
        live,
        stop,
        recorder: None,
        recording,
        status: Status::Running,
        seq: 0,
        rest,
        slicer: Slicer::default(),
        resets: 0,
        store,
        folder,
        logged,
        log: None,
        unpaced: false,
        script,
        record_next: 0,
        step_seconds,
    };
    let handle = std::thread::Builder::new()
        .name(format!("telar-{id}"))
        .spawn(move || worker.run());
    match handle {
        Ok(h) => *lock(&session.worker) = Some(h),
        Err(e) => {
            let mut l = lock(&session.live);
            l.status = Status::Stopped;
            l.reason = Some(format!("could not start a worker thread: {e}"));
        }
    }
    session
}

struct Worker {
    id: String,
    spec: ClothSpec,
    params: Params,
    sim: Simulation,
    observer: Observer,
    threads: usize,
    mode: Mode,
    speed: f64,
    fps: f64,
    commands: Receiver<Command>,
    frames: watch::Sender<Option<Arc<Frame>>>,
    events: broadcast::Sender<Event>,
    live: Arc<Mutex<Live>>,
    stop: Arc<AtomicBool>,
    recorder: Option<Recorder>,
    recording: Option<PathBuf>,
    status: Status,
    seq: u64,
    /// The simulation's topology generation clients last heard of.
    topology: u64,
    /// Rest detection for batch sessions that do not record (a recorder
    /// has its own).
    rest: RestDetector,
    /// Slice lengths for stepping.
    slicer: Slicer,
    /// Observes each slice's wall time per step.
    step_seconds: prometheus::Histogram,
    /// Resets applied so far (a reset cuts a frame short).
    resets: u64,
    /// The catalogue, told how the session ended.
    store: Arc<Store>,
    /// `DATA_DIR/sessions/<id>/`: the log, and the recording if any.
    folder: PathBuf,
    logged: LoggedRequest,
    log: Option<LogWriter>,
    /// Realtime frames without sleeping between them.
    unpaced: bool,
    script: Script,
    /// A realtime recording's next step to record at.
    record_next: u64,
    /// Started from a state other than the spec's initial one.
    from_state: bool,
    checkpointer: Checkpointer,
    /// Controls applied and logged so far.
    controls: u64,
}

/// How a frame's or chunk's steps went.
enum Sliced {
    /// All taken.
    Done,
    /// Cut short by a pause or a reset: publish nothing, go round again.
    Interrupted,
    /// The worker has ended (stopped or diverged).
    Ended,
}

impl Worker {
    fn run(mut self) {
        let span = tracing::info_span!("session", id = %self.id);
        let _enter = span.enter();
        self.unpaced = self.logged.unpaced;
        if let Some(dir) = self.recording.clone() {
            match Recorder::create(&dir, &self.sim) {
                Ok(r) => self.recorder = Some(r),
                Err(e) => {
                    self.end(Status::Stopped, Some(format!("cannot record: {e:#}")));
                    return;
                }
            }
        }
        if let Some(target) = self.script.catch_up {
            // Unlogged: the log begins where the session does.
            if !self.catch_up(target) {
                return;
            }
            self.script.catch_up = None;
            self.from_state = true;
        }
        if !self.begin_log() {
            return;
        }
        self.publish();
        let frame_wall = Duration::from_secs_f64(1.0 / self.fps);
        let mut deadline = Instant::now() + frame_wall;
        let mut window = (Instant::now(), self.sim.time(), self.sim.step_index());
        let mut carry = 0.0f64;
        loop {
            if self.stop.load(Ordering::Acquire) {
                self.end(Status::Stopped, Some("stopped".into()));
                return;
            }
            if self.replay_done() {
                self.end(Status::Finished, Some("replayed".into()));
                return;
            }
            self.run_script();
            // Commands first; block briefly on them while not running.
            if self.status == Status::Paused {
                match self.commands.recv_timeout(Duration::from_millis(50)) {
                    Ok(c) => self.apply(c),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => {
                        self.end(Status::Stopped, Some("stopped".into()));
                        return;
                    }
                }
                deadline = Instant::now() + frame_wall;
                window = (Instant::now(), self.sim.time(), self.sim.step_index());
                continue;
            }
            self.drain_commands();
            if self.status != Status::Running {
                continue;
            }
            let steps = match self.mode {
                Mode::Realtime => {
                    // Simulated time owed this frame, with the fraction of a
                    // step left over from the last one, so the rate is exact.
                    let owed = self.speed / self.fps + carry;
                    let n = (owed / self.params.dt).floor().max(0.0);
                    carry = owed - n * self.params.dt;
                    n as u64
                }
                // Up to the next recorded step, counted from step 0, so a
                // chunk cut short by a pause is finished after the resume and
                // the recording is the same.
                Mode::Batch => {
                    let every = self.params.record_every.max(1);
                    let next = (self.sim.step_index() / every + 1) * every;
                    // A fork or a restore may start past the last step: nothing
                    // is left to take, and the session finishes at once.
                    next.min(self.params.steps)
                        .saturating_sub(self.sim.step_index())
                }
            };
            match self.step_in_slices(steps) {
                Sliced::Done => {}
                Sliced::Interrupted => continue,
                Sliced::Ended => return,
            }
            let at_rest = self.publish();
            let latest = lock(&self.live).latest;
            if let Some(o) = latest
                && let Err(e) = self.sim.check_stretch(&o)
            {
                self.end(Status::Diverged, Some(e.to_string()));
                return;
            }
            if self.checkpointer.due(self.sim.step_index()) {
                self.checkpoint(true);
            }
            // Rates over a window of about a second; a reset or a restore
            // moves the step back: the window starts again there.
            let now = Instant::now();
            let wall = now.duration_since(window.0).as_secs_f64();
            if self.sim.step_index() < window.2 {
                window = (now, self.sim.time(), self.sim.step_index());
            } else if wall >= 0.5 {
                let mut l = lock(&self.live);
                l.realtime_factor = (self.sim.time() - window.1) / wall;
                l.steps_per_second = (self.sim.step_index() - window.2) as f64 / wall;
                drop(l);
                window = (now, self.sim.time(), self.sim.step_index());
            }
            match self.mode {
                Mode::Batch => {
                    let done = self.sim.step_index() >= self.params.steps
                        || (at_rest && self.params.stop_at_rest);
                    if done {
                        self.end(Status::Finished, None);
                        return;
                    }
                }
                Mode::Realtime => {
                    // Sleep to the next frame; if behind, start afresh from
                    // now instead of building a backlog.
                    let now = Instant::now();
                    if self.unpaced {
                        deadline = now + frame_wall;
                    } else if now < deadline {
                        self.sleep_until(deadline);
                        deadline += frame_wall;
                    } else {
                        deadline = now + frame_wall;
                    }
                }
            }
        }
    }

    /// Start the log: `session.json` (with the step it starts at, if from
    /// a state, which goes to `start.ckpt`), the control and frame files.
    /// False if it cannot be written (the worker has ended).
    fn begin_log(&mut self) -> bool {
        if self.from_state {
            self.logged.start_step = Some(self.sim.step_index());
        }
        let written = LogWriter::create(&self.folder, &self.logged).and_then(|w| {
            if self.from_state {
                checkpoints::write_start(&self.folder, &self.sim, &self.spec)?;
            }
            Ok(w)
        });
        match written {
            Ok(w) => {
                self.log = Some(w);
                true
            }
            Err(e) => {
                let why = format!("cannot write its log in {}: {e}", self.folder.display());
                self.end(Status::Stopped, Some(why));
                false
            }
        }
    }

    /// Write a checkpoint now (`at_frame`: just after a frame).
    fn checkpoint(&mut self, at_frame: bool) {
        let t0 = Instant::now();
        match self
            .checkpointer
            .write(&self.sim, self.seq, self.controls, at_frame)
        {
            Ok((path, bytes)) => tracing::debug!(
                step = self.sim.step_index(),
                bytes,
                ms = t0.elapsed().as_secs_f64() * 1e3,
                path = %path.display(),
                "checkpoint written"
            ),
            Err(e) => tracing::error!("cannot write a checkpoint: {e}"),
        }
    }

    /// Take `steps` steps a slice of a few milliseconds at a time, looking at
    /// the stop flag and applying commands between slices (the arithmetic
    /// is that of one `advance(steps)`).
    fn step_in_slices(&mut self, steps: u64) -> Sliced {
        let mut left = steps;
        while left > 0 {
            let upto = self.script_bound(left);
            let started = Instant::now();
            match self.slicer.advance(&mut self.sim, upto) {
                Ok(n) => {
                    if n > 0 {
                        let wall = started.elapsed().as_secs_f64();
                        self.step_seconds.observe(wall / n as f64);
                    }
                    left -= n;
                }
                Err(e) => {
                    self.end(Status::Diverged, Some(e.to_string()));
                    return Sliced::Ended;
                }
            }
            if self.stop.load(Ordering::Acquire) {
                self.end(Status::Stopped, Some("stopped".into()));
                return Sliced::Ended;
            }
            let resets = self.resets;
            self.run_script();
            self.drain_commands();
            // A reset drops the chunk; a pause keeps what is left of it for
            // the resume, but a chunk just finished is published now.
            if self.resets != resets || (self.status != Status::Running && left > 0) {
                return Sliced::Interrupted;
            }
        }
        Sliced::Done
    }

    /// Sleep until `deadline`, waking for the stop flag and commands (a
    /// frame at 1 fps must not hold a pause for a second).
    fn sleep_until(&mut self, deadline: Instant) {
        self.run_script();
        if self.status != Status::Running {
            return;
        }
        loop {
            let now = Instant::now();
            if now >= deadline || self.stop.load(Ordering::Acquire) {
                return;
            }
            match self
                .commands
                .recv_timeout((deadline - now).min(Duration::from_millis(50)))
            {
                Ok(c) => {
                    self.apply(c);
                    if self.status != Status::Running {
                        return;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
    }

    /// Build and publish a frame of the current state (and record it).
    /// Returns whether the cloth is at rest (batch recordings only).
    fn publish(&mut self) -> bool {
        if self.sim.topology_generation() != self.topology {
            self.publish_topology();
        }
        let mut at_rest = false;
        // A realtime recording keeps a frame every `record_every` steps (the
        // first frame at or past each multiple); a batch one, every frame.
        let step = self.sim.step_index();
        let record_now = self.mode == Mode::Batch || step >= self.record_next;
        if record_now && self.mode == Mode::Realtime {
            let every = self.params.record_every.max(1);
            self.record_next = (step / every + 1) * every;
        }
        let recorder = if record_now {
            self.recorder.as_mut()
        } else {
            None
        };
        let (o, strain): (_, Vec<f32>) = match recorder {
            Some(r) => match r.record(&self.sim) {
                Ok((o, rest)) => {
                    at_rest = rest;
                    (o, r.strain_energy().iter().map(|&e| e as f32).collect())
                }
                Err(e) => {
                    tracing::error!("recording failed: {e:#}");
                    self.recorder = None;
                    let o = self.observer.observe(&self.sim);
                    (
                        o,
                        self.observer
                            .strain_energy()
                            .iter()
                            .map(|&e| e as f32)
                            .collect(),
                    )
                }
            },
            None => {
                let o = self.observer.observe(&self.sim);
                // Batch frames come every `record_every` steps, the rest
                // detector's clock.
                at_rest = self.mode == Mode::Batch && self.rest.push(&o);
                (
                    o,
                    self.observer
                        .strain_energy()
                        .iter()
                        .map(|&e| e as f32)
                        .collect(),
                )
            }
        };
        let x = &self.sim.state().x;
        let mut positions = Vec::with_capacity(3 * x.len());
        for p in x.iter() {
            positions.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
        }
        self.seq += 1;
        let hash = self.sim.state().hash();
        if let Some(log) = &mut self.log
            && let Err(e) = log.frame(o.step, o.time, hash)
        {
            tracing::error!("cannot write the frame log: {e}");
        }
        self.check_replay(o.step, hash);
        let frame = Frame::new(self.seq, positions, strain, o, hash);
        {
            let mut l = lock(&self.live);
            l.step = o.step;
            l.time = o.time;
            l.latest = Some(o);
        }
        self.frames.send_replace(Some(Arc::new(frame)));
        at_rest
    }

    /// Compare a replay's frame with its original's.
    fn check_replay(&mut self, step: u64, hash: u64) {
        let Some(want) = self.script.expected.get(self.seq as usize - 1).copied() else {
            return;
        };
        let mut l = lock(&self.live);
        let Some(check) = l.replay.as_mut() else {
            return;
        };
        check.checked += 1;
        if want != (LoggedFrame { step, hash }) {
            check.mismatched += 1;
            check.first_mismatch.get_or_insert(step);
        }
    }

    fn set_status(&mut self, status: Status, reason: Option<String>) {
        self.status = status;
        {
            let mut l = lock(&self.live);
            l.status = status;
            l.reason.clone_from(&reason);
        }
        let _ = self.events.send(Event::Status {
            status,
            step: self.sim.step_index(),
            reason,
        });
    }

    /// End the worker: final status, and the recording closed whole.
    fn end(&mut self, status: Status, reason: Option<String>) {
        // Stopped (a delete, a shutdown): keep where it was, to restore.
        if status == Status::Stopped && self.log.is_some() {
            self.checkpoint(false);
        }
        if let Some(r) = self.recorder.take() {
            let run_status = match status {
                Status::Finished => {
                    if self.sim.step_index() >= self.params.steps {
                        RunStatus::Finished
                    } else {
                        RunStatus::AtRest
                    }
                }
                Status::Diverged => RunStatus::Diverged,
                _ => RunStatus::Interrupted,
            };
            let error = (status == Status::Diverged)
                .then(|| reason.clone())
                .flatten();
            if let Err(e) = r.finish(&self.spec, &self.sim, run_status, error) {
                tracing::error!("cannot finish the recording: {e:#}");
            }
        }
        tracing::info!(
            status = status.name(),
            step = self.sim.step_index(),
            "session ended"
        );
        self.catalogue_end(status, reason.clone());
        self.set_status(status, reason);
        // Answer whatever is still queued.
        while let Ok(c) = self.commands.try_recv() {
            let _ = c
                .reply
                .send(Err(SessionError::Ended(self.id.clone(), status.name())));
        }
    }

    /// Write the session's end to the catalogue: status, the last frame's
    /// observables, the files its folder holds.
    fn catalogue_end(&self, status: Status, reason: Option<String>) {
        let observables = lock(&self.live)
            .latest
            .as_ref()
            .and_then(|o| serde_json::to_value(o).ok());
        let files = crate::batch::run::files_in(&self.folder);
        let end = RunEnd {
            status: status.name().to_string(),
            ended: crate::io::timestamp::now(),
            observables,
            files,
            error: (status != Status::Finished).then_some(reason).flatten(),
        };
        if let Err(e) = self.store.finish(&self.id, &end) {
            tracing::error!(id = %self.id, "cannot record the session's end in the catalogue: {e}");
        }
    }

    fn particle(&self, i: u32, j: u32) -> Result<usize, SessionError> {
        let (nx, ny) = (self.params.nx, self.params.ny);
        if i as usize >= nx {
            return Err(SessionError::Invalid {
                field: "i".into(),
                message: format!("must be below nx = {nx}, got {i}"),
            });
        }
        if j as usize >= ny {
            return Err(SessionError::Invalid {
                field: "j".into(),
                message: format!("must be below ny = {ny}, got {j}"),
            });
        }
        Ok(j as usize * nx + i as usize)
    }

    fn apply(&mut self, c: Command) {
        let op = c.control.name();
        let result = self.apply_logged(c.control);
        let _ = c.reply.send(result.map(|()| Ack {
            op,
            step: self.sim.step_index(),
            status: self.status,
        }));
    }

    /// Apply a control; once it has taken effect, tell the clients and
    /// write it to the log with the step and frame it came at.
    fn apply_logged(&mut self, control: Control) -> Result<(), SessionError> {
        let entry = LoggedControl {
            step: self.sim.step_index(),
            frame: self.seq,
            control: control.clone(),
        };
        self.apply_control(control)?;
        let _ = self.events.send(Event::Applied {
            op: entry.control.name().to_string(),
            step: entry.step,
        });
        if let Some(log) = &mut self.log {
            match log.control(&entry) {
                Ok(()) => self.controls += 1,
                Err(e) => tracing::error!("cannot write the control log: {e}"),
            }
        }
        Ok(())
    }

    /// Apply the commands waiting, up to the first pause: a pause always
    /// cuts the frame short, even when its resume is already queued, so
    /// that a replay (which applies them from the log) cuts it alike.
    fn drain_commands(&mut self) {
        while let Ok(c) = self.commands.try_recv() {
            let pause = c.control == Control::Pause {};
            self.apply(c);
            if pause {
                return;
            }
        }
    }

    /// Apply the script's controls that came at this step (and, but in a
    /// fork's catch-up, after as many frames as published now).
    fn run_script(&mut self) {
        let catching_up = self.script.catch_up.is_some();
        while let Some(e) = self.script.controls.front() {
            if e.step != self.sim.step_index() || (!catching_up && e.frame != self.seq) {
                break;
            }
            let Some(e) = self.script.controls.pop_front() else {
                break;
            };
            let pause = e.control == Control::Pause {};
            if let Err(err) = self.apply_logged(e.control) {
                tracing::warn!("a replayed control was refused: {err}");
            }
            // A pause cuts the frame short, as it did in the original: the
            // resume that follows at the same step is applied by the next
            // round of the loop, which then starts a new frame.
            if pause && !catching_up {
                break;
            }
        }
    }

    /// At most `left` steps, and none past the script's next control.
    fn script_bound(&self, left: u64) -> u64 {
        match self.script.controls.front() {
            Some(e) if e.step > self.sim.step_index() => left.min(e.step - self.sim.step_index()),
            _ => left,
        }
    }

    /// Whether a replay has published every frame of its original.
    fn replay_done(&self) -> bool {
        self.script.ends
            && self.script.controls.is_empty()
            && self.seq as usize >= self.script.expected.len()
    }

    /// A fork's start: step to `target`, applying the original's controls
    /// at their steps, publishing nothing. False if the worker ended.
    fn catch_up(&mut self, target: u64) -> bool {
        loop {
            if self.stop.load(Ordering::Acquire) {
                self.end(Status::Stopped, Some("stopped".into()));
                return false;
            }
            self.run_script();
            let now = self.sim.step_index();
            if now >= target && self.script.controls.is_empty() {
                return true;
            }
            let next = self.script.controls.front().map_or(target, |e| e.step);
            let goal = if next > now { next } else { target.max(now) };
            if goal <= now {
                // A control the script could not place (a step already
                // passed): drop it rather than wait forever.
                self.script.controls.pop_front();
                continue;
            }
            if let Err(e) = self.slicer.advance(&mut self.sim, goal - now) {
                self.end(Status::Diverged, Some(e.to_string()));
                return false;
            }
        }
    }

    fn apply_control(&mut self, control: Control) -> Result<(), SessionError> {
        match control {
            Control::Pause {} => {
                if self.status == Status::Running {
                    self.set_status(Status::Paused, None);
                }
            }
            Control::Resume {} => {
                if self.status == Status::Paused {
                    self.set_status(Status::Running, None);
                }
            }
            Control::Reset {} => {
                self.resets += 1;
                self.sim = Simulation::new(self.params.clone(), self.threads);
                self.rest = RestDetector::new(self.params.rest, self.params.particles());
                self.publish_pins();
                if self.script.catch_up.is_none() {
                    self.publish();
                }
            }
            Control::Wind(WindChange {
                velocity,
                viscosity,
                gusts,
            }) => {
                self.check_wind(velocity, viscosity)?;
                if self.sim.forces().aero.is_some() && viscosity.is_some_and(|k| k > 0.0) {
                    return Err(SessionError::Invalid {
                        field: "viscosity".into(),
                        message: "this session's wind is aerodynamic (wind.model in its spec); viscosity belongs to the viscous model".into(),
                    });
                }
                self.sim
                    .set_wind(velocity.map(Vector3::from), viscosity, gusts);
            }
            Control::Pin(GridPoint { i, j }) => {
                let p = self.particle(i, j)?;
                self.sim.set_pinned(p, true);
                self.publish_pins();
            }
            Control::Unpin(GridPoint { i, j }) => {
                let p = self.particle(i, j)?;
                self.sim.set_pinned(p, false);
                self.publish_pins();
            }
            Control::Drag(DragTo { i, j, target }) => {
                let p = self.particle(i, j)?;
                if let Some(axis) = target.iter().position(|t| !t.is_finite() || t.abs() > 1e6) {
                    return Err(SessionError::Invalid {
                        field: format!("target[{axis}]"),
                        message: format!("must be finite and within +-1e6 m, got {}", target[axis]),
                    });
                }
                self.sim.drag(p, Vector3::from(target));
            }
            Control::Release(GridPoint { i, j }) => {
                let p = self.particle(i, j)?;
                self.sim.release(p);
            }
        }
        Ok(())
    }

    /// A live wind change under the spec's own rules: the same bounds as
    /// `wind.velocity` and `wind.viscosity`, and, for an explicit method,
    /// a viscosity under which the session's step stays stable.
    fn check_wind(
        &self,
        velocity: Option<[f64; 3]>,
        viscosity: Option<f64>,
    ) -> Result<(), SessionError> {
        let mut c = Checker::default();
        if let Some(v) = velocity {
            c.vector("velocity", v);
        }
        if let Some(k) = viscosity {
            c.non_negative("viscosity", k);
            if c.errors.is_empty() {
                let mut p = self.params.clone();
                p.viscosity = k;
                let bound = p.stable_dt();
                if self.params.dt > bound.dt_max {
                    c.fail(
                        "viscosity",
                        format!(
                            "{k} kg/s would make this session's step dt = {} s unstable \
                             (it must stay under {:.3e} s: {})",
                            self.params.dt, bound.dt_max, bound.explain
                        ),
                    );
                }
            }
        }
        match c.errors.into_iter().next() {
            Some(e) => Err(SessionError::Invalid {
                field: e.field,
                message: e.message,
            }),
            None => Ok(()),
        }
    }

    /// Tell clients the triangles left after a tear (or a reset).
    fn publish_topology(&mut self) {
        self.topology = self.sim.topology_generation();
        let triangles = self.sim.triangles().to_vec();
        let broken_springs = self.sim.broken_springs();
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        {
            let mut live = lock(&self.live);
            live.triangles = triangles;
            live.broken_springs = broken_springs;
        }
        let _ = self.events.send(Event::Topology {
            triangles: flat,
            broken_springs,
            step: self.sim.step_index(),
        });
    }

    fn publish_pins(&mut self) {
        let pinned: Vec<usize> = (0..self.sim.mesh().particles())
            .filter(|&p| self.sim.pinned()[p])
            .collect();
        lock(&self.live).pinned.clone_from(&pinned);
        let _ = self.events.send(Event::Pinned {
            pinned,
            step: self.sim.step_index(),
        });
    }
}
