//! The stability bound of the explicit integrators (`docs/model.md`
//! section 4), with the derivation it prints.

use super::params::{FamilyStiffness, MAX_IMPLICIT_DT, Topology};
use super::spec::Method;

/// An explicit integrator's stable step for this cloth, with its derivation.
#[derive(Debug, Clone, PartialEq)]
pub struct StableDt {
    /// Largest stable step, s.
    pub dt_max: f64,
    /// One line saying where the bound comes from.
    pub explain: String,
}

/// Stability bound of an explicit integrator (`docs/model.md` section 4).
///
/// `k_max` is the largest stiffness sum at a particle; by Gershgorin the
/// stiffness matrix's largest eigenvalue over `m` is at most
/// `omega_max^2 = 2 k_max / m`. On the oscillator `a = -omega^2 x`,
/// symplectic Euler and velocity Verlet are stable for `omega dt < 2`, RK4
/// for `omega dt < 2 sqrt 2`, and the report's Beeman (Adams-Moulton
/// corrector) for `omega dt < sqrt 3` (the largest root of its step matrix
/// reaches 1 there; `tests/physics/stability.rs` checks both sides). Linear drag and spring dampers bound the step by
/// `dt < 2 m / (c + k_f + 2 kd_max)` in the same way.
#[allow(clippy::too_many_arguments)]
pub fn stable_dt(
    method: Method,
    nx: usize,
    ny: usize,
    topology: Topology,
    stiffness: FamilyStiffness,
    damper: f64,
    drag: f64,
    mass: f64,
) -> StableDt {
    // The centre particle has the most neighbours on any grid.
    let (ci, cj) = ((nx / 2) as i64, (ny / 2) as i64);
    let mut k_max = 0.0;
    let mut links = 0u32;
    for (family, (di, dj)) in crate::cloth::mesh::NEIGHBOUR_OFFSETS {
        if !family.in_topology(topology) {
            continue;
        }
        let (i, j) = (ci + di, cj + dj);
        if i >= 0 && j >= 0 && (i as usize) < nx && (j as usize) < ny {
            k_max += family.stiffness(stiffness);
            links += 1;
        }
    }
    stable_dt_of(method, k_max, links, damper, drag, mass)
}

/// The inputs of [`stable_dt_of`] for a mesh whose vertices have
/// `masses`, taken at the mass `m_ref`: the stiffness sum `k` at the vertex
/// where `k / m` is largest, scaled to `m_ref` (so that `2 k / m_ref` is
/// the largest `omega^2` of any vertex), and the most springs at one.
pub fn mesh_stiffness(links: &[(u32, u32, f64)], masses: &[f64], m_ref: f64) -> (f64, u32) {
    let vertices = masses.len();
    let mut k = vec![0.0; vertices];
    let mut n = vec![0u32; vertices];
    for &(a, b, ka) in links {
        for q in [a as usize, b as usize] {
            k[q] += ka;
            n[q] += 1;
        }
    }
    let ratio = k.iter().zip(masses).map(|(k, m)| k / m).fold(0.0, f64::max);
    (ratio * m_ref, n.iter().copied().max().unwrap_or(0))
}

/// [`stable_dt`] from `k_max` (the largest stiffness sum at a particle,
/// N/m) and `links` (the most springs at one).
pub fn stable_dt_of(
    method: Method,
    k_max: f64,
    links: u32,
    damper: f64,
    drag: f64,
    mass: f64,
) -> StableDt {
    let reach = match method {
        Method::Rk4 => 2.0 * std::f64::consts::SQRT_2,
        Method::Beeman => 3.0f64.sqrt(),
        Method::SymplecticEuler | Method::VelocityVerlet => 2.0,
        Method::ImplicitEuler | Method::Bdf2 => {
            return StableDt {
                dt_max: MAX_IMPLICIT_DT,
                explain: format!(
                    "an implicit method is stable at any step; telar caps it at {MAX_IMPLICIT_DT} s so that a step resolves the swing"
                ),
            };
        }
    };
    let omega_max = (2.0 * k_max / mass).sqrt();
    let dt_spring = if omega_max > 0.0 {
        reach / omega_max
    } else {
        f64::INFINITY
    };
    let damp_sum = drag + 2.0 * damper * f64::from(links);
    let dt_damp = if damp_sum > 0.0 {
        2.0 * mass / damp_sum
    } else {
        f64::INFINITY
    };
    if dt_damp < dt_spring {
        StableDt {
            dt_max: dt_damp,
            explain: format!(
                "explicit stability bound 2 m / (c + k_f + 2 sum kd) with m = {mass} kg, damping sum {damp_sum} kg/s"
            ),
        }
    } else {
        StableDt {
            dt_max: dt_spring,
            explain: format!(
                "explicit stability bound {reach:.4} / omega_max, omega_max = sqrt(2 k_max / m) = {omega_max:.4e} rad/s with k_max = {k_max} N/m, m = {mass} kg"
            ),
        }
    }
}
