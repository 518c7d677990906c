//! Wavefront OBJ text into vertices, triangles and groups.
//!
//! Read: `v x y z` (a fourth coordinate or vertex colours after it are
//! ignored), `f` with one vertex reference per corner (`v`, `v/vt`,
//! `v//vn`, `v/vt/vn`; negative references count back from the last
//! vertex), polygons fanned into triangles from their first corner, and
//! `g`/`o` names: every vertex of a face belongs to the groups named last.
//! Texture coordinates, normals, smoothing and materials (`vt`, `vn`, `vp`,
//! `s`, `usemtl`, `mtllib`) are skipped. Any other statement, and every
//! malformed one, is an error that names its line. A hand-written reader
//! because each error must say on which line it is.

use std::collections::BTreeMap;

/// What an OBJ text holds, with the line of each vertex and face.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjMesh {
    pub vertices: Vec<[f64; 3]>,
    /// Line (from 1) of each vertex.
    pub vertex_lines: Vec<usize>,
    pub triangles: Vec<[u32; 3]>,
    /// Line of the face each triangle came from.
    pub triangle_lines: Vec<usize>,
    /// Group name -> vertices of its faces, sorted, unique.
    pub groups: BTreeMap<String, Vec<u32>>,
}

/// Parse OBJ text; the error is `line N: what is wrong`. Stops reading
/// vertices past `max_vertices` (the caller names the limit).
pub fn parse(text: &str, max_vertices: usize) -> Result<ObjMesh, String> {
    let mut m = ObjMesh::default();
    let mut current: Vec<String> = Vec::new();
    // Faces as references to check once every vertex is known.
    let mut faces: Vec<(usize, Vec<i64>)> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        let mut words = content.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let rest: Vec<&str> = words.collect();
        match keyword {
            "v" => {
                if rest.len() < 3 {
                    return Err(format!(
                        "line {line}: a vertex needs x y z, got {} number(s)",
                        rest.len()
                    ));
                }
                let mut p = [0.0; 3];
                for (c, word) in rest.iter().take(3).enumerate() {
                    p[c] = word.parse::<f64>().map_err(|_| {
                        format!(
                            "line {line}: {word:?} is not a number (coordinate {c} of a vertex)"
                        )
                    })?;
                }
                if m.vertices.len() >= max_vertices {
                    return Err(format!(
                        "line {line}: more than {max_vertices} vertices (the limit of a mesh)"
                    ));
                }
                m.vertices.push(p);
                m.vertex_lines.push(line);
            }
            "f" => {
                if rest.len() < 3 {
                    return Err(format!(
                        "line {line}: a face needs at least 3 corners, got {}",
                        rest.len()
                    ));
                }
                let mut refs = Vec::with_capacity(rest.len());
                for word in &rest {
                    let v = word.split('/').next().unwrap_or("");
                    let r: i64 = v
                        .parse()
                        .map_err(|_| format!("line {line}: {word:?} is not a vertex reference"))?;
                    if r == 0 {
                        return Err(format!(
                            "line {line}: vertex reference 0 (OBJ counts vertices from 1)"
                        ));
                    }
                    // Negative references are relative to the vertices so far.
                    let index = if r < 0 {
                        m.vertices.len() as i64 + r
                    } else {
                        r - 1
                    };
                    if index < 0 {
                        return Err(format!(
                            "line {line}: vertex reference {r} goes before the first vertex ({} so far)",
                            m.vertices.len()
                        ));
                    }
                    refs.push(index);
                }
                for name in &current {
                    let g = m.groups.entry(name.clone()).or_default();
                    g.extend(refs.iter().map(|&r| r as u32));
                }
                faces.push((line, refs));
            }
            "g" | "o" => {
                current = if rest.is_empty() {
                    Vec::new()
                } else if keyword == "o" {
                    vec![rest.join(" ")]
                } else {
                    rest.iter().map(|s| s.to_string()).collect()
                };
            }
            "vt" | "vn" | "vp" | "s" | "usemtl" | "mtllib" => {}
            other => {
                return Err(format!(
                    "line {line}: {other:?} is not a statement telar reads (v, f, g, o; vt, vn, s, usemtl, mtllib are skipped)"
                ));
            }
        }
    }
    let count = m.vertices.len() as i64;
    for (line, refs) in faces {
        if let Some(&bad) = refs.iter().find(|&&r| r >= count) {
            return Err(format!(
                "line {line}: vertex {} does not exist (the file has {count})",
                bad + 1
            ));
        }
        for k in 1..refs.len() - 1 {
            m.triangles
                .push([refs[0] as u32, refs[k] as u32, refs[k + 1] as u32]);
            m.triangle_lines.push(line);
        }
    }
    for g in m.groups.values_mut() {
        g.sort_unstable();
        g.dedup();
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_in_a_group_becomes_two_triangles() {
        let text = "# a square\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\ng sheet\nvn 0 1 0\nf 1//1 2//1 3//1 -1//1\n";
        let m = parse(text, 100).expect("valid");
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.triangle_lines, vec![8, 8]);
        assert_eq!(m.groups["sheet"], vec![0, 1, 2, 3]);
    }

    #[test]
    fn errors_name_their_line() {
        for (text, line) in [
            ("v 0 0\n", "line 1"),
            ("v 0 0 0\nv 1 x 0\n", "line 2"),
            ("v 0 0 0\nv 1 0 0\nv 0 0 1\n\nf 1 2 4\n", "line 5"),
            ("v 0 0 0\nf 0 1 2\n", "line 2"),
            ("curv 0 1\n", "line 1"),
        ] {
            let e = parse(text, 100).expect_err(text);
            assert!(e.starts_with(line), "{text:?}: {e}");
        }
    }
}
