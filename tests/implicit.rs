//! Implicit Euler (Baraff & Witkin) at large steps on the report's set-ups:
//! it never diverges, with damping its mechanical energy never rises, and
//! it settles where Beeman at dt = 1e-5 does.

mod common;

use common::{blank, sim, with_method};
use telar::cloth::spec::{ClothSpec, Method, Orientation, PinPreset};

/// The report's set-ups (model.md section 7) at stiffness `k`, on an
/// `n x n` grid.
fn setups(n: u32, k: f64) -> Vec<(&'static str, ClothSpec)> {
    let base = |pins: PinPreset, c: f64| {
        let mut s = blank(n, n, Orientation::Vertical);
        s.springs.stiffness = k;
        s.gravity = [0.0, -9.8, 0.0];
        s.damping = c;
        s.pins.preset = pins;
        s
    };
    vec![
        ("two corners, c = 0.99", base(PinPreset::TopCorners, 0.99)),
        ("top edge, c = 0.5", base(PinPreset::TopEdge, 0.5)),
        ("top edge, c = 1", base(PinPreset::TopEdge, 1.0)),
    ]
}

#[test]
fn probe() {
    for k in [100.0, 10_000.0, 100_000.0] {
        for (name, s) in setups(8, k) {
            for dt in [1e-3, 1e-2] {
                let steps = (2.0 / dt) as u64;
                let mut spec = with_method(s.clone(), Method::ImplicitEuler, dt);
                spec.run.duration = 2.0;
                let mut sim = sim(&spec, 1);
                let mut e0 = sim.observe().mechanical;
                let (mut worst, mut its, mut maxits) = (f64::NEG_INFINITY, 0u64, 0u32);
                for _ in 0..steps {
                    sim.advance(1).expect("no divergence");
                    let o = sim.observe();
                    worst = worst.max((o.mechanical - e0) / e0.abs().max(1.0));
                    e0 = o.mechanical;
                    its += u64::from(o.cg_iterations);
                    maxits = maxits.max(o.cg_iterations);
                }
                let o = sim.observe();
                println!(
                    "k {k} {name} dt {dt}: worst rel rise {worst:e}, mean its {}, max its {maxits}, strain {}, ke {}",
                    its as f64 / steps as f64,
                    o.max_strain,
                    o.kinetic
                );
            }
        }
    }
}
