//! The spec's contact options as JSON: `obstacles` (solid shapes the cloth
//! cannot enter) and `self_collision` (repulsion between particles that no
//! spring joins). `contact_check.rs` validates them.
//!
//! An obstacle is one flat JSON object whose `shape` says which of the
//! geometric fields it needs; validation names the missing or foreign ones,
//! so that an error points at `obstacles[2].radius` rather than at the list.

use serde::{Deserialize, Serialize};

/// The kinds of obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A half-space: `point` on its surface, `normal` pointing out of it.
    Plane,
    /// A ball: `center`, `radius`.
    Sphere,
    /// An axis-aligned box: corners `min` and `max`.
    Box,
    /// A segment from `a` to `b` thickened by `radius`.
    Capsule,
}

impl ShapeKind {
    pub(super) fn name(self) -> &'static str {
        match self {
            ShapeKind::Plane => "plane",
            ShapeKind::Sphere => "sphere",
            ShapeKind::Box => "box",
            ShapeKind::Capsule => "capsule",
        }
    }
}

/// One solid obstacle, as written in the spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub shape: ShapeKind,
    /// Plane: a point of its surface at t = 0, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f64; 3]>,
    /// Plane: the outward normal (any length above 0; made unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f64; 3]>,
    /// Sphere: centre at t = 0, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 3]>,
    /// Sphere and capsule: radius, m. Above 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Box: the lowest corner at t = 0, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<[f64; 3]>,
    /// Box: the highest corner at t = 0, m; above `min` on every axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<[f64; 3]>,
    /// Capsule: one end of its axis at t = 0, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<[f64; 3]>,
    /// Capsule: the other end of its axis at t = 0, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<[f64; 3]>,
    /// Particles are kept this far outside the surface, m. 0 or more.
    /// Default 0.01.
    #[serde(default = "default_thickness")]
    pub thickness: f64,
    /// Coulomb friction coefficient mu, 0 or more. Default 0.3.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Constant velocity of the whole obstacle, m/s. Default (0, 0, 0):
    /// static.
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// Self-collision: particles no spring joins repel once closer than
/// `thickness`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelfCollisionSpec {
    /// Distance below which two particles repel, m. Above 0, at most
    /// `grid.spacing`.
    pub thickness: f64,
    /// Stiffness k of the repulsion `U = k (thickness - r)^2 / 2`, N/m.
    /// Above 0, at most `particle_mass / (2 dt^2)`.
    pub stiffness: f64,
}

fn default_thickness() -> f64 {
    0.01
}
fn default_friction() -> f64 {
    0.3
}

impl ObstacleSpec {
    /// Whether each geometric field is present.
    pub(super) fn present(&self) -> [(&'static str, bool); 8] {
        [
            ("point", self.point.is_some()),
            ("normal", self.normal.is_some()),
            ("center", self.center.is_some()),
            ("radius", self.radius.is_some()),
            ("min", self.min.is_some()),
            ("max", self.max.is_some()),
            ("a", self.a.is_some()),
            ("b", self.b.is_some()),
        ]
    }
}
