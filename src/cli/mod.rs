//! The `telar` command line: `serve`, `run`, `equilibrium`, `validate`,
//! `study`, `replay`, `token`, `bench`.

mod bench_command;
pub mod bench_workload;
mod cluster_args;
mod data_args;
mod equilibrium_command;
mod export_command;
mod healthcheck_command;
mod load_command;
mod replay_command;
mod run_command;
mod serve_command;
mod study_command;
mod study_slices_command;
mod token_command;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};

/// Mass-spring cloth simulation.
#[derive(Debug, Parser)]
#[command(name = "telar", version, about, long_about = None)]
pub struct Cli {
    /// Log format on stderr: readable text or JSON lines.
    #[arg(
        long,
        global = true,
        env = "TELAR_LOG_FORMAT",
        value_enum,
        default_value = "text"
    )]
    pub log_format: LogFormat,
    #[command(subcommand)]
    pub command: Command,
}

/// Log formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

/// Start tracing on stderr; the level comes from `RUST_LOG` (default: info
/// for the server, warn otherwise).
pub fn init_tracing(format: LogFormat, default_level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_level));
    use std::io::IsTerminal;
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(std::io::stderr);
    match format {
        LogFormat::Text => builder.init(),
        LogFormat::Json => builder.json().init(),
    }
}

// Parsed once at start; the size of `serve`'s settings costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Serve the REST API and the WebSocket stream of live sessions.
    Serve(serve_command::ServeArgs),
    /// Load benchmark: realtime sessions with WebSocket clients, measured
    /// from the clients.
    Load(load_command::LoadArgs),
    /// Exit 0 if the server at --addr answers /healthz (for containers).
    Healthcheck {
        /// The server's address.
        #[arg(long, env = "TELAR_ADDR", default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
    },
    /// Run a spec to its end: trajectory.xyz, series.csv, summary.json.
    Run {
        /// The cloth spec (JSON).
        spec: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Mesh caches to write beside the trajectory, comma-separated:
        /// usda (cloth.usda), glb (cloth.glb), obj (rest.obj, last.obj).
        #[arg(long, value_delimiter = ',')]
        format: Vec<String>,
    },
    /// The rest shape of a spec, found by minimising its energy (no
    /// stepping): equilibrium.xyz and equilibrium.json.
    Equilibrium {
        /// The cloth spec (JSON).
        spec: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Largest net force left on a free particle, N (default 1e-9 of one
        /// particle's weight).
        #[arg(long)]
        tolerance: Option<f64>,
        /// Most Newton iterations.
        #[arg(long, default_value_t = crate::cloth::equilibrium::DEFAULT_MAX_ITERATIONS)]
        max_iterations: u32,
    },
    /// Run one of the report's studies, or a sweep from a study spec: a
    /// folder of CSV series, summaries, SVG/PNG plots and report.md.
    Study(study_command::StudyArgs),
    /// Run a session of a data directory again from its log, checking
    /// every frame's state hash against the original's.
    Replay(replay_command::ReplayArgs),
    /// The API tokens of `telar serve --auth tokens`: create, list, revoke.
    Token(token_command::TokenArgs),
    /// Mesh caches (USD, glTF, OBJ) of a finished run's folder.
    Export(export_command::ExportArgs),
    /// Check a spec and print what it describes, or what is wrong with it.
    Validate {
        /// The cloth spec (JSON).
        spec: PathBuf,
    },
    /// Particle-steps per second on the standard workload, beside the
    /// reference C program.
    Bench {
        /// Grid sizes N (N x N particles).
        #[arg(long, value_delimiter = ',', default_value = "16,64,256")]
        sizes: Vec<u32>,
        /// Thread counts.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Integrators.
        #[arg(long, value_delimiter = ',', default_value = "beeman,symplectic_euler")]
        methods: Vec<String>,
        /// Particle-steps per measurement (sets the step count per size).
        #[arg(long, default_value_t = 1e8)]
        work: f64,
        /// Folder with the reference's build.sh (default: shared/bench/ceiling
        /// beside or inside the working directory, or $TELAR_CEILING_DIR).
        #[arg(long)]
        ceiling: Option<PathBuf>,
        /// Skip the reference program.
        #[arg(long)]
        no_ceiling: bool,
    },
}

/// Dispatch a parsed command line.
pub fn main(cli: Cli) -> ExitCode {
    let level = if matches!(cli.command, Command::Serve(_)) {
        "info"
    } else {
        "warn"
    };
    init_tracing(cli.log_format, level);
    match cli.command {
        Command::Serve(args) => serve_command::serve(args),
        Command::Load(args) => load_command::load(args),
        Command::Healthcheck { addr } => healthcheck_command::healthcheck(addr),
        Command::Run {
            spec,
            out,
            threads,
            quiet,
            format,
        } => run_command::run(&spec, out, threads, quiet, &format),
        Command::Equilibrium {
            spec,
            out,
            tolerance,
            max_iterations,
        } => equilibrium_command::equilibrium(&spec, out, tolerance, max_iterations),
        Command::Validate { spec } => run_command::validate(&spec),
        Command::Export(a) => export_command::run(&a),
        Command::Study(args) => study_command::study(args),
        Command::Replay(args) => replay_command::replay(args),
        Command::Token(args) => token_command::token(args),
        Command::Bench {
            sizes,
            threads,
            methods,
            work,
            ceiling,
            no_ceiling,
        } => bench_command::bench(&sizes, &threads, &methods, work, ceiling, no_ceiling),
    }
}

/// Default worker threads: the machine's cores.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run an async command on a fresh multi-threaded runtime; errors become a
/// message and exit code 1.
pub(crate) fn block_on(job: impl Future<Output = anyhow::Result<()>>) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(job);
    // Blocking tasks still running (each has been told to stop) do not hold
    // the exit up.
    runtime.shutdown_timeout(Duration::from_millis(500));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
