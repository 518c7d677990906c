//! Viscous fluid (the report's wind): `F = k_f [n . (u - v)] n`.
//!
//! `n` is the unit normal of the surface at the particle: the normalised sum
//! of the unit normals of the triangles that touch it (model.md section 2).
//! The force's sign does not depend on which way `n` points. A chain
//! (`nx = 1` or `ny = 1`) has no triangles and so feels no wind.
//! The wind does work `F . v` on the cloth; `observe` integrates it.

use nalgebra::Vector3;

use crate::cloth::state::{Field3, split_row_mut};

/// Per-particle unit normals of the current positions into `normals`.
pub fn compute_normals(x: &Field3, triangles: &[[u32; 3]], normals: &mut Field3) {
    normals.fill_zero();
    for t in triangles {
        let [a, b, c] = t.map(|p| p as usize);
        let (xa, xb, xc) = (x.get(a), x.get(b), x.get(c));
        let n = (xb - xa).cross(&(xc - xa));
        let len = n.norm();
        if len > 0.0 {
            let n = n / len;
            for p in [a, b, c] {
                normals.set(p, normals.get(p) + n);
            }
        }
    }
    let nx = normals.nx();
    for block in normals.flat_mut().chunks_mut(3 * nx) {
        let [nxs, nys, nzs] = split_row_mut(block, nx);
        for ((a, b), c) in nxs.iter_mut().zip(nys.iter_mut()).zip(nzs.iter_mut()) {
            let len = (*a * *a + *b * *b + *c * *c).sqrt();
            if len > 0.0 {
                *a /= len;
                *b /= len;
                *c /= len;
            }
        }
    }
}

/// Add the viscous fluid force on one row.
pub fn add_row(
    viscosity: f64,
    u: Vector3<f64>,
    n: [&[f64]; 3],
    v: [&[f64]; 3],
    f: [&mut [f64]; 3],
) {
    let [fx, fy, fz] = f;
    for m in 0..fx.len() {
        let un = n[0][m] * (u.x - v[0][m]) + n[1][m] * (u.y - v[1][m]) + n[2][m] * (u.z - v[2][m]);
        let s = viscosity * un;
        fx[m] += s * n[0][m];
        fy[m] += s * n[1][m];
        fz[m] += s * n[2][m];
    }
}

/// The wind force on particle `p` (for observables).
pub fn force_at(viscosity: f64, u: Vector3<f64>, n: Vector3<f64>, v: Vector3<f64>) -> Vector3<f64> {
    n * (viscosity * n.dot(&(u - v)))
}
