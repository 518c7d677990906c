//! A study placed on the cluster, followed from its study thread: the plan
//! written into the study's folder on the shared volume, its Job created
//! through the Kubernetes API (`kube`; a Job already there under its name
//! is this study's, made before a restart, and is followed as it is), its
//! progress read from the runs the slices finish on the volume and its
//! failure from the Job's status, then the aggregate written in the same
//! folder. A cancel deletes the Job and its pods; a shutdown leaves the
//! Job running, for the next start to follow again.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use k8s_openapi::api::batch::v1::Job;
use kube::api::{DeleteParams, PostParams};
use kube::{Api, Client, Config};

use super::cluster_job::{ClusterConfig, job_for, job_name};
use super::study_jobs::End;
use crate::study::runner::point_steps;
use crate::study::slices::{self, PlanFile};
use crate::study::{Plan, Progress, Source};

/// How often the volume is looked at for finished runs.
const POLL: Duration = Duration::from_millis(250);
/// How often the Job's status is asked for.
const STATUS_EVERY: Duration = Duration::from_secs(2);
/// How long one call to the Kubernetes API may take.
const API_TIMEOUT: Duration = Duration::from_secs(20);
/// How long the runs of a Job reported complete may take to appear on the
/// volume (a network file system shows other nodes' files late).
const COMPLETE_GRACE: Duration = Duration::from_secs(30);

/// What the study thread needs to place one study.
pub struct Placed<'a> {
    pub id: &'a str,
    pub dir: &'a Path,
    pub source: &'a Source,
    pub plan: &'a Plan,
    pub command: &'a str,
    pub cluster: &'a ClusterConfig,
    pub slices: usize,
    pub progress: &'a Progress,
    /// Set by a shutdown (with the cancel flag): leave the Job running.
    pub interrupting: &'a AtomicBool,
}

/// Run the study on the cluster to its end: done, failed, or cancelled
/// (by a DELETE, the Job deleted; or by a shutdown, the Job left running).
pub fn run(p: &Placed<'_>) -> End {
    match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt.block_on(follow(p)),
        Err(e) => End::Failed(format!("cannot start the Kubernetes client's runtime: {e}")),
    }
}

async fn follow(p: &Placed<'_>) -> End {
    let (file, _) = match slices::write_plan(p.source, p.dir, p.slices, p.command) {
        Ok(planned) => planned,
        Err(e) => return End::Failed(format!("cannot plan the study on the volume: {e:#}")),
    };
    let name = job_name(p.id);
    let ns = &p.cluster.namespace;
    let api: Api<Job> = match client(p.cluster).await {
        Ok(c) => Api::namespaced(c, ns),
        Err(e) => return End::Failed(e),
    };
    let job = job_for(p.id, p.dir, p.slices, p.cluster);
    match call(api.create(&PostParams::default(), &job)).await {
        Ok(_) => tracing::info!(id = p.id, job = %name, namespace = %ns, "study Job created"),
        Err(CallError::Api(kube::Error::Api(s))) if s.is_already_exists() => {
            tracing::info!(id = p.id, job = %name, namespace = %ns, "following the study's Job");
        }
        Err(e) => {
            return End::Failed(format!(
                "the Kubernetes API did not create the Job {name} in namespace {ns}: {e}"
            ));
        }
    }
    let steps = point_steps(p.plan);
    p.progress
        .runs_total
        .store(file.runs.len(), Ordering::Relaxed);
    p.progress.steps_total.store(
        file.runs.iter().map(|r| steps[r.point]).sum(),
        Ordering::Relaxed,
    );
    let mut asked: Option<Instant> = None;
    let mut complete_since: Option<Instant> = None;
    let mut there = vec![false; file.runs.len()];
    loop {
        if p.progress.cancel.load(Ordering::Relaxed) {
            if p.interrupting.load(Ordering::Acquire) {
                return End::Cancelled;
            }
            let deleted = call(api.delete(&name, &DeleteParams::background())).await;
            match deleted {
                Ok(_) => tracing::info!(id = p.id, job = %name, "study Job deleted"),
                Err(CallError::Api(kube::Error::Api(s))) if s.is_not_found() => {}
                Err(e) => {
                    tracing::error!(id = p.id, job = %name, "cannot delete the study's Job: {e}")
                }
            }
            return End::Cancelled;
        }
        let (done, done_steps) = count_done(p.dir, &file, &steps, &mut there);
        p.progress.runs_done.store(done, Ordering::Relaxed);
        p.progress.steps_done.store(done_steps, Ordering::Relaxed);
        if done == file.runs.len() {
            break;
        }
        if asked.is_none_or(|t| t.elapsed() >= STATUS_EVERY) {
            asked = Some(Instant::now());
            match call(api.get(&name)).await {
                Ok(job) => {
                    if let Some(why) = failed(&job) {
                        return End::Failed(format!(
                            "the cluster Job {name} failed: {why}; {done} of {} runs finished, \
                             kept in the study's folder",
                            file.runs.len()
                        ));
                    }
                    if complete(&job) {
                        let since = *complete_since.get_or_insert_with(Instant::now);
                        if since.elapsed() >= COMPLETE_GRACE {
                            return End::Failed(format!(
                                "the cluster Job {name} completed, but {} of {} runs are not on \
                                 the volume at {}: do the pods mount the claim there?",
                                file.runs.len() - done,
                                file.runs.len(),
                                p.dir.display()
                            ));
                        }
                    }
                }
                Err(CallError::Api(kube::Error::Api(s))) if s.is_not_found() => {
                    return End::Failed(format!(
                        "the cluster Job {name} is gone (deleted outside telar); {done} of {} \
                         runs finished",
                        file.runs.len()
                    ));
                }
                Err(e) => {
                    tracing::warn!(id = p.id, job = %name, "cannot read the study Job's status: {e}");
                }
            }
        }
        tokio::time::sleep(POLL).await;
    }
    let dir = p.dir.to_path_buf();
    let command = format!("the cluster Job {name} in namespace {ns}: telar study aggregate");
    let aggregated = tokio::task::spawn_blocking(move || slices::aggregate(&dir, &command)).await;
    match aggregated {
        Ok(Ok(a)) => End::Done(Box::new(a.outcome)),
        Ok(Err(e)) => End::Failed(format!("cannot aggregate the runs: {e:#}")),
        Err(e) => End::Failed(format!("the aggregate stopped: {e}")),
    }
}

/// The client: to `--cluster-api` when given, else as the kubeconfig or
/// the in-cluster service account says.
async fn client(cluster: &ClusterConfig) -> Result<Client, String> {
    let config = match &cluster.api {
        Some(url) => Config::new(
            url.parse()
                .map_err(|e| format!("--cluster-api: {url:?} is not a URL: {e}"))?,
        ),
        None => Config::infer().await.map_err(|e| {
            format!("cannot find the Kubernetes API (no kubeconfig, not in a pod): {e}")
        })?,
    };
    Client::try_from(config).map_err(|e| format!("cannot make the Kubernetes client: {e}"))
}

/// Why a call to the API failed.
#[derive(Debug, thiserror::Error)]
enum CallError {
    #[error("{0}")]
    Api(kube::Error),
    #[error("no answer in {} s", API_TIMEOUT.as_secs())]
    Timeout,
}

async fn call<T>(f: impl Future<Output = Result<T, kube::Error>>) -> Result<T, CallError> {
    match tokio::time::timeout(API_TIMEOUT, f).await {
        Ok(r) => r.map_err(CallError::Api),
        Err(_) => Err(CallError::Timeout),
    }
}

/// The runs finished on the volume (a repeat with the run it repeats),
/// and their steps. `there` remembers the runs already seen (a run once
/// written stays), so each look asks the volume only for the others.
fn count_done(dir: &Path, file: &PlanFile, steps: &[u64], there: &mut [bool]) -> (usize, u64) {
    for r in &file.runs {
        if !there[r.index] && r.repeats.is_none() {
            there[r.index] = slices::run_path(dir, r.index).exists();
        }
    }
    file.runs
        .iter()
        .filter(|r| there[r.repeats.unwrap_or(r.index)])
        .fold((0, 0), |(n, s), r| (n + 1, s + steps[r.point]))
}

/// The Job's condition of `kind` with status True, if it has one.
fn condition<'j>(
    job: &'j Job,
    kind: &str,
) -> Option<&'j k8s_openapi::api::batch::v1::JobCondition> {
    job.status
        .as_ref()?
        .conditions
        .as_ref()?
        .iter()
        .find(|c| c.type_ == kind && c.status == "True")
}

/// Why the Job failed, if it has.
fn failed(job: &Job) -> Option<String> {
    let c = condition(job, "Failed")?;
    let mut why = c
        .message
        .clone()
        .or_else(|| c.reason.clone())
        .unwrap_or_else(|| "no reason given".into());
    if let Some(ix) = job.status.as_ref().and_then(|s| s.failed_indexes.as_ref()) {
        why.push_str(&format!(" (failed slices: {ix})"));
    }
    Some(why)
}

fn complete(job: &Job) -> bool {
    condition(job, "Complete").is_some()
}
