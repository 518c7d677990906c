//! A session checkpoint's size, write time and restore time.
//!
//! `cargo bench --bench checkpoint`. For a 64 x 64 and a 256 x 256 cloth
//! (two corners pinned, viscous wind with gusts, a drag handle), stepped by
//! Beeman and by BDF2 for 20 steps, then checkpointed as a session's worker
//! does it (`session::checkpoints::Checkpointer::write`: the snapshot, the
//! file's header and CRC-32, a write to a temporary file, fsync, rename)
//! into a temporary directory, and restored from the file (read, checksum,
//! `Simulation::restore`). Printed: the file's size, and the best of 7
//! writes and of 7 restores. A measurement, not a test: the figures depend
//! on the disk.

use std::time::{Duration, Instant};

use telar::cloth::spec::{ClothSpec, GustSpec, Method, Orientation, PinPreset};
use telar::cloth::{Params, Simulation};
use telar::session::checkpoints::{self, CheckpointPolicy, Checkpointer};

fn spec(n: u32, method: Method) -> ClothSpec {
    let mut s = ClothSpec::example();
    (s.grid.nx, s.grid.ny) = (n, n);
    s.grid.spacing = 0.02;
    s.grid.orientation = Orientation::Vertical;
    s.springs.stiffness = 2000.0;
    s.damping = 0.5;
    s.pins.preset = PinPreset::TopCorners;
    s.wind.velocity = [0.0, 0.0, 1.0];
    s.wind.viscosity = 0.01;
    s.wind.gusts = Some(GustSpec {
        every_steps: 5,
        step: [0.1, 0.1, 0.1],
        max: [2.0, 1.0, 2.0],
    });
    s.integrator.method = method;
    s.integrator.dt = 1e-3;
    s
}

fn best(runs: usize, mut f: impl FnMut()) -> Duration {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .min()
        .unwrap_or_default()
}

fn main() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    println!("grid       method  file size   write (best of 7)  restore (best of 7)");
    for n in [64u32, 256] {
        for method in [Method::Beeman, Method::Bdf2] {
            let spec = spec(n, method);
            let params = Params::from_spec(&spec).expect("a valid spec");
            let mut sim = Simulation::new(params.clone(), 1);
            let p = (n as usize / 2) * n as usize + n as usize / 2;
            sim.drag(
                p,
                sim.state().x.get(p) + nalgebra::Vector3::new(0.0, 0.0, 0.1),
            );
            sim.advance(20).expect("stable");
            let folder = dir.path().join(format!("{n}-{}", method.name()));
            let policy = CheckpointPolicy {
                kept: 2,
                ..CheckpointPolicy::default()
            };
            let mut writer = Checkpointer::new(&folder, policy, &spec, 0);
            let mut size = 0;
            let write = best(7, || {
                size = writer.write(&sim, 1, 0, true).expect("written").1;
            });
            let last = checkpoints::list(&folder).pop().expect("a checkpoint");
            let restore = best(7, || {
                let (_, body) = checkpoints::load(&last.path, &spec).expect("loads");
                let back = Simulation::restore(params.clone(), 1, &body).expect("restores");
                assert_eq!(back.state().hash(), sim.state().hash());
            });
            println!(
                "{:<10} {:<7} {:>7.2} MB  {:>12.2} ms  {:>16.2} ms",
                format!("{n} x {n}"),
                method.name(),
                size as f64 / 1e6,
                write.as_secs_f64() * 1e3,
                restore.as_secs_f64() * 1e3
            );
        }
    }
}
