//! Blocking work (spawning threads, creating folders, joining a worker)
//! run off the async threads, for any handler.

use axum::http::StatusCode;

use super::ApiError;

/// Run blocking work (spawning threads, creating folders) off the async
/// runtime. A task that panicked is a 500 `internal` (its message goes to
/// the log, not to the client); one cancelled by the shutdown, a 503.
pub(super) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        if e.is_panic() {
            tracing::error!(error = %e, "a request's blocking work panicked");
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "the server failed on this request; its log says why",
            )
        } else {
            ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "unavailable",
                "the server is shutting down",
            )
        }
    })
}
