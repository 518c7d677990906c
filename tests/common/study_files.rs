//! A study's files made two ways compared: `telar study` in one process
//! against plan + slices + aggregate (separate processes, or a cluster's
//! Job), which differ only in wall times and the command quoted.

use std::collections::BTreeSet;
use std::path::Path;

/// `telar study`'s files in `local` and the aggregate's in `sliced` agree:
/// byte for byte, but for the wall times and the command (report.md's
/// first lines, runs.csv's wall_time column, summary.json's threads and
/// wall_time).
pub fn same_files(local: &Path, sliced: &Path) {
    let names: BTreeSet<String> = std::fs::read_dir(local)
        .expect("the local study")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.contains("report.md") && names.contains("points.csv"),
        "{names:?}"
    );
    for name in &names {
        let a = std::fs::read(local.join(name)).expect("a local file");
        let b = std::fs::read(sliced.join(name)).unwrap_or_else(|e| panic!("{name} sliced: {e}"));
        match name.as_str() {
            "report.md" => {
                let keep = |t: &[u8]| -> Vec<String> {
                    String::from_utf8_lossy(t)
                        .lines()
                        .filter(|l| !l.starts_with("Command: ") && !l.contains(" s wall"))
                        .map(str::to_string)
                        .collect()
                };
                assert_eq!(keep(&a), keep(&b), "report.md");
            }
            "runs.csv" => {
                let drop_wall = |t: &[u8]| -> Vec<String> {
                    let text = String::from_utf8_lossy(t).into_owned();
                    let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
                    let w = header
                        .iter()
                        .position(|h| *h == "wall_time")
                        .expect("a wall_time column");
                    text.lines()
                        .map(|l| {
                            let mut f: Vec<&str> = l.split(',').collect();
                            f.remove(w);
                            f.join(",")
                        })
                        .collect()
                };
                assert_eq!(drop_wall(&a), drop_wall(&b), "runs.csv");
            }
            "summary.json" => {
                let mut a: serde_json::Value = serde_json::from_slice(&a).expect("json");
                let mut b: serde_json::Value = serde_json::from_slice(&b).expect("json");
                for v in [&mut a, &mut b] {
                    let o = v.as_object_mut().expect("an object");
                    o.remove("threads");
                    o.remove("wall_time");
                }
                assert_eq!(a, b, "summary.json");
            }
            _ => assert!(a == b, "{name} differs"),
        }
    }
}

/// A sweep of 2 x 2 points (damping 0.1 and 1, stiffness 2000 and 8000),
/// `repetitions` each with jitter: an `n` x `n` cloth for `duration` s at
/// dt = 1e-4 s.
pub fn sweep(n: u32, duration: f64, repetitions: u32, seed: u64) -> serde_json::Value {
    let mut base = telar::cloth::ClothSpec::example();
    base.grid.nx = n;
    base.grid.ny = n;
    base.integrator.dt = 1e-4;
    base.run.duration = duration;
    serde_json::json!({
        "version": 1,
        "name": "sweep",
        "base": base,
        "vary": [
            {"parameter": "damping", "symbol": "c", "values": [0.1, 1.0]},
            {"parameter": "springs.stiffness", "symbol": "K", "values": [2000, 8000]}
        ],
        "repetitions": repetitions,
        "jitter": 1e-3,
        "series": ["kinetic", "mean_separation"],
        "seed": seed
    })
}
