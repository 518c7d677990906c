//! Validation: a [`ClothSpec`] becomes typed [`Params`] or a [`SpecError`]
//! naming each offending field path, the value and the rule.
//!
//! Limits are explicit constants so that the CLI, the server and `docs/spec.md`
//! all say the same thing.

use nalgebra::Vector3;

use super::checker::Checker;
pub use super::checker::{FieldError, MAX_MAGNITUDE, SpecError};
use super::contact::ContactParams;
use super::shape::Surface;
use super::spec::{ClothSpec, Method, Orientation};
pub use super::stability::{StableDt, stable_dt};
use super::stability::{mesh_stiffness, stable_dt_of};

/// Largest number of particles along one side of the grid.
pub const MAX_SIDE: u32 = 2048;
/// Largest number of particles in one cloth.
pub const MAX_PARTICLES: u64 = 1 << 20;
/// Largest number of time steps in one run.
pub const MAX_STEPS: u64 = 10_000_000_000;
/// Largest number of recorded frames in one run.
pub const MAX_FRAMES: u64 = 100_000;
/// Largest step of the implicit integrators, s. Implicit Euler and BDF2
/// are stable at any step; past this a step no longer resolves the swing of a cloth of
/// ordinary size (a pendulum of 1 m swings with a period of 2 s).
pub const MAX_IMPLICIT_DT: f64 = 0.1;
/// Most conjugate gradient iterations per implicit step.
pub const MAX_CG_ITERATIONS: u32 = 100_000;

/// Spring topology by neighbour count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    /// Structural only.
    Four,
    /// Structural and shear (the report's default).
    Eight,
    /// Structural, shear and bend.
    Twelve,
}

impl Topology {
    /// Neighbours per interior particle.
    pub fn neighbours(self) -> u32 {
        match self {
            Topology::Four => 4,
            Topology::Eight => 8,
            Topology::Twelve => 12,
        }
    }
}

/// Stiffness per spring family, N/m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FamilyStiffness {
    pub structural: f64,
    pub shear: f64,
    pub bend: f64,
}

/// Checked gust parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gusts {
    pub every_steps: u64,
    pub step: Vector3<f64>,
    pub max: Vector3<f64>,
}

/// Largest strain limit `tau` of Provot's constraint.
pub const MAX_TAU: f64 = 10.0;
/// Most sweeps of the strain limit per step.
pub const MAX_LIMIT_ITERATIONS: u32 = 1000;
/// Largest breaking strain of tearing.
pub const MAX_TEAR_STRAIN: f64 = 100.0;
/// Default air density of the aerodynamic wind, kg/m³ (air at 20 °C).
pub const DEFAULT_AIR_DENSITY: f64 = 1.2;
/// Default drag coefficient of the aerodynamic wind (a flat plate face on
/// has about 1.2).
pub const DEFAULT_DRAG_COEFFICIENT: f64 = 1.0;
/// Default lift coefficient of the aerodynamic wind.
pub const DEFAULT_LIFT_COEFFICIENT: f64 = 1.0;
/// Largest aerodynamic coefficient or air density accepted.
pub const MAX_AERO: f64 = 1e3;

/// Checked strain limit (Provot's deformation constraint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrainLimit {
    /// Largest strain per family, `[structural, shear, bend]` (see `Family::index`).
    pub tau: [f64; 3],
    /// Most sweeps over the springs per step.
    pub iterations: u32,
}

/// Checked tearing thresholds: breaking strain per family, `[structural,
/// shear, bend]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tearing {
    pub strain: [f64; 3],
}

/// Which wind model acts, with its constants.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum WindModel {
    /// The report's `k_f [n . (u - v)] n` (its `k_f` is `Params::viscosity`).
    #[default]
    Viscous,
    /// Per-triangle drag and lift (`forces::aero`).
    Aerodynamic(Aero),
}

/// Constants of the aerodynamic wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aero {
    /// kg/m³.
    pub air_density: f64,
    pub drag: f64,
    pub lift: f64,
}

/// Checked rest criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rest {
    /// Kinetic energy per particle below which the cloth may be at rest, J.
    pub kinetic_per_particle: f64,
    /// Largest relative change of gravitational energy over the window.
    pub gravity_change: f64,
    /// Window length in recorded frames (at least 1).
    pub window_frames: usize,
}

/// Typed, checked simulation parameters. Built only by [`Params::from_spec`].
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub nx: usize,
    pub ny: usize,
    pub spacing: f64,
    pub orientation: Orientation,
    pub mass: f64,
    pub topology: Topology,
    pub stiffness: FamilyStiffness,
    pub damper: f64,
    pub gravity: Vector3<f64>,
    pub damping: f64,
    pub viscosity: f64,
    pub wind_velocity: Vector3<f64>,
    pub gusts: Option<Gusts>,
    /// Flat indices `j * nx + i` of pinned particles, sorted, unique.
    pub pins: Vec<usize>,
    pub method: Method,
    pub dt: f64,
    /// Relative tolerance of the implicit step's conjugate gradient solve.
    pub cg_tolerance: f64,
    /// Iteration cap of that solve.
    pub cg_max_iterations: u32,
    /// Total steps of the run.
    pub steps: u64,
    /// Steps between recorded frames.
    pub record_every: u64,
    pub stop_at_rest: bool,
    pub rest: Rest,
    pub divergence_stretch: f64,
    pub seed: u64,
    /// Obstacles and self-collision (`cloth::contact`).
    pub contact: ContactParams,
    /// Provot's deformation constraint, when on.
    pub strain_limit: Option<StrainLimit>,
    /// Breaking strains, when tearing is on.
    pub tearing: Option<Tearing>,
    /// The wind model.
    pub wind_model: WindModel,
    /// The triangle mesh, when the cloth is one (`nx` is then its vertex
    /// count and `ny` 1; `spacing` its shortest edge).
    pub surface: Option<Surface>,
}

impl Params {
    /// Particle count.
    pub fn particles(&self) -> usize {
        self.nx * self.ny
    }

    /// The cloth's largest side at rest, m: the grid's, or the largest
    /// side of a mesh's bounding box.
    pub fn extent(&self) -> f64 {
        match &self.surface {
            Some(s) => (0..3)
                .map(|c| {
                    let (lo, hi) = s
                        .vertices
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                            (l.min(v[c]), h.max(v[c]))
                        });
                    hi - lo
                })
                .fold(0.0, f64::max),
            None => self.spacing * (self.nx.max(self.ny) - 1) as f64,
        }
    }

    /// Each particle's mass, kg: `mass` for all, or a mesh's lumped masses.
    pub fn masses(&self) -> Vec<f64> {
        match self.surface.as_ref().and_then(|s| s.masses.clone()) {
            Some(m) => m,
            None => vec![self.mass; self.particles()],
        }
    }

    /// The explicit stability bound of this cloth and integrator.
    pub fn stable_dt(&self) -> StableDt {
        if let Some(surface) = &self.surface {
            let links = mesh_links(surface, self.stiffness);
            let (k_max, most) = mesh_stiffness(&links, &self.masses(), self.mass);
            return stable_dt_of(
                self.method,
                k_max,
                most,
                self.damper,
                self.damping + self.viscosity,
                self.mass,
            );
        }
        stable_dt(
            self.method,
            self.nx,
            self.ny,
            self.topology,
            self.stiffness,
            self.damper,
            self.damping + self.viscosity,
            self.mass,
        )
    }

    /// Validate a spec.
    pub fn from_spec(spec: &ClothSpec) -> Result<Params, SpecError> {
        let mut c = Checker::default();
        c.version(spec.version);
        let surface = match (&spec.mesh, spec.grid.is_unset()) {
            (Some(_), false) => {
                c.fail(
                    "grid",
                    "and mesh are both given: a cloth is one or the other",
                );
                None
            }
            (Some(m), true) => c.surface(m),
            (None, true) => {
                c.fail("grid", "is missing: give a grid (nx, ny) or a mesh");
                None
            }
            (None, false) => {
                c.grid(&spec.grid);
                None
            }
        };
        c.positive("particle_mass", spec.particle_mass);
        let s = &spec.springs;
        let topology = c.springs(s);
        c.vector("gravity", spec.gravity);
        c.non_negative("damping", spec.damping);
        let w = &spec.wind;
        c.non_negative("wind.viscosity", w.viscosity);
        c.vector("wind.velocity", w.velocity);
        let gusts = w.gusts.as_ref().map(|gs| c.gusts(gs, w.velocity));
        let wind_model = c.wind_model(w);
        let strain_limit = spec.strain_limit.as_ref().and_then(|l| c.strain_limit(l));
        let tearing = spec.tearing.as_ref().and_then(|t| c.tearing(t));
        let it = &spec.integrator;
        c.integrator(it);
        let r = &spec.run;
        c.run(r);
        let g = &spec.grid;
        let (nx, ny) = match &surface {
            Some(s) => (s.vertices.len(), 1),
            None => (g.nx as usize, g.ny as usize),
        };
        let pins = if let Some(s) = &surface {
            c.mesh_pins(&spec.pins, s)
        } else if spec.mesh.is_none() && c.ok_at("grid") && c.ok_at("grid.nx") && c.ok_at("grid.ny")
        {
            c.pins(spec, nx, ny)
        } else {
            Vec::new()
        };
        let stiffness = FamilyStiffness {
            structural: s.structural.unwrap_or(s.stiffness),
            shear: s.shear.unwrap_or(s.stiffness),
            bend: s.bend.unwrap_or(s.stiffness),
        };
        let spacing = match &surface {
            Some(surface) => shortest_edge(surface),
            None => g.spacing,
        };
        let dt = it.dt;
        let (steps, record_every, window_frames) = c.time(spec);
        match &surface {
            Some(surface) => {
                let masses = surface
                    .masses
                    .clone()
                    .unwrap_or_else(|| vec![spec.particle_mass; nx]);
                c.mesh_stability(spec, &mesh_links(surface, stiffness), &masses);
            }
            None if spec.mesh.is_none() => c.stability(spec, topology),
            None => {}
        }
        let valid = |field: &str, v: f64| c.ok_at(field).then_some(v);
        let (dt_ok, mass_ok, spacing_ok) = (
            valid("integrator.dt", dt),
            valid("particle_mass", spec.particle_mass),
            if surface.is_some() || spec.mesh.is_none() {
                valid("grid.spacing", spacing)
            } else {
                None
            },
        );
        let contact =
            super::contact::contact_check::check(&mut c, spec, dt_ok, mass_ok, spacing_ok);
        if !c.errors.is_empty() {
            return Err(SpecError {
                errors: c.errors,
                syntax: false,
            });
        }
        Ok(Params {
            nx,
            ny,
            spacing,
            orientation: g.orientation,
            // An areal density's lightest vertex: the bounds that take one
            // mass are then on the safe side.
            mass: surface
                .as_ref()
                .and_then(|s| s.masses.as_ref())
                .map_or(spec.particle_mass, |m| {
                    m.iter().copied().fold(f64::INFINITY, f64::min)
                }),
            topology: topology.unwrap_or(Topology::Eight),
            stiffness,
            damper: s.damper,
            gravity: Vector3::from(spec.gravity),
            damping: spec.damping,
            viscosity: w.viscosity,
            wind_velocity: Vector3::from(w.velocity),
            gusts: gusts.flatten(),
            pins,
            method: spec.integrator.method,
            dt,
            cg_tolerance: it.cg_tolerance,
            cg_max_iterations: it.cg_max_iterations,
            steps,
            record_every,
            stop_at_rest: r.stop_at_rest,
            rest: Rest {
                kinetic_per_particle: r.rest.kinetic_per_particle,
                gravity_change: r.rest.gravity_change,
                window_frames,
            },
            divergence_stretch: r.divergence_stretch,
            seed: spec.seed,
            contact,
            strain_limit,
            tearing,
            wind_model,
            surface,
        })
    }
}

/// Each spring of a mesh as `(a, b, K)`.
pub fn mesh_links(surface: &Surface, k: FamilyStiffness) -> Vec<(u32, u32, f64)> {
    let by_family = [k.structural, k.shear, k.bend];
    surface
        .links
        .iter()
        .map(|l| (l.a, l.b, by_family[l.family]))
        .collect()
}

/// The shortest spring of a mesh, m.
fn shortest_edge(surface: &Surface) -> f64 {
    let v = &surface.vertices;
    surface
        .links
        .iter()
        .map(|l| {
            let (a, b) = (v[l.a as usize], v[l.b as usize]);
            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}
