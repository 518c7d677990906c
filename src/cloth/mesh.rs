//! Grid -> particles, springs by family, triangles, pins.
//!
//! Springs are kept two ways. [`Springs`] is the flat list, each spring once
//! (`a < b`), used by the observables and as the reference force. The
//! [`StencilTerm`]s describe the same springs as grid offsets, seen from both
//! ends, for the gather kernel of `forces::springs` that steps the cloth.
//! A test checks that both give the same forces.

use nalgebra::Vector3;

use super::params::{FamilyStiffness, Params, SpecError, Topology};
use super::shape::{MeshSpec, SpringPairs, Surface};
use super::spec::Orientation;
use super::spec::{ClothSpec, GridSpec, PinSpec};
use super::state::Field3;

/// Provot's three spring families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// (i±1, j), (i, j±1): stretch.
    Structural,
    /// (i±1, j±1): shear.
    Shear,
    /// (i±2, j), (i, j±2): bending.
    Bend,
}

impl Family {
    /// Whether a topology includes this family.
    pub fn in_topology(self, topology: Topology) -> bool {
        match self {
            Family::Structural => true,
            Family::Shear => topology != Topology::Four,
            Family::Bend => topology == Topology::Twelve,
        }
    }

    /// Position of this family in per-family arrays `[structural, shear, bend]`.
    pub fn index(self) -> usize {
        match self {
            Family::Structural => 0,
            Family::Shear => 1,
            Family::Bend => 2,
        }
    }

    /// This family's stiffness, N/m.
    pub fn stiffness(self, k: FamilyStiffness) -> f64 {
        match self {
            Family::Structural => k.structural,
            Family::Shear => k.shear,
            Family::Bend => k.bend,
        }
    }
}

/// All twelve neighbour offsets `(di, dj)` with their family, in the fixed
/// order the force kernel sums them.
pub const NEIGHBOUR_OFFSETS: [(Family, (i64, i64)); 12] = [
    (Family::Structural, (1, 0)),
    (Family::Structural, (-1, 0)),
    (Family::Structural, (0, 1)),
    (Family::Structural, (0, -1)),
    (Family::Shear, (1, 1)),
    (Family::Shear, (-1, -1)),
    (Family::Shear, (-1, 1)),
    (Family::Shear, (1, -1)),
    (Family::Bend, (2, 0)),
    (Family::Bend, (-2, 0)),
    (Family::Bend, (0, 2)),
    (Family::Bend, (0, -2)),
];

/// One neighbour offset of the gather kernel: every particle `(i, j)` with a
/// partner `(i + di, j + dj)` on the grid feels this spring.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StencilTerm {
    pub di: i64,
    pub dj: i64,
    /// Stiffness, N/m.
    pub k: f64,
    /// Rest length, m.
    pub rest: f64,
    pub family: Family,
}

/// Every spring once, as flat arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Springs {
    pub a: Vec<u32>,
    pub b: Vec<u32>,
    /// Rest length, m.
    pub rest: Vec<f64>,
    /// Stiffness, N/m.
    pub k: Vec<f64>,
    pub family: Vec<Family>,
}

impl Springs {
    /// Number of springs.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }
}

/// Every spring of `stencil` on an `nx x ny` grid, once each (`a < b`,
/// from its forward end), in row-major order of the near end.
pub fn springs_of(stencil: &[StencilTerm], nx: usize, ny: usize) -> Springs {
    let mut springs = Springs::default();
    // Forward offsets only, so that each spring appears once with a < b.
    for j in 0..ny as i64 {
        for i in 0..nx as i64 {
            for t in stencil {
                let forward = t.dj > 0 || (t.dj == 0 && t.di > 0);
                let (qi, qj) = (i + t.di, j + t.dj);
                if forward && qi >= 0 && qj >= 0 && qi < nx as i64 && qj < ny as i64 {
                    springs.a.push((j * nx as i64 + i) as u32);
                    springs.b.push((qj * nx as i64 + qi) as u32);
                    springs.rest.push(t.rest);
                    springs.k.push(t.k);
                    springs.family.push(t.family);
                }
            }
        }
    }
    springs
}

/// Every spring at each particle, as compressed rows: particle `p`'s are
/// entries `start[p]..start[p + 1]`, in the order of the spring list.
/// The gather kernel of a mesh (`forces::edges`) sums them in that order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Links {
    pub start: Vec<u32>,
    /// The particle at the other end.
    pub other: Vec<u32>,
    /// Index into the spring list.
    pub spring: Vec<u32>,
}

impl Links {
    /// The links of `springs` among `n` particles.
    pub fn new(springs: &Springs, n: usize) -> Self {
        let mut count = vec![0u32; n + 1];
        for s in 0..springs.len() {
            count[springs.a[s] as usize + 1] += 1;
            count[springs.b[s] as usize + 1] += 1;
        }
        for p in 0..n {
            count[p + 1] += count[p];
        }
        let total = count[n] as usize;
        let mut fill = count.clone();
        let (mut other, mut spring) = (vec![0u32; total], vec![0u32; total]);
        for s in 0..springs.len() {
            let (a, b) = (springs.a[s], springs.b[s]);
            for (p, q) in [(a, b), (b, a)] {
                let at = fill[p as usize] as usize;
                other[at] = q;
                spring[at] = s as u32;
                fill[p as usize] += 1;
            }
        }
        Links {
            start: count,
            other,
            spring,
        }
    }

    /// Whether a spring joins `p` and `q`.
    pub fn joined(&self, p: usize, q: usize) -> bool {
        let (a, b) = (self.start[p] as usize, self.start[p + 1] as usize);
        self.other[a..b].contains(&(q as u32))
    }
}

/// The cloth's fixed structure: grid, springs, triangles, pins.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub nx: usize,
    pub ny: usize,
    /// Initial positions, m.
    pub x0: Field3,
    pub springs: Springs,
    pub stencil: Vec<StencilTerm>,
    /// Two triangles per grid cell, counter-clockwise seen from +y
    /// (horizontal) or +z (vertical).
    pub triangles: Vec<[u32; 3]>,
    /// Per particle: held fixed.
    pub pinned: Vec<bool>,
    /// A triangle mesh's springs at each vertex (None on a grid, whose
    /// springs are its stencil).
    pub links: Option<Links>,
}

impl Mesh {
    /// Build the mesh a validated spec describes.
    pub fn new(p: &Params) -> Self {
        if let Some(surface) = &p.surface {
            return Self::of_surface(p, surface);
        }
        let (nx, ny, s) = (p.nx, p.ny, p.spacing);
        let mut x0 = Field3::zeros(nx, ny);
        for j in 0..ny {
            for i in 0..nx {
                let (fi, fj) = (i as f64 * s, j as f64 * s);
                let pos = match p.orientation {
                    Orientation::Horizontal => Vector3::new(fi, 0.0, fj),
                    Orientation::Vertical => Vector3::new(fi, 0.0 - fj, 0.0),
                };
                x0.set(j * nx + i, pos);
            }
        }
        let stencil: Vec<StencilTerm> = NEIGHBOUR_OFFSETS
            .iter()
            .filter(|(family, _)| family.in_topology(p.topology))
            .map(|&(family, (di, dj))| StencilTerm {
                di,
                dj,
                k: family.stiffness(p.stiffness),
                rest: s * ((di * di + dj * dj) as f64).sqrt(),
                family,
            })
            .collect();
        let springs = springs_of(&stencil, nx, ny);
        let mut triangles = Vec::with_capacity(2 * nx.saturating_sub(1) * ny.saturating_sub(1));
        for j in 0..ny.saturating_sub(1) {
            for i in 0..nx.saturating_sub(1) {
                let p00 = (j * nx + i) as u32;
                let p10 = p00 + 1;
                let p01 = p00 + nx as u32;
                let p11 = p01 + 1;
                triangles.push([p00, p01, p11]);
                triangles.push([p00, p11, p10]);
            }
        }
        let mut pinned = vec![false; nx * ny];
        for &q in &p.pins {
            pinned[q] = true;
        }
        Mesh {
            nx,
            ny,
            x0,
            springs,
            stencil,
            triangles,
            pinned,
            links: None,
        }
    }

    /// A triangle mesh: its vertices one row of `n` particles, its springs
    /// from its links (rest lengths from the vertices), no stencil.
    fn of_surface(p: &Params, surface: &Surface) -> Self {
        let n = surface.vertices.len();
        let mut x0 = Field3::zeros(n, 1);
        for (q, v) in surface.vertices.iter().enumerate() {
            x0.set(q, Vector3::from(*v));
        }
        let families = [Family::Structural, Family::Shear, Family::Bend];
        let mut springs = Springs::default();
        for l in &surface.links {
            let family = families[l.family];
            springs.a.push(l.a);
            springs.b.push(l.b);
            springs
                .rest
                .push((x0.get(l.b as usize) - x0.get(l.a as usize)).norm());
            springs.k.push(family.stiffness(p.stiffness));
            springs.family.push(family);
        }
        let mut pinned = vec![false; n];
        for &q in &p.pins {
            pinned[q] = true;
        }
        let links = Links::new(&springs, n);
        Mesh {
            nx: n,
            ny: 1,
            x0,
            springs,
            stencil: Vec::new(),
            triangles: surface.triangles.clone(),
            pinned,
            links: Some(links),
        }
    }

    /// Whether the cloth is a triangle mesh rather than a grid.
    pub fn is_surface(&self) -> bool {
        self.links.is_some()
    }

    /// Number of particles.
    pub fn particles(&self) -> usize {
        self.nx * self.ny
    }

    /// `(i, j)` of flat index `p`.
    pub fn grid_index(&self, p: usize) -> (usize, usize) {
        (p % self.nx, p / self.nx)
    }
}

/// A grid spec given as a mesh: the grid's particles as vertices, its
/// triangles, its springs pair by pair in their families, its pins as
/// vertices. The mesh path steps the same cloth as the grid path, to
/// round-off (`tests/physics/meshes.rs`); `benches/mesh_path.rs` times both.
pub fn grid_as_mesh(grid: &ClothSpec) -> Result<ClothSpec, SpecError> {
    let mesh = Mesh::new(&Params::from_spec(grid)?);
    let mut pairs = SpringPairs::default();
    for s in 0..mesh.springs.len() {
        let pair = [mesh.springs.a[s], mesh.springs.b[s]];
        match mesh.springs.family[s] {
            Family::Structural => pairs.structural.push(pair),
            Family::Shear => pairs.shear.push(pair),
            Family::Bend => pairs.bend.push(pair),
        }
    }
    let mut spec = grid.clone();
    spec.grid = GridSpec::default();
    spec.mesh = Some(MeshSpec {
        vertices: Some(mesh.x0.iter().map(Into::into).collect()),
        triangles: Some(mesh.triangles.clone()),
        springs: Some(pairs),
        ..MeshSpec::default()
    });
    spec.pins = PinSpec {
        vertices: (0..mesh.particles())
            .filter(|&q| mesh.pinned[q])
            .map(|q| q as u32)
            .collect(),
        ..PinSpec::default()
    };
    Ok(spec)
}
