//! Forces on the particles (docs/model.md section 2), one file per force.
//!
//! [`ForceModel`] composes them row by row: gravity sets the row, drag, wind
//! and the springs add to it, and the sum times `1/m` (zero for pinned
//! particles) is the acceleration. Everything a row needs that depends on
//! all positions (the surface normals) is prepared once per evaluation.

pub mod aero;
pub mod drag;
pub mod edges;
pub mod gravity;
pub mod gusts;
pub mod springs;
pub mod torn;
pub mod wind;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::mesh::Mesh;
use super::par::{MESH_SPAN, Split, spans_mut};
use super::params::{Aero, Params, WindModel};
use super::state::{Field3, split_row, split_row_mut};

/// The force field: everything needed to turn (x, v) into accelerations.
#[derive(Debug, Clone)]
pub struct ForceModel {
    /// Particle mass, kg. Like `gravity`, fixed for the model's life:
    /// small grids keep `m g` per value (`grid_weight`).
    pub mass: f64,
    /// Per particle `1/m`, or 0 for a pinned particle.
    inv_mass: Vec<f64>,
    /// Per particle mass, kg (all `mass` unless a mesh has an areal density).
    masses: Vec<f64>,
    /// Whether every particle has the mass `mass`.
    uniform: bool,
    /// Small grids ([`springs::ForwardStencil::small`]): `inv_mass` and the
    /// weight `m g`, row-blocked like the positions; empty otherwise.
    grid_inv: Vec<f64>,
    grid_weight: Vec<f64>,
    /// m/s².
    pub gravity: Vector3<f64>,
    /// Linear damping c, kg/s.
    pub damping: f64,
    /// Spring damper kd, kg/s.
    pub damper: f64,
    /// Fluid viscosity k_f, kg/s.
    pub viscosity: f64,
    /// Current fluid velocity, m/s (moved by gusts).
    pub wind: Vector3<f64>,
    pub triangles: Vec<[u32; 3]>,
    /// Unit normals at the positions of the last [`ForceModel::prepare`].
    pub normals: Field3,
    cells: wind::CellNormals,
    pub split: Split,
    /// The springs as evaluated: once each, from their forward end.
    pub forward: springs::ForwardStencil,
    /// One accumulator ring (see `springs`) per block of rows.
    scratch: Vec<f64>,
    /// Particles being dragged toward a target, sorted by particle.
    pub handles: Vec<Handle>,
    /// The aerodynamic wind's constants, when that is the model.
    pub aero: Option<Aero>,
    /// Per-particle aerodynamic force at the last [`ForceModel::prepare_at`], N.
    aero_force: Field3,
    /// Broken springs, sorted by near end (see `torn`).
    pub torn: Vec<torn::TornSpring>,
    /// Per spring of the mesh's list: false once broken (empty: none broken).
    pub alive: Vec<bool>,
    /// Counts changes of `torn`, `alive` and `triangles`.
    pub topology_generation: u64,
    /// A triangle mesh's springs, gathered per vertex (None on a grid).
    pub edges: Option<edges::EdgeSprings>,
}

/// A drag handle: a critically damped spring from a particle to a target
/// point, `F = k (target - x) - c v` with `c = 2 sqrt(k m)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle {
    pub particle: usize,
    /// m.
    pub target: Vector3<f64>,
    /// N/m.
    pub k: f64,
    /// kg/s.
    pub c: f64,
}

impl ForceModel {
    /// The force field of a validated spec on its mesh.
    pub fn new(p: &Params, mesh: &Mesh, split: Split) -> Self {
        let masses = p.masses();
        let uniform = masses.iter().all(|&m| m == p.mass);
        let inv_mass = mesh
            .pinned
            .iter()
            .zip(&masses)
            .map(|(&pinned, &m)| if pinned { 0.0 } else { 1.0 / m })
            .collect();
        let forward = springs::ForwardStencil::new(&mesh.stencil, mesh.nx, mesh.ny);
        let grid_weight = if forward.small() {
            let mut w = Field3::zeros(mesh.nx, mesh.ny);
            for q in 0..mesh.particles() {
                w.set(q, p.mass * p.gravity);
            }
            w.flat().to_vec()
        } else {
            Vec::new()
        };
        let edges = mesh
            .links
            .as_ref()
            .map(|l| edges::EdgeSprings::new(mesh, l, split.elems.div_ceil(3)));
        let scratch = match &edges {
            Some(e) => vec![0.0; e.scratch_len()],
            None => vec![0.0; mesh.ny.div_ceil(split.rows) * forward.scratch_len()],
        };
        let mut model = ForceModel {
            mass: p.mass,
            inv_mass,
            masses,
            uniform,
            grid_inv: Vec::new(),
            grid_weight,
            gravity: p.gravity,
            damping: p.damping,
            damper: p.damper,
            viscosity: p.viscosity,
            wind: p.wind_velocity,
            triangles: mesh.triangles.clone(),
            normals: Field3::zeros(mesh.nx, mesh.ny),
            cells: wind::CellNormals::of(mesh),
            split,
            forward,
            scratch,
            handles: Vec::new(),
            aero: match p.wind_model {
                WindModel::Viscous => None,
                WindModel::Aerodynamic(a) => Some(a),
            },
            aero_force: Field3::zeros(mesh.nx, mesh.ny),
            torn: Vec::new(),
            alive: Vec::new(),
            topology_generation: 0,
            edges,
        };
        if model.forward.small() {
            model.grid_inv = vec![0.0; 3 * mesh.particles()];
            for q in 0..mesh.particles() {
                model.set_inv_mass(q, model.inv_mass[q]);
            }
        }
        model
    }

    /// Per particle `1/m`, or 0 for a pinned particle.
    pub fn inv_mass(&self) -> &[f64] {
        &self.inv_mass
    }

    /// Per particle mass, kg.
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }

    /// Set particle `q`'s `1/m` (0 holds it fixed).
    pub fn set_inv_mass(&mut self, q: usize, w: f64) {
        self.inv_mass[q] = w;
        if !self.grid_inv.is_empty() {
            let nx = self.forward.nx();
            let (j, i) = (q / nx, q % nx);
            for c in 0..3 {
                self.grid_inv[3 * nx * j + c * nx + i] = w;
            }
        }
    }

    /// Whether an evaluation needs every particle's velocity before it
    /// starts (spring dampers, the aerodynamic wind), not only its row's.
    pub fn needs_all_velocities(&self) -> bool {
        self.damper > 0.0 || self.aero.is_some()
    }

    /// Whether spring `s` of the mesh's list is intact.
    pub fn is_alive(&self, s: usize) -> bool {
        self.alive.get(s).copied().unwrap_or(true)
    }

    /// Mark which triangles are gone (per triangle of the mesh's list,
    /// true = dropped): they no longer count for the normals.
    pub fn drop_triangles(&mut self, dropped: &[bool]) {
        self.cells.dropped.clear();
        self.cells.dropped.extend_from_slice(dropped);
    }

    /// The triangles dropped so far (see [`Self::drop_triangles`]).
    pub fn dropped_triangles(&self) -> &[bool] {
        &self.cells.dropped
    }

    /// Whether the wind force is on.
    pub fn has_wind(&self) -> bool {
        self.viscosity > 0.0 || self.aero.is_some()
    }

    /// Compute what depends on all positions (normals) for evaluations at `x`.
    /// Enough unless [`Self::needs_all_velocities`]; then use
    /// [`Self::prepare_at`].
    pub fn prepare(&mut self, x: &Field3) {
        if self.viscosity > 0.0 {
            wind::compute_normals(x, &mut self.cells, &mut self.normals, self.split.rows);
        }
    }

    /// [`Self::prepare`], and what depends on all velocities too (the
    /// aerodynamic force per particle), for evaluations at `(x, v)`.
    pub fn prepare_at(&mut self, x: &Field3, v: &Field3) {
        self.prepare(x);
        if let Some(aero) = &self.aero {
            aero::gather(aero, self.wind, &self.triangles, x, v, &mut self.aero_force);
        }
    }

    /// Accelerations of rows `j0..j0 + rows` at `(x, v)` into `out` (those
    /// rows' blocks), using `scratch` (one block's accumulator ring).
    /// Call [`Self::prepare`] with the same `x` first.
    pub fn accel_block(
        &self,
        j0: usize,
        x: &Field3,
        v: &Field3,
        scratch: &mut [f64],
        out: &mut [f64],
    ) {
        let len = x.row_len();
        self.begin_block(j0, x, Some(v), scratch);
        for (k, block) in out.chunks_exact_mut(len).enumerate() {
            let r = j0 + k;
            self.accel_row(
                r,
                x,
                Some(v),
                v.row(r),
                scratch,
                split_row_mut(block, x.nx()),
            );
        }
    }

    /// Whether the springs are evaluated for the whole grid at once
    /// ([`springs::grid_springs`]) when a block starts: small grids without
    /// spring dampers or broken springs. The sums are the same either way.
    fn whole_grid(&self) -> bool {
        self.edges.is_none() && self.forward.small() && self.damper == 0.0 && self.torn.is_empty()
    }

    /// Whether [`Self::accel_grid`] applies: the springs go whole-grid and
    /// no force needs the surface (no wind).
    pub fn plain_grid(&self) -> bool {
        self.whole_grid() && self.viscosity == 0.0 && self.aero.is_none()
    }

    /// Accelerations of the whole grid at `(x, v)` into `out` (flat,
    /// row-blocked), where [`Self::plain_grid`]: as [`Self::accel_row`] on
    /// every row, in single loops over the grid, with the same arithmetic
    /// in the same order (`((m g - c v) + F_handles + F_springs) / m`).
    pub fn accel_grid(&self, x: &Field3, v: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        debug_assert!(self.plain_grid());
        springs::grid_springs(x, &self.forward, scratch);
        let c = self.damping;
        if c > 0.0 {
            for ((o, w), vi) in out.iter_mut().zip(&self.grid_weight).zip(v) {
                *o = w - c * vi;
            }
        } else {
            out.copy_from_slice(&self.grid_weight);
        }
        for h in &self.handles {
            for (c, t) in [h.target.x, h.target.y, h.target.z].into_iter().enumerate() {
                let m = x.index(h.particle, c);
                out[m] += h.k * (t - x.flat()[m]) - h.c * v[m];
            }
        }
        let spring = &scratch[..out.len()];
        for ((o, f), w) in out.iter_mut().zip(spring).zip(&self.grid_inv) {
            *o = (*o + f) * w;
        }
    }

    /// The damper and the velocities it reads, when the dampers are on.
    fn damper_with<'v>(&self, v: Option<&'v Field3>) -> Option<(f64, &'v Field3)> {
        if self.damper > 0.0 {
            let v = v.expect("spring dampers need every particle's velocity");
            Some((self.damper, v))
        } else {
            None
        }
    }

    /// Start a block of rows at `j0` (see `springs`). Then call
    /// [`Self::accel_row`] for rows `j0, j0 + 1, ...` in order.
    pub fn begin_block(&self, j0: usize, x: &Field3, v: Option<&Field3>, scratch: &mut [f64]) {
        if let Some(e) = &self.edges {
            e.gather(x, self.damper_with(v), &self.alive, scratch);
            return;
        }
        if self.whole_grid() {
            springs::grid_springs(x, &self.forward, scratch);
            return;
        }
        let damper = self.damper_with(v);
        springs::begin_block(j0, x, damper, &self.forward, scratch);
        if !self.torn.is_empty() {
            for r in j0.saturating_sub(self.forward.halo)..j0 {
                torn::cancel_row(&self.torn, r, x, damper, &self.forward, scratch, false, j0);
            }
        }
    }

    /// Acceleration of row `r` into `a`, the drag and wind acting on the
    /// row's velocities `v_row`; `v` (all velocities) is read only by the
    /// spring dampers and may be `None` without them. Rows of a block go in
    /// order after [`Self::begin_block`], with the same `scratch`.
    pub fn accel_row(
        &self,
        r: usize,
        x: &Field3,
        v: Option<&Field3>,
        v_row: [&[f64]; 3],
        scratch: &mut [f64],
        a: [&mut [f64]; 3],
    ) {
        let nx = x.nx();
        let fs = &self.forward;
        let whole = self.whole_grid();
        let gathered = self.edges.is_some();
        if !whole && !gathered {
            springs::open_row(fs, r + fs.halo, scratch);
            springs::row_springs(r, x, self.damper_with(v), fs, scratch, true, 0);
            if !self.torn.is_empty() {
                torn::cancel_row(&self.torn, r, x, self.damper_with(v), fs, scratch, true, 0);
            }
        }
        let spring = if gathered {
            split_row(&scratch[..3 * nx], nx)
        } else if whole {
            springs::grid_accumulated(fs, r, scratch)
        } else {
            springs::accumulated(fs, r, scratch)
        };
        self.add_span(r, 0, x, v_row, spring, a);
    }

    /// Accelerations of a mesh's vertices `i0..i0 + len` (`len` that of
    /// `a`) into `a`, the drag and wind acting on their velocities `v_span`,
    /// with the springs' forces `gathered` by [`Self::begin_block`] (all
    /// vertices'). The same arithmetic as [`Self::accel_row`] on those
    /// vertices, so spans may go to any thread.
    pub fn accel_span(
        &self,
        i0: usize,
        x: &Field3,
        v_span: [&[f64]; 3],
        gathered: &[f64],
        a: [&mut [f64]; 3],
    ) {
        debug_assert!(self.edges.is_some());
        let (n, len) = (x.nx(), a[0].len());
        let [sx, sy, sz] = split_row(&gathered[..3 * n], n);
        let at = i0..i0 + len;
        let spring = [&sx[at.clone()], &sy[at.clone()], &sz[at]];
        self.add_span(0, i0, x, v_span, spring, a);
    }

    /// Particles `i0..i0 + len` of row `r`: `a = ((m g - c v) + F_wind +
    /// F_handles + spring) / m` (zero where pinned), `v_row`, `spring` and
    /// `a` being those particles' slices.
    fn add_span(
        &self,
        r: usize,
        i0: usize,
        x: &Field3,
        v_row: [&[f64]; 3],
        spring: [&[f64]; 3],
        a: [&mut [f64]; 3],
    ) {
        let nx = x.nx();
        let [ax, ay, az] = a;
        let len = ax.len();
        let (p0, at) = (r * nx + i0, i0..i0 + len);
        let g = [self.gravity.x, self.gravity.y, self.gravity.z];
        if self.uniform {
            gravity::set_row(self.mass, g, [&mut *ax, &mut *ay, &mut *az]);
        } else {
            let m = &self.masses[p0..p0 + len];
            gravity::set_row_of(m, g, [&mut *ax, &mut *ay, &mut *az]);
        }
        if self.damping > 0.0 {
            drag::add_row(self.damping, v_row, [&mut *ax, &mut *ay, &mut *az]);
        }
        if self.aero.is_some() {
            let [fx, fy, fz] = self.aero_force.row(r);
            for (c, f) in [&mut *ax, &mut *ay, &mut *az].into_iter().zip([fx, fy, fz]) {
                for (ci, fi) in c.iter_mut().zip(&f[at.clone()]) {
                    *ci += fi;
                }
            }
        }
        if self.viscosity > 0.0 {
            let [nx_, ny_, nz_] = self.normals.row(r);
            let n = [&nx_[at.clone()], &ny_[at.clone()], &nz_[at.clone()]];
            wind::add_row(
                self.viscosity,
                self.wind,
                n,
                v_row,
                [&mut *ax, &mut *ay, &mut *az],
            );
        }
        if !self.handles.is_empty() {
            let [xr, yr, zr] = x.row(r);
            for h in self.handles.iter().filter(|h| h.particle / nx == r) {
                let i = h.particle % nx;
                if !at.contains(&i) {
                    continue;
                }
                let m = i - i0;
                ax[m] += h.k * (h.target.x - xr[i]) - h.c * v_row[0][m];
                ay[m] += h.k * (h.target.y - yr[i]) - h.c * v_row[1][m];
                az[m] += h.k * (h.target.z - zr[i]) - h.c * v_row[2][m];
            }
        }
        let inv = &self.inv_mass[p0..p0 + len];
        for (c, s) in [ax, ay, az].into_iter().zip(spring) {
            for ((ac, f), w) in c.iter_mut().zip(s).zip(inv) {
                *ac = (*ac + f) * w;
            }
        }
    }

    /// Per-row power sums at velocities `v` (row `j`): `[sum |v|^2, sum over
    /// free particles of F_wind . v]`, the latter with the normals of the last
    /// [`Self::prepare`] (the aerodynamic force of the last
    /// [`Self::prepare_at`]). Drag power is `c` times the first.
    pub fn row_power(&self, j: usize, v: [&[f64]; 3]) -> [f64; 2] {
        self.span_power(j, 0, v)
    }

    /// [`Self::row_power`] over particles `i0..i0 + len` of row `j` (`v`
    /// their velocities, `len` long).
    pub fn span_power(&self, j: usize, i0: usize, v: [&[f64]; 3]) -> [f64; 2] {
        let [vx, vy, vz] = v;
        let len = vx.len();
        let nx = self.normals.nx();
        let (p0, at) = (j * nx + i0, i0..i0 + len);
        let mut v2 = 0.0;
        for m in 0..len {
            v2 += vx[m] * vx[m] + vy[m] * vy[m] + vz[m] * vz[m];
        }
        let mut wind_power = 0.0;
        let inv = &self.inv_mass[p0..p0 + len];
        if self.aero.is_some() {
            let [fx, fy, fz] = self.aero_force.row(j);
            let (fx, fy, fz) = (&fx[at.clone()], &fy[at.clone()], &fz[at]);
            for m in 0..len {
                if inv[m] > 0.0 {
                    wind_power += fx[m] * vx[m] + fy[m] * vy[m] + fz[m] * vz[m];
                }
            }
        } else if self.has_wind() {
            let [nx_, ny_, nz_] = self.normals.row(j);
            let n = [&nx_[at.clone()], &ny_[at.clone()], &nz_[at]];
            for m in 0..len {
                if inv[m] > 0.0 {
                    let vp = Vector3::new(vx[m], vy[m], vz[m]);
                    let np = Vector3::new(n[0][m], n[1][m], n[2][m]);
                    wind_power += wind::force_at(self.viscosity, self.wind, np, vp).dot(&vp);
                }
            }
        }
        [v2, wind_power]
    }

    /// Take the per-block spring scratch out, for a caller that drives its
    /// own parallel pass over blocks with [`Self::accel_block`]; give it back
    /// with [`Self::put_scratch`]. Blocks are `split.rows` rows each.
    pub fn take_scratch(&mut self) -> Vec<f64> {
        std::mem::take(&mut self.scratch)
    }

    /// Give back what [`Self::take_scratch`] took.
    pub fn put_scratch(&mut self, scratch: Vec<f64>) {
        self.scratch = scratch;
    }

    /// Scratch length of one block.
    pub fn block_scratch_len(&self) -> usize {
        match &self.edges {
            Some(e) => e.scratch_len(),
            None => self.forward.scratch_len(),
        }
    }

    /// Accelerations of every particle at `(x, v)` into `a` (on small
    /// grids without wind, in single loops: [`Self::accel_grid`]).
    pub fn accelerations(&mut self, x: &Field3, v: &Field3, a: &mut Field3) {
        self.prepare_at(x, v);
        let mut scratch = std::mem::take(&mut self.scratch);
        if self.plain_grid() {
            self.accel_grid(x, v.flat(), &mut scratch, a.flat_mut());
            self.scratch = scratch;
            return;
        }
        if self.edges.is_some() {
            self.accel_mesh(x, v, &mut scratch, a);
            self.scratch = scratch;
            return;
        }
        let block = self.split.rows * x.row_len();
        let this = &*self;
        a.flat_mut()
            .par_chunks_mut(block)
            .zip(scratch.par_chunks_mut(this.forward.scratch_len()))
            .enumerate()
            .for_each(|(b, (out, ring))| this.accel_block(b * this.split.rows, x, v, ring, out));
        self.scratch = scratch;
    }

    /// A mesh's accelerations at `(x, v)` into `a`: the springs gathered,
    /// then [`Self::accel_span`] per span of vertices, on any thread.
    fn accel_mesh(&self, x: &Field3, v: &Field3, scratch: &mut [f64], a: &mut Field3) {
        let n = x.nx();
        self.begin_block(0, x, Some(v), scratch);
        let gathered = &*scratch;
        let vs = split_row(v.flat(), n);
        spans_mut(a.flat_mut(), n)
            .into_par_iter()
            .enumerate()
            .for_each(|(k, out)| {
                let at = k * MESH_SPAN..k * MESH_SPAN + out[0].len();
                let v_span = [&vs[0][at.clone()], &vs[1][at.clone()], &vs[2][at.clone()]];
                self.accel_span(at.start, x, v_span, gathered, out);
            });
    }

    /// Accelerations at `(x, v)` into `a`, then `finish(first_row, a_block,
    /// other_block)` on each block of rows while it is hot in cache
    /// (`other` is a field the caller updates from the new accelerations).
    pub fn accelerations_then<F>(
        &mut self,
        x: &Field3,
        v: &Field3,
        a: &mut Field3,
        other: &mut Field3,
        finish: F,
    ) where
        F: Fn(usize, &[f64], &mut [f64]) + Sync,
    {
        self.prepare_at(x, v);
        let mut scratch = std::mem::take(&mut self.scratch);
        if self.plain_grid() {
            self.accel_grid(x, v.flat(), &mut scratch, a.flat_mut());
            finish(0, a.flat(), other.flat_mut());
            self.scratch = scratch;
            return;
        }
        if self.edges.is_some() {
            // One row: the accelerations by spans, then `finish` on it.
            self.accel_mesh(x, v, &mut scratch, a);
            finish(0, a.flat(), other.flat_mut());
            self.scratch = scratch;
            return;
        }
        let block = self.split.rows * x.row_len();
        let this = &*self;
        a.flat_mut()
            .par_chunks_mut(block)
            .zip(other.flat_mut().par_chunks_mut(block))
            .zip(scratch.par_chunks_mut(this.forward.scratch_len()))
            .enumerate()
            .for_each(|(b, ((out, oth), ring))| {
                let j0 = b * this.split.rows;
                this.accel_block(j0, x, v, ring, out);
                finish(j0, out, oth);
            });
        self.scratch = scratch;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::spec::ClothSpec;

    #[test]
    fn small_grids_accelerations_in_single_loops_are_the_per_row_ones_to_the_bit() {
        let mut spec = ClothSpec::example();
        (spec.grid.nx, spec.grid.ny) = (9, 6);
        let p = Params::from_spec(&spec).expect("a valid spec");
        let mesh = Mesh::new(&p);
        let mut f = ForceModel::new(&p, &mesh, Split::new(mesh.nx, mesh.ny, 1));
        f.handles.push(Handle {
            particle: 31,
            target: Vector3::new(0.2, -0.1, 0.3),
            k: 400.0,
            c: 40.0,
        });
        assert!(f.plain_grid());
        let mut x = mesh.x0.clone();
        let mut v = Field3::zeros(mesh.nx, mesh.ny);
        for q in 0..mesh.particles() {
            let s = q as f64;
            x.set(
                q,
                x.get(q) + 0.01 * Vector3::new(s.sin(), (2.0 * s).cos(), (3.0 * s).sin()),
            );
            v.set(q, Vector3::new((5.0 * s).cos(), s.sin(), 0.5));
        }
        let mut whole = Field3::zeros(mesh.nx, mesh.ny);
        f.accelerations(&x, &v, &mut whole);
        let mut rows = Field3::zeros(mesh.nx, mesh.ny);
        let mut scratch = f.take_scratch();
        f.accel_block(0, &x, &v, &mut scratch, rows.flat_mut());
        let bits = |a: &Field3| a.flat().iter().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert!(rows.flat().iter().any(|c| c.abs() > 1.0), "forces act");
        assert_eq!(bits(&whole), bits(&rows));
    }
}
