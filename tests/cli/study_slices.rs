//! `telar study plan`, `run-slice` in four separate processes (each told
//! its slice by `JOB_COMPLETION_INDEX`, as a Kubernetes Indexed Job's pods
//! are), then `aggregate`: the same files as `telar study` in one process,
//! but for wall times and the command quoted; a slice killed mid-way and
//! run again does only the rest, and the study completes the same.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn telar(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(args)
        .output()
        .expect("run telar")
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}: {}{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

use crate::common::study_files::same_files;

fn s(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// Slices 0..4 of the plan in `dir`, four processes at once.
fn four_slices(dir: &Path) {
    let children: Vec<_> = (0..4)
        .map(|i| {
            Command::new(env!("CARGO_BIN_EXE_telar"))
                .args(["study", "run-slice", s(dir), "--threads", "1", "--quiet"])
                .env("JOB_COMPLETION_INDEX", i.to_string())
                .output()
        })
        .collect();
    for (i, c) in children.into_iter().enumerate() {
        let out = ok(&c.expect("run a slice"));
        assert!(out.contains(&format!("slice {i} of 4")), "{out}");
    }
}

#[test]
fn forces_over_time_in_four_slices_gives_the_local_studys_files() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let local = tmp.path().join("local");
    ok(&telar(&[
        "study",
        "forces-over-time",
        "--quick",
        "--quiet",
        "--out",
        s(&local),
    ]));
    let plan = tmp.path().join("plan");
    let out = ok(&telar(&[
        "study",
        "plan",
        "forces-over-time",
        "--quick",
        "--slices",
        "4",
        "--out",
        s(&plan),
    ]));
    assert!(out.contains("planned for 4 slices"), "{out}");
    four_slices(&plan);
    let out = ok(&telar(&["study", "aggregate", s(&plan)]));
    assert!(!out.contains("not finished"), "{out}");
    same_files(&local.join("forces-over-time"), &plan);
    let report = std::fs::read_to_string(plan.join("report.md")).expect("report");
    assert!(
        report.contains("in 4 slices, then `telar study aggregate"),
        "{report}"
    );
}

/// 12 runs (2 x 2 points, 3 repetitions) of a 12 x 12 cloth for 1.5 s.
fn sweep(dir: &Path) -> PathBuf {
    let path = dir.join("sweep.json");
    let spec = crate::common::study_files::sweep(12, 1.5, 3, 5);
    std::fs::write(&path, spec.to_string()).expect("write the sweep");
    path
}

fn finished_runs(plan: &Path) -> usize {
    std::fs::read_dir(plan.join("runs"))
        .expect("runs")
        .filter(|e| {
            let n = e.as_ref().expect("entry").file_name();
            let n = n.to_string_lossy();
            n.ends_with(".json") && !n.starts_with('.')
        })
        .count()
}

#[test]
fn a_sweep_in_slices_with_one_killed_and_run_again_completes_the_same() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let study = sweep(tmp.path());
    let local = tmp.path().join("local");
    ok(&telar(&[
        "study",
        s(&study),
        "--quiet",
        "--threads",
        "2",
        "--out",
        s(&local),
    ]));
    let plan = tmp.path().join("plan");
    ok(&telar(&[
        "study",
        "plan",
        s(&study),
        "--slices",
        "2",
        "--out",
        s(&plan),
    ]));
    // An aggregate before any run is a clear error.
    let early = telar(&["study", "aggregate", s(&plan)]);
    assert_eq!(early.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&early.stderr).contains("run its slices first"));

    // Slice 0 (6 runs) killed once its first run is written.
    let mut child = Command::new(env!("CARGO_BIN_EXE_telar"))
        .args([
            "study",
            "run-slice",
            s(&plan),
            "--index",
            "0",
            "--threads",
            "1",
            "--quiet",
        ])
        .spawn()
        .expect("start slice 0");
    let start = Instant::now();
    while finished_runs(&plan) == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no run finished"
        );
        assert!(
            child.try_wait().expect("wait").is_none(),
            "slice 0 ended before it was killed"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().expect("kill slice 0");
    child.wait().expect("reap slice 0");
    let done = finished_runs(&plan);
    assert!(
        (1..6).contains(&done),
        "{done} runs of 6 were written when it was killed"
    );

    // The aggregate of what is there says what is missing.
    let out = ok(&telar(&["study", "aggregate", s(&plan)]));
    assert!(
        out.contains(&format!("{} not finished yet", 12 - done)),
        "{out}"
    );

    // Slice 0 again: only the rest; then slice 1.
    let out = ok(&telar(&[
        "study",
        "run-slice",
        s(&plan),
        "--index",
        "0",
        "--quiet",
    ]));
    assert!(
        out.contains(&format!(
            "6 runs, {} run now, {done} found finished",
            6 - done
        )),
        "{out}"
    );
    let out = ok(&telar(&[
        "study",
        "run-slice",
        s(&plan),
        "--index",
        "1",
        "--count",
        "2",
        "--quiet",
    ]));
    assert!(out.contains("6 runs, 6 run now, 0 found finished"), "{out}");
    let out = ok(&telar(&["study", "aggregate", s(&plan)]));
    assert!(!out.contains("not finished"), "{out}");
    same_files(&local.join("sweep"), &plan);

    // The sweep docs/deploy.md measures plans (it is a study spec).
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/studies/sweep-damping-stiffness.json"
    );
    let out = ok(&telar(&[
        "study",
        "plan",
        example,
        "--slices",
        "4",
        "--out",
        s(&tmp.path().join("example")),
    ]));
    assert!(
        out.contains("sweep: 12 runs, planned for 4 slices"),
        "{out}"
    );

    // A slice out of range, and a folder with no plan: clear errors.
    let bad = telar(&["study", "run-slice", s(&plan), "--index", "2"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("must be below the count"));
    let none = telar(&["study", "run-slice", s(tmp.path()), "--index", "0"]);
    assert_eq!(none.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&none.stderr).contains("cannot read the plan"));
}
