//! The report's four studies (docs/model.md section 7) as named built-ins, each
//! with the check of the report's finding and the lines theory draws.
//!
//! Each comes at two scales: `Full`, the report's sizes, durations and run
//! counts, and `Quick`, with fewer repetitions and shorter runs, for tests
//! and a first look. They step at dt = 1e-4 s ([`DT`]), where the report
//! steps at 1e-5 s: at these stiffnesses Beeman is then far inside its
//! limit (`omega_max dt` at most 0.13, for K = 100 000, against sqrt 3),
//! and the damping and forces studies give the same numbers at both steps
//! (`docs/studies.md` compares them). The full separation and support studies
//! keep the report's 1e-5 s, where some of their numbers do depend on the
//! step (see [`separation_spec`] and [`rest_spec`]). `--dt` sets any step.

use serde_json::json;

use super::aggregate::{Aggregate, PointStats};
use super::plot::{Chart, Reference, Series, Style};
use super::study_spec::{Plan, StudySpec};
use crate::cloth::ClothSpec;

/// Which size of a built-in study to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// The report's sizes, durations and run counts.
    #[default]
    Full,
    /// Shortened: fewer repetitions, shorter runs.
    Quick,
}

/// One of the report's claims, what this run measured, and the verdict.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Finding {
    /// The report's claim, in its words (translated).
    pub claim: String,
    /// What was measured, with numbers (Markdown).
    pub measured: String,
    pub holds: bool,
}

/// What a study adds to the generic output: findings, theory lines and
/// extra charts.
#[derive(Debug, Clone, Default)]
pub struct Analysis {
    pub findings: Vec<Finding>,
    /// Reference curves per series name.
    pub references: Vec<(String, Reference)>,
    /// Series drawn on a log axis.
    pub log_series: Vec<String>,
    /// Extra charts: file stem and chart.
    pub charts: Vec<(String, Chart)>,
    /// Notes for the report (what a reference does and does not predict).
    pub notes: Vec<String>,
}

/// A named built-in study.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    pub name: &'static str,
    pub about: &'static str,
    pub spec: fn(Scale) -> StudySpec,
    pub analyse: fn(&Plan, &Aggregate) -> Analysis,
}

/// Every built-in, in the report's order.
pub const BUILTINS: [Builtin; 4] = [
    Builtin {
        name: "separation-vs-k",
        about: "spring constant K against mean separation (report study 1)",
        spec: separation_spec,
        analyse: separation_analysis,
    },
    Builtin {
        name: "damping-vs-kinetic-energy",
        about: "damping c against kinetic energy (report study 2)",
        spec: damping_spec,
        analyse: damping_analysis,
    },
    Builtin {
        name: "forces-over-time",
        about: "total force per axis while the cloth falls and swings (report study 3)",
        spec: forces_spec,
        analyse: forces_analysis,
    },
    Builtin {
        name: "rest-time-vs-support",
        about: "time to rest against the number of pinned particles (report study 4)",
        spec: rest_spec,
        analyse: rest_analysis,
    },
];

/// The built-in called `name`.
pub fn builtin(name: &str) -> Option<Builtin> {
    BUILTINS.iter().copied().find(|b| b.name == name)
}

fn cloth(v: serde_json::Value) -> ClothSpec {
    serde_json::from_value(v).expect("built-in cloth specs are valid JSON for ClothSpec")
}

/// The built-ins' time step, s (see the module doc).
pub const DT: f64 = 1e-4;

/// The report's cloth: 15 x 15 (or `n` x `n`), spacing 0.1 m, 1 kg per
/// particle, topology 8, horizontal at the start, no wind.
fn report_cloth(n: u32, k: f64, c: f64, pins: &str, scale: Scale, duration: [f64; 2]) -> ClothSpec {
    let dt = DT;
    let duration = match scale {
        Scale::Full => duration[0],
        Scale::Quick => duration[1],
    };
    cloth(json!({
        "version": 1,
        "grid": {"nx": n, "ny": n, "spacing": 0.1, "orientation": "horizontal"},
        "particle_mass": 1.0,
        "springs": {"topology": 8, "stiffness": k, "damper": 0.0},
        "gravity": [0.0, -9.8, 0.0],
        "damping": c,
        "pins": {"preset": pins},
        "integrator": {"method": "beeman", "dt": dt},
        "run": {"duration": duration, "record_interval": 0.01},
        "seed": 0
    }))
}

fn study(v: serde_json::Value) -> StudySpec {
    serde_json::from_value(v).expect("built-in studies are valid JSON for StudySpec")
}

fn reps(scale: Scale, full: u32, quick: u32) -> u32 {
    match scale {
        Scale::Full => full,
        Scale::Quick => quick,
    }
}

// ------------------------------------------------------------ study 1

/// Study 1: 15 x 15, two corners of one edge pinned, c = 0.99, K in
/// {100, 1e4, 1e5}, 5 runs each.
///
/// The full study steps at the report's 1e-5 s: its settling time for
/// K = 1e5 depends on how long the stiffest modes ring, and Beeman damps
/// them by about `(omega dt)^4 / 24` per step, 1e-5 per step at 1e-4 s for
/// K = 1e5 (a factor e^-0.7 over the 7 s it takes); that moved the
/// settling time from 7.66 s to 7.21 s.
pub fn separation_spec(scale: Scale) -> StudySpec {
    let mut base = report_cloth(15, 1e4, 0.99, "top_corners", scale, [10.0, 4.0]);
    if scale == Scale::Full {
        base.integrator.dt = 1e-5;
    }
    study(json!({
        "version": 1,
        "name": "separation-vs-k",
        "title": "Spring constant K against the mean separation of neighbouring particles",
        "base": base,
        "vary": [{"parameter": "springs.stiffness", "symbol": "K", "unit": "N/m",
                  "values": match scale { Scale::Full => json!([100, 10000, 100000]), Scale::Quick => json!([100, 10000, 100000]) }}],
        "repetitions": reps(scale, 5, 2),
        "jitter": 1e-4,
        "series": ["mean_separation", "kinetic"],
        "seed": 1
    }))
}

fn stiffness(plan: &Plan, p: usize) -> f64 {
    plan.points[p].spec.springs.stiffness
}

fn separation_analysis(plan: &Plan, agg: &Aggregate) -> Analysis {
    let mut a = Analysis::default();
    let s = agg.series_index("mean_separation");
    let mut order: Vec<usize> = (0..plan.points.len()).collect();
    order.sort_by(|&x, &y| stiffness(plan, x).total_cmp(&stiffness(plan, y)));
    // Theory: a vertical chain of N free particles under one pin.
    let g = 9.8;
    let n_chain = f64::from(plan.points[0].spec.grid.ny) - 1.0;
    let l0 = plan.points[0].spec.grid.spacing;
    let t_end = agg.times.last().copied().unwrap_or(0.0);
    for &p in &order {
        let k = stiffness(plan, p);
        let m = plan.points[p].spec.particle_mass;
        let y = l0 + m * g * (n_chain + 1.0) / (2.0 * k);
        a.references.push((
            "mean_separation".into(),
            Reference {
                label: format!("hanging chain, K = {}", fmt(k)),
                x: vec![0.0, t_end],
                y: vec![y, y],
            },
        ));
    }
    a.notes.push(format!(
        "Dashed lines: the hanging chain's mean separation L0 + m g (N + 1) / (2 K), N = {} free \
         particles under one pin. It is a 1-D column carrying only its own weight. The 2-D cloth, \
         held at two corners only, spreads its weight over many columns and over shear springs, and \
         its edges sag in two directions, so the chain gives the scaling with 1/K and the order of \
         magnitude of the stretch, not the cloth's value.",
        n_chain
    ));
    let Some(s) = s else { return a };
    // Ordering of the mean over repetitions, at every recorded time.
    let t0 = 0.3;
    let mut held = 0usize;
    let mut total = 0usize;
    let mut first_break_after: Option<f64> = None;
    for (k, &t) in agg.times.iter().enumerate() {
        if t < t0 {
            continue;
        }
        let vals: Vec<f64> = order
            .iter()
            .map(|&p| agg.points[p].series[s].mean[k])
            .collect();
        if vals.iter().any(|v| !v.is_finite()) {
            continue;
        }
        total += 1;
        // Increasing K: decreasing separation.
        if vals.windows(2).all(|w| w[0] > w[1]) {
            held += 1;
        } else if first_break_after.is_none() {
            first_break_after = Some(t);
        }
    }
    let finals: Vec<String> = order
        .iter()
        .map(|&p| {
            let ps = &agg.points[p];
            format!(
                "K = {}: {} ± {} m",
                fmt(stiffness(plan, p)),
                fmt(ps.final_mean_separation.mean),
                fmt(ps.final_mean_separation.sd)
            )
        })
        .collect();
    let early: Vec<String> = agg
        .times
        .iter()
        .position(|&t| t >= 0.1 - 1e-9)
        .map(|k| {
            order
                .iter()
                .map(|&p| format!("{:.6}", agg.points[p].series[s].mean[k]))
                .collect()
        })
        .unwrap_or_default();
    a.findings.push(Finding {
        claim: "The smaller K, the larger the mean separation between particles.".into(),
        measured: format!(
            "Final mean separation (mean ± sd over {} runs): {}. From t = {t0} s to the end the \
             separation falls as K rises ({}) at {held} of {total} recorded times{}. Earlier it need not: at \
             t = 0.1 s the means (K ascending) are {} m, since a stiff cloth passes the pins' pull \
             on to the whole cloth faster.",
            plan.spec.repetitions,
            finals.join("; "),
            order
                .iter()
                .map(|&p| fmt(stiffness(plan, p)))
                .collect::<Vec<_>>()
                .join(", "),
            first_break_after.map_or(String::new(), |t| format!(
                " (first exception at t = {t:.2} s)"
            )),
            early.join(" / "),
        ),
        holds: total > 0 && held == total,
    });
    let settle: Vec<(f64, Option<f64>, usize)> = order
        .iter()
        .map(|&p| {
            let ps = &agg.points[p];
            (
                stiffness(plan, p),
                ps.separation_settled.mean_opt(),
                ps.separation_settled.n,
            )
        })
        .collect();
    let all_settled = settle
        .iter()
        .all(|(_, m, n)| m.is_some() && *n == plan.spec.repetitions as usize);
    let decreasing = settle
        .windows(2)
        .all(|w| matches!((w[0].1, w[1].1), (Some(a), Some(b)) if a > b));
    a.findings.push(Finding {
        claim: "The smaller K, the longer until the separation settles.".into(),
        measured: format!(
            "Time after which the stretch (mean separation less L0) stays within {}% of its \
             final value: {}.{}",
            super::runner::SETTLE_BAND * 100.0,
            settle
                .iter()
                .map(|(k, m, n)| format!(
                    "K = {}: {} ({} of {} runs settled)",
                    fmt(*k),
                    m.map_or("not settled".to_string(), |m| format!("{m:.2} s")),
                    n,
                    plan.spec.repetitions
                ))
                .collect::<Vec<_>>()
                .join("; "),
            if all_settled {
                ""
            } else {
                " Not every run settled within its duration, so this is not decided."
            }
        ),
        holds: all_settled && decreasing,
    });
    a
}

// ------------------------------------------------------------ study 2

/// Study 2: 15 x 15, the whole edge of 15 pinned, K = 1e4, several c.
pub fn damping_spec(scale: Scale) -> StudySpec {
    let base = report_cloth(15, 1e4, 1.0, "top_edge", scale, [4.0, 2.0]);
    study(json!({
        "version": 1,
        "name": "damping-vs-kinetic-energy",
        "title": "Damping c against the kinetic energy of the cloth",
        "base": base,
        "vary": [{"parameter": "damping", "symbol": "c", "unit": "kg/s",
                  "values": match scale { Scale::Full => json!([0.25, 0.5, 1, 2, 4]), Scale::Quick => json!([0.25, 1, 4]) }}],
        "repetitions": reps(scale, 3, 1),
        "jitter": 1e-4,
        "series": ["kinetic", "mechanical"],
        "seed": 2
    }))
}

fn damping_analysis(plan: &Plan, agg: &Aggregate) -> Analysis {
    let mut a = Analysis {
        log_series: vec!["kinetic".into()],
        ..Analysis::default()
    };
    let Some(s) = agg.series_index("kinetic") else {
        return a;
    };
    let c_of = |p: usize| plan.points[p].spec.damping;
    let mut order: Vec<usize> = (0..plan.points.len()).collect();
    order.sort_by(|&x, &y| c_of(x).total_cmp(&c_of(y)));
    let t = &agg.times;
    let dt = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
    let mut means = Vec::new();
    for &p in &order {
        let ke = &agg.points[p].series[s].mean;
        let finite: Vec<f64> = ke.iter().copied().filter(|v| v.is_finite()).collect();
        let mean = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
        means.push(mean);
        // Theory: linear drag on every particle removes energy at the rate
        // c / m (the energy of a damped oscillation decays as e^(-c t / m)).
        let (kp, &peak) = ke
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .max_by(|x, y| x.1.total_cmp(y.1))
            .unwrap_or((0, &0.0));
        let m = plan.points[p].spec.particle_mass;
        let rate = c_of(p) / m;
        let xs: Vec<f64> = t[kp..].iter().step_by(5).copied().collect();
        let ys: Vec<f64> = xs
            .iter()
            .map(|&x| peak * (-rate * (x - t[kp])).exp())
            .collect();
        a.references.push((
            "kinetic".into(),
            Reference {
                label: format!("peak · e^(−c t/m), m/c = {} s", fmt(m / c_of(p))),
                x: xs,
                y: ys,
            },
        ));
    }
    let _ = dt;
    let decreasing = means.windows(2).all(|w| w[0] > w[1]);
    // Pairwise order at each recorded time after the first 0.1 s.
    let mut held = 0;
    let mut total = 0;
    for (k, &tk) in t.iter().enumerate() {
        if tk < 0.1 {
            continue;
        }
        let v: Vec<f64> = order
            .iter()
            .map(|&p| agg.points[p].series[s].mean[k])
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            continue;
        }
        total += 1;
        if v.windows(2).all(|w| w[0] > w[1]) {
            held += 1;
        }
    }
    a.findings.push(Finding {
        claim: "The larger c, the lower the kinetic energy.".into(),
        measured: format!(
            "Time-mean kinetic energy over the run: {}. Order c ascending → energy descending at \
             {held} of {total} recorded times from t = 0.1 s (the exceptions are the instants when \
             a swinging cloth passes through zero speed at different times).",
            order
                .iter()
                .zip(&means)
                .map(|(&p, m)| format!("c = {}: {} J", fmt(c_of(p)), fmt(*m)))
                .collect::<Vec<_>>()
                .join("; ")
        ),
        holds: decreasing,
    });
    a.notes.push(
        "Dashed lines: the energy e^(−c t/m) of a damped oscillation, started at each run's peak \
         kinetic energy. Uniform linear drag takes energy from every mode at the rate c/m; the \
         cloth's kinetic energy also trades with elastic and gravitational energy, so it follows \
         the envelope only on average."
            .into(),
    );
    a
}

// ------------------------------------------------------------ study 3

/// Study 3: 15 x 15, one edge pinned, K = 1e4, c = 1: total force per axis.
pub fn forces_spec(scale: Scale) -> StudySpec {
    let base = report_cloth(15, 1e4, 1.0, "top_edge", scale, [5.0, 3.0]);
    study(json!({
        "version": 1,
        "name": "forces-over-time",
        "title": "Total force on the cloth per axis while it falls and swings",
        "base": base,
        "repetitions": reps(scale, 3, 1),
        "jitter": 1e-4,
        "series": ["force_net_x", "force_net_y", "force_net_z", "force_internal_y", "force_external_y", "pin_reaction_y"],
        "seed": 3
    }))
}

/// Sign changes of `y`, ignoring values within `dead` of zero.
fn sign_changes(t: &[f64], y: &[f64], dead: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut last = 0.0f64;
    for (&tk, &v) in t.iter().zip(y) {
        if !v.is_finite() || v.abs() <= dead {
            continue;
        }
        if last != 0.0 && v.signum() != last {
            out.push(tk);
        }
        last = v.signum();
    }
    out
}

fn forces_analysis(plan: &Plan, agg: &Aggregate) -> Analysis {
    let mut a = Analysis::default();
    let spec = &plan.points[0].spec;
    let free = f64::from(spec.grid.nx * spec.grid.ny - spec.grid.nx);
    let weight = free * spec.particle_mass * 9.8;
    let t_end = agg.times.last().copied().unwrap_or(0.0);
    a.references.push((
        "pin_reaction_y".into(),
        Reference {
            label: format!("weight of the free particles, {} N", fmt(weight)),
            x: vec![0.0, t_end],
            y: vec![weight, weight],
        },
    ));
    a.notes.push(format!(
        "Dashed line: the weight of the {free} free particles, m g = {} N, which the pins carry \
         once the cloth hangs still (the pinned row's own weight rests on the pins directly).",
        fmt(weight)
    ));
    let (Some(ny), Some(nx), Some(nz), Some(iy)) = (
        agg.series_index("force_net_y"),
        agg.series_index("force_net_x"),
        agg.series_index("force_net_z"),
        agg.series_index("force_internal_y"),
    ) else {
        return a;
    };
    let p0 = &agg.points[0];
    // All forces on one chart: the net force per axis, the pins' pull, and
    // the weight they carry at rest.
    let line = |label: &str, s: usize| {
        let st = &p0.series[s];
        Series {
            label: label.into(),
            x: agg.times.clone(),
            y: st.mean.clone(),
            band: (plan.spec.repetitions > 1).then(|| {
                (
                    st.mean.iter().zip(&st.sd).map(|(m, d)| m - d).collect(),
                    st.mean.iter().zip(&st.sd).map(|(m, d)| m + d).collect(),
                )
            }),
            style: Style::Line,
        }
    };
    let mut lines = vec![
        line("net force x", nx),
        line("net force y", ny),
        line("net force z", nz),
    ];
    if let Some(pr) = agg.series_index("pin_reaction_y") {
        lines.push(line("pins' force on the cloth, y", pr));
    }
    a.charts.push((
        "forces".into(),
        Chart {
            title: "Total force on the free particles per axis".into(),
            x_label: "time (s)".into(),
            y_label: "force (N)".into(),
            series: lines,
            references: vec![
                Reference {
                    label: format!("− weight of the free particles ({} N)", fmt(weight)),
                    x: vec![0.0, t_end],
                    y: vec![-weight, -weight],
                },
                Reference {
                    label: "+ weight (the pins' share at rest)".into(),
                    x: vec![0.0, t_end],
                    y: vec![weight, weight],
                },
            ],
            log_y: false,
        },
    ));
    let at = |s: usize, k: usize| p0.series[s].mean[k];
    let k1 = agg
        .times
        .iter()
        .position(|&t| t >= 0.01 - 1e-9)
        .unwrap_or(0);
    let net0 = at(ny, 0);
    let net1 = at(ny, k1);
    let internal1 = at(iy, k1);
    let only_gravity = (net0 + weight).abs() <= 0.05 * weight
        && (net1 + weight).abs() <= 0.05 * weight
        && at(nx, k1).abs() <= 0.05 * weight
        && at(nz, k1).abs() <= 0.05 * weight;
    a.findings.push(Finding {
        claim: "At first the only force acting is gravity.".into(),
        measured: format!(
            "Net vertical force at t = 0: {} N and at t = {:.2} s: {} N, against the free \
             particles' weight −{} N; spring force then {} N; x and z {} N and {} N.",
            fmt(net0),
            agg.times[k1],
            fmt(net1),
            fmt(weight),
            fmt(internal1),
            fmt(at(nx, k1)),
            fmt(at(nz, k1)),
        ),
        holds: only_gravity,
    });
    // Passages count where the net force swings through zero by more than
    // a tenth of the weight either way (smaller wiggles are ripples of the
    // cloth, not passages of the whole through its equilibrium).
    let changes = sign_changes(&agg.times, &p0.series[ny].mean, 0.1 * weight);
    a.findings.push(Finding {
        claim: "Falling, the cloth passes its equilibrium twice: once on the way down, once on \
                the way back."
            .into(),
        measured: format!(
            "The net vertical force (the sum of m a) swings through zero, by more than a tenth of \
             the weight either way, {} times{}: each is a passage through the equilibrium, where \
             the springs' pull and the weight balance. The claim holds if there are at least two.",
            changes.len(),
            if changes.is_empty() {
                String::new()
            } else {
                format!(
                    ", at t = {} s",
                    changes
                        .iter()
                        .map(|t| format!("{t:.2}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        ),
        holds: changes.len() >= 2,
    });
    let max_x =
        p0.series[nx].mean.iter().fold(
            0.0f64,
            |m, v| if v.is_finite() { m.max(v.abs()) } else { m },
        );
    a.notes.push(format!(
        "Along the pinned edge (x) the net force stays at most {} N ({:.2}% of the weight): by \
         symmetry the cloth swings only in the y-z plane.",
        fmt(max_x),
        100.0 * max_x / weight
    ));
    a
}

// ------------------------------------------------------------ study 4

/// Study 4: 10 x 10, K = 1e4, c = 0.5; 1 to 10 pins on one edge, chosen at
/// random, 15 runs each; each run stops at rest.
///
/// The full study steps at the report's 1e-5 s. The time to rest is where
/// a slowly ringing cloth's energy last crosses a threshold, so it moves by
/// whole half-periods of the ringing with small changes in the motion:
/// for the whole edge pinned it comes out 23.19, 24.70, 23.69, 23.08,
/// 20.72 and 20.73 s at dt = 2e-4, 1e-4, 5e-5, 2e-5, 1e-5 and 5e-6 s.
/// Only from 1e-5 s on does it stop depending on the step.
pub fn rest_spec(scale: Scale) -> StudySpec {
    let mut base = report_cloth(10, 1e4, 0.5, "none", scale, [60.0, 60.0]);
    if scale == Scale::Full {
        base.integrator.dt = 1e-5;
    }
    base.run.stop_at_rest = true;
    // Rest as the report has it: kinetic energy gone and gravitational
    // energy no longer changing. 1e-4 J per particle is a speed of 1.4 cm/s.
    base.run.rest.kinetic_per_particle = 1e-4;
    base.run.rest.gravity_change = 1e-4;
    base.run.rest.window = 0.5;
    study(json!({
        "version": 1,
        "name": "rest-time-vs-support",
        "title": "Time to rest against the number of pinned particles on one edge",
        "base": base,
        "vary": [{"parameter": "random_pins.count", "symbol": "pins",
                  "values": match scale { Scale::Full => json!([1, 2, 3, 4, 5, 6, 7, 8, 9, 10]), Scale::Quick => json!([1, 2, 5, 10]) }}],
        "repetitions": reps(scale, 15, 3),
        "random_pins": {"edge": "top", "count": 1},
        "series": ["kinetic"],
        "seed": 4
    }))
}

/// The least-squares slope of y against x over every run, and its
/// standard error, from each point's x, mean, sd and run count (the same as
/// fitting the runs one by one: the residuals split into the spread within
/// each point and the means' distance from the line).
fn slope_of_runs(x: &[f64], mean: &[f64], sd: &[f64], n: &[usize]) -> (f64, f64) {
    let w: Vec<f64> = n.iter().map(|&k| k as f64).collect();
    let total: f64 = w.iter().sum();
    if total < 3.0 {
        return (f64::NAN, f64::NAN);
    }
    let xm = x.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / total;
    let ym = mean.iter().zip(&w).map(|(y, w)| y * w).sum::<f64>() / total;
    let sxx: f64 = x.iter().zip(&w).map(|(x, w)| w * (x - xm).powi(2)).sum();
    let sxy: f64 = x
        .iter()
        .zip(mean)
        .zip(&w)
        .map(|((x, y), w)| w * (x - xm) * (y - ym))
        .sum();
    let slope = sxy / sxx;
    let rss: f64 = x
        .iter()
        .zip(mean)
        .zip(sd)
        .zip(&w)
        .map(|(((x, y), s), w)| {
            let within = if *w > 1.0 { (w - 1.0) * s * s } else { 0.0 };
            within + w * (y - ym - slope * (x - xm)).powi(2)
        })
        .sum();
    (slope, (rss / (total - 2.0) / sxx).sqrt())
}

fn rest_analysis(plan: &Plan, agg: &Aggregate) -> Analysis {
    let mut a = Analysis::default();
    let counts: Vec<f64> = plan
        .points
        .iter()
        .map(|p| f64::from(p.random_pins.map_or(0, |r| r.count)))
        .collect();
    let stats: Vec<&PointStats> = agg.points.iter().collect();
    let mean: Vec<f64> = stats.iter().map(|s| s.time_to_rest.mean).collect();
    let sd: Vec<f64> = stats.iter().map(|s| s.time_to_rest.sd).collect();
    let reached: Vec<usize> = stats.iter().map(|s| s.time_to_rest.n).collect();
    a.charts.push((
        "time_to_rest".into(),
        Chart {
            title: "Time to rest against support (mean ± sd)".into(),
            x_label: "pinned particles on the edge".into(),
            y_label: "time to rest (s)".into(),
            series: vec![Series {
                label: format!("{} runs per point", plan.spec.repetitions),
                x: counts.clone(),
                y: mean.clone(),
                band: Some((
                    mean.iter().zip(&sd).map(|(m, s)| m - s).collect(),
                    mean.iter().zip(&sd).map(|(m, s)| m + s).collect(),
                )),
                style: Style::Markers,
            }],
            references: Vec::new(),
            log_y: false,
        },
    ));
    let reps = plan.spec.repetitions as usize;
    let all = reached.iter().all(|&n| n == reps);
    let table = counts
        .iter()
        .zip(mean.iter().zip(&sd))
        .zip(&reached)
        .map(|((c, (m, s)), n)| format!("{c}: {} ± {} s ({n}/{reps} at rest)", fmt(*m), fmt(*s)))
        .collect::<Vec<_>>()
        .join("; ");
    let n = counts.len();
    let first = mean.first().copied().unwrap_or(f64::NAN);
    let last = mean.last().copied().unwrap_or(f64::NAN);
    // "Half the edge": the first count at or past half the edge's length.
    let edge = f64::from(plan.points[0].spec.grid.nx);
    let half = counts
        .iter()
        .position(|&c| c >= edge / 2.0)
        .unwrap_or(n - 1);
    let rank = spearman(&counts, &mean);
    let (slope, se) = slope_of_runs(&counts, &mean, &sd, &reached);
    a.findings.push(Finding {
        claim: "The more support, the sooner the cloth is at rest.".into(),
        measured: format!(
            "Mean time to rest per number of pins: {table}. Spearman rank correlation between \
             pins and mean time: {rank:.2}. Least-squares slope of time against pins over all \
             runs: {} ± {} s per pin (standard error), {} s from {} to {} pins. The claim \
             holds if the slope is below zero by more than two standard errors.",
            fmt(slope),
            fmt(se),
            fmt(slope * (counts[counts.len() - 1] - counts[0])),
            counts[0],
            counts[counts.len() - 1],
        ),
        holds: all && slope + 2.0 * se < 0.0,
    });
    let tail: Vec<f64> = mean[half..].to_vec();
    let tail_spread = tail.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - tail.iter().cloned().fold(f64::INFINITY, f64::min);
    let fall = first - mean[half];
    let (fastest, at) =
        mean.iter().zip(&counts).fold(
            (f64::INFINITY, 0.0),
            |(m, c), (&t, &k)| if t < m { (t, k) } else { (m, c) },
        );
    a.findings.push(Finding {
        claim: "The change is steepest for the first pins added; past about half the edge the \
                time hardly changes."
            .into(),
        measured: format!(
            "From 1 pin to {} pins (half the edge) the mean time changes by {} s; from {} pins \
             on the means spread over {} s. The shortest mean is {} s at {} pins; the whole edge \
             ({} pins) takes {} s.",
            counts[half],
            fmt(-fall),
            counts[half],
            fmt(tail_spread),
            fmt(fastest),
            at,
            counts[n - 1],
            fmt(last),
        ),
        holds: all && fall > 0.0 && tail_spread <= 0.25 * fall,
    });
    let c = plan.points[0].spec.damping;
    let m = plan.points[0].spec.particle_mass;
    a.notes.push(format!(
        "Why the support matters little here: linear drag −c v on every particle takes energy \
         from every mode of the cloth at the same rate c/m = {} /s, so the energy of the motion \
         falls by a factor e every {} s whatever holds the cloth. More pins mean a shorter fall \
         and less energy to lose, but that enters the time to rest only as a logarithm: halving \
         the energy saves (m/c) ln 2 = {} s.",
        fmt(c / m),
        fmt(m / c),
        fmt(m / c * std::f64::consts::LN_2)
    ));
    a.notes.push(format!(
        "Rest: over a {} s window the kinetic energy stays below {} J per particle and the \
         gravitational energy changes by less than {} of itself. Runs stop there (at most {} s).",
        plan.points[0].spec.run.rest.window,
        plan.points[0].spec.run.rest.kinetic_per_particle,
        plan.points[0].spec.run.rest.gravity_change,
        plan.points[0].spec.run.duration
    ));
    a
}

/// Spearman's rank correlation (average ranks for ties).
fn spearman(x: &[f64], y: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        let mut k = 0;
        while k < idx.len() {
            let mut e = k;
            while e + 1 < idx.len() && v[idx[e + 1]] == v[idx[k]] {
                e += 1;
            }
            let avg = (k + e) as f64 / 2.0 + 1.0;
            for &i in &idx[k..=e] {
                r[i] = avg;
            }
            k = e + 1;
        }
        r
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let mx = rx.iter().sum::<f64>() / n;
    let my = ry.iter().sum::<f64>() / n;
    let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
    cov / (vx * vy).sqrt()
}

/// A number in 4 significant digits, plain or scientific.
pub fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_plans_at_both_scales() {
        for b in BUILTINS {
            for scale in [Scale::Full, Scale::Quick] {
                let plan = super::super::study_spec::plan((b.spec)(scale));
                assert!(plan.is_ok(), "{} {scale:?}: {plan:?}", b.name);
                assert_eq!(plan.expect("test data").spec.name, b.name);
            }
        }
    }

    #[test]
    fn spearman_and_sign_changes() {
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            sign_changes(&t, &[-1.0, -0.001, 1.0, 1.0, -1.0], 0.01),
            vec![2.0, 4.0]
        );
    }

    /// The slope from point summaries is the slope of the runs themselves.
    #[test]
    fn slope_from_summaries_matches_the_runs() {
        // Runs: x = 1: 3, 5; x = 2: 2, 2, 5; x = 4: 1.
        let runs = [
            (1.0, 3.0),
            (1.0, 5.0),
            (2.0, 2.0),
            (2.0, 2.0),
            (2.0, 5.0),
            (4.0, 1.0),
        ];
        let n = runs.len() as f64;
        let xm = runs.iter().map(|r| r.0).sum::<f64>() / n;
        let ym = runs.iter().map(|r| r.1).sum::<f64>() / n;
        let sxx: f64 = runs.iter().map(|r| (r.0 - xm).powi(2)).sum();
        let b = runs.iter().map(|r| (r.0 - xm) * (r.1 - ym)).sum::<f64>() / sxx;
        let rss: f64 = runs
            .iter()
            .map(|r| (r.1 - ym - b * (r.0 - xm)).powi(2))
            .sum();
        let se = (rss / (n - 2.0) / sxx).sqrt();
        let sd = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
        };
        let (slope, err) = slope_of_runs(
            &[1.0, 2.0, 4.0],
            &[4.0, 3.0, 1.0],
            &[sd(&[3.0, 5.0]), sd(&[2.0, 2.0, 5.0]), 0.0],
            &[2, 3, 1],
        );
        assert!((slope - b).abs() < 1e-12, "{slope} vs {b}");
        assert!((err - se).abs() < 1e-12, "{err} vs {se}");
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(fmt(0.10735), "0.1074");
        assert_eq!(fmt(100.0), "100");
        assert_eq!(fmt(1e5), "1.000e5");
        assert_eq!(fmt(2.5), "2.5");
    }
}
