//! The `mesh` section of a cloth spec: a triangle mesh instead of the grid.
//!
//! One source: Wavefront OBJ text (`obj`), a binary glTF file in base64
//! (`gltf`), explicit `vertices` and `triangles`, or a shape telar makes
//! (`builtin`). Then an optional `transform`, and which springs the
//! triangles make (`bending`, or explicit `springs`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A triangle mesh as the cloth.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Wavefront OBJ text: `v x y z`, `f a b c ...` (polygons are fanned
    /// into triangles), `g`/`o` names become vertex groups.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub obj: Option<String>,
    /// A binary glTF 2.0 file (`.glb`), base64: every triangle primitive of
    /// every mesh, each mesh's name a vertex group.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gltf: Option<String>,
    /// Vertex positions, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertices: Option<Vec<[f64; 3]>>,
    /// Vertex indices of each triangle (0-based).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub triangles: Option<Vec<[u32; 3]>>,
    /// Named vertex groups (with `vertices`), for pins.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub groups: BTreeMap<String, Vec<u32>>,
    /// A shape made by telar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub builtin: Option<Builtin>,
    /// Built-in shapes: width and depth (rectangle, rectangle_with_hole,
    /// panels), m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
    /// Built-in shapes: radius of the disc, the annulus, the tube; m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Built-in shapes: inner radius of the annulus, radius of the hole; m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inner_radius: Option<f64>,
    /// Built-in shapes: length of the tube, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Built-in shapes: the edge length aimed at, m. Default 0.05.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// Moves the mesh into place: scale, then rotate, then translate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transform: Option<TransformSpec>,
    /// Mass per area, kg/m²: each vertex gets a third of the area of each
    /// of its triangles times it (instead of `particle_mass` for all).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub areal_density: Option<f64>,
    /// Bending springs across interior edges. Default `springs`.
    #[serde(default, skip_serializing_if = "Bending::is_default")]
    pub bending: Bending,
    /// Explicit springs by family, instead of those the triangles make.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub springs: Option<SpringPairs>,
}

/// The shapes telar makes, in the x-z plane (normal +y) around the origin
/// unless said otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Builtin {
    /// A triangulated rectangle `size`, corner at the origin, like the
    /// grid (groups `top`: z = 0, `corners`).
    Rectangle,
    /// A disc of `radius` in rings (groups `rim`, `center`).
    Disc,
    /// A ring between `inner_radius` and `radius` (groups `inner`, `outer`).
    Annulus,
    /// A rectangle `size` with a round hole of `inner_radius` at its centre
    /// (groups `top`, `hole`).
    RectangleWithHole,
    /// An open tube of `radius` and `length` along -y from y = 0: a sleeve
    /// (groups `top`, `bottom`).
    Tube,
    /// A garment's front and back panels, trapezoids `size` (waist width
    /// half the hem's), 0.1 m apart in z (groups `front`, `back`,
    /// `front_top`, `back_top`), hanging in the x-y plane.
    Panels,
}

impl Builtin {
    /// Every shape, in a fixed order.
    pub const ALL: [Builtin; 6] = [
        Builtin::Rectangle,
        Builtin::Disc,
        Builtin::Annulus,
        Builtin::RectangleWithHole,
        Builtin::Tube,
        Builtin::Panels,
    ];
}

/// Scale, then rotate (degrees about x, then y, then z), then translate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSpec {
    /// m. Default (0, 0, 0).
    #[serde(default)]
    pub translate: [f64; 3],
    /// Degrees about x, then y, then z. Default (0, 0, 0).
    #[serde(default)]
    pub rotate: [f64; 3],
    /// Uniform factor. Default 1.
    #[serde(default = "one")]
    pub scale: f64,
}

fn one() -> f64 {
    1.0
}

/// Which bending springs the triangles make.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Bending {
    /// A spring across each interior edge, between the two vertices
    /// opposite it (bend family).
    #[default]
    Springs,
    /// None: the edges only.
    None,
}

impl Bending {
    fn is_default(&self) -> bool {
        *self == Bending::Springs
    }
}

/// Springs given pair by pair, by family; rest lengths from the vertices.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringPairs {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structural: Vec<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shear: Vec<[u32; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bend: Vec<[u32; 2]>,
}
