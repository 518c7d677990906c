//! The HTTP service: REST under `/api/v1`, the WebSocket stream, health and
//! metrics, graceful shutdown. Handlers never step physics: they talk to
//! session workers through `session`.

mod assets;
pub mod auth;
mod cache_route;
mod equilibrium_route;
mod error;
mod file_download;
mod guard;
mod json_body;
pub mod listen;
mod metrics;
mod offload;
pub mod replica;
mod routes;
mod runs_route;
mod studies;
pub mod tls;
mod ws;
mod ws_close;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use tokio::sync::watch;

pub use error::ApiError;
pub use replica::ReplicaConfig;

use crate::session::retention::Retention;
use crate::session::study_jobs::{StudyLimits, StudyRegistry};
use crate::session::{Limits, Registry};
use crate::store::{Database, Store, StoreError};

/// How the server runs.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub addr: SocketAddr,
    pub data_dir: PathBuf,
    pub limits: Limits,
    pub study_limits: StudyLimits,
    /// Where the run catalogue is (`--database`).
    pub database: Database,
    /// Which ended runs are removed (`--keep-runs`, `--keep-days`).
    pub retention: Retention,
    /// Origins allowed on the WebSocket upgrade besides the server's own
    /// (`scheme://host[:port]`, or `*` for any).
    pub allowed_origins: Vec<String>,
    /// Host names and addresses this server answers to besides loopback,
    /// the bound address and the advertised host (`*` for any).
    pub allowed_hosts: Vec<String>,
    /// This replica's name and address, and where its peers are.
    pub replica: ReplicaConfig,
    /// Whether requests need a token (`--auth`).
    pub auth: auth::AuthMode,
    /// `TELAR_ADMIN_TOKEN`, kept (hashed) as the admin token at start.
    pub admin_token: Option<auth::Secret>,
    /// Requests a second per address and per token (0: no limit).
    pub rate_limit: u32,
    /// `--tls-cert` and `--tls-key` (PEM), to serve HTTPS and WSS.
    pub tls: Option<(PathBuf, PathBuf)>,
}

/// What every handler can reach.
#[derive(Debug, Clone)]
pub struct AppState {
    pub registry: Arc<Registry>,
    /// Studies started over REST.
    pub studies: Arc<StudyRegistry>,
    /// The catalogue of every run, live or ended.
    pub store: Arc<Store>,
    pub allowed_origins: Arc<Vec<String>>,
    /// Cross-site protection: which hosts and origins may talk to us.
    pub guard: Arc<guard::Guard>,
    pub replica: Arc<ReplicaConfig>,
    /// The peers' names and URLs (for requests that belong elsewhere).
    pub peers: Arc<replica::Peers>,
    /// Equilibrium solves running.
    pub solves: Arc<crate::session::solves::Solves>,
    /// Open and refused connections.
    pub connections: Arc<listen::ConnectionStats>,
    /// What `/metrics` shows.
    pub metrics: Arc<metrics::Metrics>,
    /// Turns true when the server begins to shut down.
    pub shutdown: watch::Receiver<bool>,
    /// Whether requests need a token.
    pub auth: auth::AuthMode,
    /// Single-use stream tickets.
    pub tickets: Arc<auth::Tickets>,
    /// Per address and per token, if on.
    pub rate_limits: Option<Arc<auth::RateLimits>>,
    /// TLS for every connection, if configured.
    pub tls: Option<tls::Tls>,
}

impl AppState {
    /// State for a server with these settings, its catalogue opened (and
    /// migrated); `shutdown` is the sender that starts its shutdown.
    /// Blocks while the catalogue opens.
    pub fn new(config: &ServerConfig) -> Result<(Self, watch::Sender<bool>), StoreError> {
        let store = Arc::new(Store::open(&config.database, &config.data_dir)?);
        let (tx, rx) = watch::channel(false);
        let replica = config.replica.name.as_deref();
        let registry = Arc::new(Registry::new(
            config.limits.clone(),
            &config.data_dir,
            replica,
            Arc::clone(&store),
        ));
        let connections = Arc::new(listen::ConnectionStats::default());
        let metrics = Arc::new(metrics::Metrics::new(&registry.counters, &connections));
        let state = Self {
            registry,
            studies: Arc::new(StudyRegistry::new(
                &config.study_limits,
                &config.data_dir,
                replica,
                Arc::clone(&store),
            )),
            store,
            allowed_origins: Arc::new(config.allowed_origins.clone()),
            guard: Arc::new(guard::Guard::new(
                config.addr,
                &config.allowed_origins,
                &config.allowed_hosts,
                config.replica.advertise_url.as_deref(),
            )),
            replica: Arc::new(config.replica.clone()),
            peers: Arc::new(replica::Peers::default()),
            solves: Arc::new(crate::session::solves::Solves::new(
                config.limits.max_equilibrium_solves,
            )),
            connections,
            metrics,
            shutdown: rx,
            auth: config.auth,
            tickets: Arc::new(auth::Tickets::default()),
            rate_limits: auth::RateLimits::new(config.rate_limit).map(Arc::new),
            tls: None,
        };
        Ok((state, tx))
    }
}

/// The whole service as a router (tests call this directly).
pub fn app(state: AppState) -> Router {
    let limit = state.registry.limits.max_body_bytes;
    routes::router()
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            auth::authenticate,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            replica::route_to_owner,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::guard,
        ))
        .layer(axum::middleware::from_fn(access_log))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            metrics::record,
        ))
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::Extension(json_body::BodyLimit(limit)))
        .with_state(state)
}

/// Middleware: one debug line per request: method, path, status, time.
/// Never the query string (a stream's ticket travels there) nor a header.
async fn access_log(
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    let (method, path) = (req.method().clone(), req.uri().path().to_string());
    let start = std::time::Instant::now();
    let response = next.run(req).await;
    tracing::debug!(
        %method,
        %path,
        status = response.status().as_u16(),
        ms = start.elapsed().as_secs_f64() * 1e3,
        "request"
    );
    response
}

/// Serve `state`'s app on `listener` with its connection limits until its
/// shutdown turns true, then wait up to `drain` for open connections (the
/// tests' in-process servers run this too).
pub async fn serve_app(listener: tokio::net::TcpListener, state: AppState, drain: Duration) {
    let limits = listen::ConnectionLimits {
        header_timeout: state.registry.limits.header_timeout,
        max_connections: state.registry.limits.max_connections,
    };
    let stats = Arc::clone(&state.connections);
    let shutdown = state.shutdown.clone();
    let tls = state.tls.clone().map(|t| t.0);
    listen::serve_connections(listener, app(state), limits, stats, shutdown, drain, tls).await;
}

/// Tell the catalogue where this replica serves (a named replica that
/// advertises its URL), for replicas that share it (`replica.rs`).
async fn announce(state: &AppState) {
    let (Some(name), Some(url)) = (
        state.replica.name.clone(),
        state.replica.advertise_url.clone(),
    ) else {
        return;
    };
    let store = Arc::clone(&state.store);
    let done = tokio::task::spawn_blocking(move || {
        store.announce(
            &name,
            &url,
            crate::io::timestamp::unix_ms(std::time::SystemTime::now()),
        )
    })
    .await;
    if let Ok(Err(e)) = done {
        tracing::warn!("cannot announce this replica in the catalogue: {e}");
    }
}

/// Now and then, stop sessions that nobody has watched or asked about for
/// the idle timeout (realtime ones, and batch ones that have ended); once
/// a minute, announce this replica again.
async fn reap_idle(state: AppState, retention: Retention, data_dir: PathBuf) {
    let mut tick = tokio::time::interval(Duration::from_secs(5));
    let replica = state.replica.name.clone().unwrap_or_default();
    for round in 0u64.. {
        tick.tick().await;
        if round % 12 == 11 {
            announce(&state).await;
            if let Some(l) = &state.rate_limits {
                l.shrink();
            }
        }
        // Retention once a minute (and before serving, in `serve`).
        if round % 12 == 11 && !retention.is_unbounded() {
            let (store, dir, replica) =
                (Arc::clone(&state.store), data_dir.clone(), replica.clone());
            let pruned = tokio::task::spawn_blocking(move || {
                crate::session::retention::prune(&store, &dir, &replica, retention)
            })
            .await;
            if let Ok(Err(e)) = pruned {
                tracing::error!("retention: {e}");
            }
        }
        let timeout = state.registry.limits.idle_timeout;
        for s in state.registry.list() {
            // A batch run that is still going is working, not idle.
            let working = s.mode == crate::session::Mode::Batch && !s.live().status.is_final();
            if !working && s.idle_for().is_some_and(|idle| idle > timeout) {
                tracing::info!(id = %s.id, "stopping an idle session");
                if let Some(s) = state.registry.retire(&s.id) {
                    let registry = Arc::clone(&state.registry);
                    tokio::task::spawn_blocking(move || registry.finish_retiring(&s));
                }
            }
        }
    }
}

/// How long shutdown waits for workers, studies and solves to stop, and
/// then for connections to finish the request they are on: together well
/// inside the 5 s a container runtime grants before SIGKILL.
const STOP_WAIT: Duration = Duration::from_secs(3);
const DRAIN_WAIT: Duration = Duration::from_secs(1);

/// Serve until SIGINT or SIGTERM, then shut down in order: stop accepting,
/// tell WebSocket clients (close 1001), stop equilibrium solves, the
/// workers (recordings end whole, marked interrupted) and running studies,
/// let connections finish the request they are on, return.
pub async fn serve(config: ServerConfig) -> anyhow::Result<()> {
    let listener = tokio::net::TcpListener::bind(config.addr).await?;
    let local = listener.local_addr()?;
    let (mut state, shutdown_tx) = AppState::new(&config)?;
    if let Some((cert, key)) = &config.tls {
        state.tls = Some(tls::acceptor(cert, key).map_err(|e| anyhow::anyhow!("{e}"))?);
    }
    if let Some(token) = &config.admin_token {
        state
            .store
            .put_admin_token(&token.0)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        tracing::info!("the admin token of TELAR_ADMIN_TOKEN is accepted");
    }
    if config.auth == auth::AuthMode::Tokens && state.store.tokens()?.is_empty() {
        tracing::warn!(
            "--auth tokens and no token yet: make one with `telar token create --name NAME`"
        );
    }
    let replica = config.replica.name.clone().unwrap_or_default();
    let interrupted = crate::session::recovery::recover(&state.store, &config.data_dir, &replica)?;
    let resumed = state.studies.resume(&interrupted);
    if !resumed.is_empty() {
        tracing::info!(studies = ?resumed, "resumed studies an earlier server left interrupted");
    }
    let pruned = crate::session::retention::prune(
        &state.store,
        &config.data_dir,
        &replica,
        config.retention,
    )?;
    if !pruned.is_empty() {
        tracing::info!(runs = ?pruned, "removed runs past --keep-runs or --keep-days");
    }
    if !interrupted.is_empty() {
        tracing::warn!(
            runs = ?interrupted,
            "runs left running by an earlier server are marked interrupted"
        );
    }
    tracing::info!(
        addr = %local,
        data_dir = %config.data_dir.display(),
        catalogue = %config.database.describe(&config.data_dir),
        "telar serving"
    );
    let scheme = if state.tls.is_some() { "https" } else { "http" };
    eprintln!("telar: listening on {scheme}://{local}");
    announce(&state).await;
    let reaper = tokio::spawn(reap_idle(
        state.clone(),
        config.retention,
        config.data_dir.clone(),
    ));
    let registry = Arc::clone(&state.registry);
    let studies = Arc::clone(&state.studies);
    let solves = Arc::clone(&state.solves);
    let (store, name) = (Arc::clone(&state.store), state.replica.name.clone());
    let accepting = tokio::spawn(serve_app(listener, state, STOP_WAIT + DRAIN_WAIT));
    shutdown_signal().await;
    tracing::info!("shutting down");
    if let Some(name) = name {
        let withdrawn = tokio::task::spawn_blocking(move || store.withdraw(&name)).await;
        if let Ok(Err(e)) = withdrawn {
            tracing::warn!("cannot withdraw this replica from the catalogue: {e}");
        }
    }
    registry.begin_shutdown();
    studies.begin_shutdown();
    solves.shut_down();
    let _ = shutdown_tx.send(true);
    // Let WebSocket tasks send their close frames.
    tokio::time::sleep(Duration::from_millis(100)).await;
    let stopping = tokio::task::spawn_blocking(move || {
        studies.interrupt_all();
        registry.stop_all();
    });
    if tokio::time::timeout(STOP_WAIT, stopping).await.is_err() {
        tracing::warn!("workers still running at exit");
    }
    let _ = tokio::time::timeout(DRAIN_WAIT, accepting).await;
    reaper.abort();
    tracing::info!("stopped");
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}

/// Every route as (method, path): the router's own table, for checking
/// against `api/openapi.yaml`.
pub fn route_table() -> Vec<(&'static str, &'static str)> {
    routes::routes()
        .into_iter()
        .map(|(m, p, _)| (m, p))
        .collect()
}
