//! A binary glTF 2.0 file (`.glb`, base64 in the spec) into vertices,
//! triangles and groups, read with the `gltf` crate: every triangle
//! primitive of every mesh, in the file's order, its positions put through
//! no node transform (the spec's `transform` places the mesh). Each mesh's
//! name (or `mesh<N>`) is a vertex group.

use base64::Engine as _;

use super::Raw;

/// Decode and read; the error says what is wrong.
pub fn read(base64_text: &str) -> Result<Raw, String> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(base64_text.trim())
        .map_err(|e| format!("is not base64: {e}"))?;
    let file =
        gltf::Gltf::from_slice(&bytes).map_err(|e| format!("is not a readable glTF file: {e}"))?;
    let blob = file.blob.as_deref();
    let mut raw = Raw::default();
    for (k, mesh) in file.meshes().enumerate() {
        let name = mesh
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("mesh{k}"));
        for primitive in mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let reader = primitive.reader(|buffer| match buffer.source() {
                gltf::buffer::Source::Bin => blob,
                gltf::buffer::Source::Uri(_) => None,
            });
            let Some(positions) = reader.read_positions() else {
                return Err(format!(
                    "mesh {name:?} has a primitive without readable POSITION data (external buffers are not read)"
                ));
            };
            let base = raw.vertices.len() as u32;
            raw.vertices
                .extend(positions.map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]));
            let count = raw.vertices.len() as u32 - base;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..count).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(format!(
                    "mesh {name:?}: {} indices is not a whole number of triangles",
                    indices.len()
                ));
            }
            if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
                return Err(format!(
                    "mesh {name:?}: index {bad} is out of range ({count} vertices)"
                ));
            }
            raw.triangles.extend(
                indices
                    .chunks_exact(3)
                    .map(|t| [base + t[0], base + t[1], base + t[2]]),
            );
            raw.groups
                .entry(name.clone())
                .or_default()
                .extend(base..base + count);
        }
    }
    if raw.triangles.is_empty() {
        return Err("holds no triangle mesh".to_string());
    }
    Ok(raw)
}
