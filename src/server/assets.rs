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
        "gl.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/gl.js"),
    ),
    (
        "lod.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/lod.js"),
    ),
    (
        "obstacles.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/obstacles.js"),
    ),
    (
        "frames.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/frames.js"),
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
    (
        "runs.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/runs.js"),
    ),
    (
        "api.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/api.js"),
    ),
    (
        "stream.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/stream.js"),
    ),
    (
        "frame_codec.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/frame_codec.js"),
    ),
    (
        "controls.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/controls.js"),
    ),
    (
        "drawing.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/drawing.js"),
    ),
    (
        "region.js",
        "text/javascript; charset=utf-8",
        include_bytes!("../../static/region.js"),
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

#[cfg(test)]
mod tests {
    use super::FILES;

    /// Every file in `static/` is embedded, so a new module cannot be
    /// forgotten in [`FILES`] (the page would fail to load it).
    #[test]
    fn every_static_file_is_served() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/static");
        let mut missing = Vec::new();
        for entry in std::fs::read_dir(dir).expect("static/") {
            let name = entry
                .expect("entry")
                .file_name()
                .into_string()
                .expect("utf-8 name");
            if !FILES.iter().any(|(n, _, _)| *n == name) {
                missing.push(name);
            }
        }
        assert!(missing.is_empty(), "static files not in FILES: {missing:?}");
    }
}
