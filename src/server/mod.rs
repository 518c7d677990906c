//! The HTTP service: REST under `/api/v1`, the WebSocket stream, health and
//! metrics, graceful shutdown. Handlers never step physics: they talk to
//! session workers through `session`.

mod assets;
mod error;
mod guard;
mod json;
pub mod replica;
mod routes;
pub mod studies;
mod ws;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use tokio::sync::watch;

pub use error::ApiError;
pub use replica::ReplicaConfig;

use crate::session::{Limits, Registry};
use studies::StudyRegistry;

/// How the server runs.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    pub addr: SocketAddr,
    pub data_dir: PathBuf,
    pub limits: Limits,
    /// Origins allowed on the WebSocket upgrade besides the server's own
    /// (`scheme://host[:port]`, or `*` for any).
    pub allowed_origins: Vec<String>,
    /// Host names and addresses this server answers to besides loopback,
    /// the bound address and the advertised host (`*` for any).
    pub allowed_hosts: Vec<String>,
    /// This replica's name and address, and where its peers are.
    pub replica: ReplicaConfig,
}

/// What every handler can reach.
#[derive(Debug, Clone)]
pub struct AppState {
    pub registry: Arc<Registry>,
    /// Studies started over REST.
    pub studies: Arc<StudyRegistry>,
    pub allowed_origins: Arc<Vec<String>>,
    /// Cross-site protection: which hosts and origins may talk to us.
    pub guard: Arc<guard::Guard>,
    pub replica: Arc<ReplicaConfig>,
    /// The peers' names and URLs (for requests that belong elsewhere).
    pub peers: Arc<replica::Peers>,
    /// Turns true when the server begins to shut down.
    pub shutdown: watch::Receiver<bool>,
}

impl AppState {
    /// State for a server with these settings; `shutdown` is the sender
    /// that starts its shutdown.
    pub fn new(config: &ServerConfig) -> (Self, watch::Sender<bool>) {
        let (tx, rx) = watch::channel(false);
        let state = Self {
            registry: Arc::new(Registry::new(
                config.limits.clone(),
                &config.data_dir,
                &config.replica.id_prefix(),
            )),
            studies: Arc::new(StudyRegistry::new(
                &config.limits,
                &config.data_dir,
                &config.replica.id_prefix(),
            )),
            allowed_origins: Arc::new(config.allowed_origins.clone()),
            guard: Arc::new(guard::Guard::new(
                config.addr,
                &config.allowed_origins,
                &config.allowed_hosts,
                config.replica.advertise_url.as_deref(),
            )),
            replica: Arc::new(config.replica.clone()),
            peers: Arc::new(replica::Peers::default()),
            shutdown: rx,
        };
        (state, tx)
    }
}

/// The whole service as a router (tests call this directly).
pub fn app(state: AppState) -> Router {
    let limit = state.registry.limits.max_body_bytes;
    routes::router()
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            replica::route_to_owner,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            guard::guard,
        ))
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::Extension(json::BodyLimit(limit)))
        .with_state(state)
}

/// Now and then, stop sessions that nobody has watched or asked about for
/// the idle timeout (realtime ones, and batch ones that have ended).
async fn reap_idle(state: AppState) {
    let mut tick = tokio::time::interval(Duration::from_secs(5));
    loop {
        tick.tick().await;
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

/// Serve until SIGINT or SIGTERM, then shut down in order: stop accepting,
/// tell WebSocket clients (close 1001), stop the workers (recordings end
/// whole, marked interrupted) and cancel running studies, return.
pub async fn serve(config: ServerConfig) -> anyhow::Result<()> {
    let listener = tokio::net::TcpListener::bind(config.addr).await?;
    let local = listener.local_addr()?;
    let (state, shutdown_tx) = AppState::new(&config);
    tracing::info!(addr = %local, data_dir = %config.data_dir.display(), "telar serving");
    eprintln!("telar: listening on http://{local}");
    let reaper = tokio::spawn(reap_idle(state.clone()));
    let registry = Arc::clone(&state.registry);
    let studies = Arc::clone(&state.studies);
    let router = app(state);
    let signal = async move {
        shutdown_signal().await;
        tracing::info!("shutting down");
        registry.begin_shutdown();
        studies.begin_shutdown();
        let _ = shutdown_tx.send(true);
        // Let WebSocket tasks send their close frames.
        tokio::time::sleep(Duration::from_millis(100)).await;
        let r = Arc::clone(&registry);
        let _ = tokio::task::spawn_blocking(move || {
            studies.cancel_all();
            r.stop_all();
        })
        .await;
    };
    axum::serve(
        listener,
        router.into_make_service_with_connect_info::<SocketAddr>(),
    )
    .with_graceful_shutdown(signal)
    .await?;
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
