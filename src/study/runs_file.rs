//! `runs.jsonl` in a study's folder: each finished run as one JSON line
//! (its results, recorded times and series), appended whole as it ends,
//! so that a study interrupted by a crash resumes with the runs it had
//! done and runs only the rest. Reading skips a torn last line and any
//! line that does not parse (that run is done again: runs are
//! deterministic, so the outcome is the same).

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::Path;
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::RunResult;

pub const RUNS: &str = "runs.jsonl";

#[derive(Serialize, Deserialize)]
struct Line {
    #[serde(flatten)]
    result: RunResult,
    times: Vec<f64>,
    series: Vec<Vec<f64>>,
}

/// Appends finished runs to a study's `runs.jsonl`.
#[derive(Debug)]
pub struct RunsFile {
    file: Mutex<File>,
}

impl RunsFile {
    /// Open (or create) `dir/runs.jsonl` for appending.
    pub fn open(dir: &Path) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(dir.join(RUNS))?;
        Ok(Self {
            file: Mutex::new(file),
        })
    }

    /// Append one run, as one write of the whole line.
    pub fn append(&self, run: &RunResult) -> io::Result<()> {
        let mut bytes = encode(run)?;
        bytes.push(b'\n');
        let mut f = self
            .file
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f.write_all(&bytes)
    }
}

/// One run as one line of JSON (no newline): its results, times and
/// series.
pub fn encode(run: &RunResult) -> io::Result<Vec<u8>> {
    let line = Line {
        result: run.clone(),
        times: run.times.clone(),
        series: run.series.clone(),
    };
    serde_json::to_vec(&line).map_err(io::Error::other)
}

/// A run from its line, if the line is whole.
pub fn decode(line: &str) -> Option<RunResult> {
    serde_json::from_str::<Line>(line).ok().map(|l| RunResult {
        times: l.times,
        series: l.series,
        ..l.result
    })
}

/// The runs `dir/runs.jsonl` holds (none if it is absent).
pub fn read(dir: &Path) -> Vec<RunResult> {
    let Ok(text) = std::fs::read_to_string(dir.join(RUNS)) else {
        return Vec::new();
    };
    let whole = text.rfind('\n').map_or(0, |k| k + 1);
    text[..whole].lines().filter_map(decode).collect()
}
