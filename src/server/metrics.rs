//! `GET /metrics`: this replica's metrics in the Prometheus text format,
//! on the `prometheus` crate (docs/dependencies.md says why).
//!
//! - `http_server_request_duration_seconds`: a histogram of every HTTP
//!   request's time to its response (a WebSocket's to its upgrade), named
//!   and labelled as OpenTelemetry's `http.server.request.duration`
//!   (`http_request_method`, `http_route`, `http_response_status_code`),
//!   recorded by the outermost middleware, so requests refused by the
//!   guard, the rate limit or the token check count too;
//! - `telar_step_duration_seconds`, `telar_frames_sent_total` and the
//!   other counters the session floor keeps (`session::counters`);
//! - the gauges read at each scrape: sessions and studies by status, each
//!   session's steps a second, equilibrium solves, open connections;
//! - `telar_build_info`: 1, labelled with the version, the target and the
//!   build profile.
//!
//! The route label is the route's pattern (`/api/v1/sessions/{id}`), never
//! the path a client sent: one series per route, not per session.

use std::sync::Mutex;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use prometheus::{
    Encoder, GaugeVec, HistogramOpts, HistogramVec, IntGauge, IntGaugeVec, Opts, Registry,
    TextEncoder,
};

use super::{AppState, studies};
use crate::session::Status;

/// OpenTelemetry's advice for `http.server.request.duration`, in seconds.
const HTTP_BUCKETS: [f64; 14] = [
    0.005, 0.01, 0.025, 0.05, 0.075, 0.1, 0.25, 0.5, 0.75, 1.0, 2.5, 5.0, 7.5, 10.0,
];

/// The methods labelled as themselves; any other is `_OTHER` (as
/// OpenTelemetry says), so a client cannot make new series at will.
const METHODS: [Method; 9] = [
    Method::GET,
    Method::HEAD,
    Method::POST,
    Method::PUT,
    Method::DELETE,
    Method::CONNECT,
    Method::OPTIONS,
    Method::TRACE,
    Method::PATCH,
];

/// The registry and the metrics the server itself updates.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    http: HistogramVec,
    sessions: IntGaugeVec,
    steps_per_second: GaugeVec,
    studies: IntGaugeVec,
    solves: IntGauge,
    /// One scrape at a time: each sets the gauges it then encodes.
    scrape: Mutex<()>,
}

impl Metrics {
    /// A registry holding the session floor's counters, the connection
    /// counts, and the server's own metrics.
    pub fn new(
        counters: &crate::session::Counters,
        connections: &super::listen::ConnectionStats,
    ) -> Self {
        let registry = Registry::new();
        let http = HistogramVec::new(
            HistogramOpts::new(
                "http_server_request_duration_seconds",
                "Duration of HTTP server requests, to the response's head \
                 (OpenTelemetry http.server.request.duration).",
            )
            .buckets(HTTP_BUCKETS.to_vec()),
            &[
                "http_request_method",
                "http_route",
                "http_response_status_code",
            ],
        )
        .expect("a valid histogram");
        let sessions = IntGaugeVec::new(
            Opts::new("telar_sessions", "Sessions by status."),
            &["status"],
        )
        .expect("a valid gauge");
        let steps_per_second = GaugeVec::new(
            Opts::new(
                "telar_steps_per_second",
                "Steps per second of each session, over its last half second or more.",
            ),
            &["session"],
        )
        .expect("a valid gauge");
        let studies = IntGaugeVec::new(
            Opts::new("telar_studies", "Studies by status."),
            &["status"],
        )
        .expect("a valid gauge");
        let solves = IntGauge::new("telar_equilibrium_solves", "Equilibrium solves running.")
            .expect("a valid gauge");
        let build = IntGaugeVec::new(
            Opts::new(
                "telar_build_info",
                "1, labelled with the version, target and build profile of this server.",
            ),
            &["version", "target_arch", "target_os", "profile"],
        )
        .expect("a valid gauge");
        let profile = if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        };
        build
            .with_label_values(&[
                env!("CARGO_PKG_VERSION"),
                std::env::consts::ARCH,
                std::env::consts::OS,
                profile,
            ])
            .set(1);
        let mut all: Vec<Box<dyn prometheus::core::Collector>> = counters.collectors();
        all.push(Box::new(connections.open.clone()));
        all.push(Box::new(connections.refused.clone()));
        all.push(Box::new(http.clone()));
        all.push(Box::new(sessions.clone()));
        all.push(Box::new(steps_per_second.clone()));
        all.push(Box::new(studies.clone()));
        all.push(Box::new(solves.clone()));
        all.push(Box::new(build));
        for c in all {
            registry
                .register(c)
                .expect("each metric registered once, under its own name");
        }
        Self {
            registry,
            http,
            sessions,
            steps_per_second,
            studies,
            solves,
            scrape: Mutex::new(()),
        }
    }

    /// Count one request.
    fn observe(&self, method: &Method, route: &str, status: u16, seconds: f64) {
        let method = if METHODS.contains(method) {
            method.as_str()
        } else {
            "_OTHER"
        };
        self.http
            .with_label_values(&[method, route, &status.to_string()])
            .observe(seconds);
    }

    /// The exposition: the gauges read from `state` now, then every metric.
    fn render(&self, state: &AppState) -> String {
        let _one = self.scrape.lock().unwrap_or_else(|e| e.into_inner());
        let sessions = state.registry.list();
        for status in [
            Status::Running,
            Status::Paused,
            Status::Finished,
            Status::Diverged,
            Status::Stopped,
        ] {
            let n = sessions
                .iter()
                .filter(|s| s.live().status == status)
                .count();
            self.sessions
                .with_label_values(&[status.name()])
                .set(n as i64);
        }
        // Sessions come and go: only today's have a series.
        self.steps_per_second.reset();
        for s in &sessions {
            self.steps_per_second
                .with_label_values(&[s.id.as_str()])
                .set(s.live().steps_per_second);
        }
        for (status, n) in studies::counts(state) {
            self.studies.with_label_values(&[status]).set(n as i64);
        }
        self.solves.set(state.solves.running() as i64);
        let mut out = Vec::new();
        TextEncoder::new()
            .encode(&self.registry.gather(), &mut out)
            .expect("text encoding into memory");
        String::from_utf8(out).expect("the text format is UTF-8")
    }
}

/// Middleware: observe each request's duration, by method, route pattern
/// and status.
pub async fn record(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_owned())
        .unwrap_or_default();
    let start = Instant::now();
    let response = next.run(req).await;
    state.metrics.observe(
        &method,
        &route,
        response.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    response
}

/// `GET /metrics`.
pub async fn metrics(State(state): State<AppState>) -> impl IntoResponse {
    let body = state.metrics.render(&state);
    ([(header::CONTENT_TYPE, prometheus::TEXT_FORMAT)], body)
}
