//! Implicit (backward) Euler after Baraff & Witkin (1998), for large steps.
//!
//! Backward Euler, `v1 = v0 + h M^-1 f(x1, v1)`, `x1 = x0 + h v1`, with the
//! force linearised about `(x0, v0)` is one linear solve per step for
//! `dv = v1 - v0`:
//!
//! ```text
//! (M - h df/dv - h^2 df/dx) dv = h (f0 + h df/dx v0)
//! x1 = x0 + h (v0 + dv)
//! ```
//!
//! First order and L-stable: it is stable at any step and damps the modes
//! it cannot resolve, so a stiff cloth can be stepped at 1e-2 s where the
//! explicit schemes need about 1e-4 s. Contributions to the Jacobians:
//!
//! - springs, `df/dx`: the blocks `K_s` of `linsolve`, with the transverse
//!   factor `1 - L0 / l` clamped at 0 for compressed springs (Choi & Ko
//!   2002), which keeps the system positive definite;
//! - spring dampers, `df/dv`: `-kd u u^T` per spring (their position
//!   derivative is left out, as Baraff & Witkin do);
//! - linear drag, `df/dv = -c I`;
//! - viscous wind, `df/dv = -k_f n n^T` at each particle, the normals taken
//!   at `x0` (their dependence on the positions is left out: it is not
//!   symmetric and small against the springs);
//! - drag handles (a dragged particle follows its target): `df/dx = -k I`,
//!   `df/dv = -c I`;
//! - pins: Baraff & Witkin's filter (see `linsolve`): a pinned particle's
//!   `dv` is held at zero.
//!
//! The system is symmetric positive definite and is solved by conjugate
//! gradients with a Jacobi preconditioner, matrix-free (why: `linsolve`),
//! starting from the previous step's `dv`, to the relative tolerance
//! `integrator.cg_tolerance` or at most `integrator.cg_max_iterations`
//! iterations; the iterations of the last step are an observable
//! (`cg_iterations`).
//!
//! Energy: with a convex elastic energy, exact backward Euler loses
//! `h v1^T C v1 + |dv|_M^2 / 2` per step and never gains; the linearised
//! step keeps this up to the linearisation and the CG residual, as
//! `tests/implicit.rs` checks on the report's set-ups.
//!
//! The solve runs on one thread, particles in flat order (the step count,
//! not the step, is what large steps cut); the force evaluation is the
//! shared parallel one. Results do not depend on the thread count.

use nalgebra::Matrix3;

use super::Integrator;
use crate::cloth::forces::ForceModel;
use crate::cloth::linsolve::{Cg, Hessian, Operator, SpringJacobian, V3, filter};
use crate::cloth::mesh::{Springs, springs_of};
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State};

/// Implicit Euler: the spring list, Jacobian blocks and solver buffers.
#[derive(Debug, Clone)]
pub struct ImplicitEuler {
    tolerance: f64,
    max_iterations: u32,
    /// Built on the first step from the force model's stencil, less the
    /// broken springs; built again when they change.
    springs: Option<Springs>,
    /// The force model's `topology_generation` the spring list is of.
    generation: u64,
    jac: SpringJacobian,
    cg: Cg,
    acc: Field3,
    x: Vec<V3>,
    v: Vec<V3>,
    b: Vec<V3>,
    kv: Vec<V3>,
    dv: Vec<V3>,
    inv: Vec<V3>,
    diag: Vec<Matrix3<f64>>,
    handle_diag: Vec<Matrix3<f64>>,
    free: Vec<bool>,
    iterations: u32,
}

impl ImplicitEuler {
    pub fn new(nx: usize, ny: usize, tolerance: f64, max_iterations: u32) -> Self {
        let n = nx * ny;
        Self {
            tolerance,
            max_iterations,
            springs: None,
            generation: 0,
            jac: SpringJacobian::default(),
            cg: Cg::default(),
            acc: Field3::zeros(nx, ny),
            x: vec![V3::zeros(); n],
            v: vec![V3::zeros(); n],
            b: vec![V3::zeros(); n],
            kv: vec![V3::zeros(); n],
            dv: vec![V3::zeros(); n],
            inv: Vec::with_capacity(n),
            diag: vec![Matrix3::zeros(); n],
            handle_diag: vec![Matrix3::zeros(); n],
            free: vec![true; n],
            iterations: 0,
        }
    }
}

/// The springs of `all` whose `alive` entry is true.
fn intact(all: &Springs, alive: &[bool]) -> Springs {
    let mut out = Springs::default();
    for s in (0..all.len()).filter(|&s| alive[s]) {
        out.a.push(all.a[s]);
        out.b.push(all.b[s]);
        out.rest.push(all.rest[s]);
        out.k.push(all.k[s]);
        out.family.push(all.family[s]);
    }
    out
}

impl Integrator for ImplicitEuler {
    fn method(&self) -> Method {
        Method::ImplicitEuler
    }

    fn reset(&mut self) {
        self.dv.fill(V3::zeros());
    }

    fn solver_iterations(&self) -> u32 {
        self.iterations
    }

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        h: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        let (nx, ny) = (s.x.nx(), s.x.ny());
        if self.generation != forces.topology_generation {
            self.springs = None;
            self.generation = forces.topology_generation;
        }
        let springs: &Springs = self.springs.get_or_insert_with(|| {
            let all = springs_of(&forces.forward.terms, nx, ny);
            if forces.alive.is_empty() {
                all
            } else {
                intact(&all, &forces.alive)
            }
        });
        // f0 = m a at (x0, v0); this also prepares the normals at x0.
        forces.accelerations(&s.x, &s.v, &mut self.acc);
        let m = forces.mass;
        for p in 0..self.x.len() {
            self.x[p] = s.x.get(p);
            self.v[p] = s.v.get(p);
            self.free[p] = forces.inv_mass[p] > 0.0;
            let mut d = Matrix3::identity() * (m + h * forces.damping);
            if forces.has_wind() {
                let n = forces.normals.get(p);
                d += n * n.transpose() * (h * forces.viscosity);
            }
            self.diag[p] = d;
            self.handle_diag[p] = Matrix3::zeros();
        }
        for hd in &forces.handles {
            let i = Matrix3::identity();
            self.diag[hd.particle] += i * (h * hd.c + h * h * hd.k);
            self.handle_diag[hd.particle] = i * hd.k;
        }
        self.jac.update(springs, &self.x, Hessian::Clamped);
        // b = h f0 - h^2 (-df/dx) v0.
        let stiffness = Operator {
            springs,
            jac: &self.jac,
            diag: &self.handle_diag,
            w_stiff: 1.0,
            w_damp: 0.0,
            free: &self.free,
        };
        stiffness.apply(&self.v, &mut self.kv);
        for p in 0..self.b.len() {
            self.b[p] = self.acc.get(p) * (m * h) - self.kv[p] * (h * h);
        }
        filter(&self.free, &mut self.b);
        let system = Operator {
            diag: &self.diag,
            w_stiff: h * h,
            w_damp: h * forces.damper,
            ..stiffness
        };
        system.inverse_diagonal(&mut self.inv);
        let out = self.cg.solve(
            &system,
            &self.inv,
            &self.b,
            &mut self.dv,
            self.tolerance,
            self.max_iterations,
        );
        self.iterations = out.iterations;
        for p in 0..self.x.len() {
            let v1 = self.v[p] + self.dv[p];
            s.v.set(p, v1);
            s.x.set(p, self.x[p] + v1 * h);
        }
        false
    }
}
