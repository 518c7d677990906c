//! Meshes from the command line: a builtin shape and an OBJ file run,
//! their caches written (USD text with a time sample per frame, a glb
//! whose header and JSON agree, OBJ files of the rest shape and the last
//! frame), bad meshes and bad formats refused with exit 2 naming them.
//! `scripts/test.sh` opens the same caches with usd-core, trimesh and the
//! Khronos glTF validator.

use std::path::Path;
use std::process::Command;

use serde_json::{Value, json};

fn telar(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(args)
        .output()
        .expect("run telar")
}

fn spec_with(dir: &Path, mesh: Value, pins: Value) -> String {
    let spec = json!({
        "version": 1,
        "mesh": mesh,
        "particle_mass": 0.01,
        "springs": {"stiffness": 500.0},
        "damping": 0.05,
        "pins": pins,
        "integrator": {"method": "beeman", "dt": 1e-4},
        "run": {"duration": 0.05, "record_interval": 0.01}
    });
    let path = dir.join("spec.json");
    std::fs::write(&path, spec.to_string()).expect("write");
    path.to_string_lossy().into_owned()
}

#[test]
fn a_builtin_tube_runs_and_writes_usd_glb_and_obj_caches() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = spec_with(
        dir.path(),
        json!({"builtin": "tube", "radius": 0.1, "length": 0.3, "spacing": 0.05}),
        json!({"groups": ["top"]}),
    );
    let out = dir.path().join("out");
    let o = telar(&["validate", &spec]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("a mesh of"));
    let o = telar(&[
        "run",
        &spec,
        "--out",
        out.to_str().unwrap_or_default(),
        "--quiet",
        "--format",
        "usda,glb,obj",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary"))
            .expect("json");
    let (frames, n) = (
        summary["frames"].as_u64().expect("frames") as usize,
        summary["particles"].as_u64().expect("particles") as usize,
    );
    assert_eq!(frames, 6);
    let usda = std::fs::read_to_string(out.join("cloth.usda")).expect("usda");
    assert!(usda.starts_with("#usda 1.0"));
    let samples = usda
        .lines()
        .filter(|l| {
            l.trim_start()
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
                && l.contains(": [")
        })
        .count();
    assert_eq!(samples, frames, "one time sample per frame");
    let glb = std::fs::read(out.join("cloth.glb")).expect("glb");
    assert_eq!(&glb[0..4], b"glTF");
    assert_eq!(
        u32::from_le_bytes(glb[8..12].try_into().expect("4")) as usize,
        glb.len()
    );
    let json_len = u32::from_le_bytes(glb[12..16].try_into().expect("4")) as usize;
    let doc: Value = serde_json::from_slice(&glb[20..20 + json_len]).expect("the JSON chunk");
    assert_eq!(doc["accessors"][0]["count"], n);
    assert_eq!(
        doc["meshes"][0]["primitives"][0]["targets"]
            .as_array()
            .expect("targets")
            .len(),
        frames
    );
    for name in ["rest.obj", "last.obj"] {
        let text = std::fs::read_to_string(out.join(name)).expect("obj");
        assert_eq!(
            text.lines().filter(|l| l.starts_with("v ")).count(),
            n,
            "{name}"
        );
    }
    // The last frame has moved from the rest shape.
    assert_ne!(
        std::fs::read_to_string(out.join("rest.obj")).expect("rest"),
        std::fs::read_to_string(out.join("last.obj")).expect("last")
    );
}

#[test]
fn an_obj_file_with_a_named_group_runs_pinned_by_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut obj = String::new();
    for j in 0..4 {
        for i in 0..4 {
            obj.push_str(&format!("v {} {} 0\n", 0.1 * i as f64, -0.1 * j as f64));
        }
    }
    obj.push_str("g top\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\ng body\n");
    for j in 1..3 {
        for i in 0..3 {
            let a = 4 * j + i + 1;
            obj.push_str(&format!("f {} {} {} {}\n", a, a + 4, a + 5, a + 1));
        }
    }
    let spec = spec_with(dir.path(), json!({"obj": obj}), json!({"groups": ["top"]}));
    let o = telar(&["validate", &spec]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        text.contains("16 vertices, 18 triangles") && text.contains("8 pinned"),
        "{text}"
    );
}

#[test]
fn bad_meshes_and_formats_exit_2_naming_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = spec_with(
        dir.path(),
        json!({"obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\n"}),
        json!({}),
    );
    let o = telar(&[
        "run",
        &spec,
        "--out",
        dir.path().join("o").to_str().unwrap_or_default(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("mesh.obj: triangle 1 (line 5): repeats triangle 0"),
        "{e}"
    );
    let good = spec_with(
        dir.path(),
        json!({"builtin": "disc", "spacing": 0.1}),
        json!({}),
    );
    let o = telar(&["run", &good, "--format", "fbx"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown format \"fbx\""));
}

#[test]
fn export_makes_the_caches_of_a_finished_run_folder() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = spec_with(
        dir.path(),
        json!({"builtin": "annulus", "radius": 0.3, "inner_radius": 0.1, "spacing": 0.05}),
        json!({"groups": ["inner"]}),
    );
    let run = dir.path().join("run");
    let run_s = run.to_str().unwrap_or_default();
    let o = telar(&["run", &spec, "--out", run_s, "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let caches = dir.path().join("caches");
    let caches_s = caches.to_str().unwrap_or_default();
    let o = telar(&["export", run_s, "--frame", "2", "--out", caches_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "cloth.usda",
        "cloth.glb",
        "rest.obj",
        "last.obj",
        "frame-2.obj",
    ] {
        assert!(caches.join(name).is_file(), "{name}");
    }
    let frame = std::fs::read_to_string(caches.join("frame-2.obj")).expect("obj");
    assert!(
        frame.starts_with("# telar: frame 2, t = 0.02 s"),
        "{}",
        &frame[..40]
    );
    let o = telar(&["export", run_s, "--frame", "99", "--out", caches_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--frame 99: the run has frames 0 to 5"));
    let o = telar(&["export", dir.path().to_str().unwrap_or_default()]);
    assert_eq!(o.status.code(), Some(2), "a folder that is no run");
    assert!(String::from_utf8_lossy(&o.stderr).contains("summary.json"));
}
