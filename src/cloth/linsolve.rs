//! The cloth's sparse symmetric systems: spring Jacobian blocks, the
//! operator they make with per-particle blocks, and a filtered
//! preconditioned conjugate gradient solver, and the linearised implicit
//! step built on them. Shared by implicit Euler
//! (`integrators::implicit_euler`), BDF2 (`integrators::bdf2`) and the
//! rest-shape solver (`equilibrium`).
//!
//! # The linearised implicit step
//!
//! Both implicit integrators take a step of the form
//!
//! ```text
//! v1 = v0 + dv,   x1 = x0 + s + g v1,   M v1 = M (v0 + w) + g f(x1, v1)
//! ```
//!
//! with a coefficient `g` and shifts `s`, `w` from the method's history
//! (backward Euler: `g = h`, `s = w = 0`; BDF2: `g = 2h/3`,
//! `s = (x0 - x_-1) / 3`, `w = (v0 - v_-1) / 3`, see `integrators::bdf2`).
//! With the force linearised about the current state,
//! `f(x1, v1) ~ f0 + J_x (x1 - x0) + J_v dv` and `x1 - x0 = s + g v0 + g dv`:
//!
//! ```text
//! (M - g J_v - g^2 J_x) dv = M w + g (f0 + J_x (s + g v0))
//! ```
//!
//! [`LinearisedStep`] assembles this system for any `g` (the per-particle
//! blocks `m I - g J_v` and the spring weights `g^2` and `g kd`), solves it
//! and applies the update.
//!
//! # Spring Jacobian
//!
//! For a spring from p to q with `d = x_q - x_p`, `l = |d|`, `u = d / l`,
//! the force on p is `f_p = K (l - L0) u` and
//!
//! ```text
//! df_p/dx_q = K_s = K [ u u^T + (1 - L0 / l) (I - u u^T) ],
//! df_p/dx_p = -K_s,   df_q/dx_q = -K_s,   df_q/dx_p = K_s.
//! ```
//!
//! A compressed spring (`l < L0`) makes the transverse term negative and the
//! system indefinite. With [`Hessian::Clamped`] the factor `1 - L0 / l` is
//! clamped at 0 (Choi & Ko 2002; the usual practice after Baraff & Witkin
//! 1998), so every `K_s` is positive semi-definite and so is the whole
//! stiffness operator; the price is a Jacobian that is exact only for
//! springs at or above their rest length. [`Hessian::Exact`] keeps the
//! term (Newton's method on the energy, which regularises instead).
//!
//! # Why element-by-element and matrix-free
//!
//! The operator is never assembled into a sparse matrix. Each spring's
//! 3 x 3 block is formed once per solve (one square root and one division
//! per spring, as in the force) and kept in a flat array in the order of the
//! mesh's spring list; a product `A z` is then one pass over the particles
//! (their blocks) and one over the springs, `t = w_k K_s (z_p - z_q) + w_d u
//! (u . (z_p - z_q))`, added to p and taken from q. That is the same memory
//! traffic as a compressed-row matrix of the grid's 3 x 3 blocks, without
//! building an index structure, and the two ends get exactly opposite terms
//! (so a solve moves no momentum beyond its residual). The sums run in a
//! fixed order on one thread: results do not depend on the thread count.
//!
//! # Constraints
//!
//! Pinned particles are held by Baraff & Witkin's filter: the operator, the
//! preconditioner and the right-hand side are zero at constrained particles,
//! so conjugate gradients never moves them (the filter `S` of their modified
//! PCG, for constraints that fix all three components).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Matrix3, Vector3};

use super::checkpoint::{CheckpointError, Reader, Writer};
use super::forces::ForceModel;
use super::mesh::{Springs, springs_of};
use super::state::{Field3, State};

/// A 3-vector per particle, flat index order.
pub type V3 = Vector3<f64>;

/// Which spring Jacobian to form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hessian {
    /// `1 - L0 / l` clamped at 0: positive semi-definite.
    Clamped,
    /// The exact Jacobian (indefinite for compressed springs).
    Exact,
}

/// Per-spring blocks at one set of positions.
#[derive(Debug, Clone, Default)]
pub struct SpringJacobian {
    /// `K_s` of each spring (see the module docs).
    pub stiff: Vec<Matrix3<f64>>,
    /// Unit vector `u` from the first end to the second.
    pub dir: Vec<V3>,
}

impl SpringJacobian {
    /// Form every spring's block at positions `x`.
    pub fn update(&mut self, springs: &Springs, x: &[V3], hessian: Hessian) {
        let n = springs.len();
        self.stiff.resize(n, Matrix3::zeros());
        self.dir.resize(n, V3::zeros());
        for s in 0..n {
            let d = x[springs.b[s] as usize] - x[springs.a[s] as usize];
            let l = d.norm();
            let u = if l > 0.0 { d / l } else { V3::zeros() };
            let uu = u * u.transpose();
            let mut transverse = if l > 0.0 {
                1.0 - springs.rest[s] / l
            } else {
                0.0
            };
            if hessian == Hessian::Clamped {
                transverse = transverse.max(0.0);
            }
            self.stiff[s] = (uu + (Matrix3::identity() - uu) * transverse) * springs.k[s];
            self.dir[s] = u;
        }
    }
}

/// `A z = D_p z_p + sum over springs of (w_k K_s + w_d u u^T)(z_p - z_q)`
/// (added at p, taken at q), zero at constrained particles.
#[derive(Debug, Clone, Copy)]
pub struct Operator<'a> {
    pub springs: &'a Springs,
    pub jac: &'a SpringJacobian,
    /// Per-particle block (mass, drag, wind, drag handles...).
    pub diag: &'a [Matrix3<f64>],
    /// Weight of the spring stiffness blocks.
    pub w_stiff: f64,
    /// Weight of `u u^T` per spring (the spring dampers' `h kd`).
    pub w_damp: f64,
    /// Per particle: free to move (the filter is 1), else 0.
    pub free: &'a [bool],
}

impl Operator<'_> {
    /// `out = A z`.
    pub fn apply(&self, z: &[V3], out: &mut [V3]) {
        for ((o, d), zp) in out.iter_mut().zip(self.diag).zip(z) {
            *o = d * zp;
        }
        let sp = self.springs;
        for s in 0..sp.len() {
            let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
            let dz = z[a] - z[b];
            let mut t = self.jac.stiff[s] * dz * self.w_stiff;
            if self.w_damp != 0.0 {
                let u = self.jac.dir[s];
                t += u * (self.w_damp * u.dot(&dz));
            }
            out[a] += t;
            out[b] -= t;
        }
        filter(self.free, out);
    }

    /// The inverse of the operator's diagonal (Jacobi preconditioner), zero
    /// at constrained particles.
    pub fn inverse_diagonal(&self, inv: &mut Vec<V3>) {
        inv.clear();
        inv.extend(self.diag.iter().map(|d| d.diagonal()));
        let sp = self.springs;
        for s in 0..sp.len() {
            let u = self.jac.dir[s];
            let t = self.jac.stiff[s].diagonal() * self.w_stiff + u.component_mul(&u) * self.w_damp;
            inv[sp.a[s] as usize] += t;
            inv[sp.b[s] as usize] += t;
        }
        for (d, &free) in inv.iter_mut().zip(self.free) {
            *d = if free {
                d.map(|c| if c > 0.0 { 1.0 / c } else { 0.0 })
            } else {
                V3::zeros()
            };
        }
    }
}

/// Zero the constrained particles' entries.
pub fn filter(free: &[bool], z: &mut [V3]) {
    for (zp, &f) in z.iter_mut().zip(free) {
        if !f {
            *zp = V3::zeros();
        }
    }
}

fn dot(a: &[V3], b: &[V3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p.dot(q)).sum()
}

/// How a conjugate gradient solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgOutcome {
    /// Iterations taken (operator products after the first residual).
    pub iterations: u32,
    /// Reached `|r|_P <= tolerance |b|_P`.
    pub converged: bool,
    /// Met a direction of non-positive curvature (the operator is not
    /// positive definite there); the solution so far is kept.
    pub indefinite: bool,
}

/// Preconditioned conjugate gradients with reusable buffers.
#[derive(Debug, Clone, Default)]
pub struct Cg {
    r: Vec<V3>,
    z: Vec<V3>,
    p: Vec<V3>,
    q: Vec<V3>,
    /// When set, a solve looks at it every [`CANCEL_EVERY`] iterations and
    /// stops (unconverged) once it is true.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Iterations between two looks at [`Cg::cancel`].
const CANCEL_EVERY: u32 = 16;

impl Cg {
    /// A solver whose solves stop once `cancel` turns true.
    pub fn cancellable(cancel: Arc<AtomicBool>) -> Self {
        Cg {
            cancel: Some(cancel),
            ..Cg::default()
        }
    }

    /// Solve `A x = b` from the guess in `x` (filtered first), with the
    /// Jacobi preconditioner `inv_diag`, to `|r|_P <= tolerance |b|_P` in
    /// the norm `|r|_P^2 = r^T P r`, or `max_iterations`.
    pub fn solve(
        &mut self,
        op: &Operator<'_>,
        inv_diag: &[V3],
        b: &[V3],
        x: &mut [V3],
        tolerance: f64,
        max_iterations: u32,
    ) -> CgOutcome {
        let n = b.len();
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q] {
            v.resize(n, V3::zeros());
        }
        filter(op.free, x);
        op.apply(x, &mut self.q);
        for m in 0..n {
            self.r[m] = b[m] - self.q[m];
            self.z[m] = self.r[m].component_mul(&inv_diag[m]);
        }
        filter(op.free, &mut self.r);
        let bb: f64 = b
            .iter()
            .zip(inv_diag)
            .map(|(bp, ip)| bp.dot(&bp.component_mul(ip)))
            .sum();
        let target = tolerance * tolerance * bb;
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        let mut out = CgOutcome {
            iterations: 0,
            converged: rz <= target,
            indefinite: false,
        };
        while !out.converged && out.iterations < max_iterations {
            if out.iterations.is_multiple_of(CANCEL_EVERY)
                && self
                    .cancel
                    .as_ref()
                    .is_some_and(|c| c.load(Ordering::Relaxed))
            {
                break;
            }
            op.apply(&self.p, &mut self.q);
            let pq = dot(&self.p, &self.q);
            if pq.is_nan() || pq <= 0.0 {
                out.indefinite = true;
                break;
            }
            let alpha = rz / pq;
            for m in 0..n {
                x[m] += self.p[m] * alpha;
                self.r[m] -= self.q[m] * alpha;
                self.z[m] = self.r[m].component_mul(&inv_diag[m]);
            }
            out.iterations += 1;
            let rz_new = dot(&self.r, &self.z);
            out.converged = rz_new <= target;
            let beta = rz_new / rz;
            rz = rz_new;
            for m in 0..n {
                self.p[m] = self.z[m] + self.p[m] * beta;
            }
        }
        out
    }
}

/// The history terms of a linearised implicit step (see the module docs):
/// `s` shifts the positions, `w` the velocities, per particle.
#[derive(Debug, Clone, Copy)]
pub struct Shifts<'a> {
    pub s: &'a [V3],
    pub w: &'a [V3],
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

/// One linearised implicit step, `(M - g J_v - g^2 J_x) dv = M w + g (f0 +
/// J_x (s + g v0))` (module docs): the spring list, Jacobian blocks and
/// solver buffers, reused from step to step.
///
/// Contributions to the Jacobians (the same for every `g`):
///
/// - springs, `J_x`: the blocks `K_s` with [`Hessian::Clamped`];
/// - spring dampers, `J_v`: `-kd u u^T` per spring (their position
///   derivative is left out, as Baraff & Witkin do);
/// - linear drag, `J_v = -c I`;
/// - viscous wind, `J_v = -k_f n n^T` at each particle, the normals taken
///   at `x0` (their dependence on the positions is left out: it is not
///   symmetric and small against the springs);
/// - drag handles: `J_x = -k I`, `J_v = -c I`;
/// - pins: the filter, `dv = 0` (and no shift) at a pinned particle.
#[derive(Debug, Clone)]
pub struct LinearisedStep {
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
    /// Positions and velocities at the start of the last step.
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    b: Vec<V3>,
    y: Vec<V3>,
    ky: Vec<V3>,
    dv: Vec<V3>,
    inv: Vec<V3>,
    diag: Vec<Matrix3<f64>>,
    handle_diag: Vec<Matrix3<f64>>,
    /// Per particle: not pinned.
    pub free: Vec<bool>,
    iterations: u32,
}

impl LinearisedStep {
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
            y: vec![V3::zeros(); n],
            ky: vec![V3::zeros(); n],
            dv: vec![V3::zeros(); n],
            inv: Vec::with_capacity(n),
            diag: vec![Matrix3::zeros(); n],
            handle_diag: vec![Matrix3::zeros(); n],
            free: vec![true; n],
            iterations: 0,
        }
    }

    /// Conjugate gradient iterations of the last step.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Forget the last solution (the next solve starts from `dv = 0`).
    pub fn reset(&mut self) {
        self.dv.fill(V3::zeros());
    }

    /// The last solution (the next solve's first guess) and its
    /// iterations, for a checkpoint.
    pub fn save_history(&self, w: &mut Writer) {
        w.vec3s(&self.dv);
        w.u64(u64::from(self.iterations));
    }

    /// Read back what [`Self::save_history`] wrote.
    pub fn load_history(&mut self, r: &mut Reader) -> Result<(), CheckpointError> {
        r.vec3s_into(&mut self.dv, "the implicit step's last solution")?;
        let n = r.u64("the implicit step's iterations")?;
        self.iterations = u32::try_from(n).map_err(|_| {
            CheckpointError(format!("the implicit step's iterations: {n} is too many"))
        })?;
        Ok(())
    }

    /// Copy the state into [`Self::x`], [`Self::v`] and [`Self::free`]
    /// (what the method needs to form its shifts), before [`Self::step`].
    pub fn load(&mut self, s: &State, forces: &ForceModel) {
        for p in 0..self.x.len() {
            self.x[p] = s.x.get(p);
            self.v[p] = s.v.get(p);
            self.free[p] = forces.inv_mass()[p] > 0.0;
        }
    }

    /// One step with coefficient `g` and the history `shifts` (none: zero),
    /// from the state [`Self::load`] copied; writes `x1`, `v1` into `s`.
    pub fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        g: f64,
        shifts: Option<Shifts<'_>>,
    ) {
        let (nx, ny) = (s.x.nx(), s.x.ny());
        if self.generation != forces.topology_generation {
            self.springs = None;
            self.generation = forces.topology_generation;
        }
        let springs: &Springs = self.springs.get_or_insert_with(|| {
            let all = match &forces.edges {
                Some(e) => e.list.clone(),
                None => springs_of(&forces.forward.terms, nx, ny),
            };
            if forces.alive.is_empty() {
                all
            } else {
                intact(&all, &forces.alive)
            }
        });
        // f0 = m a at (x0, v0); this also prepares the normals at x0.
        forces.accelerations(&s.x, &s.v, &mut self.acc);
        for p in 0..self.x.len() {
            let m = forces.masses()[p];
            let mut d = Matrix3::identity() * (m + g * forces.damping);
            if forces.has_wind() {
                let n = forces.normals.get(p);
                d += n * n.transpose() * (g * forces.viscosity);
            }
            self.diag[p] = d;
            self.handle_diag[p] = Matrix3::zeros();
            // y = s + g v0, where -J_x is applied below.
            self.y[p] = self.v[p] * g;
            if let Some(sh) = shifts {
                self.y[p] += sh.s[p];
            }
        }
        for hd in &forces.handles {
            let i = Matrix3::identity();
            self.diag[hd.particle] += i * (g * hd.c + g * g * hd.k);
            self.handle_diag[hd.particle] = i * hd.k;
        }
        self.jac.update(springs, &self.x, Hessian::Clamped);
        // b = M w + g f0 - g (-J_x) y.
        let stiffness = Operator {
            springs,
            jac: &self.jac,
            diag: &self.handle_diag,
            w_stiff: 1.0,
            w_damp: 0.0,
            free: &self.free,
        };
        stiffness.apply(&self.y, &mut self.ky);
        for p in 0..self.b.len() {
            let m = forces.masses()[p];
            self.b[p] = (self.acc.get(p) * m - self.ky[p]) * g;
            if let Some(sh) = shifts {
                self.b[p] += sh.w[p] * m;
            }
        }
        filter(&self.free, &mut self.b);
        let system = Operator {
            diag: &self.diag,
            w_stiff: g * g,
            w_damp: g * forces.damper,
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
            let mut x1 = self.x[p] + v1 * g;
            if let Some(sh) = shifts {
                x1 += sh.s[p];
            }
            s.v.set(p, v1);
            s.x.set(p, x1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::mesh::Family;

    /// A chain of three particles, the first pinned, two unit springs.
    fn chain() -> (Springs, Vec<V3>, Vec<bool>) {
        let springs = Springs {
            a: vec![0, 1],
            b: vec![1, 2],
            rest: vec![1.0, 1.0],
            k: vec![10.0, 10.0],
            family: vec![Family::Structural; 2],
        };
        let x = vec![V3::zeros(), V3::new(1.5, 0.0, 0.0), V3::new(2.5, 0.5, 0.0)];
        (springs, x, vec![false, true, true])
    }

    #[test]
    fn the_spring_block_is_the_derivative_of_the_force() {
        let (springs, x, _) = chain();
        let mut jac = SpringJacobian::default();
        jac.update(&springs, &x, Hessian::Exact);
        let force = |x: &[V3]| {
            let d = x[1] - x[0];
            d * (10.0 * (d.norm() - 1.0) / d.norm())
        };
        let h = 1e-6;
        for c in 0..3 {
            let mut xp = x.clone();
            xp[1][c] += h;
            let mut xm = x.clone();
            xm[1][c] -= h;
            let fd = (force(&xp) - force(&xm)) / (2.0 * h);
            let col = jac.stiff[0].column(c);
            assert!((fd - col).norm() < 1e-6, "column {c}: {fd} vs {col}");
        }
    }

    #[test]
    fn a_compressed_spring_keeps_a_positive_semi_definite_block_when_clamped() {
        let (springs, mut x, _) = chain();
        x[1] = V3::new(0.5, 0.0, 0.0);
        let mut jac = SpringJacobian::default();
        jac.update(&springs, &x, Hessian::Exact);
        assert!(jac.stiff[0].symmetric_eigenvalues().min() < 0.0);
        jac.update(&springs, &x, Hessian::Clamped);
        assert!(jac.stiff[0].symmetric_eigenvalues().min() >= 0.0);
    }

    #[test]
    fn conjugate_gradients_solve_the_filtered_system_and_leave_pins_alone() {
        let (springs, x, free) = chain();
        let mut jac = SpringJacobian::default();
        jac.update(&springs, &x, Hessian::Clamped);
        let diag = vec![Matrix3::identity(); 3];
        let op = Operator {
            springs: &springs,
            jac: &jac,
            diag: &diag,
            w_stiff: 0.5,
            w_damp: 0.25,
            free: &free,
        };
        let mut inv = Vec::new();
        op.inverse_diagonal(&mut inv);
        let b = vec![V3::zeros(), V3::new(1.0, -2.0, 0.5), V3::new(0.0, 1.0, 3.0)];
        let mut sol = vec![V3::new(7.0, 7.0, 7.0); 3];
        let out = Cg::default().solve(&op, &inv, &b, &mut sol, 1e-12, 100);
        assert!(out.converged && !out.indefinite, "{out:?}");
        // Six unknowns: exact in at most six steps (and rounding).
        assert!(out.iterations <= 8, "{out:?}");
        assert_eq!(sol[0], V3::zeros());
        let mut ax = vec![V3::zeros(); 3];
        op.apply(&sol, &mut ax);
        for p in 1..3 {
            assert!((ax[p] - b[p]).norm() < 1e-10, "{p}: {} vs {}", ax[p], b[p]);
        }
    }
}
