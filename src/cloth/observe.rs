//! Observables (docs/model.md section 5), computed at recorded steps.
//!
//! These use the flat spring list, independent of the stepping kernel, so
//! they also serve as its cross-check. Sums run in a fixed order, so the
//! numbers are identical whatever the thread count.

use std::collections::VecDeque;

use nalgebra::Vector3;
use serde::Serialize;

use super::forces::{aero, wind};
use super::mesh::{Family, Mesh};
use super::params::Rest;
use super::sim::Simulation;
use super::state::Field3;

/// The scalar observables at one step. Energies in J, forces in N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Observables {
    pub step: u64,
    /// s.
    pub time: f64,
    /// `sum m v^2 / 2`.
    pub kinetic: f64,
    /// `sum_springs K (l - L0)^2 / 2`.
    pub elastic: f64,
    /// `-sum m g . (x - x0)`, zero at the start.
    pub gravitational: f64,
    /// kinetic + elastic + gravitational + repulsion.
    pub mechanical: f64,
    /// Energy taken by linear damping so far, `int c v^2 dt`.
    pub dissipated_drag: f64,
    /// Energy taken by spring dampers so far.
    pub dissipated_damper: f64,
    /// Work done on the cloth by the wind so far, `int F_wind . v dt`.
    pub wind_work: f64,
    /// Energy taken by the strain limit's corrections so far.
    pub dissipated_limit: f64,
    /// Elastic energy held by springs when they broke, so far (tearing).
    pub dissipated_tearing: f64,
    /// mechanical + dissipated - wind work: constant (zero) if the books balance.
    pub energy_balance: f64,
    /// Mean current length of structural springs, m.
    pub mean_separation: f64,
    /// Largest `l / L0 - 1` over the intact springs.
    pub max_strain: f64,
    /// 95th percentile of `l / L0 - 1` over the intact springs (nearest
    /// rank: the smallest strain with at least 95% of them at or below it).
    pub strain_p95: f64,
    /// Springs broken so far (tearing).
    pub broken_springs: u64,
    /// Conjugate gradient iterations of the last step (implicit Euler;
    /// 0 for the explicit methods).
    pub cg_iterations: u32,
    /// Sum of spring forces on free particles.
    pub force_internal: [f64; 3],
    /// Sum of gravity, drag, wind and drag handles on free particles.
    pub force_external: [f64; 3],
    /// internal + external: `sum m a` over free particles.
    pub force_net: [f64; 3],
    /// Total force the pins exert on the cloth.
    pub pin_reaction: [f64; 3],
    /// Fluid velocity, m/s.
    pub wind_velocity: [f64; 3],
    /// Self-collision repulsion energy `sum k (h - r)^2 / 2` (part of
    /// mechanical), J.
    pub repulsion: f64,
    /// Kinetic energy taken by contact so far (obstacles, self-collision
    /// safety net), J.
    pub dissipated_contact: f64,
    /// Particles that touched an obstacle at the last step.
    pub contacts: u32,
    /// Pairs closer than the self-collision thickness at the last step.
    pub self_pairs: u32,
}

impl Observables {
    /// Column names for a table of observables, in [`Observables::values`] order.
    pub fn columns() -> Vec<String> {
        let mut c: Vec<String> = [
            "step",
            "time",
            "kinetic",
            "elastic",
            "gravitational",
            "mechanical",
            "dissipated_drag",
            "dissipated_damper",
            "wind_work",
            "dissipated_limit",
            "dissipated_tearing",
            "energy_balance",
            "mean_separation",
            "max_strain",
            "strain_p95",
            "broken_springs",
            "cg_iterations",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        for v in [
            "force_internal",
            "force_external",
            "force_net",
            "pin_reaction",
            "wind_velocity",
        ] {
            for axis in ["x", "y", "z"] {
                c.push(format!("{v}_{axis}"));
            }
        }
        for name in ["repulsion", "dissipated_contact", "contacts", "self_pairs"] {
            c.push(name.to_string());
        }
        c
    }

    /// Values in [`Observables::columns`] order.
    pub fn values(&self) -> Vec<f64> {
        let mut v = vec![
            self.step as f64,
            self.time,
            self.kinetic,
            self.elastic,
            self.gravitational,
            self.mechanical,
            self.dissipated_drag,
            self.dissipated_damper,
            self.wind_work,
            self.dissipated_limit,
            self.dissipated_tearing,
            self.energy_balance,
            self.mean_separation,
            self.max_strain,
            self.strain_p95,
            self.broken_springs as f64,
            f64::from(self.cg_iterations),
        ];
        for a in [
            self.force_internal,
            self.force_external,
            self.force_net,
            self.pin_reaction,
            self.wind_velocity,
        ] {
            v.extend_from_slice(&a);
        }
        v.extend_from_slice(&[
            self.repulsion,
            self.dissipated_contact,
            f64::from(self.contacts),
            f64::from(self.self_pairs),
        ]);
        v
    }
}

/// Computes observables, reusing its buffers between calls.
#[derive(Debug, Clone)]
pub struct Observer {
    strain_energy: Vec<f64>,
    internal: Vec<Vector3<f64>>,
    normals: Field3,
    cells: wind::CellNormals,
    strains: Vec<f64>,
    aero_force: Field3,
}

impl Observer {
    pub fn new(mesh: &Mesh) -> Self {
        Self {
            strain_energy: vec![0.0; mesh.particles()],
            internal: vec![Vector3::zeros(); mesh.particles()],
            normals: Field3::zeros(mesh.nx, mesh.ny),
            cells: wind::CellNormals::of(mesh),
            strains: Vec::with_capacity(mesh.springs.len()),
            aero_force: Field3::zeros(mesh.nx, mesh.ny),
        }
    }

    /// Per-particle elastic energy of the last [`Observer::observe`]: half of
    /// each of its springs' energy, so the shares add up to the total.
    pub fn strain_energy(&self) -> &[f64] {
        &self.strain_energy
    }

    /// All observables of the simulation's current state.
    pub fn observe(&mut self, sim: &Simulation) -> Observables {
        let mesh = sim.mesh();
        let f = sim.forces();
        let (x, v) = (&sim.state().x, &sim.state().v);
        let sp = &mesh.springs;
        self.strain_energy.fill(0.0);
        self.internal.fill(Vector3::zeros());
        let (mut elastic, mut structural_len, mut structural_n) = (0.0, 0.0, 0usize);
        let mut max_strain = f64::NEG_INFINITY;
        self.strains.clear();
        for s in (0..sp.len()).filter(|&s| f.is_alive(s)) {
            let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
            let d = x.get(b) - x.get(a);
            let l = d.norm();
            let stretch = l - sp.rest[s];
            let e = 0.5 * sp.k[s] * stretch * stretch;
            elastic += e;
            self.strain_energy[a] += 0.5 * e;
            self.strain_energy[b] += 0.5 * e;
            let u = d / l;
            let mut force = u * (sp.k[s] * stretch);
            if f.damper > 0.0 {
                force += u * (f.damper * (v.get(b) - v.get(a)).dot(&u));
            }
            self.internal[a] += force;
            self.internal[b] -= force;
            if sp.family[s] == Family::Structural {
                structural_len += l;
                structural_n += 1;
            }
            let strain = l / sp.rest[s] - 1.0;
            max_strain = max_strain.max(strain);
            self.strains.push(strain);
        }
        let strain_p95 = percentile(&mut self.strains, 0.95);
        if f.viscosity > 0.0 {
            self.cells.dropped.clear();
            self.cells.dropped.extend_from_slice(f.dropped_triangles());
            wind::compute_normals(x, &mut self.cells, &mut self.normals, mesh.ny.max(1));
        }
        if let Some(a) = &f.aero {
            aero::gather(a, f.wind, &f.triangles, x, v, &mut self.aero_force);
        }
        let (mut kinetic, mut gravitational) = (0.0, 0.0);
        let (mut internal, mut external, mut reaction) =
            (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for p in 0..mesh.particles() {
            let vp = v.get(p);
            let m = f.masses()[p];
            let mut ext = f.gravity * m - vp * f.damping;
            if f.aero.is_some() {
                ext += self.aero_force.get(p);
            } else if f.has_wind() {
                ext += wind::force_at(f.viscosity, f.wind, self.normals.get(p), vp);
            }
            if let Ok(n) = f.handles.binary_search_by_key(&p, |h| h.particle) {
                let h = &f.handles[n];
                ext += (h.target - x.get(p)) * h.k - vp * h.c;
            }
            if sim.pinned()[p] {
                reaction -= self.internal[p] + ext;
            } else {
                kinetic += 0.5 * m * vp.norm_squared();
                gravitational -= m * f.gravity.dot(&(x.get(p) - mesh.x0.get(p)));
                internal += self.internal[p];
                external += ext;
            }
        }
        let ledger = sim.ledger();
        let contact = sim.contact();
        let repulsion = contact.map_or(0.0, |c| c.repulsion_energy(sim.state()));
        let counts = contact.map(|c| c.counts()).unwrap_or_default();
        let mechanical = kinetic + elastic + gravitational + repulsion;
        let dissipated = ledger.dissipated_drag
            + ledger.dissipated_damper
            + ledger.dissipated_contact
            + ledger.dissipated_limit
            + ledger.dissipated_tearing;
        Observables {
            step: sim.step_index(),
            time: sim.time(),
            kinetic,
            elastic,
            gravitational,
            mechanical,
            dissipated_drag: ledger.dissipated_drag,
            dissipated_damper: ledger.dissipated_damper,
            wind_work: ledger.wind_work,
            dissipated_limit: ledger.dissipated_limit,
            dissipated_tearing: ledger.dissipated_tearing,
            energy_balance: mechanical + dissipated - ledger.wind_work,
            mean_separation: if structural_n > 0 {
                structural_len / structural_n as f64
            } else {
                0.0
            },
            max_strain: if self.strains.is_empty() {
                0.0
            } else {
                max_strain
            },
            strain_p95,
            broken_springs: sim.broken_springs() as u64,
            cg_iterations: sim.solver_iterations(),
            force_internal: internal.into(),
            force_external: external.into(),
            force_net: (internal + external).into(),
            pin_reaction: reaction.into(),
            wind_velocity: f.wind.into(),
            repulsion,
            dissipated_contact: ledger.dissipated_contact,
            contacts: counts.obstacle,
            self_pairs: counts.self_pairs,
        }
    }
}

/// The `q` quantile of `values` by nearest rank (0 when empty); reorders them.
pub fn percentile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let rank = ((q * values.len() as f64).ceil() as usize).clamp(1, values.len());
    let (_, v, _) = values.select_nth_unstable_by(rank - 1, f64::total_cmp);
    *v
}

/// Detects rest: over a window of recorded frames the kinetic energy per
/// particle stays below its tolerance and the gravitational energy changes
/// by at most `gravity_change` of its magnitude (plus the kinetic tolerance
/// for the whole cloth, so that a cloth that never falls also comes to rest).
#[derive(Debug, Clone)]
pub struct RestDetector {
    rest: Rest,
    particles: usize,
    window: VecDeque<(f64, f64, f64)>,
    rest_time: Option<f64>,
}

impl RestDetector {
    pub fn new(rest: Rest, particles: usize) -> Self {
        Self {
            rest,
            particles,
            window: VecDeque::with_capacity(rest.window_frames + 1),
            rest_time: None,
        }
    }

    /// Feed one recorded frame; true once the cloth is (and stays) at rest.
    pub fn push(&mut self, o: &Observables) -> bool {
        self.window.push_back((o.time, o.kinetic, o.gravitational));
        if self.window.len() > self.rest.window_frames + 1 {
            self.window.pop_front();
        }
        if self.rest_time.is_none() && self.window.len() == self.rest.window_frames + 1 {
            let n = self.particles as f64;
            let still = self
                .window
                .iter()
                .all(|&(_, k, _)| k / n < self.rest.kinetic_per_particle);
            let (lo, hi) = self.window.iter().fold(
                (f64::INFINITY, f64::NEG_INFINITY),
                |(lo, hi), &(_, _, g)| (lo.min(g), hi.max(g)),
            );
            let scale = lo.abs().max(hi.abs());
            let settled =
                hi - lo <= self.rest.gravity_change * scale + self.rest.kinetic_per_particle * n;
            if still && settled {
                self.rest_time = self.window.front().map(|w| w.0);
            }
        }
        self.rest_time.is_some()
    }

    /// Time at which the cloth came to rest: the start of the first window
    /// over which the criterion held.
    pub fn rest_time(&self) -> Option<f64> {
        self.rest_time
    }
}
