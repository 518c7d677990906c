//! The cloth's sparse symmetric systems: spring Jacobian blocks, the
//! operator they make with per-particle blocks, and a filtered
//! preconditioned conjugate gradient solver. Shared by implicit Euler
//! (`integrators::implicit_euler`) and the rest-shape solver
//! (`equilibrium`).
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

use nalgebra::{Matrix3, Vector3};

use super::mesh::Springs;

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
}

impl Cg {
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
