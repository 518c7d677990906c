//! Studies over REST: `POST /api/v1/studies` hands a built-in's name or a
//! study spec to [`StudyRegistry`] (`session::study_jobs`, which checks it
//! in full and runs it on a thread of its own); clients poll the study's
//! view for progress and, once it is done, its findings and files.
//!
//! `DELETE` of a running study cancels it (it stays listed as `cancelled`);
//! `DELETE` of an ended one removes it from the list and removes its folder.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::extract::{Path, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde_json::{Value, json};

use super::auth::Who;
use super::json_body::{body_text, parse_body_allowing};
use super::{ApiError, AppState};
use crate::session::study_jobs::{
    CANCEL_WAIT, ClusterPlacement, CreateStudy, End, Placement, Study, StudyError, StudyStatus,
};
use crate::study::Finding;

impl From<StudyError> for ApiError {
    fn from(e: StudyError) -> Self {
        match e {
            StudyError::InvalidBody { field, message } => {
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", message)
                    .with_field(field)
            }
            StudyError::InvalidValue { field, message } => {
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_value", message)
                    .with_field(field)
            }
            StudyError::InvalidSpec { error, prefix } => ApiError::invalid_spec(&error, prefix),
            StudyError::Quota { quota, message } => {
                ApiError::new(StatusCode::TOO_MANY_REQUESTS, "quota_exceeded", message)
                    .with_field(quota)
            }
            StudyError::LimitReached(message) => {
                ApiError::new(StatusCode::TOO_MANY_REQUESTS, "limit_reached", message)
            }
            StudyError::Store(message) => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "store_unavailable",
                format!("the run store: {message}"),
            ),
            StudyError::ShuttingDown => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "shutting_down",
                "the server is shutting down",
            ),
        }
    }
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
    pub placement: Placement,
    /// Its Job, when placed on the cluster.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster: Option<ClusterPlacement>,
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
    let end = s.end();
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
        placement: if s.cluster.is_some() {
            Placement::Cluster
        } else {
            Placement::Local
        },
        cluster: s.cluster.clone(),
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

pub async fn list(State(state): State<AppState>, Who(who): Who) -> Json<Value> {
    let v: Vec<StudyView> = state
        .studies
        .list()
        .iter()
        .filter(|s| who.may_see(&s.owner))
        .map(|s| view(s))
        .collect();
    Json(json!({ "studies": v }))
}

pub async fn create(
    State(state): State<AppState>,
    Who(who): Who,
    req: Request,
) -> Result<Response, ApiError> {
    let text = body_text(req, &state).await?;
    let body: CreateStudy = parse_body_allowing(&text, &["spec.vary"])?;
    let studies = Arc::clone(&state.studies);
    let s = super::offload::blocking(move || studies.create(body, &who)).await??;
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
    let studies = Arc::clone(&state.studies);
    let wanted = id.clone();
    let s = super::offload::blocking(move || studies.remove(&wanted))
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no study {id}")).with_field("id"))?;
    Ok(Json(view(&s)))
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
    super::file_download::send(&s.dir, &id, name).await
}
