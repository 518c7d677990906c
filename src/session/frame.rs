//! What a session publishes: frames (latest wins) and events.

use serde::Serialize;

use crate::cloth::Observables;
use crate::io::frame_codec;

/// One recorded step, ready to encode for clients.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frames published before this one by the session (to count skips).
    pub seq: u64,
    pub step: u64,
    /// s.
    pub time: f64,
    /// x, y, z per particle, m.
    pub positions: Vec<f32>,
    /// Per-particle elastic energy, J.
    pub strain_energy: Vec<f32>,
    pub observables: Observables,
    /// The hash of positions and velocities, bit for bit
    /// (`cloth::State::hash`): a replay's frame and its original's agree.
    pub state_hash: u64,
    /// The binary frame with both fields (positions and strain energy),
    /// encoded once on the simulation thread (`io::frame_codec`). Every
    /// client whose subscription has both fields (the default) is sent
    /// these same bytes, shared, not copied; only a client that subscribed
    /// to one field alone gets a frame encoded for it (`server::ws`).
    pub encoded: bytes::Bytes,
    /// The `observables` JSON message (UTF-8 text), encoded once on the
    /// simulation thread and sent, shared, to every client that subscribed
    /// to observables.
    pub observables_json: bytes::Bytes,
}

impl Frame {
    /// The frame of one recorded step, with its binary frame (both fields)
    /// and its `observables` message encoded once, here, for every client.
    pub fn new(
        seq: u64,
        positions: Vec<f32>,
        strain_energy: Vec<f32>,
        observables: Observables,
        state_hash: u64,
    ) -> Self {
        let encoded = frame_codec::encode(
            observables.step,
            observables.time,
            &positions,
            &strain_energy,
            frame_codec::POSITIONS | frame_codec::STRAIN_ENERGY,
        );
        let mut obs = serde_json::to_value(observables).unwrap_or(serde_json::Value::Null);
        obs["type"] = serde_json::json!("observables");
        obs["state_hash"] = serde_json::json!(hex(state_hash));
        Self {
            seq,
            step: observables.step,
            time: observables.time,
            positions,
            strain_energy,
            observables,
            state_hash,
            encoded: encoded.into(),
            observables_json: obs.to_string().into(),
        }
    }
}

/// A state hash as the API writes it: 16 hex digits (a JSON number could
/// not hold 64 bits exactly).
pub fn hex(hash: u64) -> String {
    format!("{hash:016x}")
}

/// A session's lifecycle state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    Running,
    Paused,
    /// A batch session that ran its whole duration (or came to rest).
    Finished,
    Diverged,
    /// Deleted, or ended by the server shutting down.
    Stopped,
}

impl Status {
    /// Whether the worker has ended.
    pub fn is_final(self) -> bool {
        matches!(self, Status::Finished | Status::Diverged | Status::Stopped)
    }

    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Paused => "paused",
            Status::Finished => "finished",
            Status::Diverged => "diverged",
            Status::Stopped => "stopped",
        }
    }
}

/// Something clients should hear about, in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Event {
    /// The status changed.
    Status {
        status: Status,
        step: u64,
        #[serde(skip_serializing_if = "Option::is_none")]
        reason: Option<String>,
    },
    /// A control operation took effect before step `step`.
    Applied { op: String, step: u64 },
    /// The particles held fixed changed (flat indices `j * nx + i`).
    Pinned { pinned: Vec<usize>, step: u64 },
    /// The cloth tore (or a reset mended it): the render mesh's triangles
    /// now, flat (three particle indices each), and the springs broken so
    /// far.
    Topology {
        triangles: Vec<u32>,
        broken_springs: usize,
        step: u64,
    },
}
