//! How work is split among threads.
//!
//! Every parallel pass is either per grid row (each row's result depends
//! only on the inputs, never on other rows' outputs) or component-wise over
//! the flat field data, so the answer does not depend on the split; sums
//! are formed per row and then added in row order. `Split` only says how
//! coarse the tasks are: a single task (run inline, no thread wake-up) for
//! small grids, several per thread for large ones.

/// Grids with fewer particles than this step on one task: below it, waking
/// a second thread costs more than it saves.
pub const PARALLEL_MIN_PARTICLES: usize = 4096;

/// Vertices per span of a triangle mesh's per-vertex passes (a mesh is
/// one row of particles): fixed, so that a sum formed per span and then
/// over the spans in order is the same on any number of threads.
pub const MESH_SPAN: usize = 4096;

/// A one-row field's x, y and z parts (`n` each, in `flat`) cut into
/// spans of [`MESH_SPAN`]: span `k` is particles `k MESH_SPAN ..`.
pub fn spans_mut(flat: &mut [f64], n: usize) -> Vec<[&mut [f64]; 3]> {
    let (x, rest) = flat[..3 * n].split_at_mut(n);
    let (y, z) = rest.split_at_mut(n);
    x.chunks_mut(MESH_SPAN)
        .zip(y.chunks_mut(MESH_SPAN))
        .zip(z.chunks_mut(MESH_SPAN))
        .map(|((x, y), z)| [x, y, z])
        .collect()
}

/// Task granularity of the parallel passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Split {
    /// Minimum rows per task for per-row passes.
    pub rows: usize,
    /// Elements per chunk for component-wise passes.
    pub elems: usize,
}

impl Split {
    /// Whether the work splits at all on a cloth of `particles`.
    pub fn parallel(&self, particles: usize) -> bool {
        self.elems < 3 * particles
    }
}

impl Split {
    /// Split an `nx x ny` grid for `threads` threads.
    pub fn new(nx: usize, ny: usize, threads: usize) -> Self {
        let particles = nx * ny;
        if threads <= 1 || particles < PARALLEL_MIN_PARTICLES {
            return Split {
                rows: ny.max(1),
                elems: (3 * particles).max(1),
            };
        }
        let tasks = 4 * threads;
        if ny == 1 {
            // One row (a triangle mesh): row passes are one task, the
            // component-wise ones and the mesh's gather split.
            return Split {
                rows: 1,
                elems: (3 * nx).div_ceil(tasks).max(1),
            };
        }
        let rows = ny.div_ceil(tasks).max(1);
        Split {
            rows,
            elems: rows * 3 * nx,
        }
    }
}
