//! The report's four studies, shortened (`--quick`: dt = 1e-4 s, fewer and
//! shorter runs): each finding checked, and every output file read back.

use std::path::Path;
use std::process::Command;

use telar::study::{self, Outcome, Progress, Scale, Source};

fn run(name: &str, dir: &Path) -> Outcome {
    let b = study::builtin(name).expect("a built-in study");
    let source = Source::Builtin(b, Scale::Quick);
    let plan = source.plan().expect("the built-in plans");
    let out = dir.join(name);
    let how = study::Execution {
        threads: 2,
        command: "test",
        earlier: &[],
    };
    let o = study::execute(&source, &plan, &out, how, &Progress::default(), &|_| {})
        .expect("the study runs");
    check_files(&out, &o);
    for f in &o.findings {
        println!(
            "{name}: [{}] {}\n    {}",
            if f.holds { "holds" } else { "does not hold" },
            f.claim,
            f.measured
        );
    }
    o
}

/// Every listed file exists and parses: CSV with a consistent column count,
/// SVG as XML, PNG by signature, the report with a verdict per finding.
fn check_files(dir: &Path, o: &Outcome) {
    assert!(o.files.iter().any(|f| f == "report.md"));
    assert!(o.files.iter().any(|f| f == "runs.csv"));
    assert!(o.files.iter().any(|f| f.starts_with("series_")));
    for f in &o.files {
        let path = dir.join(f);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!bytes.is_empty(), "{f} is empty");
        if f.ends_with(".csv") {
            let text = String::from_utf8(bytes).expect("CSV is UTF-8");
            let mut lines = text.lines();
            let header = lines.next().expect("a header");
            let cols = header.split(',').count();
            let mut rows = 0;
            for line in lines {
                // runs.csv may quote an error message; the others are plain.
                if !line.contains('"') {
                    assert_eq!(line.split(',').count(), cols, "{f}: {line}");
                }
                rows += 1;
            }
            assert!(rows > 0, "{f} has no rows");
            if f.starts_with("series_") {
                assert_eq!(header.split(',').next(), Some("time"));
                // time, then mean, sd, min, max, n per point.
                assert_eq!((cols - 1) % 5, 0, "{f}: {header}");
                assert!(header.contains(" mean,"), "{f}: {header}");
            }
        } else if f.ends_with(".svg") {
            let text = String::from_utf8(bytes).expect("SVG is UTF-8");
            let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{f}: {e}"));
            assert_eq!(doc.root_element().tag_name().name(), "svg");
            assert!(
                doc.descendants().any(|n| n.has_tag_name("text")),
                "{f} has no text"
            );
        } else if f.ends_with(".png") {
            assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{f} is not a PNG");
        } else if f.ends_with(".json") {
            serde_json::from_slice::<serde_json::Value>(&bytes)
                .unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }
    let report = std::fs::read_to_string(dir.join("report.md")).expect("test data");
    for f in &o.findings {
        assert!(report.contains(&f.claim), "report.md lacks {}", f.claim);
    }
    assert_eq!(
        report.matches("**Verdict:**").count(),
        o.findings.len(),
        "one verdict per finding"
    );
}

fn finding<'a>(o: &'a Outcome, starts: &str) -> &'a study::Finding {
    o.findings
        .iter()
        .find(|f| f.claim.starts_with(starts))
        .unwrap_or_else(|| panic!("no finding starting {starts:?}"))
}

#[test]
fn separation_is_ordered_by_stiffness() {
    let dir = tempfile::tempdir().expect("test data");
    let o = run("separation-vs-k", dir.path());
    let f = finding(&o, "The smaller K, the larger");
    assert!(f.holds, "{}", f.measured);
    // The settled values, from the series file: K = 100 stretches most.
    let text = std::fs::read_to_string(
        dir.path()
            .join("separation-vs-k")
            .join("series_mean_separation.csv"),
    )
    .expect("test data");
    let last: Vec<f64> = text
        .lines()
        .last()
        .expect("test data")
        .split(',')
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect();
    // Columns: time, then 5 per point in K order 100, 1e4, 1e5.
    let (k100, k1e4, k1e5) = (last[1], last[6], last[11]);
    assert!(k100 > k1e4 && k1e4 > k1e5, "{k100} {k1e4} {k1e5}");
}

#[test]
fn kinetic_energy_is_ordered_by_damping() {
    let dir = tempfile::tempdir().expect("test data");
    let o = run("damping-vs-kinetic-energy", dir.path());
    let f = finding(&o, "The larger c");
    assert!(f.holds, "{}", f.measured);
}

#[test]
fn at_first_only_gravity_acts_and_the_cloth_passes_its_equilibrium_twice() {
    let dir = tempfile::tempdir().expect("test data");
    let o = run("forces-over-time", dir.path());
    let f = finding(&o, "At first the only force");
    assert!(f.holds, "{}", f.measured);
    let f = finding(&o, "Falling, the cloth passes");
    assert!(f.holds, "{}", f.measured);
}

/// `telar study ARGS --quiet --out DIR`, which must succeed; its stdout.
fn cli_study(args: &[&str], dir: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_telar"))
        .arg("study")
        .args(args)
        .args(["--quiet", "--out"])
        .arg(dir)
        .output()
        .expect("test data");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_cli_runs_a_study_by_name() {
    let dir = tempfile::tempdir().expect("test data");
    let stdout = cli_study(&["forces-over-time", "--quick"], dir.path());
    assert!(
        stdout.contains("[holds] At first the only force acting is gravity."),
        "{stdout}"
    );
    assert!(dir.path().join("forces-over-time/report.md").exists());
    // A name that is neither a built-in nor a file: exit 2, named.
    let bad = Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(["study", "no-such-study"])
        .output()
        .expect("test data");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no-such-study"));
}

/// `--method` and `--dt` set every run's integrator: the forces study with
/// implicit Euler at a step Beeman could not take reaches the same
/// findings, and an unknown method is refused by name.
#[test]
fn the_cli_runs_a_study_with_another_integrator() {
    let dir = tempfile::tempdir().expect("test data");
    let stdout = cli_study(
        &[
            "forces-over-time",
            "--quick",
            "--method",
            "implicit_euler",
            "--dt",
            "1e-2",
        ],
        dir.path(),
    );
    assert!(!stdout.contains("[does not hold]"), "{stdout}");
    let study: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("forces-over-time/study.json"))
            .expect("study.json"),
    )
    .expect("JSON");
    assert_eq!(study["base"]["integrator"]["method"], "implicit_euler");
    assert_eq!(study["base"]["integrator"]["dt"], 1e-2);
    let bad = Command::new(env!("CARGO_BIN_EXE_telar"))
        .args([
            "study",
            "forces-over-time",
            "--quick",
            "--method",
            "leapfrog",
        ])
        .output()
        .expect("test data");
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--method") && err.contains("leapfrog"),
        "{err}"
    );
}

#[test]
fn a_user_sweep_from_a_file_runs_and_is_deterministic() {
    let dir = tempfile::tempdir().expect("test data");
    let mut base = telar::cloth::ClothSpec::example();
    base.grid.nx = 6;
    base.grid.ny = 6;
    base.integrator.dt = 1e-4;
    base.run.duration = 0.3;
    let spec = serde_json::json!({
        "version": 1,
        "name": "sweep",
        "base": base,
        "vary": [{"parameter": "damping", "symbol": "c", "values": [0.1, 1.0]}],
        "repetitions": 3,
        "jitter": 1e-3,
        "series": ["kinetic", "mean_separation"],
        "seed": 9
    });
    let path = dir.path().join("sweep.json");
    std::fs::write(&path, spec.to_string()).expect("test data");
    let runs = |threads: &str, out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_telar"))
            .args([
                "study",
                path.to_str().expect("test data"),
                "--quiet",
                "--threads",
                threads,
                "--out",
            ])
            .arg(dir.path().join(out))
            .output()
            .expect("test data");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(dir.path().join(out).join("sweep/series_kinetic.csv"))
            .expect("test data")
    };
    let one = runs("1", "a");
    let two = runs("2", "b");
    assert_eq!(one, two, "the same series on 1 and 2 threads");
    // Jitter makes the repetitions differ: some sd is above zero.
    let row: Vec<f64> = one
        .lines()
        .nth(10)
        .expect("test data")
        .split(',')
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect();
    assert!(row[2] > 0.0, "sd of the first point: {row:?}");
    // An invalid sweep: exit 2, the field named.
    std::fs::write(
        &path,
        r#"{"version": 1, "name": "x", "base": {}, "repetitions": 0}"#,
    )
    .expect("test data");
    let bad = Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(["study", path.to_str().expect("test data")])
        .output()
        .expect("test data");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("base"));
}

/// The report finds that more support brings the cloth to rest sooner. In
/// this model it hardly does: linear drag on every particle takes energy
/// from every mode at the same rate c/m, whatever holds the cloth, and the
/// support changes only the energy to be lost (which enters the time as a
/// logarithm). The test asserts what the physics gives; report.md states the
/// report's claim beside the numbers and its verdict.
#[test]
fn time_to_rest_is_set_by_the_damping_rate_not_the_support() {
    let dir = tempfile::tempdir().expect("test data");
    let o = run("rest-time-vs-support", dir.path());
    assert_eq!(o.findings.len(), 2);
    let text = std::fs::read_to_string(dir.path().join("rest-time-vs-support/points.csv"))
        .expect("test data");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("test data").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect("test data");
    let (mean, n, runs) = (col("time_to_rest mean"), col("time_to_rest n"), col("runs"));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let times: Vec<f64> = rows
        .iter()
        .map(|r| r[mean].parse().expect("test data"))
        .collect();
    for r in &rows {
        assert_eq!(r[n], r[runs], "every run comes to rest: {r:?}");
    }
    let avg = times.iter().sum::<f64>() / times.len() as f64;
    let spread = times.iter().cloned().fold(f64::MIN, f64::max)
        - times.iter().cloned().fold(f64::MAX, f64::min);
    println!("time to rest per support: {times:?} s, spread {spread:.2} s of {avg:.2} s");
    assert!(spread <= 0.25 * avg, "{times:?}");
    // The kinetic energy decays at about the rate c/m = 0.5 /s: over 10 s
    // the mean of the first point falls by e^-5 within a factor of 3 or so
    // (the swing trades kinetic for potential energy on the way).
    let ke = std::fs::read_to_string(dir.path().join("rest-time-vs-support/series_kinetic.csv"))
        .expect("test data");
    let at = |t: f64| -> f64 {
        ke.lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|x| x.parse().unwrap_or(f64::NAN))
                    .collect::<Vec<f64>>()
            })
            .find(|r| r[0] >= t - 1e-9)
            .map(|r| r[1])
            .expect("test data")
    };
    // Energy averaged over a second (a swing) at 5 s and at 15 s.
    let window = |t0: f64| (0..100).map(|k| at(t0 + 0.01 * k as f64)).sum::<f64>() / 100.0;
    let ratio = window(15.0) / window(5.0);
    let expected = (-0.5f64 * 10.0).exp();
    println!("kinetic energy 15 s / 5 s: {ratio:.3e}, e^(-c t/m) = {expected:.3e}");
    assert!(ratio > expected / 4.0 && ratio < expected * 4.0, "{ratio}");
}
