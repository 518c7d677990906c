//! `telar run`: the files it writes, rest, divergence, exit codes.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn write_spec(dir: &Path, spec: &Value) -> std::path::PathBuf {
    let path = dir.join("spec.json");
    std::fs::write(&path, serde_json::to_vec_pretty(spec).expect("json")).expect("write");
    path
}

fn base() -> Value {
    serde_json::json!({
        "version": 1,
        "grid": { "nx": 6, "ny": 5, "spacing": 0.1, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 2.0,
        "pins": { "preset": "top_edge" },
        "integrator": { "method": "beeman", "dt": 1e-4 },
        "run": { "duration": 0.2, "record_interval": 0.01 },
        "seed": 1
    })
}

fn telar(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(args)
        .output()
        .expect("run telar")
}

#[test]
fn a_run_writes_whole_frames_a_series_row_per_frame_and_a_summary() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = write_spec(dir.path(), &base());
    let out = dir.path().join("out");
    let o = telar(&[
        "run",
        spec.to_str().unwrap_or_default(),
        "--out",
        out.to_str().unwrap_or_default(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["status"], "finished");
    assert_eq!(summary["steps"], 2000);
    assert_eq!(summary["frames"], 21);
    assert_eq!(summary["particles"], 30);
    assert_eq!(summary["spec"]["grid"]["nx"], 6);
    let csv = std::fs::read_to_string(out.join("series.csv")).expect("csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 22, "header + 21 rows");
    let columns = lines[0].split(',').count();
    assert!(lines[0].starts_with("step,time,kinetic,elastic,gravitational"));
    for l in &lines[1..] {
        assert_eq!(l.split(',').count(), columns);
        assert!(
            l.split(',')
                .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)),
            "{l}"
        );
    }
    let xyz = std::fs::read_to_string(out.join("trajectory.xyz")).expect("xyz");
    let lines: Vec<&str> = xyz.lines().collect();
    assert_eq!(lines.len(), 21 * 32, "21 frames of 2 + 30 lines");
    for frame in lines.chunks(32) {
        assert_eq!(frame[0], "30");
        assert!(frame[1].starts_with(
            "Properties=species:S:1:pos:R:3:velo:R:3:strain_energy:R:1:pinned:I:1 Time="
        ));
        assert!(frame[1].ends_with("pbc=\"F F F\""));
        for p in &frame[2..] {
            let f: Vec<&str> = p.split(' ').collect();
            assert_eq!(f.len(), 9);
            assert_eq!(f[0], "X");
        }
    }
    let pinned: usize = lines[2..32].iter().filter(|l| l.ends_with(" 1")).count();
    assert_eq!(pinned, 6);
}

#[test]
fn a_run_can_stop_once_the_cloth_is_at_rest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut spec = base();
    spec["damping"] = 20.0.into();
    spec["run"] = serde_json::json!({ "duration": 10.0, "record_interval": 0.01, "stop_at_rest": true,
        "rest": { "kinetic_per_particle": 1e-8, "gravity_change": 1e-6, "window": 0.1 } });
    let path = write_spec(dir.path(), &spec);
    let out = dir.path().join("out");
    let o = telar(&[
        "run",
        path.to_str().unwrap_or_default(),
        "--out",
        out.to_str().unwrap_or_default(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["status"], "at_rest");
    let rest = summary["time_to_rest"].as_f64().expect("time to rest");
    let t = summary["simulated_time"].as_f64().expect("time");
    assert!(
        rest > 0.05 && rest < t && t < 10.0,
        "rest at {rest} s, stopped at {t} s"
    );
    assert!(
        summary["final_observables"]["kinetic"]
            .as_f64()
            .expect("ke")
            < 30.0 * 1e-8
    );
}

#[test]
fn a_runaway_stretch_ends_the_run_as_diverged_with_the_particle_and_exit_code_3() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut spec = base();
    spec["springs"]["stiffness"] = 50.0.into();
    spec["run"]["divergence_stretch"] = 1.05.into();
    let path = write_spec(dir.path(), &spec);
    let out = dir.path().join("out");
    let o = telar(&[
        "run",
        path.to_str().unwrap_or_default(),
        "--out",
        out.to_str().unwrap_or_default(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("diverged at step") && stderr.contains("particle ("),
        "{stderr}"
    );
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["status"], "diverged");
    assert!(
        summary["error"]
            .as_str()
            .expect("error")
            .contains("run.divergence_stretch")
    );
    // The trajectory holds whole frames up to the divergence.
    let xyz = std::fs::read_to_string(out.join("trajectory.xyz")).expect("xyz");
    assert_eq!(xyz.lines().count() % 32, 0);
    assert_eq!(
        (xyz.lines().count() / 32) as u64,
        summary["frames"].as_u64().expect("frames")
    );
}

#[test]
fn validate_prints_the_stability_bound() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_spec(dir.path(), &base());
    let o = telar(&["validate", path.to_str().unwrap_or_default()]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.starts_with("ok: 6 x 5 particles, 6 pinned") && text.contains("stable below"),
        "{text}"
    );
}

#[test]
fn every_example_spec_validates() {
    let mut n = 0;
    for entry in
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples")).expect("examples")
    {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "json") {
            let o = telar(&["validate", path.to_str().unwrap_or_default()]);
            assert!(
                o.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            n += 1;
        }
    }
    assert!(n >= 5, "found {n} example specs");
}

#[test]
fn equilibrium_writes_the_rest_shape_and_its_energies_and_refuses_bad_options_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = write_spec(dir.path(), &base());
    let out = dir.path().join("eq");
    let (spec, out_s) = (
        spec.to_str().unwrap_or_default(),
        out.to_str().unwrap_or_default(),
    );
    let o = telar(&["equilibrium", spec, "--out", out_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_slice(&std::fs::read(out.join("equilibrium.json")).expect("json"))
            .expect("json");
    assert_eq!(report["converged"], true);
    assert_eq!(report["particles"], 30);
    assert!(report["energy"]["total"].as_f64().expect("total") < 0.0);
    let xyz = std::fs::read_to_string(out.join("equilibrium.xyz")).expect("xyz");
    assert_eq!(xyz.lines().count(), 32, "one frame of 30 particles");
    let o = telar(&["equilibrium", spec, "--out", out_s, "--tolerance", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tolerance"));
}
