//! Studies: sweeps of many runs, reduced to series, summaries, plots and a
//! report.
//!
//! - [`spec`]: the study document (base cloth, parameters to vary,
//!   repetitions, jitter, random pins, series) and its expansion into a
//!   [`Plan`] of checked points.
//! - [`runner`]: every run of a plan in parallel, one single-threaded
//!   simulation per run, deterministic per seed.
//! - [`aggregate`]: mean and spread over repetitions.
//! - [`builtin`]: the report's four studies with their findings checked.
//! - [`output`]: CSV, SVG/PNG ([`plot`]), `report.md`, `summary.json`.
//! - [`slices`]: a study as a plan on disk, run in slices by separate
//!   processes (a Kubernetes Indexed Job's pods), then aggregated.

pub mod aggregate;
pub mod builtin;
pub mod output;
pub mod plot;
pub mod runner;
pub mod runs_file;
pub mod slices;
pub mod study_spec;

use std::path::Path;
use std::time::Instant;

pub use aggregate::Aggregate;
pub use builtin::{Analysis, BUILTINS, Builtin, Finding, Scale, builtin};
pub use output::Outcome;
pub use runner::{Progress, RunResult};
pub use study_spec::{Plan, StudySpec, plan};

/// What to run: a named built-in, a built-in with its spec changed (a
/// different time step, say: its findings are still checked), or a user's
/// sweep.
#[derive(Debug, Clone)]
pub enum Source {
    Builtin(Builtin, Scale),
    Tuned(Builtin, StudySpec),
    Spec(StudySpec),
}

impl Source {
    /// Check it and expand it into a plan.
    pub fn plan(&self) -> Result<Plan, crate::cloth::SpecError> {
        match self {
            Source::Builtin(b, scale) => plan((b.spec)(*scale)),
            Source::Tuned(_, s) | Source::Spec(s) => plan(s.clone()),
        }
    }

    fn analyse(&self, plan: &Plan, agg: &Aggregate) -> Analysis {
        match self {
            Source::Builtin(b, _) | Source::Tuned(b, _) => (b.analyse)(plan, agg),
            Source::Spec(_) => Analysis::default(),
        }
    }
}

/// How a study is run: on how many workers, the command quoted in its
/// report, the runs of an interrupted attempt to keep.
#[derive(Debug, Clone, Copy)]
pub struct Execution<'a> {
    pub threads: usize,
    pub command: &'a str,
    pub earlier: &'a [RunResult],
}

/// Run a planned study and write its folder `dir`; `on_done` sees each
/// finished run.
pub fn execute(
    source: &Source,
    plan: &Plan,
    dir: &Path,
    how: Execution<'_>,
    progress: &Progress,
    on_done: &(dyn Fn(&RunResult) + Sync),
) -> anyhow::Result<Outcome> {
    let Execution {
        threads,
        command,
        earlier,
    } = how;
    let started = Instant::now();
    let results = runner::run_all(plan, threads, progress, earlier, on_done);
    if progress.cancel.load(std::sync::atomic::Ordering::Relaxed) {
        anyhow::bail!("the study was cancelled");
    }
    let agg = Aggregate::new(plan, &results);
    let analysis = source.analyse(plan, &agg);
    let wall = started.elapsed().as_secs_f64();
    let info = output::RunInfo {
        command,
        threads,
        wall_time: wall,
    };
    output::write_all(dir, plan, &results, &agg, &analysis, &info)
}
