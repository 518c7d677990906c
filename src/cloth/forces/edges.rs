//! The springs of a triangle mesh: a gather over each vertex's links.
//!
//! Every vertex sums the forces of its springs (`mesh::Links`, in the
//! order of the spring list), each evaluated from that vertex's end: the
//! spring's arithmetic is done twice, once at each end, where the grid's
//! stencil kernel does it once and scatters. In exchange no vertex's sum
//! depends on another's, so ranges of vertices go to threads without
//! sharing, with no atomics, and the bits do not depend on the split.
//! The two ends still get exactly opposite forces: from the other end the
//! difference `d` is exactly `-d` (IEEE subtraction is antisymmetric), so
//! the length, the factor and the damper's rate are the same bits and the
//! force is exactly negated; momentum is kept to rounding.

use rayon::prelude::*;

use crate::cloth::mesh::{Links, Mesh, Springs};
use crate::cloth::state::Field3;

/// A mesh's springs laid out for the gather: per link, its partner, its
/// spring and that spring's stiffness and rest length.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSprings {
    links: Links,
    k: Vec<f64>,
    rest: Vec<f64>,
    /// Vertices per task.
    chunk: usize,
    /// The spring list (for the implicit step's Jacobian).
    pub list: Springs,
}

impl EdgeSprings {
    /// The springs of `mesh` (a triangle mesh), `chunk` vertices per task.
    pub fn new(mesh: &Mesh, links: &Links, chunk: usize) -> Self {
        let sp = &mesh.springs;
        let k = links.spring.iter().map(|&s| sp.k[s as usize]).collect();
        let rest = links.spring.iter().map(|&s| sp.rest[s as usize]).collect();
        Self {
            links: links.clone(),
            k,
            rest,
            chunk: chunk.max(1),
            list: sp.clone(),
        }
    }

    /// Every vertex's spring force at `x` into `out` (`3 n`: x, y, z of all
    /// vertices in turn), with the dampers when `damper` is given, skipping
    /// the springs `alive` marks broken (empty: none).
    pub fn gather(
        &self,
        x: &Field3,
        damper: Option<(f64, &Field3)>,
        alive: &[bool],
        out: &mut [f64],
    ) {
        let n = x.len();
        let [xs, ys, zs] = x.row(0);
        let vel = damper.map(|(kd, v)| (kd, v.row(0)));
        let (ox, rest) = out[..3 * n].split_at_mut(n);
        let (oy, oz) = rest.split_at_mut(n);
        let c = self.chunk;
        ox.par_chunks_mut(c)
            .zip(oy.par_chunks_mut(c))
            .zip(oz.par_chunks_mut(c))
            .enumerate()
            .for_each(|(t, ((fx, fy), fz))| {
                let p0 = t * c;
                for m in 0..fx.len() {
                    let p = p0 + m;
                    let (mut ax, mut ay, mut az) = (0.0, 0.0, 0.0);
                    let (e0, e1) = (
                        self.links.start[p] as usize,
                        self.links.start[p + 1] as usize,
                    );
                    for e in e0..e1 {
                        if !alive.is_empty() && !alive[self.links.spring[e] as usize] {
                            continue;
                        }
                        let q = self.links.other[e] as usize;
                        let dx = xs[q] - xs[p];
                        let dy = ys[q] - ys[p];
                        let dz = zs[q] - zs[p];
                        let l2 = dx * dx + dy * dy + dz * dz;
                        let l = l2.sqrt();
                        let mut s = self.k[e] * (l - self.rest[e]) / l;
                        if let Some((kd, [vx, vy, vz])) = vel {
                            let rate =
                                (vx[q] - vx[p]) * dx + (vy[q] - vy[p]) * dy + (vz[q] - vz[p]) * dz;
                            s += kd * rate / l2;
                        }
                        ax += s * dx;
                        ay += s * dy;
                        az += s * dz;
                    }
                    (fx[m], fy[m], fz[m]) = (ax, ay, az);
                }
            });
    }
}
