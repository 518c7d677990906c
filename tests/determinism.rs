//! The same spec gives the same bits on one or two threads and run to run.

mod common;

use common::{blank, sim, with_method};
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
    spec_with_damper(method, 0.3)
}

fn spec_with_damper(method: Method, damper: f64) -> telar::cloth::ClothSpec {
    let mut s = blank(80, 60, Orientation::Vertical);
    s.springs.topology = 12;
    s.springs.stiffness = 5000.0;
    s.springs.damper = damper;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.2;
    s.pins.preset = PinPreset::TopCorners;
    s.wind.viscosity = 0.5;
    s.wind.velocity = [0.0, 0.0, 2.0];
    s.wind.gusts = Some(GustSpec {
        every_steps: 5,
        step: [0.1, 0.1, 0.1],
        max: [3.0, 1.0, 3.0],
    });
    s.run.duration = 0.004;
    s.run.record_interval = 0.001;
    with_method(s, method, 1e-4)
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
    let s = spec_with_damper(Method::Beeman, 0.0);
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
