//! The self-collision spatial hash's cost on a 64 x 64 cloth.
//!
//! `cargo bench --bench selfcollide` (add `-- STEPS` to change the 1500
//! steps). A 64 x 64 sheet (spacing 0.05 m, 10 g particles, k = 1500 N/m,
//! topology 8, Beeman at dt = 1e-3 s) is released upright just above the
//! floor and piles up onto it, folding over itself; self-collision at
//! thickness 0.02 m. Printed: time per step in the hash build, the pair
//! query and the response (repulsion kick and safety net), the pairs found,
//! and the whole step with and without self-collision.

use std::time::Instant;

use telar::cloth::spec::{
    ClothSpec, IntegratorSpec, Method, ObstacleSpec, Orientation, PinPreset, SelfCollisionSpec,
    ShapeKind,
};
use telar::cloth::{Params, Simulation};

fn spec(self_collision: bool) -> ClothSpec {
    let mut s = ClothSpec::example();
    s.grid.nx = 64;
    s.grid.ny = 64;
    s.grid.spacing = 0.05;
    s.grid.orientation = Orientation::Vertical;
    s.particle_mass = 0.01;
    s.springs.stiffness = 1500.0;
    s.damping = 2e-3;
    s.pins.preset = PinPreset::None;
    s.integrator = IntegratorSpec {
        method: Method::Beeman,
        dt: 1e-3,
        ..IntegratorSpec::default()
    };
    s.run.duration = 10.0;
    s.obstacles = vec![ObstacleSpec {
        shape: ShapeKind::Plane,
        point: Some([0.0, -3.2, 0.0]),
        normal: Some([0.0, 1.0, 0.1]),
        center: None,
        radius: None,
        min: None,
        max: None,
        a: None,
        b: None,
        thickness: 0.005,
        friction: 0.5,
        velocity: [0.0; 3],
    }];
    s.self_collision = self_collision.then_some(SelfCollisionSpec {
        thickness: 0.02,
        stiffness: 500.0,
    });
    s
}

fn main() {
    let steps: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(1500);
    let mut wall = [0.0; 2];
    for (n, on) in [false, true].into_iter().enumerate() {
        let params = Params::from_spec(&spec(on)).expect("the bench spec is valid");
        let mut sim = Simulation::new(params, 1);
        let (mut pairs, mut most) = (0u64, 0u32);
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step().expect("no divergence");
            if let Some(sc) = sim.contact().and_then(|c| c.self_collision()) {
                pairs += sc.pairs.len() as u64;
                most = most.max(sc.pairs.len() as u32);
            }
        }
        wall[n] = t0.elapsed().as_secs_f64() / steps as f64;
        if let Some(sc) = sim.contact().and_then(|c| c.self_collision()) {
            let t = sc.timings;
            let per = |s: f64| 1e6 * s / t.steps as f64;
            println!(
                "self-collision, 64 x 64, {steps} steps: hash build {:.1} us/step, query {:.1} us/step, \
                 response {:.1} us/step; pairs {:.0} per step on average, {most} at most; \
                 {:.0} candidates looked at per step",
                per(t.build_s),
                per(t.query_s),
                per(t.respond_s),
                pairs as f64 / steps as f64,
                t.candidates as f64 / t.steps as f64
            );
        }
    }
    println!(
        "whole step: {:.1} us without self-collision, {:.1} us with it ({:.0} % more)",
        1e6 * wall[0],
        1e6 * wall[1],
        100.0 * (wall[1] / wall[0] - 1.0)
    );
}
