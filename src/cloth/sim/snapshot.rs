//! A simulation's checkpoint. [`Simulation::snapshot`] writes everything it
//! carries from one step to the next: the state, the step, the energy
//! books, the pins and drag handles as they are now, the wind as changed
//! live and the gust generator's place in its stream, the integrator's
//! history, the broken springs, the last step's contact counts and strain
//! correction. [`Simulation::restore`] builds the simulation of the same
//! spec and puts all of it back, so that stepping on gives the bits the
//! original gives. Scratch buffers and what a step forms again from the
//! above (normals, predictions, spring lists) are left out.

use super::{Ledger, Simulation};
use crate::cloth::checkpoint::{CheckpointError, Reader, Writer};
use crate::cloth::contact::ContactCounts;
use crate::cloth::forces::Handle;
use crate::cloth::integrators::Resume;
use crate::cloth::params::Params;
use crate::cloth::strain_limit::Correction;

fn mismatch(
    what: &str,
    theirs: impl std::fmt::Display,
    ours: impl std::fmt::Display,
) -> CheckpointError {
    CheckpointError(format!(
        "it is of a simulation with {what} {theirs}, this spec makes {ours}"
    ))
}

impl Simulation {
    /// Everything this simulation carries from one step to the next, as
    /// bytes (see the module's documentation).
    pub fn snapshot(&self) -> Vec<u8> {
        let mut w = Writer::new();
        w.tag(b"SHAP");
        w.text(self.params.method.name());
        w.u64(self.mesh.nx as u64);
        w.u64(self.mesh.ny as u64);
        w.u64(self.mesh.springs.len() as u64);

        w.tag(b"STAT");
        w.u64(self.step);
        w.f64s(self.state.x.flat());
        w.f64s(self.state.v.flat());

        w.tag(b"BOOK");
        let l = &self.ledger;
        for v in [
            l.dissipated_drag,
            l.dissipated_damper,
            l.wind_work,
            l.dissipated_contact,
            l.dissipated_limit,
            l.dissipated_tearing,
        ]
        .into_iter()
        .chain(l.power)
        {
            w.f64(v);
        }
        w.bool(self.power_dirty);

        w.tag(b"PINS");
        let pinned = (0..self.pinned.len()).filter(|&p| self.pinned[p]);
        w.u64s(pinned.map(|p| p as u64).collect::<Vec<u64>>().into_iter());

        w.tag(b"WIND");
        w.vec3(self.forces.wind);
        w.f64(self.forces.viscosity);
        w.bool(self.gusts_on);
        w.u128(self.gusts.as_ref().map_or(0, |g| g.position()));

        w.tag(b"HAND");
        w.u64(self.forces.handles.len() as u64);
        for h in &self.forces.handles {
            w.u64(h.particle as u64);
            w.vec3(h.target);
            w.f64(h.k);
            w.f64(h.c);
        }

        w.tag(b"INTG");
        self.integrator.save_history(&mut w);

        w.tag(b"TEAR");
        let broken = (0..self.mesh.springs.len()).filter(|&s| !self.forces.is_alive(s));
        w.u64s(broken.map(|s| s as u64).collect::<Vec<u64>>().into_iter());
        w.f64(self.tearer.as_ref().map_or(0.0, |t| t.broken_energy()));
        w.u64(self.forces.topology_generation);

        w.tag(b"CONT");
        let counts = self
            .contact
            .as_ref()
            .map(|c| c.counts())
            .unwrap_or_default();
        w.u64(u64::from(counts.obstacle));
        w.u64(u64::from(counts.self_pairs));
        w.u64(u64::from(counts.self_projections));

        w.tag(b"CORR");
        w.bool(self.last_correction.is_some());
        let c = self.last_correction.unwrap_or(Correction {
            over_limit: 0,
            sweeps: 0,
            mechanical_before: 0.0,
            mechanical_after: 0.0,
            kept: 0.0,
        });
        w.u64(c.over_limit as u64);
        w.u64(u64::from(c.sweeps));
        w.f64(c.mechanical_before);
        w.f64(c.mechanical_after);
        w.f64(c.kept);
        w.tag(b"END.");
        w.into_bytes()
    }

    /// The simulation of `params` at the point `bytes` (a
    /// [`Self::snapshot`] of a simulation of the same spec) was taken,
    /// stepping on `threads` threads (any number: the bits do not depend
    /// on it).
    pub fn restore(params: Params, threads: usize, bytes: &[u8]) -> Result<Self, CheckpointError> {
        let mut sim = Simulation::new(params, threads);
        let mut r = Reader::new(bytes);
        sim.read_snapshot(&mut r)?;
        r.finish()?;
        Ok(sim)
    }

    fn read_snapshot(&mut self, r: &mut Reader) -> Result<(), CheckpointError> {
        r.tag(b"SHAP")?;
        let method = r.text("the method")?;
        if method != self.params.method.name() {
            return Err(mismatch("method", method, self.params.method.name()));
        }
        let (nx, ny) = (r.u64("nx")?, r.u64("ny")?);
        if (nx, ny) != (self.mesh.nx as u64, self.mesh.ny as u64) {
            return Err(mismatch(
                "a grid of",
                format!("{nx} x {ny}"),
                format!("{} x {}", self.mesh.nx, self.mesh.ny),
            ));
        }
        let springs = self.mesh.springs.len();
        let n = r.u64("the springs")?;
        if n != springs as u64 {
            return Err(mismatch("springs", n, springs));
        }

        r.tag(b"STAT")?;
        self.step = r.u64("the step")?;
        r.f64s_into(self.state.x.flat_mut(), "the positions")?;
        r.f64s_into(self.state.v.flat_mut(), "the velocities")?;

        r.tag(b"BOOK")?;
        let mut books = [0.0; 9];
        for b in &mut books {
            *b = r.f64("the energy books")?;
        }
        self.ledger = Ledger {
            dissipated_drag: books[0],
            dissipated_damper: books[1],
            wind_work: books[2],
            dissipated_contact: books[3],
            dissipated_limit: books[4],
            dissipated_tearing: books[5],
            power: [books[6], books[7], books[8]],
        };
        self.power_dirty = r.bool("whether the power is stale")?;

        r.tag(b"PINS")?;
        let particles = self.mesh.particles();
        let pinned = r.indices(particles, "the pinned particles")?;
        let mut now = vec![false; particles];
        for p in pinned {
            now[p] = true;
        }
        for (p, &pin) in now.iter().enumerate() {
            if self.pinned[p] != pin {
                self.pinned[p] = pin;
                let free = 1.0 / self.forces.masses()[p];
                self.forces.set_inv_mass(p, if pin { 0.0 } else { free });
            }
        }

        r.tag(b"WIND")?;
        self.forces.wind = r.vec3("the wind velocity")?;
        self.forces.viscosity = r.f64("the wind viscosity")?;
        self.gusts_on = r.bool("whether gusts are on")?;
        let position = r.u128("the gust generator's position")?;
        if let Some(g) = &mut self.gusts {
            g.set_position(position);
        }

        r.tag(b"HAND")?;
        let handles = r.len_at_most(particles, "the drag handles")?;
        self.forces.handles.clear();
        for _ in 0..handles {
            let particle = r.u64("a drag handle's particle")?;
            let last = self.forces.handles.last().map(|h| h.particle as u64);
            if particle >= particles as u64 || last.is_some_and(|l| particle <= l) {
                return Err(CheckpointError(format!(
                    "a drag handle's particle {particle} is out of order or not below {particles}"
                )));
            }
            self.forces.handles.push(Handle {
                particle: particle as usize,
                target: r.vec3("a drag handle's target")?,
                k: r.f64("a drag handle's stiffness")?,
                c: r.f64("a drag handle's damping")?,
            });
        }

        r.tag(b"INTG")?;
        let at = Resume {
            state: &self.state,
            forces: &self.forces,
            dt: self.params.dt,
        };
        self.integrator.load_history(r, &at)?;

        r.tag(b"TEAR")?;
        let broken = r.indices(springs, "the broken springs")?;
        let energy = r.f64("the energy of the broken springs")?;
        let generation = r.u64("the topology generation")?;
        match &mut self.tearer {
            Some(t) => t.restore(&broken, energy, &self.mesh, &mut self.forces),
            None if broken.is_empty() => {}
            None => {
                return Err(CheckpointError(format!(
                    "it has {} broken springs, and this spec has no tearing",
                    broken.len()
                )));
            }
        }
        self.forces.topology_generation = generation;

        r.tag(b"CONT")?;
        let mut count = |what: &str| -> Result<u32, CheckpointError> {
            let n = r.u64(what)?;
            u32::try_from(n).map_err(|_| CheckpointError(format!("{what}: {n} is too many")))
        };
        let counts = ContactCounts {
            obstacle: count("the contact count")?,
            self_pairs: count("the self-collision pairs")?,
            self_projections: count("the self-collision projections")?,
        };
        if let Some(c) = &mut self.contact {
            c.set_counts(counts);
        }

        r.tag(b"CORR")?;
        let some = r.bool("whether the strain limit corrected")?;
        let over_limit = r.u64("the springs over the limit")? as usize;
        let sweeps = r.u64("the strain limit's sweeps")?;
        let correction = Correction {
            over_limit,
            sweeps: u32::try_from(sweeps).unwrap_or(u32::MAX),
            mechanical_before: r.f64("the mechanical energy before")?,
            mechanical_after: r.f64("the mechanical energy after")?,
            kept: r.f64("the fraction kept")?,
        };
        self.last_correction = some.then_some(correction);
        r.tag(b"END.")
    }
}
