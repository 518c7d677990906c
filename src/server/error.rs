//! One error shape for every route: `{"error": {"code", "message", "field"}}`.

use axum::Json;
use axum::extract::rejection::BytesRejection;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::json;

use crate::cloth::SpecError;
use crate::session::SessionError;

/// An error answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    /// Stable, machine-readable.
    pub code: &'static str,
    pub message: String,
    /// The offending field's path, when there is one.
    pub field: Option<String>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
            field: None,
        }
    }

    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    pub fn not_found(what: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", what)
    }

    /// A spec that does not validate; fields are prefixed with `prefix`.
    pub fn invalid_spec(e: &SpecError, prefix: &str) -> Self {
        let first = e.first();
        let field = if first.field == "spec" && !prefix.is_empty() {
            prefix.trim_end_matches('.').to_string()
        } else {
            format!("{prefix}{}", first.field)
        };
        let message = e
            .errors
            .iter()
            .map(|fe| {
                if fe.field == "spec" && !prefix.is_empty() {
                    format!("{}: {}", prefix.trim_end_matches('.'), fe.message)
                } else {
                    format!("{prefix}{}: {}", fe.field, fe.message)
                }
            })
            .collect::<Vec<_>>()
            .join("; ");
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_spec", message).with_field(field)
    }
}

impl From<SessionError> for ApiError {
    fn from(e: SessionError) -> Self {
        match &e {
            SessionError::InvalidSpec(se) => ApiError::invalid_spec(se, "spec."),
            SessionError::Invalid { field, .. } => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_value",
                e.to_string(),
            )
            .with_field(field.clone()),
            SessionError::Limit(_) => ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "limit_reached",
                e.to_string(),
            ),
            SessionError::Quota { quota, .. } => ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "quota_exceeded",
                e.to_string(),
            )
            .with_field(*quota),
            SessionError::CannotKeepUp(_) => ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "cannot_keep_up",
                e.to_string(),
            )
            .with_field("strict_realtime"),
            SessionError::NoCheckpoint(_) => {
                ApiError::new(StatusCode::CONFLICT, "no_checkpoint", e.to_string())
            }
            SessionError::Ended(..) => {
                ApiError::new(StatusCode::CONFLICT, "session_ended", e.to_string())
            }
            SessionError::ShuttingDown => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "shutting_down",
                e.to_string(),
            ),
            SessionError::Busy(_) => {
                ApiError::new(StatusCode::TOO_MANY_REQUESTS, "busy", e.to_string())
            }
            SessionError::NotFound(_) => ApiError::not_found(e.to_string()),
            SessionError::Store(_) => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "store_unavailable",
                e.to_string(),
            ),
            SessionError::Gone(_) => ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "unavailable",
                e.to_string(),
            ),
        }
    }
}

impl From<BytesRejection> for ApiError {
    fn from(r: BytesRejection) -> Self {
        let status = r.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                status,
                "body_too_large",
                format!("request body too large: {}", r.body_text()),
            )
        } else {
            ApiError::new(StatusCode::BAD_REQUEST, "bad_body", r.body_text())
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut body = json!({ "code": self.code, "message": self.message });
        if let Some(f) = &self.field {
            body["field"] = json!(f);
        }
        (self.status, Json(json!({ "error": body }))).into_response()
    }
}
