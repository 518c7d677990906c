//! Every stage of a step on a triangle mesh: tearing breaks edges and
//! drops the triangles along them, the strain limit holds its bound, the
//! aerodynamic wind does work with the books balanced, self-collision
//! ignores the pairs a spring joins.

use nalgebra::Vector3;

use crate::common::sim;
use crate::meshes::mesh_spec;
use telar::cloth::shape::{Builtin, MeshSpec};
use telar::cloth::spec::{
    ClothSpec, PinSpec, StrainLimitSpec, TearingSpec, WindModelName, WindSpec,
};

/// A 1 m square mesh in the x-z plane (spacing 0.1 m), K = 1000 N/m, 10 g
/// vertices, pinned along z = 0.
fn square() -> ClothSpec {
    let mut s = mesh_spec(MeshSpec {
        builtin: Some(Builtin::Rectangle),
        spacing: Some(0.1),
        ..MeshSpec::default()
    });
    s.pins = PinSpec {
        groups: vec!["top".into()],
        ..PinSpec::default()
    };
    s.damping = 0.01;
    s
}

#[test]
fn pulling_a_mesh_apart_tears_edges_and_drops_their_triangles() {
    let mut s = square();
    s.tearing = Some(TearingSpec {
        strain: 0.3,
        structural: None,
        shear: None,
        bend: None,
    });
    let mut sim = sim(&s, 1);
    let triangles = sim.triangles().len();
    // Drag the far edge (z = 1) away along +z.
    for q in 110..121 {
        let target = sim.state().x.get(q) + Vector3::new(0.0, 0.0, 1.0);
        sim.drag(q, target);
    }
    sim.advance(3000).expect("tearing does not diverge");
    let o = sim.observe();
    assert!(o.broken_springs > 0, "springs broke");
    assert!(
        sim.triangles().len() < triangles,
        "triangles went with their edges"
    );
    assert!(o.values().iter().all(|v| v.is_finite()));
}

#[test]
fn the_strain_limit_holds_a_soft_mesh_within_its_bound() {
    let mut s = square();
    s.springs.stiffness = 5.0;
    s.strain_limit = Some(StrainLimitSpec {
        enabled: true,
        structural: 0.1,
        shear: 0.1,
        bend: 0.1,
        iterations: 100,
    });
    let mut sim = sim(&s, 1);
    let mut worst = 0.0f64;
    for _ in 0..20 {
        sim.advance(100).expect("stable");
        worst = worst.max(sim.observe().max_strain);
    }
    let mut free = square();
    free.springs.stiffness = 5.0;
    let mut loose = crate::common::sim(&free, 1);
    loose.advance(2000).expect("stable");
    let unlimited = loose.observe().max_strain;
    eprintln!("soft mesh: largest strain {worst:.4} limited, {unlimited:.4} without");
    assert!(unlimited > 0.2, "without the limit the soft mesh stretches");
    assert!(worst < 0.1 + 0.005, "limited to 10%: {worst}");
}

#[test]
fn the_aerodynamic_wind_works_on_a_mesh_and_the_books_balance() {
    let mut s = square();
    s.wind = WindSpec {
        model: WindModelName::Aerodynamic,
        velocity: [0.0, 2.0, 3.0],
        ..WindSpec::default()
    };
    let mut sim = sim(&s, 1);
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        sim.advance(250).expect("stable");
        let o = sim.observe();
        scale = scale
            .max(o.mechanical.abs())
            .max(o.wind_work.abs())
            .max(o.gravitational.abs());
        worst = worst.max(o.energy_balance.abs());
    }
    let o = sim.observe();
    eprintln!(
        "aerodynamic wind on a mesh: work {} J, imbalance {:e}",
        o.wind_work,
        worst / scale
    );
    assert!(
        o.wind_work.abs() > 1e-3,
        "the wind did work: {} J",
        o.wind_work
    );
    assert!(worst / scale < 1e-5, "{:e}", worst / scale);
}

#[test]
fn self_collision_on_a_mesh_skips_the_pairs_a_spring_joins() {
    // A flat mesh at rest whose thickness reaches its neighbours along
    // the diagonals' length: only unjoined pairs may repel, and a flat
    // square has none that close, so nothing moves.
    let mut s = square();
    s.gravity = [0.0, 0.0, 0.0];
    s.pins = PinSpec::default();
    s.self_collision =
        serde_json::from_value(serde_json::json!({"thickness": 0.099, "stiffness": 100.0}))
            .expect("self-collision");
    let mut sim = sim(&s, 1);
    sim.advance(10).expect("stable");
    let o = sim.observe();
    assert_eq!(
        o.self_pairs, 0,
        "every pair within reach is joined by a spring"
    );
    assert_eq!(o.kinetic, 0.0, "nothing pushed");
}

#[test]
fn a_mesh_resumes_from_its_checkpoint_to_the_bit_on_another_thread_count() {
    // More than 4096 vertices (the restored one splits), lumped masses,
    // dampers and wind: every part of a mesh's state and force model.
    let mut s = square();
    s.mesh = Some(MeshSpec {
        builtin: Some(Builtin::Disc),
        radius: Some(0.5),
        spacing: Some(0.0125),
        areal_density: Some(0.3),
        ..MeshSpec::default()
    });
    s.pins.groups = vec!["center".into()];
    s.springs.stiffness = 50.0;
    s.springs.damper = 0.001;
    s.wind.viscosity = 0.001;
    s.wind.velocity = [1.0, 0.0, 0.5];
    s.integrator.dt = 2e-5;
    let params = telar::cloth::Params::from_spec(&s).expect("valid");
    let mut original = sim(&s, 1);
    original.advance(20).expect("stable");
    let snapshot = original.snapshot();
    let mut restored = telar::cloth::Simulation::restore(params, 2, &snapshot).expect("restores");
    assert_eq!(restored.threads(), 2);
    original.advance(20).expect("stable");
    restored.advance(20).expect("stable");
    assert_eq!(restored.state().hash(), original.state().hash());
    assert_eq!(restored.observe(), original.observe());
}
