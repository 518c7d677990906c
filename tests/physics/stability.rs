//! Explicit stability: each scheme's limit on the oscillator, the spec's
//! bound on a real cloth, and what a diverging run reports.

use crate::common;

use common::{blank, sim, with_method};
use nalgebra::Vector3;
use telar::cloth::spec::{Method, Orientation, PinPreset};
use telar::cloth::stability::stable_dt;
use telar::cloth::{Params, SimError, Simulation};

/// Largest amplitude growth of one particle on a spring (omega = 10 rad/s)
/// over 3000 steps at `omega dt = w_dt`, started 1e-6 m off rest. (An
/// unstable run grows until the spring's geometry bounds it, so the maximum
/// over the run, not the final value, tells.)
fn growth(method: Method, w_dt: f64) -> f64 {
    let mut s = blank(1, 2, Orientation::Vertical);
    s.springs.topology = 4;
    s.springs.stiffness = 100.0;
    s.pins.preset = PinPreset::TopEdge;
    s.run.duration = 10.0;
    let mut p = Params::from_spec(&with_method(s, method, 1e-3)).expect("valid");
    p.dt = w_dt / 10.0; // past the spec's (conservative) bound on purpose
    let mut sim = Simulation::new(p, 1);
    let rest = sim.state().x.get(1);
    sim.state_mut()
        .x
        .set(1, rest - Vector3::new(0.0, 1e-6, 0.0));
    let mut worst = 0.0f64;
    for _ in 0..3000 {
        if sim.advance(1).is_err() {
            return f64::INFINITY;
        }
        worst = worst.max((sim.state().x.get(1) - rest).norm() / 1e-6);
    }
    worst
}

#[test]
fn each_scheme_is_stable_just_inside_its_limit_and_unstable_just_outside() {
    let cases = [
        (Method::Beeman, 3.0f64.sqrt()),
        (Method::SymplecticEuler, 2.0),
        (Method::VelocityVerlet, 2.0),
        (Method::Rk4, 2.0 * 2.0f64.sqrt()),
    ];
    for (method, limit) in cases {
        let inside = growth(method, 0.98 * limit);
        let outside = growth(method, 1.02 * limit);
        assert!(inside < 10.0, "{method:?} at 0.98 x limit grew {inside}x");
        assert!(
            outside > 1e3,
            "{method:?} at 1.02 x limit grew only {outside}x"
        );
    }
}

#[test]
fn the_spec_bound_is_safe_on_a_stiff_cloth() {
    let mut s = blank(8, 8, Orientation::Vertical);
    s.springs.stiffness = 100_000.0;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.99;
    s.pins.preset = PinPreset::TopCorners;
    for method in Method::ALL {
        let p = Params::from_spec(&with_method(s.clone(), method, 1e-5)).expect("valid");
        let bound = stable_dt(method, 8, 8, p.topology, p.stiffness, 0.0, 0.99, 1.0);
        let accepted = with_method(s.clone(), method, 0.95 * bound.dt_max);
        let mut sim = sim(&accepted, 1);
        sim.advance(20_000)
            .unwrap_or_else(|e| panic!("{method:?} at 0.95 x bound: {e}"));
        let o = sim.observe();
        assert!(
            o.max_strain < 1.0,
            "{method:?}: max strain {}",
            o.max_strain
        );
    }
}

#[test]
fn a_diverging_run_stops_naming_the_step_and_the_particle() {
    let mut s = blank(6, 6, Orientation::Vertical);
    s.springs.stiffness = 10_000.0;
    s.gravity = [0.0, -9.8, 0.0];
    s.pins.preset = PinPreset::TopEdge;
    let mut p = Params::from_spec(&with_method(s, Method::Beeman, 1e-4)).expect("valid");
    p.dt = 0.05; // far past the bound
    let mut sim = Simulation::new(p, 1);
    let err = sim.advance(100_000).expect_err("must diverge");
    let SimError::Diverged {
        step, i, j, reason, ..
    } = &err;
    assert!(*step > 0 && *step < 100_000, "{err}");
    assert!(*i < 6 && *j < 6, "{err}");
    assert!(reason.contains("not finite"), "{err}");
    assert!(err.to_string().contains(&format!("particle ({i}, {j})")));
}
