//! A mesh cache as USD text (`.usda`): one `Mesh` prim, `/Cloth/Mesh`,
//! its triangles as `faceVertexCounts`/`faceVertexIndices`, the rest shape
//! as `points`, and every recorded frame as a time sample of `points`
//! (time code = frame number, `timeCodesPerSecond` the frame rate of
//! simulated time). Y up, metres. Opens in usdview, Blender, Houdini.

use super::mesh_cache::{MeshCache, bounds};
use super::push_f64;

fn push_points(out: &mut String, points: &[[f32; 3]]) {
    out.push('[');
    for (k, p) in points.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        out.push('(');
        for (c, &v) in p.iter().enumerate() {
            if c > 0 {
                out.push_str(", ");
            }
            push_f64(out, f64::from(v));
        }
        out.push(')');
    }
    out.push(']');
}

/// The USD text of a cache.
pub fn usda_text(cache: &MeshCache) -> String {
    let frames = cache.frames.len().max(1);
    let fps = if cache.interval > 0.0 {
        1.0 / cache.interval
    } else {
        1.0
    };
    let mut out = String::new();
    out.push_str(
        "#usda 1.0\n(\n    defaultPrim = \"Cloth\"\n    metersPerUnit = 1\n    upAxis = \"Y\"\n",
    );
    out.push_str(&format!(
        "    startTimeCode = 0\n    endTimeCode = {}\n    timeCodesPerSecond = ",
        frames - 1
    ));
    push_f64(&mut out, fps);
    out.push_str("\n    doc = \"telar mesh cache\"\n)\n\ndef Xform \"Cloth\"\n{\n    def Mesh \"Mesh\"\n    {\n");
    out.push_str("        uniform token subdivisionScheme = \"none\"\n        uniform token orientation = \"rightHanded\"\n");
    out.push_str("        int[] faceVertexCounts = [");
    for k in 0..cache.triangles.len() {
        out.push_str(if k > 0 { ", 3" } else { "3" });
    }
    out.push_str("]\n        int[] faceVertexIndices = [");
    for (k, t) in cache.triangles.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        out.push_str(&format!("{}, {}, {}", t[0], t[1], t[2]));
    }
    out.push_str("]\n");
    let (lo, hi) = bounds(cache.rest.iter().chain(cache.frames.iter().flatten()));
    out.push_str("        float3[] extent = ");
    push_points(&mut out, &[lo, hi]);
    out.push_str("\n        point3f[] points = ");
    push_points(&mut out, &cache.rest);
    out.push_str("\n        point3f[] points.timeSamples = {\n");
    for (k, frame) in cache.frames.iter().enumerate() {
        out.push_str(&format!("            {k}: "));
        push_points(&mut out, frame);
        out.push_str(",\n");
    }
    out.push_str("        }\n    }\n}\n");
    out
}
