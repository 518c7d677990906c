//! The spec's contact options checked into [`ContactParams`]: each error
//! names its field (`obstacles[2].radius`).

use nalgebra::Vector3;

use super::contact_params::{ContactParams, MIN_DISTANCE_FRACTION, SelfCollisionParams};
use super::obstacles::{Obstacle, Shape};
use super::spec::{ObstacleSpec, SelfCollisionSpec, ShapeKind};
use crate::cloth::checker::Checker;
use crate::cloth::spec::ClothSpec;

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
        .and_then(|s| self_collision(c, s, dt, mass, spacing, spec.mesh.is_some()));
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
    mesh: bool,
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
                "must be at most {} = {spacing} m (a thicker cloth would push apart \
                 particles of the flat cloth at rest), got {}",
                if mesh {
                    "the mesh's shortest edge"
                } else {
                    "grid.spacing"
                },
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
