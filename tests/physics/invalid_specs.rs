//! Invalid specs are refused by the `telar` binary: exit code 2, a line
//! `  <field.path>: <message>` naming the field and the rule, and no panic.
//!
//! Every case starts from `examples/two-corners.json` and changes one thing
//! (or, for the JSON-syntax cases, the text itself). All cases are checked
//! and every failing one is reported at once.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::{Value, json};

const TELAR: &str = env!("CARGO_BIN_EXE_telar");
/// Exit code of a spec that does not validate (`cli::run::EXIT_BAD_SPEC`).
const EXIT_BAD_SPEC: i32 = 2;

/// The valid example every case starts from.
fn example() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/two-corners.json");
    let text = std::fs::read_to_string(&path).expect("read examples/two-corners.json");
    serde_json::from_str(&text).expect("examples/two-corners.json is JSON")
}

/// The example as JSON text after `change`.
fn changed(change: impl FnOnce(&mut Value)) -> String {
    let mut spec = example();
    change(&mut spec);
    serde_json::to_string_pretty(&spec).expect("encode spec")
}

/// The example as text with `field` (top level) set to a raw JSON token
/// that serde_json cannot produce itself, such as `NaN` or `1e999`.
fn with_raw_token(field: &str, token: &str) -> String {
    const MARK: &str = "\"@@RAW@@\"";
    changed(|s| s[field] = json!("@@RAW@@")).replace(MARK, token)
}

/// One invalid spec and what the refusal must say.
struct Case {
    name: &'static str,
    text: String,
    /// The field path that must start an error line (`  <field>: ...`).
    field: &'static str,
    /// Words of the rule that must appear on that line.
    words: &'static [&'static str],
}

fn case(
    name: &'static str,
    field: &'static str,
    words: &'static [&'static str],
    text: String,
) -> Case {
    Case {
        name,
        text,
        field,
        words,
    }
}

fn cases() -> Vec<Case> {
    vec![
        case(
            "a NaN token in the JSON",
            "damping",
            &["no NaN", "finite"],
            with_raw_token("damping", "NaN"),
        ),
        case(
            "a number overflowing f64",
            "particle_mass",
            &["out of range"],
            with_raw_token("particle_mass", "1e999"),
        ),
        case(
            "a negative particle mass",
            "particle_mass",
            &["greater than 0", "-1"],
            changed(|s| s["particle_mass"] = json!(-1.0)),
        ),
        case(
            "a zero spacing",
            "grid.spacing",
            &["greater than 0"],
            changed(|s| s["grid"]["spacing"] = json!(0.0)),
        ),
        case(
            "nx = 0",
            "grid.nx",
            &["between 1 and 2048", "got 0"],
            changed(|s| s["grid"]["nx"] = json!(0)),
        ),
        case(
            "2048 x 2048 particles, over MAX_PARTICLES",
            "grid",
            &["at most 1048576", "4194304"],
            changed(|s| {
                s["grid"]["nx"] = json!(2048);
                s["grid"]["ny"] = json!(2048);
            }),
        ),
        case(
            "nx = 40000, over MAX_SIDE",
            "grid.nx",
            &["between 1 and 2048", "40000"],
            changed(|s| s["grid"]["nx"] = json!(40000)),
        ),
        case(
            "an unknown top-level field",
            "colour",
            &["not a field", "expected"],
            changed(|s| s["colour"] = json!("red")),
        ),
        case(
            "an unknown nested field",
            "grid.colour",
            &["not a field", "expected"],
            changed(|s| s["grid"]["colour"] = json!("red")),
        ),
        case(
            "a pin point outside the grid",
            "pins.points[0]",
            &["outside", "15 x 15"],
            changed(|s| s["pins"]["points"] = json!([[15, 0]])),
        ),
        case(
            "a beeman dt above the explicit stability bound",
            "integrator.dt",
            &["must be at most", "beeman", "stability"],
            changed(|s| {
                s["integrator"]["dt"] = json!(0.05);
                s["springs"]["stiffness"] = json!(1e4);
                // Keep record_interval >= dt so that the bound is what fails.
                s["run"]["record_interval"] = json!(0.05);
            }),
        ),
        case(
            "nx given as a string",
            "grid.nx",
            &["invalid type", "string"],
            changed(|s| s["grid"]["nx"] = json!("15")),
        ),
        case(
            "a negative stiffness",
            "springs.stiffness",
            &["greater than 0"],
            changed(|s| s["springs"]["stiffness"] = json!(-1e4)),
        ),
        case(
            "topology 6",
            "springs.topology",
            &["4, 8 or 12", "got 6"],
            changed(|s| s["springs"]["topology"] = json!(6)),
        ),
        case(
            "an unknown integrator method",
            "integrator.method",
            &["unknown variant", "leapfrog", "beeman"],
            changed(|s| s["integrator"]["method"] = json!("leapfrog")),
        ),
        case(
            "an unknown pin preset",
            "pins.preset",
            &["unknown variant", "top_middle", "top_corners"],
            changed(|s| s["pins"]["preset"] = json!("top_middle")),
        ),
        case(
            "version 2",
            "version",
            &["must be 1", "got 2"],
            changed(|s| s["version"] = json!(2)),
        ),
        case(
            "the required springs missing",
            "springs",
            &["required", "missing"],
            changed(|s| {
                s.as_object_mut().map(|o| o.remove("springs"));
            }),
        ),
        case(
            "a record_interval smaller than dt",
            "run.record_interval",
            &["at least integrator.dt"],
            changed(|s| s["run"]["record_interval"] = json!(1e-6)),
        ),
        case(
            "a duration needing more than MAX_STEPS steps",
            "run.duration",
            &["steps", "limit of 1e10"],
            changed(|s| s["run"]["duration"] = json!(1e6)),
        ),
        case(
            "more than MAX_FRAMES frames",
            "run.record_interval",
            &["frames", "limit of 100000"],
            changed(|s| {
                s["run"]["duration"] = json!(100.0);
                s["run"]["record_interval"] = json!(1e-4);
            }),
        ),
        case(
            "a gust bound below the initial wind velocity",
            "wind.velocity[0]",
            &["within", "wind.gusts.max[0]"],
            changed(|s| {
                s["wind"] = json!({
                    "viscosity": 1.0,
                    "velocity": [5.0, 0.0, 0.0],
                    "gusts": { "every_steps": 100, "step": [0.1, 0.1, 0.1], "max": [2.0, 2.0, 2.0] }
                });
            }),
        ),
        case(
            "gusts every 0 steps",
            "wind.gusts.every_steps",
            &["at least 1", "got 0"],
            changed(|s| {
                s["wind"] = json!({
                    "viscosity": 1.0,
                    "velocity": [1.0, 0.0, 0.0],
                    "gusts": { "every_steps": 0, "step": [0.1, 0.1, 0.1], "max": [2.0, 2.0, 2.0] }
                });
            }),
        ),
        case(
            "a negative damping",
            "damping",
            &["0 or more", "-0.5"],
            changed(|s| s["damping"] = json!(-0.5)),
        ),
        case(
            "a gravity beyond MAX_MAGNITUDE",
            "gravity[1]",
            &["within", "1e9"],
            changed(|s| s["gravity"] = json!([0.0, -1e12, 0.0])),
        ),
        case(
            "an infinite gravity (1e999 in the JSON)",
            "gravity[1]",
            &["out of range"],
            changed(|s| s["gravity"] = json!([0.0, "@@RAW@@", 0.0]))
                .replace("\"@@RAW@@\"", "-1e999"),
        ),
        case("an empty file", "spec", &["empty"], String::new()),
        case(
            "a file that is not JSON",
            "spec",
            &["not valid JSON", "line 1"],
            "this is not a cloth spec\n".to_string(),
        ),
        case(
            "trailing garbage after the JSON",
            "spec",
            &["after the JSON object"],
            changed(|_| {}) + "\n}garbage\n",
        ),
        case(
            "a bend spring override of 0",
            "springs.bend",
            &["greater than 0"],
            changed(|s| s["springs"]["bend"] = json!(0.0)),
        ),
        case(
            "a divergence_stretch of 1",
            "run.divergence_stretch",
            &["above 1", "got 1"],
            changed(|s| s["run"]["divergence_stretch"] = json!(1.0)),
        ),
        case(
            "a negative spring damper",
            "springs.damper",
            &["0 or more"],
            changed(|s| s["springs"]["damper"] = json!(-2.0)),
        ),
        case(
            "a rest window of 0",
            "run.rest.window",
            &["greater than 0"],
            changed(|s| s["run"]["rest"] = json!({ "window": 0.0 })),
        ),
        case(
            "an unknown orientation",
            "grid.orientation",
            &["unknown variant", "diagonal"],
            changed(|s| s["grid"]["orientation"] = json!("diagonal")),
        ),
        case(
            "nx beyond u32",
            "grid.nx",
            &["invalid value", "u32"],
            changed(|s| s["grid"]["nx"] = json!(5_000_000_000_u64)),
        ),
        case(
            "a strain limit of 0",
            "strain_limit.shear",
            &["greater than 0", "at most 10"],
            changed(|s| s["strain_limit"] = json!({ "shear": 0.0 })),
        ),
        case(
            "a strain limit with no sweeps",
            "strain_limit.iterations",
            &["between 1 and 1000", "got 0"],
            changed(|s| s["strain_limit"] = json!({ "iterations": 0 })),
        ),
        case(
            "a breaking strain past its bound",
            "tearing.bend",
            &["at most 100", "got 500"],
            changed(|s| s["tearing"] = json!({ "strain": 0.5, "bend": 500.0 })),
        ),
        case(
            "tearing without its strain",
            "tearing.strain",
            &["required"],
            changed(|s| s["tearing"] = json!({ "shear": 0.5 })),
        ),
        case(
            "an unknown wind model",
            "wind.model",
            &["unknown variant", "turbulent"],
            changed(|s| s["wind"] = json!({ "model": "turbulent" })),
        ),
        case(
            "aerodynamic wind with a viscosity",
            "wind.viscosity",
            &["viscous model", "aerodynamic"],
            changed(|s| s["wind"] = json!({ "model": "aerodynamic", "viscosity": 0.5 })),
        ),
        case(
            "an air density on the viscous model",
            "wind.air_density",
            &["aerodynamic model"],
            changed(|s| s["wind"] = json!({ "viscosity": 0.5, "air_density": 1.2 })),
        ),
        case(
            "a negative drag coefficient",
            "wind.drag_coefficient",
            &["between 0 and 1000", "-1"],
            changed(|s| s["wind"] = json!({ "model": "aerodynamic", "drag_coefficient": -1.0 })),
        ),
    ]
}

/// Write `text` to a fresh spec file in `dir`.
fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let file: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let path = dir.join(format!("{file}.json"));
    std::fs::write(&path, text).expect("write spec file");
    path
}

fn telar(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(TELAR)
        .args(args)
        .output()
        .expect("start the telar binary")
}

fn validate(spec: &Path) -> Output {
    telar(&["validate".as_ref(), spec.as_os_str()])
}

fn run_quiet(spec: &Path, out: &Path) -> Output {
    telar(&[
        "run".as_ref(),
        spec.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ])
}

/// Everything wrong with how `output` refused `case`, or nothing.
fn refusal_problems(case: &Case, output: &Output) -> Vec<String> {
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut problems = Vec::new();
    match output.status.code() {
        Some(EXIT_BAD_SPEC) => {}
        Some(code) => problems.push(format!("exit code {code}, expected {EXIT_BAD_SPEC}")),
        None => problems.push(format!("killed by a signal ({:?})", output.status)),
    }
    if stderr.contains("panicked") {
        problems.push("stderr says it panicked".to_string());
    }
    if !stderr.contains("error: invalid spec ") {
        problems.push("stderr lacks `error: invalid spec PATH:`".to_string());
    }
    let prefix = format!("  {}: ", case.field);
    match stderr.lines().find(|l| l.starts_with(&prefix)) {
        None => problems.push(format!("no error line starting {prefix:?}")),
        Some(line) => {
            for word in case.words {
                if !line.contains(word) {
                    problems.push(format!("the {:?} line lacks {word:?}", case.field));
                }
            }
        }
    }
    if !problems.is_empty() {
        problems.push(format!("stderr was:\n{stderr}"));
    }
    problems
}

#[test]
fn the_unmodified_example_validates_so_each_case_fails_for_its_one_change() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = write_spec(dir.path(), "example", &changed(|_| {}));
    let output = validate(&spec);
    assert!(
        output.status.success(),
        "the example must validate; stderr:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn every_invalid_spec_is_refused_with_exit_code_2_naming_the_field_and_the_rule() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases = cases();
    assert!(cases.len() >= 24, "only {} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let spec = write_spec(dir.path(), case.name, &case.text);
        let problems = refusal_problems(case, &validate(&spec));
        if !problems.is_empty() {
            failures.push(format!("{}:\n  {}", case.name, problems.join("\n  ")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} invalid specs were not refused properly:\n\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}

#[test]
fn every_problem_of_a_spec_is_reported_at_once() {
    let dir = tempfile::tempdir().expect("temp dir");
    let text = changed(|s| {
        s["grid"]["nx"] = json!(0);
        s["particle_mass"] = json!(-1.0);
        s["damping"] = json!(-0.5);
    });
    let spec = write_spec(dir.path(), "three_problems", &text);
    let output = validate(&spec);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(EXIT_BAD_SPEC),
        "stderr:\n{stderr}"
    );
    for field in ["grid.nx", "particle_mass", "damping"] {
        assert!(
            stderr
                .lines()
                .any(|l| l.starts_with(&format!("  {field}: "))),
            "no line for {field}; stderr:\n{stderr}"
        );
    }
}

#[test]
fn run_refuses_an_invalid_spec_without_creating_the_output_folder() {
    let dir = tempfile::tempdir().expect("temp dir");
    let chosen = ["a negative particle mass", "a NaN token in the JSON"];
    let cases: Vec<Case> = cases()
        .into_iter()
        .filter(|c| chosen.contains(&c.name))
        .collect();
    assert_eq!(cases.len(), chosen.len());
    for (k, case) in cases.iter().enumerate() {
        let spec = write_spec(dir.path(), case.name, &case.text);
        let out = dir.path().join(format!("out-{k}"));
        let output = run_quiet(&spec, &out);
        let problems = refusal_problems(case, &output);
        assert!(
            problems.is_empty(),
            "{}:\n{}",
            case.name,
            problems.join("\n")
        );
        assert!(
            !out.exists(),
            "{}: run created {}",
            case.name,
            out.display()
        );
    }
}

#[test]
fn run_refuses_an_unstable_spec_and_leaves_an_existing_output_folder_empty() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = tempfile::tempdir().expect("temp out dir");
    let case = cases()
        .into_iter()
        .find(|c| c.field == "integrator.dt")
        .expect("the unstable-dt case");
    let spec = write_spec(dir.path(), case.name, &case.text);
    let output = run_quiet(&spec, out.path());
    assert_ne!(output.status.code(), Some(0));
    let problems = refusal_problems(&case, &output);
    assert!(
        problems.is_empty(),
        "{}:\n{}",
        case.name,
        problems.join("\n")
    );
    let left: Vec<_> = std::fs::read_dir(out.path())
        .expect("read the output folder")
        .map(|e| e.map(|e| e.file_name()))
        .collect::<Result<_, _>>()
        .expect("list the output folder");
    assert!(left.is_empty(), "run wrote {left:?}");
}
