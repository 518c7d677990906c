//! Study jobs: each study runs on a thread of its own (never on the async
//! runtime), writing `<data_dir>/studies/<id>/`, with progress that callers
//! poll and a cancel flag that `DELETE`, shutdown or pruning sets.
//!
//! Limits ([`StudyLimits`], flags of `telar serve`): studies running at
//! once (`max_running`, [`StudyError::LimitReached`] past it), studies kept
//! (`max_kept`: the oldest ended one is dropped, folder and all, to make
//! room), runs per study (`max_runs`) and particles per run
//! (`max_particles`), worker threads per study (`threads`, 0 for all
//! cores).
//!
//! Cancelling a running study leaves it listed as `cancelled`; removing an
//! ended one drops it from the list (its caller removes its folder).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use serde_json::json;

use super::cluster_job::{self, ClusterConfig, MAX_SLICES};
use super::cluster_studies::{self, Placed};
use crate::cloth::SpecError;
use crate::io::timestamp;
use crate::store::{Principal, RunEnd, RunKind, RunQuery, RunRecord, Store};
use crate::study::runs_file::{self, RunsFile};
use crate::study::{self, BUILTINS, Outcome, Plan, Progress, RunResult, Scale, Source, StudySpec};

/// How long a cancel waits for a study's thread to end.
pub const CANCEL_WAIT: Duration = Duration::from_secs(10);

/// The study limits. Every one is a flag of `telar serve`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyLimits {
    /// Studies running at once (`--max-studies-running`).
    pub max_running: usize,
    /// Studies kept, running or ended and not removed (`--max-studies-kept`);
    /// past it the oldest ended one is dropped, its folder removed.
    pub max_kept: usize,
    /// Runs in one study (`--max-study-runs`).
    pub max_runs: usize,
    /// Particles in one run (`--max-particles`, the same as a session's).
    pub max_particles: usize,
    /// Worker threads of each study, one run each; 0 means all cores
    /// (`--study-threads`).
    pub threads: usize,
    /// The cluster a study may be placed on (`"placement": "cluster"`),
    /// if this server has one (`--cluster-image` and the rest).
    pub cluster: Option<ClusterConfig>,
}

impl Default for StudyLimits {
    fn default() -> Self {
        Self {
            max_running: 1,
            max_kept: 32,
            max_runs: 2000,
            max_particles: 65_536,
            threads: 0,
            cluster: None,
        }
    }
}

/// Why a study was refused.
#[derive(Debug, Clone)]
pub enum StudyError {
    /// The request's shape is wrong (neither or both of builtin and spec).
    InvalidBody {
        field: &'static str,
        message: String,
    },
    /// A field's value is refused (an unknown built-in, a limit passed).
    InvalidValue {
        field: &'static str,
        message: String,
    },
    /// The study spec does not check; its fields are named under `prefix`.
    InvalidSpec {
        error: SpecError,
        prefix: &'static str,
    },
    /// As many studies run, or are kept, as the limits allow.
    LimitReached(String),
    /// The server is shutting down.
    ShuttingDown,
    /// One of the token's quotas (named) would be passed.
    Quota {
        quota: &'static str,
        message: String,
    },
    /// The run store failed (the study was not started).
    Store(String),
}

impl std::fmt::Display for StudyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StudyError::InvalidBody { message, .. }
            | StudyError::InvalidValue { message, .. }
            | StudyError::LimitReached(message)
            | StudyError::Quota { message, .. } => f.write_str(message),
            StudyError::InvalidSpec { error, .. } => write!(f, "the study does not check: {error}"),
            StudyError::ShuttingDown => f.write_str("the server is shutting down"),
            StudyError::Store(e) => write!(f, "the run store: {e}"),
        }
    }
}

impl std::error::Error for StudyError {}

/// The body of `POST /api/v1/studies`: a built-in by name, or a spec.
/// Kept in the study's folder as `request.json`, to resume it after a
/// crash.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateStudy {
    /// One of the built-in studies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<String>,
    /// The built-in's shortened version. Default false.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quick: Option<bool>,
    /// A study spec (as `telar study FILE` reads).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spec: Option<StudySpec>,
    /// Where its runs are run: on this server's threads (the default) or
    /// as a Kubernetes Job on the cluster.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement: Option<Placement>,
    /// The Job's slices, one pod each (cluster placement only; default the
    /// server's `--cluster-slices`, at most one a run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slices: Option<usize>,
}

/// Where a study's runs are run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// On this server's study threads.
    #[default]
    Local,
    /// As an Indexed Job on the cluster this server is configured for.
    Cluster,
}

/// A study placed on the cluster: its Job and slices.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ClusterPlacement {
    pub job: String,
    pub namespace: String,
    pub slices: usize,
}

/// A study's request, in its folder.
pub const REQUEST: &str = "request.json";

/// Where a study is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyStatus {
    Running,
    Done,
    Failed,
    Cancelled,
}

impl StudyStatus {
    pub fn name(self) -> &'static str {
        match self {
            StudyStatus::Running => "running",
            StudyStatus::Done => "done",
            StudyStatus::Failed => "failed",
            StudyStatus::Cancelled => "cancelled",
        }
    }
}

/// How a study ended, or that it has not.
#[derive(Debug, Clone)]
pub enum End {
    Running,
    Done(Box<Outcome>),
    Failed(String),
    Cancelled,
}

/// One study the server holds.
#[derive(Debug)]
pub struct Study {
    pub id: String,
    pub name: String,
    pub title: String,
    /// RFC 3339, UTC.
    pub created: String,
    pub threads: usize,
    pub dir: PathBuf,
    pub progress: Progress,
    end: Mutex<End>,
    worker: Mutex<Option<JoinHandle<()>>>,
    /// The catalogue, told how the study ended.
    store: Arc<Store>,
    /// Stopped by the server's shutdown: left `interrupted`, to resume.
    interrupting: AtomicBool,
    /// The id of the token that made it (empty without auth).
    pub owner: String,
    /// Its Job, when placed on the cluster.
    pub cluster: Option<ClusterPlacement>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Study {
    pub fn status(&self) -> StudyStatus {
        match &*lock(&self.end) {
            End::Running => StudyStatus::Running,
            End::Done(_) => StudyStatus::Done,
            End::Failed(_) => StudyStatus::Failed,
            End::Cancelled => StudyStatus::Cancelled,
        }
    }

    /// How it ended, or [`End::Running`].
    pub fn end(&self) -> End {
        lock(&self.end).clone()
    }

    /// The outcome, once done.
    pub fn outcome(&self) -> Option<Outcome> {
        match &*lock(&self.end) {
            End::Done(o) => Some((**o).clone()),
            _ => None,
        }
    }

    /// Record how the worker ended, unless the study already has an end.
    fn finish(&self, end: End) {
        let first = {
            let mut e = lock(&self.end);
            let first = matches!(*e, End::Running);
            if first {
                *e = end.clone();
            }
            first
        };
        // The catalogue is written outside the lock that views read.
        if first {
            self.catalogue_end(&end);
        }
    }

    /// Write the study's end to the catalogue: status, outcome, files.
    fn catalogue_end(&self, end: &End) {
        let (status, observables, files, error) = match end {
            End::Running => return,
            End::Done(o) => (
                StudyStatus::Done,
                Some(json!({
                    "runs": o.runs,
                    "diverged": o.diverged,
                    "wall_time": o.wall_time,
                    "findings": o.findings,
                })),
                o.files.clone(),
                None,
            ),
            End::Failed(e) => (StudyStatus::Failed, None, Vec::new(), Some(e.clone())),
            End::Cancelled => (StudyStatus::Cancelled, None, Vec::new(), None),
        };
        let end = RunEnd {
            status: status.name().to_string(),
            ended: timestamp::now(),
            observables,
            files,
            error,
        };
        if let Err(e) = self.store.finish(&self.id, &end) {
            tracing::error!(id = %self.id, "cannot record the study's end in the catalogue: {e}");
        }
    }

    /// Stopped by a shutdown: cancelled here, `interrupted` in the
    /// catalogue, so that the next start resumes it.
    fn interrupted(&self) {
        {
            let mut e = lock(&self.end);
            if !matches!(*e, End::Running) {
                return;
            }
            *e = End::Cancelled;
        }
        let end = RunEnd {
            status: "interrupted".into(),
            ended: timestamp::now(),
            observables: None,
            files: Vec::new(),
            error: Some(
                "the server shut down before the study ended; its next start resumes it".into(),
            ),
        };
        if let Err(e) = self.store.finish(&self.id, &end) {
            tracing::error!(id = %self.id, "cannot record the study's interruption: {e}");
        }
    }

    /// Ask the worker to stop, wait for it up to `wait`; the study ends
    /// cancelled (or as it ended on its own, if it got there first).
    pub fn cancel(&self, wait: Duration) {
        self.progress.cancel.store(true, Ordering::Relaxed);
        let handle = lock(&self.worker).take();
        if let Some(h) = handle {
            let deadline = Instant::now() + wait;
            while !h.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if h.is_finished() {
                let _ = h.join();
            }
        }
        self.finish(End::Cancelled);
    }
}

/// The studies, oldest first, and the study limits.
#[derive(Debug)]
pub struct StudyRegistry {
    studies: Mutex<Vec<Arc<Study>>>,
    pub max_running: usize,
    pub max_kept: usize,
    pub max_runs: usize,
    pub max_particles: usize,
    /// Worker threads of each study.
    pub threads: usize,
    /// `<data_dir>/studies`.
    pub dir: PathBuf,
    /// The cluster studies may be placed on, if any.
    cluster: Option<ClusterConfig>,
    /// Put before every id: this replica's name and a dot, or nothing.
    id_prefix: String,
    /// This replica's name in the catalogue (empty when alone).
    replica: String,
    store: Arc<Store>,
    /// Held while a study is created (see `create`).
    creating: Mutex<()>,
    shutting_down: AtomicBool,
}

impl StudyRegistry {
    /// A registry whose ids are `{replica}.st{n}` (or `st{n}` alone), `n`
    /// from the store's counter, so never one used before.
    pub fn new(
        limits: &StudyLimits,
        data_dir: &std::path::Path,
        replica: Option<&str>,
        store: Arc<Store>,
    ) -> Self {
        let threads = if limits.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            limits.threads
        };
        Self {
            studies: Mutex::new(Vec::new()),
            max_running: limits.max_running,
            max_kept: limits.max_kept.max(1),
            max_runs: limits.max_runs,
            max_particles: limits.max_particles,
            threads,
            dir: data_dir.join("studies"),
            cluster: limits.cluster.clone(),
            id_prefix: replica.map(|r| format!("{r}.")).unwrap_or_default(),
            replica: replica.unwrap_or_default().to_string(),
            store,
            creating: Mutex::new(()),
            shutting_down: AtomicBool::new(false),
        }
    }

    pub fn get(&self, id: &str) -> Option<Arc<Study>> {
        lock(&self.studies).iter().find(|s| s.id == id).cloned()
    }

    /// Studies, oldest first.
    pub fn list(&self) -> Vec<Arc<Study>> {
        lock(&self.studies).clone()
    }

    /// Check a request in full (name, spec, limits), then start the study.
    pub fn create(&self, req: CreateStudy, who: &Principal) -> Result<Arc<Study>, StudyError> {
        let asked = serde_json::to_vec_pretty(&req).unwrap_or_default();
        let (placement, slices) = (req.placement.unwrap_or_default(), req.slices);
        let (source, plan, command) = check(req, self.max_runs, self.max_particles)?;
        let slices = self.placed_slices(placement, slices, &plan)?;
        let data_dir = self.dir.parent().unwrap_or(&self.dir);
        super::check_stored(&self.store, data_dir, &self.replica, who).map_err(|e| match e {
            super::SessionError::Quota { quota, message } => StudyError::Quota { quota, message },
            other => StudyError::Store(other.to_string()),
        })?;
        if self.shutting_down.load(Ordering::Acquire) {
            return Err(StudyError::ShuttingDown);
        }
        let id = self
            .store
            .fresh_id("study", &format!("{}st", self.id_prefix), &self.dir)
            .map_err(|e| StudyError::Store(e.to_string()))?;
        let dir = self.dir.join(&id);
        // Creations one at a time, so that the limits checked here still
        // hold when the study is added; the list itself is locked only to
        // look and to change, never across the catalogue's write.
        let _creating = lock(&self.creating);
        let to_drop = {
            let studies = lock(&self.studies);
            let running = studies
                .iter()
                .filter(|s| s.status() == StudyStatus::Running)
                .count();
            if running >= self.max_running {
                return Err(StudyError::LimitReached(format!(
                    "{running} studies are running, this server's limit \
                         (--max-studies-running); wait for one to end or delete it"
                )));
            }
            let mine = studies
                .iter()
                .filter(|s| s.owner == who.owner && s.status() == StudyStatus::Running)
                .count();
            if let Some(max) = who.quotas.max_studies
                && mine as u64 >= max
            {
                return Err(StudyError::Quota {
                    quota: "max_studies",
                    message: format!(
                        "this token has {mine} studies running, its quota max_studies = {max}"
                    ),
                });
            }
            if studies.len() < self.max_kept {
                None
            } else {
                let ended = studies.iter().find(|s| s.status() != StudyStatus::Running);
                match ended {
                    Some(s) => Some(s.id.clone()),
                    None => {
                        return Err(StudyError::LimitReached(format!(
                            "{} studies are kept, this server's limit \
                                 (--max-studies-kept), and none has ended",
                            studies.len()
                        )));
                    }
                }
            }
        };
        self.store
            .insert(
                &RunRecord::started(
                    &id,
                    RunKind::Study,
                    None,
                    &plan.spec.name,
                    serde_json::to_value(&plan.spec).unwrap_or_default(),
                    &self.replica,
                    Some(format!("studies/{id}")),
                )
                .owned_by(&who.owner),
            )
            .map_err(|e| StudyError::Store(e.to_string()))?;
        // What was asked, to resume it after a crash.
        let kept = std::fs::create_dir_all(&dir)
            .and_then(|()| crate::io::atomic::write_atomic(&dir.join(REQUEST), &asked));
        if let Err(e) = kept {
            tracing::error!(%id, "cannot keep the study's request (it cannot be resumed): {e}");
        }
        let study = self.study(&id, &plan, timestamp::now(), &who.owner, slices);
        let dropped = {
            let mut studies = lock(&self.studies);
            let dropped = to_drop
                .and_then(|old| studies.iter().position(|s| s.id == old))
                .map(|k| studies.remove(k));
            studies.push(Arc::clone(&study));
            dropped
        };
        if let Some(old) = dropped {
            tracing::info!(id = %old.id, "dropping the oldest ended study");
            self.forget(&old);
        }
        self.spawn(&study, source, plan, command, Vec::new());
        tracing::info!(id = %study.id, name = %study.name, "study started");
        Ok(study)
    }

    /// The slices of a study placed on the cluster (None: placed here),
    /// or why the placement is refused.
    fn placed_slices(
        &self,
        placement: Placement,
        slices: Option<usize>,
        plan: &Plan,
    ) -> Result<Option<usize>, StudyError> {
        let cluster = match (placement, &self.cluster) {
            (Placement::Local, _) => {
                return match slices {
                    Some(_) => Err(invalid_value(
                        "slices",
                        "slices: only for a study with \"placement\": \"cluster\"".into(),
                    )),
                    None => Ok(None),
                };
            }
            (Placement::Cluster, None) => {
                return Err(invalid_value(
                    "placement",
                    "placement: this server places no study on a cluster (it was started \
                     without --cluster-image); leave placement out, or \"local\""
                        .into(),
                ));
            }
            (Placement::Cluster, Some(c)) => c,
        };
        let n = slices.unwrap_or(cluster.slices);
        let to_run = study::runner::Jobs::of(plan)
            .repeats
            .iter()
            .filter(|r| r.is_none())
            .count();
        if !(1..=MAX_SLICES).contains(&n) {
            return Err(invalid_value(
                "slices",
                format!("slices: {n} is not from 1 to {MAX_SLICES}"),
            ));
        }
        // The default is cut to the runs; a number asked for is refused.
        match slices {
            Some(n) if n > to_run => Err(invalid_value(
                "slices",
                format!("slices: {n} slices for {to_run} runs to run; at most one slice a run"),
            )),
            _ => Ok(Some(n.min(to_run.max(1)))),
        }
    }

    /// The study object of a plan (not yet listed or started), placed on
    /// the cluster in `slices` slices, or here.
    fn study(
        &self,
        id: &str,
        plan: &Plan,
        created: String,
        owner: &str,
        slices: Option<usize>,
    ) -> Arc<Study> {
        let progress = Progress::default();
        progress.runs_total.store(plan.runs(), Ordering::Relaxed);
        let placed = slices.zip(self.cluster.as_ref());
        Arc::new(Study {
            id: id.to_string(),
            name: plan.spec.name.clone(),
            title: plan.spec.title.clone(),
            created,
            threads: self.threads,
            dir: placed.map_or_else(|| self.dir.join(id), |(_, c)| c.study_dir(id)),
            cluster: placed.map(|(slices, c)| ClusterPlacement {
                job: cluster_job::job_name(id),
                namespace: c.namespace.clone(),
                slices,
            }),
            progress,
            end: Mutex::new(End::Running),
            worker: Mutex::new(None),
            store: Arc::clone(&self.store),
            interrupting: AtomicBool::new(false),
            owner: owner.to_string(),
        })
    }

    /// Start a listed study's thread, keeping the runs in `earlier`.
    fn spawn(
        &self,
        study: &Arc<Study>,
        source: Source,
        plan: Plan,
        command: String,
        earlier: Vec<RunResult>,
    ) {
        let worker = Arc::clone(study);
        let threads = self.threads;
        let cluster = study.cluster.as_ref().and(self.cluster.clone());
        let spawned = std::thread::Builder::new()
            .name(format!("study-{}", study.id))
            .spawn(move || match cluster {
                Some(c) => work_on_cluster(&worker, &source, &plan, &c, &command),
                None => work(&worker, &source, &plan, threads, &command, &earlier),
            });
        match spawned {
            Ok(h) => *lock(&study.worker) = Some(h),
            Err(e) => study.finish(End::Failed(format!("cannot start its thread: {e}"))),
        }
    }

    /// Resume the studies among `ids` (runs a crashed server left
    /// running, now interrupted) and this replica's studies a shutdown
    /// left interrupted: each from its `request.json`, keeping the runs its
    /// `runs.jsonl` holds and running the rest, under its own id. A study
    /// that cannot be resumed (no request kept, or one this server's
    /// limits refuse) stays interrupted. The ids resumed.
    pub fn resume(&self, ids: &[String]) -> Vec<String> {
        // And those a graceful shutdown left interrupted.
        let query = RunQuery {
            status: Some("interrupted".into()),
            kind: Some(RunKind::Study),
            replica: Some(self.replica.clone()),
            limit: 500,
            ..RunQuery::default()
        };
        let mut ids = ids.to_vec();
        match self.store.list(&query) {
            Ok(rows) => ids.extend(rows.into_iter().map(|r| r.id)),
            Err(e) => tracing::error!("cannot list the interrupted studies: {e}"),
        }
        ids.sort();
        ids.dedup();
        let mut resumed = Vec::new();
        for id in &ids {
            let row = match self.store.get(id) {
                Ok(Some(r)) if r.kind == RunKind::Study => r,
                Ok(_) => continue,
                Err(e) => {
                    tracing::error!(%id, "cannot read an interrupted study's row: {e}");
                    continue;
                }
            };
            let dir = self.dir.join(id);
            let asked = std::fs::read(dir.join(REQUEST))
                .map_err(|e| e.to_string())
                .and_then(|b| serde_json::from_slice::<CreateStudy>(&b).map_err(|e| e.to_string()));
            let checked = asked.and_then(|req| {
                let (placement, slices) = (req.placement.unwrap_or_default(), req.slices);
                let (source, plan, command) =
                    check(req, self.max_runs, self.max_particles).map_err(|e| e.to_string())?;
                let slices = self
                    .placed_slices(placement, slices, &plan)
                    .map_err(|e| e.to_string())?;
                Ok((source, plan, command, slices))
            });
            let (source, plan, command, slices) = match checked {
                Ok(c) => c,
                Err(e) => {
                    tracing::warn!(%id, "an interrupted study cannot be resumed: {e}");
                    continue;
                }
            };
            if let Err(e) = self.store.reopen(id) {
                tracing::error!(%id, "cannot mark a resumed study running: {e}");
                continue;
            }
            let earlier = runs_file::read(&dir);
            tracing::info!(%id, done = earlier.len(), runs = plan.runs(), "resuming a study");
            let study = self.study(id, &plan, row.created.clone(), &row.owner, slices);
            lock(&self.studies).push(Arc::clone(&study));
            self.spawn(&study, source, plan, command, earlier);
            resumed.push(id.clone());
        }
        resumed
    }

    /// Remove an ended study: from the list, the catalogue and the disk
    /// (blocking).
    pub fn remove(&self, id: &str) -> Option<Arc<Study>> {
        let study = {
            let mut studies = lock(&self.studies);
            let k = studies.iter().position(|s| s.id == id)?;
            studies.remove(k)
        };
        self.forget(&study);
        Some(study)
    }

    /// Drop an ended study's row and folders (its request's, and its
    /// files' on the cluster's volume when it was placed there).
    fn forget(&self, study: &Study) {
        if let Err(e) = self.store.remove(&study.id) {
            tracing::error!(id = %study.id, "cannot remove the study from the catalogue: {e}");
        }
        let _ = std::fs::remove_dir_all(&study.dir);
        let _ = std::fs::remove_dir_all(self.dir.join(&study.id));
    }

    /// Refuse new studies from now on.
    pub fn begin_shutdown(&self) {
        self.shutting_down.store(true, Ordering::Release);
    }

    /// Stop every running study for a shutdown and wait for them
    /// (blocking): each is left `interrupted` in the catalogue, with the
    /// runs it finished kept, and the next start resumes it.
    pub fn interrupt_all(&self) {
        let all = self.list();
        for s in &all {
            s.interrupting.store(true, Ordering::Release);
            s.progress.cancel.store(true, Ordering::Relaxed);
        }
        let deadline = Instant::now() + CANCEL_WAIT;
        for s in &all {
            let handle = lock(&s.worker).take();
            if let Some(h) = handle {
                while !h.is_finished() && Instant::now() < deadline {
                    std::thread::sleep(Duration::from_millis(10));
                }
                if h.is_finished() {
                    let _ = h.join();
                }
            }
            s.interrupted();
        }
    }
}

/// The study thread: run (each finished run appended to `runs.jsonl`),
/// then record how it ended.
fn work(
    study: &Study,
    source: &Source,
    plan: &Plan,
    threads: usize,
    command: &str,
    earlier: &[RunResult],
) {
    let runs = match RunsFile::open(&study.dir) {
        Ok(f) => Some(f),
        Err(e) => {
            tracing::error!(id = %study.id, "cannot keep finished runs (the study cannot be resumed): {e}");
            None
        }
    };
    let on_done = |r: &RunResult| {
        if let Some(f) = &runs
            && let Err(e) = f.append(r)
        {
            tracing::error!(id = %study.id, "cannot keep a finished run: {e}");
        }
    };
    let how = study::Execution {
        threads,
        command,
        earlier,
    };
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        study::execute(source, plan, &study.dir, how, &study.progress, &on_done)
    }));
    let end = match run {
        Ok(Ok(outcome)) => End::Done(Box::new(outcome)),
        Ok(Err(_)) if study.progress.cancel.load(Ordering::Relaxed) => End::Cancelled,
        Ok(Err(e)) => End::Failed(format!("{e:#}")),
        Err(_) => End::Failed("the study's thread panicked".into()),
    };
    conclude(study, end);
}

/// The study thread of a study placed on the cluster: its Job followed to
/// its end.
fn work_on_cluster(
    study: &Study,
    source: &Source,
    plan: &Plan,
    cluster: &ClusterConfig,
    command: &str,
) {
    let slices = study.cluster.as_ref().map_or(1, |c| c.slices);
    let placed = Placed {
        id: &study.id,
        dir: &study.dir,
        source,
        plan,
        command,
        cluster,
        slices,
        progress: &study.progress,
        interrupting: &study.interrupting,
    };
    let end = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        cluster_studies::run(&placed)
    }))
    .unwrap_or_else(|_| End::Failed("the study's thread panicked".into()));
    conclude(study, end);
}

/// Record how a study thread ended: interrupted by a shutdown (to be
/// resumed), or its end.
fn conclude(study: &Study, end: End) {
    if study.interrupting.load(Ordering::Acquire) && !matches!(end, End::Done(_)) {
        tracing::info!(id = %study.id, "study interrupted by the shutdown");
        study.interrupted();
        return;
    }
    tracing::info!(id = %study.id, status = match &end {
        End::Done(_) => "done",
        End::Failed(_) => "failed",
        _ => "cancelled",
    }, "study ended");
    study.finish(end);
}

fn invalid_body(field: &'static str, message: String) -> StudyError {
    StudyError::InvalidBody { field, message }
}

fn invalid_value(field: &'static str, message: String) -> StudyError {
    StudyError::InvalidValue { field, message }
}

/// The source, its plan and the command quoted in the report, or why not.
fn check(
    req: CreateStudy,
    max_runs: usize,
    max_particles: usize,
) -> Result<(Source, Plan, String), StudyError> {
    let names = || {
        BUILTINS
            .iter()
            .map(|b| b.name)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (source, command, runs_field) = match (req.builtin, req.spec) {
        (Some(_), Some(_)) => {
            return Err(invalid_body(
                "body",
                "body: give builtin or spec, not both".into(),
            ));
        }
        (None, None) => {
            return Err(invalid_body(
                "body",
                format!(
                    "body: give builtin (one of {}) or spec (a study spec)",
                    names()
                ),
            ));
        }
        (Some(name), None) => {
            let b = study::builtin(&name).ok_or_else(|| {
                invalid_value(
                    "builtin",
                    format!("builtin: no built-in study {name:?}; one of {}", names()),
                )
            })?;
            let quick = req.quick.unwrap_or(false);
            let scale = if quick { Scale::Quick } else { Scale::Full };
            let command = format!(
                "POST /api/v1/studies {}",
                json!({ "builtin": name, "quick": quick })
            );
            (Source::Builtin(b, scale), command, "builtin")
        }
        (None, Some(spec)) => {
            if req.quick == Some(true) {
                return Err(invalid_value(
                    "quick",
                    "quick: applies to built-in studies only".into(),
                ));
            }
            let command = format!("POST /api/v1/studies (spec {:?})", spec.name);
            (Source::Spec(spec), command, "spec.repetitions")
        }
    };
    let is_spec = matches!(source, Source::Spec(_));
    let plan = source.plan().map_err(|error| StudyError::InvalidSpec {
        error,
        prefix: if is_spec { "spec." } else { "builtin." },
    })?;
    let runs = plan.runs();
    if runs > max_runs {
        return Err(invalid_value(
            runs_field,
            format!(
                "{runs_field}: {} points x {} repetitions = {runs} runs, more than this \
                 server's limit of {max_runs} runs per study (--max-study-runs)",
                plan.points.len(),
                plan.spec.repetitions
            ),
        ));
    }
    if let Some(n) = plan
        .points
        .iter()
        .filter(|p| p.spec.mesh.is_some())
        .filter_map(|p| {
            crate::cloth::Params::from_spec(&p.spec)
                .ok()
                .map(|q| q.particles())
        })
        .find(|&n| n > max_particles)
    {
        return Err(invalid_value(
            "spec.base.mesh",
            format!(
                "spec.base.mesh: {n} vertices is more than this server's limit of \
                 {max_particles} per run (--max-particles)"
            ),
        ));
    }
    if let Some(p) = plan
        .points
        .iter()
        .find(|p| (p.spec.grid.nx as usize) * (p.spec.grid.ny as usize) > max_particles)
    {
        let (nx, ny) = (p.spec.grid.nx, p.spec.grid.ny);
        let field = match &source {
            Source::Spec(s)
                if (s.base.grid.nx as usize) * (s.base.grid.ny as usize) > max_particles =>
            {
                "spec.base.grid"
            }
            Source::Spec(_) => "spec.vary",
            _ => "builtin",
        };
        return Err(invalid_value(
            field,
            format!(
                "{field}: {nx} x {ny} = {} particles is more than this server's limit of \
                 {max_particles} per run (--max-particles)",
                nx as usize * ny as usize
            ),
        ));
    }
    Ok((source, plan, command))
}
