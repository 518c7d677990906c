//! `GET /api/v1/runs/{id}/cache/{name}`: a finished run's mesh cache,
//! made from its folder on request (`batch::cache_export`): `cloth.usda`,
//! `cloth.glb`, `rest.obj`, `last.obj` or `frame-N.obj`.

use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::offload::blocking;
use super::runs_route::find;
use super::{ApiError, AppState};
use crate::batch::cache_export::{ExportError, cache_of};
use crate::io::{glb, obj_out, usda};

/// The names this route makes.
const NAMES: &str = "cloth.usda, cloth.glb, rest.obj, last.obj or frame-N.obj";

pub async fn cache(
    State(state): State<AppState>,
    Path((id, name)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let frame = match name.as_str() {
        "cloth.usda" | "cloth.glb" | "rest.obj" | "last.obj" => None,
        other => match other
            .strip_prefix("frame-")
            .and_then(|r| r.strip_suffix(".obj"))
            .and_then(|k| k.parse::<usize>().ok())
        {
            Some(k) => Some(k),
            None => {
                return Err(ApiError::not_found(format!(
                    "no cache {other:?}: the caches are {NAMES}"
                ))
                .with_field("name"));
            }
        },
    };
    let run = find(&state, &id).await?;
    let Some(dir) = run.dir.clone().filter(|_| run.status != "running") else {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "not_finished",
            format!("run {id} has no files yet: its caches are made once it ends"),
        ));
    };
    let dir = state.registry.data_dir.join(dir);
    let wanted = name.clone();
    let made = blocking(move || -> Result<Vec<u8>, ApiError> {
        let cache = cache_of(&dir).map_err(|e| match e {
            ExportError::TooLarge(m) => {
                ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "too_large", m)
            }
            ExportError::Unreadable(m) | ExportError::NoSuchFrame(m) => {
                ApiError::new(StatusCode::CONFLICT, "unreadable", m)
            }
        })?;
        Ok(match wanted.as_str() {
            "cloth.usda" => usda::usda_text(&cache).into_bytes(),
            "cloth.glb" => glb::glb_bytes(&cache),
            "rest.obj" => obj_out::obj_text("telar: the rest shape", &cache.rest, &cache.triangles)
                .into_bytes(),
            "last.obj" => {
                let last = cache.frames.last().unwrap_or(&cache.rest);
                obj_out::obj_text("telar: the last frame", last, &cache.triangles).into_bytes()
            }
            _ => {
                let k = frame.unwrap_or(0);
                let points = cache.frames.get(k).ok_or_else(|| {
                    ApiError::not_found(format!(
                        "frame {k}: the run has frames 0 to {}",
                        cache.frames.len().saturating_sub(1)
                    ))
                    .with_field("name")
                })?;
                obj_out::obj_text(&format!("telar: frame {k}"), points, &cache.triangles)
                    .into_bytes()
            }
        })
    })
    .await??;
    let disposition = format!("attachment; filename=\"{id}-{name}\"");
    Ok((
        [
            (
                header::CONTENT_TYPE,
                super::file_download::content_type(&name).to_string(),
            ),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        made,
    )
        .into_response())
}
