//! Struct-of-arrays particle fields.
//!
//! A [`Field3`] stores one 3-vector per particle, blocked by grid row: row
//! `j` is one contiguous run `[x(0..nx), y(0..nx), z(0..nx)]`. Inside a row
//! each component is contiguous, so the row kernels vectorise; across rows a
//! worker gets a single chunk per field, so rows parallelise without
//! sharing. Component-wise updates (`x += v dt`) run over the flat data.

use nalgebra::Vector3;

/// One 3-vector per particle of an `nx x ny` grid, blocked by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Field3 {
    nx: usize,
    ny: usize,
    data: Vec<f64>,
}

impl Field3 {
    /// All zero.
    pub fn zeros(nx: usize, ny: usize) -> Self {
        Self {
            nx,
            ny,
            data: vec![0.0; 3 * nx * ny],
        }
    }

    /// Particles along i.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Particles along j.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Position in `data` of component `c` of particle `p`.
    #[inline]
    pub fn index(&self, p: usize, c: usize) -> usize {
        let (j, i) = (p / self.nx, p % self.nx);
        (3 * j + c) * self.nx + i
    }

    /// The vector of particle `p`.
    #[inline]
    pub fn get(&self, p: usize) -> Vector3<f64> {
        let base = self.index(p, 0);
        Vector3::new(
            self.data[base],
            self.data[base + self.nx],
            self.data[base + 2 * self.nx],
        )
    }

    /// Set the vector of particle `p`.
    #[inline]
    pub fn set(&mut self, p: usize, v: Vector3<f64>) {
        let base = self.index(p, 0);
        self.data[base] = v.x;
        self.data[base + self.nx] = v.y;
        self.data[base + 2 * self.nx] = v.z;
    }

    /// Components x, y, z of row `j`.
    #[inline]
    pub fn row(&self, j: usize) -> [&[f64]; 3] {
        split_row(&self.data[3 * j * self.nx..3 * (j + 1) * self.nx], self.nx)
    }

    /// All values, row-blocked (component-wise updates only).
    pub fn flat(&self) -> &[f64] {
        &self.data
    }

    /// All values, row-blocked (component-wise updates only).
    pub fn flat_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Length of one row block (`3 nx`).
    pub fn row_len(&self) -> usize {
        3 * self.nx
    }

    /// Set every value to zero.
    pub fn fill_zero(&mut self) {
        self.data.fill(0.0);
    }

    /// Copy all values from another field of the same shape.
    pub fn copy_from(&mut self, other: &Field3) {
        self.data.copy_from_slice(&other.data);
    }

    /// Iterate over particles' vectors in flat index order.
    pub fn iter(&self) -> impl Iterator<Item = Vector3<f64>> + '_ {
        (0..self.len()).map(move |p| self.get(p))
    }
}

/// Split one row block into its x, y and z slices.
#[inline]
pub fn split_row(block: &[f64], nx: usize) -> [&[f64]; 3] {
    let (x, rest) = block.split_at(nx);
    let (y, z) = rest.split_at(nx);
    [x, y, z]
}

/// Split one mutable row block into its x, y and z slices.
#[inline]
pub fn split_row_mut(block: &mut [f64], nx: usize) -> [&mut [f64]; 3] {
    let (x, rest) = block.split_at_mut(nx);
    let (y, z) = rest.split_at_mut(nx);
    [x, y, z]
}

/// Positions and velocities: the dynamical state of the cloth.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Positions, m.
    pub x: Field3,
    /// Velocities, m/s.
    pub v: Field3,
}

impl State {
    /// A 64-bit hash of every position and velocity, bit for bit: FNV-1a
    /// taken a whole f64 at a time (xor the bits, multiply by the FNV
    /// prime), eight times faster than byte by byte. Each round is a
    /// bijection of the running hash, so states that differ in one value
    /// always hash apart, and states that differ in more collide with a
    /// chance of about 2^-64 (replays and forks are checked by it).
    pub fn hash(&self) -> u64 {
        const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        self.x
            .flat()
            .iter()
            .chain(self.v.flat())
            .fold(OFFSET, |h, v| (h ^ v.to_bits()).wrapping_mul(PRIME))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_sees_one_bit() {
        let mut s = State {
            x: Field3::zeros(3, 2),
            v: Field3::zeros(3, 2),
        };
        let h0 = s.hash();
        assert_eq!(h0, s.hash(), "the same state, the same hash");
        let v = s.v.get(4);
        s.v.set(4, Vector3::new(f64::from_bits(v.x.to_bits() ^ 1), v.y, v.z));
        assert_ne!(h0, s.hash(), "one bit of one velocity");
    }

    #[test]
    fn get_and_set_round_trip_through_the_row_blocked_layout() {
        let mut f = Field3::zeros(3, 2);
        for p in 0..6 {
            f.set(p, Vector3::new(p as f64, 10.0 + p as f64, 20.0 + p as f64));
        }
        for p in 0..6 {
            assert_eq!(
                f.get(p),
                Vector3::new(p as f64, 10.0 + p as f64, 20.0 + p as f64)
            );
        }
        assert_eq!(f.row(1)[0], &[3.0, 4.0, 5.0]);
        assert_eq!(f.row(1)[2], &[23.0, 24.0, 25.0]);
    }
}
