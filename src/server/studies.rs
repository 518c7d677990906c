//! Studies over REST: `POST /api/v1/studies` checks a built-in's name or a
//! study spec in full, then runs it on a thread of its own (never on the
//! async runtime), writing `<data_dir>/studies/<id>/`. Clients poll the
//! study's view for progress and, once it is done, its findings and files.
//!
//! Limits (fields of [`Limits`], flags of `telar serve`): studies running at
//! once (`max_studies_running`, 429 `limit_reached` past it), studies kept
//! (`max_studies_kept`: the oldest ended one is dropped, folder and all, to
//! make room), runs per study (`max_study_runs`, 422 `invalid_value`) and
//! worker threads per study (`study_threads`, 0 for all cores).
//!
//! `DELETE` of a running study cancels it (it stays listed as `cancelled`);
//! `DELETE` of an ended one removes it from the list and removes its folder.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::Json;
use axum::extract::{Path, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::json::{body_text, parse_body_allowing};
use super::{ApiError, AppState};
use crate::session::Limits;
use crate::study::{self, BUILTINS, Finding, Outcome, Plan, Progress, Scale, Source, StudySpec};

/// How long `DELETE` waits for a cancelled study's thread to end.
const CANCEL_WAIT: Duration = Duration::from_secs(10);

/// The body of `POST /api/v1/studies`: a built-in by name, or a spec.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreateStudy {
    /// One of the built-in studies.
    #[serde(default)]
    pub builtin: Option<String>,
    /// The built-in's shortened version. Default false.
    #[serde(default)]
    pub quick: Option<bool>,
    /// A study spec (as `telar study FILE` reads).
    #[serde(default)]
    pub spec: Option<StudySpec>,
}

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
    fn name(self) -> &'static str {
        match self {
            StudyStatus::Running => "running",
            StudyStatus::Done => "done",
            StudyStatus::Failed => "failed",
            StudyStatus::Cancelled => "cancelled",
        }
    }
}

#[derive(Debug, Clone)]
enum End {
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

    /// The outcome, once done.
    pub fn outcome(&self) -> Option<Outcome> {
        match &*lock(&self.end) {
            End::Done(o) => Some((**o).clone()),
            _ => None,
        }
    }

    /// Record how the worker ended, unless the study already has an end.
    fn finish(&self, end: End) {
        let mut e = lock(&self.end);
        if matches!(*e, End::Running) {
            *e = end;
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
    next_id: AtomicU64,
    /// Put before every id: this replica's name and a dot, or nothing.
    id_prefix: String,
    shutting_down: AtomicBool,
}

impl StudyRegistry {
    /// A registry whose ids are `{id_prefix}st1`, `{id_prefix}st2`, ...
    pub fn new(limits: &Limits, data_dir: &std::path::Path, id_prefix: &str) -> Self {
        let threads = if limits.study_threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            limits.study_threads
        };
        Self {
            studies: Mutex::new(Vec::new()),
            max_running: limits.max_studies_running,
            max_kept: limits.max_studies_kept.max(1),
            max_runs: limits.max_study_runs,
            max_particles: limits.max_particles_per_session,
            threads,
            dir: data_dir.join("studies"),
            next_id: AtomicU64::new(1),
            id_prefix: id_prefix.to_string(),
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
    pub fn create(&self, req: CreateStudy) -> Result<Arc<Study>, ApiError> {
        let (source, plan, command) = check(req, self.max_runs, self.max_particles)?;
        if self.shutting_down.load(Ordering::Acquire) {
            return Err(shutting_down());
        }
        let id = format!(
            "{}st{}",
            self.id_prefix,
            self.next_id.fetch_add(1, Ordering::Relaxed)
        );
        let dir = self.dir.join(&id);
        let dropped;
        let study = {
            let mut studies = lock(&self.studies);
            let running = studies
                .iter()
                .filter(|s| s.status() == StudyStatus::Running)
                .count();
            if running >= self.max_running {
                return Err(ApiError::new(
                    StatusCode::TOO_MANY_REQUESTS,
                    "limit_reached",
                    format!(
                        "{running} studies are running, this server's limit \
                         (--max-studies-running); wait for one to end or delete it"
                    ),
                ));
            }
            dropped = if studies.len() >= self.max_kept {
                match studies
                    .iter()
                    .position(|s| s.status() != StudyStatus::Running)
                {
                    Some(k) => Some(studies.remove(k)),
                    None => {
                        return Err(ApiError::new(
                            StatusCode::TOO_MANY_REQUESTS,
                            "limit_reached",
                            format!(
                                "{} studies are kept, this server's limit \
                                 (--max-studies-kept), and none has ended",
                                studies.len()
                            ),
                        ));
                    }
                }
            } else {
                None
            };
            let progress = Progress::default();
            progress.runs_total.store(plan.runs(), Ordering::Relaxed);
            let study = Arc::new(Study {
                id: id.clone(),
                name: plan.spec.name.clone(),
                title: plan.spec.title.clone(),
                created: rfc3339(SystemTime::now()),
                threads: self.threads,
                dir: dir.clone(),
                progress,
                end: Mutex::new(End::Running),
                worker: Mutex::new(None),
            });
            studies.push(Arc::clone(&study));
            study
        };
        if let Some(old) = dropped {
            tracing::info!(id = %old.id, "dropping the oldest ended study");
            let _ = std::fs::remove_dir_all(&old.dir);
        }
        // A folder left by an earlier server under the same id goes first.
        let _ = std::fs::remove_dir_all(&dir);
        let worker = Arc::clone(&study);
        let threads = self.threads;
        let spawned = std::thread::Builder::new()
            .name(format!("study-{id}"))
            .spawn(move || work(&worker, &source, &plan, threads, &command));
        match spawned {
            Ok(h) => *lock(&study.worker) = Some(h),
            Err(e) => study.finish(End::Failed(format!("cannot start its thread: {e}"))),
        }
        tracing::info!(id = %study.id, name = %study.name, "study started");
        Ok(study)
    }

    /// Remove an ended study (the caller removes its folder).
    pub fn remove(&self, id: &str) -> Option<Arc<Study>> {
        let mut studies = lock(&self.studies);
        let k = studies.iter().position(|s| s.id == id)?;
        Some(studies.remove(k))
    }

    /// Refuse new studies from now on.
    pub fn begin_shutdown(&self) {
        self.shutting_down.store(true, Ordering::Release);
    }

    /// Cancel every running study and wait for them (blocking).
    pub fn cancel_all(&self) {
        let all = self.list();
        for s in &all {
            s.progress.cancel.store(true, Ordering::Relaxed);
        }
        for s in &all {
            if s.status() == StudyStatus::Running {
                s.cancel(CANCEL_WAIT);
            }
        }
    }
}

/// The study thread: run, then record how it ended.
fn work(study: &Study, source: &Source, plan: &Plan, threads: usize, command: &str) {
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        study::execute(
            source,
            plan,
            &study.dir,
            threads,
            &study.progress,
            command,
            &|_| {},
        )
    }));
    let end = match run {
        Ok(Ok(outcome)) => End::Done(Box::new(outcome)),
        Ok(Err(_)) if study.progress.cancel.load(Ordering::Relaxed) => End::Cancelled,
        Ok(Err(e)) => End::Failed(format!("{e:#}")),
        Err(_) => End::Failed("the study's thread panicked".into()),
    };
    tracing::info!(id = %study.id, status = match &end {
        End::Done(_) => "done",
        End::Failed(_) => "failed",
        _ => "cancelled",
    }, "study ended");
    study.finish(end);
}

fn shutting_down() -> ApiError {
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "shutting_down",
        "the server is shutting down",
    )
}

fn invalid_body(field: &str, message: String) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", message).with_field(field)
}

fn invalid_value(field: &str, message: String) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_value", message).with_field(field)
}

/// The source, its plan and the command quoted in the report, or why not.
fn check(
    req: CreateStudy,
    max_runs: usize,
    max_particles: usize,
) -> Result<(Source, Plan, String), ApiError> {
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
    let plan = source
        .plan()
        .map_err(|e| ApiError::invalid_spec(&e, if is_spec { "spec." } else { "builtin." }))?;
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

/// Progress as the API shows it.
#[derive(Debug, Serialize)]
pub struct ProgressView {
    pub fraction: f64,
    pub runs_done: usize,
    pub runs_total: usize,
}

/// A study as the API shows it.
#[derive(Debug, Serialize)]
pub struct StudyView {
    pub id: String,
    pub name: String,
    pub title: String,
    pub status: StudyStatus,
    pub progress: ProgressView,
    pub created: String,
    pub threads: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diverged: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_time: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub findings: Option<Vec<Finding>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub files: Option<BTreeMap<String, String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

fn view(s: &Study) -> StudyView {
    let end = lock(&s.end).clone();
    let p = &s.progress;
    let mut v = StudyView {
        id: s.id.clone(),
        name: s.name.clone(),
        title: s.title.clone(),
        status: StudyStatus::Running,
        progress: ProgressView {
            fraction: p.fraction(),
            runs_done: p.runs_done.load(Ordering::Relaxed),
            runs_total: p.runs_total.load(Ordering::Relaxed),
        },
        created: s.created.clone(),
        threads: s.threads,
        runs: None,
        diverged: None,
        wall_time: None,
        findings: None,
        files: None,
        error: None,
    };
    match end {
        End::Running => {}
        End::Cancelled => v.status = StudyStatus::Cancelled,
        End::Failed(e) => {
            v.status = StudyStatus::Failed;
            v.error = Some(e);
        }
        End::Done(o) => {
            v.status = StudyStatus::Done;
            v.progress.fraction = 1.0;
            v.runs = Some(o.runs);
            v.diverged = Some(o.diverged);
            v.wall_time = Some(o.wall_time);
            v.findings = Some(o.findings);
            v.files = Some(
                o.files
                    .iter()
                    .map(|f| (f.clone(), format!("/api/v1/studies/{}/files/{f}", s.id)))
                    .collect(),
            );
        }
    }
    v
}

fn find(state: &AppState, id: &str) -> Result<Arc<Study>, ApiError> {
    state
        .studies
        .get(id)
        .ok_or_else(|| ApiError::not_found(format!("no study {id}")).with_field("id"))
}

/// Studies by status, for `/metrics`.
pub fn counts(state: &AppState) -> Vec<(&'static str, usize)> {
    let all = state.studies.list();
    [
        StudyStatus::Running,
        StudyStatus::Done,
        StudyStatus::Failed,
        StudyStatus::Cancelled,
    ]
    .into_iter()
    .map(|st| (st.name(), all.iter().filter(|s| s.status() == st).count()))
    .collect()
}

pub async fn list(State(state): State<AppState>) -> Json<Value> {
    let v: Vec<StudyView> = state.studies.list().iter().map(|s| view(s)).collect();
    Json(json!({ "studies": v }))
}

pub async fn create(State(state): State<AppState>, req: Request) -> Result<Response, ApiError> {
    let text = body_text(req, &state).await?;
    let body: CreateStudy = parse_body_allowing(&text, &["spec.vary"])?;
    let studies = Arc::clone(&state.studies);
    let s = super::offload::blocking(move || studies.create(body)).await??;
    let location = format!("/api/v1/studies/{}", s.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view(&s)),
    )
        .into_response())
}

pub async fn get_one(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<StudyView>, ApiError> {
    let s = find(&state, &id)?;
    Ok(Json(view(&s)))
}

pub async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<StudyView>, ApiError> {
    let s = find(&state, &id)?;
    if s.status() == StudyStatus::Running {
        let c = Arc::clone(&s);
        let _ = tokio::task::spawn_blocking(move || c.cancel(CANCEL_WAIT)).await;
        return Ok(Json(view(&s)));
    }
    let s = state
        .studies
        .remove(&id)
        .ok_or_else(|| ApiError::not_found(format!("no study {id}")).with_field("id"))?;
    let _ = tokio::fs::remove_dir_all(&s.dir).await;
    Ok(Json(view(&s)))
}

/// Content type of a study's file, by its extension.
fn content_type(name: &str) -> &'static str {
    match name.rsplit_once('.').map(|(_, ext)| ext) {
        Some("csv") => "text/csv",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("md") => "text/markdown",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    }
}

pub async fn file(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let s = find(&state, &id)?;
    let Some(outcome) = s.outcome() else {
        if s.status() == StudyStatus::Running {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                "not_ready",
                format!("study {id} is still running; its files are written when it is done"),
            ));
        }
        return Err(ApiError::not_found(format!(
            "study {id} ended {} and has no files",
            s.status().name()
        )));
    };
    // Only a name the study listed; never a path from the request.
    let Some(name) = outcome.files.iter().find(|f| **f == name) else {
        return Err(
            ApiError::not_found(format!("study {id} has no file {name:?}")).with_field("name"),
        );
    };
    let bytes = tokio::fs::read(s.dir.join(name))
        .await
        .map_err(|e| ApiError::not_found(format!("{name} of study {id}: {e}")))?;
    let disposition = format!("attachment; filename=\"{id}-{name}\"");
    Ok((
        [
            (header::CONTENT_TYPE, content_type(name).to_string()),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        bytes,
    )
        .into_response())
}

/// `2025-01-31T12:00:00Z` (UTC, whole seconds).
fn rfc3339(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_rfc3339() {
        assert_eq!(rfc3339(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        let t = UNIX_EPOCH + Duration::from_secs(951_782_400 + 3661);
        assert_eq!(rfc3339(t), "2000-02-29T01:01:01Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_735_689_599);
        assert_eq!(rfc3339(t), "2024-12-31T23:59:59Z");
    }

    #[test]
    fn file_types_follow_the_extension() {
        assert_eq!(content_type("series_kinetic.csv"), "text/csv");
        assert_eq!(content_type("a.svg"), "image/svg+xml");
        assert_eq!(content_type("a.png"), "image/png");
        assert_eq!(content_type("report.md"), "text/markdown");
        assert_eq!(content_type("summary.json"), "application/json");
    }
}
