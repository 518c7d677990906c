//! Provot's deformation constraint: his two-corner test, the energy books of
//! the correction, every integrator.

use crate::common;

use common::{sim, with_method};
use telar::cloth::spec::{ClothSpec, Method, PinPreset, StrainLimitSpec};

/// Strain above the limit that the test accepts: what 30 sweeps leave
/// (measured on this cloth: at most 0.0004).
const TOLERANCE: f64 = 0.005;

/// Provot's test: a square cloth hung by its two top corners, soft
/// (K = 100 N/m, 1 kg particles), falling from horizontal, with some drag.
fn two_corners(limit: bool, method: Method, dt: f64, duration: f64) -> ClothSpec {
    let mut s = ClothSpec::example();
    s.grid.nx = 8;
    s.grid.ny = 8;
    s.grid.orientation = telar::cloth::spec::Orientation::Horizontal;
    s.springs.stiffness = 100.0;
    s.damping = 1.0;
    s.pins.preset = PinPreset::TopCorners;
    s.run.duration = duration;
    s.strain_limit = limit.then_some(StrainLimitSpec {
        enabled: true,
        structural: 0.1,
        shear: 0.1,
        bend: 0.1,
        iterations: 30,
    });
    with_method(s, method, dt)
}

/// Largest max strain over the run, checking the correction's energy at
/// every step.
fn run(spec: &ClothSpec) -> (f64, usize) {
    let mut sim = sim(spec, 1);
    let steps = sim.params().steps;
    let (mut worst, mut corrected) = (0.0f64, 0);
    for n in 0..steps {
        sim.advance(1).expect("the hanging cloth does not diverge");
        if let Some(c) = sim.last_correction() {
            corrected += 1;
            let scale = c.mechanical_before.abs().max(1.0);
            assert!(
                c.mechanical_after <= c.mechanical_before + 1e-12 * scale,
                "step {n}: the correction added {:e} J ({c:?})",
                c.mechanical_after - c.mechanical_before
            );
        }
        if n % 20 == 0 || n + 1 == steps {
            let o = sim.observe();
            assert!(o.strain_p95 <= o.max_strain, "{o:?}");
            if let Some(c) = sim.last_correction() {
                // The limiter's books are the observer's.
                let rel = (c.mechanical_after - o.mechanical).abs() / o.mechanical.abs().max(1.0);
                assert!(
                    rel < 1e-9,
                    "limiter {} J, observer {} J",
                    c.mechanical_after,
                    o.mechanical
                );
            }
            worst = worst.max(o.max_strain);
        }
    }
    (worst, corrected)
}

#[test]
fn provots_two_corner_test_at_k_100_keeps_strain_at_ten_percent_and_well_above_without() {
    let (free, _) = run(&two_corners(false, Method::Beeman, 1e-3, 1.0));
    let (limited, corrected) = run(&two_corners(true, Method::Beeman, 1e-3, 1.0));
    eprintln!(
        "max strain over 1 s: {free:.4} without the limit, {limited:.4} with it ({corrected} steps corrected)"
    );
    assert!(free > 0.5, "without the limit the corners stretch: {free}");
    assert!(limited <= 0.1 + TOLERANCE, "with the limit: {limited}");
    assert!(corrected > 0);
}

#[test]
fn the_limit_holds_and_never_adds_energy_with_every_integrator() {
    for method in Method::ALL {
        let (limited, corrected) = run(&two_corners(true, method, 1e-3, 0.5));
        eprintln!(
            "{}: max strain {limited:.4}, {corrected} steps corrected",
            method.name()
        );
        assert!(limited <= 0.1 + TOLERANCE, "{}: {limited}", method.name());
    }
}

#[test]
fn the_energy_the_limit_takes_is_in_the_books() {
    let mut s = two_corners(true, Method::VelocityVerlet, 1e-4, 0.3);
    s.damping = 0.0;
    let mut sim = sim(&s, 1);
    let steps = sim.params().steps;
    sim.advance(steps).expect("no divergence");
    let o = sim.observe();
    eprintln!(
        "after 0.3 s: mechanical {:.4} J, taken by the limit {:.4} J, balance {:.3e} J",
        o.mechanical, o.dissipated_limit, o.energy_balance
    );
    assert!(o.dissipated_limit > 0.0, "{o:?}");
    // Without the limit's entry the balance would be off by all of it.
    assert!(o.energy_balance.abs() < 0.01 * o.dissipated_limit, "{o:?}");
}

#[test]
fn a_disabled_limit_does_nothing() {
    let mut s = two_corners(true, Method::Beeman, 1e-3, 0.2);
    if let Some(l) = &mut s.strain_limit {
        l.enabled = false;
    }
    let mut off = sim(&s, 1);
    let mut none = sim(&two_corners(false, Method::Beeman, 1e-3, 0.2), 1);
    off.advance(200).expect("runs");
    none.advance(200).expect("runs");
    assert_eq!(off.state().x, none.state().x);
    assert!(off.last_correction().is_none());
}
