//! The simulation: a cloth, its forces, an integrator and the energy books.
//!
//! [`Simulation::step`] reads as its stages: move the gusts, integrate one
//! step, correct it (Provot's strain limit and tearing, when on), resolve
//! contact (`contact`: obstacles, self-collision; last, so that nothing
//! moves a particle back inside an obstacle), account the power of the
//! dissipative and driving forces (which also checks that every velocity
//! is finite). [`Simulation::advance`] runs many
//! steps on the simulation's own thread pool; all passes split by rows, so
//! one or many threads give bit-identical results.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::contact::Contact;
use super::forces::{ForceModel, gusts::GustWalk};
use super::integrators::{Integrator, new_integrator};
use super::mesh::Mesh;
use super::observe::{Observables, Observer};
use super::par::Split;
use super::params::Params;
use super::state::{Field3, State};
use super::strain_limit::{Books, Correction, StrainLimiter};
use super::tearing::Tearer;

mod snapshot;

/// A run that went wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A value became non-finite or a spring stretched without bound.
    #[error("diverged at step {step} (t = {time} s), particle ({i}, {j}): {reason}")]
    Diverged {
        step: u64,
        time: f64,
        particle: usize,
        i: usize,
        j: usize,
        reason: String,
    },
}

/// Energy taken or given by non-conservative forces so far, J.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Ledger {
    pub dissipated_drag: f64,
    pub dissipated_damper: f64,
    pub wind_work: f64,
    /// Kinetic energy taken by contact so far (obstacles and the
    /// self-collision safety net; negative where a moving obstacle gave
    /// more than it took).
    pub dissipated_contact: f64,
    /// Taken by the strain limit's corrections (`strain_limit`).
    pub dissipated_limit: f64,
    /// Held by springs when they broke (`tearing`).
    pub dissipated_tearing: f64,
    /// Powers at the last step: drag, damper, wind (W), for the trapezoid rule.
    power: [f64; 3],
}

/// Sets the flag when dropped, also when unwinding.
struct SetOnDrop<'a>(&'a AtomicBool);

impl Drop for SetOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
    }
}

/// Run the pool's pending work on this worker until `done`, spinning (then
/// yielding the CPU after a while) when there is none.
fn keep_busy(done: &AtomicBool) {
    let mut idle = 0u32;
    while !done.load(Ordering::Acquire) {
        match rayon::yield_now() {
            Some(rayon::Yield::Executed) => idle = 0,
            _ => {
                idle = idle.saturating_add(1);
                if idle < 20_000 {
                    std::hint::spin_loop();
                } else {
                    std::thread::yield_now();
                }
            }
        }
    }
}

/// One cloth being simulated.
#[derive(Debug)]
pub struct Simulation {
    params: Params,
    mesh: Mesh,
    state: State,
    forces: ForceModel,
    integrator: Box<dyn Integrator>,
    gusts: Option<GustWalk>,
    step: u64,
    ledger: Ledger,
    row_sums: Vec<[f64; 2]>,
    pool: Arc<rayon::ThreadPool>,
    threads: usize,
    power_dirty: bool,
    /// Per particle: held fixed now (starts as the spec's pins).
    pinned: Vec<bool>,
    /// Whether the gust walk moves the wind.
    gusts_on: bool,
    /// Obstacles and self-collision, if the spec has any.
    contact: Option<Contact>,
    limiter: Option<StrainLimiter>,
    last_correction: Option<Correction>,
    tearer: Option<Tearer>,
    /// Per spring of the mesh's list, where its ends' x components are in
    /// a field (`Field3::index(p, 0)`): made when the dampers' power is
    /// first summed, so that the sum divides no indices.
    spring_ends: Vec<[usize; 2]>,
}

impl Simulation {
    /// A simulation at rest in its initial state, stepping on up to
    /// `threads` threads (small grids use one: see `par`).
    pub fn new(params: Params, threads: usize) -> Self {
        let threads = threads.max(1);
        let mesh = Mesh::new(&params);
        let split = Split::new(mesh.nx, mesh.ny, threads);
        let used = if split.parallel(mesh.particles()) {
            threads
        } else {
            1
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(used)
            .thread_name(|n| format!("telar-step-{n}"))
            .build()
            .map(Arc::new)
            .unwrap_or_else(|_| {
                Arc::new(
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .build()
                        .expect("a one-thread pool can always be built"),
                )
            });
        let state = State {
            x: mesh.x0.clone(),
            v: Field3::zeros(mesh.nx, mesh.ny),
        };
        let forces = ForceModel::new(&params, &mesh, split);
        let integrator = new_integrator(&params);
        let gusts = params.gusts.map(|g| GustWalk::new(g, params.seed));
        let row_sums = vec![[0.0; 2]; mesh.ny];
        let pinned = mesh.pinned.clone();
        let contact = Contact::new(&params.contact, &mesh);
        let limiter = params
            .strain_limit
            .map(|l| StrainLimiter::new(l, mesh.nx, mesh.ny));
        let tearer = params.tearing.map(|t| Tearer::new(t, &mesh));
        Simulation {
            params,
            mesh,
            state,
            forces,
            integrator,
            gusts,
            step: 0,
            ledger: Ledger::default(),
            row_sums,
            pool,
            threads: used,
            power_dirty: true,
            pinned,
            gusts_on: true,
            contact,
            limiter,
            last_correction: None,
            tearer,
            spring_ends: Vec::new(),
        }
    }

    /// What the strain limit did after the last step (None: it is off, or
    /// no spring was over its limit).
    pub fn last_correction(&self) -> Option<&Correction> {
        self.last_correction.as_ref()
    }

    /// Springs broken so far (0 without tearing).
    pub fn broken_springs(&self) -> usize {
        self.tearer.as_ref().map_or(0, Tearer::broken)
    }

    /// Counts changes of the springs and triangles (tearing); 0 at the start.
    pub fn topology_generation(&self) -> u64 {
        self.forces.topology_generation
    }

    /// The triangles left (all of the mesh's without tearing).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.forces.triangles
    }

    pub fn params(&self) -> &Params {
        &self.params
    }
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn forces(&self) -> &ForceModel {
        &self.forces
    }
    pub fn ledger(&self) -> &Ledger {
        &self.ledger
    }
    /// Steps taken.
    pub fn step_index(&self) -> u64 {
        self.step
    }
    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.params.dt
    }
    /// Linear solver iterations of the last step (0 for explicit methods).
    pub fn solver_iterations(&self) -> u32 {
        self.integrator.solver_iterations()
    }
    /// The contact stage, if the spec asks for obstacles or self-collision.
    pub fn contact(&self) -> Option<&Contact> {
        self.contact.as_ref()
    }
    /// Threads that step this simulation.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Change the state from outside (tests, initial perturbations). The
    /// integrator forgets its history and the energy books restart their
    /// power from the new velocities.
    pub fn state_mut(&mut self) -> &mut State {
        self.integrator.reset();
        self.ledger.power = [0.0; 3];
        self.power_dirty = true;
        &mut self.state
    }

    /// Which particles are held fixed now.
    pub fn pinned(&self) -> &[bool] {
        &self.pinned
    }

    /// Pin (hold still where it is) or unpin particle `p`. Pinning stops it.
    pub fn set_pinned(&mut self, p: usize, pinned: bool) {
        if self.pinned[p] == pinned {
            return;
        }
        self.pinned[p] = pinned;
        let w = if pinned {
            0.0
        } else {
            1.0 / self.forces.masses()[p]
        };
        self.forces.set_inv_mass(p, w);
        if pinned {
            let v = &mut self.state_mut().v;
            v.set(p, nalgebra::Vector3::zeros());
        } else {
            self.state_mut();
        }
    }

    /// Change the wind: any of its velocity (m/s), viscosity (kg/s), and
    /// whether gusts move it.
    pub fn set_wind(
        &mut self,
        velocity: Option<nalgebra::Vector3<f64>>,
        viscosity: Option<f64>,
        gusts_on: Option<bool>,
    ) {
        if let Some(u) = velocity {
            self.forces.wind = u;
        }
        if let Some(k) = viscosity {
            self.forces.viscosity = k;
        }
        if let Some(on) = gusts_on {
            self.gusts_on = on;
        }
        // The energy books' power depends on the wind.
        self.power_dirty = true;
    }

    /// Whether the gusts move the wind now.
    pub fn gusts_on(&self) -> bool {
        self.gusts_on && self.gusts.is_some()
    }

    /// Drag particle `p` toward `target` (m) with a critically damped
    /// spring, as stiff as the structural springs but at most what the step
    /// allows (`omega dt <= 0.5`). Dragging a pinned particle does nothing
    /// until it is unpinned. Work done by the handle is outside the energy
    /// books.
    pub fn drag(&mut self, p: usize, target: nalgebra::Vector3<f64>) {
        let m = self.forces.masses()[p];
        let k = self
            .params
            .stiffness
            .structural
            .min(m * (0.5 / self.params.dt).powi(2));
        let handle = super::forces::Handle {
            particle: p,
            target,
            k,
            c: 2.0 * (k * m).sqrt(),
        };
        let hs = &mut self.forces.handles;
        match hs.binary_search_by_key(&p, |h| h.particle) {
            Ok(n) => hs[n] = handle,
            Err(n) => hs.insert(n, handle),
        }
    }

    /// Let go of particle `p`; true if it was being dragged.
    pub fn release(&mut self, p: usize) -> bool {
        let hs = &mut self.forces.handles;
        match hs.binary_search_by_key(&p, |h| h.particle) {
            Ok(n) => {
                hs.remove(n);
                true
            }
            Err(_) => false,
        }
    }

    /// Run `steps` steps, stopping early at a divergence.
    ///
    /// With more than one thread, the other workers stay awake for the whole
    /// call, taking their share of each pass as soon as it is offered
    /// (`keep_busy`): a step takes about a millisecond, and a worker that
    /// fell asleep between passes costs a wake-up of a sizeable part of that.
    pub fn advance(&mut self, steps: u64) -> Result<(), SimError> {
        let pool = Arc::clone(&self.pool);
        let threads = self.threads;
        pool.install(|| {
            if threads <= 1 {
                return self.run_steps(steps);
            }
            let done = AtomicBool::new(false);
            let (result, ()) = rayon::join(
                || {
                    let _finished = SetOnDrop(&done);
                    self.run_steps(steps)
                },
                || keep_busy(&done),
            );
            result
        })
    }

    fn run_steps(&mut self, steps: u64) -> Result<(), SimError> {
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    /// One time step.
    pub fn step(&mut self) -> Result<(), SimError> {
        if self.power_dirty {
            self.ledger.power = self.power()?;
            self.power_dirty = false;
        }
        if let (Some(g), true) = (&mut self.gusts, self.gusts_on) {
            g.before_step(self.step, &mut self.forces.wind);
        }
        let filled = self.integrator.step(
            &mut self.state,
            &mut self.forces,
            self.params.dt,
            &mut self.row_sums,
        );
        self.step += 1;
        // Corrections, then contact; either makes the integrator's row sums
        // stale. The aerodynamic force depends on every velocity: the
        // integrator's row sums saw it at its own (predicted) velocities, so
        // take it again.
        let corrected = self.correct();
        let filled = self.resolve_contact() && filled && !corrected;
        let power = self.power_from(filled && self.forces.aero.is_none())?;
        let dt = self.params.dt;
        let l = &mut self.ledger;
        l.dissipated_drag += 0.5 * (l.power[0] + power[0]) * dt;
        l.dissipated_damper += 0.5 * (l.power[1] + power[1]) * dt;
        l.wind_work += 0.5 * (l.power[2] + power[2]) * dt;
        l.power = power;
        Ok(())
    }

    /// The contact stage after a step; false if it changed the state (the
    /// integrator's power sums are then stale).
    fn resolve_contact(&mut self) -> bool {
        let (t, dt) = (self.time(), self.params.dt);
        let Some(c) = &mut self.contact else {
            return true;
        };
        let removed = c.resolve(
            &mut self.state,
            self.forces.inv_mass(),
            self.forces.masses(),
            t,
            dt,
        );
        self.ledger.dissipated_contact += removed;
        if c.touched().is_empty() {
            return true;
        }
        self.integrator.after_contact(&self.state, c.touched(), dt);
        false
    }

    /// After a step: Provot's strain limit, then tearing. Either may change
    /// the state or the forces; the integrator is told. True if either did
    /// (the integrator's power sums are then stale).
    fn correct(&mut self) -> bool {
        let mut changed = false;
        if let Some(limiter) = &mut self.limiter {
            let books = Books {
                masses: self.forces.masses(),
                gravity: self.params.gravity,
                x0: &self.mesh.x0,
                pinned: &self.pinned,
                alive: &self.forces.alive,
            };
            let dragged = self.forces.handles.iter().map(|h| h.particle);
            let (x, v) = (&mut self.state.x, &mut self.state.v);
            self.last_correction = limiter.apply(x, v, &self.mesh.springs, dragged, &books);
            if let Some(c) = &self.last_correction {
                self.ledger.dissipated_limit += c.removed();
                changed = true;
            }
        }
        if let Some(tearer) = &mut self.tearer {
            let before = tearer.broken_energy();
            if tearer.check(&self.state.x, &self.mesh, &mut self.forces) > 0 {
                self.ledger.dissipated_tearing += tearer.broken_energy() - before;
                changed = true;
            }
        }
        if changed {
            let dt = self.params.dt;
            self.integrator
                .state_corrected(&self.state, &mut self.forces, dt);
        }
        changed
    }

    /// Powers of drag, dampers and wind at the current state, W; fails if a
    /// velocity is not finite.
    fn power(&mut self) -> Result<[f64; 3], SimError> {
        self.power_from(false)
    }

    /// As [`Self::power`], reusing per-row sums the integrator filled if
    /// `filled`.
    fn power_from(&mut self, filled: bool) -> Result<[f64; 3], SimError> {
        let v = &self.state.v;
        if !filled {
            if self.forces.has_wind() {
                self.forces.prepare_at(&self.state.x, v);
            }
            let f = &self.forces;
            self.row_sums
                .par_iter_mut()
                .with_min_len(f.split.rows)
                .enumerate()
                .for_each(|(j, sums)| *sums = f.row_power(j, v.row(j)));
        }
        let (mut v2, mut wind_power) = (0.0, 0.0);
        for s in &self.row_sums {
            v2 += s[0];
            wind_power += s[1];
        }
        if !v2.is_finite() || !wind_power.is_finite() {
            return Err(self.diverged("a velocity is not finite"));
        }
        let mut damper_power = 0.0;
        if self.forces.damper > 0.0 {
            let (x, sp) = (&self.state.x, &self.mesh.springs);
            if self.spring_ends.len() != sp.len() {
                self.spring_ends = (0..sp.len())
                    .map(|s| [x.index(sp.a[s] as usize, 0), x.index(sp.b[s] as usize, 0)])
                    .collect();
            }
            let (nx, xs, vs) = (x.nx(), x.flat(), v.flat());
            let at = |f: &[f64], p: usize| nalgebra::Vector3::new(f[p], f[p + nx], f[p + 2 * nx]);
            for (s, &[a, b]) in self.spring_ends.iter().enumerate() {
                if !self.forces.is_alive(s) {
                    continue;
                }
                let d = at(xs, b) - at(xs, a);
                let rate = (at(vs, b) - at(vs, a)).dot(&d) / d.norm();
                damper_power += self.forces.damper * rate * rate;
            }
        }
        Ok([self.forces.damping * v2, damper_power, wind_power])
    }

    /// The error for a divergence found now, naming the first bad particle.
    pub fn diverged(&self, reason: &str) -> SimError {
        let (x, v) = (&self.state.x, &self.state.v);
        let particle = (0..self.mesh.particles())
            .find(|&p| {
                !(x.get(p).iter().all(|c| c.is_finite()) && v.get(p).iter().all(|c| c.is_finite()))
            })
            .unwrap_or(0);
        let (i, j) = self.mesh.grid_index(particle);
        SimError::Diverged {
            step: self.step,
            time: self.time(),
            particle,
            i,
            j,
            reason: reason.to_string(),
        }
    }

    /// Check a recorded frame for a runaway stretch.
    pub fn check_stretch(&self, o: &Observables) -> Result<(), SimError> {
        let limit = self.params.divergence_stretch;
        if o.max_strain + 1.0 > limit || !o.max_strain.is_finite() {
            let (x, sp) = (&self.state.x, &self.mesh.springs);
            let worst = (0..sp.len())
                .filter(|&s| self.forces.is_alive(s))
                .max_by(|&s, &t| {
                    let ls =
                        (x.get(sp.b[s] as usize) - x.get(sp.a[s] as usize)).norm() / sp.rest[s];
                    let lt =
                        (x.get(sp.b[t] as usize) - x.get(sp.a[t] as usize)).norm() / sp.rest[t];
                    ls.total_cmp(&lt)
                })
                .map(|s| sp.a[s] as usize)
                .unwrap_or(0);
            let (i, j) = self.mesh.grid_index(worst);
            return Err(SimError::Diverged {
                step: self.step,
                time: self.time(),
                particle: worst,
                i,
                j,
                reason: format!(
                    "a spring stretched to {:.4e} times its rest length (limit run.divergence_stretch = {limit})",
                    o.max_strain + 1.0
                ),
            });
        }
        Ok(())
    }

    /// Observables of the current state (a convenience over [`Observer`]).
    pub fn observe(&self) -> Observables {
        Observer::new(&self.mesh).observe(self)
    }
}
