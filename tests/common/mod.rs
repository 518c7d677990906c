//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod postgres;
pub mod raw;
pub mod study_files;
pub mod ws_raw;

/// Held by every test that measures wall-clock pace or CPU time, or that
/// keeps cores busy while another measures (one at a time per binary).
pub static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

use telar::cloth::spec::{ClothSpec, GustSpec, Method, Orientation, PinPreset};
use telar::cloth::{Params, Simulation};

/// A spec with no gravity, damping or wind: a blank to fill in.
pub fn blank(nx: u32, ny: u32, orientation: Orientation) -> ClothSpec {
    let mut s = ClothSpec::example();
    s.grid.nx = nx;
    s.grid.ny = ny;
    s.grid.orientation = orientation;
    s.gravity = [0.0, 0.0, 0.0];
    s.damping = 0.0;
    s.pins.preset = PinPreset::None;
    s.run.duration = 1.0;
    s.run.record_interval = 0.01;
    s
}

pub fn with_method(mut s: ClothSpec, method: Method, dt: f64) -> ClothSpec {
    s.integrator.method = method;
    s.integrator.dt = dt;
    s.run.record_interval = s.run.record_interval.max(dt);
    s
}

/// 80 x 60 (4800 particles: the passes split on two threads), viscous
/// gusty wind, spring dampers (or none), drag, two pinned corners.
pub fn gusty(method: Method, damper: f64) -> ClothSpec {
    let mut s = blank(80, 60, Orientation::Vertical);
    s.springs.topology = 12;
    s.springs.stiffness = 5000.0;
    s.springs.damper = damper;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 0.2;
    s.pins.preset = PinPreset::TopCorners;
    s.wind.viscosity = 0.5;
    s.wind.velocity = [0.0, 0.0, 2.0];
    s.wind.gusts = Some(GustSpec {
        every_steps: 5,
        step: [0.1, 0.1, 0.1],
        max: [3.0, 1.0, 3.0],
    });
    s.run.duration = 0.004;
    s.run.record_interval = 0.001;
    with_method(s, method, 1e-4)
}

/// Tearing under the strain limit and an aerodynamic wind, the right edge
/// dragged away.
pub fn torn(method: &str) -> ClothSpec {
    serde_json::from_value(serde_json::json!({
        "version": 1,
        "grid": { "nx": 80, "ny": 60, "spacing": 0.02, "orientation": "vertical" },
        "particle_mass": 0.01,
        "springs": { "topology": 12, "stiffness": 200 },
        "gravity": [0, -9.8, 0],
        "damping": 0.01,
        "wind": { "model": "aerodynamic", "velocity": [6, 0, 1], "air_density": 1.2,
                  "drag_coefficient": 1.0, "lift_coefficient": 1.0 },
        "strain_limit": { "structural": 0.1, "shear": 0.1, "bend": 0.1, "iterations": 5 },
        "tearing": { "strain": 0.3 },
        "pins": { "preset": "left_edge" },
        "integrator": { "method": method, "dt": 5e-4 }
    }))
    .expect("spec")
}

/// Falling onto a sphere and a floor with friction, self-collision on.
pub fn draped() -> ClothSpec {
    serde_json::from_value(serde_json::json!({
        "version": 1,
        "grid": { "nx": 80, "ny": 60, "spacing": 0.02, "orientation": "horizontal" },
        "particle_mass": 0.01,
        "springs": { "topology": 8, "stiffness": 500 },
        "gravity": [0, -9.8, 0],
        "damping": 0.01,
        "obstacles": [
            { "shape": "sphere", "center": [0.8, -0.3, 0.6], "radius": 0.25, "thickness": 0.01, "friction": 0.4 },
            { "shape": "plane", "point": [0, -0.05, 0], "normal": [0, 1, 0], "thickness": 0.01, "friction": 0.6 }
        ],
        "self_collision": { "thickness": 0.015, "stiffness": 500 },
        "pins": { "preset": "none" },
        "integrator": { "method": "beeman", "dt": 5e-4 }
    }))
    .expect("spec")
}

/// The report's set-ups (docs/model.md section 7) at stiffness `k` on an
/// `n x n` grid: two corners pinned with c = 0.99 (study 1), the top edge
/// pinned with c = 0.5 and c = 1 (studies 2 and 3), three particles of the
/// top edge pinned with c = 0.5 (study 4).
pub fn setups(n: u32, k: f64) -> Vec<(&'static str, ClothSpec)> {
    let base = |pins: PinPreset, c: f64| {
        let mut s = blank(n, n, Orientation::Vertical);
        s.springs.stiffness = k;
        s.gravity = [0.0, -9.8, 0.0];
        s.damping = c;
        s.pins.preset = pins;
        s
    };
    let mut three = base(PinPreset::None, 0.5);
    three.pins.points = vec![[0, 0], [n / 2, 0], [n - 1, 0]];
    vec![
        ("two corners, c = 0.99", base(PinPreset::TopCorners, 0.99)),
        ("top edge, c = 0.5", base(PinPreset::TopEdge, 0.5)),
        ("top edge, c = 1", base(PinPreset::TopEdge, 1.0)),
        ("three pins, c = 0.5", three),
    ]
}

/// A 6 x 6 cloth hanging from two corners, K = 10 000, with drag c = 10
/// so that it settles within 2 s.
pub fn small_hanging() -> ClothSpec {
    let mut s = blank(6, 6, Orientation::Vertical);
    s.springs.stiffness = 10_000.0;
    s.gravity = [0.0, -9.8, 0.0];
    s.damping = 10.0;
    s.pins.preset = PinPreset::TopCorners;
    s
}

pub fn sim(spec: &ClothSpec, threads: usize) -> Simulation {
    let params = Params::from_spec(spec).unwrap_or_else(|e| panic!("test spec is invalid: {e}"));
    Simulation::new(params, threads)
}

/// A particle (m = 1) on a spring of stiffness `k` to a pinned one,
/// moving along the spring, displaced by `u0`, with drag `c`, stepped by
/// `method` at `h` with a tight CG tolerance; the simulation and the
/// particle's rest position.
pub fn oscillator(
    method: Method,
    k: f64,
    c: f64,
    h: f64,
    u0: f64,
) -> (Simulation, nalgebra::Vector3<f64>) {
    let mut s = blank(1, 2, Orientation::Vertical);
    s.springs.topology = 4;
    s.springs.stiffness = k;
    s.damping = c;
    s.pins.preset = PinPreset::TopEdge;
    let mut spec = with_method(s, method, h);
    spec.integrator.cg_tolerance = 1e-12;
    let mut sim = sim(&spec, 1);
    let rest = sim.state().x.get(1);
    sim.state_mut()
        .x
        .set(1, rest - nalgebra::Vector3::new(0.0, u0, 0.0));
    (sim, rest)
}

/// One free particle's fall with drag `c` under gravity `g` (a 1 x 2 grid
/// whose spring stays at rest) for 1 s at `dt`: each step's velocity must
/// be `next(n, v_n-1, v_n)` to 1e-12; returns the error at 1 s against
/// `v(t) = (m g / c)(1 - e^(-c t / m))`, m = 1.
pub fn falling_with_drag(
    method: Method,
    dt: f64,
    c: f64,
    g: f64,
    next: impl Fn(u64, f64, f64) -> f64,
) -> f64 {
    let mut s = blank(2, 1, Orientation::Horizontal);
    s.gravity = [0.0, -g, 0.0];
    s.damping = c;
    let mut sim = sim(&with_method(s, method, dt), 1);
    let (mut v_prev, mut v) = (0.0, 0.0);
    for n in 0..(1.0 / dt).round() as u64 {
        sim.advance(1).expect("stable");
        (v_prev, v) = (v, next(n, v_prev, v));
        let vy = sim.state().v.get(0).y;
        assert!(
            (vy - v).abs() < 1e-12,
            "step {n}: {vy} vs the recurrence {v}"
        );
    }
    let exact = -(g / c) * (1.0 - (-c * 1.0f64).exp());
    (sim.state().v.get(0).y - exact).abs()
}

/// Deterministic pseudo-random numbers in [-1, 1) (a 64-bit LCG).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Start the built `telar serve` on a free loopback port with `data` as its
/// data folder; the child and the address it says it listens on.
pub fn spawn_server(data: &std::path::Path) -> (std::process::Child, String) {
    spawn_server_with(data, &[])
}

/// [`spawn_server`] with more `telar serve` arguments (limits, timeouts).
pub fn spawn_server_with(data: &std::path::Path, args: &[&str]) -> (std::process::Child, String) {
    spawn_server_at("127.0.0.1:0", data, args)
}

/// `telar serve --addr ADDR` (port 0 for a free one) with more arguments;
/// the child and its base URL as it prints it (`http://127.0.0.1:PORT`).
pub fn spawn_server_at(
    addr: &str,
    data: &std::path::Path,
    args: &[&str],
) -> (std::process::Child, String) {
    let (child, base, _) = spawn_server_logged(addr, data, args, &[]);
    (child, base)
}

/// What a server wrote to stderr so far, line by line.
pub type ServerLog = std::sync::Arc<std::sync::Mutex<Vec<String>>>;

/// [`spawn_server_at`] with environment variables `envs`, keeping every
/// line the server writes to stderr.
pub fn spawn_server_logged(
    addr: &str,
    data: &std::path::Path,
    args: &[&str],
    envs: &[(&str, &str)],
) -> (std::process::Child, String, ServerLog) {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_telar"))
        .args(["serve", "--addr", addr, "--data-dir"])
        .arg(data)
        .args(args)
        .envs(envs.iter().copied())
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("start the server");
    let stderr = child.stderr.take().expect("stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    let log = ServerLog::default();
    let lines = std::sync::Arc::clone(&log);
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(addr) = line.strip_prefix("telar: listening on ") {
                let _ = tx.send(addr.to_string());
            }
            if let Ok(mut l) = lines.lock() {
                l.push(line);
            }
        }
    });
    let addr = rx
        .recv_timeout(std::time::Duration::from_secs(20))
        .expect("the server says where it listens");
    (child, addr, log)
}

/// A server on a free loopback port in this process, with its data folder
/// and the sender that shuts it down (dropping it does too).
pub struct InProcess {
    pub addr: std::net::SocketAddr,
    pub data: tempfile::TempDir,
    pub shutdown: tokio::sync::watch::Sender<bool>,
}

/// Start the app with `limits` on 127.0.0.1:0 (inside a tokio runtime).
pub async fn serve_in_process(limits: telar::session::Limits) -> InProcess {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    serve_on(listener, limits, Default::default())
}

/// An in-process server with these study limits (the rest default).
pub async fn serve_studies_in_process(
    study_limits: telar::session::study_jobs::StudyLimits,
) -> InProcess {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    serve_config(
        listener,
        Default::default(),
        study_limits,
        Default::default(),
    )
}

/// Serve the app on a bound `listener`, as the replica `replica` says.
pub fn serve_on(
    listener: tokio::net::TcpListener,
    limits: telar::session::Limits,
    replica: telar::server::ReplicaConfig,
) -> InProcess {
    serve_config(listener, limits, Default::default(), replica)
}

fn serve_config(
    listener: tokio::net::TcpListener,
    limits: telar::session::Limits,
    study_limits: telar::session::study_jobs::StudyLimits,
    replica: telar::server::ReplicaConfig,
) -> InProcess {
    use telar::server::{AppState, ServerConfig, serve_app};
    let data = tempfile::tempdir().expect("tempdir");
    let addr = listener.local_addr().expect("local addr");
    let config = ServerConfig {
        addr,
        data_dir: data.path().to_path_buf(),
        limits,
        study_limits,
        database: Default::default(),
        retention: Default::default(),
        allowed_origins: Vec::new(),
        allowed_hosts: Vec::new(),
        replica,
        auth: Default::default(),
        admin_token: None,
        rate_limit: 0,
        tls: None,
    };
    let (state, shutdown) = AppState::new(&config).expect("open the catalogue");
    tokio::spawn(serve_app(
        listener,
        state,
        std::time::Duration::from_secs(1),
    ));
    InProcess {
        addr,
        data,
        shutdown,
    }
}

/// Send SIGTERM to `child` and assert that it exits with code 0 within
/// `limit`.
pub fn sigterm_exits_zero_within(child: &mut std::process::Child, limit: std::time::Duration) {
    let sent = std::time::Instant::now();
    let status = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let exit = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        assert!(sent.elapsed() < limit, "exited within {limit:?} of SIGTERM");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert_eq!(exit.code(), Some(0), "{exit:?}");
}

/// POST `body` as JSON to `url`: the status and the JSON answer.
pub async fn post_json(
    client: &reqwest::Client,
    url: String,
    body: &serde_json::Value,
) -> (u16, serde_json::Value) {
    let r = client.post(url).json(body).send().await.expect("post");
    let status = r.status().as_u16();
    (status, r.json().await.expect("json"))
}

/// GET `url` and read its JSON answer.
pub async fn get_json(client: &reqwest::Client, url: String) -> serde_json::Value {
    let r = client.get(url).send().await.expect("get");
    r.json().await.expect("json")
}

/// GET `url` until `done` holds for its JSON (within `limit`); that JSON.
pub async fn poll_json(
    client: &reqwest::Client,
    url: &str,
    limit: std::time::Duration,
    done: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let start = std::time::Instant::now();
    loop {
        let v = get_json(client, url.to_string()).await;
        if done(&v) {
            return v;
        }
        assert!(
            start.elapsed() < limit,
            "{url} not as awaited within {limit:?}: {v}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

/// CPU seconds the process `pid` has used (user + system).
pub fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("stat");
    // Fields after the command name, which is in parentheses.
    let rest = &stat[stat.rfind(')').expect("comm") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().expect("utime") + f[12].parse::<f64>().expect("stime");
    ticks / 100.0
}

/// CPU seconds the process uses per wall second over `window`.
pub fn cpu_load(pid: u32, window: std::time::Duration) -> f64 {
    let (c0, t0) = (cpu_seconds(pid), std::time::Instant::now());
    std::thread::sleep(window);
    (cpu_seconds(pid) - c0) / t0.elapsed().as_secs_f64()
}

/// The wire spec of a live session: an `n x n` vertical cloth pinned at
/// its top edge, stiffness 2000, damping 0.5, Beeman at dt 1e-3, 100 s.
pub fn live_spec(n: u32) -> serde_json::Value {
    serde_json::json!({
        "version": 1,
        "grid": { "nx": n, "ny": n, "spacing": 0.1, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 0.5,
        "pins": { "preset": "top_edge" },
        "integrator": { "method": "beeman", "dt": 1e-3 },
        "run": { "duration": 100.0, "record_interval": 0.01 }
    })
}

/// The value of `name` in `GET /metrics`.
pub async fn metric(client: &reqwest::Client, base: &str, name: &str) -> f64 {
    let body = client
        .get(format!("{base}/metrics"))
        .send()
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    body.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' '))
        .unwrap_or_else(|| panic!("{name} in /metrics:\n{body}"))
        .trim()
        .parse()
        .expect("a number")
}

/// Wait (up to 20 s) until the gauge `name` in `/metrics` reads `value`.
pub async fn wait_for_metric(client: &reqwest::Client, base: &str, name: &str, value: u64) {
    let start = std::time::Instant::now();
    loop {
        let now = metric(client, base, name).await;
        if now == value as f64 {
            return;
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "{name} reaches {value}: {now}"
        );
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

/// Kills a spawned server when dropped (a test that fails before the
/// server exits leaves no process behind).
pub struct Guard(pub std::process::Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The body of `POST /api/v1/sessions` for a 5 x 5 realtime session that
/// runs until deleted.
pub fn tiny_session() -> serde_json::Value {
    serde_json::json!({
        "spec": {
            "version": 1,
            "grid": { "nx": 5, "ny": 5, "spacing": 0.1, "orientation": "vertical" },
            "springs": { "topology": 8, "stiffness": 500 },
            "damping": 0.5,
            "pins": { "preset": "top_edge" },
            "integrator": { "method": "beeman", "dt": 1e-3 },
            "run": { "duration": 100.0, "record_interval": 0.01 }
        }
    })
}

/// A 64 x 64 equilibrium solve held to an unreachable tolerance: minutes
/// of work, for tests of limits, cancellation and shutdown.
pub fn long_solve() -> serde_json::Value {
    serde_json::json!({
        "spec": {
            "version": 1,
            "grid": { "nx": 64, "ny": 64, "spacing": 0.05, "orientation": "vertical" },
            "springs": { "topology": 8, "stiffness": 10000 },
            "pins": { "preset": "top_corners" }
        },
        "tolerance": 1e-300,
        "max_iterations": 100000
    })
}
