//! A batch run: step a spec to its end, writing `trajectory.xyz`,
//! `series.csv` and `summary.json` into an output folder. [`Recorder`] is
//! the writing half, shared with recorded server sessions.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::cloth::{ClothSpec, Observables, Observer, Params, RestDetector, SimError, Simulation};
use crate::io::atomic::write_atomic;
use crate::io::csv::CsvWriter;
use crate::io::glb::glb_bytes;
use crate::io::mesh_cache::{CacheFormat, MeshCache};
use crate::io::obj_out::obj_text;
use crate::io::usda::usda_text;
use crate::io::xyz::XyzWriter;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Ran its whole duration.
    Finished,
    /// Stopped early because the cloth came to rest (`run.stop_at_rest`).
    AtRest,
    /// A value became non-finite or a spring ran away.
    Diverged,
    /// Stopped from outside (a deleted session, a server shutting down).
    Interrupted,
}

/// The names of the whole files in a run's folder, sorted (a temporary
/// file of an atomic write in progress is not one); none if it has no
/// folder.
pub fn files_in(dir: &Path) -> Vec<String> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort();
    names
}

/// What `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The spec as parsed (defaults filled in).
    pub spec: ClothSpec,
    pub status: RunStatus,
    /// Steps taken (the last step, for an interrupted run).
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
    /// Mesh caches to write when the run ends.
    pub caches: Vec<CacheFormat>,
}

/// The three files of a recorded run, written as the run goes.
#[derive(Debug)]
pub struct Recorder {
    out: PathBuf,
    observer: Observer,
    rest: RestDetector,
    xyz: XyzWriter,
    csv: CsvWriter,
    started: Instant,
    last: Option<Observables>,
    /// Frames kept for mesh caches, and the formats to write.
    cache: Option<(MeshCache, Vec<CacheFormat>)>,
}

impl Recorder {
    /// Create the folder and the files for `sim`.
    pub fn create(out: &Path, sim: &Simulation) -> anyhow::Result<Self> {
        fs::create_dir_all(out)
            .with_context(|| format!("cannot create output folder {}", out.display()))?;
        let p = sim.params();
        Ok(Self {
            out: out.to_path_buf(),
            observer: Observer::new(sim.mesh()),
            rest: RestDetector::new(p.rest, p.particles()),
            xyz: XyzWriter::create(&out.join("trajectory.xyz"))
                .with_context(|| ctx(out, "trajectory.xyz"))?,
            csv: CsvWriter::create(&out.join("series.csv"), &Observables::columns())
                .with_context(|| ctx(out, "series.csv"))?,
            started: Instant::now(),
            last: None,
            cache: None,
        })
    }

    /// Also keep every frame for these mesh caches, written by
    /// [`Self::finish`] (none: nothing kept).
    pub fn with_caches(mut self, sim: &Simulation, formats: &[CacheFormat]) -> Self {
        if !formats.is_empty() {
            let p = sim.params();
            let interval = p.dt * p.record_every as f64;
            self.cache = Some((MeshCache::new(sim, interval), formats.to_vec()));
        }
        self
    }

    /// Record the current state: one XYZ frame, one CSV row. Returns the
    /// observables and whether the cloth is at rest.
    pub fn record(&mut self, sim: &Simulation) -> anyhow::Result<(Observables, bool)> {
        let o = self.observer.observe(sim);
        self.xyz
            .write_frame(
                o.step,
                o.time,
                sim.state(),
                self.observer.strain_energy(),
                sim.pinned(),
            )
            .with_context(|| ctx(&self.out, "trajectory.xyz"))?;
        self.csv
            .write_row(&o.values())
            .with_context(|| ctx(&self.out, "series.csv"))?;
        self.last = Some(o);
        if let Some((cache, _)) = &mut self.cache {
            cache.push(sim);
        }
        Ok((o, self.rest.push(&o)))
    }

    /// Per-particle elastic energy of the last record.
    pub fn strain_energy(&self) -> &[f64] {
        self.observer.strain_energy()
    }

    /// Close the files and write `summary.json` (atomically).
    pub fn finish(
        mut self,
        spec: &ClothSpec,
        sim: &Simulation,
        status: RunStatus,
        error: Option<String>,
    ) -> anyhow::Result<RunSummary> {
        let wall_time = self.started.elapsed().as_secs_f64();
        let last = match (status, self.last) {
            (RunStatus::Finished | RunStatus::AtRest, Some(o)) => o,
            _ => self.observer.observe(sim),
        };
        let frames = self.xyz.frames();
        self.xyz
            .finish()
            .with_context(|| ctx(&self.out, "trajectory.xyz"))?;
        self.csv
            .finish()
            .with_context(|| ctx(&self.out, "series.csv"))?;
        if let Some((cache, formats)) = &self.cache {
            write_caches(&self.out, cache, formats)?;
        }
        let p = sim.params();
        let summary = RunSummary {
            spec: spec.clone(),
            status,
            steps: sim.step_index(),
            simulated_time: sim.time(),
            wall_time,
            particles: sim.mesh().particles(),
            pinned: sim.pinned().iter().filter(|&&b| b).count(),
            springs: sim.mesh().springs.len(),
            frames,
            threads: sim.threads(),
            dt_max: p.stable_dt().dt_max,
            time_to_rest: self.rest.rest_time(),
            final_observables: last,
            error,
            particle_steps_per_second: sim.step_index() as f64 * sim.mesh().particles() as f64
                / wall_time.max(1e-9),
        };
        let json = serde_json::to_vec_pretty(&summary).context("cannot encode summary.json")?;
        write_atomic(&self.out.join("summary.json"), &json)
            .with_context(|| ctx(&self.out, "summary.json"))?;
        Ok(summary)
    }
}

/// Run a validated spec to its end and write its files.
pub fn run(spec: &ClothSpec, params: Params, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    let mut sim = Simulation::new(params, opts.threads);
    let p = sim.params().clone();
    let mut rec = Recorder::create(&opts.out, &sim)?.with_caches(&sim, &opts.caches);
    let bar = progress_bar(opts.progress, p.steps);
    let mut status = RunStatus::Finished;
    let mut error: Option<SimError> = None;
    rec.record(&sim)?;
    while sim.step_index() < p.steps {
        let n = p.record_every.min(p.steps - sim.step_index());
        if let Err(e) = sim.advance(n) {
            error = Some(e);
            break;
        }
        let (last, at_rest) = rec.record(&sim)?;
        bar.set_position(sim.step_index());
        if let Err(e) = sim.check_stretch(&last) {
            error = Some(e);
            break;
        }
        if at_rest && p.stop_at_rest {
            status = RunStatus::AtRest;
            break;
        }
    }
    bar.finish_and_clear();
    if error.is_some() {
        status = RunStatus::Diverged;
    }
    rec.finish(spec, &sim, status, error.map(|e| e.to_string()))
}

/// Write the mesh caches of a finished run into `out`.
pub fn write_caches(
    out: &Path,
    cache: &MeshCache,
    formats: &[CacheFormat],
) -> anyhow::Result<Vec<String>> {
    let mut names = Vec::new();
    for f in formats {
        let files: Vec<(&str, Vec<u8>)> = match f {
            CacheFormat::Usda => vec![("cloth.usda", usda_text(cache).into_bytes())],
            CacheFormat::Glb => vec![("cloth.glb", glb_bytes(cache))],
            CacheFormat::Obj => {
                let last = cache.frames.last().unwrap_or(&cache.rest);
                vec![
                    (
                        "rest.obj",
                        obj_text("telar: the rest shape", &cache.rest, &cache.triangles)
                            .into_bytes(),
                    ),
                    (
                        "last.obj",
                        obj_text("telar: the last frame", last, &cache.triangles).into_bytes(),
                    ),
                ]
            }
        };
        for (name, bytes) in files {
            write_atomic(&out.join(name), &bytes).with_context(|| ctx(out, name))?;
            names.push(name.to_string());
        }
    }
    Ok(names)
}

fn ctx(out: &Path, name: &str) -> String {
    format!("cannot write {}", out.join(name).display())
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
