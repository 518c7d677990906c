//! `telar run` and `telar validate`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::batch::run::{RunOptions, RunStatus};
use crate::cloth::{ClothSpec, Params};
use crate::io::mesh_cache::{MAX_CACHE_VALUES, formats_of};

/// Exit code of a spec that does not validate (or cannot be read).
pub const EXIT_BAD_SPEC: u8 = 2;
/// Exit code of a run that diverged.
pub const EXIT_DIVERGED: u8 = 3;

pub(super) fn load(path: &Path) -> Result<(ClothSpec, Params), ExitCode> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read spec {}: {e}", path.display());
            return Err(ExitCode::from(EXIT_BAD_SPEC));
        }
    };
    crate::io::json::spec_and_params(&text).map_err(|e| {
        eprintln!("error: invalid spec {}:", path.display());
        for fe in &e.errors {
            eprintln!("  {fe}");
        }
        ExitCode::from(EXIT_BAD_SPEC)
    })
}

pub fn run(
    spec_path: &Path,
    out: PathBuf,
    threads: Option<usize>,
    quiet: bool,
    formats: &[String],
) -> ExitCode {
    let caches = match formats_of(formats) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: --format: {e}");
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    let (spec, params) = match load(spec_path) {
        Ok(x) => x,
        Err(code) => return code,
    };
    if !caches.is_empty() {
        let frames = params.steps / params.record_every + 2;
        let values = frames as usize * params.particles() * 3;
        if values > MAX_CACHE_VALUES {
            eprintln!(
                "error: --format: {frames} frames of {} particles is {values} values, more than the {MAX_CACHE_VALUES} a mesh cache holds; record fewer frames (run.record_interval) or write the trajectory only",
                params.particles()
            );
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    }
    let opts = RunOptions {
        out,
        threads: threads.unwrap_or_else(super::default_threads),
        progress: !quiet && std::io::stderr().is_terminal(),
        caches,
    };
    match crate::batch::run::run(&spec, params, &opts) {
        Ok(summary) => {
            let rest = summary
                .time_to_rest
                .map_or("not reached".to_string(), |t| format!("{t} s"));
            eprintln!(
                "{:?}: {} steps, {} s simulated in {:.3} s wall ({:.3e} particle-steps/s), {} frames, rest {rest}; wrote {}",
                summary.status,
                summary.steps,
                summary.simulated_time,
                summary.wall_time,
                summary.particle_steps_per_second,
                summary.frames,
                opts.out.display()
            );
            if summary.status == RunStatus::Diverged {
                if let Some(e) = &summary.error {
                    eprintln!("error: {e}");
                }
                return ExitCode::from(EXIT_DIVERGED);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

pub fn validate(spec_path: &Path) -> ExitCode {
    let (_, p) = match load(spec_path) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let bound = p.stable_dt();
    let (cloth, springs) = match &p.surface {
        Some(s) => (
            format!(
                "a mesh of {} vertices, {} triangles, {} springs",
                s.vertices.len(),
                s.triangles.len(),
                s.links.len()
            ),
            String::new(),
        ),
        None => (
            format!("{} x {} particles", p.nx, p.ny),
            format!(", topology {}", p.topology.neighbours()),
        ),
    };
    println!(
        "ok: {cloth}, {} pinned{springs}, {} at dt = {:e} s (stable below {:.4e} s: {}), {} steps, a frame every {} steps",
        p.pins.len(),
        p.method.name(),
        p.dt,
        bound.dt_max,
        bound.explain,
        p.steps,
        p.record_every
    );
    ExitCode::SUCCESS
}
