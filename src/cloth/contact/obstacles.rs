//! Solid obstacles: a ground plane, spheres, axis-aligned boxes and
//! capsules, static or moving at a constant velocity.
//!
//! Contact is resolved after each integration step, particle by particle
//! and obstacle by obstacle in a fixed order (so a run is reproducible):
//!
//! 1. a particle closer to the surface than the obstacle's `thickness` (or
//!    inside it) is moved along the surface normal to `thickness` outside;
//! 2. if its velocity relative to the obstacle points inward, the normal
//!    part is removed (a perfectly inelastic contact), a change `dv_n`;
//! 3. Coulomb friction: the tangential relative speed drops by at most
//!    `mu dv_n`, and to zero if it was smaller (the particle sticks).
//!
//! Relative velocities are taken against the obstacle's own velocity, so a
//! particle resting on a moving box travels with it. Pinned particles are
//! never moved. This is the velocity-level contact of Bridson, Fedkiw &
//! Anderson (2002) without their repulsion forces; the kinetic energy it
//! removes is booked as `dissipated_contact`.

use nalgebra::Vector3;

/// The geometry of one obstacle at t = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// The half-space below the plane through `point` with unit `normal`.
    Plane {
        point: Vector3<f64>,
        normal: Vector3<f64>,
    },
    Sphere {
        center: Vector3<f64>,
        radius: f64,
    },
    /// Axis-aligned, `min < max` on every axis.
    Box {
        min: Vector3<f64>,
        max: Vector3<f64>,
    },
    /// The points within `radius` of the segment `a`-`b`.
    Capsule {
        a: Vector3<f64>,
        b: Vector3<f64>,
        radius: f64,
    },
}

/// One checked obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    pub shape: Shape,
    /// Contact distance outside the surface, m.
    pub thickness: f64,
    /// Coulomb coefficient mu.
    pub friction: f64,
    /// Constant velocity, m/s.
    pub velocity: Vector3<f64>,
}

/// Where a point is against a surface: signed distance (negative inside)
/// and the outward unit normal at the nearest surface point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub distance: f64,
    pub normal: Vector3<f64>,
}

/// Distance and normal of `x` from a ball of `radius` around `c`.
fn round(x: Vector3<f64>, c: Vector3<f64>, radius: f64) -> Surface {
    let d = x - c;
    let r = d.norm();
    let normal = if r > 0.0 { d / r } else { Vector3::y() };
    Surface {
        distance: r - radius,
        normal,
    }
}

impl Shape {
    /// The surface seen from `x` with the shape moved by `offset`.
    pub fn surface(&self, x: Vector3<f64>, offset: Vector3<f64>) -> Surface {
        match *self {
            Shape::Plane { point, normal } => Surface {
                distance: (x - point - offset).dot(&normal),
                normal,
            },
            Shape::Sphere { center, radius } => round(x, center + offset, radius),
            Shape::Capsule { a, b, radius } => {
                let (a, b) = (a + offset, b + offset);
                let ab = b - a;
                let len2 = ab.norm_squared();
                let s = if len2 > 0.0 {
                    ((x - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                round(x, a + ab * s, radius)
            }
            Shape::Box { min, max } => {
                let (min, max) = (min + offset, max + offset);
                let closest = x.zip_zip_map(&min, &max, |v, lo, hi| v.clamp(lo, hi));
                if closest != x {
                    return round(x, closest, 0.0);
                }
                // Inside: out through the nearest face.
                let mut best = Surface {
                    distance: f64::NEG_INFINITY,
                    normal: Vector3::y(),
                };
                for axis in 0..3 {
                    for (depth, sign) in [(x[axis] - min[axis], -1.0), (max[axis] - x[axis], 1.0)] {
                        if -depth > best.distance {
                            let mut normal = Vector3::zeros();
                            normal[axis] = sign;
                            best = Surface {
                                distance: -depth,
                                normal,
                            };
                        }
                    }
                }
                best
            }
        }
    }
}

/// What resolving one particle against one obstacle did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolved {
    pub x: Vector3<f64>,
    pub v: Vector3<f64>,
}

impl Obstacle {
    /// Resolve a particle at `x` with velocity `v` at time `t` (s): `None`
    /// if it is clear of the obstacle, else its new position and velocity.
    pub fn resolve(&self, x: Vector3<f64>, v: Vector3<f64>, t: f64) -> Option<Resolved> {
        let s = self.shape.surface(x, self.velocity * t);
        if s.distance.is_nan() || s.distance >= self.thickness {
            return None;
        }
        let n = s.normal;
        let x = x + n * (self.thickness - s.distance);
        let relative = v - self.velocity;
        let vn = relative.dot(&n);
        if vn >= 0.0 {
            return Some(Resolved { x, v });
        }
        let tangential = relative - n * vn;
        let speed = tangential.norm();
        let cut = self.friction * -vn;
        let kept = if speed <= cut {
            Vector3::zeros()
        } else {
            tangential * ((speed - cut) / speed)
        };
        Some(Resolved {
            x,
            v: self.velocity + kept,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obstacle(shape: Shape, friction: f64) -> Obstacle {
        Obstacle {
            shape,
            thickness: 0.01,
            friction,
            velocity: Vector3::zeros(),
        }
    }

    #[test]
    fn a_particle_inside_a_sphere_is_put_on_its_surface_plus_thickness() {
        let o = obstacle(
            Shape::Sphere {
                center: Vector3::zeros(),
                radius: 1.0,
            },
            0.0,
        );
        let r = o
            .resolve(
                Vector3::new(0.0, 0.5, 0.0),
                Vector3::new(0.0, -1.0, 0.0),
                0.0,
            )
            .expect("in contact");
        assert!((r.x - Vector3::new(0.0, 1.01, 0.0)).norm() < 1e-12);
        assert_eq!(r.v, Vector3::zeros());
    }

    #[test]
    fn friction_cuts_tangential_speed_by_mu_times_the_normal_change() {
        let plane = Shape::Plane {
            point: Vector3::zeros(),
            normal: Vector3::y(),
        };
        let (x, v) = (Vector3::new(0.0, -0.001, 0.0), Vector3::new(3.0, -2.0, 0.0));
        let slides = obstacle(plane, 0.5).resolve(x, v, 0.0).expect("contact");
        assert!((slides.v - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-12);
        let sticks = obstacle(plane, 2.0).resolve(x, v, 0.0).expect("contact");
        assert_eq!(sticks.v, Vector3::zeros());
    }

    #[test]
    fn a_box_pushes_out_through_its_nearest_face_and_a_capsule_along_its_axis() {
        let b = Shape::Box {
            min: Vector3::new(-1.0, -1.0, -1.0),
            max: Vector3::new(1.0, 1.0, 1.0),
        };
        let s = b.surface(Vector3::new(0.2, 0.9, 0.0), Vector3::zeros());
        assert!((s.distance + 0.1).abs() < 1e-12);
        assert_eq!(s.normal, Vector3::y());
        let outside = b.surface(Vector3::new(2.0, 2.0, 0.0), Vector3::zeros());
        assert!((outside.distance - 2f64.sqrt()).abs() < 1e-12);
        let c = Shape::Capsule {
            a: Vector3::zeros(),
            b: Vector3::new(2.0, 0.0, 0.0),
            radius: 0.5,
        };
        let s = c.surface(Vector3::new(1.0, 0.25, 0.0), Vector3::zeros());
        assert!((s.distance + 0.25).abs() < 1e-12);
        assert_eq!(s.normal, Vector3::y());
    }

    #[test]
    fn a_moving_obstacle_is_where_its_velocity_has_taken_it_and_carries_what_rests_on_it() {
        let o = Obstacle {
            velocity: Vector3::new(1.0, 0.0, 0.0),
            ..obstacle(
                Shape::Sphere {
                    center: Vector3::zeros(),
                    radius: 0.5,
                },
                10.0,
            )
        };
        assert!(
            o.resolve(Vector3::new(0.0, 0.4, 0.0), Vector3::zeros(), 2.0)
                .is_none()
        );
        let r = o
            .resolve(
                Vector3::new(2.0, 0.4, 0.0),
                Vector3::new(0.0, -1.0, 0.0),
                2.0,
            )
            .expect("contact at t = 2 s");
        assert!((r.v - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
