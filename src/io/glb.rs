//! A mesh cache as binary glTF 2.0 (`.glb`): one mesh whose motion is a
//! morph-target animation. The base positions are the rest shape; each
//! kept frame is a morph target (its displacement from the rest shape);
//! the animation's weights are one at frame `k`'s time for target `k`
//! and zero for the others, interpolated linearly, so that between two
//! frames the positions blend linearly.
//!
//! Why morph targets rather than one mesh per frame: the cloth stays one
//! mesh with one set of triangles (Blender imports it as shape keys,
//! three.js and other viewers play it as is), and the positions take the
//! same room either way (`frames x vertices x 12` bytes). The weights take
//! `frames^2 x 4` bytes, so at most [`MAX_GLB_FRAMES`] frames are kept
//! (every `k`-th of a longer run, and the last).

use serde_json::json;

use super::mesh_cache::{MeshCache, bounds};

/// Most frames kept in a `.glb` (the weights grow as their square: 4 MB).
pub const MAX_GLB_FRAMES: usize = 1000;

/// Which frames of `n` a `.glb` keeps: all up to [`MAX_GLB_FRAMES`], else
/// every `k`-th and the last.
pub fn kept_frames(n: usize) -> Vec<usize> {
    if n <= MAX_GLB_FRAMES {
        return (0..n).collect();
    }
    let every = n.div_ceil(MAX_GLB_FRAMES - 1);
    let mut kept: Vec<usize> = (0..n).step_by(every).collect();
    if kept.last() != Some(&(n - 1)) {
        kept.push(n - 1);
    }
    kept
}

/// The binary buffer being filled, and its views and accessors.
struct Builder {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl Builder {
    /// Append `bytes` as a view (with `target` for vertex or index data),
    /// and an accessor over it; its index.
    fn add(&mut self, bytes: &[u8], target: Option<u32>, mut accessor: serde_json::Value) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view =
            json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        accessor["bufferView"] = json!(self.views.len());
        self.views.push(view);
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn vec3(&mut self, points: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let (lo, hi) = bounds(points);
        self.add(
            &bytes,
            Some(ARRAY_BUFFER),
            json!({"componentType": FLOAT, "count": points.len(), "type": "VEC3", "min": lo, "max": hi}),
        )
    }
}

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// The `.glb` bytes of a cache.
pub fn glb_bytes(cache: &MeshCache) -> Vec<u8> {
    let mut b = Builder {
        bin: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let base = b.vec3(&cache.rest);
    let indices: Vec<u8> = cache
        .triangles
        .iter()
        .flatten()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let index = b.add(
        &indices,
        Some(ELEMENT_ARRAY_BUFFER),
        json!({"componentType": UNSIGNED_INT, "count": 3 * cache.triangles.len(), "type": "SCALAR"}),
    );
    let kept = kept_frames(cache.frames.len());
    let mut targets = Vec::with_capacity(kept.len());
    for &k in &kept {
        let d: Vec<[f32; 3]> = cache.frames[k]
            .iter()
            .zip(&cache.rest)
            .map(|(p, r)| [p[0] - r[0], p[1] - r[1], p[2] - r[2]])
            .collect();
        targets.push(json!({"POSITION": b.vec3(&d)}));
    }
    let mut primitive = json!({"attributes": {"POSITION": base}, "indices": index, "mode": 4});
    let mut mesh = json!({"name": "cloth", "primitives": []});
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "telar"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "cloth"}],
    });
    if !kept.is_empty() {
        primitive["targets"] = json!(targets);
        mesh["weights"] = json!(vec![0.0; kept.len()]);
        let times: Vec<f32> = kept.iter().map(|&k| cache.times[k] as f32).collect();
        let time_bytes: Vec<u8> = times.iter().flat_map(|v| v.to_le_bytes()).collect();
        let (t0, t1) = (times[0], times[times.len() - 1]);
        let input = b.add(
            &time_bytes,
            None,
            json!({"componentType": FLOAT, "count": times.len(), "type": "SCALAR", "min": [t0], "max": [t1]}),
        );
        let mut weights = Vec::with_capacity(4 * kept.len() * kept.len());
        for k in 0..kept.len() {
            for t in 0..kept.len() {
                let w: f32 = if t == k { 1.0 } else { 0.0 };
                weights.extend_from_slice(&w.to_le_bytes());
            }
        }
        let output = b.add(
            &weights,
            None,
            json!({"componentType": FLOAT, "count": kept.len() * kept.len(), "type": "SCALAR"}),
        );
        root["animations"] = json!([{
            "name": "simulation",
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
            "samplers": [{"input": input, "output": output, "interpolation": "LINEAR"}],
        }]);
    }
    mesh["primitives"] = json!([primitive]);
    root["meshes"] = json!([mesh]);
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    root["buffers"] = json!([{"byteLength": b.bin.len()}]);
    root["bufferViews"] = json!(b.views);
    root["accessors"] = json!(b.accessors);
    let mut text = root.to_string().into_bytes();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + b.bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b.bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_run_keeps_at_most_the_cap_with_its_last_frame() {
        assert_eq!(kept_frames(3), vec![0, 1, 2]);
        let kept = kept_frames(5000);
        assert!(kept.len() <= MAX_GLB_FRAMES);
        assert_eq!(kept.last(), Some(&4999));
        assert_eq!(kept[0], 0);
    }
}
