//! BDF2, the second-order backward differentiation formula, after Choi &
//! Ko (2002, "Stable but responsive cloth"), for large steps that keep the
//! motion.
//!
//! # The step
//!
//! BDF2 for `x' = v`, `M v' = f(x, v)` at step `h`:
//!
//! ```text
//! x1 = 4/3 x0 - 1/3 x_-1 + 2/3 h v1
//! v1 = 4/3 v0 - 1/3 v_-1 + 2/3 h M^-1 f(x1, v1)
//! ```
//!
//! With `g = 2h/3`, `s = (x0 - x_-1) / 3` and `w = (v0 - v_-1) / 3` this is
//! `x1 = x0 + s + g v1` and `M v1 = M (v0 + w) + g f(x1, v1)`. Linearise
//! the force about `(x0, v0)`, `f(x1, v1) ~ f0 + J_x (x1 - x0) + J_v dv`
//! with `dv = v1 - v0`, `J_x = df/dx`, `J_v = df/dv`, and put in
//! `x1 - x0 = s + g v0 + g dv`:
//!
//! ```text
//! M dv = M w + g f0 + g J_x (s + g v0) + g^2 J_x dv + g J_v dv
//! (M - 2/3 h J_v - 4/9 h^2 J_x) dv = M w + 2/3 h (f0 + J_x (s + 2/3 h v0))
//! x1 = x0 + s + 2/3 h (v0 + dv)
//! ```
//!
//! It is backward Euler's system (`integrators::implicit_euler`) with `h`
//! replaced by `2h/3` and two history terms on the right: the same
//! Jacobians, the same symmetric positive definite operator, the same
//! Jacobi-preconditioned conjugate gradients (`linsolve::LinearisedStep`,
//! whose docs list the Jacobians' contributions). With `s = w = 0` and
//! `g = h` it is backward Euler exactly.
//!
//! # Start and restarts
//!
//! BDF2 needs the state one step back. The first step, the first after a
//! [`Integrator::reset`] (the state was changed from outside, a pin was
//! set or lifted) and the first after a change of `h` are one backward
//! Euler step; its local error is `O(h^2)`, which keeps the method second
//! order overall.
//!
//! # Damping and energy
//!
//! BDF2 is A-stable and L-stable like backward Euler, but far less
//! dissipative where it resolves the motion: per step it shrinks an
//! undamped oscillation of frequency `omega` by about `(omega h)^4 / 4`,
//! against backward Euler's `(omega h)^2 / 2` (0.0018 per step for a
//! 1 Hz ringing at `h = 1e-2`, where BDF2's is 3e-6). The modes it cannot
//! resolve it still damps hard (by 0.07 per step at `omega h = 1`).
//!
//! Its mechanical energy need not fall at every step, even with damping:
//! a multistep method's state is the pair of the last two steps, and what
//! it keeps from rising is not `E` but Dahlquist's G-norm. For a linear
//! system `y' = A y` with `<A y, y>_H <= 0` in the energy inner product
//! (`|y|_H^2 = 2 E`), the identity
//!
//! ```text
//! <3/2 a - 2 b + 1/2 c, a> = G(a, b) - G(b, c) + |a - 2b + c|^2 / 4,
//! G(a, b) = (|a|^2 + |2a - b|^2) / 4
//! ```
//!
//! with `a, b, c = y1, y0, y_-1` gives `G(y1, y0) <= G(y0, y_-1)`: the
//! quantity `(E(y1) + E(2 y1 - y0)) / 2` never rises (`2 y1 - y0`, the
//! state extrapolated one step ahead; the weights sum to 1, so a constant
//! load such as gravity shifts both terms alike). The springs make the
//! cloth nonlinear, so this holds there up to the linearisation.
//!
//! Measured (`tests/physics/bdf2.rs`): a damped oscillator at `omega h = 0.1`
//! with damping ratio 0.5 gains 4.6e-4 of its energy in a step where its
//! velocity is near zero, while its G-energy falls at every step; on the
//! report's set-ups (K up to 1e5, dt 1e-3 and 1e-2) both E and G fall at
//! every step of the first second, and over 20 s neither rises by more
//! than 2e-14 of itself (rounding, at rest).
//!
//! The solve runs on one thread, particles in flat order; results do not
//! depend on the thread count.

use super::{Integrator, Resume};
use crate::cloth::checkpoint::{CheckpointError, Reader, Writer};
use crate::cloth::forces::ForceModel;
use crate::cloth::linsolve::{LinearisedStep, Shifts, V3};
use crate::cloth::spec::Method;
use crate::cloth::state::State;

/// BDF2: the linearised step and the state one step back.
#[derive(Debug, Clone)]
pub struct Bdf2 {
    step: LinearisedStep,
    /// Positions and velocities at the start of the last step.
    prev_x: Vec<V3>,
    prev_v: Vec<V3>,
    /// The last step's `h`, or none after a reset.
    prev_h: Option<f64>,
    s: Vec<V3>,
    w: Vec<V3>,
}

impl Bdf2 {
    pub fn new(nx: usize, ny: usize, tolerance: f64, max_iterations: u32) -> Self {
        let n = nx * ny;
        Self {
            step: LinearisedStep::new(nx, ny, tolerance, max_iterations),
            prev_x: vec![V3::zeros(); n],
            prev_v: vec![V3::zeros(); n],
            prev_h: None,
            s: vec![V3::zeros(); n],
            w: vec![V3::zeros(); n],
        }
    }
}

impl Integrator for Bdf2 {
    fn method(&self) -> Method {
        Method::Bdf2
    }

    fn reset(&mut self) {
        self.step.reset();
        self.prev_h = None;
    }

    fn save_history(&self, w: &mut Writer) {
        self.step.save_history(w);
        w.bool(self.prev_h.is_some());
        w.f64(self.prev_h.unwrap_or(0.0));
        w.vec3s(&self.prev_x);
        w.vec3s(&self.prev_v);
    }

    fn load_history(&mut self, r: &mut Reader, _at: &Resume<'_>) -> Result<(), CheckpointError> {
        self.step.load_history(r)?;
        let some = r.bool("BDF2: a last step")?;
        let h = r.f64("BDF2: the last step's h")?;
        self.prev_h = some.then_some(h);
        r.vec3s_into(&mut self.prev_x, "BDF2: the positions one step back")?;
        r.vec3s_into(&mut self.prev_v, "BDF2: the velocities one step back")
    }

    fn solver_iterations(&self) -> u32 {
        self.step.iterations()
    }

    fn step(
        &mut self,
        state: &mut State,
        forces: &mut ForceModel,
        h: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        self.step.load(state, forces);
        if self.prev_h == Some(h) {
            let st = &self.step;
            for p in 0..self.s.len() {
                (self.s[p], self.w[p]) = if st.free[p] {
                    (
                        (st.x[p] - self.prev_x[p]) / 3.0,
                        (st.v[p] - self.prev_v[p]) / 3.0,
                    )
                } else {
                    (V3::zeros(), V3::zeros())
                };
            }
            let shifts = Shifts {
                s: &self.s,
                w: &self.w,
            };
            self.step.step(state, forces, 2.0 * h / 3.0, Some(shifts));
        } else {
            self.step.step(state, forces, h, None);
        }
        self.prev_x.copy_from_slice(&self.step.x);
        self.prev_v.copy_from_slice(&self.step.v);
        self.prev_h = Some(h);
        false
    }
}
