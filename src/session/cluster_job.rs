//! The Kubernetes Job of a study placed on the cluster (`"placement":
//! "cluster"`), built from the study and this server's cluster settings,
//! with no cluster needed: an Indexed Job of one pod per slice, each
//! running `telar study run-slice` over the plan on the shared volume
//! (its slice is `JOB_COMPLETION_INDEX`), a failed slice retried alone
//! (`backoffLimitPerIndex`), exit 2 (the plan is wrong) failing its index
//! at once. `deploy/k8s/study-job.yaml` is the same Job written by hand.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use k8s_openapi::api::batch::v1::{
    Job, JobSpec, PodFailurePolicy, PodFailurePolicyOnExitCodesRequirement, PodFailurePolicyRule,
};
use k8s_openapi::api::core::v1::{
    Capabilities, Container, PersistentVolumeClaimVolumeSource, PodSecurityContext, PodSpec,
    PodTemplateSpec, ResourceRequirements, SeccompProfile, SecurityContext, Volume, VolumeMount,
};
use k8s_openapi::apimachinery::pkg::api::resource::Quantity;
use k8s_openapi::apimachinery::pkg::apis::meta::v1::ObjectMeta;

/// The most slices one study may ask for.
pub const MAX_SLICES: usize = 256;

/// Retries of a failed slice (`backoffLimitPerIndex`).
pub const RETRIES_PER_SLICE: i32 = 2;

/// Seconds a finished Job is kept before Kubernetes removes it.
pub const KEEP_FINISHED_SECONDS: i32 = 86_400;

/// The user and group the slices run as (the image's `telar` user).
const RUN_AS: i64 = 10_001;

/// How this server places studies on a cluster (`telar serve --cluster-*`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClusterConfig {
    /// The image the slices run (`--cluster-image`), as a kubelet pulls it.
    pub image: String,
    /// The namespace of the Jobs (`--cluster-namespace`).
    pub namespace: String,
    /// Where this server and every slice's pod mount the shared volume
    /// (`--cluster-studies-dir`): each study is planned into a folder of
    /// its own there.
    pub studies_dir: PathBuf,
    /// The ReadWriteMany claim of that volume (`--cluster-volume-claim`).
    pub volume_claim: String,
    /// Slices of a study that names none (`--cluster-slices`).
    pub slices: usize,
    /// Worker threads in each slice's pod (`--cluster-slice-threads`).
    pub slice_threads: usize,
    /// Each slice's CPU, requested and its limit (`--cluster-slice-cpu`).
    pub slice_cpu: String,
    /// Each slice's memory, requested and its limit (`--cluster-slice-memory`).
    pub slice_memory: String,
    /// Seconds a study's Job may run before Kubernetes stops it
    /// (`--cluster-job-deadline`).
    pub deadline_seconds: i64,
    /// The Kubernetes API's URL (`--cluster-api`, for `kubectl proxy`);
    /// unset, the client's own inference: the kubeconfig, else the
    /// in-cluster service account.
    pub api: Option<String>,
}

impl ClusterConfig {
    /// Every setting checked, or what is wrong with the first that is not
    /// (named as its flag).
    pub fn check(&self) -> Result<(), String> {
        if self.image.trim().is_empty() || self.image.chars().any(char::is_whitespace) {
            return Err(format!(
                "--cluster-image: {:?} is not an image reference",
                self.image
            ));
        }
        if !dns_label(&self.namespace) {
            return Err(format!(
                "--cluster-namespace: {:?} is not a namespace (lower-case letters, digits and '-', \
                 at most 63)",
                self.namespace
            ));
        }
        if !dns_label(&self.volume_claim) {
            return Err(format!(
                "--cluster-volume-claim: {:?} is not a claim name (lower-case letters, digits and \
                 '-', at most 63)",
                self.volume_claim
            ));
        }
        if !self.studies_dir.is_absolute() {
            return Err(format!(
                "--cluster-studies-dir: {} must be an absolute path (the pods mount the volume \
                 there too)",
                self.studies_dir.display()
            ));
        }
        if !(1..=MAX_SLICES).contains(&self.slices) {
            return Err(format!(
                "--cluster-slices: {} is not from 1 to {MAX_SLICES}",
                self.slices
            ));
        }
        if !(1..=256).contains(&self.slice_threads) {
            return Err(format!(
                "--cluster-slice-threads: {} is not from 1 to 256",
                self.slice_threads
            ));
        }
        if !quantity(&self.slice_cpu) {
            return Err(format!(
                "--cluster-slice-cpu: {:?} is not a quantity (2, 500m, 1.5)",
                self.slice_cpu
            ));
        }
        if !quantity(&self.slice_memory) {
            return Err(format!(
                "--cluster-slice-memory: {:?} is not a quantity (1Gi, 512Mi)",
                self.slice_memory
            ));
        }
        if self.deadline_seconds < 1 {
            return Err("--cluster-job-deadline: at least 1 second".into());
        }
        Ok(())
    }

    /// The folder a study is planned into.
    pub fn study_dir(&self, id: &str) -> PathBuf {
        self.studies_dir.join(id)
    }
}

/// A DNS-1123 label: what Kubernetes takes as a namespace or claim name.
fn dns_label(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 63
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
        && !s.starts_with('-')
        && !s.ends_with('-')
}

/// A Kubernetes quantity as written by people: a decimal number and one of
/// its suffixes (`m`, `k`, `M`, `G`, `T`, `Ki`, `Mi`, `Gi`, `Ti`), or none.
fn quantity(s: &str) -> bool {
    let digits_end = s
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(s.len());
    let (number, suffix) = s.split_at(digits_end);
    let number_ok = !number.is_empty()
        && number.matches('.').count() <= 1
        && number.chars().any(|c| c.is_ascii_digit())
        && number.parse::<f64>().is_ok_and(|x| x > 0.0);
    number_ok
        && matches!(
            suffix,
            "" | "m" | "k" | "M" | "G" | "T" | "Ki" | "Mi" | "Gi" | "Ti"
        )
}

/// The Job's name for study `id`: `telar-study-` and the id in lower case,
/// anything but letters and digits made '-', at most 63 characters (the
/// pods' `job-name` label is as long).
pub fn job_name(id: &str) -> String {
    let mut name: String = format!("telar-study-{id}")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    name.truncate(63);
    while name.ends_with('-') {
        name.pop();
    }
    name
}

/// The labels of the Job and its pods.
fn labels(id: &str) -> BTreeMap<String, String> {
    // A study id is letters, digits and '.', at most a replica's name and a
    // counter long: a label value as it is, cut to 63 if need be.
    let value: String = id
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
        .take(63)
        .collect();
    BTreeMap::from([
        (
            "app.kubernetes.io/name".to_string(),
            "telar-study".to_string(),
        ),
        (
            "app.kubernetes.io/managed-by".to_string(),
            "telar".to_string(),
        ),
        ("telar.dev/study".to_string(), value),
    ])
}

/// The Job that runs study `id`, planned into `dir` on the shared volume,
/// in `slices` slices.
pub fn job_for(id: &str, dir: &Path, slices: usize, cluster: &ClusterConfig) -> Job {
    let slices32 = i32::try_from(slices).unwrap_or(i32::MAX);
    let resources = BTreeMap::from([
        ("cpu".to_string(), Quantity(cluster.slice_cpu.clone())),
        ("memory".to_string(), Quantity(cluster.slice_memory.clone())),
    ]);
    let slice = Container {
        name: "slice".into(),
        image: Some(cluster.image.clone()),
        image_pull_policy: Some("IfNotPresent".into()),
        // The slice is JOB_COMPLETION_INDEX, which the Job sets in each pod.
        args: Some(vec![
            "study".into(),
            "run-slice".into(),
            dir.display().to_string(),
            "--count".into(),
            slices.to_string(),
            "--threads".into(),
            cluster.slice_threads.to_string(),
            "--quiet".into(),
        ]),
        volume_mounts: Some(vec![VolumeMount {
            name: "studies".into(),
            mount_path: cluster.studies_dir.display().to_string(),
            ..VolumeMount::default()
        }]),
        resources: Some(ResourceRequirements {
            requests: Some(resources.clone()),
            limits: Some(resources),
            ..ResourceRequirements::default()
        }),
        security_context: Some(SecurityContext {
            allow_privilege_escalation: Some(false),
            read_only_root_filesystem: Some(true),
            capabilities: Some(Capabilities {
                drop: Some(vec!["ALL".into()]),
                ..Capabilities::default()
            }),
            ..SecurityContext::default()
        }),
        ..Container::default()
    };
    Job {
        metadata: ObjectMeta {
            name: Some(job_name(id)),
            namespace: Some(cluster.namespace.clone()),
            labels: Some(labels(id)),
            ..ObjectMeta::default()
        },
        spec: Some(JobSpec {
            completion_mode: Some("Indexed".into()),
            completions: Some(slices32),
            parallelism: Some(slices32),
            backoff_limit_per_index: Some(RETRIES_PER_SLICE),
            pod_failure_policy: Some(PodFailurePolicy {
                rules: vec![PodFailurePolicyRule {
                    // Exit 2: the study or its plan is wrong; retrying
                    // cannot help.
                    action: "FailIndex".into(),
                    on_exit_codes: Some(PodFailurePolicyOnExitCodesRequirement {
                        container_name: Some("slice".into()),
                        operator: "In".into(),
                        values: vec![2],
                    }),
                    on_pod_conditions: None,
                }],
            }),
            active_deadline_seconds: Some(cluster.deadline_seconds),
            ttl_seconds_after_finished: Some(KEEP_FINISHED_SECONDS),
            template: PodTemplateSpec {
                metadata: Some(ObjectMeta {
                    labels: Some(labels(id)),
                    ..ObjectMeta::default()
                }),
                spec: Some(PodSpec {
                    restart_policy: Some("Never".into()),
                    automount_service_account_token: Some(false),
                    security_context: Some(PodSecurityContext {
                        run_as_non_root: Some(true),
                        run_as_user: Some(RUN_AS),
                        run_as_group: Some(RUN_AS),
                        fs_group: Some(RUN_AS),
                        seccomp_profile: Some(SeccompProfile {
                            type_: "RuntimeDefault".into(),
                            ..SeccompProfile::default()
                        }),
                        ..PodSecurityContext::default()
                    }),
                    containers: vec![slice],
                    volumes: Some(vec![Volume {
                        name: "studies".into(),
                        persistent_volume_claim: Some(PersistentVolumeClaimVolumeSource {
                            claim_name: cluster.volume_claim.clone(),
                            read_only: None,
                        }),
                        ..Volume::default()
                    }]),
                    ..PodSpec::default()
                }),
            },
            ..JobSpec::default()
        }),
        status: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_names_are_dns_labels() {
        assert_eq!(job_name("st12"), "telar-study-st12");
        assert_eq!(job_name("telar-0.st3"), "telar-study-telar-0-st3");
        let long = job_name(&format!("{}.st1", "R".repeat(80)));
        assert!(long.len() <= 63 && dns_label(&long), "{long}");
    }

    #[test]
    fn quantities_are_checked() {
        for ok in ["2", "500m", "1.5", "1Gi", "512Mi", "4G"] {
            assert!(quantity(ok), "{ok}");
        }
        for bad in ["", "m", "2 cores", "1.2.3", "-1", "0", "1gb", "1Gi "] {
            assert!(!quantity(bad), "{bad}");
        }
    }
}
