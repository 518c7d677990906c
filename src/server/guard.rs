//! Cross-site protection and the last word on error shapes: a middleware in
//! front of every route (`docs/limits.md`, "Cross-site requests" and
//! "Input contract").
//!
//! In order, for every request:
//!
//! 1. **Host.** The `Host` must be one this server answers to (a DNS
//!    rebinding page sends its own name): loopback names and addresses,
//!    the bound address (any IP literal when bound to an unspecified
//!    address), the `--advertise-url` host, and `--allow-host`. Else `403
//!    forbidden_host`. `/healthz` and `/readyz` skip this check: they say
//!    nothing about sessions, and probes name the pod however they like.
//! 2. **Origin.** A state-changing request (POST, PUT, PATCH, DELETE) and a
//!    WebSocket upgrade from a browser must come from the server's own
//!    origin (the origin whose host and port are the request's `Host`) or
//!    one given with `--allow-origin`. A request without `Origin` whose
//!    `Sec-Fetch-Site` is `cross-site` or `same-site` is refused too. Else
//!    `403 forbidden_origin`.
//! 3. **Path.** Every path segment must be UTF-8 once percent-decoded; else
//!    `400 bad_path` naming the route's parameter.
//! 4. **Content type.** A state-changing request with a body must send
//!    `Content-Type: application/json`; one without a body may send none
//!    or `application/json`, nothing else (so no "simple" CORS request,
//!    `text/plain`, a form, `multipart/form-data`, reaches a handler).
//!    Else `415 unsupported_media_type`.
//!
//! Then the route runs; an error answer that is not JSON (the framework's
//! own rejections) is rewritten into the JSON error shape. An allowed
//! foreign origin gets CORS headers, and its preflight (`OPTIONS` with
//! `Access-Control-Request-Method`) an answer, so a page there can use the
//! API from a browser.

use std::net::{IpAddr, SocketAddr};

use axum::body::Body;
use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderMap, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::{ApiError, AppState};

/// The largest error body from the framework that is carried over into the
/// JSON message; longer ones are cut.
const MAX_ERROR_TEXT: usize = 1024;

/// Who may talk to this server: the checks of the module docs.
#[derive(Debug, Clone)]
pub struct Guard {
    /// `--allow-origin`, lower case, without a trailing `/`.
    origins: Vec<String>,
    any_origin: bool,
    /// `--allow-host`, lower case: names, IP literals, `*.suffix`.
    hosts: Vec<String>,
    any_host: bool,
    /// The address the server is bound to.
    bound: IpAddr,
    /// The host of `--advertise-url`, lower case.
    advertised: Option<String>,
}

impl Guard {
    /// A guard for a server bound to `addr` with these settings.
    pub fn new(
        addr: SocketAddr,
        allowed_origins: &[String],
        allowed_hosts: &[String],
        advertise_url: Option<&str>,
    ) -> Self {
        let clean = |list: &[String]| -> Vec<String> {
            list.iter()
                .map(|s| s.trim().trim_end_matches('/').to_ascii_lowercase())
                .filter(|s| !s.is_empty())
                .collect()
        };
        let origins = clean(allowed_origins);
        let hosts = clean(allowed_hosts);
        let advertised = advertise_url.map(|u| {
            let rest = u
                .strip_prefix("http://")
                .or_else(|| u.strip_prefix("https://"))
                .unwrap_or(u);
            split_host(rest.split('/').next().unwrap_or("")).0
        });
        Self {
            any_origin: origins.iter().any(|o| o == "*"),
            any_host: hosts.iter().any(|h| h == "*"),
            origins,
            hosts,
            bound: addr.ip(),
            advertised,
        }
    }

    /// Whether this server answers to the `Host` `host` (`name[:port]`).
    pub fn host_allowed(&self, host: &str) -> bool {
        if self.any_host {
            return true;
        }
        let (name, _) = split_host(host);
        if name.is_empty() {
            return false;
        }
        if name == "localhost" {
            return true;
        }
        if let Ok(ip) = name
            .trim_start_matches('[')
            .trim_end_matches(']')
            .parse::<IpAddr>()
        {
            // An IP literal cannot be rebound: a page that sends it was
            // loaded from that address.
            if ip.is_loopback() || ip == self.bound || self.bound.is_unspecified() {
                return true;
            }
        }
        if self.advertised.as_deref() == Some(name.as_str()) {
            return true;
        }
        self.hosts.iter().any(|h| match h.strip_prefix("*.") {
            Some(suffix) => name
                .strip_suffix(suffix)
                .is_some_and(|head| head.len() > 1 && head.ends_with('.')),
            None => *h == name,
        })
    }

    /// Whether `origin` is one of `--allow-origin`.
    fn origin_listed(&self, origin: &str) -> bool {
        let o = origin.trim_end_matches('/').to_ascii_lowercase();
        self.any_origin || self.origins.contains(&o)
    }
}

/// Whether a browser request with these headers comes from an origin that
/// may change state or open the stream: none (not a browser), the server's
/// own (scheme, host and port of `Host`) or one of `--allow-origin`.
/// `Origin: null` is a foreign origin.
pub fn origin_allowed(headers: &HeaderMap, allowed: &[String]) -> bool {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return !matches!(
            headers
                .get("sec-fetch-site")
                .and_then(|v| v.to_str().ok())
                .map(str::to_ascii_lowercase)
                .as_deref(),
            Some("cross-site" | "same-site")
        );
    };
    let Ok(origin) = origin.to_str() else {
        return false;
    };
    let o = origin.trim_end_matches('/').to_ascii_lowercase();
    if allowed
        .iter()
        .any(|a| a == "*" || a.trim_end_matches('/').eq_ignore_ascii_case(&o))
    {
        return true;
    }
    let host = request_host(headers).unwrap_or_default();
    same_origin(&o, &host)
}

/// Whether the origin `origin` (lower case) is `http://` or `https://`
/// followed by `host` (a `Host` header), as the stream has always compared
/// them.
fn same_origin(origin: &str, host: &str) -> bool {
    let Some(rest) = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
    else {
        return false;
    };
    let h = split_host(host);
    !h.0.is_empty() && split_host(rest) == h
}

/// `name[:port]` or `[v6][:port]` as (lower-case name, port).
fn split_host(host: &str) -> (String, Option<String>) {
    let host = host.trim();
    let (name, port) = if host.starts_with('[') {
        match host.find(']') {
            Some(end) => {
                let port = host[end + 1..].strip_prefix(':');
                (&host[..=end], port)
            }
            None => (host, None),
        }
    } else {
        match host.rsplit_once(':') {
            Some((n, p)) if !n.contains(':') => (n, Some(p)),
            _ => (host, None),
        }
    };
    (
        name.to_ascii_lowercase(),
        port.filter(|p| !p.is_empty()).map(str::to_string),
    )
}

/// The `Host` of a request.
fn request_host(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .map(str::to_string)
}

fn state_changing(m: &Method) -> bool {
    !matches!(
        *m,
        Method::GET | Method::HEAD | Method::OPTIONS | Method::TRACE
    )
}

fn is_upgrade(headers: &HeaderMap) -> bool {
    headers
        .get(header::UPGRADE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.to_ascii_lowercase().contains("websocket"))
}

/// The media type of `Content-Type` (no parameters, lower case); `None`
/// without the header, `Some("")` when it cannot be read.
fn media_type(headers: &HeaderMap) -> Option<String> {
    headers.get(header::CONTENT_TYPE).map(|v| {
        v.to_str()
            .unwrap_or("")
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase()
    })
}

fn has_body(headers: &HeaderMap) -> bool {
    if headers.contains_key(header::TRANSFER_ENCODING) {
        return true;
    }
    headers
        .get(header::CONTENT_LENGTH)
        .is_some_and(|v| v.to_str().ok().map(str::trim) != Some("0"))
}

/// Whether `segment`, percent-decoded, is UTF-8.
fn decodes_to_utf8(segment: &str) -> bool {
    let b = segment.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut k = 0;
    while k < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[k] == b'%'
            && k + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[k + 1]), hex(b[k + 2]))
        {
            out.push((h * 16 + l) as u8);
            k += 3;
        } else {
            out.push(b[k]);
            k += 1;
        }
    }
    std::str::from_utf8(&out).is_ok()
}

/// The first path segment that is not UTF-8 once decoded, named by the
/// route's parameter at that place (`id`, `name`) or `path`.
fn bad_segment(path: &str, route: Option<&str>) -> Option<String> {
    let k = path.split('/').position(|s| !decodes_to_utf8(s))?;
    let name = route
        .and_then(|r| r.split('/').nth(k))
        .and_then(|s| s.strip_prefix('{'))
        .and_then(|s| s.strip_suffix('}'))
        .unwrap_or("path");
    Some(name.to_string())
}

fn refuse(status: StatusCode, code: &'static str, message: impl Into<String>) -> Response {
    ApiError::new(status, code, message).into_response()
}

/// The middleware: the checks of the module docs, then the route, then its
/// error answer in the JSON shape.
pub async fn guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let g = &state.guard;
    let path = req.uri().path().to_string();
    let headers = req.headers();
    let probe = matches!(path.as_str(), "/healthz" | "/readyz");
    if !probe
        && let Some(host) = request_host(headers)
        && !g.host_allowed(&host)
    {
        return refuse(
            StatusCode::FORBIDDEN,
            "forbidden_host",
            format!(
                "this server does not answer to the host {host:?}; start it with \
                 --allow-host to allow it"
            ),
        );
    }
    let origin = headers
        .get(header::ORIGIN)
        .and_then(|o| o.to_str().ok())
        .map(str::to_string);
    // A listed foreign origin (not the server's own) gets CORS headers.
    let cors = origin.clone().filter(|o| {
        g.origin_listed(o)
            && !same_origin(
                &o.to_ascii_lowercase(),
                &request_host(headers).unwrap_or_default(),
            )
    });
    if req.method() == Method::OPTIONS
        && headers.contains_key(header::ACCESS_CONTROL_REQUEST_METHOD)
        && let Some(o) = &cors
    {
        let mut r = StatusCode::NO_CONTENT.into_response();
        add_cors(r.headers_mut(), o);
        let h = r.headers_mut();
        h.insert(
            header::ACCESS_CONTROL_ALLOW_METHODS,
            HeaderValue::from_static("GET, POST, PUT, DELETE"),
        );
        h.insert(
            header::ACCESS_CONTROL_ALLOW_HEADERS,
            HeaderValue::from_static("content-type"),
        );
        h.insert(
            header::ACCESS_CONTROL_MAX_AGE,
            HeaderValue::from_static("600"),
        );
        return r;
    }
    let changing = state_changing(req.method());
    if (changing || is_upgrade(headers)) && !origin_allowed(headers, &state.allowed_origins) {
        let from = origin.map_or_else(
            || "a cross-site page (Sec-Fetch-Site)".to_string(),
            |o| format!("the origin {o:?}"),
        );
        return refuse(
            StatusCode::FORBIDDEN,
            "forbidden_origin",
            format!(
                "requests that change state or open the stream may not come from {from}; \
                 start the server with --allow-origin to allow it"
            ),
        );
    }
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(MatchedPath::as_str);
    if let Some(field) = bad_segment(&path, route) {
        return ApiError::new(
            StatusCode::BAD_REQUEST,
            "bad_path",
            format!("{field}: the path segment is not UTF-8 once percent-decoded"),
        )
        .with_field(field)
        .into_response();
    }
    if changing {
        let media = media_type(headers);
        let json = media.as_deref() == Some("application/json");
        let ok = if has_body(headers) {
            json
        } else {
            media.is_none() || json
        };
        if !ok {
            let sent = media.map_or_else(|| "none".to_string(), |m| format!("{m:?}"));
            return refuse(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_media_type",
                format!(
                    "a request that changes state takes Content-Type: application/json \
                     (or, without a body, no Content-Type); it sent {sent}"
                ),
            );
        }
    }
    let mut r = json_error(next.run(req).await).await;
    if let Some(o) = &cors {
        add_cors(r.headers_mut(), o);
    }
    r
}

fn add_cors(h: &mut HeaderMap, origin: &str) {
    if let Ok(v) = HeaderValue::from_str(origin) {
        h.insert(header::ACCESS_CONTROL_ALLOW_ORIGIN, v);
        h.append(header::VARY, HeaderValue::from_static("origin"));
    }
}

/// An error answer that is not JSON, in the JSON shape (its text as the
/// message); any other answer as it is.
async fn json_error(r: Response) -> Response {
    let status = r.status();
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if status.as_u16() < 400 || is_json {
        return r;
    }
    let (mut parts, body) = r.into_parts();
    let text = axum::body::to_bytes(body, MAX_ERROR_TEXT * 4)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_string())
        .unwrap_or_default();
    let mut message: String = text.chars().take(MAX_ERROR_TEXT).collect();
    if message.is_empty() {
        message = status.canonical_reason().unwrap_or("error").to_string();
    }
    let code = match status.as_u16() {
        404 => "not_found",
        405 => "method_not_allowed",
        413 => "body_too_large",
        415 => "unsupported_media_type",
        422 => "invalid_body",
        429 => "limit_reached",
        503 => "unavailable",
        s if s >= 500 => "internal",
        _ => "bad_request",
    };
    let fresh = ApiError::new(status, code, message).into_response();
    let (fresh_parts, body) = fresh.into_parts();
    parts.headers.remove(header::CONTENT_LENGTH);
    if let Some(ct) = fresh_parts.headers.get(header::CONTENT_TYPE) {
        parts.headers.insert(header::CONTENT_TYPE, ct.clone());
    }
    Response::from_parts(parts, Body::new(body))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn guard(addr: &str, hosts: &[&str], advertise: Option<&str>) -> Guard {
        let hosts: Vec<String> = hosts.iter().map(|h| h.to_string()).collect();
        Guard::new(addr.parse().expect("addr"), &[], &hosts, advertise)
    }

    #[test]
    fn hosts() {
        let g = guard("127.0.0.1:8080", &[], None);
        for ok in [
            "localhost:8080",
            "LOCALHOST",
            "127.0.0.1:1",
            "[::1]:8080",
            "[::1]",
        ] {
            assert!(g.host_allowed(ok), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "10.0.0.1:8080",
            "",
            "localhost.evil.example",
        ] {
            assert!(!g.host_allowed(bad), "{bad}");
        }
        let any_ip = guard("0.0.0.0:8080", &[], Some("http://telar.internal:8080"));
        assert!(any_ip.host_allowed("10.42.0.17:8080"));
        assert!(any_ip.host_allowed("[fd00::1]:8080"));
        assert!(any_ip.host_allowed("telar.internal"));
        assert!(!any_ip.host_allowed("evil.example:8080"));
        let listed = guard("10.0.0.5:80", &["telar", "*.svc.cluster.local"], None);
        assert!(listed.host_allowed("10.0.0.5"));
        assert!(!listed.host_allowed("10.0.0.6"));
        assert!(listed.host_allowed("telar:80"));
        assert!(listed.host_allowed("telar.default.svc.cluster.local"));
        assert!(!listed.host_allowed("svc.cluster.local"));
        assert!(!listed.host_allowed("evilsvc.cluster.local"));
    }

    #[test]
    fn origins() {
        let h = |origin: Option<&str>, host: &str, site: Option<&str>| {
            let mut m = HeaderMap::new();
            m.insert(header::HOST, host.parse().expect("host"));
            if let Some(o) = origin {
                m.insert(header::ORIGIN, o.parse().expect("origin"));
            }
            if let Some(s) = site {
                m.insert("sec-fetch-site", s.parse().expect("site"));
            }
            m
        };
        let none: &[String] = &[];
        assert!(origin_allowed(&h(None, "localhost:8", None), none));
        assert!(origin_allowed(
            &h(Some("http://localhost:8"), "localhost:8", None),
            none
        ));
        assert!(origin_allowed(
            &h(Some("https://X.example"), "x.example", None),
            none
        ));
        assert!(!origin_allowed(
            &h(Some("http://x.example:81"), "x.example:80", None),
            none
        ));
        assert!(!origin_allowed(
            &h(Some("ftp://x.example"), "x.example", None),
            none
        ));
        assert!(!origin_allowed(
            &h(Some("http://evil.example"), "localhost:8", None),
            none
        ));
        assert!(!origin_allowed(&h(Some("null"), "localhost:8", None), none));
        assert!(!origin_allowed(
            &h(None, "localhost:8", Some("cross-site")),
            none
        ));
        assert!(origin_allowed(
            &h(None, "localhost:8", Some("same-origin")),
            none
        ));
        let allowed = vec!["http://app.example".to_string()];
        assert!(origin_allowed(
            &h(Some("http://app.example"), "localhost:8", None),
            &allowed
        ));
    }

    #[tokio::test]
    async fn plain_text_errors_become_json() {
        let text = (StatusCode::BAD_REQUEST, "Invalid URL: bad").into_response();
        let r = json_error(text).await;
        assert_eq!(r.status(), StatusCode::BAD_REQUEST);
        assert_eq!(r.headers()[header::CONTENT_TYPE], "application/json");
        let body = axum::body::to_bytes(r.into_body(), 4096)
            .await
            .expect("body");
        let v: serde_json::Value = serde_json::from_slice(&body).expect("json");
        assert_eq!(v["error"]["code"], "bad_request");
        assert_eq!(v["error"]["message"], "Invalid URL: bad");
        let empty = json_error(StatusCode::METHOD_NOT_ALLOWED.into_response()).await;
        let body = axum::body::to_bytes(empty.into_body(), 4096)
            .await
            .expect("body");
        let v: serde_json::Value = serde_json::from_slice(&body).expect("json");
        assert_eq!(v["error"]["code"], "method_not_allowed");
        assert_eq!(v["error"]["message"], "Method Not Allowed");
        let fine = json_error((StatusCode::OK, "text").into_response()).await;
        assert_eq!(
            fine.headers()[header::CONTENT_TYPE],
            "text/plain; charset=utf-8"
        );
    }

    #[test]
    fn paths() {
        assert_eq!(
            bad_segment("/api/v1/sessions/%FF", Some("/api/v1/sessions/{id}")),
            Some("id".to_string())
        );
        assert_eq!(
            bad_segment(
                "/api/v1/sessions/s1/files/%c3%28",
                Some("/api/v1/sessions/{id}/files/{name}")
            ),
            Some("name".to_string())
        );
        assert_eq!(bad_segment("/api/v1/sessions/%C3%A9%", None), None);
        assert_eq!(bad_segment("/x/%FF", None), Some("path".to_string()));
    }
}
