//! The stepping kernel (each spring once, row rings, parallel blocks) gives
//! the same forces as a plain loop over the flat spring list.

use crate::common;

use common::{Lcg, blank};
use nalgebra::Vector3;
use telar::cloth::Params;
use telar::cloth::forces::ForceModel;
use telar::cloth::mesh::Mesh;
use telar::cloth::par::Split;
use telar::cloth::spec::{Orientation, PinPreset};
use telar::cloth::state::Field3;

/// Forces from first principles: docs/model.md section 2, summed per particle.
fn reference_accelerations(p: &Params, mesh: &Mesh, x: &Field3, v: &Field3) -> Vec<Vector3<f64>> {
    let n = mesh.particles();
    let mut f: Vec<Vector3<f64>> = (0..n)
        .map(|q| p.gravity * p.mass - v.get(q) * p.damping)
        .collect();
    let sp = &mesh.springs;
    for s in 0..sp.len() {
        let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
        let d = x.get(b) - x.get(a);
        let u = d / d.norm();
        let force = u * (sp.k[s] * (d.norm() - sp.rest[s]))
            + u * (p.damper * (v.get(b) - v.get(a)).dot(&u));
        f[a] += force;
        f[b] -= force;
    }
    let mut normal = vec![Vector3::zeros(); n];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|q| q as usize);
        let tn = (x.get(b) - x.get(a))
            .cross(&(x.get(c) - x.get(a)))
            .normalize();
        for q in [a, b, c] {
            normal[q] += tn;
        }
    }
    for q in 0..n {
        // A chain has no triangles, so no normal and no wind.
        if normal[q].norm() > 0.0 {
            let nq = normal[q].normalize();
            f[q] += nq * (p.viscosity * nq.dot(&(p.wind_velocity - v.get(q))));
        }
        if mesh.pinned[q] {
            f[q] = Vector3::zeros();
        }
    }
    f.into_iter().map(|fq| fq / p.mass).collect()
}

fn check(nx: u32, ny: u32, topology: u32, threads: usize) {
    let mut s = blank(nx, ny, Orientation::Vertical);
    s.springs.topology = topology;
    s.springs.stiffness = 1000.0;
    s.springs.shear = Some(700.0);
    s.springs.bend = Some(300.0);
    s.springs.damper = 0.7;
    s.gravity = [0.1, -9.8, 0.2];
    s.damping = 0.3;
    s.wind.viscosity = 1.5;
    s.wind.velocity = [1.0, 0.5, 2.0];
    s.pins.preset = PinPreset::TopCorners;
    let p = Params::from_spec(&s).expect("valid");
    let mesh = Mesh::new(&p);
    let mut rng = Lcg(42);
    let mut x = mesh.x0.clone();
    let mut v = Field3::zeros(mesh.nx, mesh.ny);
    for q in 0..mesh.particles() {
        x.set(
            q,
            x.get(q) + Vector3::new(rng.next(), rng.next(), rng.next()) * 0.02,
        );
        v.set(q, Vector3::new(rng.next(), rng.next(), rng.next()));
    }
    let split = Split::new(mesh.nx, mesh.ny, threads);
    let mut forces = ForceModel::new(&p, &mesh, split);
    let mut a = Field3::zeros(mesh.nx, mesh.ny);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| forces.accelerations(&x, &v, &mut a));
    let expected = reference_accelerations(&p, &mesh, &x, &v);
    for (q, e) in expected.iter().enumerate() {
        let got = a.get(q);
        assert!(
            (got - e).norm() <= 1e-10 * (1.0 + e.norm()),
            "{nx}x{ny} topology {topology}, particle {q}: kernel {got:?}, reference {e:?}"
        );
    }
}

#[test]
fn the_kernel_matches_the_flat_spring_reference_on_small_and_odd_grids() {
    for topology in [4, 8, 12] {
        for (nx, ny) in [(2, 2), (3, 7), (7, 3), (1, 9), (9, 1), (5, 5)] {
            check(nx, ny, topology, 1);
        }
    }
}

#[test]
fn the_kernel_matches_the_reference_when_split_into_parallel_blocks() {
    for topology in [4, 8, 12] {
        check(70, 65, topology, 2);
        check(64, 97, topology, 3);
    }
}
