//! Validation: a [`ClothSpec`] becomes typed [`Params`] or a [`SpecError`]
//! naming each offending field path, the value and the rule.
//!
//! Limits are explicit constants so that the CLI, the server and `docs/spec.md`
//! all say the same thing.

use nalgebra::Vector3;

use super::checker::Checker;
pub use super::checker::{FieldError, MAX_MAGNITUDE, SpecError};
use super::contact::ContactParams;
use super::spec::{
    ClothSpec, GustSpec, Method, Orientation, PinPreset, SPEC_VERSION, StrainLimitSpec,
    TearingSpec, WindModelName, WindSpec,
};
pub use super::stability::{StableDt, stable_dt};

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
}

impl Params {
    /// Particle count.
    pub fn particles(&self) -> usize {
        self.nx * self.ny
    }

    /// The explicit stability bound of this cloth and integrator.
    pub fn stable_dt(&self) -> StableDt {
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
        if spec.version != SPEC_VERSION {
            c.fail(
                "version",
                format!("must be {SPEC_VERSION}, got {}", spec.version),
            );
        }
        let g = &spec.grid;
        c.int_range("grid.nx", u64::from(g.nx), 1, u64::from(MAX_SIDE));
        c.int_range("grid.ny", u64::from(g.ny), 1, u64::from(MAX_SIDE));
        let particles = u64::from(g.nx) * u64::from(g.ny);
        if c.ok_at("grid.nx") && c.ok_at("grid.ny") {
            if particles < 2 {
                c.fail("grid", "needs at least 2 particles, got 1");
            } else if particles > MAX_PARTICLES {
                c.fail(
                    "grid",
                    format!(
                        "nx * ny must be at most {MAX_PARTICLES}, got {} x {} = {particles}",
                        g.nx, g.ny
                    ),
                );
            }
        }
        c.positive("grid.spacing", g.spacing);
        c.positive("particle_mass", spec.particle_mass);
        let s = &spec.springs;
        let topology = match s.topology {
            4 => Some(Topology::Four),
            8 => Some(Topology::Eight),
            12 => Some(Topology::Twelve),
            other => {
                c.fail(
                    "springs.topology",
                    format!("must be 4, 8 or 12, got {other}"),
                );
                None
            }
        };
        c.positive("springs.stiffness", s.stiffness);
        for (name, value) in [
            ("springs.structural", s.structural),
            ("springs.shear", s.shear),
            ("springs.bend", s.bend),
        ] {
            if let Some(v) = value {
                c.positive(name, v);
            }
        }
        c.non_negative("springs.damper", s.damper);
        c.vector("gravity", spec.gravity);
        c.non_negative("damping", spec.damping);
        let w = &spec.wind;
        c.non_negative("wind.viscosity", w.viscosity);
        c.vector("wind.velocity", w.velocity);
        let gusts = w.gusts.as_ref().map(|gs| c.gusts(gs, w.velocity));
        let wind_model = c.wind_model(w);
        let strain_limit = spec.strain_limit.as_ref().and_then(|l| c.strain_limit(l));
        let tearing = spec.tearing.as_ref().and_then(|t| c.tearing(t));
        c.positive("integrator.dt", spec.integrator.dt);
        let it = &spec.integrator;
        if !(it.cg_tolerance.is_finite() && it.cg_tolerance > 0.0 && it.cg_tolerance < 1.0) {
            c.fail(
                "integrator.cg_tolerance",
                format!(
                    "must be a number above 0 and below 1, got {}",
                    it.cg_tolerance
                ),
            );
        }
        c.int_range(
            "integrator.cg_max_iterations",
            u64::from(it.cg_max_iterations),
            1,
            u64::from(MAX_CG_ITERATIONS),
        );
        let r = &spec.run;
        c.positive("run.duration", r.duration);
        c.positive("run.record_interval", r.record_interval);
        c.positive("run.rest.kinetic_per_particle", r.rest.kinetic_per_particle);
        c.positive("run.rest.gravity_change", r.rest.gravity_change);
        c.positive("run.rest.window", r.rest.window);
        if !(r.divergence_stretch.is_finite() && r.divergence_stretch > 1.0) {
            c.fail(
                "run.divergence_stretch",
                format!(
                    "must be a finite number above 1, got {}",
                    r.divergence_stretch
                ),
            );
        }

        let nx = g.nx as usize;
        let ny = g.ny as usize;
        let pins = if c.ok_at("grid") && c.ok_at("grid.nx") && c.ok_at("grid.ny") {
            c.pins(spec, nx, ny)
        } else {
            Vec::new()
        };

        // Time: steps and frames, then explicit stability.
        let dt = spec.integrator.dt;
        let mut steps = 0;
        let mut record_every = 1;
        if c.ok_at("integrator.dt") && c.ok_at("run.duration") {
            let exact = r.duration / dt;
            if exact > MAX_STEPS as f64 {
                c.fail(
                    "run.duration",
                    format!(
                        "needs {exact:.3e} steps at dt = {dt:e} s, more than the limit of {MAX_STEPS:e}"
                    ),
                );
            } else {
                steps = (exact.round() as u64).max(1);
            }
        }
        if c.ok_at("integrator.dt") && c.ok_at("run.record_interval") {
            if r.record_interval < dt {
                c.fail(
                    "run.record_interval",
                    format!(
                        "must be at least integrator.dt = {dt:e} s, got {:e}",
                        r.record_interval
                    ),
                );
            } else {
                record_every = ((r.record_interval / dt).round() as u64).max(1);
                let frames = steps / record_every + 1;
                if frames > MAX_FRAMES {
                    c.fail(
                        "run.record_interval",
                        format!(
                            "records {frames} frames over run.duration = {} s, more than the limit of {MAX_FRAMES}",
                            r.duration
                        ),
                    );
                }
            }
        }
        let mut window_frames = 1;
        if c.ok_at("run.rest.window") && c.ok_at("run.record_interval") {
            window_frames = ((r.rest.window / r.record_interval).round() as usize).max(1);
        }
        let stability_inputs = [
            "grid",
            "particle_mass",
            "springs",
            "damping",
            "wind.viscosity",
            "integrator.dt",
        ];
        if stability_inputs.iter().all(|f| c.ok_at(f)) {
            let stiffness = FamilyStiffness {
                structural: s.structural.unwrap_or(s.stiffness),
                shear: s.shear.unwrap_or(s.stiffness),
                bend: s.bend.unwrap_or(s.stiffness),
            };
            let topology = topology.unwrap_or(Topology::Eight);
            let bound = stable_dt(
                spec.integrator.method,
                nx,
                ny,
                topology,
                stiffness,
                s.damper,
                spec.damping + w.viscosity,
                spec.particle_mass,
            );
            if dt > bound.dt_max {
                c.fail(
                    "integrator.dt",
                    format!(
                        "must be at most {:.4e} s for {} ({}), got {dt:e}",
                        bound.dt_max,
                        spec.integrator.method.name(),
                        bound.explain
                    ),
                );
            }
        }
        let valid = |field: &str, v: f64| c.ok_at(field).then_some(v);
        let (dt_ok, mass_ok, spacing_ok) = (
            valid("integrator.dt", dt),
            valid("particle_mass", spec.particle_mass),
            valid("grid.spacing", g.spacing),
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
            spacing: g.spacing,
            orientation: g.orientation,
            mass: spec.particle_mass,
            topology: topology.unwrap_or(Topology::Eight),
            stiffness: FamilyStiffness {
                structural: s.structural.unwrap_or(s.stiffness),
                shear: s.shear.unwrap_or(s.stiffness),
                bend: s.bend.unwrap_or(s.stiffness),
            },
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
        })
    }
}

/// The checks of single spec sections.
impl Checker {
    fn gusts(&mut self, gs: &GustSpec, velocity: [f64; 3]) -> Option<Gusts> {
        let before = self.errors.len();
        if gs.every_steps == 0 {
            self.fail("wind.gusts.every_steps", "must be at least 1, got 0");
        }
        for (axis, ((&step, &m), &u)) in gs.step.iter().zip(&gs.max).zip(&velocity).enumerate() {
            self.non_negative(&format!("wind.gusts.step[{axis}]"), step);
            self.non_negative(&format!("wind.gusts.max[{axis}]"), m);
            if u.is_finite() && m.is_finite() && u.abs() > m {
                self.fail(
                    format!("wind.velocity[{axis}]"),
                    format!("must lie within +-wind.gusts.max[{axis}] = {m}, got {u}"),
                );
            }
        }
        (self.errors.len() == before).then(|| Gusts {
            every_steps: gs.every_steps,
            step: Vector3::from(gs.step),
            max: Vector3::from(gs.max),
        })
    }

    fn strain_limit(&mut self, l: &StrainLimitSpec) -> Option<StrainLimit> {
        let before = self.errors.len();
        for (name, tau) in [
            ("strain_limit.structural", l.structural),
            ("strain_limit.shear", l.shear),
            ("strain_limit.bend", l.bend),
        ] {
            self.in_range(name, tau, MAX_TAU);
        }
        self.int_range(
            "strain_limit.iterations",
            u64::from(l.iterations),
            1,
            u64::from(MAX_LIMIT_ITERATIONS),
        );
        (self.errors.len() == before && l.enabled).then_some(StrainLimit {
            tau: [l.structural, l.shear, l.bend],
            iterations: l.iterations,
        })
    }

    fn tearing(&mut self, t: &TearingSpec) -> Option<Tearing> {
        let before = self.errors.len();
        self.in_range("tearing.strain", t.strain, MAX_TEAR_STRAIN);
        let mut strain = [t.strain; 3];
        for (n, (name, value)) in [
            ("tearing.structural", t.structural),
            ("tearing.shear", t.shear),
            ("tearing.bend", t.bend),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(v) = value {
                self.in_range(name, v, MAX_TEAR_STRAIN);
                strain[n] = v;
            }
        }
        (self.errors.len() == before).then_some(Tearing { strain })
    }

    fn wind_model(&mut self, w: &WindSpec) -> WindModel {
        let aero_fields = [
            ("wind.air_density", w.air_density),
            ("wind.drag_coefficient", w.drag_coefficient),
            ("wind.lift_coefficient", w.lift_coefficient),
        ];
        match w.model {
            WindModelName::Viscous => {
                for (name, value) in aero_fields {
                    if value.is_some() {
                        self.fail(
                            name,
                            "belongs to the aerodynamic model; set wind.model to \"aerodynamic\" or leave it out",
                        );
                    }
                }
                WindModel::Viscous
            }
            WindModelName::Aerodynamic => {
                if w.viscosity != 0.0 {
                    self.fail(
                        "wind.viscosity",
                        format!(
                            "belongs to the viscous model and must be 0 (or left out) with wind.model = \"aerodynamic\", got {}",
                            w.viscosity
                        ),
                    );
                }
                let air_density = w.air_density.unwrap_or(DEFAULT_AIR_DENSITY);
                self.in_range("wind.air_density", air_density, MAX_AERO);
                let drag = w.drag_coefficient.unwrap_or(DEFAULT_DRAG_COEFFICIENT);
                let lift = w.lift_coefficient.unwrap_or(DEFAULT_LIFT_COEFFICIENT);
                for (name, value) in [
                    ("wind.drag_coefficient", drag),
                    ("wind.lift_coefficient", lift),
                ] {
                    if !value.is_finite() {
                        self.fail(name, format!("must be a finite number, got {value}"));
                    } else if !(0.0..=MAX_AERO).contains(&value) {
                        self.fail(
                            name,
                            format!("must be between 0 and {MAX_AERO}, got {value}"),
                        );
                    }
                }
                WindModel::Aerodynamic(Aero {
                    air_density,
                    drag,
                    lift,
                })
            }
        }
    }

    fn pins(&mut self, spec: &ClothSpec, nx: usize, ny: usize) -> Vec<usize> {
        let flat = |i: usize, j: usize| j * nx + i;
        let mut pins: Vec<usize> = match spec.pins.preset {
            PinPreset::None => Vec::new(),
            PinPreset::TopEdge => (0..nx).map(|i| flat(i, 0)).collect(),
            PinPreset::TopCorners => vec![flat(0, 0), flat(nx - 1, 0)],
            PinPreset::LeftEdge => (0..ny).map(|j| flat(0, j)).collect(),
            PinPreset::LeftCorners => vec![flat(0, 0), flat(0, ny - 1)],
            PinPreset::Corners => vec![
                flat(0, 0),
                flat(nx - 1, 0),
                flat(0, ny - 1),
                flat(nx - 1, ny - 1),
            ],
            PinPreset::Center => vec![flat(nx / 2, ny / 2)],
        };
        for (k, &[i, j]) in spec.pins.points.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            if i >= nx || j >= ny {
                self.fail(
                    format!("pins.points[{k}]"),
                    format!(
                        "({i}, {j}) is outside the {nx} x {ny} grid (0 <= i < {nx}, 0 <= j < {ny})"
                    ),
                );
            } else {
                pins.push(flat(i, j));
            }
        }
        pins.sort_unstable();
        pins.dedup();
        pins
    }
}
