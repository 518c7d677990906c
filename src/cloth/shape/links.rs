//! The springs of a triangle mesh: a structural spring on every edge, and
//! a bending spring across every interior edge, between the two vertices
//! opposite it (where those two are not already joined). Or springs given
//! pair by pair.

use std::collections::{BTreeMap, BTreeSet};

use super::Link;
use super::spec::{Bending, SpringPairs};

/// Family indices, as `cloth::mesh::Family::index` numbers them.
const STRUCTURAL: usize = 0;
const SHEAR: usize = 1;
const BEND: usize = 2;

/// The springs the triangles make: edges sorted by their ends, then the
/// bending springs sorted by theirs.
pub fn from_triangles(triangles: &[[u32; 3]], bending: Bending) -> Vec<Link> {
    // Edge -> the vertices opposite it, in triangle order.
    let mut opposite: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for &[a, b, c] in triangles {
        for (p, q, o) in [(a, b, c), (b, c, a), (c, a, b)] {
            opposite.entry((p.min(q), p.max(q))).or_default().push(o);
        }
    }
    let mut links: Vec<Link> = opposite
        .keys()
        .map(|&(a, b)| Link {
            a,
            b,
            family: STRUCTURAL,
        })
        .collect();
    if bending == Bending::Springs {
        let bends: BTreeSet<(u32, u32)> = opposite
            .values()
            .filter(|o| o.len() == 2 && o[0] != o[1])
            .map(|o| (o[0].min(o[1]), o[0].max(o[1])))
            .filter(|e| !opposite.contains_key(e))
            .collect();
        links.extend(bends.into_iter().map(|(a, b)| Link { a, b, family: BEND }));
    }
    links
}

/// Springs given by family: each pair in range, of two distinct vertices
/// apart, and given once. Error: `(field, message)`.
pub fn explicit(pairs: &SpringPairs, vertices: &[[f64; 3]]) -> Result<Vec<Link>, (String, String)> {
    let n = vertices.len();
    let mut seen: BTreeMap<(u32, u32), String> = BTreeMap::new();
    let mut links = Vec::new();
    for (name, family, list) in [
        ("structural", STRUCTURAL, &pairs.structural),
        ("shear", SHEAR, &pairs.shear),
        ("bend", BEND, &pairs.bend),
    ] {
        for (k, &[p, q]) in list.iter().enumerate() {
            let field = format!("mesh.springs.{name}[{k}]");
            if let Some(&bad) = [p, q].iter().find(|&&r| r as usize >= n) {
                return Err((
                    field,
                    format!("vertex index {bad} is out of range: the mesh has {n} vertices"),
                ));
            }
            if p == q {
                return Err((field, format!("joins vertex {p} to itself")));
            }
            let (a, b) = (p.min(q), p.max(q));
            let d: f64 = (0..3)
                .map(|c| (vertices[b as usize][c] - vertices[a as usize][c]).powi(2))
                .sum::<f64>()
                .sqrt();
            if d == 0.0 {
                return Err((
                    field,
                    format!(
                        "joins vertices {a} and {b}, which are at the same place (no rest length)"
                    ),
                ));
            }
            if let Some(first) = seen.insert((a, b), field.clone()) {
                return Err((field, format!("repeats {first}: vertices {a} and {b}")));
            }
            links.push(Link { a, b, family });
        }
    }
    if links.is_empty() {
        return Err((
            "mesh.springs".to_string(),
            "has no springs: give structural, shear or bend pairs, or leave it out".to_string(),
        ));
    }
    Ok(links)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_make_five_edges_and_one_bend() {
        // A unit square split along (0, 2).
        let links = from_triangles(&[[0, 1, 2], [0, 2, 3]], Bending::Springs);
        let edges: Vec<_> = links.iter().filter(|l| l.family == STRUCTURAL).collect();
        let bends: Vec<_> = links.iter().filter(|l| l.family == BEND).collect();
        assert_eq!(edges.len(), 5);
        assert_eq!(bends.len(), 1);
        assert_eq!((bends[0].a, bends[0].b), (1, 3), "across the diagonal");
        assert_eq!(
            from_triangles(&[[0, 1, 2], [0, 2, 3]], Bending::None).len(),
            5
        );
    }
}
