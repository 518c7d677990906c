//! A study as a plan of runs on disk, run in slices by separate processes
//! (the pods of a Kubernetes Indexed Job, say), then aggregated:
//!
//! - [`write_plan`]: `DIR/plan.json`: the study as planned (its spec, and
//!   the built-in whose findings it checks, if any) and every run,
//!   numbered, with its point, repetition and seed, and the earlier run it
//!   repeats exactly, if it does (that one is not run, its results are
//!   copied at the aggregate, as `telar study` does);
//! - [`run_slice`]: the runs of slice `index` of `count` (every
//!   `count`-th run to be run, from the `index`-th: neighbouring points,
//!   often alike in cost, go to different slices), each written whole to
//!   `DIR/runs/NNNNN.json` (a temporary file renamed into place, so a
//!   slice killed mid-way leaves no half-written run), skipping the runs
//!   already there: a slice run again after a crash does only the rest;
//! - [`aggregate`]: the study's files (`telar study`'s: CSVs, plots,
//!   `report.md`, `summary.json`) in `DIR`, from whatever runs are there.
//!
//! Runs are deterministic by seed, so plan + slices + aggregate give the
//! files of `telar study` but for wall times and the command quoted.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering::Relaxed;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

use super::runner::{Jobs, Progress, RunResult, run_one};
use super::{Aggregate, Outcome, Plan, Source, output, runs_file, study_spec};

/// The plan's file in its folder.
pub const PLAN: &str = "plan.json";
/// The folder of the finished runs.
pub const RUNS: &str = "runs";

/// One run of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedRun {
    /// Its number, the order of `telar study`'s runs.
    pub index: usize,
    pub point: usize,
    pub repetition: u32,
    pub seed: u64,
    /// The run whose results it takes (not run itself).
    pub repeats: Option<usize>,
    /// The point's parameters, for people.
    pub label: String,
}

/// `plan.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlanFile {
    /// The file's format, 1.
    pub format: u32,
    /// The built-in study whose findings are checked, if it is one.
    pub builtin: Option<String>,
    /// The study as planned (a built-in's spec at its scale, with any
    /// `--dt` or `--method`).
    pub study: serde_json::Value,
    /// The slices it was planned for (`run-slice`'s default `--count`).
    pub slices: usize,
    /// The command that planned it, quoted in the report.
    pub command: String,
    pub runs: Vec<PlannedRun>,
}

/// Plan `source` into `dir` for `slices` slices: `dir/plan.json`, and an
/// empty `dir/runs/`. The plan; an error if `dir` holds another plan.
pub fn write_plan(
    source: &Source,
    dir: &Path,
    slices: usize,
    command: &str,
) -> anyhow::Result<(PlanFile, Plan)> {
    if slices == 0 {
        bail!("--slices must be at least 1");
    }
    let plan = source
        .plan()
        .map_err(|e| anyhow::anyhow!("invalid study: {e}"))?;
    let (builtin, spec) = match source {
        Source::Builtin(b, scale) => (Some(b.name.to_string()), (b.spec)(*scale)),
        Source::Tuned(b, s) => (Some(b.name.to_string()), s.clone()),
        Source::Spec(s) => (None, s.clone()),
    };
    let jobs = Jobs::of(&plan);
    let runs = jobs
        .list
        .iter()
        .zip(&jobs.repeats)
        .enumerate()
        .map(|(index, (&(point, repetition), &repeats))| PlannedRun {
            index,
            point,
            repetition,
            seed: super::runner::run_seed(plan.spec.seed, point, repetition),
            repeats,
            label: plan.points[point].short(),
        })
        .collect();
    let file = PlanFile {
        format: 1,
        builtin,
        study: without_nulls(serde_json::to_value(&spec).context("cannot encode the study")?),
        slices,
        command: command.to_string(),
        runs,
    };
    let path = dir.join(PLAN);
    if path.exists() {
        let old = read_plan(dir)?;
        if old.study != file.study || old.builtin != file.builtin {
            bail!(
                "{} holds the plan of another study; plan into an empty folder",
                path.display()
            );
        }
    }
    std::fs::create_dir_all(dir.join(RUNS))
        .with_context(|| format!("cannot create {}", dir.join(RUNS).display()))?;
    let text = serde_json::to_vec_pretty(&file).context("cannot encode the plan")?;
    write_whole(&path, &text)?;
    Ok((file, plan))
}

/// `dir/plan.json`.
pub fn read_plan(dir: &Path) -> anyhow::Result<PlanFile> {
    let path = dir.join(PLAN);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read the plan {}", path.display()))?;
    let file: PlanFile =
        serde_json::from_str(&text).with_context(|| format!("{} is not a plan", path.display()))?;
    if file.format != 1 {
        bail!(
            "{} is a plan of format {}; this telar reads format 1",
            path.display(),
            file.format
        );
    }
    Ok(file)
}

/// The plan's study and its expansion, checked against the runs the file
/// lists (a plan made by a telar that numbers runs otherwise is refused).
pub fn open(dir: &Path) -> anyhow::Result<(PlanFile, Source, Plan)> {
    let file = read_plan(dir)?;
    let spec = study_spec::parse(&file.study.to_string())
        .map_err(|e| anyhow::anyhow!("the study in {}: {e}", dir.join(PLAN).display()))?;
    let source = match file.builtin.as_deref() {
        Some(name) => {
            let b = super::builtin(name)
                .with_context(|| format!("the plan names an unknown built-in study {name}"))?;
            Source::Tuned(b, spec)
        }
        None => Source::Spec(spec),
    };
    let plan = source
        .plan()
        .map_err(|e| anyhow::anyhow!("the study in {}: {e}", dir.join(PLAN).display()))?;
    let jobs = Jobs::of(&plan);
    let same = jobs.list.len() == file.runs.len()
        && file.runs.iter().enumerate().all(|(k, r)| {
            r.index == k
                && jobs.list[k] == (r.point, r.repetition)
                && jobs.repeats[k] == r.repeats
                && super::runner::run_seed(plan.spec.seed, r.point, r.repetition) == r.seed
        });
    if !same {
        bail!(
            "{} does not list the runs its study makes: plan it again",
            dir.join(PLAN).display()
        );
    }
    Ok((file, source, plan))
}

/// Where run `k`'s result goes.
pub fn run_path(dir: &Path, k: usize) -> PathBuf {
    dir.join(RUNS).join(format!("{k:05}.json"))
}

/// Run `k`'s result if it is there, whole, and is that run.
fn finished(dir: &Path, run: &PlannedRun) -> Option<RunResult> {
    let text = std::fs::read_to_string(run_path(dir, run.index)).ok()?;
    let r = runs_file::decode(text.trim_end())?;
    (r.point == run.point && r.repetition == run.repetition && r.seed == run.seed).then_some(r)
}

/// The runs slice `index` of `count` takes: every `count`-th of the runs
/// to be run (those that repeat no other), from the `index`-th.
pub fn slice_runs(file: &PlanFile, index: usize, count: usize) -> Vec<usize> {
    file.runs
        .iter()
        .filter(|r| r.repeats.is_none())
        .skip(index)
        .step_by(count.max(1))
        .map(|r| r.index)
        .collect()
}

/// What a slice did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SliceDone {
    /// Runs it took.
    pub runs: usize,
    /// Of them, found finished already and not run again.
    pub skipped: usize,
}

/// Run slice `index` of `count` of the plan in `dir`, on `threads`
/// workers; `on_done` sees each run it finishes.
pub fn run_slice(
    dir: &Path,
    index: usize,
    count: usize,
    threads: usize,
    progress: &Progress,
    on_done: &(dyn Fn(&RunResult) + Sync),
) -> anyhow::Result<SliceDone> {
    if count == 0 || index >= count {
        bail!("slice --index {index} of --count {count}: the index must be below the count");
    }
    let (file, _, plan) = open(dir)?;
    let mine = slice_runs(&file, index, count);
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&k| finished(dir, &file.runs[k]).is_none())
        .collect();
    let skipped = mine.len() - todo.len();
    let steps = super::runner::point_steps(&plan);
    progress.runs_total.store(todo.len(), Relaxed);
    progress.steps_total.store(
        todo.iter().map(|&k| steps[file.runs[k].point]).sum(),
        Relaxed,
    );
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, todo.len().max(1)) {
            s.spawn(|| {
                while let Some(&k) = todo.get(next.fetch_add(1, Relaxed)) {
                    if progress.cancel.load(Relaxed) {
                        break;
                    }
                    let run = &file.runs[k];
                    let result = run_one(&plan, &plan.points[run.point], run.repetition, progress);
                    let written = runs_file::encode(&result)
                        .map_err(anyhow::Error::from)
                        .and_then(|bytes| write_whole(&run_path(dir, k), &bytes));
                    match written {
                        Ok(()) => {
                            progress.runs_done.fetch_add(1, Relaxed);
                            on_done(&result);
                        }
                        Err(e) => {
                            progress.cancel.store(true, Relaxed);
                            let mut f = failed
                                .lock()
                                .unwrap_or_else(std::sync::PoisonError::into_inner);
                            f.get_or_insert(e);
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failed
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        return Err(e);
    }
    Ok(SliceDone {
        runs: mine.len(),
        skipped,
    })
}

/// What the aggregate found.
#[derive(Debug)]
pub struct Aggregated {
    pub outcome: Outcome,
    /// Runs of the plan not finished yet (left out of the files).
    pub missing: usize,
}

/// The study's files in `dir`, from the runs finished there; `command`
/// is quoted in the report.
pub fn aggregate(dir: &Path, command: &str) -> anyhow::Result<Aggregated> {
    let (file, source, plan) = open(dir)?;
    let jobs = Jobs::of(&plan);
    let mut done: Vec<Option<RunResult>> = file.runs.iter().map(|r| finished(dir, r)).collect();
    for k in 0..done.len() {
        if let (Some(j), None) = (jobs.repeats[k], &done[k])
            && let Some(source) = done[j].clone()
        {
            done[k] = Some(jobs.copy_of(&plan, &source, k));
        }
    }
    let missing = done.iter().filter(|r| r.is_none()).count();
    // The slices ran side by side: the study took about as long as its
    // longest slice.
    let wall_time = (0..file.slices)
        .map(|i| {
            slice_runs(&file, i, file.slices)
                .iter()
                .filter_map(|&k| done[k].as_ref())
                .map(|r| r.wall_time)
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let results: Vec<RunResult> = done.into_iter().flatten().collect();
    if results.is_empty() {
        bail!(
            "no run of the plan in {} has finished: run its slices first",
            dir.display()
        );
    }
    let agg = Aggregate::new(&plan, &results);
    let analysis = source.analyse(&plan, &agg);
    let missing_note = if missing > 0 {
        format!(
            "; {missing} of {} runs not finished, left out",
            file.runs.len()
        )
    } else {
        String::new()
    };
    let command = format!(
        "{}, in {} slices, then `{command}`{missing_note}",
        file.command, file.slices
    );
    let info = output::RunInfo {
        command: &command,
        threads: file.slices,
        wall_time,
    };
    let outcome = output::write_all(dir, &plan, &results, &agg, &analysis, &info)?;
    Ok(Aggregated { outcome, missing })
}

/// `v` without its null members: a study spec leaves a field out for its
/// default, and refuses `null`.
fn without_nulls(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(m) => m
            .into_iter()
            .filter(|(_, x)| !x.is_null())
            .map(|(k, x)| (k, without_nulls(x)))
            .collect(),
        serde_json::Value::Array(a) => a.into_iter().map(without_nulls).collect(),
        x => x,
    }
}

/// Write `bytes` to `path` whole: a temporary file beside it, synced, then
/// renamed over it (a reader sees the old file or the new, never part).
fn write_whole(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Pods of one Job write the same plan at once, each with process id 1
    // as often as not: the host name and the time tell their files apart.
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty() && !h.contains('/'))
        .unwrap_or_default();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let tmp = path.with_file_name(format!(".{name}.{host}.{}.{nanos}.tmp", std::process::id()));
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
    f.write_all(bytes)
        .and_then(|()| f.sync_all())
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
}
