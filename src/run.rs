//! A batch run: step a spec to its end, writing `trajectory.xyz`,
//! `series.csv` and `summary.json` into an output folder.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;

use crate::cloth::params::stable_dt;
use crate::cloth::{ClothSpec, Observables, Observer, Params, RestDetector, SimError, Simulation};
use crate::io::atomic::write_atomic;
use crate::io::csv::CsvWriter;
use crate::io::xyz::XyzWriter;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Ran its whole duration.
    Finished,
    /// Stopped early because the cloth came to rest (`run.stop_at_rest`).
    AtRest,
    /// A value became non-finite or a spring ran away.
    Diverged,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The spec as parsed (defaults filled in).
    pub spec: ClothSpec,
    pub status: RunStatus,
    pub steps: u64,
    /// s.
    pub simulated_time: f64,
    /// s.
    pub wall_time: f64,
    pub particles: usize,
    pub pinned: usize,
    pub springs: usize,
    pub frames: u64,
    pub threads: usize,
    /// Explicit stability bound of the chosen integrator, s.
    pub dt_max: f64,
    /// Time at which the cloth came to rest, s, if it did.
    pub time_to_rest: Option<f64>,
    pub final_observables: Observables,
    /// The divergence, if the run diverged.
    pub error: Option<String>,
    /// Particle-steps per second of wall time, including output.
    pub particle_steps_per_second: f64,
}

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// Worker threads for stepping.
    pub threads: usize,
    /// Show a progress bar on stderr (hidden anyway when not a terminal).
    pub progress: bool,
}

/// Run a validated spec to its end and write its files.
pub fn run(spec: &ClothSpec, params: Params, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create output folder {}", opts.out.display()))?;
    let path = |name: &str| -> PathBuf { opts.out.join(name) };
    let dt_max = stable_dt(
        params.method,
        params.nx,
        params.ny,
        params.topology,
        params.stiffness,
        params.damper,
        params.damping + params.viscosity,
        params.mass,
    )
    .dt_max;
    let mut sim = Simulation::new(params, opts.threads);
    let p = sim.params().clone();
    let mut observer = Observer::new(sim.mesh());
    let mut rest = RestDetector::new(p.rest, p.particles());
    let mut xyz = XyzWriter::create(&path("trajectory.xyz"))
        .with_context(|| ctx(&opts.out, "trajectory.xyz"))?;
    let mut csv = CsvWriter::create(&path("series.csv"), &Observables::columns())
        .with_context(|| ctx(&opts.out, "series.csv"))?;
    let bar = progress_bar(opts.progress, p.steps);
    let started = Instant::now();
    let mut status = RunStatus::Finished;
    let mut error = None;
    let mut last = record(&mut observer, &sim, &mut xyz, &mut csv, &opts.out)?;
    rest.push(&last);
    while sim.step_index() < p.steps {
        let n = p.record_every.min(p.steps - sim.step_index());
        let stepped = sim.advance(n);
        if let Err(e) = stepped {
            error = Some(e);
            break;
        }
        last = record(&mut observer, &sim, &mut xyz, &mut csv, &opts.out)?;
        bar.set_position(sim.step_index());
        if let Err(e) = sim.check_stretch(&last) {
            error = Some(e);
            break;
        }
        if rest.push(&last) && p.stop_at_rest {
            status = RunStatus::AtRest;
            break;
        }
    }
    bar.finish_and_clear();
    let wall_time = started.elapsed().as_secs_f64();
    if let Some(SimError::Diverged { .. }) = &error {
        status = RunStatus::Diverged;
        last = observer.observe(&sim);
    }
    let frames = xyz.frames();
    xyz.finish()
        .with_context(|| ctx(&opts.out, "trajectory.xyz"))?;
    csv.finish().with_context(|| ctx(&opts.out, "series.csv"))?;
    let summary = RunSummary {
        spec: spec.clone(),
        status,
        steps: sim.step_index(),
        simulated_time: sim.time(),
        wall_time,
        particles: sim.mesh().particles(),
        pinned: sim.params().pins.len(),
        springs: sim.mesh().springs.len(),
        frames,
        threads: sim.threads(),
        dt_max,
        time_to_rest: rest.rest_time(),
        final_observables: last,
        error: error.map(|e| e.to_string()),
        particle_steps_per_second: sim.step_index() as f64 * sim.mesh().particles() as f64
            / wall_time.max(1e-9),
    };
    let json = serde_json::to_vec_pretty(&summary).context("cannot encode summary.json")?;
    write_atomic(&path("summary.json"), &json).with_context(|| ctx(&opts.out, "summary.json"))?;
    Ok(summary)
}

fn ctx(out: &Path, name: &str) -> String {
    format!("cannot write {}", out.join(name).display())
}

fn record(
    observer: &mut Observer,
    sim: &Simulation,
    xyz: &mut XyzWriter,
    csv: &mut CsvWriter,
    out: &Path,
) -> anyhow::Result<Observables> {
    let o = observer.observe(sim);
    xyz.write_frame(
        o.step,
        o.time,
        sim.state(),
        observer.strain_energy(),
        sim.pinned(),
    )
    .with_context(|| ctx(out, "trajectory.xyz"))?;
    csv.write_row(&o.values())
        .with_context(|| ctx(out, "series.csv"))?;
    Ok(o)
}

fn progress_bar(show: bool, steps: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
