//! The standard throughput workload (`shared/bench/README.md`) and the
//! reference C program that measures the same workload in the same run.
//!
//! Workload: N x N particles, spacing 0.1 m, mass 1 kg, K = 10 000 N/m for
//! every spring, 12 neighbours, linear damping 0.99, gravity 9.8, row 0
//! pinned, dt = 1e-5 s, flat and at rest, no wind, f64.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, bail};
use serde::Deserialize;

use crate::cloth::spec::{
    ClothSpec, GridSpec, IntegratorSpec, Method, Orientation, PinPreset, PinSpec, RunSpec,
    SpringSpec, WindSpec,
};
use crate::cloth::{Params, Simulation};

/// The standard workload at size `n` with `method`.
pub fn workload(n: u32, method: Method) -> ClothSpec {
    ClothSpec {
        version: 1,
        grid: GridSpec {
            nx: n,
            ny: n,
            spacing: 0.1,
            orientation: Orientation::Horizontal,
        },
        particle_mass: 1.0,
        springs: SpringSpec {
            topology: 12,
            stiffness: 10_000.0,
            structural: None,
            shear: None,
            bend: None,
            damper: 0.0,
        },
        gravity: [0.0, -9.8, 0.0],
        damping: 0.99,
        wind: WindSpec::default(),
        mesh: None,
        pins: PinSpec {
            preset: PinPreset::TopEdge,
            ..PinSpec::default()
        },
        integrator: IntegratorSpec {
            method,
            dt: 1e-5,
            ..IntegratorSpec::default()
        },
        run: RunSpec::default(),
        seed: 0,
        obstacles: Vec::new(),
        self_collision: None,
        strain_limit: None,
        tearing: None,
    }
}

/// The correctness check the reference prints: spring lengths over rest
/// length (mean and max, each spring once), kinetic energy, lowest y.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Check {
    pub mean_len_ratio: f64,
    pub max_len_ratio: f64,
    pub kinetic_energy: f64,
    pub min_y: f64,
}

/// The same check on a simulation.
pub fn check(sim: &Simulation) -> Check {
    let (x, v, sp) = (&sim.state().x, &sim.state().v, &sim.mesh().springs);
    let (mut sum, mut max) = (0.0, 0.0f64);
    for s in 0..sp.len() {
        let q = (x.get(sp.b[s] as usize) - x.get(sp.a[s] as usize)).norm() / sp.rest[s];
        sum += q;
        max = max.max(q);
    }
    let kinetic_energy = v.iter().map(|v| 0.5 * v.norm_squared()).sum();
    let min_y = x.iter().map(|x| x.y).fold(f64::INFINITY, f64::min);
    Check {
        mean_len_ratio: sum / sp.len() as f64,
        max_len_ratio: max,
        kinetic_energy,
        min_y,
    }
}

/// One timed measurement of telar (of the size, method, threads and
/// steps its caller asked for).
#[derive(Debug, Clone)]
pub struct Measurement {
    /// Threads the simulation really stepped on (small grids use fewer).
    pub threads_used: usize,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub check: Check,
}

/// Time `steps` steps of the workload (after two untimed warm-up steps).
pub fn measure(n: u32, method: Method, threads: usize, steps: u64) -> anyhow::Result<Measurement> {
    let params = Params::from_spec(&workload(n, method)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut sim = Simulation::new(params.clone(), threads);
    sim.advance(2)?;
    let mut sim = Simulation::new(params, threads);
    let t0 = Instant::now();
    sim.advance(steps)?;
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(Measurement {
        threads_used: sim.threads(),
        wall_s,
        particle_steps_per_s: (n as f64).powi(2) * steps as f64 / wall_s,
        check: check(&sim),
    })
}

/// What the reference program printed.
#[derive(Debug, Clone, Deserialize)]
pub struct Reference {
    pub particle_steps_per_s: f64,
    pub wall_s: f64,
    #[serde(flatten)]
    pub check: Check,
}

/// Where the reference program's sources are: `$TELAR_CEILING_DIR`, or
/// `shared/bench/ceiling` beside or inside the working directory.
pub fn find_ceiling_sources(explicit: Option<&Path>) -> Option<PathBuf> {
    let mut candidates: Vec<PathBuf> = explicit.map(Path::to_path_buf).into_iter().collect();
    if let Ok(dir) = std::env::var("TELAR_CEILING_DIR") {
        candidates.push(dir.into());
    }
    candidates.push("../shared/bench/ceiling".into());
    candidates.push("shared/bench/ceiling".into());
    candidates
        .into_iter()
        .find(|d| d.join("build.sh").is_file())
}

/// Build the reference with its own `build.sh` into `build_dir` (once).
pub fn build_ceiling(sources: &Path, build_dir: &Path) -> anyhow::Result<PathBuf> {
    let exe = build_dir.join("ceiling_native_f64");
    if !exe.is_file() {
        let status = Command::new("bash")
            .arg(sources.join("build.sh"))
            .arg(build_dir)
            .status()
            .context("cannot run the reference's build.sh")?;
        if !status.success() || !exe.is_file() {
            bail!("the reference's build.sh failed ({status})");
        }
    }
    Ok(exe)
}

/// Run the reference on the workload.
pub fn run_ceiling(exe: &Path, n: u32, steps: u64, threads: usize) -> anyhow::Result<Reference> {
    let out = Command::new(exe)
        .args([
            n.to_string(),
            steps.to_string(),
            threads.to_string(),
            "12".into(),
        ])
        .output()
        .with_context(|| format!("cannot run {}", exe.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("RESULT "))
        .with_context(|| format!("{} printed no RESULT line", exe.display()))?;
    serde_json::from_str(line).context("cannot read the reference's RESULT line")
}

/// Steps so that one measurement does about `work` particle-steps.
pub fn steps_for(n: u32, work: f64) -> u64 {
    ((work / (n as f64).powi(2)).round() as u64).max(10)
}
