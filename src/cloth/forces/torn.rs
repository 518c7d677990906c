//! Broken springs (tearing): the stencil kernel of `springs` evaluates every
//! spring of the grid, so a broken one is taken back out. Right after the
//! kernel has added a row's springs to the accumulator ring, each broken
//! spring that starts in that row has its force (the same Hooke and damper
//! terms) subtracted from its near end and added back to its far end; a
//! block's halo rows do the same for the far ends only. The two ends stay
//! exactly opposite and the order of the terms is fixed, so results still
//! do not depend on the thread count. What remains of a broken spring is
//! rounding, `~1e-16` of its force.

use super::springs::{ForwardStencil, accumulator_mut};
use crate::cloth::state::Field3;

/// One broken spring, from its near end `a` to its far end `b` (flat
/// indices, `a < b`, as in the mesh's spring list).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TornSpring {
    pub a: usize,
    pub b: usize,
    /// N/m.
    pub k: f64,
    /// m.
    pub rest: f64,
}

/// The force the kernel puts on the near end `a` (the far end gets minus it).
fn force(t: &TornSpring, x: &Field3, damper: Option<(f64, &Field3)>) -> [f64; 3] {
    let (p, q) = (x.get(t.a), x.get(t.b));
    let d = q - p;
    let (dx, dy, dz) = (d.x, d.y, d.z);
    let l2 = dx * dx + dy * dy + dz * dz;
    let l = l2.sqrt();
    let s = t.k * (l - t.rest) / l;
    let mut f = [s * dx, s * dy, s * dz];
    if let Some((kd, v)) = damper {
        let dv = v.get(t.b) - v.get(t.a);
        let rate = dv.x * dx + dv.y * dy + dv.z * dz;
        let s = kd * rate / l2;
        f[0] += s * dx;
        f[1] += s * dy;
        f[2] += s * dz;
    }
    f
}

/// The broken springs starting in row `r` of rows `nx` long (`torn` is
/// sorted by `a`).
fn in_row(torn: &[TornSpring], r: usize, nx: usize) -> &[TornSpring] {
    let lo = torn.partition_point(|t| t.a < r * nx);
    let hi = torn.partition_point(|t| t.a < (r + 1) * nx);
    &torn[lo..hi]
}

fn add_to(fs: &ForwardStencil, scratch: &mut [f64], p: usize, nx: usize, f: [f64; 3], sign: f64) {
    let acc = accumulator_mut(fs, p / nx, scratch);
    for (c, fc) in acc.into_iter().zip(f) {
        c[p % nx] += sign * fc;
    }
}

/// Take row `r`'s broken springs out of the ring: both ends if `near`,
/// otherwise only the far ends in rows `first_far` and after.
#[allow(clippy::too_many_arguments)]
pub fn cancel_row(
    torn: &[TornSpring],
    r: usize,
    x: &Field3,
    damper: Option<(f64, &Field3)>,
    fs: &ForwardStencil,
    scratch: &mut [f64],
    near: bool,
    first_far: usize,
) {
    let nx = x.nx();
    for t in in_row(torn, r, nx) {
        if !near && t.b / nx < first_far {
            continue;
        }
        let f = force(t, x, damper);
        if near {
            add_to(fs, scratch, t.a, nx, f, -1.0);
        }
        add_to(fs, scratch, t.b, nx, f, 1.0);
    }
}
