//! `GET /api/v1/runs`: every session and study from the catalogue, live or
//! ended, newest first, filtered and paged by cursor; `GET
//! /api/v1/runs/{id}` and its files, after any number of restarts.

use std::collections::BTreeMap;
use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::Response;
use serde_json::{Value, json};

use super::auth::Who;
use super::offload::blocking;
use super::{ApiError, AppState};
use crate::io::timestamp;
use crate::store::{RunKind, RunQuery, RunRecord, StoreError};

/// Runs per page unless `limit` says otherwise, and the most it may say.
pub const DEFAULT_LIMIT: usize = 50;
pub const MAX_LIMIT: usize = 500;

/// The statuses a run may have.
const STATUSES: [&str; 9] = [
    "running",
    "finished",
    "diverged",
    "stopped",
    "done",
    "failed",
    "cancelled",
    "interrupted",
    "paused",
];

fn store_error(e: StoreError) -> ApiError {
    tracing::error!("run store: {e}");
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "store_unavailable",
        format!("the run store: {e}"),
    )
}

fn invalid(field: &str, message: String) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_value", message).with_field(field)
}

/// The query string as a [`RunQuery`] (asking one more than the page, to
/// know whether another follows), or the first parameter that is wrong.
fn parse_query(q: &BTreeMap<String, String>) -> Result<(RunQuery, usize), ApiError> {
    let mut query = RunQuery::default();
    let mut limit = DEFAULT_LIMIT;
    for (key, value) in q {
        match key.as_str() {
            "status" => {
                if !STATUSES.contains(&value.as_str()) {
                    return Err(invalid(
                        "status",
                        format!("status: {value:?} is none of {}", STATUSES.join(", ")),
                    ));
                }
                query.status = Some(value.clone());
            }
            "kind" => {
                query.kind = Some(RunKind::parse(value).ok_or_else(|| {
                    invalid(
                        "kind",
                        format!("kind: {value:?} is neither session nor study"),
                    )
                })?);
            }
            "mode" => {
                if value != "realtime" && value != "batch" {
                    return Err(invalid(
                        "mode",
                        format!("mode: {value:?} is neither realtime nor batch"),
                    ));
                }
                query.mode = Some(value.clone());
            }
            "since" => {
                query.since_ms = Some(
                    timestamp::parse_ms(value)
                        .map_err(|e| invalid("since", format!("since: {e}")))?,
                );
            }
            "cursor" => {
                let seq = value
                    .parse::<i64>()
                    .ok()
                    .filter(|n| *n > 0)
                    .ok_or_else(|| {
                        invalid(
                            "cursor",
                            format!(
                                "cursor: {value:?} is not a cursor this list gave (next_cursor)"
                            ),
                        )
                    })?;
                query.before_seq = Some(seq);
            }
            "limit" => {
                limit = value
                    .parse::<usize>()
                    .ok()
                    .filter(|n| (1..=MAX_LIMIT).contains(n))
                    .ok_or_else(|| {
                        invalid(
                            "limit",
                            format!("limit: {value:?} is not a whole number from 1 to {MAX_LIMIT}"),
                        )
                    })?;
            }
            other => {
                return Err(invalid(
                    other,
                    format!(
                        "{other}: not a filter of this list; the filters are status, kind, \
                         mode, since, cursor and limit"
                    ),
                ));
            }
        }
    }
    query.limit = limit + 1;
    Ok((query, limit))
}

/// A run's status: the catalogue's, or, for a session live on this
/// replica, its status now (`paused` is not written to the catalogue).
fn status(state: &AppState, r: &RunRecord) -> String {
    match (r.status.as_str(), r.kind) {
        ("running", RunKind::Session) => state
            .registry
            .get(&r.id)
            .map_or_else(|| r.status.clone(), |s| s.live().status.name().to_string()),
        _ => r.status.clone(),
    }
}

/// A run as the API shows it; its spec only when `full`.
fn view(state: &AppState, r: &RunRecord, full: bool) -> Value {
    let files: BTreeMap<&str, String> = r
        .files
        .iter()
        .map(|f| (f.as_str(), format!("/api/v1/runs/{}/files/{f}", r.id)))
        .collect();
    let mut v = json!({
        "id": r.id,
        "kind": r.kind,
        "name": r.name,
        "status": status(state, r),
        "created": r.created,
        "replica": r.replica,
        "files": files,
    });
    let o = v.as_object_mut().expect("an object");
    for (key, value) in [
        ("mode", r.mode.clone().map(Value::String)),
        ("ended", r.ended.clone().map(Value::String)),
        ("observables", r.observables.clone()),
        ("error", r.error.clone().map(Value::String)),
        ("spec", full.then(|| r.spec.clone())),
    ] {
        if let Some(value) = value {
            o.insert(key.into(), value);
        }
    }
    v
}

pub async fn list(
    State(state): State<AppState>,
    Who(who): Who,
    Query(q): Query<BTreeMap<String, String>>,
) -> Result<Json<Value>, ApiError> {
    let (mut query, limit) = parse_query(&q)?;
    // One's own runs only (an admin's: everyone's).
    if !who.admin {
        query.owner = Some(who.owner.clone());
    }
    let store = Arc::clone(&state.store);
    let mut rows = blocking(move || store.list(&query))
        .await?
        .map_err(store_error)?;
    let next = (rows.len() > limit).then(|| {
        rows.truncate(limit);
        rows.last().map(|r| r.seq.to_string())
    });
    let runs: Vec<Value> = rows.iter().map(|r| view(&state, r, false)).collect();
    Ok(Json(json!({ "runs": runs, "next_cursor": next.flatten() })))
}

pub(super) async fn find(state: &AppState, id: &str) -> Result<RunRecord, ApiError> {
    let store = Arc::clone(&state.store);
    let wanted = id.to_string();
    blocking(move || store.get(&wanted))
        .await?
        .map_err(store_error)?
        .ok_or_else(|| ApiError::not_found(format!("no run {id}")).with_field("id"))
}

pub async fn get_one(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let run = find(&state, &id).await?;
    Ok(Json(view(&state, &run, true)))
}

pub async fn file(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let run = find(&state, &id).await?;
    // Only a name the run listed; never a path from the request.
    let (Some(dir), Some(name)) = (&run.dir, run.files.iter().find(|f| **f == name)) else {
        let why = if run.status == "running" {
            "its files are listed when it ends"
        } else {
            "it has no such file"
        };
        return Err(
            ApiError::not_found(format!("run {id} has no file {name:?}: {why}")).with_field("name"),
        );
    };
    super::file_download::send(&state.registry.data_dir.join(dir), &id, name).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn a_page_is_50_runs_unless_limit_says_otherwise() {
        let (query, limit) = parse_query(&q(&[])).expect("valid");
        assert_eq!((limit, query.limit), (50, 51));
        let (_, limit) = parse_query(&q(&[("limit", "500")])).expect("the most");
        assert_eq!(limit, 500);
    }

    #[test]
    fn filters_are_read_and_bad_ones_named() {
        let (query, limit) = parse_query(&q(&[
            ("status", "finished"),
            ("kind", "session"),
            ("mode", "batch"),
            ("since", "2026-01-01"),
            ("cursor", "7"),
            ("limit", "10"),
        ]))
        .expect("valid");
        assert_eq!(limit, 10);
        assert_eq!(query.limit, 11);
        assert_eq!(query.before_seq, Some(7));
        assert_eq!(query.kind, Some(RunKind::Session));
        for (k, v) in [
            ("status", "asleep"),
            ("kind", "job"),
            ("mode", "fast"),
            ("since", "tuesday"),
            ("cursor", "-1"),
            ("limit", "0"),
            ("limit", "501"),
            ("colour", "red"),
        ] {
            let e = parse_query(&q(&[(k, v)])).expect_err(k);
            assert_eq!(e.field.as_deref(), Some(k), "{k}={v}");
        }
    }
}
