//! The cloth spec: the versioned JSON document a user writes.
//!
//! [`ClothSpec`] mirrors the JSON one to one (serde, unknown fields refused);
//! [`crate::cloth::params`] turns it into typed, checked [`Params`] or into a
//! [`SpecError`] that names the field path, the value and the rule.
//! Every tunable has its unit and default here.
//!
//! [`Params`]: crate::cloth::params::Params
//! [`SpecError`]: crate::cloth::params::SpecError

use serde::{Deserialize, Serialize};

pub use super::contact::spec::{ObstacleSpec, SelfCollisionSpec, ShapeKind};
pub use super::shape::spec::MeshSpec;

/// The spec format version this build reads.
pub const SPEC_VERSION: u32 = 1;

/// A whole cloth set-up: geometry, material, forces, integrator, run length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClothSpec {
    /// Spec format version; must be [`SPEC_VERSION`].
    pub version: u32,
    /// The particle grid (or give `mesh` instead).
    #[serde(default, skip_serializing_if = "GridSpec::is_unset")]
    pub grid: GridSpec,
    /// A triangle mesh as the cloth, instead of the grid (`cloth::shape`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSpec>,
    /// Mass of every particle, kg. Default 1.
    #[serde(default = "default_mass")]
    pub particle_mass: f64,
    /// Springs joining the particles.
    pub springs: SpringSpec,
    /// Gravitational acceleration, m/s². Default (0, -9.8, 0).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Linear damping coefficient `c` of the drag force `-c v`, kg/s. Default 0.
    #[serde(default)]
    pub damping: f64,
    /// The fluid (wind) acting on the cloth. Default: none.
    #[serde(default)]
    pub wind: WindSpec,
    /// Which particles are held fixed. Default: none.
    #[serde(default)]
    pub pins: PinSpec,
    /// Time integration. Default: Beeman at dt = 1e-5 s.
    #[serde(default)]
    pub integrator: IntegratorSpec,
    /// How long to run and what to record.
    #[serde(default)]
    pub run: RunSpec,
    /// Seed of the random generator (gusts). Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Solid obstacles (plane, sphere, box, capsule). Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleSpec>,
    /// Repulsion between particles no spring joins. Default off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_collision: Option<SelfCollisionSpec>,
    /// Provot's deformation constraint (`cloth::strain_limit`). Default: off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_limit: Option<StrainLimitSpec>,
    /// Springs break past a strain (`cloth::tearing`). Default: off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tearing: Option<TearingSpec>,
}

/// Provot's (1995) deformation constraint: after each step, a spring
/// longer than `(1 + tau) L0` is shortened back to that length by moving
/// its free ends, up to `iterations` sweeps over the springs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainLimitSpec {
    /// Default true (the block's presence turns the limit on).
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// Largest strain `tau` of structural springs. Default 0.1.
    #[serde(default = "default_tau")]
    pub structural: f64,
    /// Largest strain of shear springs. Default 0.1.
    #[serde(default = "default_tau")]
    pub shear: f64,
    /// Largest strain of bend springs. Default 0.1.
    #[serde(default = "default_tau")]
    pub bend: f64,
    /// Most sweeps over the springs per step (of positions, then of
    /// velocities), 1 to 1000. Default 30: Provot's two-corner test at
    /// K = 100 on 8 x 8 then stays within 10.04%.
    #[serde(default = "default_limit_iterations")]
    pub iterations: u32,
}

/// Tearing: a spring whose strain `l / L0 - 1` passes its family's
/// threshold breaks for good (until a reset).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TearingSpec {
    /// Breaking strain of every family unless overridden.
    pub strain: f64,
    /// Override for structural springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structural: Option<f64>,
    /// Override for shear springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear: Option<f64>,
    /// Override for bend springs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bend: Option<f64>,
}

/// The rectangular particle grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Particles along i (columns).
    pub nx: u32,
    /// Particles along j (rows).
    pub ny: u32,
    /// Rest distance between neighbouring particles, m. Default 0.1.
    #[serde(default = "default_spacing")]
    pub spacing: f64,
    /// How the flat cloth starts. Default horizontal.
    #[serde(default)]
    pub orientation: Orientation,
}

impl Default for GridSpec {
    /// No grid (a spec with a `mesh` leaves the grid out).
    fn default() -> Self {
        Self {
            nx: 0,
            ny: 0,
            spacing: default_spacing(),
            orientation: Orientation::default(),
        }
    }
}

impl GridSpec {
    /// Whether the spec left the grid out.
    pub fn is_unset(&self) -> bool {
        *self == GridSpec::default()
    }
}

/// How the grid is laid out in space at t = 0.
///
/// Particle `(i, j)` starts at `(i s, 0, j s)` when horizontal (the x-z plane,
/// normal along y) and at `(i s, -j s, 0)` when vertical (the x-y plane,
/// row `j = 0` on top, hanging down).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Orientation {
    #[default]
    Horizontal,
    Vertical,
}

/// Spring topology and material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringSpec {
    /// Neighbours per particle: 4 (structural), 8 (+ shear), 12 (+ bend). Default 8.
    #[serde(default = "default_topology")]
    pub topology: u32,
    /// Stiffness K shared by every family unless overridden, N/m.
    pub stiffness: f64,
    /// Override of K for structural springs, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structural: Option<f64>,
    /// Override of K for shear springs, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear: Option<f64>,
    /// Override of K for bend springs, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bend: Option<f64>,
    /// Spring damper coefficient kd, along each spring, kg/s. Default 0.
    #[serde(default)]
    pub damper: f64,
}

/// The fluid acting on the cloth: the report's viscous model,
/// `F = k_f [n · (u - v)] n` per particle, or the aerodynamic one (drag and
/// lift per triangle, `cloth::forces::aero`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindSpec {
    /// Which model. Default viscous.
    #[serde(default, skip_serializing_if = "WindModelName::is_viscous")]
    pub model: WindModelName,
    /// Aerodynamic model: air density rho, kg/m³. Default 1.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_density: Option<f64>,
    /// Aerodynamic model: drag coefficient C_d. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_coefficient: Option<f64>,
    /// Aerodynamic model: lift coefficient C_l. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_coefficient: Option<f64>,
    /// Viscosity k_f, kg/s. Default 0 (no wind force).
    #[serde(default)]
    pub viscosity: f64,
    /// Fluid velocity at t = 0, m/s. Default (0, 0, 0).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Gusts: a seeded random walk of the fluid velocity. Default: steady.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gusts: Option<GustSpec>,
}

/// The wind models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindModelName {
    /// The report's: `k_f [n . (u - v)] n` per particle.
    #[default]
    Viscous,
    /// Drag and lift per triangle on the relative wind.
    Aerodynamic,
}

impl WindModelName {
    /// Whether this is the default (viscous) model.
    pub fn is_viscous(&self) -> bool {
        *self == WindModelName::Viscous
    }
}

/// Random-walk gusts (docs/model.md section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GustSpec {
    /// The walk moves every this many steps.
    pub every_steps: u64,
    /// Size of one move per component, m/s.
    pub step: [f64; 3],
    /// Symmetric bound per component: `|u_c| <= max_c`, m/s.
    pub max: [f64; 3],
}

/// Pinned particles: a preset, explicit `(i, j)` points, or both (their union).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinSpec {
    /// A named set of particles. Default none.
    #[serde(default)]
    pub preset: PinPreset,
    /// Explicit `[i, j]` grid points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<[u32; 2]>,
    /// Meshes: vertex indices.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vertices: Vec<u32>,
    /// Meshes: every vertex of these named groups (OBJ `g`/`o`, glTF mesh
    /// names, a builtin shape's groups, or the spec's `mesh.groups`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub groups: Vec<String>,
    /// Meshes: every vertex inside this axis-aligned box (at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside_box: Option<PinBox>,
    /// Meshes: every vertex inside this sphere (at t = 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside_sphere: Option<PinSphere>,
}

/// An axis-aligned box of pinned vertices, corners `min` and `max` (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// A sphere of pinned vertices: `center` (m) and `radius` (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinSphere {
    pub center: [f64; 3],
    pub radius: f64,
}

/// Named pin sets. "Top" is row `j = 0`: the upper edge of a vertical cloth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PinPreset {
    #[default]
    None,
    /// The whole row `j = 0`.
    TopEdge,
    /// `(0, 0)` and `(nx - 1, 0)`.
    TopCorners,
    /// The whole column `i = 0` (a flag on its pole).
    LeftEdge,
    /// `(0, 0)` and `(0, ny - 1)`.
    LeftCorners,
    /// All four corners.
    Corners,
    /// The particle nearest the centre.
    Center,
}

/// Time integration method and step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    /// Default beeman.
    #[serde(default)]
    pub method: Method,
    /// Time step, s. Default 1e-5.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Implicit Euler only: the conjugate gradient solve of a step stops
    /// once the preconditioned residual is this fraction of the right-hand
    /// side's, `|r|_P <= tol |b|_P`. Above 0, below 1. Default 1e-6.
    #[serde(default = "default_cg_tolerance")]
    pub cg_tolerance: f64,
    /// Implicit Euler only: most conjugate gradient iterations per step
    /// (the step then takes the solution so far). 1 to 100 000. Default 1000.
    #[serde(default = "default_cg_max_iterations")]
    pub cg_max_iterations: u32,
}

impl Default for IntegratorSpec {
    fn default() -> Self {
        Self {
            method: Method::default(),
            dt: default_dt(),
            cg_tolerance: default_cg_tolerance(),
            cg_max_iterations: default_cg_max_iterations(),
        }
    }
}

/// The integrators telar offers (see `cloth::integrators`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    #[default]
    Beeman,
    SymplecticEuler,
    VelocityVerlet,
    Rk4,
    /// Linearised backward Euler after Baraff & Witkin (1998).
    ImplicitEuler,
    /// Linearised BDF2 after Choi & Ko (2002).
    Bdf2,
}

impl Method {
    /// Every method, in a fixed order.
    pub const ALL: [Method; 6] = [
        Method::Beeman,
        Method::SymplecticEuler,
        Method::VelocityVerlet,
        Method::Rk4,
        Method::ImplicitEuler,
        Method::Bdf2,
    ];

    /// The method a spec names, or an error that lists the names.
    pub fn from_name(name: &str) -> Result<Method, String> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown integrator {name:?}; expected one of {}",
                    Method::ALL.map(|m| m.name()).join(", ")
                )
            })
    }

    /// The name used in specs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Beeman => "beeman",
            Method::SymplecticEuler => "symplectic_euler",
            Method::VelocityVerlet => "velocity_verlet",
            Method::Rk4 => "rk4",
            Method::ImplicitEuler => "implicit_euler",
            Method::Bdf2 => "bdf2",
        }
    }

    /// Whether the method solves a system per step (no explicit step bound).
    pub fn is_implicit(self) -> bool {
        matches!(self, Method::ImplicitEuler | Method::Bdf2)
    }
}

/// Run length, recording and stopping rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Simulated time to run, s. Default 1.
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Simulated time between recorded frames, s. Default 0.01.
    #[serde(default = "default_record_interval")]
    pub record_interval: f64,
    /// End the run once the cloth is at rest. Default false.
    #[serde(default)]
    pub stop_at_rest: bool,
    /// What "at rest" means.
    #[serde(default)]
    pub rest: RestSpec,
    /// A spring longer than this many times its rest length means the run
    /// has diverged. Default 1000.
    #[serde(default = "default_divergence_stretch")]
    pub divergence_stretch: f64,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            duration: default_duration(),
            record_interval: default_record_interval(),
            stop_at_rest: false,
            rest: RestSpec::default(),
            divergence_stretch: default_divergence_stretch(),
        }
    }
}

/// Rest: over a window of recorded steps the kinetic energy per particle
/// stays below `kinetic_per_particle` and the gravitational energy changes by
/// less than `gravity_change` (relative to its magnitude).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestSpec {
    /// J per particle. Default 1e-5.
    #[serde(default = "default_rest_kinetic")]
    pub kinetic_per_particle: f64,
    /// Relative change of gravitational energy over the window. Default 1e-4.
    #[serde(default = "default_rest_gravity")]
    pub gravity_change: f64,
    /// Window length, s. Default 0.2.
    #[serde(default = "default_rest_window")]
    pub window: f64,
}

impl Default for RestSpec {
    fn default() -> Self {
        Self {
            kinetic_per_particle: default_rest_kinetic(),
            gravity_change: default_rest_gravity(),
            window: default_rest_window(),
        }
    }
}

fn default_true() -> bool {
    true
}
fn default_tau() -> f64 {
    0.1
}
fn default_limit_iterations() -> u32 {
    30
}
fn default_mass() -> f64 {
    1.0
}
fn default_gravity() -> [f64; 3] {
    [0.0, -9.8, 0.0]
}
fn default_spacing() -> f64 {
    0.1
}
fn default_topology() -> u32 {
    8
}
fn default_dt() -> f64 {
    1e-5
}
fn default_cg_tolerance() -> f64 {
    1e-6
}
fn default_cg_max_iterations() -> u32 {
    1000
}
fn default_duration() -> f64 {
    1.0
}
fn default_record_interval() -> f64 {
    0.01
}
fn default_divergence_stretch() -> f64 {
    1000.0
}
fn default_rest_kinetic() -> f64 {
    1e-5
}
fn default_rest_gravity() -> f64 {
    1e-4
}
fn default_rest_window() -> f64 {
    0.2
}

impl ClothSpec {
    /// A small, valid spec: 15 x 15, K = 10 000, two top corners pinned,
    /// hanging vertically. A starting point for tests and examples.
    pub fn example() -> Self {
        Self {
            version: SPEC_VERSION,
            grid: GridSpec {
                nx: 15,
                ny: 15,
                spacing: 0.1,
                orientation: Orientation::Vertical,
            },
            particle_mass: 1.0,
            springs: SpringSpec {
                topology: 8,
                stiffness: 10_000.0,
                structural: None,
                shear: None,
                bend: None,
                damper: 0.0,
            },
            gravity: default_gravity(),
            damping: 0.99,
            wind: WindSpec::default(),
            mesh: None,
            pins: PinSpec {
                preset: PinPreset::TopCorners,
                ..PinSpec::default()
            },
            integrator: IntegratorSpec::default(),
            run: RunSpec::default(),
            seed: 1,
            obstacles: Vec::new(),
            self_collision: None,
            strain_limit: None,
            tearing: None,
        }
    }
}
