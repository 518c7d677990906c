//! Contact: solid obstacles and self-collision, resolved after each
//! integration step whatever the integrator (see `sim.rs`).
//!
//! | concept | file |
//! |---|---|
//! | spec fields (JSON) | `spec.rs` |
//! | their validation into checked options | `contact_check.rs` |
//! | the checked options `Params` carries | `contact_params.rs` |
//! | plane, sphere, box, capsule; projection and Coulomb friction | `obstacles.rs` |
//! | spatial hash, repulsion `U_repel`, minimum-distance safety net | `selfcollide.rs` |
//!
//! Order within a step: the integrator moves the cloth; self-collision
//! kicks apart the pairs closer than its thickness; obstacles project
//! penetrating particles and correct their velocities; the self-collision
//! safety net pushes apart any pair still too close, holding fixed the
//! particles on an obstacle (so that it does not push them back in). The particles changed are listed ([`Touched`]) so that
//! an integrator with history can make its next step from the corrected
//! state (`Integrator::after_contact`).

pub mod contact_check;
pub mod contact_params;
pub mod obstacles;
pub mod selfcollide;
pub mod spec;

use nalgebra::Vector3;

use super::mesh::Mesh;
use super::state::State;
pub use contact_params::{ContactParams, MIN_DISTANCE_FRACTION, SelfCollisionParams};
use obstacles::Obstacle;
use selfcollide::SelfCollision;

/// The particles a stage changed this step, each once, in the order first
/// changed (flags and list are reused between steps).
#[derive(Debug, Clone, Default)]
pub struct Touched {
    flags: Vec<bool>,
    list: Vec<usize>,
}

impl Touched {
    fn new(n: usize) -> Self {
        Self {
            flags: vec![false; n],
            list: Vec::new(),
        }
    }

    pub fn mark(&mut self, p: usize) {
        if !self.flags[p] {
            self.flags[p] = true;
            self.list.push(p);
        }
    }

    fn clear(&mut self) {
        for &p in &self.list {
            self.flags[p] = false;
        }
        self.list.clear();
    }

    /// The changed particles.
    pub fn list(&self) -> &[usize] {
        &self.list
    }
}

/// Contact counts of the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactCounts {
    /// Particles that touched an obstacle.
    pub obstacle: u32,
    /// Pairs closer than the self-collision thickness.
    pub self_pairs: u32,
    /// Pairs the safety net pushed apart.
    pub self_projections: u32,
}

/// The contact stage of a simulation.
#[derive(Debug, Clone)]
pub struct Contact {
    obstacles: Vec<Obstacle>,
    self_collision: Option<SelfCollision>,
    touched: Touched,
    counts: ContactCounts,
    /// Inverse masses for the safety net: 0 for particles pinned or on an
    /// obstacle this step.
    held: Vec<f64>,
}

impl Contact {
    /// The stage a spec asks for, or `None` if it asks for no contact.
    pub fn new(p: &ContactParams, mesh: &Mesh) -> Option<Self> {
        p.is_active().then(|| Self {
            obstacles: p.obstacles.clone(),
            self_collision: p.self_collision.map(|s| SelfCollision::new(s, mesh)),
            touched: Touched::new(mesh.particles()),
            counts: ContactCounts::default(),
            held: Vec::with_capacity(mesh.particles()),
        })
    }

    /// Resolve contact at time `t` (s, the end of a step of `dt`). Returns
    /// the kinetic energy removed (J); [`Self::touched`] lists the particles
    /// changed.
    pub fn resolve(
        &mut self,
        state: &mut State,
        inv_mass: &[f64],
        masses: &[f64],
        t: f64,
        dt: f64,
    ) -> f64 {
        self.touched.clear();
        let mut removed = 0.0;
        if let Some(sc) = &mut self.self_collision {
            sc.kick(state, inv_mass, dt, &mut self.touched);
            self.counts.self_pairs = sc.pairs.len() as u32;
        }
        self.held.clear();
        self.held.extend_from_slice(inv_mass);
        let mut on_obstacle = 0;
        if !self.obstacles.is_empty() {
            for (p, &w) in inv_mass.iter().enumerate() {
                if w == 0.0 {
                    continue;
                }
                let (mut x, mut v): (Vector3<f64>, Vector3<f64>) = (state.x.get(p), state.v.get(p));
                let before = v.norm_squared();
                let mut hit = false;
                for o in &self.obstacles {
                    if let Some(r) = o.resolve(x, v, t) {
                        (x, v, hit) = (r.x, r.v, true);
                    }
                }
                if hit {
                    removed += 0.5 * masses[p] * (before - v.norm_squared());
                    state.x.set(p, x);
                    state.v.set(p, v);
                    self.touched.mark(p);
                    self.held[p] = 0.0;
                    on_obstacle += 1;
                }
            }
        }
        self.counts.obstacle = on_obstacle;
        if let Some(sc) = &mut self.self_collision {
            removed += sc.safety(state, &self.held, masses);
            self.counts.self_projections = sc.projections;
        }
        removed
    }

    /// Particles the last [`Self::resolve`] changed.
    pub fn touched(&self) -> &[usize] {
        self.touched.list()
    }

    /// Contact counts of the last step.
    pub fn counts(&self) -> ContactCounts {
        self.counts
    }

    /// Put back the counts of a checkpoint's last step.
    pub fn set_counts(&mut self, counts: ContactCounts) {
        self.counts = counts;
    }

    /// Repulsion energy at the current positions over the pairs found at
    /// the last step, J (0 without self-collision).
    pub fn repulsion_energy(&self, state: &State) -> f64 {
        self.self_collision
            .as_ref()
            .map_or(0.0, |s| s.energy(state))
    }

    /// The self-collision stage, if on.
    pub fn self_collision(&self) -> Option<&SelfCollision> {
        self.self_collision.as_ref()
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
}
