//! One shape of a cloth as Wavefront OBJ: `v` per vertex, `f` per
//! triangle (1-based), for any tool that reads meshes.

use super::push_f64;

/// OBJ text of `points` joined by `triangles`, with a comment line.
pub fn obj_text(comment: &str, points: &[[f32; 3]], triangles: &[[u32; 3]]) -> String {
    let mut out = String::with_capacity(32 * points.len() + 24 * triangles.len());
    out.push_str("# ");
    out.push_str(comment);
    out.push_str("\no cloth\n");
    for p in points {
        out.push('v');
        for &c in p {
            out.push(' ');
            push_f64(&mut out, f64::from(c));
        }
        out.push('\n');
    }
    for t in triangles {
        out.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
    }
    out
}
