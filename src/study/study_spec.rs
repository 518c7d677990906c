//! The study spec: a base cloth spec, the parameters to sweep, how many
//! repetitions per point and how they differ, and what to record.
//!
//! A sweep is the cartesian product of its `vary` entries. Each point runs
//! `repetitions` times, each repetition with its own seed, derived from the
//! study's seed, the point and the repetition (so a run is reproducible on
//! its own, whatever ran beside it). A repetition differs from its siblings
//! by `jitter` (a uniform random offset of every free particle's initial
//! position) and, with `random_pins`, by which particles hold the cloth.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::cloth::params::{FieldError, SpecError};
use crate::cloth::{ClothSpec, Observables, Params};

/// Study format version this build reads.
pub const STUDY_VERSION: u32 = 1;
/// Most runs one study may ask for.
pub const MAX_RUNS: usize = 10_000;
/// Most points of one sweep.
pub const MAX_POINTS: usize = 1_000;
/// The parameter name that sets the count of randomly chosen pins.
pub const RANDOM_PIN_COUNT: &str = "random_pins.count";

/// A whole study, as the user writes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Must be [`STUDY_VERSION`].
    pub version: u32,
    /// Short name, used for the output folder (letters, digits, `-`, `_`).
    pub name: String,
    /// One line on what the study asks.
    #[serde(default)]
    pub title: String,
    /// The cloth every run starts from.
    pub base: ClothSpec,
    /// Parameters to vary (their cartesian product). May be empty: one point.
    #[serde(default)]
    pub vary: Vec<Vary>,
    /// Runs per point. Default 1.
    #[serde(default = "one")]
    pub repetitions: u32,
    /// Amplitude of the random initial offset of free particles, m, per
    /// coordinate (uniform in `[-jitter, jitter]`). Default 0.
    #[serde(default)]
    pub jitter: f64,
    /// Pin a random choice of particles on one edge instead of `base.pins`.
    #[serde(default)]
    pub random_pins: Option<RandomPins>,
    /// Observables recorded as series over time (names as in `series.csv`
    /// of a run, e.g. `kinetic`, `mean_separation`, `force_net_y`).
    #[serde(default = "default_series")]
    pub series: Vec<String>,
    /// Seed of the study; runs derive theirs from it. Default 0.
    #[serde(default)]
    pub seed: u64,
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// Dotted path into the cloth spec (`springs.stiffness`, `damping`,
    /// `integrator.dt`, `grid.nx`, ...) or `random_pins.count`.
    pub parameter: String,
    /// Short symbol for legends and column names (default: the path).
    #[serde(default)]
    pub symbol: Option<String>,
    /// Unit for legends (default none).
    #[serde(default)]
    pub unit: Option<String>,
    /// The values, in order. Give either this or `range`.
    #[serde(default)]
    pub values: Option<Vec<Value>>,
    /// Evenly spaced values (linear, or logarithmic with `log`).
    #[serde(default)]
    pub range: Option<Range>,
}

/// `count` values from `from` to `to` inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub from: f64,
    pub to: f64,
    pub count: u32,
    /// Geometric instead of arithmetic spacing. Default false.
    #[serde(default)]
    pub log: bool,
    /// Round each value to an integer (for counts). Default false.
    #[serde(default)]
    pub integer: bool,
}

/// Which edge random pins are chosen on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// Row `j = 0`.
    #[default]
    Top,
    /// Column `i = 0`.
    Left,
}

/// `count` distinct particles of `edge`, chosen per repetition.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomPins {
    #[serde(default)]
    pub edge: Edge,
    /// How many (may be swept as `random_pins.count`). Default 1.
    #[serde(default = "one")]
    pub count: u32,
}

fn one() -> u32 {
    1
}

fn default_series() -> Vec<String> {
    ["kinetic", "elastic", "gravitational", "mean_separation"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// One value of one swept parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setting {
    pub parameter: String,
    pub symbol: String,
    pub unit: String,
    pub value: Value,
}

impl Setting {
    /// `K=100`, as in CSV column names.
    pub fn short(&self) -> String {
        format!("{}={}", self.symbol, value_text(&self.value))
    }

    /// `K = 100 N/m`, as in legends.
    pub fn legend(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        format!("{} = {}{unit}", self.symbol, value_text(&self.value))
    }
}

/// A number without a trailing `.0`, a string without quotes.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{}", x as i64),
            Some(x) => format!("{x}"),
            None => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// A point of the sweep: one value per swept parameter, and the cloth
/// spec it makes (random pins not yet drawn).
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub index: usize,
    pub settings: Vec<Setting>,
    pub spec: ClothSpec,
    /// Count of random pins at this point, if the study uses them.
    pub random_pins: Option<RandomPins>,
}

impl Point {
    /// `K = 100 N/m, c = 0.5 kg/s` (or `base` for a study without sweep).
    pub fn legend(&self) -> String {
        if self.settings.is_empty() {
            return "base".into();
        }
        let parts: Vec<String> = self.settings.iter().map(Setting::legend).collect();
        parts.join(", ")
    }

    /// `K=100 c=0.5`, for column names.
    pub fn short(&self) -> String {
        if self.settings.is_empty() {
            return "base".into();
        }
        let parts: Vec<String> = self.settings.iter().map(Setting::short).collect();
        parts.join(" ")
    }
}

/// A checked study: its points, each a valid cloth spec.
#[derive(Debug, Clone)]
pub struct Plan {
    pub spec: StudySpec,
    pub points: Vec<Point>,
    /// Indices into [`Observables::columns`] of the recorded series.
    pub series: Vec<usize>,
}

impl Plan {
    /// Total runs.
    pub fn runs(&self) -> usize {
        self.points.len() * self.spec.repetitions as usize
    }
}

fn err(field: impl Into<String>, message: impl Into<String>) -> FieldError {
    FieldError {
        field: field.into(),
        message: message.into(),
    }
}

fn fail(errors: Vec<FieldError>) -> SpecError {
    SpecError {
        errors,
        syntax: false,
    }
}

/// Parse a study from JSON text (errors name the field, as for cloth specs).
pub fn parse(text: &str) -> Result<StudySpec, SpecError> {
    crate::io::json::parse_json_allowing(text, "study", &["vary"])
}

/// The values of one `vary` entry.
fn values_of(v: &Vary, at: &str) -> Result<Vec<Value>, FieldError> {
    match (&v.values, &v.range) {
        (Some(_), Some(_)) => Err(err(at, "give either values or range, not both")),
        (None, None) => Err(err(at, "give values (a list) or range {from, to, count}")),
        (Some(vals), None) => {
            if vals.is_empty() {
                return Err(err(format!("{at}.values"), "is empty"));
            }
            if let Some(k) = vals.iter().position(|x| !(x.is_number() || x.is_string())) {
                return Err(err(
                    format!("{at}.values[{k}]"),
                    "must be a number or a string",
                ));
            }
            Ok(vals.clone())
        }
        (None, Some(r)) => {
            if !(r.from.is_finite() && r.to.is_finite()) {
                return Err(err(format!("{at}.range"), "from and to must be finite"));
            }
            if r.count == 0 || r.count as usize > MAX_POINTS {
                return Err(err(
                    format!("{at}.range.count"),
                    format!("must be between 1 and {MAX_POINTS}, got {}", r.count),
                ));
            }
            if r.log && (r.from <= 0.0 || r.to <= 0.0) {
                return Err(err(
                    format!("{at}.range"),
                    "a log range needs from and to above zero",
                ));
            }
            let n = r.count as usize;
            let mut out = Vec::with_capacity(n);
            for k in 0..n {
                let s = if n == 1 {
                    0.0
                } else {
                    k as f64 / (n - 1) as f64
                };
                let mut x = if r.log {
                    (r.from.ln() + s * (r.to.ln() - r.from.ln())).exp()
                } else {
                    r.from + s * (r.to - r.from)
                };
                if r.integer {
                    x = x.round();
                }
                let value = if r.integer {
                    Value::from(x as i64)
                } else {
                    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
                };
                if out.last() != Some(&value) {
                    out.push(value);
                }
            }
            Ok(out)
        }
    }
}

/// Set `path` (dotted) in a JSON object, creating objects on the way.
fn set_path(root: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut node = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (n, part) in parts.iter().enumerate() {
        if part.is_empty() {
            return Err("has an empty segment".into());
        }
        let obj = node
            .as_object_mut()
            .ok_or_else(|| format!("`{}` is not an object", parts[..n].join(".")))?;
        if n + 1 == parts.len() {
            obj.insert(part.to_string(), value);
            return Ok(());
        }
        node = obj
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Default::default()));
    }
    Ok(())
}

/// Check a study and expand it into points with valid cloth specs.
pub fn plan(spec: StudySpec) -> Result<Plan, SpecError> {
    let mut errors = Vec::new();
    if spec.version != STUDY_VERSION {
        errors.push(err(
            "version",
            format!("must be {STUDY_VERSION}, got {}", spec.version),
        ));
    }
    if spec.name.is_empty()
        || spec.name.len() > 64
        || !spec
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        errors.push(err(
            "name",
            format!(
                "must be 1 to 64 letters, digits, '-' or '_', got {:?}",
                spec.name
            ),
        ));
    }
    if spec.repetitions == 0 || spec.repetitions as usize > MAX_RUNS {
        errors.push(err(
            "repetitions",
            format!("must be between 1 and {MAX_RUNS}, got {}", spec.repetitions),
        ));
    }
    if !(spec.jitter.is_finite() && spec.jitter >= 0.0) {
        errors.push(err(
            "jitter",
            format!("must be a length >= 0 (m), got {}", spec.jitter),
        ));
    } else if spec.jitter > 0.25 * spec.base.grid.spacing {
        errors.push(err(
            "jitter",
            format!(
                "must be at most a quarter of grid.spacing ({} m), got {}",
                0.25 * spec.base.grid.spacing,
                spec.jitter
            ),
        ));
    }
    let columns = Observables::columns();
    let mut series = Vec::new();
    if spec.series.is_empty() {
        errors.push(err("series", "name at least one observable"));
    }
    for (k, name) in spec.series.iter().enumerate() {
        match columns.iter().position(|c| c == name) {
            Some(c) if c >= 2 => series.push(c),
            _ => errors.push(err(
                format!("series[{k}]"),
                format!(
                    "unknown observable {name:?}; one of: {}",
                    columns[2..].join(", ")
                ),
            )),
        }
    }
    if let Some(r) = spec.random_pins
        && r.count == 0
    {
        errors.push(err(
            "random_pins.count",
            "must be at least 1 (the pins drawn on the edge), got 0",
        ));
    }
    // Each vary entry's values.
    let mut axes: Vec<(Vary, Vec<Value>)> = Vec::new();
    for (k, v) in spec.vary.iter().enumerate() {
        let at = format!("vary[{k}]");
        if spec.vary[..k].iter().any(|w| w.parameter == v.parameter) {
            errors.push(err(
                format!("{at}.parameter"),
                format!("{} is varied twice", v.parameter),
            ));
        }
        if v.parameter == RANDOM_PIN_COUNT && spec.random_pins.is_none() {
            errors.push(err(
                format!("{at}.parameter"),
                "random_pins.count needs random_pins in the study",
            ));
        }
        if v.parameter == "seed" || v.parameter == "version" {
            errors.push(err(
                format!("{at}.parameter"),
                format!("{} cannot be varied", v.parameter),
            ));
        }
        match values_of(v, &at) {
            Ok(vals) => axes.push((v.clone(), vals)),
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(fail(errors));
    }
    // Saturating: axes of many values each must not wrap round to a small
    // count (or overflow) before the limit is checked.
    let count: usize = axes
        .iter()
        .fold(1usize, |n, (_, v)| n.saturating_mul(v.len()));
    if count > MAX_POINTS {
        let count = if count == usize::MAX {
            "more than 2^64".to_string()
        } else {
            count.to_string()
        };
        return Err(fail(vec![err(
            "vary",
            format!("makes {count} points; at most {MAX_POINTS}"),
        )]));
    }
    if count.saturating_mul(spec.repetitions as usize) > MAX_RUNS {
        return Err(fail(vec![err(
            "repetitions",
            format!(
                "{count} points x {} repetitions = {} runs; at most {MAX_RUNS}",
                spec.repetitions,
                count * spec.repetitions as usize
            ),
        )]));
    }
    let base =
        serde_json::to_value(&spec.base).map_err(|e| fail(vec![err("base", e.to_string())]))?;
    let mut points = Vec::with_capacity(count);
    let mut record_period: Option<f64> = None;
    for index in 0..count {
        let mut rest = index;
        let mut value = base.clone();
        let mut settings = Vec::new();
        let mut random_pins = spec.random_pins;
        // The last parameter varies fastest.
        let mut picks = vec![0; axes.len()];
        for (a, (_, vals)) in axes.iter().enumerate().rev() {
            picks[a] = rest % vals.len();
            rest /= vals.len();
        }
        for (a, (v, vals)) in axes.iter().enumerate() {
            let x = vals[picks[a]].clone();
            let at = format!("vary[{a}]");
            if v.parameter == RANDOM_PIN_COUNT {
                match x.as_u64() {
                    Some(c) if c >= 1 => {
                        if let Some(r) = random_pins.as_mut() {
                            r.count = c as u32;
                        }
                    }
                    _ => errors.push(err(
                        format!("{at}.values"),
                        format!("random_pins.count must be a whole number >= 1, got {x}"),
                    )),
                }
            } else if let Err(e) = set_path(&mut value, &v.parameter, x.clone()) {
                errors.push(err(format!("{at}.parameter"), e));
            }
            settings.push(Setting {
                parameter: v.parameter.clone(),
                symbol: v.symbol.clone().unwrap_or_else(|| v.parameter.clone()),
                unit: v.unit.clone().unwrap_or_default(),
                value: x,
            });
        }
        if !errors.is_empty() {
            return Err(fail(errors));
        }
        let label = settings
            .iter()
            .map(Setting::short)
            .collect::<Vec<_>>()
            .join(" ");
        let cloth: ClothSpec = match serde_path_to_error::deserialize(value) {
            Ok(c) => c,
            Err(e) => {
                return Err(fail(vec![err(
                    format!("base.{}", e.path()),
                    format!("at point {label}: {}", e.inner()),
                )]));
            }
        };
        if let Some(r) = random_pins {
            let edge = match r.edge {
                Edge::Top => cloth.grid.nx,
                Edge::Left => cloth.grid.ny,
            };
            if r.count > edge {
                return Err(fail(vec![err(
                    "random_pins.count",
                    format!(
                        "at point {label}: {} pins on an edge of {edge} particles",
                        r.count
                    ),
                )]));
            }
        }
        // Validate the cloth as it will run (random pins: the first count).
        let check = with_pins(&cloth, random_pins, &first_pins(random_pins));
        let params = Params::from_spec(&check);
        if let Ok(p) = &params {
            let period = p.record_every as f64 * p.dt;
            match record_period {
                None => record_period = Some(period),
                Some(q) if (q - period).abs() > 1e-9 * q => {
                    return Err(fail(vec![err(
                        "vary",
                        format!(
                            "at point {label} frames are {period} s apart, elsewhere {q} s: \
                             every point must record at the same times (make \
                             base.run.record_interval a multiple of every dt)"
                        ),
                    )]));
                }
                Some(_) => {}
            }
        }
        if let Err(e) = params {
            return Err(fail(
                e.errors
                    .into_iter()
                    .map(|fe| {
                        err(
                            format!("base.{}", fe.field),
                            if label.is_empty() {
                                fe.message
                            } else {
                                format!("at point {label}: {}", fe.message)
                            },
                        )
                    })
                    .collect(),
            ));
        }
        points.push(Point {
            index,
            settings,
            spec: cloth,
            random_pins,
        });
    }
    Ok(Plan {
        spec,
        points,
        series,
    })
}

fn first_pins(r: Option<RandomPins>) -> Vec<u32> {
    r.map_or_else(Vec::new, |r| (0..r.count).collect())
}

/// The cloth spec with the random pins `along` (positions along the edge)
/// in place of its own pins.
pub fn with_pins(cloth: &ClothSpec, r: Option<RandomPins>, along: &[u32]) -> ClothSpec {
    let Some(r) = r else {
        return cloth.clone();
    };
    let mut c = cloth.clone();
    c.pins.preset = crate::cloth::spec::PinPreset::None;
    c.pins.points = along
        .iter()
        .map(|&a| match r.edge {
            Edge::Top => [a, 0],
            Edge::Left => [0, a],
        })
        .collect();
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(extra: &str) -> String {
        let base = serde_json::to_string(&ClothSpec::example()).expect("test data");
        format!(r#"{{"version": 1, "name": "t", "base": {base} {extra}}}"#)
    }

    #[test]
    fn a_sweep_expands_last_parameter_fastest() {
        let s = parse(&study(
            r#", "vary": [{"parameter": "springs.stiffness", "symbol": "K", "values": [100, 1000]},
                          {"parameter": "damping", "range": {"from": 0.1, "to": 0.3, "count": 3}}]"#,
        ))
        .expect("test data");
        let p = plan(s).expect("test data");
        assert_eq!(p.points.len(), 6);
        assert_eq!(p.points[0].spec.springs.stiffness, 100.0);
        assert!((p.points[1].spec.damping - 0.2).abs() < 1e-12);
        assert_eq!(p.points[3].spec.springs.stiffness, 1000.0);
        assert_eq!(p.points[3].short(), "K=1000 damping=0.1");
    }

    #[test]
    fn bad_studies_name_their_field() {
        let cases = [
            (
                r#", "vary": [{"parameter": "springs.stiffness", "values": [-1]}]"#,
                "base.springs.stiffness",
            ),
            (
                r#", "vary": [{"parameter": "springs.stiffness"}]"#,
                "vary[0]",
            ),
            (
                r#", "vary": [{"parameter": "grid.nx", "values": ["x"]}]"#,
                "base.grid.nx",
            ),
            (r#", "series": ["nope"]"#, "series[0]"),
            (r#", "repetitions": 0"#, "repetitions"),
            (r#", "jitter": 1.0"#, "jitter"),
            (
                r#", "vary": [{"parameter": "random_pins.count", "values": [1]}]"#,
                "vary[0].parameter",
            ),
            (r#", "random_pins": {"count": 99}"#, "random_pins.count"),
            (
                r#", "vary": [{"parameter": "x", "range": {"from": 0, "to": 1, "count": 0}}]"#,
                "vary[0].range.count",
            ),
        ];
        for (extra, field) in cases {
            let e = parse(&study(extra)).and_then(plan).expect_err("an error");
            assert!(
                e.errors.iter().any(|fe| fe.field.starts_with(field)),
                "{extra}: {e:?}"
            );
        }
        let e = parse(r#"{"version": 1, "name": "t", "bogus": 1}"#).expect_err("an error");
        assert!(!e.errors.is_empty());
    }

    #[test]
    fn a_sweep_too_large_to_count_is_refused_not_wrapped() {
        // Eight axes of 256 values: 2^64 points, which a wrapping product
        // would count as 0.
        let axes: Vec<String> = [
            "damping",
            "particle_mass",
            "springs.stiffness",
            "springs.damper",
            "grid.spacing",
            "run.duration",
            "wind.viscosity",
            "wind.velocity.x",
        ]
        .iter()
        .map(|p| {
            format!(r#"{{"parameter": "{p}", "range": {{"from": 0.1, "to": 1.0, "count": 256}}}}"#)
        })
        .collect();
        let e = parse(&study(&format!(r#", "vary": [{}]"#, axes.join(", "))))
            .and_then(plan)
            .expect_err("an error");
        assert!(
            e.errors
                .iter()
                .any(|fe| fe.field == "vary" && fe.message.contains("at most")),
            "{e:?}"
        );
    }

    #[test]
    fn integer_ranges_are_whole_and_unique() {
        let s = parse(&study(
            r#", "random_pins": {"edge": "top"},
                 "vary": [{"parameter": "random_pins.count", "range": {"from": 1, "to": 15, "count": 15, "integer": true}}]"#,
        ))
        .expect("test data");
        let p = plan(s).expect("test data");
        let counts: Vec<u32> = p
            .points
            .iter()
            .map(|q| q.random_pins.expect("test data").count)
            .collect();
        assert_eq!(counts, (1..=15).collect::<Vec<_>>());
    }
}
