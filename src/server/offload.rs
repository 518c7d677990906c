//! Blocking work (spawning threads, creating folders, joining a worker)
//! run off the async threads, for any handler.

use axum::http::StatusCode;

use super::ApiError;

/// Run blocking work (spawning threads, creating folders) off the async
/// runtime; a task that could not finish is a 503.
pub(super) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "unavailable",
            e.to_string(),
        )
    })
}
