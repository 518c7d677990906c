//! A checkpoint carries everything: a simulation restored from one (on
//! another number of threads) steps on to the same bits as the original,
//! for every integrator and with every feature on, including what only
//! the history holds (Beeman's past acceleration, BDF2's last step, the
//! implicit solve's warm start, the gust generator, torn springs, live pins,
//! drag handles and wind changes). Compared are the whole snapshots after
//! stepping on, which hold the state, the energy books and the history,
//! and the observables.

use crate::common;

use common::{blank, draped, gusty, sim, torn, with_method};
use nalgebra::Vector3;
use telar::cloth::spec::{ClothSpec, Method, Orientation, PinPreset};
use telar::cloth::{Params, Simulation};

/// What a person does to a live session: a drag, a pin and an unpin, a
/// wind change with the gusts turned off and on again.
fn handle_it(s: &mut Simulation) {
    let nx = s.mesh().nx;
    let p = 20 * nx + 40;
    let target = s.state().x.get(p) + Vector3::new(0.05, 0.02, 0.1);
    s.drag(p, target);
    s.set_pinned(nx - 1, false);
    s.set_pinned(10 * nx + 3, true);
    s.set_wind(Some(Vector3::new(0.5, 0.0, 1.5)), None, Some(false));
    s.advance(3).expect("steps");
    s.set_wind(None, None, Some(true));
}

/// Step `sim` (one thread) `before` steps, checkpoint it, and step it and a
/// restore of the checkpoint (two threads) `after` steps on: every bit the
/// same. Returns the original.
fn resumes(
    name: &str,
    spec: &ClothSpec,
    before: u64,
    after: u64,
    prepare: impl Fn(&mut Simulation),
) -> Simulation {
    let params = Params::from_spec(spec).expect("valid spec");
    let mut original = sim(spec, 1);
    prepare(&mut original);
    original.advance(before).expect("stable before");
    let snapshot = original.snapshot();
    let mut restored =
        Simulation::restore(params, 2, &snapshot).unwrap_or_else(|e| panic!("{name}: {e}"));
    if original.mesh().particles() >= 4800 {
        assert_eq!(restored.threads(), 2, "{name}: the restored one splits");
    }
    assert!(
        restored.snapshot() == snapshot,
        "{name}: the restored snapshot is the checkpoint"
    );
    assert_eq!(
        restored.observe(),
        original.observe(),
        "{name}: at the checkpoint"
    );
    original.advance(after).expect("stable after");
    restored.advance(after).expect("stable after, restored");
    assert_eq!(
        restored.state().hash(),
        original.state().hash(),
        "{name}: the state after {after} more steps"
    );
    assert!(
        restored.snapshot() == original.snapshot(),
        "{name}: everything after {after} more steps"
    );
    assert_eq!(
        restored.observe(),
        original.observe(),
        "{name}: observables"
    );
    original
}

#[test]
fn every_integrator_resumes_from_a_checkpoint_to_the_bit() {
    for method in Method::ALL {
        let name = format!("{method:?}");
        let s = resumes(&name, &gusty(method, 0.3), 30, 30, handle_it);
        // The history is what a restart without a checkpoint would lose:
        // the gusts moved the wind, the drag handle is on.
        assert_eq!(s.forces().handles.len(), 1, "{name}");
    }
    // Beeman's pass without dampers, and its whole-grid pass (a small grid,
    // no wind).
    resumes(
        "Beeman, no dampers",
        &gusty(Method::Beeman, 0.0),
        30,
        30,
        handle_it,
    );
    let mut small = blank(12, 10, Orientation::Vertical);
    small.springs.stiffness = 2000.0;
    small.gravity = [0.0, -9.8, 0.0];
    small.damping = 0.2;
    small.pins.preset = PinPreset::TopCorners;
    let small = with_method(small, Method::Beeman, 1e-4);
    resumes("Beeman, small grid", &small, 50, 50, |s| {
        s.drag(60, Vector3::new(0.2, 0.1, 0.3));
    });
}

#[test]
fn a_checkpoint_of_a_torn_cloth_resumes_its_tears() {
    for method in ["beeman", "implicit_euler", "bdf2"] {
        let spec = torn(method);
        let n = spec.grid.nx as usize;
        let pull = |s: &mut Simulation| {
            for j in 0..spec.grid.ny as usize {
                let p = j * n + n - 1;
                let target = s.state().x.get(p) + Vector3::new(1.5, 0.0, 0.0);
                s.drag(p, target);
            }
        };
        let mut probe = sim(&spec, 1);
        pull(&mut probe);
        // Find when it starts to tear, and checkpoint a little after.
        let mut first = 0;
        while probe.broken_springs() == 0 {
            probe.advance(10).expect("stable");
            first += 10;
            assert!(first < 2000, "{method}: it tears");
        }
        let s = resumes(method, &spec, first + 10, 80, pull);
        assert!(s.broken_springs() > 0, "{method}: torn");
        assert!(s.topology_generation() > 0, "{method}");
    }
}

#[test]
fn a_checkpoint_in_contact_resumes_on_the_obstacles() {
    let s = resumes("draped", &draped(), 200, 60, |_| {});
    let counts = s.contact().expect("contact").counts();
    assert!(
        counts.obstacle > 0,
        "on the obstacles at the checkpoint and after: {counts:?}"
    );
}

#[test]
fn a_checkpoint_of_another_spec_or_cut_short_is_refused_with_the_reason() {
    let spec = gusty(Method::Beeman, 0.3);
    let mut s = sim(&spec, 1);
    s.advance(5).expect("steps");
    let snapshot = s.snapshot();
    // docs/speed.md: Beeman's checkpoint is 96 bytes a particle (x, v and
    // two accelerations), and little else.
    let particles = 80 * 60;
    assert!(
        (96 * particles..96 * particles + 1024).contains(&snapshot.len()),
        "{} bytes for {particles} particles",
        snapshot.len()
    );
    let params = Params::from_spec(&spec).expect("valid");

    let mut other = spec.clone();
    other.grid.nx = 40;
    let e = Simulation::restore(Params::from_spec(&other).expect("valid"), 1, &snapshot)
        .expect_err("another grid");
    assert!(e.to_string().contains("80 x 60"), "{e}");

    let other = gusty(Method::Rk4, 0.3);
    let e = Simulation::restore(Params::from_spec(&other).expect("valid"), 1, &snapshot)
        .expect_err("another method");
    assert!(e.to_string().contains("beeman"), "{e}");

    let e = Simulation::restore(params.clone(), 1, &snapshot[..snapshot.len() / 2])
        .expect_err("cut short");
    assert!(e.to_string().contains("in the middle of"), "{e}");

    let mut longer = snapshot.clone();
    longer.push(0);
    let e = Simulation::restore(params, 1, &longer).expect_err("a byte too many");
    assert!(e.to_string().contains("left over"), "{e}");
}
