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
//!
//! Small grids (fewer than [`PARALLEL_MIN_PARTICLES`] particles, always one
//! block) take another route to the same sums ([`grid_springs`]): on rows
//! of ten or so particles the row kernel's many short loops cost more than
//! the springs themselves. There each term runs over the whole grid at
//! once, and every particle's accumulator takes its terms in the order the
//! row kernel gives them, so the two routes agree to the bit.

use crate::cloth::mesh::StencilTerm;
use crate::cloth::par::PARALLEL_MIN_PARTICLES;
use crate::cloth::state::{Field3, split_row, split_row_mut};

/// The springs of the stencil seen from their forward end, and the layout
/// of a worker's accumulator ring.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardStencil {
    /// Terms with `dj > 0`, or `dj == 0` and `di > 0`.
    pub terms: Vec<StencilTerm>,
    /// Largest `dj`: how many rows ahead a spring reaches.
    pub halo: usize,
    nx: usize,
    ny: usize,
}

impl ForwardStencil {
    /// The forward half of a full stencil on an `nx x ny` grid.
    pub fn new(stencil: &[StencilTerm], nx: usize, ny: usize) -> Self {
        let terms: Vec<StencilTerm> = stencil
            .iter()
            .filter(|t| t.dj > 0 || (t.dj == 0 && t.di > 0))
            .copied()
            .collect();
        let halo = terms.iter().map(|t| t.dj as usize).max().unwrap_or(0);
        Self {
            terms,
            halo,
            nx,
            ny,
        }
    }

    /// Whether the grid is small enough for [`grid_springs`] (always one
    /// block, on any number of threads).
    pub fn small(&self) -> bool {
        self.nx * self.ny < PARALLEL_MIN_PARTICLES
    }

    /// Particles per row.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Length of the whole grid's data, `3 nx ny`.
    fn grid_len(&self) -> usize {
        3 * self.nx * self.ny
    }

    /// Accumulator rows in the ring.
    fn slots(&self) -> usize {
        self.halo + 1
    }

    /// Scratch length for one worker: the ring, then one row of spring
    /// forces for the springs that are handled in two passes.
    pub fn scratch_len(&self) -> usize {
        let ring = (self.slots() + 1) * 3 * self.nx;
        if self.small() {
            // The whole grid's accumulator, then each term's forces, with
            // a chunk of slack.
            ring.max(self.grid_len() + self.terms.len() * (self.grid_len() + W))
        } else {
            ring
        }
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
    split_row(&scratch[at..at + 3 * fs.nx], fs.nx)
}

/// The accumulator of `row` (in the ring), to add to or take from.
pub fn accumulator_mut<'s>(
    fs: &ForwardStencil,
    row: usize,
    scratch: &'s mut [f64],
) -> [&'s mut [f64]; 3] {
    let at = fs.slot(row);
    split_row_mut(&mut scratch[at..at + 3 * fs.nx], fs.nx)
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
            let [nxr, nyr, nzr] = split_row_mut(near_block, nx);
            let [fxr, fyr, fzr] = split_row_mut(far_block, nx);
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
        let [tx, ty, tz] = split_row_mut(&mut tmp[..row_len], nx);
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
            let [ax, ay, az] = split_row_mut(&mut acc[a_near..a_near + row_len], nx);
            add(&mut ax[i0..i1], tx);
            add(&mut ay[i0..i1], ty);
            add(&mut az[i0..i1], tz);
        }
        let [ax, ay, az] = split_row_mut(&mut acc[a_far..a_far + row_len], nx);
        sub(&mut ax[q0..q0 + n], tx);
        sub(&mut ay[q0..q0 + n], ty);
        sub(&mut az[q0..q0 + n], tz);
    }
}

/// Every spring of a small grid ([`ForwardStencil::small`]) at once: row
/// `r`'s summed spring force lands in [`grid_accumulated`]`(fs, r, scratch)`,
/// equal to the bit to what [`begin_block`] and [`row_springs`] give.
///
/// Positions are row-blocked (`x`, `y`, `z` of row `r` at
/// `3 nx r + {0, nx, 2 nx}`), so a term's partner of every particle is at
/// one flat offset, `3 nx dj + di`: its differences, and later its forces on
/// both ends, are single loops over the grid. Columns where the term has no
/// spring get a zero force. The row kernel adds to a particle, in time,
/// first the far ends of springs from the rows `halo, ..., 1` before it (in
/// term order within each row), then its own row's terms in order, each
/// near end followed by that term's same-row far end: the passes here go
/// in that order. Adding a zero changes no sum (a sum that starts at +0
/// never becomes -0).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
pub fn grid_springs(x: &Field3, fs: &ForwardStencil, scratch: &mut [f64]) {
    let (nx, ny) = (fs.nx, fs.ny);
    let len = fs.grid_len();
    let (acc, gs) = scratch.split_at_mut(len);
    let xf = x.flat();
    // Each term's forces, once.
    for (t, g) in fs.terms.iter().zip(gs.chunks_exact_mut(len + W)) {
        term_forces(xf, t, nx, ny, g);
    }
    let forces = |k: usize| &gs[k * (len + W)..k * (len + W) + len];
    acc.fill(0.0);
    // Far ends of springs that reach other rows, farthest first.
    for dj in (1..=fs.halo).rev() {
        for (k, t) in fs.terms.iter().enumerate() {
            let (off, n) = span(t, nx, ny);
            if t.dj as usize == dj && n > 0 {
                let n = n.min(len - off);
                sub(&mut acc[off..off + n], &forces(k)[..n]);
            }
        }
    }
    // Near ends, each same-row term's far end right after it.
    for (k, t) in fs.terms.iter().enumerate() {
        let (off, n) = span(t, nx, ny);
        add(&mut acc[..n], &forces(k)[..n]);
        if t.dj == 0 && n > 0 {
            let n = n.min(len - off);
            sub(&mut acc[off..off + n], &forces(k)[..n]);
        }
    }
}

/// The accumulated spring force of `row` after [`grid_springs`].
pub fn grid_accumulated<'s>(fs: &ForwardStencil, row: usize, scratch: &'s [f64]) -> [&'s [f64]; 3] {
    let at = 3 * fs.nx * row;
    split_row(&scratch[at..at + 3 * fs.nx], fs.nx)
}

/// Where term `t`'s springs are in the row-blocked data: the flat offset
/// `off` from a spring's near end to its far end, and the length `n` of the
/// rows that hold near ends (0 if the term has no spring on this grid; if
/// it has, `off < 3 nx ny`).
#[inline]
fn span(t: &StencilTerm, nx: usize, ny: usize) -> (usize, usize) {
    let dj = t.dj as usize;
    let off = (3 * nx * dj) as i64 + t.di;
    debug_assert!(off > 0, "forward terms point ahead");
    let (i0, i1) = columns(nx, t.di);
    let n = if dj >= ny || i0 == i1 {
        0
    } else {
        3 * nx * (ny - dj)
    };
    (off as usize, n)
}

/// `W` values of `xf` from `at` on, zeros past its end.
#[inline(always)]
fn chunk_at(xf: &[f64], at: usize) -> [f64; W] {
    match xf.get(at..) {
        Some(rest) => match rest.first_chunk::<W>() {
            Some(c) => *c,
            None => {
                let mut c = [0.0; W];
                c[..rest.len()].copy_from_slice(rest);
                c
            }
        },
        None => [0.0; W],
    }
}

/// The forces of term `t` on their near ends into `g[..n]` (see [`span`]),
/// row-blocked like the positions, zero where a column has no spring: the
/// spring at flat index `f` pulls `f` by `g[f]` and `f + off` by `-g[f]`.
/// Past `len - off` the forces are zero (those columns have no partner).
/// `g` is the grid's length plus a chunk `W` of slack.
///
/// The forces go in chunks of `W` columns, each read and written whole: a
/// chunk running past its section (x, y or z of the row) reads the next
/// one's first lanes and writes zeros there (masked). Chunks go from the
/// row's last to its first, x then y then z within each, so every lane's
/// last write is its own value; a row's spill into the next row is written
/// over when that row is done.
#[inline(always)]
fn term_forces(xf: &[f64], t: &StencilTerm, nx: usize, ny: usize, g: &mut [f64]) {
    let (off, n) = span(t, nx, ny);
    g[n..].fill(0.0);
    if n == 0 {
        return;
    }
    let row = 3 * nx;
    let (i0, i1) = columns(nx, t.di);
    let (k, rest) = (t.k, t.rest);
    for base in (0..n).step_by(row) {
        let mut m = (nx - 1) / W * W;
        loop {
            let mut d = [[0.0; W]; 3];
            for (c, dc) in d.iter_mut().enumerate() {
                let at = base + c * nx + m;
                let (p, q) = (chunk_at(xf, at), chunk_at(xf, at + off));
                for l in 0..W {
                    dc[l] = q[l] - p[l];
                }
            }
            let mut gc = [[0.0; W]; 3];
            for l in 0..W {
                let i = m + l;
                let f = factor(k, rest, d[0][l], d[1][l], d[2][l]);
                let s = if i >= i0 && i < i1 { f } else { 0.0 };
                gc[0][l] = s * d[0][l];
                gc[1][l] = s * d[1][l];
                gc[2][l] = s * d[2][l];
            }
            for (c, gcc) in gc.iter().enumerate() {
                let at = base + c * nx + m;
                if let Some(dst) = g[at..].first_chunk_mut::<W>() {
                    *dst = *gcc;
                }
            }
            if m == 0 {
                break;
            }
            m -= W;
        }
    }
}

/// Lanes per chunk of [`term_forces`]: one AVX-512 register of `f64`, two
/// of AVX2. Fixed-size chunks become whole vector registers however short
/// the row; a plain loop over ten columns would stay scalar.
const W: usize = 4;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::mesh::NEIGHBOUR_OFFSETS;
    use crate::cloth::params::Topology;

    /// The stencil of `topology`, each term with a stiffness of its own.
    fn stencil(topology: Topology) -> Vec<StencilTerm> {
        NEIGHBOUR_OFFSETS
            .iter()
            .filter(|(family, _)| family.in_topology(topology))
            .enumerate()
            .map(|(n, &(family, (di, dj)))| StencilTerm {
                di,
                dj,
                k: 1000.0 + 37.0 * n as f64,
                rest: 0.1 * ((di * di + dj * dj) as f64).sqrt(),
                family,
            })
            .collect()
    }

    /// A grid of spacing 0.1 m, every particle moved by up to 3 cm in each
    /// direction (a fixed pseudo-random sequence).
    fn positions(nx: usize, ny: usize) -> Field3 {
        let mut x = Field3::zeros(nx, ny);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut jitter = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            0.03 * ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
        };
        for j in 0..ny {
            for i in 0..nx {
                let p = nalgebra::Vector3::new(
                    0.1 * i as f64 + jitter(),
                    jitter(),
                    0.1 * j as f64 + jitter(),
                );
                x.set(j * nx + i, p);
            }
        }
        x
    }

    /// Every row's spring force by the row kernel, rows in order.
    fn by_rows(x: &Field3, fs: &ForwardStencil) -> Vec<f64> {
        let mut scratch = vec![0.0; fs.scratch_len()];
        begin_block(0, x, None, fs, &mut scratch);
        let mut out = Vec::new();
        for r in 0..x.ny() {
            open_row(fs, r + fs.halo, &mut scratch);
            row_springs(r, x, None, fs, &mut scratch, true, 0);
            for c in accumulated(fs, r, &scratch) {
                out.extend_from_slice(c);
            }
        }
        out
    }

    #[test]
    fn the_whole_grid_route_gives_the_row_kernels_sums_to_the_bit() {
        // Rows shorter than a chunk, a chunk and a bit, several chunks; one
        // row, one column; every topology.
        let shapes = [
            (1, 1),
            (1, 6),
            (6, 1),
            (2, 2),
            (3, 7),
            (4, 4),
            (5, 3),
            (10, 10),
            (13, 4),
            (17, 9),
        ];
        for topology in [Topology::Four, Topology::Eight, Topology::Twelve] {
            let st = stencil(topology);
            for (nx, ny) in shapes {
                let fs = ForwardStencil::new(&st, nx, ny);
                assert!(fs.small());
                let x = positions(nx, ny);
                let rows = by_rows(&x, &fs);
                let mut scratch = vec![f64::NAN; fs.scratch_len()];
                grid_springs(&x, &fs, &mut scratch);
                let grid = &scratch[..3 * nx * ny];
                if nx * ny > 1 {
                    assert!(
                        rows.iter().any(|&f| f.abs() > 1.0),
                        "{nx} x {ny}: the springs pull"
                    );
                }
                for (m, (a, b)) in rows.iter().zip(grid).enumerate() {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "{topology:?}, {nx} x {ny}, value {m}: {a} by rows, {b} whole-grid"
                    );
                }
            }
        }
    }
}
