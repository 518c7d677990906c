//! The mesh path against the grid path on the same cloth.
//!
//! `cargo bench --bench mesh_path`. The bench workload of `telar bench`
//! (a horizontal 256 x 256 cloth, topology 12, K = 10 000 N/m, its top
//! edge pinned, Beeman at dt = 1e-5 s) stepped by the grid's stencil
//! kernel, and the same cloth given as a mesh (its particles as vertices,
//! its triangles, its springs pair by pair) stepped by the per-vertex
//! gather. Printed: particle-steps per second of each, best of 5 runs of
//! 200 steps, on all cores, and their ratio. A measurement, not a test.

use std::time::Instant;

use telar::cli::bench_workload::workload;
use telar::cloth::spec::{ClothSpec, Method};
use telar::cloth::{Params, Simulation};

fn as_mesh(grid: &ClothSpec) -> ClothSpec {
    telar::cloth::mesh::grid_as_mesh(grid).expect("a valid grid")
}

/// Best particle-steps per second of 5 runs of `steps` steps.
fn rate(spec: &ClothSpec, threads: usize, steps: u64) -> f64 {
    let mut sim = Simulation::new(Params::from_spec(spec).expect("valid"), threads);
    let n = sim.mesh().particles() as f64;
    sim.advance(10).expect("stable");
    (0..5)
        .map(|_| {
            let t = Instant::now();
            sim.advance(steps).expect("stable");
            n * steps as f64 / t.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

fn main() {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let grid = workload(256, Method::Beeman);
    let mesh = as_mesh(&grid);
    let (g, m) = (rate(&grid, threads, 200), rate(&mesh, threads, 200));
    println!("256 x 256, Beeman, {threads} threads, best of 5 x 200 steps:");
    println!("  grid path (stencil): {g:.3e} particle-steps/s");
    println!("  mesh path (gather):  {m:.3e} particle-steps/s");
    println!("  mesh / grid = {:.2}", m / g);
}
