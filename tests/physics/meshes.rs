//! Cloth of any shape: a grid given as a mesh steps as the grid does,
//! known answers on meshes (pin reactions, energy books, a symmetric
//! drape), determinism on a mesh that splits across threads, and the
//! checks that refuse bad meshes with the problem and where it is.

use crate::common;

use common::{blank, sim, with_method};
use telar::cloth::shape::{Builtin, MeshSpec, TransformSpec};
use telar::cloth::spec::{ClothSpec, GridSpec, Method, Orientation, PinPreset, PinSpec};
use telar::cloth::{Params, Simulation};

/// `grid` given as a mesh: its particles as vertices, its triangles, its
/// springs pair by pair in their families, its pins as vertices.
fn as_mesh(grid: &ClothSpec) -> ClothSpec {
    telar::cloth::mesh::grid_as_mesh(grid).expect("a valid grid")
}

fn largest_gap(a: &Simulation, b: &Simulation) -> f64 {
    let (x, y) = (&a.state().x, &b.state().x);
    (0..x.len())
        .map(|q| (x.get(q) - y.get(q)).norm())
        .fold(0.0, f64::max)
}

/// A 9 x 7 hanging cloth with every spring family, drag, dampers and a
/// viscous wind: every force the two paths compute differently.
fn hanging_grid(method: Method) -> ClothSpec {
    let mut s = blank(9, 7, Orientation::Vertical);
    s.springs.topology = 12;
    s.springs.stiffness = 2000.0;
    s.springs.damper = 0.2;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.3;
    s.wind.viscosity = 0.5;
    s.wind.velocity = [0.0, 0.0, 2.0];
    s.pins.preset = PinPreset::TopCorners;
    s.integrator.cg_tolerance = 1e-12;
    let dt = match method {
        Method::ImplicitEuler | Method::Bdf2 => 1e-3,
        _ => 2e-4,
    };
    with_method(s, method, dt)
}

#[test]
fn a_grid_given_as_a_mesh_steps_to_the_grids_state_with_every_integrator() {
    for method in Method::ALL {
        let grid = hanging_grid(method);
        let mesh = as_mesh(&grid);
        let (mut a, mut b) = (sim(&grid, 1), sim(&mesh, 1));
        assert!(b.mesh().is_surface() && !a.mesh().is_surface());
        assert_eq!(a.mesh().springs.len(), b.mesh().springs.len());
        a.advance(1000).expect("stable");
        b.advance(1000).expect("stable");
        let moved = (0..a.state().x.len())
            .map(|q| (a.state().x.get(q) - a.mesh().x0.get(q)).norm())
            .fold(0.0, f64::max);
        let gap = largest_gap(&a, &b);
        eprintln!(
            "{method:?}: after 1000 steps the cloth moved up to {moved:.3e} m; mesh and grid differ by {gap:.3e} m"
        );
        assert!(moved > 1e-3, "{method:?}: the cloth moves");
        // Round-off: the two paths add each particle's forces in another
        // order (measured: a few 1e-15 m); 1e-12 m is some 4500 ulps of a metre.
        assert!(gap < 1e-12, "{method:?}: {gap:e} m apart");
        let (oa, ob) = (a.observe(), b.observe());
        assert!(
            (oa.mechanical - ob.mechanical).abs() <= 1e-9 * oa.mechanical.abs().max(1.0),
            "{method:?}: energies {} and {}",
            oa.mechanical,
            ob.mechanical
        );
    }
}

fn builtin(shape: Builtin, spacing: f64) -> MeshSpec {
    MeshSpec {
        builtin: Some(shape),
        spacing: Some(spacing),
        ..MeshSpec::default()
    }
}

/// A spec with `mesh` and the material of the example, no pins:
/// K = 1000 N/m, 10 g vertices, no damping, dt = 1e-4 s.
pub fn mesh_spec(mesh: MeshSpec) -> ClothSpec {
    let mut s = ClothSpec::example();
    s.grid = GridSpec::default();
    s.mesh = Some(mesh);
    s.pins = PinSpec::default();
    s.springs.stiffness = 1000.0;
    s.particle_mass = 0.01;
    s.damping = 0.0;
    s.integrator.dt = 1e-4;
    s
}

#[test]
fn a_hanging_mesh_is_held_by_its_weight_at_its_pins() {
    // A rectangle with a hole, stood up (rotated about x) and pinned along
    // its top: the rest shape's pin reactions carry every vertex's weight.
    let mut m = builtin(Builtin::RectangleWithHole, 0.1);
    m.transform = stood_up();
    let mut s = mesh_spec(m);
    s.pins.groups = vec!["top".into()];
    let p = Params::from_spec(&s).expect("valid");
    let n = p.particles();
    let eq = telar::cloth::equilibrium::solve(&p, &Default::default()).expect("solves");
    assert!(eq.converged, "residual {} N", eq.residual);
    let mut sim = Simulation::new(p.clone(), 1);
    sim.state_mut().x.copy_from(&eq.x);
    let o = sim.observe();
    let weight = n as f64 * p.mass * 9.8;
    let r = o.pin_reaction;
    eprintln!("pin reaction {r:?} N, weight {weight} N of {n} vertices");
    assert!(
        (r[1] - weight).abs() < 1e-6 * weight,
        "vertical reaction {} N",
        r[1]
    );
    assert!(r[0].abs() < 1e-6 * weight && r[2].abs() < 1e-6 * weight);
}

/// The books of a hanging annulus with drag, dampers and wind, at `dt`:
/// the worst imbalance over 0.4 s relative to the energies involved.
fn annulus_imbalance(dt: f64) -> f64 {
    let mut m = builtin(Builtin::Annulus, 0.1);
    m.transform = stood_up();
    let mut s = mesh_spec(m);
    s.pins.groups = vec!["inner".into()];
    s.damping = 0.02;
    s.springs.damper = 0.05;
    s.wind.viscosity = 0.02;
    s.wind.velocity = [0.0, 0.0, 2.0];
    s.integrator.dt = dt;
    let mut sim = sim(&s, 1);
    let steps = (0.4 / dt).round() as u64;
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        sim.advance(steps / 20).expect("stable");
        let o = sim.observe();
        scale = scale
            .max(o.mechanical.abs())
            .max(o.gravitational.abs())
            .max(o.dissipated_drag + o.dissipated_damper);
        worst = worst.max(o.energy_balance.abs());
    }
    worst / scale
}

/// Turns a mesh from the x-z plane into the x-y plane.
fn stood_up() -> Option<TransformSpec> {
    Some(TransformSpec {
        translate: [0.0, 0.0, 0.0],
        rotate: [-90.0, 0.0, 0.0],
        scale: 1.0,
    })
}

#[test]
fn on_a_mesh_the_energy_books_balance_to_beemans_order() {
    let (coarse, fine) = (annulus_imbalance(1e-4), annulus_imbalance(5e-5));
    eprintln!("energy imbalance: {coarse:e} at dt = 1e-4 s, {fine:e} at 5e-5 s");
    // Measured 3.2e-7 of the energies at 1e-4 s.
    assert!(coarse < 1e-6, "{coarse:e} of the energies");
    // The imbalance is Beeman's third-order error: halving dt divides it
    // by 2^3 (0.7 of that for the other terms of the error).
    assert!(fine < coarse / (8.0 * 0.7), "{coarse:e} -> {fine:e}");
}

#[test]
fn a_disc_draped_centrally_over_a_sphere_keeps_its_symmetry() {
    let mut m = builtin(Builtin::Disc, 0.05);
    m.radius = Some(0.5);
    m.transform = Some(TransformSpec {
        translate: [0.0, 0.32, 0.0],
        rotate: [0.0, 0.0, 0.0],
        scale: 1.0,
    });
    let mut s = mesh_spec(m);
    s.springs.stiffness = 500.0;
    s.particle_mass = 0.002;
    s.damping = 0.004;
    s.integrator.dt = 2e-4;
    s.obstacles = serde_json::from_value(serde_json::json!([
        {"shape": "sphere", "center": [0.0, 0.0, 0.0], "radius": 0.3}
    ]))
    .expect("an obstacle");
    let rim = Params::from_spec(&s)
        .expect("valid")
        .surface
        .expect("a mesh")
        .groups["rim"]
        .clone();
    let mut sim = sim(&s, 1);
    sim.advance(7500).expect("stable");
    let y: Vec<f64> = rim
        .iter()
        .map(|&q| sim.state().x.get(q as usize).y)
        .collect();
    let (lo, hi) = y
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    eprintln!(
        "disc over a sphere after 1.5 s: rim heights {lo:.5} to {hi:.5} m (spread {:.3e} m, mean {mean:.5} m, start 0.32 m)",
        hi - lo
    );
    assert!(
        mean < 0.1,
        "the rim fell around the sphere: mean height {mean}"
    );
    // The disc's rings are six-fold symmetric: vertices a sixth of the rim
    // apart stay at one height.
    let sixth = rim.len() / 6;
    let worst = (0..rim.len())
        .map(|k| (y[k] - y[(k + sixth) % rim.len()]).abs())
        .fold(0.0, f64::max);
    eprintln!("six-fold partners differ by up to {worst:.3e} m");
    assert!(worst < 1e-6, "six-fold partners differ by {worst:e} m");
}

#[test]
fn a_mesh_of_more_than_4096_vertices_gives_the_same_bits_on_one_and_two_threads() {
    let mut m = builtin(Builtin::Disc, 0.0125);
    m.radius = Some(0.5);
    let mut s = mesh_spec(m);
    s.pins.groups = vec!["center".into()];
    s.gravity = [0.0, -9.8, 0.0];
    s.springs.damper = 0.01;
    s.wind.viscosity = 0.01;
    s.wind.velocity = [1.0, 0.0, 0.5];
    s.integrator.dt = 5e-5;
    for method in [Method::Beeman, Method::ImplicitEuler] {
        s.integrator.method = method;
        let (mut one, mut two) = (sim(&s, 1), sim(&s, 2));
        assert!(
            one.mesh().particles() > 4096,
            "{} vertices",
            one.mesh().particles()
        );
        assert_eq!(two.threads(), 2, "the mesh splits");
        let tasks = two.forces().edges.as_ref().map(|e| e.tasks());
        assert!(tasks > Some(2), "the springs split: {tasks:?} tasks");
        one.advance(30).expect("stable");
        two.advance(30).expect("stable");
        assert_eq!(one.state().hash(), two.state().hash(), "{method:?}");
        assert_eq!(one.observe(), two.observe(), "{method:?}");
    }
}

/// A spec with this `mesh` section (JSON), or its error.
fn errors_of(mesh: serde_json::Value, pins: serde_json::Value) -> String {
    let mut spec = serde_json::to_value(ClothSpec::example()).expect("json");
    spec.as_object_mut().expect("an object").remove("grid");
    spec["mesh"] = mesh;
    spec["pins"] = pins;
    match telar::io::json::spec_and_params(&spec.to_string()) {
        Ok(_) => "valid".to_string(),
        Err(e) => e.to_string(),
    }
}

/// A disc of `n` triangles around vertex 0: `n` springs at its centre.
fn fan(n: usize) -> serde_json::Value {
    let mut vertices = vec![[0.0, 0.0, 0.0]];
    for i in 0..n {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        vertices.push([a.cos(), 0.0, a.sin()]);
    }
    let triangles: Vec<[usize; 3]> = (0..n).map(|i| [0, (i + 1) % n + 1, i + 1]).collect();
    serde_json::json!({"vertices": vertices, "triangles": triangles})
}

#[test]
fn bad_meshes_are_refused_naming_the_problem_and_where() {
    use serde_json::json;
    let square = || json!([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]]);
    let none = json!({});
    let cases: Vec<(&str, serde_json::Value, serde_json::Value, &str)> = vec![
        ("no source", json!({}), none.clone(), "mesh: needs a source"),
        (
            "two sources",
            json!({"builtin": "disc", "obj": "v 0 0 0"}),
            none.clone(),
            "has 2 sources",
        ),
        (
            "vertices without triangles",
            json!({"vertices": square()}),
            none.clone(),
            "mesh.triangles: is missing",
        ),
        (
            "index out of range",
            json!({"vertices": square(), "triangles": [[0, 1, 2], [0, 2, 7]]}),
            none.clone(),
            "mesh.triangles[1]: vertex index 7 is out of range",
        ),
        (
            "a vertex named twice",
            json!({"vertices": square(), "triangles": [[0, 1, 1], [0, 2, 3]]}),
            none.clone(),
            "mesh.triangles[0]: is degenerate: it names a vertex twice",
        ),
        (
            "no area",
            json!({"vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "triangles": [[0, 1, 2]]}),
            none.clone(),
            "are on one line",
        ),
        (
            "a repeated triangle",
            json!({"vertices": square(), "triangles": [[0, 1, 2], [0, 2, 3], [2, 0, 1]]}),
            none.clone(),
            "mesh.triangles[2]: repeats triangle 0",
        ),
        (
            "non-manifold edge",
            json!({"vertices": [[0, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0], [0, -1, 0]], "triangles": [[0, 1, 2], [1, 0, 3], [0, 1, 4]]}),
            none.clone(),
            "non-manifold",
        ),
        (
            "inconsistent winding",
            json!({"vertices": square(), "triangles": [[0, 1, 2], [0, 3, 2]]}),
            none.clone(),
            "winds the other way",
        ),
        (
            "unused vertex",
            json!({"vertices": [[0, 0, 0], [1, 0, 0], [1, 0, 1], [5, 5, 5]], "triangles": [[0, 2, 1]]}),
            none.clone(),
            "mesh.vertices[3]: is in no triangle",
        ),
        (
            "non-finite OBJ coordinate",
            json!({"obj": "v 0 0 0\nv 1 0 nan\nv 0 0 1\nf 1 3 2\n"}),
            none.clone(),
            "vertex 1 (line 2): coordinate 2 is NaN",
        ),
        (
            "unreadable OBJ",
            json!({"obj": "v 0 0 0\nv 1 0 0\nv 0 0 one\n"}),
            none.clone(),
            "mesh.obj: line 3: \"one\" is not a number",
        ),
        (
            "OBJ face beyond the vertices",
            json!({"obj": "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 9\n"}),
            none.clone(),
            "line 4: vertex 9 does not exist",
        ),
        (
            "huge coordinate",
            json!({"vertices": [[0, 0, 0], [1e300, 0, 0], [0, 0, 1]], "triangles": [[0, 2, 1]]}),
            none.clone(),
            "mesh.vertices[1]: coordinate 0 is 1e300",
        ),
        (
            "too many vertices",
            json!({"builtin": "disc", "radius": 100.0, "spacing": 0.01}),
            none.clone(),
            "mesh.spacing: makes about",
        ),
        (
            "bad builtin size",
            json!({"builtin": "annulus", "radius": 0.2, "inner_radius": 0.5}),
            none.clone(),
            "mesh.inner_radius: must be less than radius",
        ),
        (
            "a size the shape has not",
            json!({"builtin": "disc", "length": 2.0}),
            none.clone(),
            "mesh.length: is not a size",
        ),
        (
            "not base64",
            json!({"gltf": "%%%"}),
            none.clone(),
            "mesh.gltf: is not base64",
        ),
        (
            "not glTF",
            json!({"gltf": "aGVsbG8gd29ybGQ="}),
            none.clone(),
            "mesh.gltf: is not a readable glTF file",
        ),
        (
            "spring to itself",
            json!({"vertices": square(), "triangles": [[0, 2, 1], [0, 3, 2]], "springs": {"structural": [[0, 0]]}}),
            none.clone(),
            "mesh.springs.structural[0]: joins vertex 0 to itself",
        ),
        (
            "unknown pin group",
            json!({"builtin": "disc"}),
            json!({"groups": ["hem"]}),
            "pins.groups[0]: names no group of this mesh: \"hem\" (it has center, rim)",
        ),
        (
            "pin out of range",
            json!({"builtin": "disc"}),
            json!({"vertices": [100000]}),
            "pins.vertices[0]: vertex 100000 is out of range",
        ),
        (
            "grid preset on a mesh",
            json!({"builtin": "disc"}),
            json!({"preset": "top_edge"}),
            "pins.preset: names grid rows",
        ),
        (
            "empty pin box",
            json!({"builtin": "disc"}),
            json!({"inside_box": {"min": [5, 5, 5], "max": [6, 6, 6]}}),
            "pins.inside_box: holds no vertex",
        ),
        (
            "bad scale",
            json!({"builtin": "disc", "transform": {"scale": -1.0}}),
            none.clone(),
            "mesh.transform.scale: must be greater than 0",
        ),
        (
            "a vertex with too many springs",
            fan(200),
            none.clone(),
            "mesh.vertices[0]: has 200 springs, more than the 128 a vertex may have",
        ),
    ];
    assert!(cases.len() >= 15);
    for (what, mesh, pins, expected) in cases {
        let e = errors_of(mesh, pins);
        assert!(
            e.contains(expected),
            "{what}: expected {expected:?} in {e:?}"
        );
    }
    // The limit itself is allowed: 128 springs at the centre.
    assert_eq!(errors_of(fan(128), serde_json::json!({})), "valid");
    // Grid and mesh at once.
    let mut both = serde_json::to_value(ClothSpec::example()).expect("json");
    both["mesh"] = serde_json::json!({"builtin": "disc"});
    let e = telar::io::json::spec_and_params(&both.to_string()).expect_err("both");
    assert!(
        e.to_string().contains("grid: and mesh are both given"),
        "{e}"
    );
}

#[test]
fn pins_select_vertices_by_index_group_box_and_sphere() {
    let mut s = mesh_spec(builtin(Builtin::Rectangle, 0.25));
    s.pins = PinSpec {
        vertices: vec![24],
        groups: vec!["top".into()],
        inside_box: Some(telar::cloth::spec::PinBox {
            min: [-0.1, -0.1, 0.4],
            max: [0.1, 0.1, 0.6],
        }),
        inside_sphere: Some(telar::cloth::spec::PinSphere {
            center: [1.0, 0.0, 1.0],
            radius: 0.01,
        }),
        ..PinSpec::default()
    };
    let p = Params::from_spec(&s).expect("valid");
    // A 5 x 5 rectangle: row z = 0 (0..5), (0, 0.5) is vertex 10, the
    // corner (1, 1) is 24 (also in the sphere).
    assert_eq!(p.pins, vec![0, 1, 2, 3, 4, 10, 24]);
}

#[test]
fn an_areal_density_gives_each_vertex_its_share_and_the_pins_the_whole_weight() {
    // A 1 m x 0.6 m rectangle at 0.2 kg/m^2: 0.12 kg in all, whatever
    // the triangles; stood up and hung by its top edge.
    let mut m = builtin(Builtin::Rectangle, 0.1);
    m.size = Some([1.0, 0.6]);
    m.areal_density = Some(0.2);
    m.transform = Some(TransformSpec {
        translate: [0.0, 0.0, 0.0],
        rotate: [90.0, 0.0, 0.0],
        scale: 1.0,
    });
    let mut s = mesh_spec(m);
    s.pins.groups = vec!["top".into()];
    let p = Params::from_spec(&s).expect("valid");
    let masses = p.masses();
    let total: f64 = masses.iter().sum();
    assert!((total - 0.12).abs() < 1e-15, "total mass {total} kg");
    let (lo, hi) = masses
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &m| (l.min(m), h.max(m)));
    // A corner vertex has one or two triangles of its six: lighter.
    assert!(hi > 2.0 * lo, "masses from {lo} to {hi} kg");
    let eq = telar::cloth::equilibrium::solve(&p, &Default::default()).expect("solves");
    assert!(eq.converged);
    let mut sim = Simulation::new(p, 1);
    sim.state_mut().x.copy_from(&eq.x);
    let r = sim.observe().pin_reaction;
    eprintln!(
        "areal density: pin reaction {r:?} N, weight {} N",
        0.12 * 9.8
    );
    assert!(
        (r[1] - 0.12 * 9.8).abs() < 1e-9,
        "vertical reaction {} N",
        r[1]
    );
    // And the books balance while it swings (drag, no wind), at a step
    // well inside the lightest vertex's bound (omega dt about 0.05).
    let mut s2 = s.clone();
    s2.damping = 0.01;
    s2.springs.stiffness = 20.0;
    s2.integrator.dt = 5e-5;
    let mut sim = sim_of(&s2);
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for _ in 0..20 {
        sim.advance(200).expect("stable");
        let o = sim.observe();
        scale = scale.max(o.gravitational.abs()).max(o.mechanical.abs());
        worst = worst.max(o.energy_balance.abs());
    }
    eprintln!(
        "areal density: energy imbalance {:e} of {scale} J",
        worst / scale
    );
    assert!(worst / scale < 1e-6, "{:e}", worst / scale);
}

fn sim_of(s: &ClothSpec) -> Simulation {
    sim(s, 1)
}
