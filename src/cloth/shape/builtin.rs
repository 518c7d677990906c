//! The shapes telar makes: rectangle, disc, annulus, rectangle with a
//! hole, tube, a garment's two panels. Every planar one faces +y (x-z
//! plane) and every triangle winds the same way, so that the normals of
//! neighbouring triangles agree.

use std::collections::BTreeMap;
use std::f64::consts::TAU;

use nalgebra::Vector3;

use super::Raw;
use super::spec::{Builtin, MeshSpec};

/// What a shape needs that a spec left out or got wrong: `(field, message)`.
pub type ShapeError = (String, String);

/// Default edge length of the built-in shapes, m.
pub const DEFAULT_SPACING: f64 = 0.05;

fn positive(field: &str, v: f64) -> Result<f64, ShapeError> {
    if v.is_finite() && v > 0.0 && v <= 1e6 {
        Ok(v)
    } else {
        Err((
            format!("mesh.{field}"),
            format!("must be greater than 0 and at most 1e6, got {v}"),
        ))
    }
}

/// The shape `m.builtin` names, made with `m`'s sizes (defaults for those
/// left out); at most `max_vertices`.
pub fn make(shape: Builtin, m: &MeshSpec, max_vertices: usize) -> Result<Raw, ShapeError> {
    let s = positive("spacing", m.spacing.unwrap_or(DEFAULT_SPACING))?;
    let size = |d: [f64; 2]| -> Result<[f64; 2], ShapeError> {
        let [w, h] = m.size.unwrap_or(d);
        Ok([positive("size[0]", w)?, positive("size[1]", h)?])
    };
    let radius = |d: f64| positive("radius", m.radius.unwrap_or(d));
    let inner = |d: f64| positive("inner_radius", m.inner_radius.unwrap_or(d));
    let used = |field: &str, given: bool| -> Result<(), ShapeError> {
        if given {
            Err((
                format!("mesh.{field}"),
                format!("is not a size of the builtin {shape:?} shape"),
            ))
        } else {
            Ok(())
        }
    };
    let count = |n: f64| -> Result<usize, ShapeError> {
        if n > max_vertices as f64 {
            Err((
                "mesh.spacing".to_string(),
                format!(
                    "makes about {n:.0} vertices, more than the {max_vertices} a mesh may have: choose a larger spacing"
                ),
            ))
        } else {
            Ok(n as usize)
        }
    };
    let steps = |length: f64| ((length / s).round() as usize).max(1);
    let raw = match shape {
        Builtin::Rectangle => {
            used("radius", m.radius.is_some())?;
            used("inner_radius", m.inner_radius.is_some())?;
            used("length", m.length.is_some())?;
            let [w, d] = size([1.0, 1.0])?;
            count((w / s + 2.0) * (d / s + 2.0))?;
            rectangle(w, d, steps(w), steps(d))
        }
        Builtin::Disc => {
            used("size", m.size.is_some())?;
            used("inner_radius", m.inner_radius.is_some())?;
            used("length", m.length.is_some())?;
            let r = radius(0.5)?;
            let rings = steps(r);
            count(1.0 + 3.0 * rings as f64 * (rings as f64 + 1.0))?;
            disc(r, rings)
        }
        Builtin::Annulus => {
            used("size", m.size.is_some())?;
            used("length", m.length.is_some())?;
            let (r, r0) = (radius(0.5)?, inner(0.2)?);
            if r0 >= r {
                return Err((
                    "mesh.inner_radius".into(),
                    format!("must be less than radius ({r}), got {r0}"),
                ));
            }
            let around = ((TAU * r / s).round() as usize).max(8);
            let rings = steps(r - r0);
            count((around * (rings + 1)) as f64)?;
            annulus(r0, r, rings, around)
        }
        Builtin::RectangleWithHole => {
            used("radius", m.radius.is_some())?;
            used("length", m.length.is_some())?;
            let [w, d] = size([1.0, 1.0])?;
            let hole = inner(0.2)?;
            if 2.0 * hole >= w.min(d) - 2.0 * s {
                return Err((
                    "mesh.inner_radius".into(),
                    format!(
                        "leaves no cloth around the hole: its diameter must be less than the smaller side less two spacings ({}), got {}",
                        w.min(d) - 2.0 * s,
                        2.0 * hole
                    ),
                ));
            }
            count((w / s + 2.0) * (d / s + 2.0))?;
            with_hole(
                rectangle(w, d, steps(w), steps(d)),
                [w / 2.0, d / 2.0],
                hole,
            )
        }
        Builtin::Tube => {
            used("size", m.size.is_some())?;
            used("inner_radius", m.inner_radius.is_some())?;
            let (r, l) = (radius(0.2)?, positive("length", m.length.unwrap_or(0.6))?);
            let around = ((TAU * r / s).round() as usize).max(6);
            let rows = steps(l);
            count((around * (rows + 1)) as f64)?;
            tube(r, l, around, rows)
        }
        Builtin::Panels => {
            used("radius", m.radius.is_some())?;
            used("inner_radius", m.inner_radius.is_some())?;
            used("length", m.length.is_some())?;
            let [w, h] = size([0.6, 0.7])?;
            count(2.0 * (w / s + 2.0) * (h / s + 2.0))?;
            panels(w, h, steps(w), steps(h))
        }
    };
    Ok(raw)
}

/// A `w x d` rectangle in `ni x nj` cells, vertex `(i, j)` at
/// `(i w / ni, 0, j d / nj)`, numbered row by row; two triangles per cell
/// as the grid makes them.
fn rectangle(w: f64, d: f64, ni: usize, nj: usize) -> Raw {
    let (nx, ny) = (ni + 1, nj + 1);
    let mut raw = Raw::default();
    for j in 0..ny {
        for i in 0..nx {
            raw.vertices
                .push([i as f64 * w / ni as f64, 0.0, j as f64 * d / nj as f64]);
        }
    }
    for j in 0..nj {
        for i in 0..ni {
            let p00 = (j * nx + i) as u32;
            let (p10, p01) = (p00 + 1, p00 + nx as u32);
            raw.triangles.push([p00, p01, p01 + 1]);
            raw.triangles.push([p00, p01 + 1, p10]);
        }
    }
    raw.groups
        .insert("top".into(), (0..nx as u32).collect::<Vec<_>>());
    let last = (nx * ny - 1) as u32;
    raw.groups
        .insert("corners".into(), vec![0, ni as u32, last - ni as u32, last]);
    raw
}

/// Triangles between two rings of vertices (`inner`, `outer`: indices in
/// angle order, closed), advancing on whichever ring's next vertex comes
/// first by angle.
fn stitch(inner: &[u32], outer: &[u32], tris: &mut Vec<[u32; 3]>) {
    let (m, n) = (inner.len(), outer.len());
    let (mut i, mut j) = (0usize, 0usize);
    while i < m || j < n {
        // Angle fraction of the next vertex on each ring.
        let next_inner = (i + 1) as f64 / m as f64;
        let next_outer = (j + 1) as f64 / n as f64;
        if j < n && (i >= m || next_outer <= next_inner) {
            tris.push([inner[i % m], outer[j], outer[(j + 1) % n]]);
            j += 1;
        } else {
            tris.push([inner[i], outer[j % n], inner[(i + 1) % m]]);
            i += 1;
        }
    }
}

/// Each triangle turned, where needed, so its normal points along `+up`
/// at its centroid direction: `up(centroid)` gives the outward direction.
fn orient(raw: &mut Raw, up: impl Fn([f64; 3]) -> [f64; 3]) {
    for t in &mut raw.triangles {
        let [a, b, c] = t.map(|q| Vector3::from(raw.vertices[q as usize]));
        let n = (b - a).cross(&(c - a));
        let o = Vector3::from(up(((a + b + c) / 3.0).into()));
        if n.dot(&o) < 0.0 {
            t.swap(1, 2);
        }
    }
}

/// A disc of radius `r`: the centre, then ring `k` (1..=rings) of `6 k`
/// vertices at radius `k r / rings`.
fn disc(r: f64, rings: usize) -> Raw {
    let mut raw = Raw::default();
    raw.vertices.push([0.0, 0.0, 0.0]);
    let mut previous = vec![0u32];
    for k in 1..=rings {
        let n = 6 * k;
        let radius = k as f64 * r / rings as f64;
        let ring: Vec<u32> = (0..n)
            .map(|q| {
                let a = TAU * q as f64 / n as f64;
                raw.vertices.push([radius * a.cos(), 0.0, radius * a.sin()]);
                (raw.vertices.len() - 1) as u32
            })
            .collect();
        if k == 1 {
            for q in 0..n {
                raw.triangles.push([0, ring[q], ring[(q + 1) % n]]);
            }
        } else {
            stitch(&previous, &ring, &mut raw.triangles);
        }
        previous = ring;
    }
    raw.groups.insert("rim".into(), previous);
    raw.groups.insert("center".into(), vec![0]);
    orient(&mut raw, |_| [0.0, 1.0, 0.0]);
    raw
}

/// Rings of `around` vertices at `rings + 1` radii from `r0` to `r`.
fn annulus(r0: f64, r: f64, rings: usize, around: usize) -> Raw {
    let mut raw = Raw::default();
    let mut all: Vec<Vec<u32>> = Vec::new();
    for k in 0..=rings {
        let radius = r0 + (r - r0) * k as f64 / rings as f64;
        // Every other ring turned half a step, for even triangles.
        let shift = if k % 2 == 1 { 0.5 } else { 0.0 };
        let ring = (0..around)
            .map(|q| {
                let a = TAU * (q as f64 + shift) / around as f64;
                raw.vertices.push([radius * a.cos(), 0.0, radius * a.sin()]);
                (raw.vertices.len() - 1) as u32
            })
            .collect();
        all.push(ring);
    }
    for k in 0..rings {
        stitch(&all[k], &all[k + 1], &mut raw.triangles);
    }
    raw.groups.insert("inner".into(), all[0].clone());
    raw.groups.insert("outer".into(), all[rings].clone());
    orient(&mut raw, |_| [0.0, 1.0, 0.0]);
    raw
}

/// `raw` less the triangles whose centroid is within `hole` of `centre`
/// (x, z), its unused vertices dropped; `hole` names the vertices around it.
fn with_hole(raw: Raw, centre: [f64; 2], hole: f64) -> Raw {
    let inside = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|q| raw.vertices[q as usize]);
        let x = (a[0] + b[0] + c[0]) / 3.0 - centre[0];
        let z = (a[2] + b[2] + c[2]) / 3.0 - centre[1];
        x * x + z * z < hole * hole
    };
    let (gone, kept): (Vec<[u32; 3]>, Vec<[u32; 3]>) =
        raw.triangles.iter().partition(|t| inside(t));
    let mut used = vec![false; raw.vertices.len()];
    for t in &kept {
        for &q in t {
            used[q as usize] = true;
        }
    }
    let mut renumber = vec![u32::MAX; raw.vertices.len()];
    let mut out = Raw::default();
    for (q, &u) in used.iter().enumerate() {
        if u {
            renumber[q] = out.vertices.len() as u32;
            out.vertices.push(raw.vertices[q]);
        }
    }
    out.triangles = kept
        .iter()
        .map(|t| t.map(|q| renumber[q as usize]))
        .collect();
    let mut rim: Vec<u32> = gone
        .iter()
        .flatten()
        .filter(|&&q| used[q as usize])
        .map(|&q| renumber[q as usize])
        .collect();
    rim.sort_unstable();
    rim.dedup();
    out.groups.insert("hole".into(), rim);
    let top = raw.groups.get("top").cloned().unwrap_or_default();
    out.groups.insert(
        "top".into(),
        top.iter().map(|&q| renumber[q as usize]).collect(),
    );
    out
}

/// An open tube along -y: `rows + 1` rings of `around` vertices.
fn tube(r: f64, l: f64, around: usize, rows: usize) -> Raw {
    let mut raw = Raw::default();
    let mut all: Vec<Vec<u32>> = Vec::new();
    for k in 0..=rows {
        let y = -l * k as f64 / rows as f64;
        let shift = if k % 2 == 1 { 0.5 } else { 0.0 };
        let ring = (0..around)
            .map(|q| {
                let a = TAU * (q as f64 + shift) / around as f64;
                raw.vertices.push([r * a.cos(), y, r * a.sin()]);
                (raw.vertices.len() - 1) as u32
            })
            .collect();
        all.push(ring);
    }
    for k in 0..rows {
        stitch(&all[k], &all[k + 1], &mut raw.triangles);
    }
    raw.groups.insert("top".into(), all[0].clone());
    raw.groups.insert("bottom".into(), all[rows].clone());
    // Normals outward, from the axis.
    orient(&mut raw, |c| [c[0], 0.0, c[2]]);
    raw
}

/// Front and back panels: trapezoids in x-y, waist (y = 0) half the hem's
/// width, at z = +-0.05.
fn panels(w: f64, h: f64, ni: usize, nj: usize) -> Raw {
    let mut raw = Raw::default();
    let mut groups: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    for (name, z, facing) in [("front", 0.05, 1.0), ("back", -0.05, -1.0)] {
        let base = raw.vertices.len() as u32;
        let nx = ni + 1;
        for j in 0..=nj {
            let f = j as f64 / nj as f64;
            let width = w * (0.5 + 0.5 * f);
            for i in 0..nx {
                let x = -width / 2.0 + width * i as f64 / ni as f64;
                raw.vertices.push([x, -h * f, z]);
            }
        }
        let first = raw.triangles.len();
        for j in 0..nj {
            for i in 0..ni {
                let p00 = base + (j * nx + i) as u32;
                let (p10, p01) = (p00 + 1, p00 + nx as u32);
                raw.triangles.push([p00, p01, p01 + 1]);
                raw.triangles.push([p00, p01 + 1, p10]);
            }
        }
        let count = (nx * (nj + 1)) as u32;
        groups.insert(name.into(), (base..base + count).collect());
        groups.insert(format!("{name}_top"), (base..base + nx as u32).collect());
        let mut part = Raw {
            vertices: raw.vertices.clone(),
            triangles: raw.triangles.split_off(first),
            groups: BTreeMap::new(),
        };
        orient(&mut part, |_| [0.0, 0.0, facing]);
        raw.triangles.extend(part.triangles);
    }
    raw.groups = groups;
    raw
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shape_is_a_valid_mesh_with_its_groups() {
        for shape in Builtin::ALL {
            let spec = MeshSpec {
                builtin: Some(shape),
                ..MeshSpec::default()
            };
            let raw = make(shape, &spec, 1 << 20).expect("defaults make a shape");
            assert!(raw.triangles.len() > 10, "{shape:?}");
            let n = raw.vertices.len() as u32;
            assert!(raw.triangles.iter().flatten().all(|&q| q < n), "{shape:?}");
            assert!(!raw.groups.is_empty(), "{shape:?}");
            let surface = super::super::check_raw(raw, "mesh.builtin", &[], &[])
                .unwrap_or_else(|e| panic!("{shape:?}: {e:?}"));
            assert!(surface.vertices.len() > 10);
        }
    }

    #[test]
    fn a_disc_has_the_hexagonal_ring_count() {
        let raw = disc(0.5, 4);
        assert_eq!(raw.vertices.len(), 1 + 3 * 4 * 5);
        assert_eq!(raw.groups["rim"].len(), 24);
        // Area of the polygon rings approaches pi r^2 from below.
        let area: f64 = raw
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|q| raw.vertices[q as usize]);
                0.5 * ((b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2]))
            })
            .sum();
        let circle = std::f64::consts::PI * 0.25;
        assert!(
            area > 0.95 * circle && area < circle,
            "area {area}, all facing +y"
        );
    }
}
