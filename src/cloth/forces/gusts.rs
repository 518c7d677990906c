//! Gusty wind: a seeded random walk of the fluid velocity (docs/model.md section 3).
//!
//! Before every step whose index is a positive multiple of `every_steps`,
//! each component of `u` moves by `+step` or `-step` with equal odds,
//! independently, and is clamped to `[-max, +max]` for that component. The
//! report's listing clamps z to `+max` on both sides; telar clamps every
//! component symmetrically. Draws come from ChaCha8 seeded by the spec's
//! `seed`, so the walk repeats bit for bit.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::cloth::params::Gusts;

/// The walk's state.
#[derive(Debug, Clone)]
pub struct GustWalk {
    params: Gusts,
    rng: ChaCha8Rng,
}

impl GustWalk {
    /// A walk seeded by `seed`.
    pub fn new(params: Gusts, seed: u64) -> Self {
        Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// How far the generator has gone, in 32-bit words drawn.
    pub fn position(&self) -> u128 {
        self.rng.get_word_pos()
    }

    /// Go back to a [`Self::position`] of the same seed's stream.
    pub fn set_position(&mut self, words: u128) {
        self.rng.set_word_pos(words);
    }

    /// Advance `u` if step `step` is a move of the walk; true if it moved.
    pub fn before_step(&mut self, step: u64, u: &mut Vector3<f64>) -> bool {
        if step == 0 || !step.is_multiple_of(self.params.every_steps) {
            return false;
        }
        for c in 0..3 {
            let sign = if self.rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let max = self.params.max[c];
            u[c] = (u[c] + sign * self.params.step[c]).clamp(-max, max);
        }
        true
    }
}
