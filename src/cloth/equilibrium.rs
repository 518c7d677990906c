//! The rest shape directly: minimise the total potential energy (the
//! energy method of docs/model.md section 8) instead of stepping to rest.
//!
//! ```text
//! E(x) = sum over springs K (l - L0)^2 / 2  -  sum over free particles m g . (x - x0)
//! ```
//!
//! over the free particles' positions, the pinned ones held where they are.
//! At rest drag, dampers and handles do no work, so this is the whole
//! static problem. The viscous wind pushes along the surface normal, a
//! follower load that is the gradient of no potential (its work depends on
//! the path), so a spec with a wind force is refused (`wind.viscosity`).
//!
//! Method: Newton's method with Levenberg-Marquardt regularisation and a
//! backtracking (Armijo) line search. Each iteration solves
//! `(H + lambda M) p = -grad E` by conjugate gradients (`linsolve`) with the
//! exact spring Hessian; a direction of negative curvature (compressed
//! springs make `H` indefinite away from the minimum) or a failed line
//! search raises `lambda` tenfold and tries again, a full step lowers it
//! fourfold. Near the minimum `H` is positive semi-definite, `lambda`
//! goes to zero and convergence is quadratic. The inner solve's tolerance
//! follows the gradient (`min(0.1, sqrt(|g| / |g0|))`, an inexact Newton
//! method). It stops once every free particle's net force is at most
//! `tolerance` newtons.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Matrix3;
use serde::Serialize;

use super::linsolve::{Cg, Hessian, Operator, SpringJacobian, V3, filter};
use super::mesh::{Family, Mesh, Springs};
use super::params::{FieldError, Params, SpecError, WindModel};
use super::state::Field3;

/// Options of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumOptions {
    /// Largest net force left on a free particle at the solution, N.
    /// `None`: 1e-9 of one particle's weight (1e-9 N without gravity).
    pub tolerance: Option<f64>,
    /// Most Newton iterations.
    pub max_iterations: u32,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        Self {
            tolerance: None,
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }
}

/// Default cap on Newton iterations.
pub const DEFAULT_MAX_ITERATIONS: u32 = 500;
/// Largest cap on Newton iterations.
pub const MAX_ITERATIONS: u32 = 100_000;

/// The energies of a shape, J.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergyBreakdown {
    /// All springs: `sum K (l - L0)^2 / 2`.
    pub elastic: f64,
    pub elastic_structural: f64,
    pub elastic_shear: f64,
    pub elastic_bend: f64,
    /// `-sum m g . (x - x0)` over free particles, zero in the initial shape.
    pub gravitational: f64,
    /// elastic + gravitational: what the solver minimises.
    pub total: f64,
}

/// The rest shape and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Positions, m.
    pub x: Field3,
    pub energy: EnergyBreakdown,
    /// Newton iterations taken.
    pub iterations: u32,
    /// Conjugate gradient iterations over all Newton iterations.
    pub cg_iterations: u64,
    /// Largest net force on a free particle, N.
    pub residual: f64,
    /// The tolerance it was held to, N.
    pub tolerance: f64,
    /// `residual <= tolerance`.
    pub converged: bool,
    /// Stopped early because the caller's cancel flag was set.
    pub cancelled: bool,
}

/// Check that a validated spec has a rest shape this solver can find, and
/// the options; errors name the field.
pub fn check(p: &Params, opts: &EquilibriumOptions) -> Result<(), SpecError> {
    let mut errors = Vec::new();
    let mut fail = |field: &str, message: String| {
        errors.push(FieldError {
            field: field.to_string(),
            message,
        })
    };
    if p.viscosity > 0.0 {
        fail(
            "wind.viscosity",
            format!(
                "must be 0 for the rest-shape solver (the wind's force along the surface normal is the gradient of no potential), got {}",
                p.viscosity
            ),
        );
    }
    if matches!(p.wind_model, WindModel::Aerodynamic(_)) && p.wind_velocity.norm() > 0.0 {
        fail(
            "wind.model",
            "must be viscous, or the wind still, for the rest-shape solver (aerodynamic drag and lift are the gradient of no potential)".to_string(),
        );
    }
    if p.strain_limit.is_some() {
        fail(
            "strain_limit",
            "is not applied by the rest-shape solver, which minimises the springs' energy without constraints: leave it out".to_string(),
        );
    }
    if p.tearing.is_some() {
        fail(
            "tearing",
            "is not applied by the rest-shape solver (springs do not break while the energy is minimised): leave it out".to_string(),
        );
    }
    if p.pins.is_empty() && p.gravity.norm() > 0.0 {
        fail(
            "pins",
            "a cloth with no pinned particle falls for ever under gravity and has no rest shape: pin at least one particle".to_string(),
        );
    }
    if let Some(t) = opts.tolerance
        && !(t.is_finite() && t > 0.0)
    {
        fail(
            "tolerance",
            format!("must be a finite number above 0, got {t}"),
        );
    }
    if opts.max_iterations == 0 || opts.max_iterations > MAX_ITERATIONS {
        fail(
            "max_iterations",
            format!(
                "must be between 1 and {MAX_ITERATIONS}, got {}",
                opts.max_iterations
            ),
        );
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(SpecError {
            errors,
            syntax: false,
        })
    }
}

/// Energies of positions `x` (flat order) on `mesh`.
pub fn energy(p: &Params, mesh: &Mesh, x: &[V3]) -> EnergyBreakdown {
    let sp = &mesh.springs;
    let masses = p.masses();
    let mut by_family = [0.0; 3];
    for s in 0..sp.len() {
        let l = (x[sp.b[s] as usize] - x[sp.a[s] as usize]).norm();
        let e = 0.5 * sp.k[s] * (l - sp.rest[s]).powi(2);
        let f = match sp.family[s] {
            Family::Structural => 0,
            Family::Shear => 1,
            Family::Bend => 2,
        };
        by_family[f] += e;
    }
    let mut gravitational = 0.0;
    for (q, xq) in x.iter().enumerate() {
        if !mesh.pinned[q] {
            gravitational -= masses[q] * p.gravity.dot(&(xq - mesh.x0.get(q)));
        }
    }
    let elastic = by_family.iter().sum::<f64>();
    EnergyBreakdown {
        elastic,
        elastic_structural: by_family[0],
        elastic_shear: by_family[1],
        elastic_bend: by_family[2],
        gravitational,
        total: elastic + gravitational,
    }
}

/// `grad E` at `x` into `g` (zero at pinned particles).
fn gradient(p: &Params, springs: &Springs, free: &[bool], x: &[V3], g: &mut [V3]) {
    let masses = p.masses();
    for (gq, &m) in g.iter_mut().zip(&masses) {
        *gq = -p.gravity * m;
    }
    for s in 0..springs.len() {
        let (a, b) = (springs.a[s] as usize, springs.b[s] as usize);
        let d = x[b] - x[a];
        let l = d.norm();
        if l > 0.0 {
            let f = d * (springs.k[s] * (l - springs.rest[s]) / l);
            g[a] -= f;
            g[b] += f;
        }
    }
    filter(free, g);
}

fn max_norm(g: &[V3]) -> f64 {
    g.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// Find the rest shape of a validated spec (see the module docs).
pub fn solve(p: &Params, opts: &EquilibriumOptions) -> Result<Equilibrium, SpecError> {
    solve_until(p, opts, &Arc::new(AtomicBool::new(false)))
}

/// [`solve`], stopping within a few conjugate gradient iterations once
/// `cancel` is set (the shape so far, `cancelled` and not converged).
pub fn solve_until(
    p: &Params,
    opts: &EquilibriumOptions,
    cancel: &Arc<AtomicBool>,
) -> Result<Equilibrium, SpecError> {
    check(p, opts)?;
    let cancelled = || cancel.load(Ordering::Relaxed);
    let mesh = Mesh::new(p);
    let n = mesh.particles();
    let springs = &mesh.springs;
    let free: Vec<bool> = mesh.pinned.iter().map(|&q| !q).collect();
    let weight = p.mass * p.gravity.norm();
    let tolerance = opts
        .tolerance
        .unwrap_or(if weight > 0.0 { 1e-9 * weight } else { 1e-9 });
    let mut x: Vec<V3> = mesh.x0.iter().collect();
    let mut g = vec![V3::zeros(); n];
    let mut trial = x.clone();
    let mut g_trial = g.clone();
    let mut step = vec![V3::zeros(); n];
    let mut rhs = vec![V3::zeros(); n];
    let mut inv = Vec::with_capacity(n);
    let mut jac = SpringJacobian::default();
    let mut cg = Cg::cancellable(Arc::clone(cancel));
    let k_max = springs.k.iter().copied().fold(0.0, f64::max);
    // lambda M is the regularisation: start as stiff as the springs.
    let mut lambda = k_max.max(1.0) / p.mass;
    let lambda_min = 1e-12 * lambda;
    let mut e = energy(p, &mesh, &x).total;
    gradient(p, springs, &free, &x, &mut g);
    let g0 = max_norm(&g).max(f64::MIN_POSITIVE);
    let (mut iterations, mut cg_iterations) = (0u32, 0u64);
    let cg_cap = (30 * n).clamp(100, 100_000) as u32;
    while max_norm(&g) > tolerance && iterations < opts.max_iterations && !cancelled() {
        iterations += 1;
        jac.update(springs, &x, Hessian::Exact);
        let eta = (max_norm(&g) / g0).sqrt().min(0.1);
        let mut accepted = false;
        for _ in 0..40 {
            if cancelled() {
                break;
            }
            let diag: Vec<Matrix3<f64>> = p
                .masses()
                .iter()
                .map(|&m| Matrix3::identity() * (lambda * m))
                .collect();
            let op = Operator {
                springs,
                jac: &jac,
                diag: &diag,
                w_stiff: 1.0,
                w_damp: 0.0,
                free: &free,
            };
            op.inverse_diagonal(&mut inv);
            for (r, gq) in rhs.iter_mut().zip(&g) {
                *r = -gq;
            }
            step.fill(V3::zeros());
            let out = cg.solve(&op, &inv, &rhs, &mut step, eta, cg_cap);
            cg_iterations += u64::from(out.iterations);
            let slope: f64 = g.iter().zip(&step).map(|(a, b)| a.dot(b)).sum();
            // A NaN slope is no descent either.
            if out.indefinite || slope.is_nan() || slope >= 0.0 {
                lambda *= 10.0;
                continue;
            }
            // Backtracking from the full step.
            let mut alpha = 1.0;
            while alpha > 1e-4 {
                for q in 0..n {
                    trial[q] = x[q] + step[q] * alpha;
                }
                let e_trial = energy(p, &mesh, &trial).total;
                gradient(p, springs, &free, &trial, &mut g_trial);
                // Where the energy change is down at its rounding, a step
                // that lowers the force is taken as well.
                let noise = 1e-13 * (e.abs() + 1.0);
                let armijo = e_trial <= e + 1e-4 * alpha * slope;
                let flat = (e_trial - e).abs() <= noise && max_norm(&g_trial) < max_norm(&g);
                if armijo || flat {
                    accepted = true;
                    e = e_trial;
                    break;
                }
                alpha *= 0.5;
            }
            if accepted {
                if alpha == 1.0 {
                    lambda = (lambda * 0.25).max(lambda_min);
                } else {
                    lambda *= 4.0;
                }
                std::mem::swap(&mut x, &mut trial);
                std::mem::swap(&mut g, &mut g_trial);
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    let residual = max_norm(&g);
    let mut field = Field3::zeros(mesh.nx, mesh.ny);
    for (q, xq) in x.iter().enumerate() {
        field.set(q, *xq);
    }
    Ok(Equilibrium {
        energy: energy(p, &mesh, &x),
        x: field,
        iterations,
        cg_iterations,
        residual,
        tolerance,
        converged: residual <= tolerance,
        cancelled: cancelled(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::spec::{ClothSpec, Orientation, PinPreset};

    /// A vertical chain of `n` particles hanging from the top one.
    fn chain(n: u32, k: f64) -> Params {
        let mut s = ClothSpec::example();
        s.grid.nx = 1;
        s.grid.ny = n;
        s.grid.orientation = Orientation::Vertical;
        s.springs.topology = 4;
        s.springs.stiffness = k;
        s.pins.preset = PinPreset::TopEdge;
        Params::from_spec(&s).expect("valid chain")
    }

    #[test]
    fn a_hanging_chain_stretches_each_spring_by_the_weight_below_it() {
        // docs/model.md section 10: the spring with i particles below it is
        // stretched by i m g / K.
        let (n, k) = (6u32, 500.0);
        let p = chain(n, k);
        let eq = solve(&p, &EquilibriumOptions::default()).expect("solvable");
        assert!(eq.converged, "{eq:?}");
        for j in 1..n as usize {
            let stretch = (eq.x.get(j) - eq.x.get(j - 1)).norm() - p.spacing;
            let below = (n as usize - j) as f64;
            let exact = below * p.mass * 9.8 / k;
            assert!(
                (stretch - exact).abs() < 1e-10,
                "spring {j}: {stretch} vs {exact}"
            );
        }
        // Energy at the minimum: -sum (i m g)^2 / (2 K).
        let exact: f64 = (1..n)
            .map(|i| -(f64::from(i) * 9.8).powi(2) / (2.0 * k))
            .sum();
        assert!((eq.energy.total - exact).abs() < 1e-9 * exact.abs());
    }

    #[test]
    fn wind_and_an_unpinned_cloth_under_gravity_are_refused_by_field() {
        let mut p = chain(3, 100.0);
        p.viscosity = 1.0;
        let e = solve(&p, &EquilibriumOptions::default()).expect_err("wind");
        assert_eq!(e.first().field, "wind.viscosity");
        let mut p = chain(3, 100.0);
        p.pins.clear();
        let e = solve(&p, &EquilibriumOptions::default()).expect_err("no pins");
        assert_eq!(e.first().field, "pins");
    }
}
