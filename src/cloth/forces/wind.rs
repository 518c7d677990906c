//! Viscous fluid (the report's wind): `F = k_f [n . (u - v)] n`.
//!
//! `n` is the unit normal of the surface at the particle: the normalised sum
//! of the unit normals of the triangles that touch it (docs/model.md section 2).
//! The force's sign does not depend on which way `n` points. A chain
//! (`nx = 1` or `ny = 1`) has no triangles and so feels no wind.
//! The wind does work `F . v` on the cloth; `observe` integrates it.

use nalgebra::Vector3;

use rayon::prelude::*;

use crate::cloth::mesh::Mesh;
use crate::cloth::state::{Field3, split_row_mut};

/// Unit normals of the two triangles of every grid cell, `(i, j)` to
/// `(i + 1, j + 1)`: `t1` of `(p00, p01, p11)`, `t2` of `(p00, p11, p10)`
/// (as `mesh` orders them), stored at the cell's lower corner `(i, j)`.
#[derive(Debug, Clone)]
pub struct CellNormals {
    t1: Field3,
    t2: Field3,
    /// Per triangle of the mesh's list (two per cell, row by row): torn
    /// away, so it adds nothing to the normals. Empty: none.
    pub dropped: Vec<bool>,
    /// A triangle mesh's triangles (None on a grid, whose cells are known).
    surface: Option<Vec<[u32; 3]>>,
}

impl CellNormals {
    pub fn new(nx: usize, ny: usize) -> Self {
        Self {
            t1: Field3::zeros(nx, ny),
            t2: Field3::zeros(nx, ny),
            dropped: Vec::new(),
            surface: None,
        }
    }

    /// For the cloth of `mesh`: its grid's cells, or a triangle mesh's list.
    pub fn of(mesh: &Mesh) -> Self {
        if mesh.is_surface() {
            Self {
                t1: Field3::zeros(0, 0),
                t2: Field3::zeros(0, 0),
                dropped: Vec::new(),
                surface: Some(mesh.triangles.clone()),
            }
        } else {
            Self::new(mesh.nx, mesh.ny)
        }
    }
}

/// A triangle mesh's vertex normals: each triangle's unit normal added to
/// its three vertices in the order of the list (dropped ones left out),
/// then each sum normalised (left zero where nothing touches).
fn surface_normals(x: &Field3, triangles: &[[u32; 3]], dropped: &[bool], normals: &mut Field3) {
    normals.fill_zero();
    let n = x.len();
    let [xs, ys, zs] = x.row(0);
    let at = |q: usize| [xs[q], ys[q], zs[q]];
    let out = normals.flat_mut();
    for (t, tri) in triangles.iter().enumerate() {
        if dropped.get(t).copied().unwrap_or(false) {
            continue;
        }
        let [a, b, c] = tri.map(|q| q as usize);
        let m = unit_normal(at(a), at(b), at(c));
        for q in [a, b, c] {
            out[q] += m[0];
            out[n + q] += m[1];
            out[2 * n + q] += m[2];
        }
    }
    for q in 0..n {
        let (nx, ny, nz) = (out[q], out[n + q], out[2 * n + q]);
        let l = (nx * nx + ny * ny + nz * nz).sqrt();
        if l > 0.0 {
            (out[q], out[n + q], out[2 * n + q]) = (nx / l, ny / l, nz / l);
        }
    }
}

/// `(b - a) x (c - a)` normalised (left as is when zero), exactly as
/// nalgebra's `cross`, `norm` and division compute it.
#[inline(always)]
fn unit_normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        [n[0] / len, n[1] / len, n[2] / len]
    } else {
        [0.0; 3]
    }
}

/// Per-particle unit normals of the current positions into `normals`: the
/// normalised sum of the unit normals of the (up to six) triangles that
/// touch each particle, added in the order of the mesh's triangle list.
/// Both passes go row by row in parallel; the result does not depend on
/// the split.
pub fn compute_normals(x: &Field3, cells: &mut CellNormals, normals: &mut Field3, min_rows: usize) {
    if let Some(triangles) = &cells.surface {
        surface_normals(x, triangles, &cells.dropped, normals);
        return;
    }
    let (nx, ny) = (x.nx(), x.ny());
    let len = x.row_len();
    let at = |row: [&[f64]; 3], i: usize| [row[0][i], row[1][i], row[2][i]];
    // Triangle normals, cell row by cell row.
    let dropped = &cells.dropped;
    let gone = |t: usize| dropped.get(t).copied().unwrap_or(false);
    cells
        .t1
        .flat_mut()
        .par_chunks_mut(len)
        .zip(cells.t2.flat_mut().par_chunks_mut(len))
        .with_min_len(min_rows)
        .enumerate()
        .for_each(|(j, (b1, b2))| {
            if j + 1 >= ny {
                return;
            }
            let (r0, r1) = (x.row(j), x.row(j + 1));
            let [ax, ay, az] = split_row_mut(b1, nx);
            let [bx, by, bz] = split_row_mut(b2, nx);
            for i in 0..nx.saturating_sub(1) {
                let (p00, p10, p01, p11) = (at(r0, i), at(r0, i + 1), at(r1, i), at(r1, i + 1));
                let t = 2 * (j * (nx - 1) + i);
                let n1 = if gone(t) {
                    [0.0; 3]
                } else {
                    unit_normal(p00, p01, p11)
                };
                let n2 = if gone(t + 1) {
                    [0.0; 3]
                } else {
                    unit_normal(p00, p11, p10)
                };
                (ax[i], ay[i], az[i]) = (n1[0], n1[1], n1[2]);
                (bx[i], by[i], bz[i]) = (n2[0], n2[1], n2[2]);
            }
        });
    let (t1, t2) = (&cells.t1, &cells.t2);
    normals
        .flat_mut()
        .par_chunks_mut(len)
        .with_min_len(min_rows)
        .enumerate()
        .for_each(|(j, block)| {
            let [ox, oy, oz] = split_row_mut(block, nx);
            for i in 0..nx {
                let mut n = [0.0f64; 3];
                let mut add = |m: [f64; 3]| {
                    n[0] += m[0];
                    n[1] += m[1];
                    n[2] += m[2];
                };
                // Cells in the mesh's order: (i-1, j-1), (i, j-1), (i-1, j), (i, j).
                let (left, right) = (i >= 1, i + 1 < nx);
                if j >= 1 {
                    let (c1, c2) = (t1.row(j - 1), t2.row(j - 1));
                    if left {
                        add(at(c1, i - 1)); // as p11
                        add(at(c2, i - 1)); // as p11
                    }
                    if right {
                        add(at(c1, i)); // as p01
                    }
                }
                if j + 1 < ny {
                    let (c1, c2) = (t1.row(j), t2.row(j));
                    if left {
                        add(at(c2, i - 1)); // as p10
                    }
                    if right {
                        add(at(c1, i)); // as p00
                        add(at(c2, i)); // as p00
                    }
                }
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if l > 0.0 {
                    n = [n[0] / l, n[1] / l, n[2] / l];
                }
                (ox[i], oy[i], oz[i]) = (n[0], n[1], n[2]);
            }
        });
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
