//! Classic fourth-order Runge-Kutta on (x, v).
//!
//! ```text
//! k1 = (v,  a(x, v))
//! k2 = (v2, a(x + dt/2 k1x, v2 = v + dt/2 k1v))
//! k3 = (v3, a(x + dt/2 k2x, v3 = v + dt/2 k2v))
//! k4 = (v4, a(x + dt k3x,   v4 = v + dt k3v))
//! (x, v) += dt/6 (k1 + 2 k2 + 2 k3 + k4)
//! ```
//!
//! Fourth order, not symplectic (slow energy drift), stable for
//! `omega dt < 2 sqrt 2`. Four force evaluations per step: the most accurate
//! per step, the most expensive.

use super::{Integrator, zip2_mut};
use crate::cloth::forces::ForceModel;
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State};

/// RK4 stage buffers.
#[derive(Debug, Clone)]
pub struct Rk4 {
    xs: Field3,
    vs: Field3,
    acc: Field3,
    dx: Field3,
    dv: Field3,
}

impl Rk4 {
    pub fn new(nx: usize, ny: usize) -> Self {
        let z = Field3::zeros(nx, ny);
        Self {
            xs: z.clone(),
            vs: z.clone(),
            acc: z.clone(),
            dx: z.clone(),
            dv: z,
        }
    }

    /// Add stage (vs, acc) with `weight` to the sums; set the next stage at `h`.
    fn stage(&mut self, s: &State, chunk: usize, weight: f64, h: f64) {
        let (x, v, acc) = (s.x.flat(), s.v.flat(), self.acc.flat());
        // Sums first (they need this stage's vs), then the next stage.
        {
            let vs = self.vs.flat();
            zip2_mut(chunk, &mut self.dx, &mut self.dv, |o, dx, dv| {
                for m in 0..dx.len() {
                    dx[m] += weight * vs[o + m];
                    dv[m] += weight * acc[o + m];
                }
            });
        }
        zip2_mut(chunk, &mut self.xs, &mut self.vs, |o, xs, vs| {
            for m in 0..xs.len() {
                xs[m] = x[o + m] + h * vs[m];
                vs[m] = v[o + m] + h * acc[o + m];
            }
        });
    }
}

impl Integrator for Rk4 {
    fn method(&self) -> Method {
        Method::Rk4
    }

    fn reset(&mut self) {}

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        let chunk = forces.split.elems;
        self.dx.fill_zero();
        self.dv.fill_zero();
        // Stage 1 at (x, v).
        self.vs.copy_from(&s.v);
        forces.accelerations(&s.x, &s.v, &mut self.acc);
        self.stage(s, chunk, 1.0, 0.5 * dt);
        forces.accelerations(&self.xs, &self.vs, &mut self.acc);
        self.stage(s, chunk, 2.0, 0.5 * dt);
        forces.accelerations(&self.xs, &self.vs, &mut self.acc);
        self.stage(s, chunk, 2.0, dt);
        forces.accelerations(&self.xs, &self.vs, &mut self.acc);
        let (vs, acc) = (self.vs.flat(), self.acc.flat());
        let (sdx, sdv) = (self.dx.flat(), self.dv.flat());
        zip2_mut(chunk, &mut s.x, &mut s.v, |o, x, v| {
            for m in 0..x.len() {
                x[m] += dt / 6.0 * (sdx[o + m] + vs[o + m]);
                v[m] += dt / 6.0 * (sdv[o + m] + acc[o + m]);
            }
        });
        false
    }
}
