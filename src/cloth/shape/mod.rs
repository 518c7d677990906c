//! Cloth of any shape: the triangle mesh of a spec's `mesh` section,
//! read, placed and checked, and the springs its triangles make.
//!
//! [`surface`] turns a [`MeshSpec`] into a [`Surface`] or records errors
//! on the spec's checker that name the problem and where it is (the field
//! path of an explicit vertex or triangle, or the line of an OBJ text).
//! The readers parse the bytes the spec carries; nothing here opens a file.

pub mod builtin;
mod gltf_source;
pub mod links;
pub mod obj;
pub mod spec;

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Rotation3, Vector3};

use super::checker::{Checker, MAX_MAGNITUDE};
pub use spec::{Bending, Builtin, MeshSpec, SpringPairs, TransformSpec};

/// Most vertices of a mesh.
pub const MAX_MESH_VERTICES: usize = 1 << 20;
/// Most triangles of a mesh.
pub const MAX_MESH_TRIANGLES: usize = 1 << 21;
/// Longest OBJ text or base64 glTF a spec may carry, bytes.
pub const MAX_MESH_BYTES: usize = 32 << 20;
/// Most springs at one vertex (edges and bends): the hub of a fan of 128
/// triangles has 128 (its edges; the bends across them join rim
/// vertices), the pole of a 64-segment UV sphere up to 128 (64 edges,
/// and a bend across each to the next ring). The springs are stored padded
/// to the most any vertex has, so one vertex with very many would cost
/// memory for every vertex.
pub const MAX_VERTEX_SPRINGS: usize = 128;

/// Vertices, triangles and groups before they are checked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Raw {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub groups: BTreeMap<String, Vec<u32>>,
}

/// One spring of a mesh: ends `a < b`, family 0 structural, 1 shear, 2 bend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Link {
    pub a: u32,
    pub b: u32,
    pub family: usize,
}

/// A checked triangle mesh: every vertex in a triangle, no degenerate or
/// repeated triangle, at most two triangles on an edge, consistent
/// winding; and its springs.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// m, after the transform.
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Named vertex groups (sorted, unique), for pins.
    pub groups: BTreeMap<String, Vec<u32>>,
    /// The springs, in the order the kernels sum them.
    pub links: Vec<Link>,
    /// Per vertex, kg, when the spec gives an areal density (lumped: a
    /// third of each triangle's area to each of its vertices).
    pub masses: Option<Vec<f64>>,
}

/// Where a problem is: explicit vertices and triangles by their field
/// path; those read from a text by number and, for OBJ, line.
struct Naming<'a> {
    field: &'a str,
    vertex_lines: &'a [usize],
    triangle_lines: &'a [usize],
}

impl Naming<'_> {
    fn explicit(&self) -> bool {
        self.field == "mesh"
    }

    fn vertex(&self, q: usize, message: String) -> (String, String) {
        if self.explicit() {
            (format!("mesh.vertices[{q}]"), message)
        } else {
            let line = self
                .vertex_lines
                .get(q)
                .map(|l| format!(" (line {l})"))
                .unwrap_or_default();
            (
                self.field.to_string(),
                format!("vertex {q}{line}: {message}"),
            )
        }
    }

    fn triangle(&self, t: usize, message: String) -> (String, String) {
        if self.explicit() {
            (format!("mesh.triangles[{t}]"), message)
        } else {
            let line = self
                .triangle_lines
                .get(t)
                .map(|l| format!(" (line {l})"))
                .unwrap_or_default();
            (
                self.field.to_string(),
                format!("triangle {t}{line}: {message}"),
            )
        }
    }

    fn whole(&self, message: String) -> (String, String) {
        let field = if self.explicit() { "mesh" } else { self.field };
        (field.to_string(), message)
    }
}

/// Check raw vertices and triangles read from `field` (`"mesh"` for
/// explicit lists); the first problem found, as `(field, message)`.
pub(crate) fn check_raw(
    raw: Raw,
    field: &str,
    vertex_lines: &[usize],
    triangle_lines: &[usize],
) -> Result<Surface, (String, String)> {
    let name = Naming {
        field,
        vertex_lines,
        triangle_lines,
    };
    let n = raw.vertices.len();
    if n == 0 {
        return Err(name.whole("has no vertices".into()));
    }
    if raw.triangles.is_empty() {
        return Err(name.whole("has no triangles: a cloth mesh needs at least one".into()));
    }
    if n > MAX_MESH_VERTICES {
        return Err(name.whole(format!(
            "has {n} vertices, more than the {MAX_MESH_VERTICES} a mesh may have"
        )));
    }
    if raw.triangles.len() > MAX_MESH_TRIANGLES {
        return Err(name.whole(format!(
            "has {} triangles, more than the {MAX_MESH_TRIANGLES} a mesh may have",
            raw.triangles.len()
        )));
    }
    for (q, p) in raw.vertices.iter().enumerate() {
        if let Some(c) = p.iter().position(|c| !c.is_finite()) {
            return Err(name.vertex(
                q,
                format!("coordinate {c} is {}, not a finite number", p[c]),
            ));
        }
        if let Some(c) = p.iter().position(|c| c.abs() > MAX_MAGNITUDE) {
            return Err(name.vertex(
                q,
                format!("coordinate {c} is {:e}, beyond +-{MAX_MAGNITUDE:e}", p[c]),
            ));
        }
    }
    let at = |q: u32| Vector3::from(raw.vertices[q as usize]);
    let mut seen: HashMap<[u32; 3], usize> = HashMap::with_capacity(raw.triangles.len());
    for (t, tri) in raw.triangles.iter().enumerate() {
        if let Some(&q) = tri.iter().find(|&&q| q as usize >= n) {
            return Err(name.triangle(
                t,
                format!(
                    "vertex index {q} is out of range: the mesh has {n} vertices (0 to {})",
                    n - 1
                ),
            ));
        }
        let [a, b, c] = *tri;
        if a == b || b == c || a == c {
            return Err(name.triangle(
                t,
                format!("is degenerate: it names a vertex twice ({a}, {b}, {c})"),
            ));
        }
        let (pa, pb, pc) = (at(a), at(b), at(c));
        let longest = (pb - pa).norm().max((pc - pb).norm()).max((pa - pc).norm());
        let twice_area = (pb - pa).cross(&(pc - pa)).norm();
        if longest == 0.0 || twice_area <= 1e-12 * longest * longest {
            return Err(name.triangle(
                t,
                format!("is degenerate: vertices {a}, {b}, {c} are on one line (no area)"),
            ));
        }
        let mut key = *tri;
        key.sort_unstable();
        if let Some(first) = seen.insert(key, t) {
            return Err(name.triangle(
                t,
                format!("repeats triangle {first} (the same three vertices {a}, {b}, {c})"),
            ));
        }
    }
    // Each edge: the triangles on it, and which way each runs along it.
    let mut edges: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::new();
    for (t, &[a, b, c]) in raw.triangles.iter().enumerate() {
        for (p, q) in [(a, b), (b, c), (c, a)] {
            edges
                .entry((p.min(q), p.max(q)))
                .or_default()
                .push((t, p < q));
        }
    }
    let mut sorted: Vec<_> = edges.iter().collect();
    sorted.sort_unstable_by_key(|(e, _)| **e);
    for (&(p, q), on) in sorted {
        if on.len() > 2 {
            let ts: Vec<String> = on.iter().map(|(t, _)| t.to_string()).collect();
            return Err(name.triangle(
                on[2].0,
                format!(
                    "makes edge ({p}, {q}) non-manifold: triangles {} all share it (at most two may)",
                    ts.join(", ")
                ),
            ));
        }
        if on.len() == 2 && on[0].1 == on[1].1 {
            return Err(name.triangle(
                on[1].0,
                format!(
                    "winds the other way from triangle {}: both run along edge ({p}, {q}) in the same direction (flip one so that the normals agree)",
                    on[0].0
                ),
            ));
        }
    }
    let mut used = vec![false; n];
    for &q in raw.triangles.iter().flatten() {
        used[q as usize] = true;
    }
    if let Some(q) = used.iter().position(|u| !u) {
        return Err(name.vertex(
            q,
            "is in no triangle: every vertex of a cloth mesh must belong to one".into(),
        ));
    }
    for (g, members) in &raw.groups {
        if let Some(&q) = members.iter().find(|&&q| q as usize >= n) {
            let field = if name.explicit() {
                format!("mesh.groups.{g}")
            } else {
                field.to_string()
            };
            return Err((
                field,
                format!("group {g:?} names vertex {q}, but the mesh has {n} vertices"),
            ));
        }
    }
    let mut groups = raw.groups;
    for members in groups.values_mut() {
        members.sort_unstable();
        members.dedup();
    }
    Ok(Surface {
        vertices: raw.vertices,
        triangles: raw.triangles,
        groups,
        links: Vec::new(),
        masses: None,
    })
}

/// Each vertex's lumped mass at `density` kg/m²: a third of the area of
/// each of its triangles, times the density.
fn lumped_masses(surface: &Surface, density: f64) -> Vec<f64> {
    let mut m = vec![0.0; surface.vertices.len()];
    let at = |q: u32| Vector3::from(surface.vertices[q as usize]);
    for &[a, b, c] in &surface.triangles {
        let area = 0.5 * (at(b) - at(a)).cross(&(at(c) - at(a))).norm();
        for q in [a, b, c] {
            m[q as usize] += density * area / 3.0;
        }
    }
    m
}

/// The transform of a spec applied to every vertex: scale, rotate about
/// x, then y, then z (degrees), translate.
fn place(raw: &mut Raw, t: &TransformSpec) {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), t.rotate[2].to_radians())
        * Rotation3::from_axis_angle(&Vector3::y_axis(), t.rotate[1].to_radians())
        * Rotation3::from_axis_angle(&Vector3::x_axis(), t.rotate[0].to_radians());
    let shift = Vector3::from(t.translate);
    for p in &mut raw.vertices {
        *p = (r * (Vector3::from(*p) * t.scale) + shift).into();
    }
}

impl Checker {
    /// `mesh`: one source read and checked, placed, its springs made.
    pub(crate) fn surface(&mut self, m: &MeshSpec) -> Option<Surface> {
        let sources: Vec<&str> = [
            ("obj", m.obj.is_some()),
            ("gltf", m.gltf.is_some()),
            ("vertices", m.vertices.is_some() || m.triangles.is_some()),
            ("builtin", m.builtin.is_some()),
        ]
        .iter()
        .filter(|(_, given)| *given)
        .map(|(name, _)| *name)
        .collect();
        if sources.len() != 1 {
            self.fail(
                "mesh",
                if sources.is_empty() {
                    "needs a source: obj (OBJ text), gltf (base64 .glb), vertices and triangles, or builtin".to_string()
                } else {
                    format!("has {} sources ({}): give one", sources.len(), sources.join(", "))
                },
            );
            return None;
        }
        if m.builtin.is_none() {
            for (field, given) in [
                ("size", m.size.is_some()),
                ("radius", m.radius.is_some()),
                ("inner_radius", m.inner_radius.is_some()),
                ("length", m.length.is_some()),
                ("spacing", m.spacing.is_some()),
            ] {
                if given {
                    self.fail(
                        format!("mesh.{field}"),
                        "sizes a builtin shape; this mesh has none",
                    );
                }
            }
        }
        if !m.groups.is_empty() && m.vertices.is_none() {
            self.fail(
                "mesh.groups",
                "goes with explicit vertices; OBJ and glTF files name their own groups",
            );
        }
        if let Some(d) = m.areal_density {
            self.positive("mesh.areal_density", d);
        }
        if let Some(t) = &m.transform {
            self.vector("mesh.transform.translate", t.translate);
            self.vector("mesh.transform.rotate", t.rotate);
            self.positive("mesh.transform.scale", t.scale);
        }
        if !self.ok_at("mesh") {
            return None;
        }
        let mut vertex_lines = Vec::new();
        let mut triangle_lines = Vec::new();
        let (field, read): (&str, Result<Raw, (String, String)>) = match sources[0] {
            "obj" => {
                let text = m.obj.as_deref().unwrap_or_default();
                let read = if text.len() > MAX_MESH_BYTES {
                    Err(too_long("mesh.obj", text.len()))
                } else {
                    obj::parse(text, MAX_MESH_VERTICES)
                        .map(|o| {
                            vertex_lines = o.vertex_lines;
                            triangle_lines = o.triangle_lines;
                            Raw {
                                vertices: o.vertices,
                                triangles: o.triangles,
                                groups: o.groups,
                            }
                        })
                        .map_err(|e| ("mesh.obj".to_string(), e))
                };
                ("mesh.obj", read)
            }
            "gltf" => {
                let text = m.gltf.as_deref().unwrap_or_default();
                let read = if text.len() > MAX_MESH_BYTES {
                    Err(too_long("mesh.gltf", text.len()))
                } else {
                    gltf_source::read(text).map_err(|e| ("mesh.gltf".to_string(), e))
                };
                ("mesh.gltf", read)
            }
            "vertices" => (
                "mesh",
                match (&m.vertices, &m.triangles) {
                    (Some(v), Some(t)) => Ok(Raw {
                        vertices: v.clone(),
                        triangles: t.clone(),
                        groups: m.groups.clone(),
                    }),
                    (Some(_), None) => Err((
                        "mesh.triangles".to_string(),
                        "is missing: vertices need triangles".to_string(),
                    )),
                    _ => Err((
                        "mesh.vertices".to_string(),
                        "is missing: triangles need vertices".to_string(),
                    )),
                },
            ),
            _ => (
                "mesh.builtin",
                m.builtin
                    .ok_or_else(|| ("mesh.builtin".to_string(), "is missing".to_string()))
                    .and_then(|b| builtin::make(b, m, MAX_MESH_VERTICES)),
            ),
        };
        let mut raw = match read {
            Ok(raw) => raw,
            Err((f, message)) => {
                self.fail(f, message);
                return None;
            }
        };
        if let Some(t) = &m.transform {
            place(&mut raw, t);
        }
        let mut surface = match check_raw(raw, field, &vertex_lines, &triangle_lines) {
            Ok(s) => s,
            Err((f, message)) => {
                self.fail(f, message);
                return None;
            }
        };
        let made = match &m.springs {
            Some(pairs) => links::explicit(pairs, &surface.vertices),
            None => Ok(links::from_triangles(&surface.triangles, m.bending)),
        };
        match made {
            Ok(l) => surface.links = l,
            Err((f, message)) => {
                self.fail(f, message);
                return None;
            }
        }
        let mut at = vec![0usize; surface.vertices.len()];
        for l in &surface.links {
            at[l.a as usize] += 1;
            at[l.b as usize] += 1;
        }
        if let Some(q) = at.iter().position(|&c| c > MAX_VERTEX_SPRINGS) {
            let naming = Naming {
                field,
                vertex_lines: &vertex_lines,
                triangle_lines: &triangle_lines,
            };
            let (f, message) = naming.vertex(
                q,
                format!(
                    "has {} springs, more than the {MAX_VERTEX_SPRINGS} a vertex may have \
                     (split the triangles around it)",
                    at[q]
                ),
            );
            self.fail(f, message);
            return None;
        }
        if let Some(d) = m.areal_density {
            surface.masses = Some(lumped_masses(&surface, d));
        }
        Some(surface)
    }
}

fn too_long(field: &str, len: usize) -> (String, String) {
    (
        field.to_string(),
        format!("is {len} bytes, more than the {MAX_MESH_BYTES} a mesh may have"),
    )
}
