//! A simulated cloth as a mesh cache: its triangles, its rest shape and
//! its positions at each recorded frame, for the formats that tools where
//! cloth is used open (USD, glTF, OBJ: `usda.rs`, `glb.rs`, `obj_out.rs`).

use crate::cloth::Simulation;

/// Most position values (frames x particles x 3) a cache holds in memory.
pub const MAX_CACHE_VALUES: usize = 16 << 20;

/// The formats a run can write beside its trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CacheFormat {
    /// `cloth.usda`: one Mesh, time-sampled points.
    Usda,
    /// `cloth.glb`: one mesh, the motion as morph-target animation.
    Glb,
    /// `rest.obj` and `last.obj`: the rest shape and the last frame.
    Obj,
}

impl CacheFormat {
    /// The format a name gives (`usda`, `glb`, `obj`), or an error listing them.
    pub fn from_name(name: &str) -> Result<Self, String> {
        match name {
            "usda" | "usd" => Ok(CacheFormat::Usda),
            "glb" | "gltf" => Ok(CacheFormat::Glb),
            "obj" => Ok(CacheFormat::Obj),
            other => Err(format!(
                "unknown format {other:?}; expected usda, glb or obj (xyz and csv are always written)"
            )),
        }
    }
}

/// The formats a list of names gives, each once, in order; the error
/// names the first unknown one.
pub fn formats_of(names: &[String]) -> Result<Vec<CacheFormat>, String> {
    let mut out = Vec::new();
    for name in names {
        let f = CacheFormat::from_name(name.trim())?;
        if !out.contains(&f) {
            out.push(f);
        }
    }
    Ok(out)
}

/// Triangles, rest shape and frames of one run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshCache {
    pub triangles: Vec<[u32; 3]>,
    /// Rest (initial) positions, m.
    pub rest: Vec<[f32; 3]>,
    /// Simulated time of each frame, s.
    pub times: Vec<f64>,
    /// Positions of each frame, m.
    pub frames: Vec<Vec<[f32; 3]>>,
    /// Seconds between frames.
    pub interval: f64,
}

impl MeshCache {
    /// An empty cache of `sim`'s cloth, frames `interval` s apart.
    pub fn new(sim: &Simulation, interval: f64) -> Self {
        let mesh = sim.mesh();
        Self {
            triangles: mesh.triangles.clone(),
            rest: mesh.x0.iter().map(to_f32).collect(),
            times: Vec::new(),
            frames: Vec::new(),
            interval,
        }
    }

    /// Add the current state as a frame.
    pub fn push(&mut self, sim: &Simulation) {
        self.times.push(sim.time());
        self.frames.push(sim.state().x.iter().map(to_f32).collect());
    }

    /// Number of vertices.
    pub fn vertices(&self) -> usize {
        self.rest.len()
    }
}

fn to_f32(v: nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Smallest and largest coordinate of each axis over `points`.
pub fn bounds<'a>(points: impl IntoIterator<Item = &'a [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (lo, hi)
}
