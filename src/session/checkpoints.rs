//! A session's checkpoints, in its folder:
//!
//! - `checkpoints/NNNNNN.ckpt`: written by the worker every
//!   [`CheckpointPolicy::every_steps`] steps or [`CheckpointPolicy::every`]
//!   of wall time (whichever comes first, just after a frame), and when the
//!   session is stopped (a `DELETE`, or the server's graceful shutdown);
//!   the newest [`CheckpointPolicy::kept`] are kept;
//! - `start.ckpt`: the state a session started from when that was not its
//!   spec's initial state (a fork, a restore, a replay of either), so that
//!   its own log replays from it.
//!
//! Each file is written whole (temporary name, then rename) in the format
//! of `io::checkpoint_file` (versioned, checksummed); a damaged one is
//! skipped for the one before it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::cloth::{ClothSpec, Simulation};
use crate::io::atomic::write_atomic;
use crate::io::checkpoint_file::{self, CheckpointHeader};

pub const DIR: &str = "checkpoints";
pub const START: &str = "start.ckpt";
const SUFFIX: &str = ".ckpt";

/// When a session writes checkpoints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckpointPolicy {
    /// Steps between checkpoints (0: not by steps).
    pub every_steps: u64,
    /// Wall time between checkpoints (zero: not by time).
    pub every: Duration,
    /// Checkpoints kept per session, newest first (at least 1).
    pub kept: usize,
}

impl Default for CheckpointPolicy {
    fn default() -> Self {
        Self {
            every_steps: 0,
            every: Duration::from_secs(30),
            kept: 4,
        }
    }
}

/// A hash of the spec (its JSON), written in each checkpoint so that one
/// is never restored into a simulation of another spec.
pub fn spec_hash(spec: &ClothSpec) -> String {
    let json = serde_json::to_vec(spec).unwrap_or_default();
    let h = json.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{h:016x}")
}

fn header(
    sim: &Simulation,
    frames: u64,
    controls: u64,
    at_frame: bool,
    spec: &str,
) -> CheckpointHeader {
    CheckpointHeader {
        step: sim.step_index(),
        time: sim.time(),
        frames,
        controls,
        at_frame,
        spec_hash: spec.to_string(),
        written: crate::io::timestamp::now(),
    }
}

/// Writes a session's periodic and final checkpoints.
#[derive(Debug)]
pub struct Checkpointer {
    dir: PathBuf,
    policy: CheckpointPolicy,
    spec_hash: String,
    /// The number of the next file.
    next: u64,
    last_step: u64,
    last_at: Instant,
}

impl Checkpointer {
    pub fn new(folder: &Path, policy: CheckpointPolicy, spec: &ClothSpec, step: u64) -> Self {
        Self {
            dir: folder.join(DIR),
            policy,
            spec_hash: spec_hash(spec),
            next: 1,
            last_step: step,
            last_at: Instant::now(),
        }
    }

    /// Whether a checkpoint is due at `step` (by the policy's steps or time).
    pub fn due(&self, step: u64) -> bool {
        let p = &self.policy;
        (p.every_steps > 0 && step.abs_diff(self.last_step) >= p.every_steps)
            || (!p.every.is_zero() && self.last_at.elapsed() >= p.every)
    }

    /// Write one: `frames` published and `controls` applied by now,
    /// `at_frame` if just after a frame. Older ones past the policy's count
    /// are removed. Returns the file and its size.
    pub fn write(
        &mut self,
        sim: &Simulation,
        frames: u64,
        controls: u64,
        at_frame: bool,
    ) -> std::io::Result<(PathBuf, usize)> {
        std::fs::create_dir_all(&self.dir)?;
        let h = header(sim, frames, controls, at_frame, &self.spec_hash);
        let bytes = checkpoint_file::encode(&h, &sim.snapshot());
        let path = self.dir.join(format!("{:06}{SUFFIX}", self.next));
        write_atomic(&path, &bytes)?;
        self.next += 1;
        self.last_step = sim.step_index();
        self.last_at = Instant::now();
        let all = numbered(&self.dir);
        for (_, old) in all.iter().rev().skip(self.policy.kept.max(1)) {
            if let Err(e) = std::fs::remove_file(old) {
                tracing::warn!(path = %old.display(), "cannot remove an old checkpoint: {e}");
            }
        }
        Ok((path, bytes.len()))
    }
}

/// Write `start.ckpt` in `folder`: the state a session starts from.
pub fn write_start(folder: &Path, sim: &Simulation, spec: &ClothSpec) -> std::io::Result<()> {
    let h = header(sim, 0, 0, false, &spec_hash(spec));
    write_atomic(
        &folder.join(START),
        &checkpoint_file::encode(&h, &sim.snapshot()),
    )
}

/// The numbered checkpoint files of `dir`, oldest first.
fn numbered(dir: &Path) -> Vec<(u64, PathBuf)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut all: Vec<(u64, PathBuf)> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let n = name.strip_suffix(SUFFIX)?.parse::<u64>().ok()?;
            Some((n, e.path()))
        })
        .collect();
    all.sort();
    all
}

/// A checkpoint found in a session's folder.
#[derive(Debug, Clone)]
pub struct Found {
    pub path: PathBuf,
    pub header: CheckpointHeader,
}

/// Session `folder`'s periodic and final checkpoints whose header reads,
/// oldest first.
pub fn list(folder: &Path) -> Vec<Found> {
    numbered(&folder.join(DIR))
        .into_iter()
        .filter_map(|(_, path)| match checkpoint_file::read_header(&path) {
            Ok(header) => Some(Found { path, header }),
            Err(e) => {
                tracing::warn!(path = %path.display(), "skipping a checkpoint: {e}");
                None
            }
        })
        .collect()
}

/// The newest of session `folder`'s checkpoints whose header `usable`
/// takes and that loads for `spec` (a damaged one gives way to the one
/// before, with a warning), and what was wrong with those passed over.
pub fn newest(
    folder: &Path,
    spec: &ClothSpec,
    usable: impl Fn(&CheckpointHeader) -> bool,
) -> (Option<(CheckpointHeader, Vec<u8>)>, Vec<String>) {
    let mut errors = Vec::new();
    let found = list(folder)
        .into_iter()
        .rev()
        .filter(|c| usable(&c.header))
        .find_map(|c| match load(&c.path, spec) {
            Ok(loaded) => Some(loaded),
            Err(e) => {
                tracing::warn!("passing over a checkpoint: {e}");
                errors.push(e);
                None
            }
        });
    (found, errors)
}

/// Session `folder`'s `start.ckpt`, if it has one.
pub fn start_of(folder: &Path) -> Option<PathBuf> {
    let path = folder.join(START);
    path.exists().then_some(path)
}

/// Read and check the checkpoint at `path` for `spec`: its header and its
/// snapshot, or what is wrong with it.
pub fn load(path: &Path, spec: &ClothSpec) -> Result<(CheckpointHeader, Vec<u8>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (header, body) =
        checkpoint_file::decode(&bytes).map_err(|e| format!("{} {e}", path.display()))?;
    if header.spec_hash != spec_hash(spec) {
        return Err(format!("{} is of another spec", path.display()));
    }
    Ok((header, body.to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::Params;

    #[test]
    fn checkpoints_are_numbered_pruned_and_checked() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut spec = ClothSpec::example();
        (spec.grid.nx, spec.grid.ny) = (6, 5);
        let mut sim = Simulation::new(Params::from_spec(&spec).expect("valid"), 1);
        let policy = CheckpointPolicy {
            every_steps: 10,
            every: Duration::ZERO,
            kept: 2,
        };
        let mut c = Checkpointer::new(dir.path(), policy, &spec, 0);
        assert!(!c.due(5));
        assert!(c.due(10));
        for k in 0..3 {
            sim.advance(10).expect("steps");
            c.write(&sim, k + 1, k, true).expect("write");
        }
        let found = list(dir.path());
        let steps: Vec<u64> = found.iter().map(|f| f.header.step).collect();
        assert_eq!(steps, vec![20, 30], "the newest two kept");
        let (h, body) = load(&found[1].path, &spec).expect("load");
        assert_eq!((h.frames, h.controls), (3, 2));
        let back = Simulation::restore(Params::from_spec(&spec).expect("valid"), 1, &body)
            .expect("restore");
        assert_eq!(back.state().hash(), sim.state().hash());

        let mut other = spec.clone();
        other.damping += 1.0;
        assert!(
            load(&found[1].path, &other)
                .expect_err("other spec")
                .contains("another spec")
        );
        let mut bytes = std::fs::read(&found[1].path).expect("read");
        let n = bytes.len();
        bytes[n / 2] ^= 0x10;
        std::fs::write(&found[1].path, &bytes).expect("write");
        assert!(
            load(&found[1].path, &spec)
                .expect_err("damaged")
                .contains("checksum")
        );
    }
}
