//! A JSON body extractor whose errors name the field and use `ApiError`.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::http::header::CONTENT_TYPE;
use serde::de::DeserializeOwned;

use super::ApiError;
use crate::io::json::parse_json_allowing;

/// The body limit, for error messages (set by `server::app`).
#[derive(Debug, Clone, Copy)]
pub struct BodyLimit(pub usize);

/// `Json<T>` with telar's errors: 415 without a JSON content type, 413 past
/// the body limit, 400 for text that is not JSON, 422 for JSON of the wrong
/// shape (with the field path).
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        let text = body_text(req, state).await?;
        parse_body(&text).map(ApiJson)
    }
}

/// The body of a JSON request as text, with [`ApiJson`]'s checks: 415
/// without a JSON content type, 413 past the body limit, 400 if not UTF-8.
pub async fn body_text<S: Send + Sync>(req: Request, state: &S) -> Result<String, ApiError> {
    let json = req
        .headers()
        .get(CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|ct| {
            let ct = ct.split(';').next().unwrap_or("").trim();
            ct.eq_ignore_ascii_case("application/json")
        });
    if !json {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            "the body must be JSON, sent with Content-Type: application/json",
        ));
    }
    let limit = req.extensions().get::<BodyLimit>().map(|l| l.0);
    let bytes = Bytes::from_request(req, state).await.map_err(|r| {
        let e = ApiError::from(r);
        match (e.status, limit) {
            (StatusCode::PAYLOAD_TOO_LARGE, Some(n)) => ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "body_too_large",
                format!("the request body is larger than this server's limit of {n} bytes (--max-body-bytes)"),
            ),
            _ => e,
        }
    })?;
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "malformed_json",
            format!("the body is not UTF-8: {}", e.utf8_error()),
        )
    })
}

/// Parse a JSON body (also used for WebSocket messages).
pub fn parse_body<T: DeserializeOwned>(text: &str) -> Result<T, ApiError> {
    parse_body_allowing(text, &[])
}

/// [`parse_body`], except that the arrays at the dotted paths
/// `object_arrays` may hold objects (a study spec's `vary`).
pub fn parse_body_allowing<T: DeserializeOwned>(
    text: &str,
    object_arrays: &[&str],
) -> Result<T, ApiError> {
    parse_json_allowing(text, "body", object_arrays).map_err(|e| {
        let first = e.first();
        let field = first.field.clone();
        let message = format!("{field}: {}", first.message);
        if e.syntax {
            ApiError::new(StatusCode::BAD_REQUEST, "malformed_json", message).with_field(field)
        } else {
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", message)
                .with_field(field)
        }
    })
}
