//! Live control of a running simulation: pins, wind, dragging.

use crate::common;

use common::{blank, sim, with_method};
use nalgebra::Vector3;
use telar::cloth::spec::{Method, Orientation, PinPreset};

fn hanging() -> telar::cloth::Simulation {
    let mut s = blank(6, 6, Orientation::Vertical);
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 1.0;
    s.springs.stiffness = 5000.0;
    s.pins.preset = PinPreset::TopEdge;
    s.run.duration = 5.0;
    sim(&with_method(s, Method::Beeman, 1e-4), 1)
}

#[test]
fn pinning_a_particle_mid_run_holds_it_where_it_is_and_unpinning_lets_it_go() {
    let mut sim = hanging();
    sim.advance(1000).expect("stable");
    let p = 35; // bottom corner
    sim.set_pinned(p, true);
    let held = sim.state().x.get(p);
    sim.advance(2000).expect("stable");
    assert_eq!(sim.state().x.get(p), held);
    assert_eq!(sim.state().v.get(p), Vector3::zeros());
    assert!(sim.observe().pin_reaction[1] > 0.0);
    sim.set_pinned(p, false);
    sim.advance(2000).expect("stable");
    assert!(
        (sim.state().x.get(p) - held).norm() > 1e-4,
        "it moves again"
    );
}

#[test]
fn a_dragged_particle_goes_to_its_target_and_stays_free_after_release() {
    let mut sim = hanging();
    let p = 33;
    let target = sim.state().x.get(p) + Vector3::new(0.0, 0.0, 0.2);
    sim.drag(p, target);
    sim.advance(20_000).expect("stable");
    let d = (sim.state().x.get(p) - target).norm();
    assert!(d < 0.05, "{d} m from its target");
    assert!(sim.release(p));
    assert!(!sim.release(p));
    sim.advance(10_000).expect("stable");
    assert!(
        sim.state().x.get(p).z < target.z - 0.05,
        "it swings back once let go"
    );
}

#[test]
fn setting_the_wind_pushes_the_cloth_and_turning_gusts_off_holds_the_wind_still() {
    let mut s = blank(6, 6, Orientation::Vertical);
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 1.0;
    s.springs.stiffness = 5000.0;
    s.pins.preset = PinPreset::TopEdge;
    s.wind.viscosity = 0.0;
    s.wind.gusts = Some(telar::cloth::spec::GustSpec {
        every_steps: 10,
        step: [0.1, 0.1, 0.1],
        max: [5.0, 5.0, 5.0],
    });
    let mut sim = sim(&with_method(s, Method::Beeman, 1e-4), 1);
    sim.set_wind(Some(Vector3::new(0.0, 0.0, 3.0)), Some(2.0), Some(false));
    assert!(!sim.gusts_on());
    sim.advance(10_000).expect("stable");
    assert_eq!(sim.forces().wind, Vector3::new(0.0, 0.0, 3.0));
    let mean_z: f64 = sim.state().x.iter().map(|x| x.z).sum::<f64>() / 36.0;
    assert!(
        mean_z > 0.01,
        "the wind pushed the cloth along +z: {mean_z}"
    );
    sim.set_wind(None, None, Some(true));
    sim.advance(100).expect("stable");
    assert_ne!(
        sim.forces().wind,
        Vector3::new(0.0, 0.0, 3.0),
        "gusts move it again"
    );
}
