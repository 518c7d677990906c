//! `telar replay ID`: run a session of a data directory again from its
//! log, without a server: its spec, its controls at their steps and
//! frames, every frame's state hash compared with the original's; then
//! say how many frames agreed and how fast it went beside the original.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;

use crate::session::{Limits, Mode, Registry, ReplayRequest, run_log};
use crate::store::Store;

/// Settings of `telar replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The session to replay (its folder is DATA_DIR/sessions/ID).
    pub id: String,
    #[command(flatten)]
    pub data: super::data_args::DataArgs,
    /// Worker threads (the bits do not depend on them). Default: the
    /// original's.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Pace a realtime original's frames to the wall clock, as it ran.
    #[arg(long)]
    pub realtime: bool,
}

pub fn replay(a: ReplayArgs) -> ExitCode {
    match run(&a) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("telar replay: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Replay; whether every frame agreed.
fn run(a: &ReplayArgs) -> anyhow::Result<bool> {
    let store = Arc::new(Store::open(&a.data.database()?, &a.data.data_dir)?);
    let original = run_log::read(&a.data.data_dir.join("sessions").join(&a.id))
        .map_err(|e| anyhow::anyhow!("session {}: {e}", a.id))?;
    let registry = Registry::new(
        Limits {
            max_particles_per_session: usize::MAX,
            max_total_particles: usize::MAX,
            ..Limits::default()
        },
        &a.data.data_dir,
        None,
        store,
    );
    let start = Instant::now();
    // Local: the data directory's owner may replay any session in it.
    let session = registry.replay(
        ReplayRequest {
            replay: a.id.clone(),
            mode: Some(if a.realtime {
                Mode::Realtime
            } else {
                Mode::Batch
            }),
            threads: a.threads,
        },
        &crate::store::Principal::anyone(),
    )?;
    let live = loop {
        let live = session.live();
        if live.status.is_final() {
            break live;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    session.stop_and_join();
    let wall = start.elapsed().as_secs_f64();
    let check = live.replay.unwrap_or_default();
    let steps = original.frames.last().map_or(0, |f| f.step);
    let simulated = steps as f64 * original.request.spec.integrator.dt;
    println!(
        "replayed {} as {}: {} of {} frames checked, {} differ{}",
        a.id,
        session.id,
        check.checked,
        check.expected,
        check.mismatched,
        check
            .first_mismatch
            .map(|s| format!(" (the first at step {s})"))
            .unwrap_or_default()
    );
    let mut pace = format!("{steps} steps ({simulated:.3} s simulated) in {wall:.3} s");
    if original.request.mode == Mode::Realtime {
        let paced = simulated / original.request.speed;
        pace += &format!(
            "; the original, paced at speed {}, took at least {paced:.3} s: {:.1} times as fast",
            original.request.speed,
            paced / wall.max(1e-9)
        );
    }
    println!("{pace}");
    Ok(
        check.mismatched == 0
            && check.checked == check.expected
            && live.status.name() == "finished",
    )
}
