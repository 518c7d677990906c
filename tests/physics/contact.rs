//! Contact: obstacles keep the cloth out, friction holds it, and
//! self-collision keeps a folding cloth from passing through itself.
//!
//! Small grids and short runs; every recorded step is checked.

use crate::common;

use nalgebra::Vector3;
use telar::cloth::spec::{
    ClothSpec, Method, ObstacleSpec, Orientation, SelfCollisionSpec, ShapeKind,
};
use telar::cloth::{Observables, Simulation};

/// A light, fairly stiff cloth under gravity, free, with `method`.
fn cloth(nx: u32, orientation: Orientation, method: Method) -> ClothSpec {
    let mut s = common::blank(nx, nx, orientation);
    s.grid.spacing = 0.05;
    s.particle_mass = 0.01;
    s.springs.stiffness = 500.0;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.01;
    let dt = if method.is_implicit() { 5e-3 } else { 5e-4 };
    common::with_method(s, method, dt)
}

fn sphere(center: [f64; 3], radius: f64, thickness: f64, friction: f64) -> ObstacleSpec {
    ObstacleSpec {
        shape: ShapeKind::Sphere,
        point: None,
        normal: None,
        center: Some(center),
        radius: Some(radius),
        min: None,
        max: None,
        a: None,
        b: None,
        thickness,
        friction,
        velocity: [0.0; 3],
    }
}

fn plane(point: [f64; 3], normal: [f64; 3], thickness: f64, friction: f64) -> ObstacleSpec {
    ObstacleSpec {
        shape: ShapeKind::Plane,
        point: Some(point),
        normal: Some(normal),
        center: None,
        radius: None,
        ..sphere([0.0; 3], 1.0, thickness, friction)
    }
}

/// Step `sim` for `duration` s, calling `check` at every recorded step.
fn run(sim: &mut Simulation, duration: f64, mut check: impl FnMut(&Simulation, &Observables)) {
    let every = sim.params().record_every;
    let frames = (duration / (sim.params().dt * every as f64)).round() as u64;
    for _ in 0..frames {
        sim.advance(every).expect("no divergence");
        let o = sim.observe();
        check(sim, &o);
    }
}

/// Tolerance of the sphere check: the projection puts a particle exactly
/// at radius + thickness, up to rounding.
const SPHERE_TOLERANCE: f64 = 1e-9;

#[test]
fn a_cloth_dropped_on_a_sphere_never_enters_it_with_any_integrator() {
    let (c, r, th) = ([0.2, -0.25, 0.2], 0.2, 0.01);
    for method in Method::ALL {
        let mut spec = cloth(9, Orientation::Horizontal, method);
        spec.obstacles = vec![sphere(c, r, th, 0.3)];
        let mut sim = common::sim(&spec, 1);
        let centre = Vector3::from(c);
        let (mut closest, mut touched) = (f64::INFINITY, 0u32);
        run(&mut sim, 0.6, |sim, o| {
            touched = touched.max(o.contacts);
            for x in sim.state().x.iter() {
                closest = closest.min((x - centre).norm());
            }
        });
        let name = method.name();
        assert!(touched > 0, "{name}: the cloth reached the sphere");
        assert!(
            closest >= r + th - SPHERE_TOLERANCE,
            "{name}: closest particle {closest} m from the centre, radius + thickness {}",
            r + th
        );
        // It rests on the sphere rather than having slid off or passed it.
        let top = sim.state().x.get(40);
        assert!(
            (top - centre).norm() < r + th + 0.02,
            "{name}: the middle particle stays on the sphere, at {top:?}"
        );
        assert!(
            sim.observe().dissipated_contact > 0.0,
            "{name}: contact took energy"
        );
    }
}

/// The cloth lies on a plane tilted by `angle` (rad) about z, downhill
/// towards -x, and slides for `duration` s: the mean distance travelled
/// down the slope, m.
fn slide(friction: f64, angle: f64, duration: f64) -> f64 {
    let mut spec = cloth(6, Orientation::Horizontal, Method::Beeman);
    spec.damping = 0.0;
    let th = 0.005;
    let n = [-angle.sin(), angle.cos(), 0.0];
    spec.obstacles = vec![plane([0.0; 3], n, th, friction)];
    let mut sim = common::sim(&spec, 1);
    // Lay the flat cloth on the plane (a rotation keeps every spring at rest).
    let (c, s) = (angle.cos(), angle.sin());
    let lift = Vector3::from(n) * th;
    let start: Vec<Vector3<f64>> = sim
        .state()
        .x
        .iter()
        .map(|p| Vector3::new(p.x * c, p.x * s, p.z) + lift)
        .collect();
    {
        let x = &mut sim.state_mut().x;
        for (p, &q) in start.iter().enumerate() {
            x.set(p, q);
        }
    }
    run(&mut sim, duration, |_, _| {});
    let downhill = Vector3::new(-c, -s, 0.0);
    let moved: f64 = sim
        .state()
        .x
        .iter()
        .zip(&start)
        .map(|(x, x0)| (x - x0).dot(&downhill))
        .sum();
    moved / start.len() as f64
}

#[test]
fn more_friction_less_sliding_on_a_tilted_plane() {
    // tan(angle) = 0.5: mu = 0.8 holds the cloth, smaller mu lets it slide
    // with acceleration g (sin - mu cos).
    let angle = 0.5f64.atan();
    let t = 0.4;
    let mus = [0.0, 0.2, 0.4, 0.8];
    let slid: Vec<f64> = mus.iter().map(|&mu| slide(mu, angle, t)).collect();
    eprintln!("mu {mus:?}: slid {slid:?} m in {t} s");
    for w in slid.windows(2) {
        assert!(w[1] < w[0], "more friction, less sliding: {slid:?}");
    }
    // Held, up to the creep of the step's own tangential drift, O(dt).
    assert!(
        slid[3].abs() < 0.01 * slid[0],
        "mu = 0.8 > tan(angle) holds: {slid:?}"
    );
    for (&mu, &d) in mus.iter().zip(&slid).take(3) {
        let expected = 0.5 * 9.8 * (angle.sin() - mu * angle.cos()) * t * t;
        assert!(
            (d - expected).abs() < 0.1 * expected,
            "mu = {mu}: slid {d} m, Coulomb's block {expected} m"
        );
    }
}

/// Smallest distance between particles no spring joins (brute force), m.
fn closest_unjoined(sim: &Simulation) -> f64 {
    let mesh = sim.mesh();
    let nx = mesh.nx as i64;
    let joined = |p: usize, q: usize| {
        let (di, dj) = (
            (q as i64 % nx) - (p as i64 % nx),
            (q as i64 / nx) - (p as i64 / nx),
        );
        mesh.stencil.iter().any(|t| t.di == di && t.dj == dj)
    };
    let x = &sim.state().x;
    let mut closest = f64::INFINITY;
    for p in 0..mesh.particles() {
        for q in p + 1..mesh.particles() {
            if !joined(p, q) {
                closest = closest.min((x.get(q) - x.get(p)).norm());
            }
        }
    }
    closest
}

/// A vertical cloth, leaning, released with its lower edge 8 cm above the
/// floor: it lands on that edge, buckles and folds over itself. The closest unjoined pair over the run, and the most
/// pairs in contact at once.
fn fold(self_collision: Option<SelfCollisionSpec>, method: Method) -> (f64, u32) {
    let mut spec = cloth(10, Orientation::Vertical, method);
    spec.obstacles = vec![plane([0.0, -0.5, 0.0], [0.0, 1.0, 0.0], 0.005, 0.5)];
    spec.self_collision = self_collision;
    let mut sim = common::sim(&spec, 1);
    // Lean it by 0.3 rad about x so that it falls over as it lands.
    let lean = 0.3f64;
    let tilted: Vec<Vector3<f64>> = sim
        .state()
        .x
        .iter()
        .map(|p| Vector3::new(p.x, p.y * lean.cos() + 0.02, -p.y * lean.sin()))
        .collect();
    {
        let x = &mut sim.state_mut().x;
        for (p, &q) in tilted.iter().enumerate() {
            x.set(p, q);
        }
    }
    let (mut closest, mut pairs) = (f64::INFINITY, 0);
    run(&mut sim, 1.2, |sim, o| {
        closest = closest.min(closest_unjoined(sim));
        pairs = pairs.max(o.self_pairs);
    });
    (closest, pairs)
}

#[test]
fn a_cloth_folding_onto_the_floor_keeps_unjoined_particles_half_a_thickness_apart() {
    let h = 0.02;
    for method in [Method::Beeman, Method::ImplicitEuler] {
        let on = SelfCollisionSpec {
            thickness: h,
            stiffness: if method.is_implicit() { 150.0 } else { 500.0 },
        };
        let (closest, pairs) = fold(Some(on), method);
        let name = method.name();
        eprintln!("{name}: closest unjoined pair {closest} m, up to {pairs} pairs in contact");
        assert!(pairs > 0, "{name}: the cloth folded onto itself");
        assert!(
            closest >= 0.5 * h,
            "{name}: closest unjoined pair {closest} m, half the thickness {}",
            0.5 * h
        );
    }
    // Without self-collision the same fall brings layers closer than that.
    let (closest, _) = fold(None, Method::Beeman);
    assert!(
        closest < 0.5 * h,
        "without self-collision the layers meet: {closest} m"
    );
}

#[test]
fn self_collision_repulsion_is_counted_as_mechanical_energy() {
    // No damping, no obstacles: two layers pass close; the books balance.
    let mut spec = cloth(10, Orientation::Vertical, Method::VelocityVerlet);
    spec.damping = 0.0;
    spec.integrator.dt = 1e-4;
    spec.run.record_interval = 1e-3;
    spec.gravity = [0.0, 0.0, 0.0];
    spec.self_collision = Some(SelfCollisionSpec {
        thickness: 0.04,
        stiffness: 200.0,
    });
    let mut sim = common::sim(&spec, 1);
    // Fold the bottom half up in front of the top half, 3 cm away, and send
    // it towards it.
    {
        let st = sim.state_mut();
        for p in 0..100 {
            let x = st.x.get(p);
            if p / 10 >= 5 {
                let below = -x.y - 0.25;
                st.x.set(p, Vector3::new(x.x, -0.25 + below, 0.03));
                st.v.set(p, Vector3::new(0.0, 0.0, -0.5));
            }
        }
    }
    let start = sim.observe();
    let (mut seen, mut worst) = (0.0f64, 0.0f64);
    run(&mut sim, 0.1, |_, o| {
        seen = seen.max(o.repulsion);
        worst = worst.max((o.energy_balance - start.energy_balance).abs());
    });
    assert!(seen > 0.0, "the layers came within the thickness");
    let scale = start.mechanical.abs().max(start.kinetic);
    assert!(
        worst < 0.05 * scale,
        "energy balance drifts by {worst} J of {scale} J"
    );
}

/// A cloth dropped off-centre onto a sphere with friction `mu`: how far its
/// centre of mass moved sideways (in x and z) in `duration` s, m.
fn sideways_on_sphere(mu: f64, duration: f64) -> f64 {
    let mut spec = cloth(9, Orientation::Horizontal, Method::Beeman);
    // The cloth spans 0 to 0.4 m; the sphere's top is under x = 0.28.
    let (c, r) = ([0.28, -0.25, 0.2], 0.2);
    spec.obstacles = vec![sphere(c, r, 0.01, mu)];
    let mut sim = common::sim(&spec, 1);
    let centre_of_mass = |sim: &Simulation| {
        let xs = &sim.state().x;
        xs.iter().sum::<Vector3<f64>>() / xs.iter().count() as f64
    };
    let start = centre_of_mass(&sim);
    let mut touched = 0;
    run(&mut sim, duration, |_, o| touched = touched.max(o.contacts));
    assert!(touched > 0, "mu {mu}: the cloth reached the sphere");
    let moved = centre_of_mass(&sim) - start;
    moved.x.hypot(moved.z)
}

#[test]
fn on_a_sphere_more_friction_less_sliding() {
    let slid: Vec<f64> = [0.0, 0.3, 1.0]
        .iter()
        .map(|&mu| sideways_on_sphere(mu, 0.6))
        .collect();
    eprintln!("sideways on the sphere, mu 0 / 0.3 / 1.0: {slid:?} m");
    assert!(
        slid[0] > slid[1] && slid[1] > slid[2],
        "more friction, less sliding: {slid:?}"
    );
    assert!(
        slid[0] > 2.0 * slid[2],
        "friction makes a clear difference: {slid:?}"
    );
}
