//! Tearing: a spring whose strain `l / L0 - 1` passes its family's
//! threshold breaks, for good (a reset builds the cloth again).
//!
//! Checked after every step (after the strain limit, if that is on). A
//! broken spring leaves the force model (`forces::torn` takes it out of the
//! stencil kernel; implicit Euler rebuilds its spring list), the energy
//! books and the observables. A triangle of the render mesh goes with any
//! of its edges that is a spring and broke; the normals (viscous wind) and
//! the aerodynamic wind see only the triangles left. Every change bumps the
//! force model's `topology_generation`, which the session watches to tell
//! its clients.
//!
//! The elastic energy a spring held when it broke leaves the books with it
//! (it would have been released as vibration in real cloth): the energy
//! balance steps by that amount, and `broken_energy` counts it.

use std::collections::HashMap;

use super::forces::ForceModel;
use super::forces::torn::TornSpring;
use super::mesh::Mesh;
use super::params::Tearing;
use super::state::Field3;

/// Tearing thresholds and which triangle edges are which springs.
#[derive(Debug, Clone)]
pub struct Tearer {
    strain: [f64; 3],
    /// Per triangle of the mesh's list: the springs along its edges.
    edges: Vec<[Option<u32>; 3]>,
    dropped: Vec<bool>,
    broken: usize,
    broken_energy: f64,
}

impl Tearer {
    pub fn new(t: Tearing, mesh: &Mesh) -> Self {
        let sp = &mesh.springs;
        let by_ends: HashMap<(u32, u32), u32> = (0..sp.len())
            .map(|s| ((sp.a[s], sp.b[s]), s as u32))
            .collect();
        let find = |p: u32, q: u32| by_ends.get(&(p.min(q), p.max(q))).copied();
        let edges = mesh
            .triangles
            .iter()
            .map(|&[a, b, c]| [find(a, b), find(b, c), find(c, a)])
            .collect();
        Self {
            strain: t.strain,
            edges,
            dropped: vec![false; mesh.triangles.len()],
            broken: 0,
            broken_energy: 0.0,
        }
    }

    /// Springs broken so far.
    pub fn broken(&self) -> usize {
        self.broken
    }

    /// Elastic energy the broken springs held when they broke, J.
    pub fn broken_energy(&self) -> f64 {
        self.broken_energy
    }

    /// Break every intact spring past its threshold at positions `x`; on
    /// any, update the force model's springs and triangles. Returns how
    /// many broke.
    pub fn check(&mut self, x: &Field3, mesh: &Mesh, forces: &mut ForceModel) -> usize {
        let sp = &mesh.springs;
        let mut newly = 0;
        for s in 0..sp.len() {
            if !forces.is_alive(s) {
                continue;
            }
            let (a, b) = (sp.a[s] as usize, sp.b[s] as usize);
            let l = (x.get(b) - x.get(a)).norm();
            if l / sp.rest[s] - 1.0 > self.strain[sp.family[s].index()] || !l.is_finite() {
                if forces.alive.is_empty() {
                    forces.alive = vec![true; sp.len()];
                }
                forces.alive[s] = false;
                forces.torn.push(TornSpring {
                    a,
                    b,
                    k: sp.k[s],
                    rest: sp.rest[s],
                });
                let stretch = l - sp.rest[s];
                self.broken_energy += 0.5 * sp.k[s] * stretch * stretch;
                newly += 1;
            }
        }
        if newly == 0 {
            return 0;
        }
        self.broken += newly;
        self.springs_changed(mesh, forces);
        forces.topology_generation += 1;
        newly
    }

    /// Put back the tears of a checkpoint: the springs `broken` (indices
    /// into the mesh's list) and the energy they held. The force model's
    /// lists come out as tearing left them: the torn springs sorted by
    /// their ends (a pair of particles has one spring at most), the
    /// triangles in the mesh's order.
    pub fn restore(&mut self, broken: &[usize], energy: f64, mesh: &Mesh, forces: &mut ForceModel) {
        self.broken = broken.len();
        self.broken_energy = energy;
        if broken.is_empty() {
            return;
        }
        let sp = &mesh.springs;
        forces.alive = vec![true; sp.len()];
        forces.torn.clear();
        for &s in broken {
            forces.alive[s] = false;
            forces.torn.push(TornSpring {
                a: sp.a[s] as usize,
                b: sp.b[s] as usize,
                k: sp.k[s],
                rest: sp.rest[s],
            });
        }
        self.springs_changed(mesh, forces);
    }

    /// After springs broke: the torn list in order, the triangles left.
    fn springs_changed(&mut self, mesh: &Mesh, forces: &mut ForceModel) {
        // Sorted by near end, for the kernel (stable: list order within).
        forces.torn.sort_by_key(|t| (t.a, t.b));
        for (t, edges) in self.edges.iter().enumerate() {
            self.dropped[t] = edges
                .iter()
                .flatten()
                .any(|&s| !forces.is_alive(s as usize));
        }
        forces.triangles = mesh
            .triangles
            .iter()
            .zip(&self.dropped)
            .filter(|(_, d)| !**d)
            .map(|(t, _)| *t)
            .collect();
        forces.drop_triangles(&self.dropped);
    }
}
