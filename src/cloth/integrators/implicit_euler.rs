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
//! explicit schemes need about 1e-4 s. The system is
//! `linsolve::LinearisedStep` with `g = h` and no history; its docs list
//! the Jacobians' contributions (springs with the transverse factor
//! `1 - L0 / l` clamped at 0 for compressed springs, after Choi & Ko 2002,
//! which keeps the system positive definite; spring dampers, drag, viscous
//! wind and drag handles; pins by Baraff & Witkin's filter).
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
//! `tests/physics/implicit.rs` checks on the report's set-ups.
//!
//! The solve runs on one thread, particles in flat order (the step count,
//! not the step, is what large steps cut); the force evaluation is the
//! shared parallel one. Results do not depend on the thread count.

use super::{Integrator, Resume};
use crate::cloth::checkpoint::{CheckpointError, Reader, Writer};
use crate::cloth::forces::ForceModel;
use crate::cloth::linsolve::LinearisedStep;
use crate::cloth::spec::Method;
use crate::cloth::state::State;

/// Implicit Euler: the linearised step's system and buffers.
#[derive(Debug, Clone)]
pub struct ImplicitEuler {
    step: LinearisedStep,
}

impl ImplicitEuler {
    pub fn new(nx: usize, ny: usize, tolerance: f64, max_iterations: u32) -> Self {
        Self {
            step: LinearisedStep::new(nx, ny, tolerance, max_iterations),
        }
    }
}

impl Integrator for ImplicitEuler {
    fn method(&self) -> Method {
        Method::ImplicitEuler
    }

    fn reset(&mut self) {
        self.step.reset();
    }

    fn save_history(&self, w: &mut Writer) {
        self.step.save_history(w);
    }

    fn load_history(&mut self, r: &mut Reader, _at: &Resume<'_>) -> Result<(), CheckpointError> {
        self.step.load_history(r)
    }

    fn solver_iterations(&self) -> u32 {
        self.step.iterations()
    }

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        h: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        self.step.load(s, forces);
        self.step.step(s, forces, h, None);
        false
    }
}
