//! A study's folder: series and summary CSVs, SVG and PNG plots, a
//! `report.md` that states each finding beside the report's claim, and a
//! `summary.json` for programs.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;

use super::aggregate::{Aggregate, Stat};
use super::builtin::{Analysis, fmt};
use super::plot::{self, Chart, Series, Style};
use super::runner::RunResult;
use super::study_spec::{Plan, value_text};
use crate::io::atomic::write_atomic;
use crate::io::push_f64;

/// Unit of an observable, for axis labels.
pub fn unit(name: &str) -> &'static str {
    if name.starts_with("force") || name.starts_with("pin_reaction") {
        "N"
    } else if name.starts_with("wind_velocity") {
        "m/s"
    } else if name == "mean_separation" {
        "m"
    } else if name == "max_strain" || name == "strain_p95" || name == "broken_springs" {
        "1"
    } else {
        "J"
    }
}

fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        push_f64(out, v);
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8], files: &mut Vec<String>) -> anyhow::Result<()> {
    let path = dir.join(name);
    write_atomic(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    files.push(name.to_string());
    Ok(())
}

/// `series_<name>.csv`: time, then for each point its mean, sd, min, max
/// and the count of runs still going at that time.
fn series_csv(plan: &Plan, agg: &Aggregate, s: usize) -> String {
    let mut out = String::from("time");
    for p in &plan.points {
        let l = p.short();
        for what in ["mean", "sd", "min", "max", "n"] {
            out.push(',');
            out.push_str(&csv_field(&format!("{l} {what}")));
        }
    }
    out.push('\n');
    for (k, &t) in agg.times.iter().enumerate() {
        push_f64(&mut out, t);
        for ps in &agg.points {
            let st = &ps.series[s];
            for v in [st.mean[k], st.sd[k], st.min[k], st.max[k]] {
                out.push(',');
                num(&mut out, v);
            }
            let _ = write!(out, ",{}", st.n[k]);
        }
        out.push('\n');
    }
    out
}

/// `runs.csv`: one row per run.
fn runs_csv(plan: &Plan, results: &[RunResult]) -> String {
    let mut out = String::from("point");
    if let Some(p) = plan.points.first() {
        for s in &p.settings {
            out.push(',');
            out.push_str(&csv_field(&s.symbol));
        }
    }
    out.push_str(
        ",repetition,seed,pinned_at,same_as,status,steps,simulated_time,wall_time,time_to_rest,\
         separation_settled,peak_kinetic,final_mean_separation,final_pin_reaction_y,error\n",
    );
    for r in results {
        let _ = write!(out, "{}", r.point);
        for s in &plan.points[r.point].settings {
            out.push(',');
            out.push_str(&csv_field(&value_text(&s.value)));
        }
        let pins: Vec<String> = r.pins.iter().map(|p| p.to_string()).collect();
        let status = serde_json::to_value(r.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let _ = write!(
            out,
            ",{},{},{},{},{},{}",
            r.repetition,
            r.seed,
            pins.join(" "),
            r.same_as.map_or(String::new(), |x| x.to_string()),
            status,
            r.steps
        );
        for v in [
            r.simulated_time,
            r.wall_time,
            r.time_to_rest.unwrap_or(f64::NAN),
            r.separation_settled.unwrap_or(f64::NAN),
            r.peak_kinetic,
            r.final_mean_separation,
            r.final_pin_reaction_y,
        ] {
            out.push(',');
            num(&mut out, v);
        }
        out.push(',');
        out.push_str(&csv_field(r.error.as_deref().unwrap_or("")));
        out.push('\n');
    }
    out
}

/// `points.csv`: per point, mean and sd of each run summary.
fn points_csv(plan: &Plan, agg: &Aggregate) -> String {
    let mut out = String::from("point");
    if let Some(p) = plan.points.first() {
        for s in &p.settings {
            out.push(',');
            out.push_str(&csv_field(&s.symbol));
        }
    }
    let stats = [
        "time_to_rest",
        "separation_settled",
        "final_mean_separation",
        "peak_kinetic",
        "final_pin_reaction_y",
    ];
    for s in stats {
        let _ = write!(out, ",{s} mean,{s} sd,{s} n");
    }
    out.push_str(",runs,diverged\n");
    for (p, ps) in plan.points.iter().zip(&agg.points) {
        let _ = write!(out, "{}", p.index);
        for s in &p.settings {
            out.push(',');
            out.push_str(&csv_field(&value_text(&s.value)));
        }
        let all: [&Stat; 5] = [
            &ps.time_to_rest,
            &ps.separation_settled,
            &ps.final_mean_separation,
            &ps.peak_kinetic,
            &ps.final_pin_reaction_y,
        ];
        for st in all {
            out.push(',');
            num(&mut out, st.mean);
            out.push(',');
            num(&mut out, st.sd);
            let _ = write!(out, ",{}", st.n);
        }
        let _ = writeln!(out, ",{},{}", ps.runs, ps.diverged);
    }
    out
}

/// The chart of one series: a line per point, mean ± sd as a band.
fn series_chart(plan: &Plan, agg: &Aggregate, s: usize, analysis: &Analysis) -> Chart {
    let name = &agg.names[s];
    let series = plan
        .points
        .iter()
        .zip(&agg.points)
        .map(|(p, ps)| {
            let st = &ps.series[s];
            let band = (plan.spec.repetitions > 1).then(|| {
                (
                    st.mean.iter().zip(&st.sd).map(|(m, d)| m - d).collect(),
                    st.mean.iter().zip(&st.sd).map(|(m, d)| m + d).collect(),
                )
            });
            Series {
                label: p.legend(),
                x: agg.times.clone(),
                y: st.mean.clone(),
                band,
                style: Style::Line,
            }
        })
        .collect();
    Chart {
        title: format!("{} — {}", plan.spec.name, name.replace('_', " ")),
        x_label: "time (s)".into(),
        y_label: format!("{} ({})", name.replace('_', " "), unit(name)),
        series,
        references: analysis
            .references
            .iter()
            .filter(|(n, _)| n == name)
            .map(|(_, r)| r.clone())
            .collect(),
        log_y: analysis.log_series.iter().any(|n| n == name),
    }
}

/// What a finished study wrote and found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Outcome {
    pub name: String,
    pub title: String,
    pub runs: usize,
    pub diverged: usize,
    pub threads: usize,
    /// s.
    pub wall_time: f64,
    pub findings: Vec<super::builtin::Finding>,
    /// File names in the study's folder.
    pub files: Vec<String>,
}

/// How a study was run, for the report.
#[derive(Debug, Clone)]
pub struct RunInfo<'a> {
    /// The command line, quoted in the report.
    pub command: &'a str,
    pub threads: usize,
    /// s.
    pub wall_time: f64,
}

/// Write every output file of a study into `dir` (created if missing).
pub fn write_all(
    dir: &Path,
    plan: &Plan,
    results: &[RunResult],
    agg: &Aggregate,
    analysis: &Analysis,
    info: &RunInfo<'_>,
) -> anyhow::Result<Outcome> {
    let RunInfo {
        command,
        threads,
        wall_time,
    } = *info;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create study folder {}", dir.display()))?;
    let mut files = Vec::new();
    let spec = serde_json::to_vec_pretty(&plan.spec).context("cannot encode study.json")?;
    write(dir, "study.json", &spec, &mut files)?;
    write(
        dir,
        "runs.csv",
        runs_csv(plan, results).as_bytes(),
        &mut files,
    )?;
    write(
        dir,
        "points.csv",
        points_csv(plan, agg).as_bytes(),
        &mut files,
    )?;
    let mut plots = Vec::new();
    for (s, name) in agg.names.iter().enumerate() {
        write(
            dir,
            &format!("series_{name}.csv"),
            series_csv(plan, agg, s).as_bytes(),
            &mut files,
        )?;
        plots.push((name.clone(), series_chart(plan, agg, s, analysis)));
    }
    plots.extend(analysis.charts.iter().cloned());
    let mut plot_files = Vec::new();
    for (stem, chart) in &plots {
        let svg = format!("{stem}.svg");
        plot::write_svg(chart, &dir.join(&svg))?;
        files.push(svg.clone());
        let png = format!("{stem}.png");
        plot::write_png(chart, &dir.join(&png))?;
        files.push(png);
        plot_files.push((chart.title.clone(), svg));
    }
    let diverged: usize = agg.points.iter().map(|p| p.diverged).sum();
    let report = report_md(
        plan,
        agg,
        analysis,
        command,
        threads,
        wall_time,
        &plot_files,
        diverged,
    );
    write(dir, "report.md", report.as_bytes(), &mut files)?;
    files.push("summary.json".into());
    let outcome = Outcome {
        name: plan.spec.name.clone(),
        title: plan.spec.title.clone(),
        runs: results.len(),
        diverged,
        threads,
        wall_time,
        findings: analysis.findings.clone(),
        files,
    };
    let json = serde_json::to_vec_pretty(&outcome).context("cannot encode summary.json")?;
    let path = dir.join("summary.json");
    write_atomic(&path, &json).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(outcome)
}

#[allow(clippy::too_many_arguments)]
fn report_md(
    plan: &Plan,
    agg: &Aggregate,
    analysis: &Analysis,
    command: &str,
    threads: usize,
    wall_time: f64,
    plots: &[(String, String)],
    diverged: usize,
) -> String {
    let spec = &plan.spec;
    let base = &spec.base;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# {}\n",
        if spec.title.is_empty() {
            &spec.name
        } else {
            &spec.title
        }
    );
    let _ = writeln!(md, "Command: `{command}`\n");
    let _ = writeln!(
        md,
        "{} points x {} repetitions = {} runs on {threads} threads in {:.1} s wall{}.",
        plan.points.len(),
        spec.repetitions,
        plan.runs(),
        wall_time,
        if diverged > 0 {
            format!("; **{diverged} runs diverged** (see runs.csv)")
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        md,
        "Base cloth: {} x {} particles, spacing {} m, {} kg each, topology {}, K = {} N/m, \
         c = {} kg/s, {} at dt = {} s, {} s per run (frames every {} s){}{}.\n",
        base.grid.nx,
        base.grid.ny,
        base.grid.spacing,
        base.particle_mass,
        base.springs.topology,
        fmt(base.springs.stiffness),
        base.damping,
        base.integrator.method.name(),
        base.integrator.dt,
        base.run.duration,
        base.run.record_interval,
        if base.run.stop_at_rest {
            ", stopping at rest"
        } else {
            ""
        },
        if spec.jitter > 0.0 {
            format!(
                "; each repetition offsets every free particle by up to {} m at random",
                spec.jitter
            )
        } else {
            String::new()
        }
    );
    if !analysis.findings.is_empty() {
        md.push_str("## Findings\n\n");
        for f in &analysis.findings {
            let _ = writeln!(
                md,
                "- **Report:** {}\n  **Measured:** {}\n  **Verdict:** {}\n",
                f.claim,
                f.measured,
                if f.holds { "holds" } else { "does not hold" }
            );
        }
    }
    md.push_str("## Per point\n\n| point | runs | time to rest (s) | separation settled (s) | final mean separation (m) | peak kinetic (J) |\n|---|---|---|---|---|---|\n");
    let cell = |s: &Stat| {
        if s.n == 0 {
            "—".to_string()
        } else {
            format!("{} ± {} (n = {})", fmt(s.mean), fmt(s.sd), s.n)
        }
    };
    for (p, ps) in plan.points.iter().zip(&agg.points) {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            p.legend(),
            ps.runs,
            cell(&ps.time_to_rest),
            cell(&ps.separation_settled),
            cell(&ps.final_mean_separation),
            cell(&ps.peak_kinetic)
        );
    }
    md.push_str("\n## Plots\n\n");
    for (title, file) in plots {
        let _ = writeln!(md, "![{title}]({file})\n");
    }
    for n in &analysis.notes {
        let _ = writeln!(md, "{n}\n");
    }
    md.push_str(
        "## Files\n\n- `series_<observable>.csv`: time, then per point the mean, sd, min and max \
         over the repetitions still running, and their count.\n- `runs.csv`: one row per run \
         (seed, `pinned_at`: the random pins' positions along the edge, `same_as`: the repetition \
         it repeats exactly, copied rather than run again, status, time to rest, ...).\n- `points.csv`: per point, mean and sd of the \
         run summaries.\n- `study.json`: the study as run; `summary.json`: findings and files.\n",
    );
    md
}
