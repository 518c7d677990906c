//! Validation of a spec, one check per section: each records its errors
//! on the [`Checker`], naming the field, and returns what it made of the
//! section. `Params::from_spec` (`params.rs`) calls them in the spec's
//! order and assembles the checked [`Params`](super::Params).

use nalgebra::Vector3;

use super::checker::Checker;
use super::params::{
    Aero, DEFAULT_AIR_DENSITY, DEFAULT_DRAG_COEFFICIENT, DEFAULT_LIFT_COEFFICIENT, FamilyStiffness,
    Gusts, MAX_AERO, MAX_CG_ITERATIONS, MAX_FRAMES, MAX_LIMIT_ITERATIONS, MAX_PARTICLES, MAX_SIDE,
    MAX_STEPS, MAX_TAU, MAX_TEAR_STRAIN, StableDt, StrainLimit, Tearing, Topology, WindModel,
    stable_dt,
};
use super::shape::Surface;
use super::spec::{
    ClothSpec, GridSpec, GustSpec, IntegratorSpec, PinPreset, PinSpec, RunSpec, SPEC_VERSION,
    SpringSpec, StrainLimitSpec, TearingSpec, WindModelName, WindSpec,
};
use super::stability::{mesh_stiffness, stable_dt_of};

impl Checker {
    /// `version`: the one this build reads.
    pub(crate) fn version(&mut self, version: u32) {
        if version != SPEC_VERSION {
            self.fail(
                "version",
                format!("must be {SPEC_VERSION}, got {}", version),
            );
        }
    }

    /// `grid`: sides in range, at least 2 and at most `MAX_PARTICLES`
    /// particles, a positive spacing.
    pub(crate) fn grid(&mut self, g: &GridSpec) {
        self.int_range("grid.nx", u64::from(g.nx), 1, u64::from(MAX_SIDE));
        self.int_range("grid.ny", u64::from(g.ny), 1, u64::from(MAX_SIDE));
        let particles = u64::from(g.nx) * u64::from(g.ny);
        if self.ok_at("grid.nx") && self.ok_at("grid.ny") {
            if particles < 2 {
                self.fail("grid", "needs at least 2 particles, got 1");
            } else if particles > MAX_PARTICLES {
                self.fail(
                    "grid",
                    format!(
                        "nx * ny must be at most {MAX_PARTICLES}, got {} x {} = {particles}",
                        g.nx, g.ny
                    ),
                );
            }
        }
        self.positive("grid.spacing", g.spacing);
    }

    /// `springs`: the topology (if valid), positive stiffnesses, a
    /// non-negative damper.
    pub(crate) fn springs(&mut self, s: &SpringSpec) -> Option<Topology> {
        let topology = match s.topology {
            4 => Some(Topology::Four),
            8 => Some(Topology::Eight),
            12 => Some(Topology::Twelve),
            other => {
                self.fail(
                    "springs.topology",
                    format!("must be 4, 8 or 12, got {other}"),
                );
                None
            }
        };
        self.positive("springs.stiffness", s.stiffness);
        for (name, value) in [
            ("springs.structural", s.structural),
            ("springs.shear", s.shear),
            ("springs.bend", s.bend),
        ] {
            if let Some(v) = value {
                self.positive(name, v);
            }
        }
        self.non_negative("springs.damper", s.damper);
        topology
    }

    /// `integrator`: a positive step, the conjugate gradient's tolerance
    /// and iteration cap.
    pub(crate) fn integrator(&mut self, it: &IntegratorSpec) {
        self.positive("integrator.dt", it.dt);
        if !(it.cg_tolerance.is_finite() && it.cg_tolerance > 0.0 && it.cg_tolerance < 1.0) {
            self.fail(
                "integrator.cg_tolerance",
                format!(
                    "must be a number above 0 and below 1, got {}",
                    it.cg_tolerance
                ),
            );
        }
        self.int_range(
            "integrator.cg_max_iterations",
            u64::from(it.cg_max_iterations),
            1,
            u64::from(MAX_CG_ITERATIONS),
        );
    }

    /// `run`: positive durations and rest thresholds, a divergence stretch
    /// above 1.
    pub(crate) fn run(&mut self, r: &RunSpec) {
        self.positive("run.duration", r.duration);
        self.positive("run.record_interval", r.record_interval);
        self.positive("run.rest.kinetic_per_particle", r.rest.kinetic_per_particle);
        self.positive("run.rest.gravity_change", r.rest.gravity_change);
        self.positive("run.rest.window", r.rest.window);
        if !(r.divergence_stretch.is_finite() && r.divergence_stretch > 1.0) {
            self.fail(
                "run.divergence_stretch",
                format!(
                    "must be a finite number above 1, got {}",
                    r.divergence_stretch
                ),
            );
        }
    }

    /// Steps, steps between records and frames in the rest window, within
    /// `MAX_STEPS` and `MAX_FRAMES` (ones where the inputs are invalid).
    pub(crate) fn time(&mut self, spec: &ClothSpec) -> (u64, u64, usize) {
        let r = &spec.run;
        let dt = spec.integrator.dt;
        let mut steps = 0;
        let mut record_every = 1;
        if self.ok_at("integrator.dt") && self.ok_at("run.duration") {
            let exact = r.duration / dt;
            if exact > MAX_STEPS as f64 {
                self.fail(
                    "run.duration",
                    format!(
                        "needs {exact:.3e} steps at dt = {dt:e} s, more than the limit of {MAX_STEPS:e}"
                    ),
                );
            } else {
                steps = (exact.round() as u64).max(1);
            }
        }
        if self.ok_at("integrator.dt") && self.ok_at("run.record_interval") {
            if r.record_interval < dt {
                self.fail(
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
                    self.fail(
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
        if self.ok_at("run.rest.window") && self.ok_at("run.record_interval") {
            window_frames = ((r.rest.window / r.record_interval).round() as usize).max(1);
        }
        (steps, record_every, window_frames)
    }

    /// An explicit method's step under its stability bound, once every
    /// input of the bound is valid.
    pub(crate) fn stability(&mut self, spec: &ClothSpec, topology: Option<Topology>) {
        let (s, w) = (&spec.springs, &spec.wind);
        let (nx, ny) = (spec.grid.nx as usize, spec.grid.ny as usize);
        let stability_inputs = [
            "grid",
            "particle_mass",
            "springs",
            "damping",
            "wind.viscosity",
            "integrator.dt",
        ];
        if stability_inputs.iter().all(|f| self.ok_at(f)) {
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
            self.step_under(spec, &bound);
        }
    }

    pub(crate) fn gusts(&mut self, gs: &GustSpec, velocity: [f64; 3]) -> Option<Gusts> {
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

    pub(crate) fn strain_limit(&mut self, l: &StrainLimitSpec) -> Option<StrainLimit> {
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

    pub(crate) fn tearing(&mut self, t: &TearingSpec) -> Option<Tearing> {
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

    pub(crate) fn wind_model(&mut self, w: &WindSpec) -> WindModel {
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

    /// A mesh's explicit step under its stability bound (the stiffness
    /// sum of its most connected vertex), once every input is valid.
    pub(crate) fn mesh_stability(
        &mut self,
        spec: &ClothSpec,
        links: &[(u32, u32, f64)],
        masses: &[f64],
    ) {
        let inputs = [
            "mesh",
            "particle_mass",
            "springs",
            "damping",
            "wind.viscosity",
            "integrator.dt",
        ];
        if inputs.iter().all(|f| self.ok_at(f)) {
            let m_ref = masses.iter().copied().fold(f64::INFINITY, f64::min);
            let (k_max, most) = mesh_stiffness(links, masses, m_ref);
            let bound = stable_dt_of(
                spec.integrator.method,
                k_max,
                most,
                spec.springs.damper,
                spec.damping + spec.wind.viscosity,
                m_ref,
            );
            self.step_under(spec, &bound);
        }
    }

    fn step_under(&mut self, spec: &ClothSpec, bound: &StableDt) {
        let dt = spec.integrator.dt;
        if dt > bound.dt_max {
            self.fail(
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

    /// A mesh's pins: vertex indices, named groups, vertices inside a box
    /// or a sphere (their union); grid presets and points are refused.
    pub(crate) fn mesh_pins(&mut self, pins: &PinSpec, surface: &Surface) -> Vec<usize> {
        let n = surface.vertices.len();
        if pins.preset != PinPreset::None {
            self.fail(
                "pins.preset",
                "names grid rows and corners; on a mesh pin vertices, groups, inside_box or inside_sphere",
            );
        }
        if !pins.points.is_empty() {
            self.fail(
                "pins.points",
                "are grid (i, j) points; on a mesh pin vertices, groups, inside_box or inside_sphere",
            );
        }
        let mut out: Vec<usize> = Vec::new();
        for (k, &q) in pins.vertices.iter().enumerate() {
            if q as usize >= n {
                self.fail(
                    format!("pins.vertices[{k}]"),
                    format!("vertex {q} is out of range: the mesh has {n} vertices"),
                );
            } else {
                out.push(q as usize);
            }
        }
        for (k, name) in pins.groups.iter().enumerate() {
            match surface.groups.get(name) {
                Some(members) => out.extend(members.iter().map(|&q| q as usize)),
                None => {
                    let known: Vec<&str> = surface.groups.keys().map(String::as_str).collect();
                    self.fail(
                        format!("pins.groups[{k}]"),
                        format!(
                            "names no group of this mesh: {name:?} (it has {})",
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                known.join(", ")
                            }
                        ),
                    );
                }
            }
        }
        let at = |q: usize| Vector3::from(surface.vertices[q]);
        if let Some(b) = &pins.inside_box {
            self.vector("pins.inside_box.min", b.min);
            self.vector("pins.inside_box.max", b.max);
            if (0..3).any(|c| b.min[c] > b.max[c]) {
                self.fail("pins.inside_box", "min must not exceed max on any axis");
            }
            let inside: Vec<usize> = (0..n)
                .filter(|&q| {
                    let p = at(q);
                    (0..3).all(|c| p[c] >= b.min[c] && p[c] <= b.max[c])
                })
                .collect();
            if self.ok_at("pins.inside_box") && inside.is_empty() {
                self.fail("pins.inside_box", "holds no vertex of the mesh");
            }
            out.extend(inside);
        }
        if let Some(sp) = &pins.inside_sphere {
            self.vector("pins.inside_sphere.center", sp.center);
            self.positive("pins.inside_sphere.radius", sp.radius);
            let c = Vector3::from(sp.center);
            let inside: Vec<usize> = (0..n)
                .filter(|&q| (at(q) - c).norm() <= sp.radius)
                .collect();
            if self.ok_at("pins.inside_sphere") && inside.is_empty() {
                self.fail("pins.inside_sphere", "holds no vertex of the mesh");
            }
            out.extend(inside);
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    pub(crate) fn pins(&mut self, spec: &ClothSpec, nx: usize, ny: usize) -> Vec<usize> {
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
