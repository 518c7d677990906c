//! `telar load`: realtime sessions with WebSocket clients on this machine,
//! measured from the clients' side (a benchmark, not a test).

use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use futures_util::StreamExt;
use tokio_tungstenite::tungstenite::Message;

use crate::cloth::spec::{
    ClothSpec, GridSpec, GustSpec, IntegratorSpec, Method, Orientation, PinPreset, PinSpec,
    RunSpec, SpringSpec, WindSpec,
};
use crate::server::{AppState, ServerConfig, serve_app};
use crate::session::study_jobs::StudyLimits;
use crate::session::{CreateRequest, Limits, Mode};

/// Settings of `telar load`.
#[derive(Debug, Args)]
pub struct LoadArgs {
    /// Sessions.
    #[arg(long, default_value_t = 8)]
    pub sessions: usize,
    /// WebSocket clients per session.
    #[arg(long, default_value_t = 4)]
    pub clients: usize,
    /// Grid side N (N x N particles).
    #[arg(long, default_value_t = 64)]
    pub grid: u32,
    /// Frames per second of each session.
    #[arg(long, default_value_t = 60.0)]
    pub fps: f64,
    /// Time step, s.
    #[arg(long, default_value_t = 2e-3)]
    pub dt: f64,
    /// Seconds measured (after 2 s of warm-up).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
}

/// The load workload: an N x N flag in gusty wind, hanging from its top edge.
pub fn workload(n: u32, dt: f64) -> ClothSpec {
    ClothSpec {
        version: 1,
        grid: GridSpec {
            nx: n,
            ny: n,
            spacing: 0.05,
            orientation: Orientation::Vertical,
        },
        particle_mass: 0.05,
        springs: SpringSpec {
            topology: 8,
            stiffness: 300.0,
            structural: None,
            shear: None,
            bend: None,
            damper: 0.0,
        },
        gravity: [0.0, -9.8, 0.0],
        damping: 0.02,
        wind: WindSpec {
            viscosity: 0.05,
            velocity: [0.0, 0.0, 2.0],
            gusts: Some(GustSpec {
                every_steps: 50,
                step: [0.2, 0.1, 0.3],
                max: [2.0, 1.0, 4.0],
            }),
            ..WindSpec::default()
        },
        mesh: None,
        pins: PinSpec {
            preset: PinPreset::TopEdge,
            ..PinSpec::default()
        },
        integrator: IntegratorSpec {
            method: Method::Beeman,
            dt,
            ..IntegratorSpec::default()
        },
        run: RunSpec {
            duration: 10_000.0,
            record_interval: 1.0,
            ..RunSpec::default()
        },
        seed: 1,
        obstacles: Vec::new(),
        self_collision: None,
        strain_limit: None,
        tearing: None,
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let at = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[at]
}

pub fn load(a: LoadArgs) -> ExitCode {
    super::block_on(run(a))
}

async fn run(a: LoadArgs) -> anyhow::Result<()> {
    let data = std::env::temp_dir().join(format!("telar-load-{}", std::process::id()));
    let config = ServerConfig {
        addr: "127.0.0.1:0".parse()?,
        data_dir: data,
        limits: Limits {
            max_sessions: a.sessions.max(1),
            max_clients_per_session: a.clients.max(1),
            max_total_particles: usize::MAX,
            max_particles_per_session: usize::MAX,
            ..Limits::default()
        },
        study_limits: StudyLimits::default(),
        database: Default::default(),
        retention: Default::default(),
        allowed_origins: Vec::new(),
        allowed_hosts: Vec::new(),
        auth: Default::default(),
        admin_token: None,
        rate_limit: 0,
        tls: None,
        replica: Default::default(),
    };
    let (state, _shutdown) = AppState::new(&config)?;
    let registry = Arc::clone(&state.registry);
    let listener = tokio::net::TcpListener::bind(config.addr).await?;
    let addr = listener.local_addr()?;
    tokio::spawn(serve_app(listener, state, Duration::from_secs(1)));
    let spec = workload(a.grid, a.dt);
    let mut ids = Vec::new();
    for _ in 0..a.sessions {
        let s = registry
            .create(
                CreateRequest {
                    spec: spec.clone(),
                    mode: Mode::Realtime,
                    speed: 1.0,
                    fps: a.fps,
                    record: false,
                    threads: Some(1),
                    strict_realtime: false,
                },
                &crate::store::Principal::anyone(),
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        ids.push(s.id.clone());
    }
    println!(
        "load: {} sessions of {n} x {n} at {} frames/s, dt = {} s, {} WebSocket clients each, {} s measured",
        a.sessions,
        a.fps,
        a.dt,
        a.clients,
        a.seconds,
        n = a.grid
    );
    let warmup = Duration::from_secs(2);
    let measure = Duration::from_secs_f64(a.seconds);
    let mut tasks = Vec::new();
    for id in &ids {
        for _ in 0..a.clients {
            let url = format!("ws://{addr}/api/v1/sessions/{id}/stream");
            tasks.push(tokio::spawn(async move {
                let (mut ws, _) = tokio_tungstenite::connect_async(url).await?;
                let start = Instant::now();
                let mut intervals = Vec::new();
                let mut last: Option<Instant> = None;
                let mut bytes = 0usize;
                while start.elapsed() < warmup + measure {
                    let Ok(Some(msg)) =
                        tokio::time::timeout(Duration::from_secs(1), ws.next()).await
                    else {
                        continue;
                    };
                    if let Message::Binary(b) = msg? {
                        let now = Instant::now();
                        if now.duration_since(start) > warmup {
                            if let Some(l) = last {
                                intervals.push(now.duration_since(l).as_secs_f64() * 1e3);
                            }
                            bytes += b.len();
                        }
                        last = Some(now);
                    }
                }
                Ok::<_, anyhow::Error>((intervals, bytes))
            }));
        }
    }
    tokio::time::sleep(warmup + Duration::from_secs_f64(a.seconds * 0.5)).await;
    let factors: Vec<f64> = ids
        .iter()
        .filter_map(|id| registry.get(id).map(|s| s.live().realtime_factor))
        .collect();
    let mut intervals = Vec::new();
    let mut bytes = 0;
    let mut per_client_fps = Vec::new();
    for t in tasks {
        let (iv, b) = t.await??;
        per_client_fps.push(iv.len() as f64 / a.seconds);
        intervals.extend(iv);
        bytes += b;
    }
    let factors_end: Vec<f64> = ids
        .iter()
        .filter_map(|id| registry.get(id).map(|s| s.live().realtime_factor))
        .collect();
    registry.stop_all();
    intervals.sort_by(f64::total_cmp);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    println!(
        "achieved realtime factor: mid-run mean {:.3} (lowest {:.3}), at the end mean {:.3} (lowest {:.3})",
        mean(&factors),
        min(&factors),
        mean(&factors_end),
        min(&factors_end)
    );
    println!(
        "client frame interval: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms over {} intervals",
        percentile(&intervals, 0.5),
        percentile(&intervals, 0.99),
        intervals.last().copied().unwrap_or(f64::NAN),
        intervals.len()
    );
    println!(
        "frames per client per second: mean {:.1} (lowest {:.1}); {:.1} MB/s to all clients",
        mean(&per_client_fps),
        min(&per_client_fps),
        bytes as f64 / a.seconds / 1e6
    );
    let ok = min(&factors_end) >= 0.99 && percentile(&intervals, 0.99) <= 25.0;
    println!(
        "target (realtime factor >= 0.99, p99 interval <= 25 ms): {}",
        if ok { "met" } else { "not met" }
    );
    Ok(())
}
