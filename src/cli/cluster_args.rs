//! `telar serve`'s settings for studies placed on a Kubernetes cluster
//! (`"placement": "cluster"`): none unless `--cluster-image` is given.

use std::path::PathBuf;

use clap::Args;

use crate::session::cluster_job::ClusterConfig;

/// Where the namespace of the pod this server runs in is written.
const POD_NAMESPACE: &str = "/var/run/secrets/kubernetes.io/serviceaccount/namespace";

#[derive(Debug, Args)]
pub struct ClusterArgs {
    /// Place the studies that ask for it (`"placement": "cluster"`) on the
    /// cluster, as Indexed Jobs whose pods run this image (this server's
    /// own, as a kubelet pulls it). Unset: studies run here only.
    #[arg(long, env = "TELAR_CLUSTER_IMAGE")]
    pub cluster_image: Option<String>,
    /// The Jobs' namespace. Default: the namespace of the pod this server
    /// runs in, else `default`.
    #[arg(long, env = "TELAR_CLUSTER_NAMESPACE")]
    pub cluster_namespace: Option<String>,
    /// Where this server and the Jobs' pods both mount the shared
    /// (ReadWriteMany) volume; each study is planned into a folder there.
    #[arg(long, env = "TELAR_CLUSTER_STUDIES_DIR", default_value = "/studies")]
    pub cluster_studies_dir: PathBuf,
    /// The claim of that volume, mounted into the pods.
    #[arg(
        long,
        env = "TELAR_CLUSTER_VOLUME_CLAIM",
        default_value = "telar-studies"
    )]
    pub cluster_volume_claim: String,
    /// Slices (pods) of a study that names none; cut to its runs.
    #[arg(long, env = "TELAR_CLUSTER_SLICES", default_value_t = 4)]
    pub cluster_slices: usize,
    /// Worker threads in each slice's pod.
    #[arg(long, env = "TELAR_CLUSTER_SLICE_THREADS", default_value_t = 2)]
    pub cluster_slice_threads: usize,
    /// Each slice's CPU, requested and its limit (a Kubernetes quantity).
    #[arg(long, env = "TELAR_CLUSTER_SLICE_CPU", default_value = "2")]
    pub cluster_slice_cpu: String,
    /// Each slice's memory, requested and its limit.
    #[arg(long, env = "TELAR_CLUSTER_SLICE_MEMORY", default_value = "1Gi")]
    pub cluster_slice_memory: String,
    /// Seconds a study's Job may run before Kubernetes stops it.
    #[arg(long, env = "TELAR_CLUSTER_JOB_DEADLINE", default_value_t = 86_400)]
    pub cluster_job_deadline: i64,
    /// The Kubernetes API's URL, as `kubectl proxy` serves it
    /// (`http://127.0.0.1:8001`). Default: the kubeconfig, else the
    /// service account of the pod this server runs in.
    #[arg(long, env = "TELAR_CLUSTER_API")]
    pub cluster_api: Option<String>,
}

impl ClusterArgs {
    /// The cluster settings (None without `--cluster-image`), checked.
    pub fn config(&self) -> Result<Option<ClusterConfig>, String> {
        let Some(image) = &self.cluster_image else {
            return Ok(None);
        };
        let namespace = self.cluster_namespace.clone().unwrap_or_else(|| {
            std::fs::read_to_string(POD_NAMESPACE)
                .ok()
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| "default".into())
        });
        let config = ClusterConfig {
            image: image.clone(),
            namespace,
            studies_dir: self.cluster_studies_dir.clone(),
            volume_claim: self.cluster_volume_claim.clone(),
            slices: self.cluster_slices,
            slice_threads: self.cluster_slice_threads,
            slice_cpu: self.cluster_slice_cpu.clone(),
            slice_memory: self.cluster_slice_memory.clone(),
            deadline_seconds: self.cluster_job_deadline,
            api: self.cluster_api.clone(),
        };
        config.check()?;
        Ok(Some(config))
    }
}
