//! Symplectic (semi-implicit) Euler.
//!
//! ```text
//! a      = F(x, v) / m
//! v(t+dt) = v + a dt
//! x(t+dt) = x + v(t+dt) dt
//! ```
//!
//! First order, symplectic for position-only forces (energy error bounded,
//! no drift), stable for `omega dt < 2`. One force evaluation per step; the
//! scheme of the reference C workload (`shared/bench`).

use super::Integrator;
use crate::cloth::forces::ForceModel;
use crate::cloth::spec::Method;
use crate::cloth::state::{Field3, State};

/// Symplectic Euler: only a scratch acceleration.
#[derive(Debug, Clone)]
pub struct SymplecticEuler {
    a: Field3,
}

impl SymplecticEuler {
    pub fn new(nx: usize, ny: usize) -> Self {
        Self {
            a: Field3::zeros(nx, ny),
        }
    }
}

impl Integrator for SymplecticEuler {
    fn method(&self) -> Method {
        Method::SymplecticEuler
    }

    fn reset(&mut self) {}

    fn step(
        &mut self,
        s: &mut State,
        forces: &mut ForceModel,
        dt: f64,
        _row_power: &mut [[f64; 2]],
    ) -> bool {
        forces.accelerations(&s.x, &s.v, &mut self.a);
        let a = self.a.flat();
        super::zip2_mut(forces.split.elems, &mut s.x, &mut s.v, |o, x, v| {
            for m in 0..x.len() {
                v[m] += a[o + m] * dt;
                x[m] += v[m] * dt;
            }
        });
        false
    }
}
