//! The aerodynamic wind: drag along the relative wind, lift across it, in
//! proportion to area and speed squared; its work in the energy books.

use crate::common;

use common::{blank, sim, with_method};
use nalgebra::Vector3;
use telar::cloth::forces::aero::{gather, triangle_force};
use telar::cloth::params::Aero;
use telar::cloth::spec::{Method, Orientation, PinPreset, WindModelName};
use telar::cloth::state::Field3;

const AERO: Aero = Aero {
    air_density: 1.2,
    drag: 1.1,
    lift: 0.7,
};

/// A square flat plate of side `side` (m) through the origin, tilted by
/// `angle` (rad) from the x axis about z: two triangles.
fn plate(side: f64, angle: f64) -> [[Vector3<f64>; 3]; 2] {
    let e1 = Vector3::new(angle.cos(), angle.sin(), 0.0) * side;
    let e2 = Vector3::new(0.0, 0.0, side);
    let o = Vector3::zeros();
    [[o, e1, e1 + e2], [o, e1 + e2, e2]]
}

/// The plate's total force, held still in a wind `u`.
fn plate_force(side: f64, angle: f64, u: Vector3<f64>) -> Vector3<f64> {
    plate(side, angle)
        .iter()
        .map(|t| triangle_force(&AERO, *t, Vector3::zeros(), u))
        .sum()
}

/// Split a force into its part along the unit wind direction and across it.
fn drag_and_lift(f: Vector3<f64>, w: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let along = w.normalize() * f.dot(&w.normalize());
    (along, f - along)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(a.abs())
}

#[test]
fn a_tilted_plate_gets_drag_along_the_wind_and_lift_across_it() {
    let angle = 30f64.to_radians();
    let u = Vector3::new(10.0, 0.0, 0.0);
    let f = plate_force(0.5, angle, u);
    let (drag, lift) = drag_and_lift(f, u);
    // Drag points downwind; lift is perpendicular to the wind and in the
    // plane of the wind and the normal (no z part).
    assert!(drag.dot(&u) > 0.0, "{drag:?}");
    assert!(lift.dot(&u).abs() < 1e-12 * f.norm(), "{lift:?}");
    assert!(f.z.abs() < 1e-12 * f.norm(), "{f:?}");
    // Flat-plate closed form: drag = C_d q A sin(a), lift = C_l q A sin(a) cos(a).
    let (area, q) = (0.25, 0.5 * AERO.air_density * u.norm_squared());
    assert!(close(
        drag.norm(),
        AERO.drag * q * area * angle.sin(),
        1e-12
    ));
    assert!(close(
        lift.norm(),
        AERO.lift * q * area * angle.sin() * angle.cos(),
        1e-12
    ));
    // The plate rises along +x, downwind: its leading edge is the low one,
    // a negative angle of attack. The wind strikes its upper face and is
    // deflected up, so the lift is down (-y); tilted the other way, up.
    assert!(lift.y < 0.0, "{lift:?}");
    let (_, lift_up) = drag_and_lift(plate_force(0.5, -angle, u), u);
    assert!(lift_up.y > 0.0, "{lift_up:?}");
    assert!(close(lift_up.norm(), lift.norm(), 1e-12));
}

#[test]
fn drag_and_lift_grow_with_speed_squared_and_with_area() {
    let angle = 20f64.to_radians();
    let u = Vector3::new(4.0, 1.0, 0.0);
    let (d1, l1) = drag_and_lift(plate_force(0.3, angle, u), u);
    let (d2, l2) = drag_and_lift(plate_force(0.3, angle, u * 2.0), u);
    assert!(close(d2.norm() / d1.norm(), 4.0, 1e-12), "{d1:?} {d2:?}");
    assert!(close(l2.norm() / l1.norm(), 4.0, 1e-12), "{l1:?} {l2:?}");
    assert!((d2.normalize() - d1.normalize()).norm() < 1e-12);
    assert!((l2.normalize() - l1.normalize()).norm() < 1e-12);
    // Twice the area: side times sqrt 2.
    let (d3, l3) = drag_and_lift(plate_force(0.3 * 2f64.sqrt(), angle, u), u);
    assert!(close(d3.norm() / d1.norm(), 2.0, 1e-12));
    assert!(close(l3.norm() / l1.norm(), 2.0, 1e-12));
}

#[test]
fn edge_on_there_is_no_force_and_face_on_only_drag() {
    let u = Vector3::new(3.0, 0.0, 0.0);
    assert!(plate_force(1.0, 0.0, u).norm() < 1e-12);
    let f = plate_force(1.0, 90f64.to_radians(), u);
    let (drag, lift) = drag_and_lift(f, u);
    assert!(lift.norm() < 1e-9 * drag.norm(), "{lift:?}");
    assert!(close(drag.norm(), AERO.drag * 0.5 * 1.2 * 9.0, 1e-12));
}

#[test]
fn the_relative_wind_counts_and_each_corner_gets_a_third() {
    let t = plate(0.2, 0.4)[0];
    let u = Vector3::new(5.0, 0.0, 1.0);
    let v = Vector3::new(1.0, 0.5, 0.0);
    // Moving with the wind is the same as standing in the wind minus v.
    let moving = triangle_force(&AERO, t, v, u);
    let still = triangle_force(&AERO, t, Vector3::zeros(), u - v);
    assert!((moving - still).norm() < 1e-12 * still.norm());
    // Gathered onto a 2 x 2 grid's particles.
    let mut x = Field3::zeros(2, 2);
    let mut vel = Field3::zeros(2, 2);
    for (p, q) in [t[0], t[2], t[1], t[1]].iter().enumerate() {
        x.set(p, *q);
        vel.set(p, v);
    }
    let mut out = Field3::zeros(2, 2);
    gather(&AERO, u, &[[0, 2, 1]], &x, &vel, &mut out);
    for p in [0, 1, 2] {
        assert!((out.get(p) * 3.0 - moving).norm() < 1e-12 * moving.norm());
    }
    assert_eq!(out.get(3), Vector3::zeros());
}

#[test]
fn a_flag_in_the_aerodynamic_wind_keeps_its_energy_books() {
    let mut s = blank(6, 6, Orientation::Vertical);
    s.springs.stiffness = 2000.0;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.1;
    s.pins.preset = PinPreset::TopEdge;
    s.wind.model = WindModelName::Aerodynamic;
    s.wind.velocity = [2.0, 0.0, 8.0];
    s.run.duration = 0.5;
    for method in [Method::Beeman, Method::VelocityVerlet, Method::Rk4] {
        let mut sim = sim(&with_method(s.clone(), method, 1e-3), 1);
        let steps = sim.params().steps;
        sim.advance(steps).expect("no divergence");
        let o = sim.observe();
        eprintln!(
            "{}: wind work {:.5} J, balance {:.3e} J",
            method.name(),
            o.wind_work,
            o.energy_balance
        );
        assert!(o.wind_work.abs() > 1e-3, "{o:?}");
        assert!(o.energy_balance.abs() < 0.02 * o.wind_work.abs(), "{o:?}");
        // The flag is blown downwind (+z).
        let mean_z: f64 = sim.state().x.iter().map(|p| p.z).sum::<f64>() / 36.0;
        assert!(mean_z > 0.0, "{mean_z}");
    }
}
