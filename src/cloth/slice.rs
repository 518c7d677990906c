//! Stepping in bounded slices: however many steps a caller asks for (a
//! realtime frame of `speed / fps / dt` steps, a record interval of up to
//! 1e10), it can take them a slice at a time and look at its stop flag and
//! its commands in between. A slice aims at [`SLICE_TARGET`] of wall time;
//! its length in steps adapts to how long the last one took, so a slice of
//! a large or implicit cloth is short and one of a small cloth long enough
//! that the look in between costs nothing.
//!
//! Slicing changes only where a caller may stop: `advance(a)` then
//! `advance(b)` is `advance(a + b)` to the bit, since `advance(n)` is `n`
//! calls of `step` (`tests/physics/determinism.rs`).

use std::time::{Duration, Instant};

use super::sim::{SimError, Simulation};

/// Wall time a slice aims at.
pub const SLICE_TARGET: Duration = Duration::from_millis(2);

/// The length of the next slice, adapted to the last one's wall time.
#[derive(Debug, Clone)]
pub struct Slicer {
    steps: u64,
    target: Duration,
}

impl Default for Slicer {
    fn default() -> Self {
        Self::new(SLICE_TARGET)
    }
}

impl Slicer {
    /// Slices of about `target` each, starting at one step.
    pub fn new(target: Duration) -> Self {
        Self { steps: 1, target }
    }

    /// Steps the next slice will take when at least that many are left.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Take one slice of at most `left` steps; the steps taken.
    pub fn advance(&mut self, sim: &mut Simulation, left: u64) -> Result<u64, SimError> {
        let n = self.steps.min(left);
        if n == 0 {
            return Ok(0);
        }
        let started = Instant::now();
        let result = sim.advance(n);
        self.took(n, started.elapsed());
        result.map(|()| n)
    }

    /// Adapt to a slice of `n` steps that took `wall`: aim the next one at
    /// the target, growing at most fourfold at a time (a quick slice may be
    /// luck) and shrinking at once.
    fn took(&mut self, n: u64, wall: Duration) {
        if n < self.steps {
            // A short last slice says little about a full one.
            return;
        }
        let wall = wall.as_secs_f64().max(1e-7);
        let ideal = n as f64 * self.target.as_secs_f64() / wall;
        let next = ideal.min(4.0 * n as f64).max(1.0);
        self.steps = next as u64;
    }
}

/// Take `steps` steps in slices, asking `keep_going` between them; the
/// steps taken (fewer than `steps` when `keep_going` said no).
pub fn advance_while(
    sim: &mut Simulation,
    steps: u64,
    slicer: &mut Slicer,
    mut keep_going: impl FnMut() -> bool,
) -> Result<u64, SimError> {
    let mut done = 0;
    while done < steps {
        if !keep_going() {
            break;
        }
        done += slicer.advance(sim, steps - done)?;
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_grow_toward_the_target_and_shrink_at_once() {
        let mut s = Slicer::new(Duration::from_millis(2));
        s.took(1, Duration::from_micros(1));
        assert_eq!(s.steps(), 4, "at most fourfold");
        s.took(4, Duration::from_micros(4));
        assert_eq!(s.steps(), 16);
        s.took(16, Duration::from_millis(8));
        assert_eq!(s.steps(), 4, "a slow slice shrinks the next at once");
        s.took(1, Duration::from_secs(1));
        assert_eq!(s.steps(), 4, "a short last slice does not count");
        s.took(4, Duration::from_secs(10));
        assert_eq!(s.steps(), 1, "never below one step");
    }
}
