//! The spec's contact options and their validation: `obstacles` (solid
//! shapes the cloth cannot enter) and `self_collision` (repulsion between
//! particles that no spring joins).
//!
//! An obstacle is one flat JSON object whose `shape` says which of the
//! geometric fields it needs; validation names the missing or foreign ones,
//! so that an error points at `obstacles[2].radius` rather than at the list.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::obstacles::{Obstacle, Shape};
use super::selfcollide::SelfCollisionParams;
use super::{ContactParams, MIN_DISTANCE_FRACTION};
use crate::cloth::params::Checker;
use crate::cloth::spec::ClothSpec;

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
    fn name(self) -> &'static str {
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
    fn present(&self) -> [(&'static str, bool); 8] {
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

/// Whether `shape` takes the geometric field `name`.
fn takes(shape: ShapeKind, name: &str) -> bool {
    matches!(
        (shape, name),
        (ShapeKind::Plane, "point" | "normal")
            | (ShapeKind::Sphere, "center" | "radius")
            | (ShapeKind::Box, "min" | "max")
            | (ShapeKind::Capsule, "a" | "b" | "radius")
    )
}

/// Check the spec's contact options; `dt`, `mass` and `spacing` are the
/// spec's own (already checked, or `None` when they are not valid).
pub(crate) fn check(
    c: &mut Checker,
    spec: &ClothSpec,
    dt: Option<f64>,
    mass: Option<f64>,
    spacing: Option<f64>,
) -> ContactParams {
    let obstacles = spec
        .obstacles
        .iter()
        .enumerate()
        .filter_map(|(n, o)| obstacle(c, &format!("obstacles[{n}]"), o))
        .collect();
    let self_collision = spec
        .self_collision
        .as_ref()
        .and_then(|s| self_collision(c, s, dt, mass, spacing));
    ContactParams {
        obstacles,
        self_collision,
    }
}

fn obstacle(c: &mut Checker, at: &str, o: &ObstacleSpec) -> Option<Obstacle> {
    let before = c.errors.len();
    for (name, present) in o.present() {
        let wanted = takes(o.shape, name);
        if wanted && !present {
            c.fail(
                format!("{at}.{name}"),
                format!("is required for a {}", o.shape.name()),
            );
        } else if present && !wanted {
            c.fail(
                format!("{at}.{name}"),
                format!("is not a field of a {}", o.shape.name()),
            );
        }
    }
    let vector = |c: &mut Checker, name: &str, v: Option<[f64; 3]>| {
        v.inspect(|&v| c.vector(&format!("{at}.{name}"), v))
            .map(Vector3::from)
            .unwrap_or_else(Vector3::zeros)
    };
    let point = vector(c, "point", o.point);
    let normal = vector(c, "normal", o.normal);
    let center = vector(c, "center", o.center);
    let min = vector(c, "min", o.min);
    let max = vector(c, "max", o.max);
    let a = vector(c, "a", o.a);
    let b = vector(c, "b", o.b);
    let velocity = vector(c, "velocity", Some(o.velocity));
    if let Some(r) = o.radius {
        c.positive(&format!("{at}.radius"), r);
    }
    c.non_negative(&format!("{at}.thickness"), o.thickness);
    c.non_negative(&format!("{at}.friction"), o.friction);
    let radius = o.radius.unwrap_or(0.0);
    if c.errors.len() != before {
        return None;
    }
    let shape = match o.shape {
        ShapeKind::Plane => {
            let length = normal.norm();
            if length < f64::MIN_POSITIVE {
                c.fail(
                    format!("{at}.normal"),
                    format!("must not be zero, got {:?}", o.normal.unwrap_or_default()),
                );
                return None;
            }
            Shape::Plane {
                point,
                normal: normal / length,
            }
        }
        ShapeKind::Sphere => Shape::Sphere { center, radius },
        ShapeKind::Box => {
            for axis in 0..3 {
                if min[axis] >= max[axis] {
                    c.fail(
                        format!("{at}.max[{axis}]"),
                        format!(
                            "must be above min[{axis}] = {}, got {}",
                            min[axis], max[axis]
                        ),
                    );
                }
            }
            if c.errors.len() != before {
                return None;
            }
            Shape::Box { min, max }
        }
        ShapeKind::Capsule => Shape::Capsule { a, b, radius },
    };
    Some(Obstacle {
        shape,
        thickness: o.thickness,
        friction: o.friction,
        velocity,
    })
}

fn self_collision(
    c: &mut Checker,
    s: &SelfCollisionSpec,
    dt: Option<f64>,
    mass: Option<f64>,
    spacing: Option<f64>,
) -> Option<SelfCollisionParams> {
    let before = c.errors.len();
    c.positive("self_collision.thickness", s.thickness);
    c.positive("self_collision.stiffness", s.stiffness);
    if c.errors.len() != before {
        return None;
    }
    if let Some(spacing) = spacing
        && s.thickness > spacing
    {
        c.fail(
            "self_collision.thickness",
            format!(
                "must be at most grid.spacing = {spacing} m (a thicker cloth would push apart \
                 particles of the flat cloth at rest), got {}",
                s.thickness
            ),
        );
    }
    if let (Some(dt), Some(m)) = (dt, mass) {
        // A pair (reduced mass m / 2) oscillates at omega = sqrt(2 k / m);
        // the kick stays well inside its stable range at omega dt <= 1.
        let bound = m / (2.0 * dt * dt);
        if s.stiffness > bound {
            c.fail(
                "self_collision.stiffness",
                format!(
                    "must be at most particle_mass / (2 dt^2) = {bound:.4e} N/m at dt = {dt:e} s \
                     (the repulsion is stepped explicitly), got {:e}",
                    s.stiffness
                ),
            );
        }
    }
    (c.errors.len() == before).then_some(SelfCollisionParams {
        thickness: s.thickness,
        stiffness: s.stiffness,
        min_distance: MIN_DISTANCE_FRACTION * s.thickness,
    })
}
