//! The checks of docs/model.md section 10 that have closed-form answers, with
//! tolerances from each integrator's order.

use crate::common;

use common::{Lcg, blank, sim, with_method};
use nalgebra::Vector3;
use telar::cloth::spec::{Method, Orientation, PinPreset};

const K: f64 = 100.0;
const DELTA: f64 = 0.01;

/// One free particle on a spring to a pinned one (a vertical 1 x 2 chain),
/// no gravity or damping, started `DELTA` below its rest position. Returns
/// the displacement from rest after each step.
fn oscillator(method: Method, dt: f64, steps: u64) -> Vec<f64> {
    let mut s = blank(1, 2, Orientation::Vertical);
    s.springs.topology = 4;
    s.springs.stiffness = K;
    s.pins.preset = PinPreset::TopEdge;
    s.run.duration = steps as f64 * dt;
    let mut sim = sim(&with_method(s, method, dt), 1);
    let rest = sim.state().x.get(1);
    sim.state_mut()
        .x
        .set(1, rest - Vector3::new(0.0, DELTA, 0.0));
    let mut out = Vec::with_capacity(steps as usize);
    for _ in 0..steps {
        sim.advance(1)
            .expect("a stable oscillator does not diverge");
        out.push(sim.state().x.get(1).y - rest.y);
    }
    out
}

/// Period from upward zero crossings of the displacement (linear
/// interpolation is exact to O(dt^3) there, where the curvature vanishes).
fn measured_period(u: &[f64], dt: f64) -> f64 {
    let mut crossings = Vec::new();
    for n in 1..u.len() {
        if u[n - 1] < 0.0 && u[n] >= 0.0 {
            let frac = -u[n - 1] / (u[n] - u[n - 1]);
            crossings.push((n as f64 + frac) * dt);
        }
    }
    assert!(crossings.len() >= 3, "saw {} crossings", crossings.len());
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

fn period() -> f64 {
    2.0 * std::f64::consts::PI * (1.0 / K).sqrt()
}

#[test]
fn the_oscillator_period_is_two_pi_root_m_over_k_for_beeman_and_verlet() {
    let t = period();
    let dt = t / 1000.0;
    for method in [Method::Beeman, Method::VelocityVerlet, Method::Rk4] {
        let u = oscillator(method, dt, 5500);
        let rel = (measured_period(&u, dt) - t).abs() / t;
        // Verlet-type phase error is (omega dt)^2 / 24 = 1.6e-6 here.
        assert!(rel < 1e-4, "{method:?}: period relative error {rel:e}");
    }
}

/// Error of the displacement at `t = 2.25 T` against `-DELTA cos(omega t)`.
/// There the exact displacement is zero and the speed is largest, so a phase
/// error shows at first order (at a turning point it would hide).
fn error_at_two_and_a_quarter_periods(method: Method, per_period: u64) -> f64 {
    assert_eq!(per_period % 4, 0);
    let t = period();
    let dt = t / per_period as f64;
    let u = oscillator(method, dt, 9 * per_period / 4);
    let exact = -DELTA * (2.25 * 2.0 * std::f64::consts::PI).cos();
    (u[u.len() - 1] - exact).abs()
}

#[test]
fn halving_dt_divides_the_error_by_two_to_the_order() {
    // (method, steps per period, expected ratio 2^order, allowed band)
    let cases = [
        (Method::SymplecticEuler, 400, 2.0, 0.15),
        (Method::VelocityVerlet, 100, 4.0, 0.3),
        // The report's Beeman corrects with Adams-Moulton: third order.
        (Method::Beeman, 400, 8.0, 0.8),
        (Method::Rk4, 24, 16.0, 1.5),
    ];
    for (method, n, expected, band) in cases {
        let coarse = error_at_two_and_a_quarter_periods(method, n);
        let fine = error_at_two_and_a_quarter_periods(method, 2 * n);
        let ratio = coarse / fine;
        eprintln!("oscillator {method:?}: {coarse:e} -> {fine:e}, ratio {ratio:.3}");
        assert!(
            (ratio - expected).abs() < band,
            "{method:?}: error {coarse:e} -> {fine:e}, ratio {ratio} (expected about {expected})"
        );
    }
}

/// A free body falling with linear damping c: v(t) = (m g / c)(1 - e^(-c t / m)).
/// Two particles side by side fall together, so their spring stays at rest
/// length and only gravity and drag act. The velocity converges at each
/// method's order in v: 1 for symplectic Euler, 2 for velocity Verlet (its
/// velocity update is Heun's rule), 3 for Beeman (its corrector is the
/// third-order Adams-Moulton formula, fed by a second-order predictor) and 4
/// for RK4.
fn free_fall_error(method: Method, dt: f64) -> f64 {
    let (c, g, t_end) = (0.5, 9.8, 2.0);
    let mut s = blank(2, 1, Orientation::Horizontal);
    s.springs.stiffness = 10.0;
    s.gravity = [0.0, -g, 0.0];
    s.damping = c;
    s.run.duration = t_end;
    let mut sim = sim(&with_method(s, method, dt), 1);
    let steps = (t_end / dt).round() as u64;
    sim.advance(steps).expect("free fall does not diverge");
    let exact = -(g / c) * (1.0 - (-c * t_end).exp());
    let v = sim.state().v.get(0).y;
    assert_eq!(v, sim.state().v.get(1).y, "both particles fall alike");
    ((v - exact) / exact).abs()
}

#[test]
fn a_damped_free_fall_follows_the_closed_form_at_each_methods_order() {
    let cases = [
        (Method::SymplecticEuler, 1e-3, 2.0, 1e-3),
        (Method::VelocityVerlet, 1e-3, 4.0, 1e-6),
        (Method::Beeman, 1e-3, 8.0, 1e-6),
        (Method::Rk4, 0.05, 16.0, 1e-6),
    ];
    for (method, dt, expected_ratio, tolerance) in cases {
        let coarse = free_fall_error(method, dt);
        let fine = free_fall_error(method, dt / 2.0);
        assert!(
            coarse < tolerance,
            "{method:?}: relative error {coarse:e} at dt = {dt}"
        );
        let ratio = coarse / fine;
        eprintln!("free fall {method:?}: {coarse:e} -> {fine:e}, ratio {ratio:.3}");
        assert!(
            (ratio / expected_ratio - 1.0).abs() < 0.15,
            "{method:?}: error ratio {ratio} on halving dt, expected about {expected_ratio}"
        );
    }
}

/// `docs/model.md` states the drift as 3e-11; asserted within ten times it.
#[test]
fn without_damping_beeman_keeps_the_total_energy_to_3e_10_of_its_scale() {
    let mut s = blank(5, 5, Orientation::Vertical);
    s.gravity = [0.0, -9.8, 0.0];
    s.springs.stiffness = 10_000.0;
    s.pins.preset = PinPreset::TopCorners;
    s.run.duration = 1.0;
    let mut sim = sim(&with_method(s, Method::Beeman, 1e-5), 1);
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        sim.advance(1000).expect("stable");
        let o = sim.observe();
        scale = scale.max(o.gravitational.abs());
        worst = worst.max(o.mechanical.abs());
    }
    assert!(scale > 1.0, "the cloth fell (|E_grav| up to {scale} J)");
    let drift = worst / scale;
    eprintln!("undamped drift {drift:e} of {scale} J");
    assert!(
        drift < 3e-10,
        "energy drift {drift:e} of {scale} J over 1e5 steps"
    );
}

#[test]
/// Within ten times the imbalance `docs/model.md` states for each method.
fn with_damping_and_wind_the_energy_books_balance() {
    for (method, stated) in [
        (Method::Beeman, 4e-8),
        (Method::VelocityVerlet, 4e-7),
        (Method::Rk4, 5e-5),
    ] {
        let mut s = blank(6, 6, Orientation::Vertical);
        s.gravity = [0.0, -9.8, 0.0];
        s.damping = 0.5;
        s.springs.stiffness = 2000.0;
        s.springs.damper = 0.5;
        s.pins.preset = PinPreset::TopEdge;
        s.wind.viscosity = 2.0;
        s.wind.velocity = [0.5, 0.0, 3.0];
        s.wind.gusts = Some(telar::cloth::spec::GustSpec {
            every_steps: 200,
            step: [0.1, 0.0, 0.2],
            max: [1.0, 0.5, 4.0],
        });
        s.run.duration = 2.0;
        let mut sim = sim(&with_method(s, method, 1e-4), 1);
        let mut worst = 0.0f64;
        let mut scale = 0.0f64;
        for _ in 0..40 {
            sim.advance(500).expect("stable");
            let o = sim.observe();
            scale = scale
                .max(o.mechanical.abs())
                .max(o.dissipated_drag + o.dissipated_damper)
                .max(o.wind_work.abs());
            worst = worst.max(o.energy_balance.abs());
        }
        let o = sim.observe();
        assert!(o.wind_work.abs() > 0.1 && o.dissipated_drag > 0.1 && o.dissipated_damper > 0.0);
        eprintln!("balance {method:?}: {:e}", worst / scale);
        assert!(
            worst / scale < 10.0 * stated,
            "{method:?}: imbalance {worst:e} J of {scale} J (stated: {stated:e} of it)"
        );
    }
}

#[test]
fn a_hanging_chain_stretches_each_spring_by_the_weight_below_it() {
    let (n, k, m, g) = (6u32, 10_000.0, 1.0, 9.8);
    let mut s = blank(1, n, Orientation::Vertical);
    s.springs.topology = 4;
    s.springs.stiffness = k;
    s.gravity = [0.0, -g, 0.0];
    s.damping = 20.0;
    s.pins.preset = PinPreset::TopEdge;
    s.run.duration = 5.0;
    let mut sim = sim(&with_method(s, Method::Beeman, 1e-4), 1);
    sim.advance(50_000).expect("stable");
    let x = &sim.state().x;
    for spring in 0..(n - 1) as usize {
        let below = (n as usize - 1 - spring) as f64;
        let stretch = (x.get(spring + 1) - x.get(spring)).norm() - 0.1;
        let expected = below * m * g / k;
        assert!(
            ((stretch - expected) / expected).abs() < 1e-3,
            "spring {spring}: stretched {stretch}, expected {expected}"
        );
    }
    let o = sim.observe();
    let weight = n as f64 * m * g;
    assert!(
        ((o.pin_reaction[1] - weight) / weight).abs() < 1e-6,
        "pin holds the weight: {:?}",
        o.pin_reaction
    );
}

#[test]
fn a_free_cloth_in_a_steady_wind_reaches_the_terminal_normal_speed() {
    let (kf, c, u) = (2.0, 0.5, 1.0);
    let mut s = blank(4, 4, Orientation::Horizontal);
    s.damping = c;
    s.wind.viscosity = kf;
    s.wind.velocity = [0.0, u, 0.0];
    s.run.duration = 10.0;
    let mut sim = sim(&with_method(s, Method::Beeman, 1e-3), 1);
    sim.advance(10_000).expect("stable");
    let terminal = kf * u / (kf + c);
    for v in sim.state().v.iter() {
        assert!((v.y - terminal).abs() < 1e-9, "v_y = {} vs {terminal}", v.y);
        assert!(v.x.abs() < 1e-12 && v.z.abs() < 1e-12);
    }
}

#[test]
fn without_external_forces_momentum_is_conserved_by_every_integrator() {
    for method in Method::ALL {
        let mut s = blank(5, 4, Orientation::Horizontal);
        s.springs.topology = 12;
        s.springs.stiffness = 1000.0;
        s.springs.damper = 1.0;
        let mut s = with_method(s, method, 1e-4);
        // Implicit Euler moves momentum by its CG residual (the spring terms
        // cancel pairwise, the residual need not): solve tightly.
        s.integrator.cg_tolerance = 1e-13;
        let mut sim = sim(&s, 1);
        let mut rng = Lcg(7);
        let st = sim.state_mut();
        for p in 0..20 {
            let v = Vector3::new(rng.next(), rng.next(), rng.next());
            st.v.set(p, v);
            let x = st.x.get(p) + Vector3::new(rng.next(), rng.next(), rng.next()) * 0.01;
            st.x.set(p, x);
        }
        let momentum =
            |sim: &telar::cloth::Simulation| -> Vector3<f64> { sim.state().v.iter().sum() };
        let before = momentum(&sim);
        sim.advance(2000).expect("stable");
        let after = momentum(&sim);
        let speed_scale: f64 = sim.state().v.iter().map(|v| v.norm()).sum();
        assert!(
            (after - before).norm() < 1e-12 * speed_scale.max(1.0),
            "{method:?}: momentum moved by {:e}",
            (after - before).norm()
        );
    }
}
