//! A run's file as a download: its type by extension, a file name that
//! says whose it is. Handlers pick the file by a name the run listed, never
//! by a path from the request.

use std::path::Path;

use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::ApiError;

/// Content type of a run's file, by its extension.
pub fn content_type(name: &str) -> &'static str {
    match name.rsplit_once('.').map(|(_, ext)| ext) {
        Some("csv") => "text/csv",
        Some("xyz") => "chemical/x-xyz",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("md") => "text/markdown",
        Some("json") => "application/json",
        Some("jsonl") => "application/jsonl",
        Some("usda") => "model/vnd.usda",
        Some("glb") => "model/gltf-binary",
        Some("obj") => "model/obj",
        _ => "application/octet-stream",
    }
}

/// `dir/name` as an attachment named `{id}-{name}`.
pub async fn send(dir: &Path, id: &str, name: &str) -> Result<Response, ApiError> {
    let bytes = tokio::fs::read(dir.join(name))
        .await
        .map_err(|e| ApiError::not_found(format!("{name} of {id}: {e}")))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_types_follow_the_extension() {
        assert_eq!(content_type("series_kinetic.csv"), "text/csv");
        assert_eq!(content_type("trajectory.xyz"), "chemical/x-xyz");
        assert_eq!(content_type("a.svg"), "image/svg+xml");
        assert_eq!(content_type("a.png"), "image/png");
        assert_eq!(content_type("report.md"), "text/markdown");
        assert_eq!(content_type("summary.json"), "application/json");
        assert_eq!(content_type("noext"), "application/octet-stream");
    }
}
