//! `telar study plan | run-slice | aggregate`: a study run in slices by
//! separate processes (the pods of a Kubernetes Indexed Job, each with its
//! `JOB_COMPLETION_INDEX`) over a shared folder, then aggregated into the
//! files `telar study` writes (`study::slices`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;

use super::run_command::EXIT_BAD_SPEC;
use super::study_command::{Tuning, quoted, tuned_source};
use crate::study::{Progress, slices};

/// The three steps of a study in slices.
#[derive(Debug, clap::Subcommand)]
pub enum Sliced {
    /// Plan a study into a folder: DIR/plan.json lists every run, numbered,
    /// with its seed; DIR/runs/ receives them.
    Plan(PlanArgs),
    /// Run one slice of a planned study (every COUNT-th run from the
    /// INDEX-th), skipping runs already finished; each run is written
    /// whole to DIR/runs/.
    RunSlice(RunSliceArgs),
    /// Write the study's files (CSVs, plots, report.md, summary.json) into
    /// DIR from the runs finished there.
    Aggregate(AggregateArgs),
}

/// Arguments of `telar study plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// A built-in study or a study spec (JSON file), as for `telar study`.
    pub study: String,
    /// The plan's folder (shared by every slice).
    #[arg(long)]
    pub out: PathBuf,
    /// The slices it is planned for (run-slice's default --count).
    #[arg(long, default_value_t = 1)]
    pub slices: usize,
    #[command(flatten)]
    pub tuning: Tuning,
}

/// Arguments of `telar study run-slice`.
#[derive(Debug, clap::Args)]
pub struct RunSliceArgs {
    /// The plan's folder.
    pub dir: PathBuf,
    /// This slice, 0 to COUNT - 1 (a Kubernetes Indexed Job sets
    /// JOB_COMPLETION_INDEX in each pod).
    #[arg(long, env = "JOB_COMPLETION_INDEX")]
    pub index: usize,
    /// How many slices there are (default: the plan's --slices).
    #[arg(long)]
    pub count: Option<usize>,
    /// Worker threads, one run each (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No line per finished run.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `telar study aggregate`.
#[derive(Debug, clap::Args)]
pub struct AggregateArgs {
    /// The plan's folder.
    pub dir: PathBuf,
}

pub fn run(command: Sliced) -> ExitCode {
    match command {
        Sliced::Plan(a) => plan(a),
        Sliced::RunSlice(a) => run_slice(a),
        Sliced::Aggregate(a) => aggregate(a),
    }
}

fn plan(a: PlanArgs) -> ExitCode {
    let source = match tuned_source(&a.study, &a.tuning) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_SPEC);
        }
    };
    let command = quoted("study plan", &a.study, &a.tuning);
    match slices::write_plan(&source, &a.out, a.slices, &command) {
        Ok((file, plan)) => {
            let to_run = file.runs.iter().filter(|r| r.repeats.is_none()).count();
            let repeats = file.runs.len() - to_run;
            println!(
                "{}: {} runs{}, planned for {} slices in {}",
                plan.spec.name,
                file.runs.len(),
                if repeats > 0 {
                    format!(" ({to_run} to run; {repeats} repeat one exactly and are copied)")
                } else {
                    String::new()
                },
                file.slices,
                a.out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(EXIT_BAD_SPEC)
        }
    }
}

fn run_slice(a: RunSliceArgs) -> ExitCode {
    let count = match a.count {
        Some(c) => c,
        None => match slices::read_plan(&a.dir) {
            Ok(f) => f.slices,
            Err(e) => {
                eprintln!("error: {e:#}");
                return ExitCode::FAILURE;
            }
        },
    };
    let threads = a.threads.unwrap_or_else(super::default_threads).max(1);
    let progress = Progress::default();
    let quiet = a.quiet;
    let on_done = |r: &crate::study::RunResult| {
        if !quiet {
            println!(
                "run point {} repetition {}: {:?} in {:.2} s",
                r.point, r.repetition, r.status, r.wall_time
            );
        }
    };
    match slices::run_slice(&a.dir, a.index, count, threads, &progress, &on_done) {
        Ok(done) => {
            println!(
                "slice {} of {count}: {} runs, {} run now, {} found finished",
                a.index,
                done.runs,
                progress.runs_done.load(Ordering::Relaxed),
                done.skipped
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: slice {} of {count}: {e:#}", a.index);
            ExitCode::FAILURE
        }
    }
}

fn aggregate(a: AggregateArgs) -> ExitCode {
    let command = format!("telar study aggregate {}", a.dir.display());
    match slices::aggregate(&a.dir, &command) {
        Ok(done) => {
            let o = &done.outcome;
            println!(
                "{}: {} runs aggregated into {}{}",
                o.name,
                o.runs,
                a.dir.display(),
                if done.missing > 0 {
                    format!("; {} not finished yet, left out", done.missing)
                } else {
                    String::new()
                }
            );
            for f in &o.findings {
                println!(
                    "  [{}] {}",
                    if f.holds { "holds" } else { "does not hold" },
                    f.claim
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
