//! Statistics over the repetitions of each point: series mean and spread
//! at every recorded time, and per-run summaries.

use super::runner::RunResult;
use super::study_spec::Plan;
use crate::batch::run::RunStatus;
use crate::cloth::Observables;

/// Mean, sample standard deviation, extremes and count of some values
/// (non-finite and missing values left out).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stat {
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl Stat {
    /// Statistics of the finite values.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Self {
                mean: f64::NAN,
                sd: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
                n,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Self {
            mean,
            sd,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            n,
        }
    }

    /// The mean, if any value was counted.
    pub fn mean_opt(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }
}

/// One series at one point: per recorded time, over the repetitions still
/// running then.
#[derive(Debug, Clone, Default)]
pub struct SeriesStats {
    pub mean: Vec<f64>,
    pub sd: Vec<f64>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub n: Vec<usize>,
}

/// Everything known about one point.
#[derive(Debug, Clone)]
pub struct PointStats {
    pub series: Vec<SeriesStats>,
    /// Over the runs that came to rest.
    pub time_to_rest: Stat,
    /// Over the runs whose separation settled.
    pub separation_settled: Stat,
    pub final_mean_separation: Stat,
    pub peak_kinetic: Stat,
    pub final_pin_reaction_y: Stat,
    pub runs: usize,
    pub diverged: usize,
}

/// A study's results, reduced.
#[derive(Debug, Clone)]
pub struct Aggregate {
    /// Recorded times (the longest run's), s.
    pub times: Vec<f64>,
    /// Series names, in the plan's order.
    pub names: Vec<String>,
    pub points: Vec<PointStats>,
}

impl Aggregate {
    /// Reduce `results` (any order) over the plan's points.
    pub fn new(plan: &Plan, results: &[RunResult]) -> Self {
        let columns = Observables::columns();
        let names: Vec<String> = plan.series.iter().map(|&c| columns[c].clone()).collect();
        let times = results
            .iter()
            .map(|r| &r.times)
            .max_by_key(|t| t.len())
            .cloned()
            .unwrap_or_default();
        let points = (0..plan.points.len())
            .map(|p| {
                let runs: Vec<&RunResult> = results.iter().filter(|r| r.point == p).collect();
                let series = (0..names.len())
                    .map(|s| {
                        let mut st = SeriesStats::default();
                        for k in 0..times.len() {
                            let x =
                                Stat::of(runs.iter().filter_map(|r| r.series[s].get(k).copied()));
                            st.mean.push(x.mean);
                            st.sd.push(x.sd);
                            st.min.push(x.min);
                            st.max.push(x.max);
                            st.n.push(x.n);
                        }
                        st
                    })
                    .collect();
                let ok = || runs.iter().filter(|r| r.status != RunStatus::Diverged);
                PointStats {
                    series,
                    time_to_rest: Stat::of(ok().filter_map(|r| r.time_to_rest)),
                    separation_settled: Stat::of(ok().filter_map(|r| r.separation_settled)),
                    final_mean_separation: Stat::of(ok().map(|r| r.final_mean_separation)),
                    peak_kinetic: Stat::of(ok().map(|r| r.peak_kinetic)),
                    final_pin_reaction_y: Stat::of(ok().map(|r| r.final_pin_reaction_y)),
                    runs: runs.len(),
                    diverged: runs.len() - ok().count(),
                }
            })
            .collect();
        Self {
            times,
            names,
            points,
        }
    }

    /// Index of the series called `name`.
    pub fn series_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_skips_non_finite_values() {
        let s = Stat::of([1.0, 3.0, f64::NAN]);
        assert_eq!((s.mean, s.n, s.min, s.max), (2.0, 2, 1.0, 3.0));
        assert!((s.sd - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(Stat::of([]).mean_opt(), None);
        assert_eq!(Stat::of([5.0]).sd, 0.0);
    }
}
