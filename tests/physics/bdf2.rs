//! BDF2 (Choi & Ko 2002) at large steps on the report's set-ups: it never
//! diverges, with damping its G-energy (the quantity BDF2 keeps from
//! rising, see `src/cloth/integrators/bdf2.rs`) never rises, it meets its
//! closed forms at second order, and it settles where Beeman at dt = 1e-5 s
//! does.

use crate::common;

use common::{falling_with_drag, oscillator, setups, sim, small_hanging, with_method};
use telar::cloth::spec::Method;
use telar::cloth::state::State;
use telar::cloth::{Params, Simulation};

/// The mechanical energy of `state` on `probe`'s cloth.
fn energy_of(probe: &mut Simulation, state: &State) -> f64 {
    *probe.state_mut() = state.clone();
    probe.observe().mechanical
}

/// `2 a - b`, positions and velocities: the state extrapolated one step.
fn extrapolate(a: &State, b: &State) -> State {
    let mut e = a.clone();
    for p in 0..a.x.len() {
        e.x.set(p, a.x.get(p) * 2.0 - b.x.get(p));
        e.v.set(p, a.v.get(p) * 2.0 - b.v.get(p));
    }
    e
}

#[test]
fn at_large_steps_it_never_diverges_and_with_damping_its_energy_does_not_rise() {
    // BDF2 does not promise that E falls at every step (see
    // `with_damping_its_energy_can_rise_in_a_step_but_not_its_g_energy`);
    // what it keeps from rising is G = (E(y1) + E(2 y1 - y0)) / 2, exactly
    // for a linear system and up to the linearisation here. Both are held
    // to cg_tolerance (relative). Measured on these set-ups over 1 s: E and
    // G fall at every step; over 20 s, at most 2e-14 relative rises
    // (rounding, once at rest).
    for k in [100.0, 10_000.0, 100_000.0] {
        for (name, s) in setups(10, k) {
            for dt in [1e-3, 1e-2] {
                let mut spec = with_method(s.clone(), Method::Bdf2, dt);
                spec.run.duration = 1.0;
                let tol = spec.integrator.cg_tolerance;
                let mut sim = sim(&spec, 1);
                let mut probe = common::sim(&spec, 1);
                let pinned: Vec<usize> = (0..100).filter(|&p| sim.pinned()[p]).collect();
                let x0: Vec<_> = pinned.iter().map(|&p| sim.state().x.get(p)).collect();
                let mut prev = sim.state().clone();
                let mut e_before = sim.observe().mechanical;
                let mut g_before = f64::INFINITY;
                for n in 0..(1.0 / dt).round() as u64 {
                    let at = format!("K = {k}, {name}, dt = {dt}, step {n}");
                    sim.advance(1).unwrap_or_else(|e| panic!("{at}: {e}"));
                    let o = sim.observe();
                    let now = sim.state().clone();
                    let g = 0.5 * (o.mechanical + energy_of(&mut probe, &extrapolate(&now, &prev)));
                    assert!(
                        o.mechanical - e_before <= tol * e_before.abs().max(1.0),
                        "{at}: energy rose from {e_before} to {}",
                        o.mechanical
                    );
                    assert!(
                        g - g_before <= tol * g_before.abs().max(1.0),
                        "{at}: G rose from {g_before} to {g}"
                    );
                    assert!(o.cg_iterations > 0 || o.kinetic < 1e-20, "{o:?}");
                    (e_before, g_before, prev) = (o.mechanical, g, now);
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
fn with_damping_its_energy_can_rise_in_a_step_but_not_its_g_energy() {
    // The damped oscillator at omega h = 0.1 and damping ratio 0.5: the
    // exact motion loses c v^2 every instant, BDF2's energy rises by about
    // 4.6e-4 of itself at two steps of the first 100 (where v is near 0),
    // far beyond the CG tolerance; G = (E(y1) + E(2 y1 - y0)) / 2 falls at
    // every step, as Dahlquist's G-stability has it for a linear system.
    let (mut sim, _) = oscillator(Method::Bdf2, 100.0, 10.0, 0.01, 0.01);
    let spec = sim.params().clone();
    let mut probe = Simulation::new(spec, 1);
    let mut prev = sim.state().clone();
    let mut e_before = sim.observe().mechanical;
    let (mut g_before, mut worst_e, mut worst_g) = (f64::INFINITY, 0.0f64, f64::NEG_INFINITY);
    for _ in 0..100 {
        sim.advance(1).expect("stable");
        let now = sim.state().clone();
        let e = sim.observe().mechanical;
        let g = 0.5 * (e + energy_of(&mut probe, &extrapolate(&now, &prev)));
        worst_e = worst_e.max((e - e_before) / e_before);
        worst_g = worst_g.max((g - g_before) / g_before);
        (e_before, g_before, prev) = (e, g, now);
    }
    assert!(worst_e > 1e-4, "E rose by at most {worst_e:e} of itself");
    assert!(worst_g < 1e-12, "G rose by {worst_g:e} of itself");
}

#[test]
fn a_falling_particle_with_drag_follows_bdf2_and_its_error_is_second_order() {
    // One free particle's motion (a 1 x 2 grid whose spring stays at rest)
    // with drag is linear: one backward Euler step, then
    // v_n+1 = (4/3 v_n - 1/3 v_n-1 - 2/3 h g) / (1 + 2/3 h c / m) exactly,
    // and the error against v(t) = (m g / c)(1 - e^(-c t / m)) falls by 4
    // when the step halves.
    let (c, g) = (2.0, 9.8);
    let run = |dt: f64| {
        falling_with_drag(Method::Bdf2, dt, c, g, |n, v_prev, v| {
            let k = if n == 0 { dt } else { 2.0 * dt / 3.0 };
            let history = if n == 0 { v } else { (4.0 * v - v_prev) / 3.0 };
            (history - k * g) / (1.0 + k * c)
        })
    };
    let (e1, e2) = (run(1e-2), run(5e-3));
    let ratio = e1 / e2;
    assert!(
        (ratio - 4.0).abs() < 0.2,
        "error ratio {ratio} ({e1:e}, {e2:e})"
    );
}

#[test]
fn an_oscillator_follows_the_bdf2_recurrence_and_keeps_its_amplitude() {
    // A particle on a spring to a pinned one, moving along the spring: the
    // system is linear, so the linearised step is exact and the motion is
    // the BDF2 recurrence (one backward Euler step first) to the CG
    // tolerance. At omega h = 0.1 it keeps the amplitude of (omega x, v)
    // over 100 steps to within 1% (backward Euler loses 39%).
    let k: f64 = 100.0;
    let omega = k.sqrt();
    let h: f64 = 0.01;
    let (mut sim, rest) = oscillator(Method::Bdf2, k, 0.0, h, 0.01);
    let (mut u, mut v) = (-0.01, 0.0);
    let (mut u_prev, mut v_prev) = (u, v);
    let a0 = omega * 0.01;
    for n in 0..100 {
        sim.advance(1).expect("stable");
        // u1 = a + g v1, v1 = b - g omega^2 u1, solved for v1.
        let (g, a, b) = if n == 0 {
            (h, u, v)
        } else {
            (
                2.0 * h / 3.0,
                (4.0 * u - u_prev) / 3.0,
                (4.0 * v - v_prev) / 3.0,
            )
        };
        let v1 = (b - g * omega * omega * a) / (1.0 + (g * omega).powi(2));
        (u_prev, v_prev, u, v) = (u, v, a + g * v1, v1);
        let got_u = sim.state().x.get(1).y - rest.y;
        let got_v = sim.state().v.get(1).y;
        assert!(
            (got_u - u).abs() < 1e-10 * 0.01 && (got_v - v).abs() < 1e-10 * a0,
            "step {n}: ({got_u:e}, {got_v:e}) vs the recurrence ({u:e}, {v:e})"
        );
    }
    let amplitude = ((omega * u).powi(2) + v * v).sqrt();
    assert!(
        (amplitude / a0 - 1.0).abs() < 0.01,
        "amplitude {amplitude:e} of {a0:e}"
    );
}

#[test]
fn bdf2_settles_where_beeman_does() {
    let s = small_hanging();
    let size = 0.5; // 5 spacings of 0.1 m
    let mut beeman = sim(&with_method(s.clone(), Method::Beeman, 1e-5), 1);
    beeman.advance(200_000).expect("stable");
    for (dt, steps) in [(1e-2, 200), (1e-3, 2000)] {
        let mut bdf2 = sim(&with_method(s.clone(), Method::Bdf2, dt), 1);
        bdf2.advance(steps).expect("stable");
        let worst = (0..36)
            .map(|q| (bdf2.state().x.get(q) - beeman.state().x.get(q)).norm() / size)
            .fold(0.0, f64::max);
        // The requirement is 0.5% of the cloth's size; the test holds it to
        // 1e-4, as for implicit Euler.
        assert!(worst < 1e-4, "dt = {dt}: {worst:e} of the cloth's size");
    }
}

#[test]
fn the_spec_takes_large_steps_for_bdf2_up_to_the_implicit_cap() {
    let s = small_hanging();
    for dt in [1e-3, 1e-2, 0.1] {
        Params::from_spec(&with_method(s.clone(), Method::Bdf2, dt))
            .unwrap_or_else(|e| panic!("dt = {dt}: {e}"));
    }
    let err = Params::from_spec(&with_method(s.clone(), Method::Bdf2, 0.2))
        .expect_err("past the cap")
        .to_string();
    assert!(err.contains("bdf2") && err.contains("0.1"), "{err}");
    assert!(Params::from_spec(&with_method(s, Method::Beeman, 1e-2)).is_err());
    assert_eq!(Method::from_name("bdf2"), Ok(Method::Bdf2));
    assert!(Method::Bdf2.is_implicit());
}
