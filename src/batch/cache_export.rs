//! Mesh caches of a finished run's folder (a batch run, or a recorded
//! session once it ends): the spec from `summary.json` gives the
//! triangles and the rest shape, `trajectory.xyz` the frames.

use std::path::Path;

use anyhow::Context;

use crate::cloth::{ClothSpec, Params, Simulation};
use crate::io::mesh_cache::{CacheFormat, MAX_CACHE_VALUES, MeshCache};
use crate::io::xyz_read::read_positions;

/// Why a folder's caches cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The folder has not the files of a finished run, or they do not read.
    #[error("{0}")]
    Unreadable(String),
    /// More frames than a cache holds.
    #[error("{0}")]
    TooLarge(String),
    /// A frame the run does not have.
    #[error("{0}")]
    NoSuchFrame(String),
}

/// The mesh cache of the finished run in `dir`.
pub fn cache_of(dir: &Path) -> Result<MeshCache, ExportError> {
    let unreadable = |e: String| ExportError::Unreadable(e);
    let summary: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.join("summary.json"))
            .map_err(|e| unreadable(format!("summary.json: {e} (has the run ended?)")))?,
    )
    .map_err(|e| unreadable(format!("summary.json: {e}")))?;
    let spec: ClothSpec = serde_json::from_value(summary["spec"].clone())
        .map_err(|e| unreadable(format!("summary.json's spec: {e}")))?;
    let params =
        Params::from_spec(&spec).map_err(|e| unreadable(format!("summary.json's spec: {e}")))?;
    let frames = summary["frames"].as_u64().unwrap_or(0) as usize;
    let values = frames * params.particles() * 3;
    if values > MAX_CACHE_VALUES {
        return Err(ExportError::TooLarge(format!(
            "{frames} frames of {} particles is {values} values, more than the {MAX_CACHE_VALUES} a mesh cache holds",
            params.particles()
        )));
    }
    let interval = params.dt * params.record_every as f64;
    let n = params.particles();
    let sim = Simulation::new(params, 1);
    let mut cache = MeshCache::new(&sim, interval);
    let text = std::fs::read_to_string(dir.join("trajectory.xyz"))
        .map_err(|e| unreadable(format!("trajectory.xyz: {e}")))?;
    let (times, positions) =
        read_positions(&text, n).map_err(|e| unreadable(format!("trajectory.xyz: {e}")))?;
    cache.times = times;
    cache.frames = positions;
    Ok(cache)
}

/// Write `formats` of the run in `dir` into `out`; the names written.
pub fn export(
    dir: &Path,
    out: &Path,
    formats: &[CacheFormat],
    frame: Option<usize>,
) -> anyhow::Result<Vec<String>> {
    let cache = cache_of(dir)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut names = super::run::write_caches(out, &cache, formats)?;
    if let Some(k) = frame {
        let Some(points) = cache.frames.get(k) else {
            return Err(ExportError::NoSuchFrame(format!(
                "--frame {k}: the run has frames 0 to {}",
                cache.frames.len().saturating_sub(1)
            ))
            .into());
        };
        let name = format!("frame-{k}.obj");
        let text = crate::io::obj_out::obj_text(
            &format!("telar: frame {k}, t = {} s", cache.times[k]),
            points,
            &cache.triangles,
        );
        crate::io::atomic::write_atomic(&out.join(&name), text.as_bytes())
            .with_context(|| format!("cannot write {}", out.join(&name).display()))?;
        names.push(name);
    }
    Ok(names)
}
