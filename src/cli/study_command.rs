//! `telar study`: one of the report's studies by name, or a sweep from a
//! study spec file.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use super::run_command::EXIT_BAD_SPEC;
use crate::cloth::spec::Method;
use crate::study::{self, BUILTINS, Progress, Scale, Source};

/// Arguments of `telar study`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct StudyArgs {
    /// A study in slices for separate processes: plan, run-slice, aggregate.
    #[command(subcommand)]
    pub sliced: Option<super::study_slices_command::Sliced>,
    /// A built-in study (separation-vs-k, damping-vs-kinetic-energy,
    /// forces-over-time, rest-time-vs-support) or a study spec (JSON file).
    #[arg(required = true)]
    pub study: Option<String>,
    /// Folder that receives the study's own folder.
    #[arg(long, default_value = "studies")]
    pub out: PathBuf,
    /// Worker threads, one run each (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub tuning: Tuning,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// How a study's runs are changed from its own, for `telar study` and
/// `telar study plan`.
#[derive(Debug, clap::Args)]
pub struct Tuning {
    /// A built-in study's shortened version (fewer and shorter runs).
    #[arg(long)]
    pub quick: bool,
    /// Time step for every run, s, in place of the study's own (the full
    /// separation-vs-k and rest-time-vs-support step at the report's 1e-5 s,
    /// whose findings change at larger steps; the other two and every
    /// --quick version at 1e-4 s, where their numbers are those of 1e-5 s:
    /// see docs/studies.md).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Integrator for every run, in place of the study's own (for example
    /// implicit_euler or bdf2, with a --dt they allow such as 1e-2).
    #[arg(long)]
    pub method: Option<String>,
}

/// The study named or read from a file.
pub fn source(name: &str, quick: bool) -> Result<Source, String> {
    let scale = if quick { Scale::Quick } else { Scale::Full };
    if let Some(b) = study::builtin(name) {
        return Ok(Source::Builtin(b, scale));
    }
    let path = Path::new(name);
    if !path.exists() {
        let names: Vec<&str> = BUILTINS.iter().map(|b| b.name).collect();
        return Err(format!(
            "{name} is neither a built-in study ({}) nor a file",
            names.join(", ")
        ));
    }
    if quick {
        return Err("--quick applies to built-in studies only".into());
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read study {}: {e}", path.display()))?;
    study::study_spec::parse(&text)
        .map(Source::Spec)
        .map_err(|e| {
            let lines: Vec<String> = e.errors.iter().map(|fe| format!("  {fe}")).collect();
            format!("invalid study {}:\n{}", path.display(), lines.join("\n"))
        })
}

/// The study named or read from a file, with `--dt` and `--method` put
/// into its spec.
pub fn tuned_source(name: &str, t: &Tuning) -> Result<Source, String> {
    let (dt, method) = (t.dt, t.method.as_deref());
    let source = source(name, t.quick)?;
    let method = method
        .map(Method::from_name)
        .transpose()
        .map_err(|e| format!("--method: {e}"))?;
    Ok(match (source, dt, method) {
        (s, None, None) => s,
        (s, dt, method) => {
            let mut spec = match s {
                Source::Builtin(b, scale) => (b.spec)(scale),
                Source::Tuned(_, spec) | Source::Spec(spec) => spec,
            };
            if let Some(dt) = dt {
                spec.base.integrator.dt = dt;
            }
            if let Some(m) = method {
                spec.base.integrator.method = m;
            }
            match study::builtin(name) {
                Some(b) => Source::Tuned(b, spec),
                None => Source::Spec(spec),
            }
        }
    })
}

/// The command line that names a study, as the report quotes it.
pub fn quoted(what: &str, study: &str, t: &Tuning) -> String {
    format!(
        "telar {what} {study}{}{}{}",
        if t.quick { " --quick" } else { "" },
        t.dt.map_or(String::new(), |dt| format!(" --dt {dt}")),
        t.method
            .as_deref()
            .map_or(String::new(), |m| format!(" --method {m}"))
    )
}

pub fn study(args: StudyArgs) -> ExitCode {
    if let Some(sliced) = args.sliced {
        return super::study_slices_command::run(sliced);
    }
    let name = args.study.unwrap_or_default();
    let source = match tuned_source(&name, &args.tuning) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    let plan = match source.plan() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: invalid study {name}:");
            for fe in &e.errors {
                eprintln!("  {fe}");
            }
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    let threads = args.threads.unwrap_or_else(super::default_threads).max(1);
    let dir = args.out.join(&plan.spec.name);
    let command = quoted("study", &name, &args.tuning);
    let progress = Progress::default();
    let show = !args.quiet && std::io::stderr().is_terminal();
    let bar = if show {
        indicatif::ProgressBar::new(1000)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {percent}% {msg} (eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let finished = std::sync::atomic::AtomicBool::new(false);
    let outcome = std::thread::scope(|s| {
        s.spawn(|| {
            while !finished.load(Ordering::Relaxed) {
                bar.set_position((progress.fraction() * 1000.0) as u64);
                bar.set_message(format!(
                    "{}/{} runs",
                    progress.runs_done.load(Ordering::Relaxed),
                    progress.runs_total.load(Ordering::Relaxed)
                ));
                std::thread::sleep(Duration::from_millis(200));
            }
            bar.finish_and_clear();
        });
        let how = study::Execution {
            threads,
            command: &command,
            earlier: &[],
        };
        let out = study::execute(&source, &plan, &dir, how, &progress, &|_| {});
        finished.store(true, Ordering::Relaxed);
        out
    });
    match outcome {
        Ok(o) => {
            println!(
                "{}: {} runs on {} threads in {:.1} s; wrote {}",
                o.name,
                o.runs,
                o.threads,
                o.wall_time,
                dir.display()
            );
            for f in &o.findings {
                println!(
                    "  [{}] {}",
                    if f.holds { "holds" } else { "does not hold" },
                    f.claim
                );
            }
            if o.diverged > 0 {
                eprintln!("warning: {} runs diverged (see runs.csv)", o.diverged);
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
