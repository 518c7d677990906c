//! Provot's deformation constraint (X. Provot, "Deformation constraints in
//! a mass-spring model to describe rigid cloth behavior", Graphics
//! Interface 1995).
//!
//! Stiff springs need tiny steps; soft ones let the cloth stretch like
//! rubber ("super-elastic" near the pins). Provot keeps soft springs and
//! caps their elongation: after each step, every spring longer than
//! `(1 + tau) L0` is shortened back to that length by moving its ends along
//! the spring. A free end moves; a pinned or dragged end stays (if both are
//! held, the spring is left alone); two free ends share the correction half
//! and half, which keeps their centre, and so momentum and gravitational
//! energy. Shortening one spring may stretch its neighbours, so the pass is
//! repeated (Gauss-Seidel, forward then backward through the spring list,
//! deterministic) up to
//! `iterations` times, stopping early once no spring is over its limit.
//!
//! **Velocities.** Provot moves positions only. Here, for every spring at
//! its limit after the sweeps, in as many sweeps again (forward and
//! backward, until none is left), the component of the ends' relative
//! velocity along the spring that would stretch it further (separating,
//! `(v_b - v_a) . u > 0`) is removed by an impulse along the spring shared
//! as the positions were: a perfectly inelastic collision along the spring.
//! Such an impulse never raises the kinetic energy (it takes
//! `m r² / 4` for two free ends, `m r² / 2` for one, `r` the separating
//! rate) and leaves the tangential motion alone. Adding the position change
//! over `dt` to the velocities (the position-based alternative) would
//! inject energy, and is not done.
//!
//! **Energy.** Moving positions changes the potential energy: a free end
//! pulled toward a pin above it rises, and neighbouring springs stretch. So
//! the correction checks the books: with `E = kinetic + elastic +
//! gravitational` (as `observe` defines them) before the correction, if
//! `E` after it is higher, the excess is taken from the kinetic energy by
//! scaling the free particles' velocities; if the kinetic energy cannot pay
//! for it, the position correction is scaled back (halved, up to 8 times,
//! then undone) until it can. So the correction never adds mechanical
//! energy, by construction; what it removes is reported, and the
//! simulation's energy books count it as dissipated (`dissipated_limit`).
//!
//! Cost: one pass over the springs per step when nothing is over its limit;
//! otherwise the sweeps plus three passes (energy before, velocities, energy
//! after). Serial, in a fixed order: results do not depend on threads.

use nalgebra::Vector3;

use super::mesh::Springs;
use super::params::StrainLimit;
use super::state::Field3;

/// Springs at `(1 + tau) L0 (1 - AT_LIMIT)` or longer count as at their
/// limit for the velocity correction.
const AT_LIMIT: f64 = 1e-9;
/// Sweeps end once no spring is over its limit by more than this fraction
/// of it (rounding leaves some at a few ulps over)...
const SETTLED_STRAIN: f64 = 1e-12;
/// ... and no separating rate along a spring at its limit is above this, m/s.
const SETTLED_RATE: f64 = 1e-12;
/// Halvings of the position correction tried before it is dropped.
const HALVINGS: u32 = 8;
/// Relative margin by which the books end below where they were when the
/// kinetic energy pays for a correction.
const MARGIN: f64 = 1e-13;

/// What the energy books need to measure the mechanical energy.
#[derive(Debug, Clone, Copy)]
pub struct Books<'a> {
    /// kg, per particle.
    pub masses: &'a [f64],
    /// m/s².
    pub gravity: Vector3<f64>,
    /// Initial positions (gravitational energy is relative to them), m.
    pub x0: &'a Field3,
    /// Pinned particles: neither kinetic nor gravitational energy.
    pub pinned: &'a [bool],
    /// Per spring: false once broken (empty: all intact).
    pub alive: &'a [bool],
}

/// What one correction did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correction {
    /// Springs over their limit in the first sweep.
    pub over_limit: usize,
    /// Sweeps run.
    pub sweeps: u32,
    /// Mechanical energy before and after the correction, J.
    pub mechanical_before: f64,
    pub mechanical_after: f64,
    /// Fraction of the position correction kept (1 unless the kinetic
    /// energy could not pay for the potential energy it added).
    pub kept: f64,
}

impl Correction {
    /// Mechanical energy the correction removed, J (0 or more).
    pub fn removed(&self) -> f64 {
        (self.mechanical_before - self.mechanical_after).max(0.0)
    }
}

/// Provot's constraint with its scratch buffers.
#[derive(Debug, Clone)]
pub struct StrainLimiter {
    limit: StrainLimit,
    /// Held particles: pinned or dragged.
    fixed: Vec<bool>,
    x_before: Field3,
    v_before: Field3,
    x_full: Field3,
    v_full: Field3,
}

impl StrainLimiter {
    pub fn new(limit: StrainLimit, nx: usize, ny: usize) -> Self {
        Self {
            limit,
            fixed: vec![false; nx * ny],
            x_before: Field3::zeros(nx, ny),
            v_before: Field3::zeros(nx, ny),
            x_full: Field3::zeros(nx, ny),
            v_full: Field3::zeros(nx, ny),
        }
    }

    /// The limits.
    pub fn limit(&self) -> StrainLimit {
        self.limit
    }

    fn max_length(&self, springs: &Springs, s: usize) -> f64 {
        (1.0 + self.limit.tau[springs.family[s].index()]) * springs.rest[s]
    }

    /// Shares of a correction moved by ends a and b, or None if both are held.
    fn shares(&self, a: usize, b: usize) -> Option<(f64, f64)> {
        match (self.fixed[a], self.fixed[b]) {
            (true, true) => None,
            (true, false) => Some((0.0, 1.0)),
            (false, true) => Some((1.0, 0.0)),
            (false, false) => Some((0.5, 0.5)),
        }
    }

    /// Apply the constraint to `(x, v)`; `dragged` lists particles held by
    /// a drag handle. None when no spring was over its limit (nothing
    /// changed).
    pub fn apply(
        &mut self,
        x: &mut Field3,
        v: &mut Field3,
        springs: &Springs,
        dragged: impl Iterator<Item = usize>,
        books: &Books,
    ) -> Option<Correction> {
        let alive = |s: usize| books.alive.get(s).copied().unwrap_or(true);
        let over = (0..springs.len()).any(|s| {
            alive(s) && {
                let (a, b) = (springs.a[s] as usize, springs.b[s] as usize);
                (x.get(b) - x.get(a)).norm() > self.max_length(springs, s)
            }
        });
        if !over {
            return None;
        }
        self.fixed.copy_from_slice(books.pinned);
        for p in dragged {
            self.fixed[p] = true;
        }
        let before = mechanical(x, v, springs, books);
        self.x_before.copy_from(x);
        self.v_before.copy_from(v);
        let (mut over_limit, mut sweeps) = (0, 0);
        for sweep in 0..self.limit.iterations {
            let n = self.sweep(x, springs, books, sweep % 2 == 1);
            sweeps += 1;
            if sweep == 0 {
                over_limit = n;
            }
            if n == 0 {
                break;
            }
        }
        for sweep in 0..self.limit.iterations {
            if !self.stop_separating(x, v, springs, books, sweep % 2 == 1) {
                break;
            }
        }
        // The books: take any energy the move added from the kinetic energy,
        // or move less.
        self.x_full.copy_from(x);
        self.v_full.copy_from(v);
        let mut kept = 1.0;
        let mut after = mechanical(x, v, springs, books);
        let mut halvings = 0;
        while after > before {
            let kinetic = kinetic(v, books);
            // A hair more than the excess, so that rounding cannot leave
            // the books above where they were.
            let excess = (after - before) + MARGIN * (before.abs() + kinetic);
            if kinetic > excess {
                let scale = ((kinetic - excess) / kinetic).sqrt();
                for c in v.flat_mut() {
                    *c *= scale;
                }
                after = mechanical(x, v, springs, books);
                if after <= before {
                    break;
                }
            }
            if halvings == HALVINGS {
                // Give up: the state as it was.
                x.copy_from(&self.x_before);
                v.copy_from(&self.v_before);
                kept = 0.0;
                after = before;
                break;
            }
            // Not enough kinetic energy: scale the move back and try again.
            halvings += 1;
            kept = 0.5f64.powi(halvings as i32);
            blend(x, &self.x_before, &self.x_full, kept);
            v.copy_from(&self.v_full);
            after = mechanical(x, v, springs, books);
        }
        Some(Correction {
            over_limit,
            sweeps,
            mechanical_before: before,
            mechanical_after: after,
            kept,
        })
    }

    /// Spring `s` if it is intact and has an end free to move: its ends,
    /// their shares, `d = x_b - x_a` and its length.
    fn movable(&self, s: usize, x: &Field3, springs: &Springs, books: &Books) -> Option<Movable> {
        if !books.alive.get(s).copied().unwrap_or(true) {
            return None;
        }
        let (a, b) = (springs.a[s] as usize, springs.b[s] as usize);
        let shares = self.shares(a, b)?;
        let d = x.get(b) - x.get(a);
        Some(Movable {
            a,
            b,
            shares,
            d,
            l: d.norm(),
        })
    }

    /// One Gauss-Seidel sweep, through the spring list or (`backward`) back
    /// through it; returns how many springs were over their limit.
    fn sweep(&self, x: &mut Field3, springs: &Springs, books: &Books, backward: bool) -> usize {
        let mut n = 0;
        for s in sweep_order(springs.len(), backward) {
            let Some(Movable {
                a,
                b,
                shares: (wa, wb),
                d,
                l,
            }) = self.movable(s, x, springs, books)
            else {
                continue;
            };
            let max = self.max_length(springs, s);
            if l > max {
                n += usize::from(l > max * (1.0 + SETTLED_STRAIN));
                let shift = d * ((l - max) / l);
                x.set(a, x.get(a) + shift * wa);
                x.set(b, x.get(b) - shift * wb);
            }
        }
        n
    }

    /// Remove the separating velocity along every spring at its limit, in
    /// one sweep (forward or `backward`); true if any was removed.
    fn stop_separating(
        &self,
        x: &Field3,
        v: &mut Field3,
        springs: &Springs,
        books: &Books,
        backward: bool,
    ) -> bool {
        let mut any = false;
        for s in sweep_order(springs.len(), backward) {
            let Some(Movable {
                a,
                b,
                shares: (wa, wb),
                d,
                l,
            }) = self.movable(s, x, springs, books)
            else {
                continue;
            };
            if l < self.max_length(springs, s) * (1.0 - AT_LIMIT) || l == 0.0 {
                continue;
            }
            let u = d / l;
            let rate = (v.get(b) - v.get(a)).dot(&u);
            if rate > 0.0 {
                v.set(a, v.get(a) + u * (rate * wa));
                v.set(b, v.get(b) - u * (rate * wb));
                any |= rate > SETTLED_RATE;
            }
        }
        any
    }
}

/// A spring the constraint may shorten.
struct Movable {
    a: usize,
    b: usize,
    /// Parts of a correction that move a and b.
    shares: (f64, f64),
    d: Vector3<f64>,
    l: f64,
}

/// `x = from + kept (to - from)`.
fn blend(x: &mut Field3, from: &Field3, to: &Field3, kept: f64) {
    for ((o, f), t) in x.flat_mut().iter_mut().zip(from.flat()).zip(to.flat()) {
        *o = f + kept * (t - f);
    }
}

/// Kinetic energy of the free particles, J.
fn kinetic(v: &Field3, books: &Books) -> f64 {
    (0..v.len())
        .filter(|&p| !books.pinned[p])
        .map(|p| 0.5 * books.masses[p] * v.get(p).norm_squared())
        .sum()
}

/// Kinetic + elastic + gravitational energy, as `observe` defines them, J.
pub fn mechanical(x: &Field3, v: &Field3, springs: &Springs, books: &Books) -> f64 {
    let mut elastic = 0.0;
    for s in 0..springs.len() {
        if !books.alive.get(s).copied().unwrap_or(true) {
            continue;
        }
        let (a, b) = (springs.a[s] as usize, springs.b[s] as usize);
        let stretch = (x.get(b) - x.get(a)).norm() - springs.rest[s];
        elastic += 0.5 * springs.k[s] * stretch * stretch;
    }
    let gravitational: f64 = (0..x.len())
        .filter(|&p| !books.pinned[p])
        .map(|p| -books.masses[p] * books.gravity.dot(&(x.get(p) - books.x0.get(p))))
        .sum();
    kinetic(v, books) + elastic + gravitational
}

/// The spring indices of one sweep: `0..count`, or back through it.
fn sweep_order(count: usize, backward: bool) -> impl Iterator<Item = usize> {
    (0..count).map(move |k| if backward { count - 1 - k } else { k })
}
