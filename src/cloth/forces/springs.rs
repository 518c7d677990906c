//! Springs: Hooke's law with an optional damper along the spring.
//!
//! For a spring from p to q with `d = x_q - x_p`, `l = |d|`, `u = d / l`:
//! `F_p = K (l - L0) u + kd ((v_q - v_p) . u) u`, and the opposite on q.
//!
//! The kernel evaluates each spring once, from its "forward" end (the
//! partner is later in the row or in a later row), row by row, and adds the
//! force to the near end's accumulator and subtracts it from the far end's
//! in the same loop. Accumulators live in a ring of `halo + 1` rows (a
//! spring reaches at most `halo` rows ahead), small enough to stay in the
//! L1 cache; row `r`'s is complete once row `r` itself has been done.
//! A worker that starts a block of rows first runs the `halo` rows before
//! it, for the far ends only, so blocks are independent and every
//! particle's sum has the same terms in the same order however the rows are
//! split: results are bit-identical on any number of threads. The two ends
//! get exactly opposite forces (one value, added and subtracted), so
//! momentum is kept to rounding.

use crate::cloth::mesh::StencilTerm;
use crate::cloth::state::Field3;

/// The springs of the stencil seen from their forward end, and the layout
/// of a worker's accumulator ring.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardStencil {
    /// Terms with `dj > 0`, or `dj == 0` and `di > 0`.
    pub terms: Vec<StencilTerm>,
    /// Largest `dj`: how many rows ahead a spring reaches.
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

    /// Accumulator rows in the ring.
    fn slots(&self) -> usize {
        self.halo + 1
    }

    /// Scratch length for one worker: the ring, then one row of spring
    /// forces for the springs that are handled in two passes.
    pub fn scratch_len(&self) -> usize {
        (self.slots() + 1) * 3 * self.nx
    }

    fn slot(&self, row: usize) -> usize {
        (row % self.slots()) * 3 * self.nx
    }
}

/// Column range `[i0, i1)` of particles whose partner at `di` is on the row.
#[inline]
fn columns(nx: usize, di: i64) -> (usize, usize) {
    let i0 = (-di).max(0) as usize;
    let i1 = (nx as i64 - di.max(0)).max(0) as usize;
    (i0.min(i1), i1)
}

/// Split `[x, y, z]` rows of length `nx` out of a block.
fn three(block: &mut [f64], nx: usize) -> [&mut [f64]; 3] {
    let (x, rest) = block.split_at_mut(nx);
    let (y, z) = rest.split_at_mut(nx);
    [x, y, z]
}

/// Clear the accumulator of `row` before anything is added to it.
pub fn open_row(fs: &ForwardStencil, row: usize, scratch: &mut [f64]) {
    let at = fs.slot(row);
    scratch[at..at + 3 * fs.nx].fill(0.0);
}

/// Start a block at `j0`: clear the ring and add the far-end forces of the
/// springs that start in the `halo` rows before the block and end in it.
pub fn begin_block(
    j0: usize,
    x: &Field3,
    damper: Option<(f64, &Field3)>,
    fs: &ForwardStencil,
    scratch: &mut [f64],
) {
    let ring = fs.slots() * 3 * fs.nx;
    scratch[..ring].fill(0.0);
    for r in j0.saturating_sub(fs.halo)..j0 {
        row_springs(r, x, damper, fs, scratch, false, j0 - r);
    }
}

/// The accumulated spring force of `row` (complete after [`row_springs`]
/// of that row).
pub fn accumulated<'s>(fs: &ForwardStencil, row: usize, scratch: &'s [f64]) -> [&'s [f64]; 3] {
    let at = fs.slot(row);
    let b = &scratch[at..at + 3 * fs.nx];
    let (x, rest) = b.split_at(fs.nx);
    let (y, z) = rest.split_at(fs.nx);
    [x, y, z]
}

/// The accumulator of `row` (in the ring), to add to or take from.
pub fn accumulator_mut<'s>(
    fs: &ForwardStencil,
    row: usize,
    scratch: &'s mut [f64],
) -> [&'s mut [f64]; 3] {
    let at = fs.slot(row);
    three(&mut scratch[at..at + 3 * fs.nx], fs.nx)
}

/// Every spring that starts in row `r` with `dj >= min_dj`: its force added
/// to the near end's accumulator (if `near`) and subtracted from the far
/// end's. Rows go in order; `open_row(r + halo)` must come first.
pub fn row_springs(
    r: usize,
    x: &Field3,
    damper: Option<(f64, &Field3)>,
    fs: &ForwardStencil,
    scratch: &mut [f64],
    near: bool,
    min_dj: usize,
) {
    let (nx, ny) = (x.nx(), x.ny());
    let row_len = 3 * nx;
    let ring = fs.slots() * row_len;
    let [xs, ys, zs] = x.row(r);
    for t in &fs.terms {
        let dj = t.dj as usize;
        let rr = r + dj;
        let (i0, i1) = columns(nx, t.di);
        if dj < min_dj || rr >= ny || i0 == i1 {
            continue;
        }
        let n = i1 - i0;
        let q0 = (i0 as i64 + t.di) as usize;
        let [xq, yq, zq] = x.row(rr);
        let p = [&xs[i0..i1], &ys[i0..i1], &zs[i0..i1]];
        let q = [&xq[q0..q0 + n], &yq[q0..q0 + n], &zq[q0..q0 + n]];
        let (acc, tmp) = scratch.split_at_mut(ring);
        let (a_near, a_far) = (fs.slot(r), fs.slot(rr));
        if dj > 0 && damper.is_none() {
            // Near and far accumulators are different rows: one loop.
            let (lo, hi) = acc.split_at_mut(a_near.max(a_far));
            let (near_block, far_block) = if a_near < a_far {
                (&mut lo[a_near..a_near + row_len], &mut hi[..row_len])
            } else {
                (&mut hi[..row_len], &mut lo[a_far..a_far + row_len])
            };
            let [nxr, nyr, nzr] = three(near_block, nx);
            let [fxr, fyr, fzr] = three(far_block, nx);
            let far = [
                &mut fxr[q0..q0 + n],
                &mut fyr[q0..q0 + n],
                &mut fzr[q0..q0 + n],
            ];
            if near {
                let near = [&mut nxr[i0..i1], &mut nyr[i0..i1], &mut nzr[i0..i1]];
                hooke_both(t.k, t.rest, p, q, near, far);
            } else {
                hooke_far(t.k, t.rest, p, q, far);
            }
            continue;
        }
        // Same-row springs, or dampers: the forces into `tmp`, then both ends.
        let [tx, ty, tz] = three(&mut tmp[..row_len], nx);
        hooke_into(
            t.k,
            t.rest,
            p,
            q,
            [&mut tx[..n], &mut ty[..n], &mut tz[..n]],
        );
        if let Some((kd, v)) = damper {
            let [vxs, vys, vzs] = v.row(r);
            let [vxq, vyq, vzq] = v.row(rr);
            for m in 0..n {
                let (ip, iq) = (i0 + m, q0 + m);
                let dx = xq[iq] - xs[ip];
                let dy = yq[iq] - ys[ip];
                let dz = zq[iq] - zs[ip];
                let l2 = dx * dx + dy * dy + dz * dz;
                let rate =
                    (vxq[iq] - vxs[ip]) * dx + (vyq[iq] - vys[ip]) * dy + (vzq[iq] - vzs[ip]) * dz;
                let s = kd * rate / l2;
                tx[m] += s * dx;
                ty[m] += s * dy;
                tz[m] += s * dz;
            }
        }
        let (tx, ty, tz) = (&tx[..n], &ty[..n], &tz[..n]);
        if near {
            let [ax, ay, az] = three(&mut acc[a_near..a_near + row_len], nx);
            add(&mut ax[i0..i1], tx);
            add(&mut ay[i0..i1], ty);
            add(&mut az[i0..i1], tz);
        }
        let [ax, ay, az] = three(&mut acc[a_far..a_far + row_len], nx);
        sub(&mut ax[q0..q0 + n], tx);
        sub(&mut ay[q0..q0 + n], ty);
        sub(&mut az[q0..q0 + n], tz);
    }
}

/// `K (l - L0) / l`, the factor of `d` in a spring's force on its near end.
#[inline(always)]
fn factor(k: f64, rest: f64, dx: f64, dy: f64, dz: f64) -> f64 {
    let l = (dx * dx + dy * dy + dz * dz).sqrt();
    k * (l - rest) / l
}

// The three loops below are bound by the square root and the division.
// They are compiled also for AVX-512 and chosen at run time where the CPU
// has it (twice the lanes of AVX2); both are correctly rounded, so the bits
// do not depend on the choice.

/// Spring forces of one contiguous run: `+` on the near ends, `-` on the far.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn hooke_both(
    k: f64,
    rest: f64,
    p: [&[f64]; 3],
    q: [&[f64]; 3],
    near: [&mut [f64]; 3],
    far: [&mut [f64]; 3],
) {
    let [nx_, ny_, nz_] = near;
    let [fx, fy, fz] = far;
    let n = nx_.len();
    let (px, py, pz) = (&p[0][..n], &p[1][..n], &p[2][..n]);
    let (qx, qy, qz) = (&q[0][..n], &q[1][..n], &q[2][..n]);
    let (ny_, nz_) = (&mut ny_[..n], &mut nz_[..n]);
    let (fx, fy, fz) = (&mut fx[..n], &mut fy[..n], &mut fz[..n]);
    for m in 0..n {
        let dx = qx[m] - px[m];
        let dy = qy[m] - py[m];
        let dz = qz[m] - pz[m];
        let s = factor(k, rest, dx, dy, dz);
        let (gx, gy, gz) = (s * dx, s * dy, s * dz);
        nx_[m] += gx;
        ny_[m] += gy;
        nz_[m] += gz;
        fx[m] -= gx;
        fy[m] -= gy;
        fz[m] -= gz;
    }
}

/// Spring forces of one contiguous run, far ends only (halo rows).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn hooke_far(k: f64, rest: f64, p: [&[f64]; 3], q: [&[f64]; 3], far: [&mut [f64]; 3]) {
    let [fx, fy, fz] = far;
    let n = fx.len();
    let (px, py, pz) = (&p[0][..n], &p[1][..n], &p[2][..n]);
    let (qx, qy, qz) = (&q[0][..n], &q[1][..n], &q[2][..n]);
    let (fy, fz) = (&mut fy[..n], &mut fz[..n]);
    for m in 0..n {
        let dx = qx[m] - px[m];
        let dy = qy[m] - py[m];
        let dz = qz[m] - pz[m];
        let s = factor(k, rest, dx, dy, dz);
        fx[m] -= s * dx;
        fy[m] -= s * dy;
        fz[m] -= s * dz;
    }
}

/// Spring forces of one contiguous run on the near ends, into `out`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn hooke_into(k: f64, rest: f64, p: [&[f64]; 3], q: [&[f64]; 3], out: [&mut [f64]; 3]) {
    let [ox, oy, oz] = out;
    let n = ox.len();
    let (px, py, pz) = (&p[0][..n], &p[1][..n], &p[2][..n]);
    let (qx, qy, qz) = (&q[0][..n], &q[1][..n], &q[2][..n]);
    let (oy, oz) = (&mut oy[..n], &mut oz[..n]);
    for m in 0..n {
        let dx = qx[m] - px[m];
        let dy = qy[m] - py[m];
        let dz = qz[m] - pz[m];
        let s = factor(k, rest, dx, dy, dz);
        ox[m] = s * dx;
        oy[m] = s * dy;
        oz[m] = s * dz;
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
