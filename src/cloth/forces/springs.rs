//! Springs: Hooke's law with an optional damper along the spring.
//!
//! For a spring from p to q with `d = x_q - x_p`, `l = |d|`, `u = d / l`:
//! `F_p = K (l - L0) u + kd ((v_q - v_p) . u) u`, and the opposite on q.
//!
//! The kernel evaluates each spring once, from its "forward" end (the
//! partner is later in the row or in a later row), row by row:
//! [`forward_row`] writes the forces of the springs that start in a row into
//! a small ring of row buffers, and [`gather_row`] adds to each particle its
//! forward springs' forces and subtracts those of the springs that end on it,
//! which started at most `halo` rows earlier. A worker that starts a block of
//! rows first recomputes the `halo` rows before it, so blocks are independent
//! and every particle's sum has the same terms in the same order however the
//! rows are split: results are bit-identical on any number of threads. The
//! two ends get exactly opposite forces (one value, negated), so momentum is
//! kept to rounding.

use crate::cloth::mesh::StencilTerm;
use crate::cloth::state::Field3;

/// The springs of the stencil seen from their forward end.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardStencil {
    /// Terms with `dj > 0`, or `dj == 0` and `di > 0`.
    pub terms: Vec<StencilTerm>,
    /// Largest `dj`: how many rows back a spring can start.
    pub halo: usize,
    nx: usize,
}

impl ForwardStencil {
    /// The forward half of a full stencil on rows of `nx` particles.
    pub fn new(stencil: &[StencilTerm], nx: usize) -> Self {
        let terms: Vec<StencilTerm> = stencil
            .iter()
            .filter(|t| t.dj > 0 || (t.dj == 0 && t.di > 0))
            .copied()
            .collect();
        let halo = terms.iter().map(|t| t.dj as usize).max().unwrap_or(0);
        Self { terms, halo, nx }
    }

    /// Ring slots a worker needs.
    pub fn slots(&self) -> usize {
        self.halo + 1
    }

    /// Values in one ring slot (one row's forward forces).
    pub fn slot_len(&self) -> usize {
        self.terms.len() * 3 * self.nx
    }

    /// Scratch length for one worker.
    pub fn scratch_len(&self) -> usize {
        self.slots() * self.slot_len()
    }
}

/// Column range `[i0, i1)` of particles whose partner at `di` is on the row.
#[inline]
fn columns(nx: usize, di: i64) -> (usize, usize) {
    let i0 = (-di).max(0) as usize;
    let i1 = (nx as i64 - di.max(0)).max(0) as usize;
    (i0.min(i1), i1)
}

/// Forces of the springs starting in row `r` into `slot` (zero where a
/// spring does not exist), also added to the row's forces `near` if given.
/// With `damper = Some((kd, v))` the spring dampers add. Only terms with
/// `dj >= min_dj` are computed (a halo row before a block needs only the
/// springs that reach into the block); the others are left as they were.
pub fn forward_row(
    r: usize,
    x: &Field3,
    damper: Option<(f64, &Field3)>,
    fs: &ForwardStencil,
    slot: &mut [f64],
    mut near: Option<[&mut [f64]; 3]>,
    min_dj: usize,
) {
    let (nx, ny) = (x.nx(), x.ny());
    let [xs, ys, zs] = x.row(r);
    for (t, out) in fs.terms.iter().zip(slot.chunks_exact_mut(3 * nx)) {
        if (t.dj as usize) < min_dj {
            continue;
        }
        let (ox, rest) = out.split_at_mut(nx);
        let (oy, oz) = rest.split_at_mut(nx);
        let rr = r + t.dj as usize;
        let (i0, i1) = columns(nx, t.di);
        if rr >= ny || i0 == i1 {
            ox.fill(0.0);
            oy.fill(0.0);
            oz.fill(0.0);
            continue;
        }
        for o in [&mut *ox, &mut *oy, &mut *oz] {
            o[..i0].fill(0.0);
            o[i1..].fill(0.0);
        }
        let n = i1 - i0;
        let q0 = (i0 as i64 + t.di) as usize;
        let [xq, yq, zq] = x.row(rr);
        let p = [&xs[i0..i1], &ys[i0..i1], &zs[i0..i1]];
        let q = [&xq[q0..q0 + n], &yq[q0..q0 + n], &zq[q0..q0 + n]];
        let out = [&mut ox[i0..i1], &mut oy[i0..i1], &mut oz[i0..i1]];
        let Some((kd, v)) = damper else {
            let near = near
                .as_mut()
                .map(|[fx, fy, fz]| [&mut fx[i0..i1], &mut fy[i0..i1], &mut fz[i0..i1]]);
            hooke(t.k, t.rest, p, q, out, near);
            continue;
        };
        hooke(t.k, t.rest, p, q, out, None);
        let [vxs, vys, vzs] = v.row(r);
        let [vxq, vyq, vzq] = v.row(rr);
        for m in 0..n {
            let (p, q) = (i0 + m, q0 + m);
            let dx = xq[q] - xs[p];
            let dy = yq[q] - ys[p];
            let dz = zq[q] - zs[p];
            let l2 = dx * dx + dy * dy + dz * dz;
            let rate = (vxq[q] - vxs[p]) * dx + (vyq[q] - vys[p]) * dy + (vzq[q] - vzs[p]) * dz;
            let s = kd * rate / l2;
            ox[p] += s * dx;
            oy[p] += s * dy;
            oz[p] += s * dz;
        }
        if let Some([fx, fy, fz]) = near.as_mut() {
            add(&mut fx[i0..i1], &ox[i0..i1]);
            add(&mut fy[i0..i1], &oy[i0..i1]);
            add(&mut fz[i0..i1], &oz[i0..i1]);
        }
    }
}

/// Hooke forces `K (l - L0) d / l` on the near ends of one contiguous run:
/// stored in `out`, and added to `near` when given.
///
/// Bound by the square root and the division. Compiled also for AVX-512
/// and chosen at run time where the CPU has it (twice the lanes of AVX2);
/// both are correctly rounded, so the bits do not depend on the choice.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn hooke(
    k: f64,
    rest: f64,
    p: [&[f64]; 3],
    q: [&[f64]; 3],
    out: [&mut [f64]; 3],
    near: Option<[&mut [f64]; 3]>,
) {
    let [ox, oy, oz] = out;
    let n = ox.len();
    let (px, py, pz) = (&p[0][..n], &p[1][..n], &p[2][..n]);
    let (qx, qy, qz) = (&q[0][..n], &q[1][..n], &q[2][..n]);
    let (oy, oz) = (&mut oy[..n], &mut oz[..n]);
    match near {
        Some([fx, fy, fz]) => {
            let (fx, fy, fz) = (&mut fx[..n], &mut fy[..n], &mut fz[..n]);
            for m in 0..n {
                let dx = qx[m] - px[m];
                let dy = qy[m] - py[m];
                let dz = qz[m] - pz[m];
                let l = (dx * dx + dy * dy + dz * dz).sqrt();
                let s = k * (l - rest) / l;
                let (gx, gy, gz) = (s * dx, s * dy, s * dz);
                ox[m] = gx;
                oy[m] = gy;
                oz[m] = gz;
                fx[m] += gx;
                fy[m] += gy;
                fz[m] += gz;
            }
        }
        None => {
            for m in 0..n {
                let dx = qx[m] - px[m];
                let dy = qy[m] - py[m];
                let dz = qz[m] - pz[m];
                let l = (dx * dx + dy * dy + dz * dz).sqrt();
                let s = k * (l - rest) / l;
                ox[m] = s * dx;
                oy[m] = s * dy;
                oz[m] = s * dz;
            }
        }
    }
}

/// Subtract from row `r`'s forces `f` the springs that end in it, which
/// started in row `r - dj` (`slot(r - dj)`, from [`forward_row`]). The
/// springs that start in row `r` were added by [`forward_row`] itself.
pub fn gather_row<'s>(
    r: usize,
    fs: &ForwardStencil,
    slot: impl Fn(usize) -> &'s [f64],
    f: [&mut [f64]; 3],
) {
    let nx = fs.nx;
    let [fx, fy, fz] = f;
    for (t, term) in fs.terms.iter().enumerate() {
        let dj = term.dj as usize;
        if dj > r {
            continue;
        }
        let src = slot(r - dj);
        // Particle i is the far end of the spring that starts at i - di.
        let (i0, i1) = columns(nx, -term.di);
        if i0 == i1 {
            continue;
        }
        let s0 = (i0 as i64 - term.di) as usize;
        let n = i1 - i0;
        let base = 3 * t * nx;
        for (c, fc) in [&mut *fx, &mut *fy, &mut *fz].into_iter().enumerate() {
            let from = &src[base + c * nx + s0..base + c * nx + s0 + n];
            sub(&mut fc[i0..i1], from);
        }
    }
}

#[inline]
fn add(f: &mut [f64], g: &[f64]) {
    for (a, b) in f.iter_mut().zip(g) {
        *a += b;
    }
}

#[inline]
fn sub(f: &mut [f64], g: &[f64]) {
    for (a, b) in f.iter_mut().zip(g) {
        *a -= b;
    }
}
