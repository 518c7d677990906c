//! What the session floor counts for `/metrics`: frames sent and dropped,
//! stream clients, sessions created, slow clients closed, and the wall
//! time of a step. Each is a `prometheus` metric (an atomic behind an
//! `Arc`: cheap to update from a worker or a stream task); the server
//! registers them with its registry (`server::metrics`).

use prometheus::{Histogram, HistogramOpts, IntCounter, IntGauge};

/// Step durations' bucket bounds: 1 µs to about 1 s, doubling (a 4 x 4
/// cloth steps in microseconds, a 256 x 256 one with self-collision in
/// tens of milliseconds).
pub const STEP_BUCKETS: (f64, f64, usize) = (1e-6, 2.0, 21);

/// The counters of one registry of sessions.
#[derive(Debug, Clone)]
pub struct Counters {
    /// `telar_frames_sent_total`.
    pub frames_sent: IntCounter,
    /// `telar_frames_dropped_total`.
    pub frames_dropped: IntCounter,
    /// `telar_websocket_clients`.
    pub ws_clients: IntGauge,
    /// `telar_sessions_created_total`.
    pub sessions_created: IntCounter,
    /// `telar_ws_slow_clients_closed_total`: WebSocket clients closed
    /// (1008) for not keeping up: a send not taken, or a ping not
    /// answered, within the send timeout.
    pub ws_slow_clients_closed: IntCounter,
    /// `telar_step_duration_seconds`: the wall time of one step, as the
    /// mean over each slice of steps a worker takes at once (a few
    /// milliseconds of work; one observation per slice).
    pub step_seconds: Histogram,
}

impl Default for Counters {
    fn default() -> Self {
        let (start, factor, count) = STEP_BUCKETS;
        let buckets = prometheus::exponential_buckets(start, factor, count)
            .expect("constant, valid bucket bounds");
        Self {
            frames_sent: counter(
                "telar_frames_sent_total",
                "Binary frames sent to WebSocket clients.",
            ),
            frames_dropped: counter(
                "telar_frames_dropped_total",
                "Frames a client skipped because it was slower than the session.",
            ),
            ws_clients: IntGauge::new("telar_websocket_clients", "WebSocket clients connected.")
                .expect("a valid metric name"),
            sessions_created: counter("telar_sessions_created_total", "Sessions created."),
            ws_slow_clients_closed: counter(
                "telar_ws_slow_clients_closed_total",
                "WebSocket clients closed (1008) for taking no message, or answering no ping, \
                 within --ws-send-timeout.",
            ),
            step_seconds: Histogram::with_opts(
                HistogramOpts::new(
                    "telar_step_duration_seconds",
                    "Wall time of one step, averaged over each slice of steps a session's \
                     worker takes at once (one observation per slice of a few milliseconds).",
                )
                .buckets(buckets),
            )
            .expect("a valid histogram"),
        }
    }
}

fn counter(name: &str, help: &str) -> IntCounter {
    IntCounter::new(name, help).expect("a valid metric name")
}

impl Counters {
    /// Every metric here, to register with a server's registry.
    pub fn collectors(&self) -> Vec<Box<dyn prometheus::core::Collector>> {
        vec![
            Box::new(self.frames_sent.clone()),
            Box::new(self.frames_dropped.clone()),
            Box::new(self.ws_clients.clone()),
            Box::new(self.sessions_created.clone()),
            Box::new(self.ws_slow_clients_closed.clone()),
            Box::new(self.step_seconds.clone()),
        ]
    }
}
