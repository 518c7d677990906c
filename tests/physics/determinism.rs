//! The same spec gives the same bits on one or two threads and run to run.

use crate::common;

use common::{blank, draped, gusty, sim, torn, with_method};
use telar::batch::run::{RunOptions, run};
use telar::cloth::spec::{GustSpec, Method, Orientation, PinPreset};

fn bits(sim: &telar::cloth::Simulation) -> Vec<u64> {
    let s = sim.state();
    s.x.flat()
        .iter()
        .chain(s.v.flat())
        .map(|v| v.to_bits())
        .collect()
}

/// Large enough (80 x 60 = 4800 particles) for the parallel passes to split.
fn spec(method: Method) -> telar::cloth::ClothSpec {
    gusty(method, 0.3)
}

#[test]
fn one_and_two_threads_give_bit_identical_states_for_every_integrator() {
    for method in Method::ALL {
        let s = spec(method);
        let mut one = sim(&s, 1);
        let mut two = sim(&s, 2);
        assert_eq!(one.threads(), 1);
        assert_eq!(two.threads(), 2, "the grid is large enough to split");
        one.advance(40).expect("stable");
        two.advance(40).expect("stable");
        assert_eq!(bits(&one), bits(&two), "{method:?}");
        assert_eq!(one.observe(), two.observe(), "{method:?}");
    }
}

#[test]
fn beeman_without_spring_dampers_is_bit_identical_on_one_and_two_threads() {
    // Without dampers Beeman takes its other pass (predicted velocities per row).
    let s = gusty(Method::Beeman, 0.0);
    let mut one = sim(&s, 1);
    let mut two = sim(&s, 2);
    one.advance(40).expect("stable");
    two.advance(40).expect("stable");
    assert_eq!(bits(&one), bits(&two));
}

#[test]
fn two_runs_of_a_spec_write_byte_identical_files_whatever_the_threads() {
    let s = spec(Method::Beeman);
    let params = telar::cloth::Params::from_spec(&s).expect("valid");
    let dirs: Vec<tempfile::TempDir> = (0..3)
        .map(|_| tempfile::tempdir().expect("tempdir"))
        .collect();
    for (n, dir) in dirs.iter().enumerate() {
        let opts = RunOptions {
            out: dir.path().to_path_buf(),
            threads: 1 + n % 2,
            progress: false,
            caches: Vec::new(),
        };
        run(&s, params.clone(), &opts).expect("run");
    }
    for name in ["trajectory.xyz", "series.csv"] {
        let first = std::fs::read(dirs[0].path().join(name)).expect("read");
        assert!(!first.is_empty());
        for dir in &dirs[1..] {
            assert!(
                first == std::fs::read(dir.path().join(name)).expect("read"),
                "{name} differs"
            );
        }
    }
}

/// Stepping in slices (as session workers and studies do, to look at their
/// commands every few milliseconds) gives the bits of one `advance`, for
/// every integrator, whatever the slice length.
#[test]
fn slices_of_any_length_give_the_bits_of_one_advance() {
    use std::time::Duration;
    use telar::cloth::Slicer;
    use telar::cloth::slice::advance_while;
    for method in Method::ALL {
        let mut s = blank(12, 10, Orientation::Vertical);
        s.springs.stiffness = 2000.0;
        s.gravity = [0.0, -9.8, 0.0];
        s.damping = 0.2;
        s.pins.preset = PinPreset::TopCorners;
        s.wind.viscosity = 0.5;
        s.wind.velocity = [0.0, 0.0, 2.0];
        s.wind.gusts = Some(GustSpec {
            every_steps: 3,
            step: [0.1, 0.1, 0.1],
            max: [3.0, 1.0, 3.0],
        });
        let spec = with_method(s, method, 1e-4);
        let mut whole = sim(&spec, 1);
        whole.advance(700).expect("advance");
        for target in [Duration::from_nanos(1), Duration::from_micros(50)] {
            let mut sliced = sim(&spec, 1);
            let mut slicer = Slicer::new(target);
            let mut calls = 0;
            let done = advance_while(&mut sliced, 700, &mut slicer, || {
                calls += 1;
                true
            })
            .expect("sliced");
            assert_eq!(done, 700);
            assert!(calls > 1, "{method:?}: really sliced ({calls} slices)");
            assert_eq!(bits(&sliced), bits(&whole), "{method:?}, target {target:?}");
        }
    }
}

/// The features beyond the report keep the contract on a grid that splits
/// (80 x 60 = 4800 particles): tearing with the strain limit under an
/// aerodynamic wind, and obstacles with friction and self-collision, give
/// the same bits on one and two threads, and each feature really acts.
#[test]
fn tearing_strain_limit_aero_and_contact_are_bit_identical_on_two_threads() {
    let (torn, draped) = (torn("beeman"), draped());
    for (name, spec) in [("torn", torn), ("draped", draped)] {
        let (mut one, mut two) = (sim(&spec, 1), sim(&spec, 2));
        assert_eq!(
            two.threads(),
            2,
            "{name}: the grid is large enough to split"
        );
        if name == "torn" {
            // Pull the right edge far to the right.
            let n = spec.grid.nx as usize;
            for s in [&mut one, &mut two] {
                for j in 0..spec.grid.ny as usize {
                    let p = j * n + n - 1;
                    let target = s.state().x.get(p) + nalgebra::Vector3::new(1.5, 0.0, 0.0);
                    s.drag(p, target);
                }
            }
        }
        for _ in 0..4 {
            one.advance(60).expect("one thread");
            two.advance(60).expect("two threads");
            assert_eq!(bits(&one), bits(&two), "{name}: one and two threads agree");
        }
        if name == "torn" {
            assert!(one.broken_springs() > 0, "the cloth tore");
        } else {
            // 0.12 s of fall: the cloth (from y = 0) has reached the plane
            // at y = -0.05 and is held on it, not through it.
            let x = &one.state().x;
            let lowest = (0..one.mesh().particles())
                .map(|p| x.get(p).y)
                .fold(f64::MAX, f64::min);
            assert!(
                lowest > -0.05 - 0.011,
                "held by the plane: lowest y = {lowest}"
            );
            assert!(
                lowest < -0.03,
                "the cloth has reached the plane: lowest y = {lowest}"
            );
        }
    }
}
