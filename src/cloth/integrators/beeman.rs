//! Beeman's predictor-corrector, exactly as the report gives it.
//!
//! ```text
//! x(t+dt)      = x + v dt + (2/3) a dt² - (1/6) a(t-dt) dt²
//! v_pred(t+dt) = v + (3/2) a dt - (1/2) a(t-dt) dt
//! a(t+dt)      = F(x(t+dt), v_pred(t+dt)) / m
//! v(t+dt)      = v + (5/12) a(t+dt) dt + (2/3) a dt - (1/12) a(t-dt) dt
//! ```
//!
//! One force evaluation per step. The corrector is the third-order
//! Adams-Moulton formula (Beeman's 1976 original corrects with
//! `(1/3, 5/6, -1/6)`, which makes positions those of Verlet; this form does
//! not), so positions and velocities both converge at third order, as the
//! tests measure. The price: it is not symplectic. On the oscillator
//! `a = -omega^2 x` each step scales the amplitude by about
//! `1 - (omega dt)^4 / 24` (a slow numerical damping, 4e-6 per step at
//! `omega dt = 0.1`) and it is stable only for `omega dt < sqrt 3`, not 2.
//! Velocity-dependent forces (drag, wind, dampers) see the predicted velocity.
//!
//! Bootstrap (the report's `eulerPos`/`eulerVel`): the first step needs
//! `a(-dt)`, found by one Euler step backwards from the initial state:
//! `x(-dt) = x - v dt + a dt²/2`, `v(-dt) = v - a dt`, `a(-dt) = F(x(-dt), v(-dt)) / m`.
//!
//! Reference: D. Beeman, J. Comput. Phys. 20 (1976) 130; the
//! predictor-corrector form as in Allen & Tildesley, *Computer Simulation of
//! Liquids*.

use super::{Integrator, zip2_mut};
use crate::cloth::forces::ForceModel;
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State};

/// Beeman state: current and previous acceleration, scratch.
#[derive(Debug, Clone)]
pub struct Beeman {
    a: Field3,
    a_prev: Field3,
    v_pred: Field3,
    a_next: Field3,
    started: bool,
}

impl Beeman {
    pub fn new(nx: usize, ny: usize) -> Self {
        Self {
            a: Field3::zeros(nx, ny),
            a_prev: Field3::zeros(nx, ny),
            v_pred: Field3::zeros(nx, ny),
            a_next: Field3::zeros(nx, ny),
            started: false,
        }
    }

    fn bootstrap(&mut self, s: &State, forces: &mut ForceModel, dt: f64) {
        forces.accelerations(&s.x, &s.v, &mut self.a);
        // x(-dt) into a_next, v(-dt) into v_pred (both scratch here).
        let chunk = forces.split.elems;
        let (x, v, a) = (s.x.flat(), s.v.flat(), self.a.flat());
        zip2_mut(chunk, &mut self.a_next, &mut self.v_pred, |o, xp, vp| {
            for m in 0..xp.len() {
                xp[m] = x[o + m] - v[o + m] * dt + 0.5 * a[o + m] * dt * dt;
                vp[m] = v[o + m] - a[o + m] * dt;
            }
        });
        forces.accelerations(&self.a_next, &self.v_pred, &mut self.a_prev);
        self.started = true;
    }
}

impl Integrator for Beeman {
    fn method(&self) -> Method {
        Method::Beeman
    }

    fn reset(&mut self) {
        self.started = false;
    }

    fn step(&mut self, s: &mut State, forces: &mut ForceModel, dt: f64) {
        if !self.started {
            self.bootstrap(s, forces, dt);
        }
        let chunk = forces.split.elems;
        let s_row_len = s.x.row_len();
        let dt2 = dt * dt;
        {
            let (v, a, ap) = (s.v.flat(), self.a.flat(), self.a_prev.flat());
            zip2_mut(chunk, &mut s.x, &mut self.v_pred, |o, x, vp| {
                for m in 0..x.len() {
                    let (vi, ai, api) = (v[o + m], a[o + m], ap[o + m]);
                    x[m] += vi * dt + (2.0 / 3.0 * ai - 1.0 / 6.0 * api) * dt2;
                    vp[m] = vi + (1.5 * ai - 0.5 * api) * dt;
                }
            });
        }
        let (a, ap) = (self.a.flat(), self.a_prev.flat());
        forces.accelerations_then(
            &s.x,
            &self.v_pred,
            &mut self.a_next,
            &mut s.v,
            |j0, an, v| {
                let o = j0 * s_row_len;
                for m in 0..v.len() {
                    v[m] +=
                        (5.0 / 12.0 * an[m] + 2.0 / 3.0 * a[o + m] - 1.0 / 12.0 * ap[o + m]) * dt;
                }
            },
        );
        // a_prev <- a, a <- a_next, a_next <- (old a_prev, now scratch).
        std::mem::swap(&mut self.a_prev, &mut self.a);
        std::mem::swap(&mut self.a, &mut self.a_next);
    }
}
