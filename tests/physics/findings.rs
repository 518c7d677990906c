//! The report's findings on its own set-ups (docs/model.md section 7), shortened:
//! dt = 1e-4 s instead of 1e-5 s (ten times under the stability bound even
//! at K = 100 000) and a fraction of a second of simulated time.

use telar::cloth::spec::{ClothSpec, Method, Orientation, PinPreset};
use telar::cloth::{Observables, Params, Simulation};

/// The report's 15 x 15 cloth (m = 1 kg, g = 9.8, no wind), hanging.
fn report_cloth(k: f64, c: f64, pins: PinPreset) -> ClothSpec {
    let mut s = ClothSpec::example();
    s.grid.nx = 15;
    s.grid.ny = 15;
    s.grid.orientation = Orientation::Vertical;
    s.springs.stiffness = k;
    s.damping = c;
    s.pins.preset = pins;
    s.integrator.method = Method::Beeman;
    s.integrator.dt = 1e-4;
    s.run.duration = 0.6;
    s.run.record_interval = 0.01;
    s
}

/// Observables every 0.01 s (100 steps at dt = 1e-4).
fn series(spec: &ClothSpec) -> Vec<Observables> {
    let params = Params::from_spec(spec).expect("valid");
    let steps = params.steps;
    let mut sim = Simulation::new(params, 1);
    let mut out = vec![sim.observe()];
    while sim.step_index() < steps {
        sim.advance(100).expect("stable");
        out.push(sim.observe());
    }
    out
}

#[test]
fn mean_separation_is_larger_for_softer_springs() {
    let runs: Vec<Vec<Observables>> = [100.0, 10_000.0, 100_000.0]
        .iter()
        .map(|&k| {
            let mut s = report_cloth(k, 0.99, PinPreset::TopCorners);
            s.run.duration = 1.0;
            series(&s)
        })
        .collect();
    // From t = 0.3 s on, at every recorded time. Before that the order is
    // reversed: while the cloth falls, a stiff cloth passes the pull of the
    // pins on faster, so its springs stretch first (at t = 0.1 s the mean
    // separations are 0.10022, 0.10037 and 0.10032 m for K = 100, 1e4, 1e5).
    for n in 30..runs[0].len() {
        let sep: Vec<f64> = runs.iter().map(|r| r[n].mean_separation).collect();
        assert!(
            sep[0] > sep[1] && sep[1] > sep[2],
            "t = {}: separations {sep:?} for K = 100, 1e4, 1e5",
            runs[0][n].time
        );
    }
    let last: Vec<f64> = runs
        .iter()
        .map(|r| r[r.len() - 1].mean_separation)
        .collect();
    assert!(last[2] > 0.1 && last[0] > 0.15, "{last:?}");
}

#[test]
fn kinetic_energy_is_lower_for_higher_damping() {
    let mean_kinetic: Vec<f64> = [0.5, 1.0, 2.0, 4.0]
        .iter()
        .map(|&c| {
            let s = series(&report_cloth(10_000.0, c, PinPreset::TopEdge));
            s.iter().map(|o| o.kinetic).sum::<f64>() / s.len() as f64
        })
        .collect();
    for w in mean_kinetic.windows(2) {
        assert!(
            w[0] > w[1],
            "mean kinetic energy by damping: {mean_kinetic:?}"
        );
    }
}

#[test]
fn at_first_only_gravity_acts_and_the_cloth_passes_its_equilibrium_twice() {
    // Study 3: one edge pinned, K = 10 000, c = 1. A horizontal cloth held
    // by one edge falls and swings; the net force starts as the weight of
    // the free particles and changes sign as it swings through equilibrium.
    let mut s = report_cloth(10_000.0, 1.0, PinPreset::TopEdge);
    s.grid.orientation = Orientation::Horizontal;
    s.run.duration = 3.0;
    let run = series(&s);
    let free = (15 * 14) as f64;
    let first = &run[1];
    let weight = -9.8 * free;
    assert!(
        (first.force_net[1] - weight).abs() < 0.05 * weight.abs(),
        "at t = {} the net force is {:?}, the free weight {weight}",
        first.time,
        first.force_net
    );
    // Equilibrium passes: the vertical net force changes sign.
    let crossings = run
        .windows(2)
        .filter(|w| w[0].force_net[1].signum() != w[1].force_net[1].signum())
        .count();
    assert!(
        crossings >= 2,
        "the net force changed sign {crossings} times"
    );
}
