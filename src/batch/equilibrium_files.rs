//! The rest shape of a spec as files: `equilibrium.xyz` (one extended XYZ
//! frame, as a run's trajectory writes them) and `equilibrium.json` (the
//! energy breakdown and how the solver did). Shared by `telar equilibrium`
//! and `POST /api/v1/equilibrium`.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;

use crate::cloth::equilibrium::{EnergyBreakdown, EquilibriumOptions, solve_until};
use crate::cloth::{ClothSpec, Observer, Params, Simulation, SpecError};
use crate::io::atomic::write_atomic;
use crate::io::xyz::format_frame;

/// What `equilibrium.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct EquilibriumReport {
    /// The spec as parsed (defaults filled in).
    pub spec: ClothSpec,
    /// The largest net force on a free particle is within `tolerance`.
    pub converged: bool,
    /// Stopped early from outside (a server's time limit, its client gone,
    /// shutdown): the shape so far, not converged.
    pub cancelled: bool,
    /// Newton iterations.
    pub iterations: u32,
    /// Conjugate gradient iterations over all Newton iterations.
    pub cg_iterations: u64,
    /// Largest net force on a free particle, N.
    pub residual: f64,
    /// N.
    pub tolerance: f64,
    /// J.
    pub energy: EnergyBreakdown,
    /// Mean length of structural springs, m.
    pub mean_separation: f64,
    /// Largest `l / L0 - 1`.
    pub max_strain: f64,
    pub particles: usize,
    pub pinned: usize,
    /// s.
    pub wall_time: f64,
}

/// Solve a validated spec; the report and the shape as one XYZ frame.
pub fn equilibrium(
    spec: &ClothSpec,
    params: &Params,
    opts: &EquilibriumOptions,
) -> Result<(EquilibriumReport, String), SpecError> {
    equilibrium_until(spec, params, opts, &Arc::new(AtomicBool::new(false)))
}

/// [`equilibrium`] that stops early, with the shape so far, once `cancel`
/// is set.
pub fn equilibrium_until(
    spec: &ClothSpec,
    params: &Params,
    opts: &EquilibriumOptions,
    cancel: &Arc<AtomicBool>,
) -> Result<(EquilibriumReport, String), SpecError> {
    let started = Instant::now();
    let eq = solve_until(params, opts, cancel)?;
    let wall_time = started.elapsed().as_secs_f64();
    // The observables of the shape, as a run would record them.
    let mut sim = Simulation::new(params.clone(), 1);
    sim.state_mut().x.copy_from(&eq.x);
    let mut observer = Observer::new(sim.mesh());
    let o = observer.observe(&sim);
    let mut xyz = String::new();
    format_frame(
        &mut xyz,
        0,
        0.0,
        sim.state(),
        observer.strain_energy(),
        sim.pinned(),
    );
    let report = EquilibriumReport {
        spec: spec.clone(),
        converged: eq.converged,
        cancelled: eq.cancelled,
        iterations: eq.iterations,
        cg_iterations: eq.cg_iterations,
        residual: eq.residual,
        tolerance: eq.tolerance,
        energy: eq.energy,
        mean_separation: o.mean_separation,
        max_strain: o.max_strain,
        particles: sim.mesh().particles(),
        pinned: params.pins.len(),
        wall_time,
    };
    Ok((report, xyz))
}

/// Write `equilibrium.xyz` and `equilibrium.json` into `out` (created if
/// missing), each atomically.
pub fn write(out: &Path, report: &EquilibriumReport, xyz: &str) -> anyhow::Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let json = serde_json::to_vec_pretty(report).context("cannot encode equilibrium.json")?;
    for (name, bytes) in [
        ("equilibrium.xyz", xyz.as_bytes()),
        ("equilibrium.json", &json),
    ] {
        let path = out.join(name);
        write_atomic(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
