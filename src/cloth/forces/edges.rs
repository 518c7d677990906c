//! The springs of a triangle mesh: each spring once, from its lower end.
//!
//! A spring joins a lower-numbered vertex to a higher one; it is a
//! *forward* link of its lower end and a *backward* link of its higher
//! end. The vertices go block by block (of [`BLOCK`]) in order. For each
//! block, slot by slot, every vertex evaluates its forward spring of that
//! slot (the square root and the division, once per spring) and keeps the
//! force in a ring of the last `halo + 1` blocks' forces; then every vertex
//! of the block sums its forward forces in slot order and subtracts the
//! kept forces of its backward springs in slot order (a far end lies at
//! most `halo` blocks after its spring's lower end, so they are in the
//! ring). The two ends get exactly opposite forces (one value, added at one
//! end and subtracted at the other), so momentum is kept to rounding.
//!
//! Threads take ranges of whole blocks, each first evaluating the `halo`
//! blocks before its range into its own ring. Each vertex's sum has the
//! same terms in the same order however the vertices are split: the bits
//! do not depend on the number of threads, with no atomics, and every
//! write is to the task's own vertices and ring. A mesh numbered so that
//! springs reach far back gets tasks at least that long (fewer tasks;
//! one where a spring joins its first and last blocks).
//!
//! The links are stored by slot (sliced ELLPACK): for each block, slot
//! `s` holds every vertex's `s`-th forward (or backward) link, vertex by
//! vertex, padded where a vertex has fewer, the blocks' slots one after
//! another. The forces of one slot for a block are one loop with the
//! partners' positions gathered, which vectorises (compiled also for
//! AVX-512 and chosen at run time, as the grid's kernels are; both round
//! every operation the same, so the bits do not depend on the choice).

use rayon::prelude::*;

use crate::cloth::mesh::{Links, Mesh, Springs};
use crate::cloth::state::Field3;

/// A mesh's springs laid out for the pass, slot by slot.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSprings {
    n: usize,
    /// Forward slots per vertex (the most forward links of any vertex).
    slots: usize,
    /// Backward slots per vertex.
    bslots: usize,
    /// How many blocks after its lower end a spring's far end can be.
    halo: usize,
    /// The partner (a later vertex) of vertex `p`'s forward link in slot
    /// `s` at [`entry`] (itself in a padding entry; blocks padded to
    /// [`BLOCK`] vertices).
    other: Vec<u32>,
    /// The spring of each forward entry (`u32::MAX` in padding).
    spring: Vec<u32>,
    /// Stiffness of each forward entry, N/m (0 in padding).
    k: Vec<f64>,
    /// Rest length of each forward entry, m (1 in padding).
    rest: Vec<f64>,
    /// For vertex `q`'s backward link in slot `s` at [`entry`], where the
    /// ring keeps the spring's force on its lower end; in padding, the
    /// ring's last place, always zero.
    back: Vec<u32>,
    /// Vertices per task (whole blocks).
    chunk: usize,
    /// The spring list (for the implicit step's Jacobian).
    pub list: Springs,
}

impl EdgeSprings {
    /// The springs of `mesh` (a triangle mesh), `chunk` vertices per task.
    pub fn new(mesh: &Mesh, links: &Links, chunk: usize) -> Self {
        let n = links.start.len().saturating_sub(1);
        let of = |p: usize| links.start[p] as usize..links.start[p + 1] as usize;
        let forward = |p: usize| of(p).filter(move |&e| links.other[e] as usize > p);
        let backward = |p: usize| of(p).filter(move |&e| (links.other[e] as usize) < p);
        let slots = (0..n).map(|p| forward(p).count()).max().unwrap_or(0);
        let bslots = (0..n).map(|p| backward(p).count()).max().unwrap_or(0);
        let sp = &mesh.springs;
        let blocks = n.div_ceil(BLOCK);
        let len = blocks * slots * BLOCK;
        let mut other: Vec<u32> = (0..len).map(|at| vertex_of(slots, at) as u32).collect();
        let mut spring = vec![u32::MAX; len];
        let mut k = vec![0.0; len];
        let mut rest = vec![1.0; len];
        let mut halo = 0;
        // Each spring's lower end and forward slot.
        let mut lower = vec![(0, 0); sp.len()];
        for p in 0..n {
            for (s, e) in forward(p).enumerate() {
                let at = entry(slots, p, s);
                let sid = links.spring[e] as usize;
                other[at] = links.other[e];
                spring[at] = links.spring[e];
                k[at] = sp.k[sid];
                rest[at] = sp.rest[sid];
                lower[sid] = (p, s);
                halo = halo.max(links.other[e] as usize / BLOCK - p / BLOCK);
            }
        }
        let ring = ring_blocks(halo, n);
        let zero = ring * slots * BLOCK;
        let mut back = vec![zero as u32; blocks * bslots * BLOCK];
        for q in 0..n {
            for (s, e) in backward(q).enumerate() {
                let (p, sp) = lower[links.spring[e] as usize];
                let at = (((p / BLOCK) % ring) * slots + sp) * BLOCK + p % BLOCK;
                back[entry(bslots, q, s)] = at as u32;
            }
        }
        Self {
            n,
            slots,
            bslots,
            halo,
            other,
            spring,
            k,
            rest,
            back,
            chunk: task_len(chunk, halo),
            list: sp.clone(),
        }
    }

    /// The scratch [`Self::gather`] needs: the forces, `3 n`, and each
    /// task's ring (4 values a place).
    pub fn scratch_len(&self) -> usize {
        3 * self.n + 4 * self.tasks() * self.ring_places()
    }

    /// Tasks of a pass (ranges of vertices for any thread).
    pub fn tasks(&self) -> usize {
        self.n.div_ceil(self.chunk)
    }

    /// Places in a task's ring: each block's forward entries, and the
    /// zero place.
    fn ring_places(&self) -> usize {
        ring_blocks(self.halo, self.n) * self.slots * BLOCK + 1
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
        let (out, rings) = out[..self.scratch_len()].split_at_mut(3 * n);
        let (ox, rest) = out.split_at_mut(n);
        let (oy, oz) = rest.split_at_mut(n);
        let rings = rings.as_chunks_mut::<4>().0;
        let c = self.chunk;
        ox.par_chunks_mut(c)
            .zip(oy.par_chunks_mut(c))
            .zip(oz.par_chunks_mut(c))
            .zip(rings.par_chunks_mut(self.ring_places()))
            .enumerate()
            .for_each(|(t, (((fx, fy), fz), ring))| {
                self.task(t * c, x, damper, alive, ring, [fx, fy, fz]);
            });
    }

    /// The forces of vertices `a..a + f.len()` into `f`, with `ring` as
    /// this task's ring.
    fn task(
        &self,
        a: usize,
        x: &Field3,
        damper: Option<(f64, &Field3)>,
        alive: &[bool],
        ring: &mut [[f64; 4]],
        f: [&mut [f64]; 3],
    ) {
        let [fx, fy, fz] = f;
        let (n, slots) = (self.n, self.slots);
        let pos = x.row(0);
        let vel = damper.map(|(kd, v)| (kd, v.row(0)));
        let fast = vel.is_none() && alive.is_empty();
        let blocks = ring_blocks(self.halo, n);
        let places = self.ring_places();
        ring[places - 1] = [0.0; 4];
        let mut partner = [[0.0; BLOCK]; 3];
        let b = a + fx.len();
        for blk in (a / BLOCK).saturating_sub(self.halo)..b.div_ceil(BLOCK) {
            let p0 = blk * BLOCK;
            let len = BLOCK.min(n - p0);
            let base = (blk % blocks) * slots * BLOCK;
            for s in 0..slots {
                let at0 = entry(slots, p0, s);
                let at = at0..at0 + len;
                let slot = Slot {
                    other: &self.other[at.clone()],
                    k: &self.k[at.clone()],
                    rest: &self.rest[at.clone()],
                };
                let o = base + s * BLOCK..base + s * BLOCK + len;
                let g = &mut ring[o];
                if fast {
                    gather_partners(pos, slot.other, &mut partner);
                    let here = [
                        &pos[0][p0..p0 + len],
                        &pos[1][p0..p0 + len],
                        &pos[2][p0..p0 + len],
                    ];
                    let [qx, qy, qz] = &partner;
                    slot_pass(
                        here,
                        [&qx[..len], &qy[..len], &qz[..len]],
                        [slot.k, slot.rest],
                        g,
                    );
                } else {
                    slot_pass_general(p0, pos, vel, &slot, &self.spring[at], alive, g);
                }
            }
            if p0 < a {
                continue;
            }
            let o = p0 - a..p0 - a + len;
            let (fx, fy, fz) = (&mut fx[o.clone()], &mut fy[o.clone()], &mut fz[o]);
            let at0 = entry(self.bslots, p0, 0);
            let back = &self.back[at0..at0 + self.bslots * BLOCK];
            let fwd = &ring[base..base + slots * BLOCK];
            sum_block(fwd, back, ring, [fx, fy, fz]);
        }
    }
}

/// Each vertex of a block sums its forward forces `fwd` (the block's
/// slots of the ring, each [`BLOCK`] places) in slot order, then takes,
/// slot by slot, the kept forces of its backward links: `back` is the
/// block's backward entries (every slot's [`BLOCK`] places, each naming a
/// place of `ring`; the zero place in padding). A kept force is `[x, y,
/// z, 0]`, one vector load. [`LANES`] vertices are summed side by side,
/// each in a register: their additions are independent, where one vertex
/// at a time each addition would wait for the one before. Each vertex
/// still adds its own terms in slot order.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn sum_block(fwd: &[[f64; 4]], back: &[u32], ring: &[[f64; 4]], f: [&mut [f64]; 3]) {
    let [fx, fy, fz] = f;
    let len = fx.len().min(BLOCK);
    let Some(last) = ring.len().checked_sub(1) else {
        return;
    };
    let (fy, fz) = (&mut fy[..len], &mut fz[..len]);
    let mut m0 = 0;
    while m0 < len {
        let lanes = LANES.min(len - m0);
        let mut acc = [[0.0f64; 4]; LANES];
        for slot in fwd.chunks_exact(BLOCK) {
            for (a, g) in acc.iter_mut().zip(&slot[m0..m0 + lanes]) {
                for c in 0..4 {
                    a[c] += g[c];
                }
            }
        }
        for slot in back.chunks_exact(BLOCK) {
            for (a, e) in acc.iter_mut().zip(&slot[m0..m0 + lanes]) {
                // In range by construction; the clamp tells the compiler so.
                let g = &ring[(*e as usize).min(last)];
                for c in 0..4 {
                    a[c] -= g[c];
                }
            }
        }
        for (i, a) in acc.iter().take(lanes).enumerate() {
            fx[m0 + i] = a[0];
            fy[m0 + i] = a[1];
            fz[m0 + i] = a[2];
        }
        m0 += lanes;
    }
}

/// Vertices [`sum_block`] sums side by side.
const LANES: usize = 8;

/// Vertices per block of the passes: the partners' positions of one slot
/// for a block stay in the L1 cache.
const BLOCK: usize = 256;

/// Vertices per task, whole blocks: about `chunk`, but at least `halo`
/// blocks, so that a task redoes at most as much as its own work before
/// it and the tasks' rings together hold at most about twice the forward
/// entries.
fn task_len(chunk: usize, halo: usize) -> usize {
    chunk.max(1).div_ceil(BLOCK).max(halo) * BLOCK
}

/// Where vertex `p`'s link in slot `s` is stored: block by block (of
/// [`BLOCK`] vertices), and in a block slot by slot, so that a block's
/// pass reads one contiguous stream.
fn entry(slots: usize, p: usize, s: usize) -> usize {
    ((p / BLOCK) * slots + s) * BLOCK + p % BLOCK
}

/// Blocks in a ring of kept forces, for springs reaching `halo` blocks
/// among `n` vertices.
fn ring_blocks(halo: usize, n: usize) -> usize {
    (halo + 1).min(n.div_ceil(BLOCK).max(1))
}

/// The vertex whose link is stored at `at` (the inverse of [`entry`]).
fn vertex_of(slots: usize, at: usize) -> usize {
    (at / (slots * BLOCK)) * BLOCK + at % BLOCK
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

/// One slot's forward entries for a range of vertices.
struct Slot<'a> {
    other: &'a [u32],
    k: &'a [f64],
    rest: &'a [f64],
}

/// One slot's spring forces on the lower ends (no dampers, nothing
/// broken) for a block of vertices at `own`, whose partners in this slot
/// are at `partner` (gathered), into `g`. Contiguous loads only, so the
/// loop vectorises.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl+avx512dq+avx2+fma"))]
fn slot_pass(own: [&[f64]; 3], partner: [&[f64]; 3], slot: [&[f64]; 2], g: &mut [[f64; 4]]) {
    let len = g.len();
    let (px, py, pz) = (&own[0][..len], &own[1][..len], &own[2][..len]);
    let (qx, qy, qz) = (&partner[0][..len], &partner[1][..len], &partner[2][..len]);
    let (k, rest) = (&slot[0][..len], &slot[1][..len]);
    for m in 0..len {
        let dx = qx[m] - px[m];
        let dy = qy[m] - py[m];
        let dz = qz[m] - pz[m];
        let l = (dx * dx + dy * dy + dz * dz).sqrt();
        let f = k[m] * (l - rest[m]) / l;
        // Padding (k = 0) is its own vertex: 0/0 there, masked to 0.
        let s = if k[m] != 0.0 { f } else { 0.0 };
        g[m] = [s * dx, s * dy, s * dz, 0.0];
    }
}

/// [`slot_pass`] with the dampers (when `vel` is given) and broken springs
/// (a zero force).
fn slot_pass_general(
    p0: usize,
    pos: [&[f64]; 3],
    vel: Option<(f64, [&[f64]; 3])>,
    slot: &Slot<'_>,
    spring: &[u32],
    alive: &[bool],
    g: &mut [[f64; 4]],
) {
    let [xs, ys, zs] = pos;
    for m in 0..g.len() {
        let live = slot.k[m] != 0.0 && (alive.is_empty() || alive[spring[m] as usize]);
        if !live {
            g[m] = [0.0; 4];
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
        g[m] = [s * dx, s * dy, s * dz, 0.0];
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::cloth::Params;
    use crate::cloth::mesh::grid_as_mesh;
    use crate::cloth::spec::ClothSpec;

    #[test]
    fn entries_and_vertices_are_inverse() {
        for slots in [1, 3, 6] {
            for p in [0, 1, 255, 256, 700] {
                for s in 0..slots {
                    assert_eq!(vertex_of(slots, entry(slots, p, s)), p);
                }
            }
        }
    }

    /// A 72 x 72 grid as a mesh, its vertices renumbered by `to` (given
    /// the number of vertices), and a wavy, stretched position of it with
    /// some velocity.
    fn renumbered(to: fn(u32, usize) -> u32) -> (Mesh, Field3, Field3) {
        let mut spec = ClothSpec::example();
        (spec.grid.nx, spec.grid.ny) = (72, 72);
        let mut spec = grid_as_mesh(&spec).expect("a valid grid");
        let mesh = spec.mesh.as_mut().expect("a mesh");
        let vertices = mesh.vertices.take().expect("vertices");
        let n = vertices.len();
        let to = |p: u32| to(p, n);
        let mut renumbered = vec![[0.0; 3]; n];
        for (p, v) in vertices.iter().enumerate() {
            renumbered[to(p as u32) as usize] = *v;
        }
        mesh.vertices = Some(renumbered);
        for t in mesh.triangles.as_mut().expect("triangles") {
            *t = t.map(to);
        }
        let pairs = mesh.springs.as_mut().expect("springs");
        for list in [&mut pairs.structural, &mut pairs.shear, &mut pairs.bend] {
            for pair in list.iter_mut() {
                *pair = pair.map(to);
            }
        }
        spec.pins.vertices = spec.pins.vertices.iter().map(|&p| to(p)).collect();
        let mesh = Mesh::new(&Params::from_spec(&spec).expect("a valid spec"));
        let (mut x, mut v) = (mesh.x0.clone(), Field3::zeros(n, 1));
        for p in 0..n {
            let r = x.get(p);
            let w = Vector3::new(1.01 * r.x, r.y + 0.02 * (7.0 * r.x).sin(), 0.98 * r.z);
            x.set(p, w);
            v.set(p, Vector3::new((3.0 * r.z).cos(), 0.1, (5.0 * r.x).sin()));
        }
        (mesh, x, v)
    }

    /// Every vertex's force straight from the spring list.
    fn by_the_list(sp: &Springs, x: &Field3, v: &Field3, kd: f64, alive: &[bool]) -> Vec<f64> {
        let n = x.nx();
        let mut f = vec![0.0; 3 * n];
        for s in 0..sp.len() {
            if !alive.is_empty() && !alive[s] {
                continue;
            }
            let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
            let d = x.get(b) - x.get(a);
            let l = d.norm();
            let rate = (v.get(b) - v.get(a)).dot(&d);
            let g = d * (sp.k[s] * (l - sp.rest[s]) / l + kd * rate / (l * l));
            for c in 0..3 {
                f[c * n + a] += g[c];
                f[c * n + b] -= g[c];
            }
        }
        f
    }

    /// Reversed in runs of 700: springs reach back up to about four
    /// blocks, and tasks of eight or more blocks still split.
    fn reversed_in_runs(p: u32, n: usize) -> u32 {
        let (run, p) = (700, p as usize);
        let start = p / run * run;
        let end = (start + run).min(n);
        (start + end - 1 - p) as u32
    }

    /// Springs reach across the whole numbering.
    fn scattered(p: u32, n: usize) -> u32 {
        (p as usize * 7919 % n) as u32
    }

    #[test]
    fn a_numbering_that_reaches_back_splits_with_the_same_bits_and_the_right_forces() {
        let (mesh, x, v) = renumbered(reversed_in_runs);
        let links = mesh.links.as_ref().expect("a mesh has links");
        let whole = EdgeSprings::new(&mesh, links, x.nx());
        assert!(
            (3..8).contains(&whole.halo),
            "reaches back {} blocks",
            whole.halo
        );
        same_bits_and_forces(&mesh, &whole, &x, &v, &[2048, 2560, 3000]);
    }

    #[test]
    fn a_numbering_that_reaches_far_gets_long_tasks_and_the_right_forces() {
        let (mesh, x, v) = renumbered(scattered);
        let links = mesh.links.as_ref().expect("a mesh has links");
        let whole = EdgeSprings::new(&mesh, links, x.nx());
        assert!(whole.halo > 10, "reaches back {} blocks", whole.halo);
        let split = EdgeSprings::new(&mesh, links, 1024);
        assert!(split.chunk >= whole.halo * BLOCK && split.tasks() <= 2);
        same_bits_and_forces(&mesh, &whole, &x, &v, &[1024]);
    }

    /// `whole` (one task) and each of `chunks` on two threads give the
    /// same bits, with and without dampers and broken springs, and the
    /// spring list's forces.
    fn same_bits_and_forces(
        mesh: &Mesh,
        whole: &EdgeSprings,
        x: &Field3,
        v: &Field3,
        chunks: &[usize],
    ) {
        let links = mesh.links.as_ref().expect("a mesh has links");
        let n = x.nx();
        assert_eq!(whole.tasks(), 1);
        let mut alive = vec![true; mesh.springs.len()];
        for s in (0..alive.len()).step_by(7) {
            alive[s] = false;
        }
        let bits = |f: &[f64]| f.iter().map(|g| g.to_bits()).collect::<Vec<_>>();
        for (kd, alive) in [(0.0, &[][..]), (0.5, &alive[..])] {
            let damper = (kd > 0.0).then_some((kd, v));
            let mut one = vec![0.0; whole.scratch_len()];
            whole.gather(x, damper, alive, &mut one);
            let one = &one[..3 * n];
            for &chunk in chunks {
                let split = EdgeSprings::new(mesh, links, chunk);
                assert!(chunk < 2048 || split.tasks() > 1, "chunks of {chunk} split");
                let mut many = vec![1.0; split.scratch_len()];
                rayon::ThreadPoolBuilder::new()
                    .num_threads(2)
                    .build()
                    .expect("a pool")
                    .install(|| split.gather(x, damper, alive, &mut many));
                assert_eq!(
                    bits(one),
                    bits(&many[..3 * n]),
                    "chunks of {chunk}, kd {kd}"
                );
            }
            let want = by_the_list(&mesh.springs, x, v, kd, alive);
            let scale = want.iter().fold(0.0f64, |m, f| m.max(f.abs()));
            let worst = one
                .iter()
                .zip(&want)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                scale > 1.0 && worst < 1e-12 * scale,
                "{worst:e} of {scale:e} N"
            );
        }
    }
}
