//! Implicit Euler (Baraff & Witkin) at large steps on the report's set-ups:
//! it never diverges, with damping its mechanical energy never rises, it
//! meets backward Euler's closed forms, and it settles where Beeman at
//! dt = 1e-5 s does, as does the rest-shape solver.

use crate::common;

use common::{blank, falling_with_drag, oscillator, setups, sim, small_hanging, with_method};
use nalgebra::Vector3;
use telar::cloth::Params;
use telar::cloth::equilibrium::{EquilibriumOptions, solve};
use telar::cloth::spec::{Method, Orientation};

#[test]
fn at_large_steps_it_never_diverges_and_with_damping_its_energy_never_rises() {
    // Exact backward Euler with a convex elastic energy loses energy every
    // step; the linearised step keeps that up to the CG residual, so a rise
    // larger than cg_tolerance (relative) would be a fault. (Measured: at
    // most 1e-14 relative, rounding, once the cloth is at rest.)
    for k in [100.0, 10_000.0, 100_000.0] {
        for (name, s) in setups(10, k) {
            for dt in [1e-3, 1e-2] {
                let mut spec = with_method(s.clone(), Method::ImplicitEuler, dt);
                spec.run.duration = 1.0;
                let tol = spec.integrator.cg_tolerance;
                let mut sim = sim(&spec, 1);
                let pinned: Vec<usize> = (0..100).filter(|&p| sim.pinned()[p]).collect();
                let x0: Vec<_> = pinned.iter().map(|&p| sim.state().x.get(p)).collect();
                let mut before = sim.observe().mechanical;
                for n in 0..(1.0 / dt).round() as u64 {
                    sim.advance(1)
                        .unwrap_or_else(|e| panic!("K = {k}, {name}, dt = {dt}: {e}"));
                    let o = sim.observe();
                    assert!(
                        o.mechanical - before <= tol * before.abs().max(1.0),
                        "K = {k}, {name}, dt = {dt}, step {n}: energy rose from {before} to {}",
                        o.mechanical
                    );
                    assert!(o.cg_iterations > 0 || o.kinetic < 1e-20, "{o:?}");
                    before = o.mechanical;
                }
                let o = sim.observe();
                assert!(o.max_strain < 20.0, "K = {k}, {name}: {o:?}");
                for (&p, x) in pinned.iter().zip(&x0) {
                    assert_eq!(sim.state().x.get(p), *x, "a pin moved");
                }
            }
        }
    }
}

#[test]
fn a_falling_particle_with_drag_follows_backward_euler_and_its_error_is_first_order() {
    // One free particle (a 1 x 2 grid without springs' effect: both fall
    // together, the spring stays at rest) with drag: backward Euler gives
    // v_n = (v_{n-1} + h g) / (1 + h c / m) exactly, and the error against
    // v(t) = (m g / c)(1 - e^(-c t / m)) halves with the step.
    let (c, g) = (2.0, 9.8);
    let run = |dt: f64| {
        falling_with_drag(Method::ImplicitEuler, dt, c, g, |_, _, v| {
            (v - dt * g) / (1.0 + dt * c)
        })
    };
    let (e1, e2) = (run(1e-2), run(5e-3));
    let ratio = e1 / e2;
    assert!(
        (ratio - 2.0).abs() < 0.05,
        "error ratio {ratio} ({e1:e}, {e2:e})"
    );
}

#[test]
fn an_oscillator_decays_by_backward_eulers_factor_per_step() {
    // A particle on a spring to a pinned one, moving along the spring: the
    // system is linear, so each step scales the amplitude of
    // (omega x, v) by exactly 1 / sqrt(1 + (omega h)^2).
    let k: f64 = 100.0;
    let omega = k.sqrt();
    let h: f64 = 0.05;
    let (mut sim, rest) = oscillator(Method::ImplicitEuler, k, 0.0, h, 0.01);
    let amplitude = |sim: &telar::cloth::Simulation| {
        let u = sim.state().x.get(1).y - rest.y;
        let v = sim.state().v.get(1).y;
        ((omega * u).powi(2) + v * v).sqrt()
    };
    let a0 = amplitude(&sim);
    let steps = 40;
    sim.advance(steps).expect("stable");
    let expected = a0 * (1.0f64 + (omega * h).powi(2)).powf(-(steps as f64) / 2.0);
    let got = amplitude(&sim);
    assert!(
        (got - expected).abs() < 1e-9 * a0,
        "amplitude {got:e}, backward Euler {expected:e}"
    );
}

#[test]
fn a_dragged_particle_follows_its_target() {
    let mut s = blank(4, 4, Orientation::Horizontal);
    s.springs.stiffness = 10_000.0;
    s.damping = 1.0;
    let mut sim = sim(&with_method(s, Method::ImplicitEuler, 1e-2), 1);
    let target = sim.state().x.get(5) + Vector3::new(0.0, 0.3, 0.0);
    sim.drag(5, target);
    sim.advance(300).expect("stable");
    let off = (sim.state().x.get(5) - target).norm();
    // The handle is a spring of K = m (0.5 / h)^2 against the cloth's
    // springs: the particle ends near, not at, the target, and the whole
    // free cloth follows it.
    assert!(off < 0.05, "{off} m from the target");
    assert!(sim.state().x.get(0).y > 0.1, "the cloth follows");
}

#[test]
fn implicit_euler_and_the_rest_shape_solver_settle_where_beeman_does() {
    let s = small_hanging();
    let size = 0.5; // 5 spacings of 0.1 m
    let mut beeman = sim(&with_method(s.clone(), Method::Beeman, 1e-5), 1);
    beeman.advance(200_000).expect("stable");
    let mut implicit = sim(&with_method(s.clone(), Method::ImplicitEuler, 1e-2), 1);
    implicit.advance(200).expect("stable");
    let p = Params::from_spec(&s).expect("valid");
    let eq = solve(&p, &EquilibriumOptions::default()).expect("solvable");
    assert!(eq.converged, "{eq:?}");
    let worst = |x: &dyn Fn(usize) -> Vector3<f64>| {
        (0..36)
            .map(|q| (x(q) - beeman.state().x.get(q)).norm() / size)
            .fold(0.0, f64::max)
    };
    let d_implicit = worst(&|q| implicit.state().x.get(q));
    let d_equilibrium = worst(&|q| eq.x.get(q));
    // The requirement is 0.5% of the cloth's size; at t = 2 s the slowest
    // mode has decayed to about 2e-6 of it (measured), so the test holds
    // them to 1e-4, fifty times tighter, with margin.
    for (name, d) in [
        ("implicit Euler", d_implicit),
        ("equilibrium", d_equilibrium),
    ] {
        assert!(d < 1e-4, "{name}: {d:e} of the cloth's size");
    }
    // The minimum of the energy is where the forces balance: Beeman's
    // settled state has (almost) the same energy, no lower.
    let eb = beeman.observe();
    let e_beeman = eb.elastic + eb.gravitational;
    assert!(eq.energy.total <= e_beeman + 1e-9 * e_beeman.abs());
    assert!((eq.energy.total - e_beeman).abs() < 1e-6 * e_beeman.abs());
}

/// Run to run (one and two threads on a grid that splits are in
/// `tests/physics/determinism.rs`, for every integrator).
#[test]
fn implicit_runs_are_deterministic_run_to_run() {
    let s = with_method(small_hanging(), Method::ImplicitEuler, 1e-2);
    let mut a = sim(&s, 1);
    let mut b = sim(&s, 1);
    a.advance(50).expect("stable");
    b.advance(50).expect("stable");
    assert_eq!(a.state(), b.state());
    assert_eq!(a.observe(), b.observe());
}
