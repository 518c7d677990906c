//! Bytes <-> domain types: extended XYZ trajectories, CSV series, JSON
//! summaries, mesh caches (USD, glTF, OBJ). Writers never leave a half-written record behind.

pub mod atomic;
pub mod checkpoint_file;
pub mod csv;
pub mod frame_codec;
pub mod glb;
pub mod json;
pub mod mesh_cache;
pub mod obj_out;
pub mod timestamp;
pub mod usda;
pub mod xyz;
pub mod xyz_read;

use std::fmt::Write as _;

/// Append `v` in its shortest form that reads back to the same bits:
/// plain decimals for ordinary magnitudes, exponent notation for very small
/// or very large ones (`1.5e-26`, not 26 zeros).
pub fn push_f64(out: &mut String, v: f64) {
    let a = v.abs();
    // Writing to a String cannot fail.
    if a != 0.0 && !(1e-5..1e16).contains(&a) {
        let _ = write!(out, "{v:e}");
    } else {
        let _ = write!(out, "{v}");
    }
}
