//! Whether a realtime session can keep up, said when it is created: the
//! steps a second it needs (its speed over its time step) against the
//! steps a second this server steps its cloth now, measured by stepping a
//! copy of it (built from the same spec, on the same number of threads)
//! for about 25 ms (25 ms more when that says it cannot keep up), the
//! best of its slices of 3 ms or more. The measure is of this machine under its load
//! of the moment, not a constant; a busy server measures less.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::cloth::{Params, Simulation};

/// How long the copy is stepped in all, after one step to warm it (at
/// least one step is timed, however long it takes).
pub const PROBE: Duration = Duration::from_millis(25);

/// The shortest slice whose rate counts: long enough to hold any work a
/// cloth does only every few steps, short enough for several in `PROBE`.
const SLICE: Duration = Duration::from_millis(3);

/// At most this many steps are timed (a tiny cloth steps in microseconds).
const PROBE_STEPS: u64 = 20_000;

/// What the estimate found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RealtimeEstimate {
    /// Steps a second of wall time the session needs: speed / dt.
    pub needed_steps_per_second: f64,
    /// Steps a second its copy took when measured.
    pub measured_steps_per_second: f64,
    /// measured / needed: 1 or more keeps up, with that margin; always
    /// finite (at most `f64::MAX`, for a speed so small it needs no steps).
    pub factor: f64,
    /// Whether `factor` is at least 1.
    pub keeps_up: bool,
    /// The threads it steps on.
    pub threads: usize,
    /// Particle-steps a second the session needs (particles x steps).
    pub needed_particle_steps_per_second: f64,
}

impl RealtimeEstimate {
    /// The warning for a session that cannot keep up, if it cannot.
    pub fn warning(&self) -> Option<String> {
        (!self.keeps_up).then(|| {
            format!(
                "this session needs {:.3e} steps a second (speed / dt) and this server stepped \
                 its cloth at {:.3e} a second on {} thread(s) when it was created: it will run \
                 at about {:.2} of the speed asked; lower speed, raise dt, use fewer particles \
                 or more threads",
                self.needed_steps_per_second,
                self.measured_steps_per_second,
                self.threads,
                self.factor
            )
        })
    }
}

/// Measure a copy of the cloth `params` describes, stepped on `threads`,
/// against `speed` simulated seconds a wall second. None when the copy
/// cannot step (it diverges at once: the session itself will say so).
pub fn estimate(params: &Params, threads: usize, speed: f64) -> Option<RealtimeEstimate> {
    let needed = speed / params.dt;
    let mut copy = Simulation::new(params.clone(), threads);
    copy.advance(1).ok()?;
    let mut measured = probe(&mut copy)?;
    // One more look before saying it cannot keep up: a moment of other
    // work elsewhere slows one probe, a cloth too heavy slows both.
    if measured < needed {
        measured = measured.max(probe(&mut copy)?);
    }
    // A speed near zero needs almost no steps: the ratio can overflow (or
    // `needed` underflow to 0), and JSON has no infinity; the largest
    // finite number says the same.
    let factor = (measured / needed).min(f64::MAX);
    Some(RealtimeEstimate {
        needed_steps_per_second: needed,
        measured_steps_per_second: measured,
        factor,
        keeps_up: factor >= 1.0,
        threads,
        needed_particle_steps_per_second: needed * params.particles() as f64,
    })
}

/// Steps a second of `copy`: slices that double until one takes `SLICE`,
/// then slices of that size until `PROBE` is spent; the best of those
/// slices (another process only ever slows a slice), or, if none was that
/// long, the rate of all the steps together. None if it cannot step.
fn probe(copy: &mut Simulation) -> Option<f64> {
    let start = Instant::now();
    let (mut n, mut steps, mut best) = (1u64, 0u64, 0.0f64);
    loop {
        let t = Instant::now();
        copy.advance(n).ok()?;
        let wall = t.elapsed();
        steps += n;
        if wall >= SLICE {
            best = best.max(n as f64 / wall.as_secs_f64());
        } else {
            n = n.saturating_mul(2);
        }
        if start.elapsed() >= PROBE || steps >= PROBE_STEPS {
            break;
        }
        n = n.min(PROBE_STEPS - steps);
    }
    Some(if best > 0.0 {
        best
    } else {
        steps as f64 / start.elapsed().as_secs_f64().max(1e-9)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Params {
        let mut s = crate::cloth::spec::ClothSpec::example();
        s.grid.nx = 4;
        s.grid.ny = 4;
        Params::from_spec(&s).expect("a valid 4 x 4 cloth")
    }

    #[test]
    fn the_factor_is_finite_for_the_smallest_speed() {
        // 5e-324 is the smallest positive f64: measured / needed overflows.
        let e = estimate(&small(), 1, 5e-324).expect("a 4 x 4 cloth steps");
        assert!(e.factor.is_finite(), "factor {}", e.factor);
        assert!(e.keeps_up);
        let json = serde_json::to_value(&e).expect("an estimate serializes");
        assert!(json["factor"].is_number(), "{json}");
    }

    #[test]
    fn a_speed_beyond_the_machine_does_not_keep_up() {
        // 1e12 simulated seconds a wall second: over 1e12 steps a second.
        let e = estimate(&small(), 1, 1e12).expect("a 4 x 4 cloth steps");
        assert!(e.factor < 1.0 && !e.keeps_up, "{e:?}");
        assert!(e.warning().is_some());
    }
}
