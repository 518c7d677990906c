//! Forces on the particles (model.md section 2), one file per force.
//!
//! [`ForceModel`] composes them row by row: gravity sets the row, drag, wind
//! and the springs add to it, and the sum times `1/m` (zero for pinned
//! particles) is the acceleration. Everything a row needs that depends on
//! all positions (the surface normals) is prepared once per evaluation.

pub mod drag;
pub mod gravity;
pub mod gusts;
pub mod springs;
pub mod wind;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::mesh::{Mesh, StencilTerm};
use super::par::Split;
use super::params::Params;
use super::state::{Field3, split_row_mut};

/// The force field: everything needed to turn (x, v) into accelerations.
#[derive(Debug, Clone)]
pub struct ForceModel {
    /// Particle mass, kg.
    pub mass: f64,
    /// Per particle `1/m`, or 0 for a pinned particle.
    pub inv_mass: Vec<f64>,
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
    pub stencil: Vec<StencilTerm>,
    pub triangles: Vec<[u32; 3]>,
    /// Unit normals at the positions of the last [`ForceModel::prepare`].
    pub normals: Field3,
    pub split: Split,
}

impl ForceModel {
    /// The force field of a validated spec on its mesh.
    pub fn new(p: &Params, mesh: &Mesh, split: Split) -> Self {
        let inv_mass = mesh
            .pinned
            .iter()
            .map(|&pinned| if pinned { 0.0 } else { 1.0 / p.mass })
            .collect();
        ForceModel {
            mass: p.mass,
            inv_mass,
            gravity: p.gravity,
            damping: p.damping,
            damper: p.damper,
            viscosity: p.viscosity,
            wind: p.wind_velocity,
            stencil: mesh.stencil.clone(),
            triangles: mesh.triangles.clone(),
            normals: Field3::zeros(mesh.nx, mesh.ny),
            split,
        }
    }

    /// Whether the wind force is on.
    pub fn has_wind(&self) -> bool {
        self.viscosity > 0.0
    }

    /// Compute what depends on all positions (normals) for evaluations at `x`.
    pub fn prepare(&mut self, x: &Field3) {
        if self.has_wind() {
            wind::compute_normals(x, &self.triangles, &mut self.normals);
        }
    }

    /// Acceleration of row `j` at `(x, v)` into `a`. Call [`Self::prepare`]
    /// with the same `x` first.
    pub fn accel_row(&self, j: usize, x: &Field3, v: &Field3, a: [&mut [f64]; 3]) {
        let [ax, ay, az] = a;
        let g = [self.gravity.x, self.gravity.y, self.gravity.z];
        gravity::set_row(self.mass, g, [&mut *ax, &mut *ay, &mut *az]);
        let vr = v.row(j);
        if self.damping > 0.0 {
            drag::add_row(self.damping, vr, [&mut *ax, &mut *ay, &mut *az]);
        }
        if self.has_wind() {
            let n = self.normals.row(j);
            wind::add_row(self.viscosity, self.wind, n, vr, [&mut *ax, &mut *ay, &mut *az]);
        }
        springs::add_hooke_row(j, x, &self.stencil, [&mut *ax, &mut *ay, &mut *az]);
        if self.damper > 0.0 {
            springs::add_damper_row(j, x, v, &self.stencil, self.damper, [&mut *ax, &mut *ay, &mut *az]);
        }
        let nx = x.nx();
        let inv = &self.inv_mass[j * nx..(j + 1) * nx];
        for c in [ax, ay, az] {
            for (ac, w) in c.iter_mut().zip(inv) {
                *ac *= w;
            }
        }
    }

    /// Accelerations of every particle at `(x, v)` into `a`.
    pub fn accelerations(&mut self, x: &Field3, v: &Field3, a: &mut Field3) {
        self.prepare(x);
        let (nx, len) = (x.nx(), x.row_len());
        let this = &*self;
        a.flat_mut()
            .par_chunks_mut(len)
            .with_min_len(this.split.rows)
            .enumerate()
            .for_each(|(j, block)| this.accel_row(j, x, v, split_row_mut(block, nx)));
    }
}
