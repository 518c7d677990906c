//! The springs of a triangle mesh: a gather over each vertex's links.
//!
//! Every vertex sums the forces of its springs (`mesh::Links`, in the
//! order of the spring list), each evaluated from that vertex's end: the
//! spring's arithmetic is done twice, once at each end, where the grid's
//! stencil kernel does it once and scatters. In exchange no vertex's sum
//! depends on another's, so ranges of vertices go to threads without
//! sharing, with no atomics, and the bits do not depend on the split.
//! The two ends still get exactly opposite forces: from the other end the
//! difference `d` is exactly `-d` (IEEE subtraction is antisymmetric), so
//! the length, the factor and the damper's rate are the same bits and the
//! force is exactly negated; momentum is kept to rounding.
//!
//! The links are stored by slot (sliced ELLPACK): for each block of
//! vertices, slot `s` holds every vertex's `s`-th link, vertex by vertex,
//! padded with a zero stiffness where a vertex has fewer, the blocks' slots
//! one after another. A pass over one slot is then one loop over the
//! block's vertices with the partner's position gathered, which vectorises
//! (compiled also for AVX-512 and chosen at run time, as the grid's
//! kernels are; both round every operation the same, so the bits do not
//! depend on the choice). Each vertex adds its links in slot order, which
//! is the spring list's order.

use rayon::prelude::*;

use crate::cloth::mesh::{Links, Mesh, Springs};
use crate::cloth::state::Field3;

/// A mesh's springs laid out for the gather, slot by slot.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSprings {
    n: usize,
    slots: usize,
    /// The partner of vertex `p`'s link in slot `s` at [`entry`] (itself
    /// in a padding entry; blocks padded to [`BLOCK`] vertices).
    other: Vec<u32>,
    /// The spring of each entry (`u32::MAX` in padding).
    spring: Vec<u32>,
    /// Stiffness of each entry, N/m (0 in padding).
    k: Vec<f64>,
    /// Rest length of each entry, m (1 in padding).
    rest: Vec<f64>,
    /// Vertices per task.
    chunk: usize,
    /// The spring list (for the implicit step's Jacobian).
    pub list: Springs,
}

impl EdgeSprings {
    /// The springs of `mesh` (a triangle mesh), `chunk` vertices per task.
    pub fn new(mesh: &Mesh, links: &Links, chunk: usize) -> Self {
        let n = links.start.len().saturating_sub(1);
        let slots = (0..n)
            .map(|p| (links.start[p + 1] - links.start[p]) as usize)
            .max()
            .unwrap_or(0);
        let sp = &mesh.springs;
        let len = n.div_ceil(BLOCK) * slots * BLOCK;
        let mut other = vec![0; len];
        let mut spring = vec![u32::MAX; len];
        let mut k = vec![0.0; len];
        let mut rest = vec![1.0; len];
        for p in 0..n {
            let (e0, e1) = (links.start[p] as usize, links.start[p + 1] as usize);
            for s in e1 - e0..slots {
                other[entry(slots, p, s)] = p as u32;
            }
            for (s, e) in (e0..e1).enumerate() {
                let at = entry(slots, p, s);
                let sid = links.spring[e] as usize;
                other[at] = links.other[e];
                spring[at] = links.spring[e];
                k[at] = sp.k[sid];
                rest[at] = sp.rest[sid];
            }
        }
        Self {
            n,
            slots,
            other,
            spring,
            k,
            rest,
            chunk: chunk.max(1).div_ceil(BLOCK) * BLOCK,
            list: sp.clone(),
        }
    }

    /// Every vertex's spring force at `x` into `out` (`3 n`: x, y, z of all
    /// vertices in turn), with the dampers when `damper` is given, skipping
    /// the springs `alive` marks broken (empty: none).
    pub fn gather(
        &self,
        x: &Field3,
        damper: Option<(f64, &Field3)>,
        alive: &[bool],
        out: &mut [f64],
    ) {
        let n = self.n;
        let pos = x.row(0);
        let vel = damper.map(|(kd, v)| (kd, v.row(0)));
        let (ox, rest) = out[..3 * n].split_at_mut(n);
        let (oy, oz) = rest.split_at_mut(n);
        let c = self.chunk;
        ox.par_chunks_mut(c)
            .zip(oy.par_chunks_mut(c))
            .zip(oz.par_chunks_mut(c))
            .enumerate()
            .for_each(|(t, ((fx, fy), fz))| {
                fx.fill(0.0);
                fy.fill(0.0);
                fz.fill(0.0);
                let mut partner = [[0.0; BLOCK]; 3];
                // Blocks of vertices, each through every slot in order: a
                // vertex adds its links in slot order.
                for b0 in (0..fx.len()).step_by(BLOCK) {
                    let b1 = (b0 + BLOCK).min(fx.len());
                    let p0 = t * c + b0;
                    for s in 0..self.slots {
                        let at0 = entry(self.slots, p0, s);
                        let at = at0..at0 + (b1 - b0);
                        let slot = Slot {
                            other: &self.other[at.clone()],
                            k: &self.k[at.clone()],
                            rest: &self.rest[at.clone()],
                        };
                        let out = [&mut fx[b0..b1], &mut fy[b0..b1], &mut fz[b0..b1]];
                        if vel.is_none() && alive.is_empty() {
                            let len = b1 - b0;
                            gather_partners(pos, slot.other, &mut partner);
                            let own = [
                                &pos[0][p0..p0 + len],
                                &pos[1][p0..p0 + len],
                                &pos[2][p0..p0 + len],
                            ];
                            let [qx, qy, qz] = &partner;
                            slot_pass(
                                own,
                                [&qx[..len], &qy[..len], &qz[..len]],
                                [slot.k, slot.rest],
                                out,
                            );
                        } else {
                            slot_pass_general(p0, pos, vel, &slot, &self.spring[at], alive, out);
                        }
                    }
                }
            });
    }
}

/// Vertices per block of the gather: the partners' positions of one slot
/// for a block stay in the L1 cache.
const BLOCK: usize = 256;

/// Where vertex `p`'s link in slot `s` is stored: block by block (of
/// [`BLOCK`] vertices), and in a block slot by slot, so that a block's
/// pass reads one contiguous stream.
fn entry(slots: usize, p: usize, s: usize) -> usize {
    ((p / BLOCK) * slots + s) * BLOCK + p % BLOCK
}

/// The positions of the partners `other` (at most [`BLOCK`]) into `out`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn gather_partners(pos: [&[f64]; 3], other: &[u32], out: &mut [[f64; BLOCK]; 3]) {
    let [xs, ys, zs] = pos;
    let n = xs.len();
    if n == 0 || ys.len() != n || zs.len() != n {
        return;
    }
    let last = n - 1;
    let [ox, oy, oz] = out;
    for (m, &q) in other.iter().take(BLOCK).enumerate() {
        // In range by construction; the clamp tells the compiler so.
        let q = (q as usize).min(last);
        ox[m] = xs[q];
        oy[m] = ys[q];
        oz[m] = zs[q];
    }
}

/// One slot's entries for a range of vertices.
struct Slot<'a> {
    other: &'a [u32],
    k: &'a [f64],
    rest: &'a [f64],
}

/// Add one slot's spring forces (no dampers, nothing broken) to a block
/// of vertices at `own`, whose partners in this slot are at `partner`
/// (gathered): contiguous loads only, so the loop vectorises.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn slot_pass(own: [&[f64]; 3], partner: [&[f64]; 3], slot: [&[f64]; 2], f: [&mut [f64]; 3]) {
    let [fx, fy, fz] = f;
    let len = fx.len();
    let (px, py, pz) = (&own[0][..len], &own[1][..len], &own[2][..len]);
    let (qx, qy, qz) = (&partner[0][..len], &partner[1][..len], &partner[2][..len]);
    let (k, rest) = (&slot[0][..len], &slot[1][..len]);
    let (fy, fz) = (&mut fy[..len], &mut fz[..len]);
    for m in 0..len {
        let dx = qx[m] - px[m];
        let dy = qy[m] - py[m];
        let dz = qz[m] - pz[m];
        let l = (dx * dx + dy * dy + dz * dz).sqrt();
        let g = k[m] * (l - rest[m]) / l;
        // Padding (k = 0) is its own vertex: 0/0 there, masked to 0.
        let s = if k[m] != 0.0 { g } else { 0.0 };
        fx[m] += s * dx;
        fy[m] += s * dy;
        fz[m] += s * dz;
    }
}

/// [`slot_pass`] with the dampers (when `vel` is given) and broken springs.
fn slot_pass_general(
    p0: usize,
    pos: [&[f64]; 3],
    vel: Option<(f64, [&[f64]; 3])>,
    slot: &Slot<'_>,
    spring: &[u32],
    alive: &[bool],
    f: [&mut [f64]; 3],
) {
    let [xs, ys, zs] = pos;
    let [fx, fy, fz] = f;
    for m in 0..fx.len() {
        let live = slot.k[m] != 0.0 && (alive.is_empty() || alive[spring[m] as usize]);
        if !live {
            continue;
        }
        let (p, q) = (p0 + m, slot.other[m] as usize);
        let dx = xs[q] - xs[p];
        let dy = ys[q] - ys[p];
        let dz = zs[q] - zs[p];
        let l2 = dx * dx + dy * dy + dz * dz;
        let l = l2.sqrt();
        let mut s = slot.k[m] * (l - slot.rest[m]) / l;
        if let Some((kd, [vx, vy, vz])) = vel {
            let rate = (vx[q] - vx[p]) * dx + (vy[q] - vy[p]) * dy + (vz[q] - vz[p]) * dz;
            s += kd * rate / l2;
        }
        fx[m] += s * dx;
        fy[m] += s * dy;
        fz[m] += s * dz;
    }
}
