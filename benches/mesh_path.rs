//! The mesh path against the grid path on the same cloth.
//!
//! `cargo bench --bench mesh_path`. The bench workload of `telar bench`
//! (a horizontal 256 x 256 cloth, topology 12, K = 10 000 N/m, its top
//! edge pinned, Beeman at dt = 1e-5 s) stepped by the grid's stencil
//! kernel, and the same cloth given as a mesh (its particles as vertices,
//! its triangles, its springs pair by pair) stepped by the per-vertex
//! pass. Printed: particle-steps per second of each, the best of 12 runs
//! of 200 steps taken in turn with the other path's, on all cores, and
//! their ratio. A measurement, not a test.

use std::time::Instant;

use telar::cli::bench_workload::workload;
use telar::cloth::spec::{ClothSpec, Method};
use telar::cloth::{Params, Simulation};

fn as_mesh(grid: &ClothSpec) -> ClothSpec {
    telar::cloth::mesh::grid_as_mesh(grid).expect("a valid grid")
}

/// A simulation of `spec` on `threads` threads, past its first steps.
fn started(spec: &ClothSpec, threads: usize) -> Simulation {
    let mut sim = Simulation::new(Params::from_spec(spec).expect("valid"), threads);
    sim.advance(10).expect("stable");
    sim
}

/// Particle-steps per second of `steps` more steps of `sim`.
fn rate(sim: &mut Simulation, steps: u64) -> f64 {
    let n = sim.mesh().particles() as f64;
    let t = Instant::now();
    sim.advance(steps).expect("stable");
    n * steps as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let grid = workload(256, Method::Beeman);
    let mesh = as_mesh(&grid);
    let (mut a, mut b) = (started(&grid, threads), started(&mesh, threads));
    // Rounds of one run each, in turn, so that both paths meet the same
    // spells of interference; the best of each (interference only slows).
    let (mut g, mut m) = (0.0f64, 0.0f64);
    for _ in 0..ROUNDS {
        g = g.max(rate(&mut a, 200));
        m = m.max(rate(&mut b, 200));
    }
    println!("256 x 256, Beeman, {threads} threads, best of {ROUNDS} x 200 steps, in turn:");
    println!("  grid path (stencil): {g:.3e} particle-steps/s");
    println!("  mesh path (gather):  {m:.3e} particle-steps/s");
    println!("  mesh / grid = {:.2}", m / g);
}

/// Runs of each path.
const ROUNDS: usize = 12;
