//! Springs: Hooke's law with an optional damper along the spring.
//!
//! For a spring from p to q with `d = x_q - x_p`, `l = |d|`, `u = d / l`:
//! `F_p = K (l - L0) u + kd ((v_q - v_p) . u) u`, and the opposite on q.
//!
//! The kernel is a gather: each particle sums the springs it belongs to,
//! offset by offset in the fixed order of `mesh::NEIGHBOUR_OFFSETS`, so every
//! spring is evaluated from both ends. `F_q` is computed from `-d`, which
//! rounds exactly like `d`, so the two ends get exactly opposite forces and
//! momentum is kept to rounding. Rows are independent: the result does not
//! depend on how rows are split among threads.

use crate::cloth::mesh::StencilTerm;
use crate::cloth::state::Field3;

/// The column range `[i0, i1)` of particles with a partner at `di`.
#[inline]
fn columns(nx: usize, di: i64) -> (usize, usize) {
    let i0 = (-di).max(0) as usize;
    let i1 = (nx as i64 - di.max(0)).max(0) as usize;
    (i0, i1.max(i0))
}

/// Row of the partner at `dj`, if it is on the grid.
#[inline]
fn partner_row(j: usize, dj: i64, ny: usize) -> Option<usize> {
    let jj = j as i64 + dj;
    (jj >= 0 && (jj as usize) < ny).then_some(jj as usize)
}

/// Add the Hooke forces on row `j` to `f`.
pub fn add_hooke_row(j: usize, x: &Field3, terms: &[StencilTerm], f: [&mut [f64]; 3]) {
    let (nx, ny) = (x.nx(), x.ny());
    let [fx, fy, fz] = f;
    let [xs, ys, zs] = x.row(j);
    for t in terms {
        let Some(jj) = partner_row(j, t.dj, ny) else {
            continue;
        };
        let (i0, i1) = columns(nx, t.di);
        let n = i1 - i0;
        if n == 0 {
            continue;
        }
        let o0 = (i0 as i64 + t.di) as usize;
        let [xo, yo, zo] = x.row(jj);
        let (xo, yo, zo) = (&xo[o0..o0 + n], &yo[o0..o0 + n], &zo[o0..o0 + n]);
        let (xp, yp, zp) = (&xs[i0..i1], &ys[i0..i1], &zs[i0..i1]);
        let (fx, fy, fz) = (&mut fx[i0..i1], &mut fy[i0..i1], &mut fz[i0..i1]);
        let (k, rest) = (t.k, t.rest);
        for m in 0..n {
            let dx = xo[m] - xp[m];
            let dy = yo[m] - yp[m];
            let dz = zo[m] - zp[m];
            let l = (dx * dx + dy * dy + dz * dz).sqrt();
            let s = k * (l - rest) / l;
            fx[m] += s * dx;
            fy[m] += s * dy;
            fz[m] += s * dz;
        }
    }
}

/// Add the spring-damper forces `kd ((v_q - v_p) . u) u` on row `j` to `f`.
pub fn add_damper_row(
    j: usize,
    x: &Field3,
    v: &Field3,
    terms: &[StencilTerm],
    kd: f64,
    f: [&mut [f64]; 3],
) {
    let (nx, ny) = (x.nx(), x.ny());
    let [fx, fy, fz] = f;
    let [xs, ys, zs] = x.row(j);
    let [vxs, vys, vzs] = v.row(j);
    for t in terms {
        let Some(jj) = partner_row(j, t.dj, ny) else {
            continue;
        };
        let (i0, i1) = columns(nx, t.di);
        let n = i1 - i0;
        if n == 0 {
            continue;
        }
        let o0 = (i0 as i64 + t.di) as usize;
        let [xo, yo, zo] = x.row(jj);
        let [vxo, vyo, vzo] = v.row(jj);
        for m in 0..n {
            let (p, q) = (i0 + m, o0 + m);
            let dx = xo[q] - xs[p];
            let dy = yo[q] - ys[p];
            let dz = zo[q] - zs[p];
            let l2 = dx * dx + dy * dy + dz * dz;
            let dv = (vxo[q] - vxs[p]) * dx + (vyo[q] - vys[p]) * dy + (vzo[q] - vzs[p]) * dz;
            let s = kd * dv / l2;
            fx[p] += s * dx;
            fy[p] += s * dy;
            fz[p] += s * dz;
        }
    }
}
