//! Self-collision: particles that no spring joins repel once closer than a
//! thickness `h`, found with a spatial hash rebuilt every step.
//!
//! The repulsion is the particle model's `U_repel` (docs/model.md section 8;
//! Breen, House et al.), written here as a pair potential that is zero from
//! `h` on and grows quadratically inside it:
//!
//! ```text
//! U_repel = sum over pairs (p, q), r = |x_q - x_p| < h, of  k (h - r)^2 / 2
//! F_p     = -dU/dx_p = -k (h - r) (x_q - x_p) / r      (and -F_p on q)
//! ```
//!
//! It is conservative: its energy is an observable (`repulsion`) and part of
//! the mechanical energy. It acts as a kick after each integration step,
//! `v += F dt / m` at the step's new positions (a Lie splitting of the
//! integrator and the repulsion, first order in the repulsion; the spec
//! bounds `k` so that a pair's `omega dt = dt sqrt(2 k / m) <= 1`).
//!
//! Safety net: a pair still closer than `min_distance` (0.6 h) after the
//! kick is pushed apart to it along the line joining them, mass-weighted
//! (pinned particles stay), and their approach speed along that line is
//! removed; the kinetic energy this takes is booked as `dissipated_contact`.
//! It keeps pairs apart at a fast impact, where the soft repulsion alone
//! would let them pass through one another within a step.
//!
//! The hash: a uniform grid of cells of side `2 h`, hashed into a table of
//! twice as many buckets as particles and filled by a counting sort (no
//! allocation after the first step, no hash map). A particle's partners
//! closer than `h` lie, along each axis, in its own cell or the neighbour
//! on the side of the cell's middle where the particle is (both, within
//! [`MIDDLE`] of the middle, against rounding): 8 cells to look at, where
//! cells of side `h` would need all 27 around. One thread, particles in
//! flat order: the pair list and every sum are the same on every run.

use std::time::Instant;

use nalgebra::Vector3;

use super::Touched;
use super::contact_params::SelfCollisionParams;
use crate::cloth::mesh::Mesh;
use crate::cloth::state::State;

/// Most sweeps of the safety net per step (it stops at a sweep that moves
/// nothing): a push can bring a particle too close to a third one.
const SAFETY_SWEEPS: usize = 4;

/// Time spent in the hash, summed over steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HashTimings {
    /// Steps measured.
    pub steps: u64,
    /// Building the hash (cells, counting sort), s.
    pub build_s: f64,
    /// Finding the pairs closer than h, s.
    pub query_s: f64,
    /// Repulsion kick and safety projection, s.
    pub respond_s: f64,
    /// Candidate pairs whose distance the query measured.
    pub candidates: u64,
}

/// The self-collision stage and its buffers.
#[derive(Debug, Clone)]
pub struct SelfCollision {
    pub params: SelfCollisionParams,
    nx: usize,
    /// `joined[(dj + 2) * 5 + (di + 2)]`: a spring joins offset (di, dj).
    joined: [bool; 25],
    /// A triangle mesh's springs at each vertex (None on a grid).
    links: Option<crate::cloth::mesh::Links>,
    /// Per particle: its bucket.
    bucket: Vec<u32>,
    /// Per particle: its cell and position at the last build.
    cells: Vec<[i64; 3]>,
    pos: Vec<Vector3<f64>>,
    /// Per bucket: where its particles start in `sorted` (one more entry).
    start: Vec<u32>,
    sorted: Vec<u32>,
    /// The cells and positions of `sorted`, in its order: a bucket's
    /// candidates are read one after another, not from all over the grid.
    sorted_cells: Vec<[i64; 3]>,
    sorted_pos: Vec<Vector3<f64>>,
    /// Pairs closer than h at the last step, `p < q`.
    pub pairs: Vec<(u32, u32)>,
    /// Safety projections at the last step.
    pub projections: u32,
    pub timings: HashTimings,
}

/// The cell of a position, `inv` the inverse of the cells' side.
fn cell(x: Vector3<f64>, inv: f64) -> [i64; 3] {
    [0, 1, 2].map(|c| (x[c] * inv).floor() as i64)
}

/// How near the middle of its cell (in cells) a particle looks at both
/// neighbours along an axis: far above the rounding of `x / (2 h)`.
const MIDDLE: f64 = 1e-6;

/// Along each axis, the cell offsets where the partners of a particle at
/// `x` in cell `c` (of side `1 / inv`, twice the reach) can be: its own,
/// and the neighbour on its side of the middle (both near the middle).
fn reach(x: Vector3<f64>, c: [i64; 3], inv: f64) -> [([i64; 3], usize); 3] {
    [0, 1, 2].map(|a| {
        let f = x[a] * inv - c[a] as f64;
        match (f < 0.5 + MIDDLE, f > 0.5 - MIDDLE) {
            (true, true) => ([0, -1, 1], 3),
            (true, false) => ([0, -1, 0], 2),
            _ => ([0, 1, 0], 2),
        }
    })
}

/// The bucket of a cell in a table of `mask + 1` buckets (a power of two):
/// the cell's coordinates mixed (Teschner et al. 2003's primes), then
/// Fibonacci hashing, whose high bits spread neighbouring cells evenly.
fn hash(c: [i64; 3], mask: u64) -> u32 {
    let h = (c[0] as u64).wrapping_mul(73_856_093)
        ^ (c[1] as u64).wrapping_mul(19_349_663)
        ^ (c[2] as u64).wrapping_mul(83_492_791);
    let bits = mask.count_ones();
    if bits == 0 {
        return 0;
    }
    (h.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as u32
}

impl SelfCollision {
    pub fn new(params: SelfCollisionParams, mesh: &Mesh) -> Self {
        let mut joined = [false; 25];
        for t in &mesh.stencil {
            if t.di.abs() <= 2 && t.dj.abs() <= 2 {
                joined[((t.dj + 2) * 5 + t.di + 2) as usize] = true;
            }
        }
        joined[12] = true; // a particle and itself
        let n = mesh.particles();
        let buckets = (2 * n).next_power_of_two();
        Self {
            params,
            nx: mesh.nx,
            joined,
            links: mesh.links.clone(),
            bucket: vec![0; n],
            cells: vec![[0; 3]; n],
            pos: vec![Vector3::zeros(); n],
            start: vec![0; buckets + 1],
            sorted: vec![0; n],
            sorted_cells: vec![[0; 3]; n],
            sorted_pos: vec![Vector3::zeros(); n],
            pairs: Vec::new(),
            projections: 0,
            timings: HashTimings::default(),
        }
    }

    /// Whether a spring joins `p` and `q`.
    fn joined(&self, p: usize, q: usize) -> bool {
        if let Some(links) = &self.links {
            return p == q || links.joined(p, q);
        }
        let (pi, pj) = ((p % self.nx) as i64, (p / self.nx) as i64);
        let (qi, qj) = ((q % self.nx) as i64, (q / self.nx) as i64);
        let (di, dj) = (qi - pi, qj - pj);
        di.abs() <= 2 && dj.abs() <= 2 && self.joined[((dj + 2) * 5 + di + 2) as usize]
    }

    /// Rebuild the hash at the positions `state.x`.
    fn build(&mut self, state: &State) {
        let inv = 0.5 / self.params.thickness;
        let mask = (self.start.len() - 2) as u64;
        self.start.fill(0);
        for (p, x) in state.x.iter().enumerate() {
            let c = cell(x, inv);
            let b = hash(c, mask);
            self.bucket[p] = b;
            self.cells[p] = c;
            self.pos[p] = x;
            self.start[b as usize + 1] += 1;
        }
        for b in 1..self.start.len() {
            self.start[b] += self.start[b - 1];
        }
        // Fill each bucket in particle order, using `start` as the cursor
        // and restoring it after.
        for p in 0..self.bucket.len() {
            let b = self.bucket[p] as usize;
            let k = self.start[b] as usize;
            self.sorted[k] = p as u32;
            self.sorted_cells[k] = self.cells[p];
            self.sorted_pos[k] = self.pos[p];
            self.start[b] += 1;
        }
        for b in (1..self.start.len()).rev() {
            self.start[b] = self.start[b - 1];
        }
        self.start[0] = 0;
    }

    /// Every pair `p < q` no spring joins, closer than h at the last build,
    /// into `pairs`.
    fn query(&mut self) {
        let h = self.params.thickness;
        let (h2, inv) = (h * h, 0.5 / h);
        let mask = (self.start.len() - 2) as u64;
        self.pairs.clear();
        for p in 0..self.bucket.len() {
            let (xp, c) = (self.pos[p], self.cells[p]);
            let [(ox, nx), (oy, ny), (oz, nz)] = reach(xp, c, inv);
            // Each particle is in one cell: a bucket met twice (cells that
            // share it) yields each particle once, where its cell is visited.
            for d in 0..nx * ny * nz {
                let near = [
                    c[0].wrapping_add(ox[d % nx]),
                    c[1].wrapping_add(oy[(d / nx) % ny]),
                    c[2].wrapping_add(oz[d / (nx * ny)]),
                ];
                let b = hash(near, mask);
                let (lo, hi) = (
                    self.start[b as usize] as usize,
                    self.start[b as usize + 1] as usize,
                );
                self.timings.candidates += (hi - lo) as u64;
                for k in lo..hi {
                    if self.sorted_cells[k] != near
                        || (self.sorted_pos[k] - xp).norm_squared() >= h2
                    {
                        continue;
                    }
                    let q = self.sorted[k] as usize;
                    if q > p && !self.joined(p, q) {
                        self.pairs.push((p as u32, q as u32));
                    }
                }
            }
        }
        // Buckets are visited cell by cell: put the pairs in one order.
        self.pairs.sort_unstable();
    }

    /// The repulsion energy at `state`, J: over the pairs a fresh search
    /// finds (the state may have changed since the last step).
    pub fn energy(&self, state: &State) -> f64 {
        let (h, k) = (self.params.thickness, self.params.stiffness);
        let mut fresh = self.clone();
        fresh.build(state);
        fresh.query();
        fresh
            .pairs
            .iter()
            .map(|&(p, q)| {
                let r = (state.x.get(q as usize) - state.x.get(p as usize)).norm();
                if r < h {
                    0.5 * k * (h - r) * (h - r)
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// The first half of the stage: hash, then the repulsion kick over
    /// `dt`. Marks the particles it changed.
    pub fn kick(&mut self, state: &mut State, inv_mass: &[f64], dt: f64, touched: &mut Touched) {
        let t0 = Instant::now();
        self.build(state);
        let t1 = Instant::now();
        self.query();
        let t2 = Instant::now();
        let (h, k) = (self.params.thickness, self.params.stiffness);
        for &(p, q) in &self.pairs {
            let (p, q) = (p as usize, q as usize);
            let d = state.x.get(q) - state.x.get(p);
            let r = d.norm();
            let u = if r > 0.0 { d / r } else { Vector3::y() };
            let impulse = u * (k * (h - r) * dt);
            state.v.set(p, state.v.get(p) - impulse * inv_mass[p]);
            state.v.set(q, state.v.get(q) + impulse * inv_mass[q]);
            touched.mark(p);
            touched.mark(q);
        }
        let tm = &mut self.timings;
        tm.steps += 1;
        tm.build_s += (t1 - t0).as_secs_f64();
        tm.query_s += (t2 - t1).as_secs_f64();
        tm.respond_s += t2.elapsed().as_secs_f64();
    }

    /// The second half: the safety net, in sweeps over the pairs, with
    /// `inv_mass` (0 for a particle held: pinned, or resting on an
    /// obstacle, which the push must not drive into it). Returns the
    /// kinetic energy removed, J.
    pub fn safety(&mut self, state: &mut State, inv_mass: &[f64], masses: &[f64]) -> f64 {
        let t0 = Instant::now();
        let d_min = self.params.min_distance;
        self.projections = 0;
        let mut removed = 0.0;
        for _ in 0..SAFETY_SWEEPS {
            let before = self.projections;
            removed += self.project(state, inv_mass, masses, d_min);
            if self.projections == before {
                break;
            }
        }
        self.timings.respond_s += t0.elapsed().as_secs_f64();
        removed
    }

    /// One sweep of the safety net over the pairs, in order: push apart
    /// those closer than `d_min`. Returns the kinetic energy removed, J.
    fn project(&mut self, state: &mut State, inv_mass: &[f64], masses: &[f64], d_min: f64) -> f64 {
        let mut removed = 0.0;
        for &(p, q) in &self.pairs {
            let (p, q) = (p as usize, q as usize);
            let w = inv_mass[p] + inv_mass[q];
            let d = state.x.get(q) - state.x.get(p);
            let r = d.norm();
            if r >= d_min || w == 0.0 {
                continue;
            }
            let u = if r > 0.0 { d / r } else { Vector3::y() };
            let (wp, wq) = (inv_mass[p] / w, inv_mass[q] / w);
            state.x.set(p, state.x.get(p) - u * ((d_min - r) * wp));
            state.x.set(q, state.x.get(q) + u * ((d_min - r) * wq));
            let (vp, vq) = (state.v.get(p), state.v.get(q));
            let approach = (vq - vp).dot(&u);
            if approach < 0.0 {
                let (vp2, vq2) = (vp + u * (approach * wp), vq - u * (approach * wq));
                removed += if masses[p] == masses[q] {
                    0.5 * masses[p]
                        * (vp.norm_squared() + vq.norm_squared()
                            - vp2.norm_squared()
                            - vq2.norm_squared())
                } else {
                    0.5 * (masses[p] * (vp.norm_squared() - vp2.norm_squared())
                        + masses[q] * (vq.norm_squared() - vq2.norm_squared()))
                };
                state.v.set(p, vp2);
                state.v.set(q, vq2);
            }
            self.projections += 1;
        }
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::params::Params;
    use crate::cloth::spec::ClothSpec;
    use crate::cloth::state::Field3;

    /// A 12 x 9 sheet's mesh and its self-collision at thickness `h`.
    fn sheet(h: f64) -> (Mesh, SelfCollision) {
        let mut spec = ClothSpec::example();
        spec.grid.nx = 12;
        spec.grid.ny = 9;
        let params = Params::from_spec(&spec).expect("valid");
        let mesh = Mesh::new(&params);
        let params = SelfCollisionParams {
            thickness: h,
            stiffness: 1.0,
            min_distance: 0.6 * h,
        };
        let sc = SelfCollision::new(params, &mesh);
        (mesh, sc)
    }

    /// Every pair `p < q` closer than `h` that no spring joins, by a
    /// search over all pairs.
    fn brute_force(sc: &SelfCollision, state: &State, h: f64) -> Vec<(u32, u32)> {
        let n = state.x.iter().count();
        let mut brute = Vec::new();
        for p in 0..n {
            for q in p + 1..n {
                if (state.x.get(q) - state.x.get(p)).norm() < h && !sc.joined(p, q) {
                    brute.push((p as u32, q as u32));
                }
            }
        }
        brute
    }

    #[test]
    fn the_hash_finds_exactly_the_unjoined_pairs_a_brute_force_search_finds() {
        let h = 0.3;
        let (mesh, mut sc) = sheet(h);
        // A crumpled cloth: pseudo-random positions in a 1 m box, some far out.
        let n = mesh.particles();
        let mut x = Field3::zeros(mesh.nx, mesh.ny);
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for p in 0..n {
            let scale = if p % 17 == 0 { 40.0 } else { 1.0 };
            x.set(p, Vector3::new(next(), next() - 0.5, -next()) * scale);
        }
        let state = State {
            x,
            v: Field3::zeros(mesh.nx, mesh.ny),
        };
        sc.build(&state);
        sc.query();
        let brute = brute_force(&sc, &state, h);
        assert!(brute.len() > 50, "a test with pairs: {}", brute.len());
        assert_eq!(sc.pairs, brute);
        // Spring neighbours are never pairs: (1, 0) and (1, 1) are joined
        // in topology 8, (2, 0) is not.
        assert!(sc.joined(0, 1) && sc.joined(0, mesh.nx + 1) && !sc.joined(0, 2));
    }

    #[test]
    fn pairs_just_within_reach_across_cell_walls_are_found() {
        let h = 0.05;
        let (mesh, mut sc) = sheet(h);
        // Particle p + 54 (four and a half rows on: no spring) a hair
        // closer than h to p, in every direction, p near cell walls and
        // middles of the 2 h cells, some far from the origin.
        let mut x = Field3::zeros(mesh.nx, mesh.ny);
        for p in 0..54 {
            let t = p as f64;
            let near = [0.0, 0.5, 1.0, 0.25][p % 4] * 2.0 * h;
            let far = if p % 5 == 0 { 1000.0 } else { -3.0 };
            let at = Vector3::new(far + near, 7.0 * h + near, -near);
            let dir = Vector3::new(t.sin(), (1.7 * t).cos(), (0.3 * t).sin() - 0.5).normalize();
            x.set(p, at);
            x.set(p + 54, at + dir * (h * (1.0 - 1e-9)));
        }
        let state = State {
            x,
            v: Field3::zeros(mesh.nx, mesh.ny),
        };
        sc.build(&state);
        sc.query();
        let brute = brute_force(&sc, &state, h);
        for p in 0..54u32 {
            assert!(brute.contains(&(p, p + 54)), "the pair ({p}, {})", p + 54);
        }
        assert_eq!(sc.pairs, brute);
    }
}
