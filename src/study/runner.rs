//! Running a study: every run of the plan on a fixed set of worker threads,
//! one single-threaded simulation per run, results in plan order.
//!
//! The study parallelises across runs, not within one: the report's grids
//! (10 x 10, 15 x 15) are far too small to split a step between cores, and
//! independent runs need no synchronisation at all. A run depends only on
//! its point and its seed, so results are the same on any thread count.

use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::study_spec::{Edge, Plan, Point, with_pins};
use crate::batch::run::RunStatus;
use crate::cloth::slice::advance_while;
use crate::cloth::{Observer, Params, RestDetector, Simulation, Slicer};

/// How far a run got, for progress reports and cancellation.
#[derive(Debug, Default)]
pub struct Progress {
    /// Steps taken over all runs (a run that stops early counts as whole).
    pub steps_done: AtomicU64,
    /// Steps of all runs at full length.
    pub steps_total: AtomicU64,
    pub runs_done: AtomicUsize,
    pub runs_total: AtomicUsize,
    /// Set to stop: runs in progress end as interrupted, the rest are skipped.
    pub cancel: AtomicBool,
}

impl Progress {
    /// Fraction done, 0..=1.
    pub fn fraction(&self) -> f64 {
        let total = self.steps_total.load(Ordering::Relaxed);
        if total == 0 {
            return 0.0;
        }
        (self.steps_done.load(Ordering::Relaxed) as f64 / total as f64).min(1.0)
    }
}

/// One run's outcome, with its recorded series.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunResult {
    pub point: usize,
    pub repetition: u32,
    pub seed: u64,
    /// Positions along the edge of the randomly chosen pins (empty without).
    pub pins: Vec<u32>,
    /// The earlier repetition of the same point that this run repeats
    /// exactly (same pins, and nothing else drawn from the seed): its
    /// results were copied, not computed again, and its wall time is 0.
    pub same_as: Option<u32>,
    pub status: RunStatus,
    pub error: Option<String>,
    pub steps: u64,
    /// s.
    pub simulated_time: f64,
    /// s.
    pub wall_time: f64,
    /// When the cloth came to rest (the spec's rest criterion), s.
    pub time_to_rest: Option<f64>,
    /// When the mean separation stopped moving: from this time on its
    /// stretch (separation less the rest length) stays within
    /// [`SETTLE_BAND`] of the final stretch, and the run went on for at
    /// least [`SETTLE_MARGIN`] of its length after, s.
    pub separation_settled: Option<f64>,
    /// J.
    pub peak_kinetic: f64,
    /// m.
    pub final_mean_separation: f64,
    /// Vertical force of the pins on the cloth at the end, N.
    pub final_pin_reaction_y: f64,
    /// Recorded times, s.
    #[serde(skip)]
    pub times: Vec<f64>,
    /// One vector per series of the plan, aligned with `times`.
    #[serde(skip)]
    pub series: Vec<Vec<f64>>,
}

/// Relative band around the final stretch that counts as settled.
pub const SETTLE_BAND: f64 = 0.02;
/// Part of the run that must follow a settling time for it to count.
pub const SETTLE_MARGIN: f64 = 0.1;

/// A run's seed: from the study's seed, the point and the repetition
/// (splitmix64 of a combination, so neighbouring runs differ in every bit).
pub fn run_seed(study: u64, point: usize, repetition: u32) -> u64 {
    let mut z = study
        ^ (point as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (u64::from(repetition) + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `count` distinct positions out of `0..edge`, sorted (partial
/// Fisher-Yates on the run's own stream).
fn choose(rng: &mut ChaCha8Rng, edge: u32, count: u32) -> Vec<u32> {
    let mut all: Vec<u32> = (0..edge).collect();
    for k in 0..count.min(edge) as usize {
        let pick = rng.gen_range(k..all.len());
        all.swap(k, pick);
    }
    let mut out = all[..count.min(edge) as usize].to_vec();
    out.sort_unstable();
    out
}

/// A run's seed, its random stream after choosing the pins, and the pins.
fn seed_and_pins(plan: &Plan, point: &Point, repetition: u32) -> (u64, ChaCha8Rng, Vec<u32>) {
    let seed = run_seed(plan.spec.seed, point.index, repetition);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pins = match point.random_pins {
        Some(r) => {
            let edge = match r.edge {
                Edge::Top => point.spec.grid.nx,
                Edge::Left => point.spec.grid.ny,
            };
            choose(&mut rng, edge, r.count)
        }
        None => Vec::new(),
    };
    (seed, rng, pins)
}

/// Whether a run's seed reaches the simulation only through the choice of
/// pins: no jitter, no gusts (the only other user of the seed). Then two
/// repetitions of a point with the same pins are the same run.
fn seed_only_picks_pins(plan: &Plan, point: &Point) -> bool {
    plan.spec.jitter == 0.0 && point.spec.wind.gusts.is_none()
}

/// Run one repetition of one point.
pub fn run_one(plan: &Plan, point: &Point, repetition: u32, progress: &Progress) -> RunResult {
    let started = Instant::now();
    let (seed, mut rng, pins) = seed_and_pins(plan, point, repetition);
    let mut cloth = with_pins(&point.spec, point.random_pins, &pins);
    cloth.seed = seed;
    let mut result = RunResult {
        point: point.index,
        repetition,
        seed,
        pins,
        same_as: None,
        status: RunStatus::Finished,
        error: None,
        steps: 0,
        simulated_time: 0.0,
        wall_time: 0.0,
        time_to_rest: None,
        separation_settled: None,
        peak_kinetic: 0.0,
        final_mean_separation: f64::NAN,
        final_pin_reaction_y: f64::NAN,
        times: Vec::new(),
        series: vec![Vec::new(); plan.series.len()],
    };
    let params = match Params::from_spec(&cloth) {
        Ok(p) => p,
        Err(e) => {
            // The plan checked every point; this is a defect, reported as such.
            result.status = RunStatus::Diverged;
            result.error = Some(format!("spec refused: {e:?}"));
            return result;
        }
    };
    let full = params.steps;
    let mut sim = Simulation::new(params, 1);
    if plan.spec.jitter > 0.0 {
        let a = plan.spec.jitter;
        let pinned = sim.pinned().to_vec();
        let x = &mut sim.state_mut().x;
        for (p, &held) in pinned.iter().enumerate() {
            if held {
                continue;
            }
            let d = Vector3::new(
                rng.gen_range(-a..=a),
                rng.gen_range(-a..=a),
                rng.gen_range(-a..=a),
            );
            x.set(p, x.get(p) + d);
        }
    }
    let p = sim.params().clone();
    let mut observer = Observer::new(sim.mesh());
    let mut rest = RestDetector::new(p.rest, p.particles());
    let mut separation = Vec::new();
    let mut record = |sim: &Simulation, result: &mut RunResult| {
        let o = observer.observe(sim);
        let values = o.values();
        result.times.push(o.time);
        for (s, &c) in plan.series.iter().enumerate() {
            result.series[s].push(values[c]);
        }
        separation.push(o.mean_separation);
        result.peak_kinetic = result.peak_kinetic.max(o.kinetic);
        result.final_mean_separation = o.mean_separation;
        result.final_pin_reaction_y = o.pin_reaction[1];
        (o, rest.push(&o))
    };
    record(&sim, &mut result);
    let mut slicer = Slicer::default();
    while sim.step_index() < full {
        if progress.cancel.load(Ordering::Relaxed) {
            result.status = RunStatus::Interrupted;
            break;
        }
        let n = p.record_every.min(full - sim.step_index());
        // In slices, so that a cancel stops a long record interval at once.
        let taken = advance_while(&mut sim, n, &mut slicer, || {
            !progress.cancel.load(Ordering::Relaxed)
        });
        match taken {
            Ok(k) if k < n => {
                progress.steps_done.fetch_add(k, Ordering::Relaxed);
                result.status = RunStatus::Interrupted;
                break;
            }
            Ok(_) => {}
            Err(e) => {
                result.status = RunStatus::Diverged;
                result.error = Some(e.to_string());
                break;
            }
        }
        progress.steps_done.fetch_add(n, Ordering::Relaxed);
        let (o, at_rest) = record(&sim, &mut result);
        if let Err(e) = sim.check_stretch(&o) {
            result.status = RunStatus::Diverged;
            result.error = Some(e.to_string());
            break;
        }
        if at_rest && p.stop_at_rest {
            result.status = RunStatus::AtRest;
            break;
        }
    }
    progress
        .steps_done
        .fetch_add(full - sim.step_index().min(full), Ordering::Relaxed);
    result.steps = sim.step_index();
    result.simulated_time = sim.time();
    result.time_to_rest = rest.rest_time();
    let l0 = point.spec.grid.spacing;
    result.separation_settled = settled(&result.times, &separation, l0);
    result.wall_time = started.elapsed().as_secs_f64();
    result
}

/// The first time from which `y - y0` stays within [`SETTLE_BAND`] of its
/// last value, if enough of the run follows it.
pub fn settled(t: &[f64], y: &[f64], y0: f64) -> Option<f64> {
    let (&last, &end) = (y.last()?, t.last()?);
    let band = SETTLE_BAND * (last - y0).abs();
    let mut from = 0;
    for (k, v) in y.iter().enumerate() {
        if (v - last).abs() > band {
            from = k + 1;
        }
    }
    let at = *t.get(from)?;
    (end - at >= SETTLE_MARGIN * end).then_some(at)
}

/// Every run of a plan, numbered: (point, repetition), points in order and
/// repetitions within each; and for each, the earlier run it repeats
/// exactly, whose results it takes (same pins, and nothing else drawn from
/// the seed), if any.
#[derive(Debug, Clone, PartialEq)]
pub struct Jobs {
    pub list: Vec<(usize, u32)>,
    pub repeats: Vec<Option<usize>>,
}

impl Jobs {
    /// The plan's runs and their repeats.
    pub fn of(plan: &Plan) -> Self {
        let reps = plan.spec.repetitions;
        let list: Vec<(usize, u32)> = (0..plan.points.len())
            .flat_map(|p| (0..reps).map(move |r| (p, r)))
            .collect();
        let mut first: HashMap<(usize, Vec<u32>), usize> = HashMap::new();
        let repeats = list
            .iter()
            .enumerate()
            .map(|(k, &(p, r))| {
                let point = &plan.points[p];
                if !seed_only_picks_pins(plan, point) {
                    return None;
                }
                let (_, _, pins) = seed_and_pins(plan, point, r);
                let j = *first.entry((p, pins)).or_insert(k);
                (j != k).then_some(j)
            })
            .collect();
        Self { list, repeats }
    }

    /// Run `k`'s result, made from `source`, the result of the run it
    /// repeats: the same but for its repetition and seed, and no wall time.
    pub fn copy_of(&self, plan: &Plan, source: &RunResult, k: usize) -> RunResult {
        let (p, rep) = self.list[k];
        let mut copy = source.clone();
        copy.repetition = rep;
        copy.seed = run_seed(plan.spec.seed, p, rep);
        copy.same_as = Some(source.repetition);
        copy.wall_time = 0.0;
        copy
    }
}

/// The steps of one run of each point at full length.
pub fn point_steps(plan: &Plan) -> Vec<u64> {
    plan.points
        .iter()
        .map(|pt| {
            Params::from_spec(&with_pins(
                &pt.spec,
                pt.random_pins,
                &(0..pt.random_pins.map_or(0, |r| r.count)).collect::<Vec<_>>(),
            ))
            .map_or(0, |p| p.steps)
        })
        .collect()
}

/// Run every run of the plan on `threads` workers; results in plan order
/// (point-major, then repetition). `on_done` is called after each run.
/// Runs in `earlier` (of an interrupted study of the same plan) are taken
/// as they are and not run again.
///
/// A repetition that would repeat an earlier one exactly (see
/// [`seed_only_picks_pins`]: a random choice of pins that came out the
/// same) is not run again: it gets a copy of that run's results, marked
/// with `same_as`. The output is the same as running it.
pub fn run_all(
    plan: &Plan,
    threads: usize,
    progress: &Progress,
    earlier: &[RunResult],
    on_done: &(dyn Fn(&RunResult) + Sync),
) -> Vec<RunResult> {
    let table = Jobs::of(plan);
    let (jobs, repeats) = (&table.list, &table.repeats);
    let steps = point_steps(plan);
    let mut copies: Vec<Vec<usize>> = vec![Vec::new(); jobs.len()];
    for (k, j) in repeats.iter().enumerate() {
        if let Some(j) = *j {
            copies[j].push(k);
        }
    }
    let total: u64 = jobs.iter().map(|&(p, _)| steps[p]).sum();
    progress.steps_total.store(total, Ordering::Relaxed);
    progress.runs_total.store(jobs.len(), Ordering::Relaxed);
    let mut done_before: Vec<Option<RunResult>> = vec![None; jobs.len()];
    for r in earlier {
        if let Some(k) = jobs.iter().position(|&j| j == (r.point, r.repetition)) {
            done_before[k] = Some(r.clone());
        }
    }
    let copy_of = |source: &RunResult, k: usize| table.copy_of(plan, source, k);
    // Copies of runs done before, whose own line was not written.
    for k in 0..jobs.len() {
        if let (Some(j), None) = (repeats[k], &done_before[k])
            && let Some(source) = done_before[j].clone()
        {
            let copy = copy_of(&source, k);
            on_done(&copy);
            done_before[k] = Some(copy);
        }
    }
    for (k, r) in done_before.iter().enumerate() {
        if r.is_some() {
            progress.runs_done.fetch_add(1, Ordering::Relaxed);
            progress
                .steps_done
                .fetch_add(steps[jobs[k].0], Ordering::Relaxed);
        }
    }
    let to_run: Vec<usize> = (0..jobs.len())
        .filter(|&k| repeats[k].is_none() && done_before[k].is_none())
        .collect();
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<RunResult>>> = Mutex::new(done_before);
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, to_run.len().max(1)) {
            s.spawn(|| {
                while let Some(&k) = to_run.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if progress.cancel.load(Ordering::Relaxed) {
                        break;
                    }
                    let (p, r) = jobs[k];
                    let res = run_one(plan, &plan.points[p], r, progress);
                    let mut done = vec![(k, res)];
                    for &c in &copies[k] {
                        let copy = copy_of(&done[0].1, c);
                        progress.steps_done.fetch_add(steps[p], Ordering::Relaxed);
                        done.push((c, copy));
                    }
                    for (k, res) in done {
                        progress.runs_done.fetch_add(1, Ordering::Relaxed);
                        on_done(&res);
                        if let Ok(mut v) = slots.lock() {
                            v[k] = Some(res);
                        }
                    }
                }
            });
        }
    });
    slots
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_and_repeat() {
        let a = run_seed(1, 0, 0);
        assert_eq!(a, run_seed(1, 0, 0));
        assert_ne!(a, run_seed(1, 0, 1));
        assert_ne!(a, run_seed(1, 1, 0));
        assert_ne!(a, run_seed(2, 0, 0));
    }

    #[test]
    fn choose_is_distinct_sorted_and_in_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for count in 0..=10 {
            let c = choose(&mut rng, 10, count);
            assert_eq!(c.len(), count as usize);
            assert!(c.windows(2).all(|w| w[0] < w[1]));
            assert!(c.iter().all(|&x| x < 10));
        }
    }

    /// A repetition that draws the same pins as an earlier one is copied
    /// from it, and the copy is what running it gives.
    #[test]
    fn a_repeated_run_is_copied_exactly() {
        let spec = super::super::study_spec::parse(
            r#"{"version": 1, "name": "memo",
                "base": {"version": 1, "grid": {"nx": 4, "ny": 4, "spacing": 0.1},
                         "springs": {"stiffness": 1000}, "damping": 1.0,
                         "integrator": {"method": "beeman", "dt": 1e-3},
                         "run": {"duration": 0.2, "record_interval": 0.01}},
                "vary": [{"parameter": "random_pins.count", "values": [1, 4]}],
                "random_pins": {"edge": "top", "count": 1},
                "repetitions": 6, "series": ["kinetic"], "seed": 9}"#,
        )
        .expect("valid study");
        let plan = super::super::study_spec::plan(spec).expect("plans");
        let progress = Progress::default();
        let out = run_all(&plan, 2, &progress, &[], &|_| {});
        assert_eq!(out.len(), 12);
        assert_eq!(progress.runs_done.load(Ordering::Relaxed), 12);
        assert_eq!(
            progress.steps_done.load(Ordering::Relaxed),
            progress.steps_total.load(Ordering::Relaxed)
        );
        // Four pins out of four: every repetition is the first.
        let whole: Vec<&RunResult> = out.iter().filter(|r| r.point == 1).collect();
        assert!(whole[1..].iter().all(|r| r.same_as == Some(0)));
        // One pin out of four, six times: some pin comes up twice.
        let one: Vec<&RunResult> = out.iter().filter(|r| r.point == 0).collect();
        let copy = one
            .iter()
            .find(|r| r.same_as.is_some())
            .expect("six draws of one of four positions repeat one");
        let of = one[copy.same_as.expect("a copy") as usize];
        assert_eq!(copy.pins, of.pins);
        assert_eq!(of.same_as, None);
        for r in whole.iter().skip(1).chain([copy]) {
            let again = run_one(
                &plan,
                &plan.points[r.point],
                r.repetition,
                &Progress::default(),
            );
            assert_eq!(again.seed, r.seed);
            assert_eq!(again.pins, r.pins);
            assert_eq!(again.times, r.times);
            assert_eq!(again.series, r.series);
            assert_eq!(again.steps, r.steps);
            assert_eq!(again.peak_kinetic.to_bits(), r.peak_kinetic.to_bits());
        }
        // Distinct draws were all run.
        let ran = one.iter().filter(|r| r.same_as.is_none()).count();
        let distinct: std::collections::HashSet<&Vec<u32>> = one.iter().map(|r| &r.pins).collect();
        assert_eq!(ran, distinct.len());
    }

    #[test]
    fn settling_time_is_where_the_tail_stays_in_its_band() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|&t| if t < 3.0 { 2.0 } else { 1.0 }).collect();
        assert!((settled(&t, &y, 0.5).expect("test data") - 3.0).abs() < 1e-9);
        let late: Vec<f64> = t.iter().map(|&t| if t < 9.5 { 2.0 } else { 1.0 }).collect();
        assert_eq!(settled(&t, &late, 0.5), None);
    }
}
