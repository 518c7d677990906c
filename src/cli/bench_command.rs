//! `telar bench`: telar and the reference C program on the same workload.

use std::path::PathBuf;
use std::process::ExitCode;

use super::bench_workload::{
    Measurement, build_ceiling, find_ceiling_sources, measure, run_ceiling, steps_for,
};
use crate::cloth::spec::Method;

pub fn bench(
    sizes: &[u32],
    threads: &[usize],
    methods: &[String],
    work: f64,
    ceiling: Option<PathBuf>,
    no_ceiling: bool,
) -> ExitCode {
    let mut chosen = Vec::new();
    for name in methods {
        match Method::from_name(name) {
            Ok(m) => chosen.push(m),
            Err(e) => {
                eprintln!("error: --methods: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if let Some(&n) = sizes.iter().find(|&&n| !(4..=2048).contains(&n)) {
        eprintln!("error: --sizes: each N must be between 4 and 2048, got {n}");
        return ExitCode::from(2);
    }
    if let Some(&t) = threads.iter().find(|&&t| t == 0 || t > 256) {
        eprintln!("error: --threads: each count must be between 1 and 256, got {t}");
        return ExitCode::from(2);
    }
    let reference = if no_ceiling {
        None
    } else {
        match find_ceiling_sources(ceiling.as_deref()) {
            None => {
                eprintln!("note: reference program not found (pass --ceiling DIR); no ratios");
                None
            }
            Some(src) => match build_ceiling(&src, &PathBuf::from("target/ceiling")) {
                Ok(exe) => Some(exe),
                Err(e) => {
                    eprintln!("note: {e:#}; no ratios");
                    None
                }
            },
        }
    };
    println!(
        "workload: N x N, 12 neighbours, f64, K = 1e4, c = 0.99, row 0 pinned, dt = 1e-5; about {work:.1e} particle-steps per measurement"
    );
    println!(
        "{:<18} {:>5} {:>8} {:>8} {:>11} {:>10} {:>10}",
        "program", "N", "threads", "steps", "wall s", "p-steps/s", "ratio"
    );
    let mut target = None;
    for &n in sizes {
        let steps = steps_for(n, work);
        for &t in threads {
            let c = match &reference {
                Some(exe) => match run_ceiling(exe, n, steps, t) {
                    Ok(r) => {
                        println!(
                            "{:<18} {:>5} {:>8} {:>8} {:>11.4} {:>10.3e} {:>10}",
                            "reference C", n, t, steps, r.wall_s, r.particle_steps_per_s, "1"
                        );
                        Some(r)
                    }
                    Err(e) => {
                        eprintln!("note: {e:#}");
                        None
                    }
                },
                None => None,
            };
            for &m in &chosen {
                let r: Measurement = match measure(n, m, t, steps) {
                    Ok(r) => r,
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        return ExitCode::FAILURE;
                    }
                };
                let ratio = c
                    .as_ref()
                    .map(|c| r.particle_steps_per_s / c.particle_steps_per_s);
                let used = if r.threads_used == t {
                    t.to_string()
                } else {
                    format!("{t}({})", r.threads_used)
                };
                println!(
                    "{:<18} {:>5} {:>8} {:>8} {:>11.4} {:>10.3e} {:>10}",
                    format!("telar {}", m.name()),
                    n,
                    used,
                    steps,
                    r.wall_s,
                    r.particle_steps_per_s,
                    ratio.map_or("-".into(), |x| format!("{x:.3}"))
                );
                if let (Some(c), Method::SymplecticEuler) = (&c, m) {
                    println!(
                        "    same-scheme check vs reference: mean l/L0 {:.9} vs {:.9}, max l/L0 {:.9} vs {:.9}, KE {:.6e} vs {:.6e}, min y {:.6e} vs {:.6e}",
                        r.check.mean_len_ratio,
                        c.check.mean_len_ratio,
                        r.check.max_len_ratio,
                        c.check.max_len_ratio,
                        r.check.kinetic_energy,
                        c.check.kinetic_energy,
                        r.check.min_y,
                        c.check.min_y
                    );
                }
                if n == 256 && t == 2 && m == Method::Beeman {
                    target = ratio;
                }
            }
        }
    }
    if let Some(ratio) = target {
        println!("beeman at N = 256 on 2 threads: {ratio:.3} of the reference (target 0.8)");
    }
    ExitCode::SUCCESS
}
