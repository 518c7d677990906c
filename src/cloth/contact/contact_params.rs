//! The checked contact options that `Params` carries: obstacles and
//! self-collision (the types only; `contact_check.rs` makes them from a
//! spec, the rest of this folder uses them).

use super::obstacles::Obstacle;

/// The safety net keeps pairs at least this fraction of the self-collision
/// thickness apart.
pub const MIN_DISTANCE_FRACTION: f64 = 0.6;

/// Checked contact options (part of `Params`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactParams {
    pub obstacles: Vec<Obstacle>,
    /// Off when `None`.
    pub self_collision: Option<SelfCollisionParams>,
}

impl ContactParams {
    /// Whether any contact is to be resolved.
    pub fn is_active(&self) -> bool {
        !self.obstacles.is_empty() || self.self_collision.is_some()
    }
}

/// Checked self-collision parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfCollisionParams {
    /// Repulsion range h, m.
    pub thickness: f64,
    /// Repulsion stiffness k, N/m.
    pub stiffness: f64,
    /// Pairs are pushed apart to at least this distance, m.
    pub min_distance: f64,
}
