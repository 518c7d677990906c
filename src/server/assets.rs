//! The browser viewer's files, embedded in the binary so that `telar serve`
//! finds them wherever it runs (a checkout, an installed binary, the
//! container). Add a file to `static/` and to [`FILES`].

use axum::extract::Path;
use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::ApiError;

/// Name, content type, bytes.
const FILES: &[(&str, &str, &[u8])] = &[
    (
        "index.html",
        "text/html; charset=utf-8",
        include_bytes!("../../static/index.html"),
    ),
    (
        "style.css",
        "text/css; charset=utf-8",
        include_bytes!("../../static/style.css"),
    ),
    (
        "app.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/app.js"),
    ),
    (
        "render.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/render.js"),
    ),
    (
        "canvas.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/canvas.js"),
    ),
    (
        "charts.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/charts.js"),
    ),
    (
        "presets.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/presets.js"),
    ),
];

fn serve(name: &str) -> Response {
    match FILES.iter().find(|(n, _, _)| *n == name) {
        Some((_, mime, bytes)) => (
            [
                (header::CONTENT_TYPE, *mime),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            *bytes,
        )
            .into_response(),
        None => ApiError::not_found(format!("no viewer file {name:?}")).into_response(),
    }
}

/// `GET /`: the viewer.
pub async fn index() -> Response {
    serve("index.html")
}

/// `GET /static/{name}`: one of the viewer's files.
pub async fn file(Path(name): Path<String>) -> Response {
    serve(&name)
}
