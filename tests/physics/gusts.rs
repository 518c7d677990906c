//! Gusts: a seeded, symmetric-clamped random walk (docs/model.md section 3).

use nalgebra::Vector3;
use telar::cloth::forces::gusts::GustWalk;
use telar::cloth::params::Gusts;

fn walk(seed: u64, steps: u64) -> Vec<Vector3<f64>> {
    let params = Gusts {
        every_steps: 10,
        step: Vector3::new(0.1, 0.05, 0.25),
        max: Vector3::new(0.3, 0.2, 1.0),
    };
    let mut g = GustWalk::new(params, seed);
    let mut u = Vector3::new(0.0, 0.1, -1.0);
    let mut out = vec![u];
    for step in 0..steps {
        let before = u;
        let moved = g.before_step(step, &mut u);
        assert_eq!(
            moved,
            step > 0 && step % 10 == 0,
            "moves only every 10 steps"
        );
        if !moved {
            assert_eq!(u, before);
            continue;
        }
        for c in 0..3 {
            assert!(
                u[c].abs() <= params.max[c],
                "component {c} = {} out of bounds",
                u[c]
            );
            let jump = (u[c] - before[c]).abs();
            let clamped = u[c].abs() == params.max[c];
            assert!(
                (jump - params.step[c]).abs() < 1e-12
                    || (clamped && jump <= params.step[c] + 1e-12),
                "component {c} jumped by {jump}"
            );
        }
        out.push(u);
    }
    out
}

#[test]
fn gusts_stay_within_their_symmetric_bounds_and_move_by_one_step() {
    let w = walk(3, 20_000);
    assert_eq!(w.len(), 2000);
    // Both bounds of every component are reached in a long walk.
    for c in 0..3 {
        let hi = w.iter().map(|u| u[c]).fold(f64::NEG_INFINITY, f64::max);
        let lo = w.iter().map(|u| u[c]).fold(f64::INFINITY, f64::min);
        assert!(
            hi > 0.0 && lo < 0.0,
            "component {c} ranged over [{lo}, {hi}]"
        );
    }
    assert!(w.iter().any(|u| u.z == -1.0) && w.iter().any(|u| u.z == 1.0));
}

#[test]
fn the_same_seed_repeats_the_walk_and_another_seed_does_not() {
    assert_eq!(walk(11, 5000), walk(11, 5000));
    assert_ne!(walk(11, 5000), walk(12, 5000));
}
