//! `telar serve`.

use std::net::SocketAddr;
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;

use crate::server::auth::{AuthMode, Secret};
use crate::server::{ReplicaConfig, ServerConfig, serve as run_server};
use crate::session::Limits;
use crate::session::checkpoints::CheckpointPolicy;
use crate::session::retention::Retention;
use crate::session::study_jobs::StudyLimits;

/// Settings of `telar serve`; each also reads an environment variable.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "TELAR_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    #[command(flatten)]
    pub data: super::data_args::DataArgs,
    #[command(flatten)]
    pub cluster: super::cluster_args::ClusterArgs,
    /// Keep this replica's N newest runs; older ended ones are removed with
    /// their files (0: keep all). A live run is never removed.
    #[arg(long, env = "TELAR_KEEP_RUNS", default_value_t = 0)]
    pub keep_runs: usize,
    /// Remove this replica's ended runs older than D days, with their files
    /// (0: keep all).
    #[arg(long, env = "TELAR_KEEP_DAYS", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=36_500))]
    pub keep_days: u64,
    /// Sessions alive at once.
    #[arg(long, env = "TELAR_MAX_SESSIONS", default_value_t = Limits::default().max_sessions)]
    pub max_sessions: usize,
    /// Particles in one session.
    #[arg(long, env = "TELAR_MAX_PARTICLES", default_value_t = Limits::default().max_particles_per_session)]
    pub max_particles: usize,
    /// Particles over all sessions.
    #[arg(long, env = "TELAR_MAX_TOTAL_PARTICLES", default_value_t = Limits::default().max_total_particles)]
    pub max_total_particles: usize,
    /// WebSocket clients per session.
    #[arg(long, env = "TELAR_MAX_CLIENTS", default_value_t = Limits::default().max_clients_per_session)]
    pub max_clients: usize,
    /// Largest request body, bytes.
    #[arg(long, env = "TELAR_MAX_BODY_BYTES", default_value_t = Limits::default().max_body_bytes)]
    pub max_body_bytes: usize,
    /// Largest WebSocket message from a client, bytes.
    #[arg(long, env = "TELAR_MAX_WS_MESSAGE_BYTES", default_value_t = Limits::default().max_ws_message_bytes)]
    pub max_ws_message_bytes: usize,
    /// Seconds a session without clients or requests lives on.
    #[arg(long, env = "TELAR_IDLE_TIMEOUT", default_value_t = Limits::default().idle_timeout.as_secs())]
    pub idle_timeout: u64,
    /// Studies running at once (POST /api/v1/studies beyond it: 429).
    #[arg(long, env = "TELAR_MAX_STUDIES_RUNNING", default_value_t = StudyLimits::default().max_running)]
    pub max_studies_running: usize,
    /// Studies kept (running, or ended and not deleted); the oldest ended
    /// one and its folder go first.
    #[arg(long, env = "TELAR_MAX_STUDIES_KEPT", default_value_t = StudyLimits::default().max_kept)]
    pub max_studies_kept: usize,
    /// Runs in one study started over REST.
    #[arg(long, env = "TELAR_MAX_STUDY_RUNS", default_value_t = StudyLimits::default().max_runs)]
    pub max_study_runs: usize,
    /// Worker threads of each study (0: all cores).
    #[arg(long, env = "TELAR_STUDY_THREADS", default_value_t = StudyLimits::default().threads)]
    pub study_threads: usize,
    /// Equilibrium solves running at once (POST /api/v1/equilibrium beyond
    /// it: 429).
    #[arg(long, env = "TELAR_MAX_EQUILIBRIUM_SOLVES", default_value_t = Limits::default().max_equilibrium_solves, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1024))]
    pub max_equilibrium_solves: usize,
    /// Seconds an equilibrium solve may run; then it stops and answers with
    /// the shape so far (`"stopped": "time_limit"`).
    #[arg(long, env = "TELAR_EQUILIBRIUM_TIMEOUT", default_value_t = Limits::default().equilibrium_timeout.as_secs(), value_parser = clap::value_parser!(u64).range(1..=86_400))]
    pub equilibrium_timeout: u64,
    /// Seconds a connection has to send a request's headers, from when it
    /// opens or from its previous response (so idle keep-alive connections
    /// close after it too).
    #[arg(long, env = "TELAR_HEADER_TIMEOUT", default_value_t = Limits::default().header_timeout.as_secs(), value_parser = clap::value_parser!(u64).range(1..=3600))]
    pub header_timeout: u64,
    /// Open connections at once, WebSocket streams included; beyond it a
    /// new connection is answered 503 and closed.
    #[arg(long, env = "TELAR_MAX_CONNECTIONS", default_value_t = Limits::default().max_connections, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1_000_000))]
    pub max_connections: usize,
    /// Extra origins allowed to change state over REST and to open
    /// WebSocket streams (comma-separated `scheme://host[:port]`, or `*`);
    /// the server's own origin and clients without an Origin header are
    /// always allowed.
    #[arg(long, env = "TELAR_ALLOW_ORIGINS", value_delimiter = ',')]
    pub allow_origin: Vec<String>,
    /// Extra host names this server answers to (comma-separated names or
    /// IP literals, any port; `*.example.com` for its subdomains; `*` for
    /// any); loopback, the bound address (any IP when bound to 0.0.0.0 or
    /// ::) and the --advertise-url host always are.
    #[arg(long, env = "TELAR_ALLOW_HOSTS", value_delimiter = ',')]
    pub allow_host: Vec<String>,
    /// This replica's name, put into every session and study id
    /// (`NAME.s1`); in Kubernetes, the pod's name. Unset: a server alone.
    #[arg(long, env = "TELAR_REPLICA")]
    pub replica: Option<String>,
    /// This replica's own base URL as clients reach it
    /// (`http://10.1.2.3:8080`), for the sessions' absolute URLs and for
    /// its peers.
    #[arg(long, env = "TELAR_ADVERTISE_URL")]
    pub advertise_url: Option<String>,
    /// The other replicas (comma-separated base URLs, or `dns:HOST:PORT` for
    /// every address of a headless Service), asked when a request names a
    /// session that lives elsewhere.
    #[arg(long, env = "TELAR_PEERS", value_delimiter = ',')]
    pub peers: Vec<String>,
    /// Who may use the API: `none` (anyone who reaches the server: only on
    /// a loopback address, unless --insecure-no-auth) or `tokens`
    /// (`Authorization: Bearer`, tokens from `telar token create`, or the
    /// admin token in the environment variable TELAR_ADMIN_TOKEN).
    #[arg(long, env = "TELAR_AUTH", value_enum, default_value = "none")]
    pub auth: AuthMode,
    /// Serve without auth on an address other than loopback: anyone who
    /// reaches it may run, read and delete every run.
    #[arg(long, env = "TELAR_INSECURE_NO_AUTH")]
    pub insecure_no_auth: bool,
    /// REST requests a second allowed each client address and each token,
    /// with bursts of twice that (past it: 429 with Retry-After); 0 for no
    /// limit. Default: 50 with --auth tokens, none without.
    #[arg(long, env = "TELAR_RATE_LIMIT", value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
    pub rate_limit: Option<u32>,
    /// Serve HTTPS and WSS with this certificate chain (PEM); with
    /// --tls-key.
    #[arg(long, env = "TELAR_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<std::path::PathBuf>,
    /// The private key (PEM) of --tls-cert.
    #[arg(long, env = "TELAR_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<std::path::PathBuf>,
    /// Seconds a WebSocket client's socket may take to accept a message
    /// (and to answer a ping) before the client is closed with 1008.
    #[arg(long, env = "TELAR_WS_SEND_TIMEOUT", default_value_t = Limits::default().ws_send_timeout.as_secs(), value_parser = clap::value_parser!(u64).range(1..=MAX_WS_SECONDS))]
    pub ws_send_timeout: u64,
    /// Seconds between the server's pings to each WebSocket client.
    #[arg(long, env = "TELAR_WS_PING_INTERVAL", default_value_t = Limits::default().ws_ping_interval.as_secs(), value_parser = clap::value_parser!(u64).range(1..=MAX_WS_SECONDS))]
    pub ws_ping_interval: u64,
    /// A session writes a checkpoint every N steps (0: not by steps), just
    /// after a frame.
    #[arg(long, env = "TELAR_CHECKPOINT_EVERY_STEPS", default_value_t = CheckpointPolicy::default().every_steps)]
    pub checkpoint_every_steps: u64,
    /// A session writes a checkpoint every S seconds of wall time (0: not by
    /// time), just after a frame; and always when it is stopped.
    #[arg(long, env = "TELAR_CHECKPOINT_EVERY_SECONDS", default_value_t = CheckpointPolicy::default().every.as_secs(), value_parser = clap::value_parser!(u64).range(0..=86_400))]
    pub checkpoint_every_seconds: u64,
    /// Checkpoints kept per session, the newest.
    #[arg(long, env = "TELAR_CHECKPOINTS_KEPT", default_value_t = CheckpointPolicy::default().kept, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
    pub checkpoints_kept: usize,
}

/// `--rate-limit` with `--auth tokens` when not given.
pub const DEFAULT_RATE_LIMIT: u32 = 50;

/// The most `--ws-send-timeout` and `--ws-ping-interval` take: a day.
const MAX_WS_SECONDS: u64 = 86_400;

/// Whether serving `addr` with `auth` is allowed; the refusal says how to
/// set tokens.
pub fn check_exposure(addr: SocketAddr, auth: AuthMode, insecure: bool) -> Result<(), String> {
    if auth == AuthMode::None && !addr.ip().is_loopback() && !insecure {
        return Err(format!(
            "refusing to serve on {addr} without auth: anyone who can reach it could run, read \
             and delete every run. Give --auth tokens (TELAR_AUTH=tokens) and make a token with \
             `telar token create --name NAME` (on the same --data-dir or --database), or set \
             TELAR_ADMIN_TOKEN=telar_admin_$(openssl rand -hex 32); or bind 127.0.0.1; or give \
             --insecure-no-auth to serve openly anyway"
        ));
    }
    Ok(())
}

pub fn serve(a: ServeArgs) -> ExitCode {
    if let Err(e) = check_exposure(a.addr, a.auth, a.insecure_no_auth) {
        eprintln!("telar serve: {e}");
        return ExitCode::from(2);
    }
    if a.auth == AuthMode::None && !a.addr.ip().is_loopback() {
        tracing::warn!(
            addr = %a.addr,
            "serving without auth (--insecure-no-auth): anyone who reaches this address may do anything"
        );
    }
    // From the environment only, never a flag (a flag shows in `ps`).
    let admin_token = std::env::var("TELAR_ADMIN_TOKEN")
        .ok()
        .filter(|t| !t.is_empty())
        .map(Secret);
    if admin_token.is_some() && a.auth == AuthMode::None {
        eprintln!("telar serve: TELAR_ADMIN_TOKEN is set but --auth is none; give --auth tokens");
        return ExitCode::from(2);
    }
    let database = match a.data.database() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("telar serve: --database: {e}");
            return ExitCode::from(2);
        }
    };
    let cluster = match a.cluster.config() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("telar serve: {e}");
            return ExitCode::from(2);
        }
    };
    let config = ServerConfig {
        addr: a.addr,
        data_dir: a.data.data_dir,
        limits: Limits {
            max_sessions: a.max_sessions,
            max_particles_per_session: a.max_particles,
            max_total_particles: a.max_total_particles,
            max_clients_per_session: a.max_clients,
            max_body_bytes: a.max_body_bytes,
            max_ws_message_bytes: a.max_ws_message_bytes,
            idle_timeout: Duration::from_secs(a.idle_timeout),
            max_equilibrium_solves: a.max_equilibrium_solves,
            equilibrium_timeout: Duration::from_secs(a.equilibrium_timeout),
            header_timeout: Duration::from_secs(a.header_timeout),
            max_connections: a.max_connections,
            ws_send_timeout: Duration::from_secs(a.ws_send_timeout),
            ws_ping_interval: Duration::from_secs(a.ws_ping_interval),
            checkpoints: CheckpointPolicy {
                every_steps: a.checkpoint_every_steps,
                every: Duration::from_secs(a.checkpoint_every_seconds),
                kept: a.checkpoints_kept,
            },
            ..Limits::default()
        },
        study_limits: StudyLimits {
            max_running: a.max_studies_running,
            max_kept: a.max_studies_kept,
            max_runs: a.max_study_runs,
            max_particles: a.max_particles,
            threads: a.study_threads,
            cluster,
        },
        database,
        retention: Retention {
            keep_runs: (a.keep_runs > 0).then_some(a.keep_runs),
            keep_days: (a.keep_days > 0).then_some(a.keep_days),
        },
        allowed_origins: a.allow_origin,
        allowed_hosts: a.allow_host,
        replica: ReplicaConfig {
            name: a.replica,
            advertise_url: a.advertise_url.map(|u| u.trim_end_matches('/').to_string()),
            peers: a.peers,
        },
        auth: a.auth,
        admin_token,
        tls: a.tls_cert.zip(a.tls_key),
        rate_limit: a.rate_limit.unwrap_or(match a.auth {
            AuthMode::Tokens => DEFAULT_RATE_LIMIT,
            AuthMode::None => 0,
        }),
    };
    if let Err(e) = config.replica.validate() {
        eprintln!("telar serve: {e}");
        return ExitCode::from(2);
    }
    super::block_on(run_server(config))
}
