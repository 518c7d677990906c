//! Velocity Verlet, with a predicted velocity for velocity-dependent forces.
//!
//! ```text
//! x(t+dt)      = x + v dt + a dt² / 2
//! v_pred       = v + a dt
//! a(t+dt)      = F(x(t+dt), v_pred) / m
//! v(t+dt)      = v + (a + a(t+dt)) dt / 2
//! ```
//!
//! Second order; for position-only forces it is the symplectic, time-reversible
//! Störmer-Verlet scheme (the prediction then plays no part). With drag or
//! dampers the velocity update is Heun's trapezoid, still second order.
//! Stable for `omega dt < 2`. One force evaluation per step.

use super::{Integrator, Resume, zip2_mut};
use crate::cloth::checkpoint::{CheckpointError, Reader, Writer};
use crate::cloth::forces::ForceModel;
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State};

/// Velocity Verlet: current acceleration and scratch.
#[derive(Debug, Clone)]
pub struct VelocityVerlet {
    a: Field3,
    a_next: Field3,
    v_pred: Field3,
    started: bool,
}

impl VelocityVerlet {
    pub fn new(nx: usize, ny: usize) -> Self {
        Self {
            a: Field3::zeros(nx, ny),
            a_next: Field3::zeros(nx, ny),
            v_pred: Field3::zeros(nx, ny),
            started: false,
        }
    }
}

impl Integrator for VelocityVerlet {
    fn method(&self) -> Method {
        Method::VelocityVerlet
    }

    fn reset(&mut self) {
        self.started = false;
    }

    fn save_history(&self, w: &mut Writer) {
        w.bool(self.started);
        w.f64s(self.a.flat());
    }

    fn load_history(&mut self, r: &mut Reader, _at: &Resume<'_>) -> Result<(), CheckpointError> {
        self.started = r.bool("velocity Verlet: started")?;
        r.f64s_into(self.a.flat_mut(), "velocity Verlet: a(t)")
    }

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        if !self.started {
            forces.accelerations(&s.x, &s.v, &mut self.a);
            self.started = true;
        }
        {
            let (v, a) = (s.v.flat(), self.a.flat());
            zip2_mut(
                forces.split.elems,
                &mut s.x,
                &mut self.v_pred,
                |o, x, vp| {
                    for m in 0..x.len() {
                        let (vi, ai) = (v[o + m], a[o + m]);
                        x[m] += vi * dt + 0.5 * ai * dt * dt;
                        vp[m] = vi + ai * dt;
                    }
                },
            );
        }
        let a = self.a.flat();
        let len = s.x.row_len();
        forces.accelerations_then(
            &s.x,
            &self.v_pred,
            &mut self.a_next,
            &mut s.v,
            |j0, an, v| {
                let o = j0 * len;
                for m in 0..v.len() {
                    v[m] += 0.5 * (a[o + m] + an[m]) * dt;
                }
            },
        );
        std::mem::swap(&mut self.a, &mut self.a_next);
        false
    }
}
