//! Time integration (docs/model.md section 4): one trait, one file per method.
//!
//! | method | file | order | force evaluations per step |
//! |---|---|---|---|
//! | Beeman predictor-corrector (the report's) | `beeman.rs` | 3 | 1 |
//! | symplectic (semi-implicit) Euler | `symplectic_euler.rs` | 1 | 1 |
//! | velocity Verlet | `verlet.rs` | 2 | 1 |
//! | classic Runge-Kutta | `rk4.rs` | 4 | 4 |
//! | implicit Euler after Baraff & Witkin (large steps) | `implicit_euler.rs` | 1 | 1, and one conjugate gradient solve |
//! | BDF2 after Choi & Ko (large steps) | `bdf2.rs` | 2 | 1, and one conjugate gradient solve |
//!
//! The explicit methods are stable below `params::stable_dt`; implicit
//! Euler and BDF2 at any step (the spec caps them at
//! `params::MAX_IMPLICIT_DT`).
//!
//! A new method is one file and one arm in [`new_integrator`].

pub mod bdf2;
pub mod beeman;
pub mod implicit_euler;
pub mod rk4;
pub mod symplectic_euler;
pub mod verlet;

use rayon::prelude::*;

use super::checkpoint::{CheckpointError, Reader, Writer};
use super::forces::ForceModel;
use super::params::Params;
use super::spec::Method;
use super::state::{Field3, State};

/// One time-stepping scheme. It may keep history (Beeman's previous
/// acceleration); [`Integrator::reset`] forgets it after the state was
/// changed from outside.
pub trait Integrator: Send + std::fmt::Debug {
    /// Which method this is.
    fn method(&self) -> Method;
    /// Advance `state` by `dt` under `forces`. A method that meets the new
    /// velocities row by row anyway may fill `row_power` with
    /// [`ForceModel::row_power`] of each row at the new state (normals at the
    /// new positions) and return true; otherwise it returns false and the
    /// caller computes them.
    fn step(
        &mut self,
        state: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        row_power: &mut [[f64; 2]],
    ) -> bool;
    /// Forget any history; the next step starts afresh from the state.
    fn reset(&mut self);
    /// The state was corrected after a step (Provot's strain limit moved
    /// positions and velocities). By default the history is forgotten, as
    /// by [`Integrator::reset`]; a method may instead repair it.
    fn state_corrected(&mut self, _state: &State, _forces: &mut ForceModel, _dt: f64) {
        self.reset();
    }
    /// Linear solver iterations of the last step (0 for explicit methods).
    fn solver_iterations(&self) -> u32 {
        0
    }
    /// Contact (`cloth::contact`) changed the positions and velocities of
    /// the particles `touched` after the last step. A method that carries a
    /// prediction of its next step makes it again for those from the
    /// corrected state. Default: nothing to do (the method starts each step
    /// from the state alone).
    fn after_contact(&mut self, _state: &State, _touched: &[usize], _dt: f64) {}
    /// Write what the method carries from one step to the next (its
    /// history, a solver's warm start) into a checkpoint. Default: nothing
    /// (the method starts each step from the state alone).
    fn save_history(&self, _w: &mut Writer) {}
    /// Read back what [`Integrator::save_history`] wrote, for the state it
    /// was written with (`at`); anything derived from it is formed again with
    /// the arithmetic of a step, so the next step is the same to the bit.
    fn load_history(&mut self, _r: &mut Reader, _at: &Resume<'_>) -> Result<(), CheckpointError> {
        Ok(())
    }
}

/// What a method loading its history may read: the state it was saved
/// with, the force model, the step.
#[derive(Debug)]
pub struct Resume<'a> {
    pub state: &'a State,
    pub forces: &'a ForceModel,
    pub dt: f64,
}

/// The integrator a validated spec asks for, with buffers for its grid.
pub fn new_integrator(p: &Params) -> Box<dyn Integrator> {
    let (nx, ny) = (p.nx, p.ny);
    match p.method {
        Method::Beeman => Box::new(beeman::Beeman::new(nx, ny)),
        Method::SymplecticEuler => Box::new(symplectic_euler::SymplecticEuler::new(nx, ny)),
        Method::VelocityVerlet => Box::new(verlet::VelocityVerlet::new(nx, ny)),
        Method::Rk4 => Box::new(rk4::Rk4::new(nx, ny)),
        Method::ImplicitEuler => Box::new(implicit_euler::ImplicitEuler::new(
            nx,
            ny,
            p.cg_tolerance,
            p.cg_max_iterations,
        )),
        Method::Bdf2 => Box::new(bdf2::Bdf2::new(nx, ny, p.cg_tolerance, p.cg_max_iterations)),
    }
}

/// Run `f(offset, out_a, out_b)` over matching chunks of two fields, in parallel.
pub(crate) fn zip2_mut<F>(chunk: usize, a: &mut Field3, b: &mut Field3, f: F)
where
    F: Fn(usize, &mut [f64], &mut [f64]) + Sync,
{
    a.flat_mut()
        .par_chunks_mut(chunk)
        .zip(b.flat_mut().par_chunks_mut(chunk))
        .enumerate()
        .for_each(|(n, (ca, cb))| f(n * chunk, ca, cb));
}
