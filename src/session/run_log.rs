//! A session's log, written in its folder as it runs, enough to replay it
//! to the bit or fork it at any step:
//!
//! - `session.json`: what was asked (spec, mode, speed, fps, threads), the
//!   session it replays, forks or restores, if any, and the step it started
//!   at when that was not the spec's initial state (`start.ckpt`, see
//!   `checkpoints`);
//! - `controls.jsonl`: each control applied, one JSON line each, with the
//!   step before which it took effect and the frames published by then;
//! - `hashes.csv`: `step,time,state_hash` of every published frame (the
//!   hash of positions and velocities, bit for bit, in hex).
//!
//! Lines are appended whole and flushed as they happen, so a process that
//! is killed leaves at worst one incomplete last line, which reading
//! ignores.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{Control, Mode};
use crate::cloth::ClothSpec;
use crate::io::atomic::write_atomic;

pub const REQUEST: &str = "session.json";
pub const CONTROLS: &str = "controls.jsonl";
pub const HASHES: &str = "hashes.csv";

/// `session.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoggedRequest {
    pub spec: ClothSpec,
    pub mode: Mode,
    pub speed: f64,
    pub fps: f64,
    pub threads: usize,
    /// Realtime frames unpaced (a replay run as fast as it goes).
    #[serde(default)]
    pub unpaced: bool,
    /// The session this one replays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_of: Option<String>,
    /// The session this one was forked from, and at which step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fork_of: Option<(String, u64)>,
    /// A fork's starting point: the step of the original's checkpoint (or
    /// start) that it caught up from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fork_from_step: Option<u64>,
    /// The session whose checkpoint this one was restored from, and its step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restore_of: Option<(String, u64)>,
    /// The step this session started at from its `start.ckpt` (none: from
    /// its spec's initial state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_step: Option<u64>,
}

/// One line of `controls.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoggedControl {
    /// Steps taken when it was applied.
    pub step: u64,
    /// Frames published when it was applied.
    pub frame: u64,
    pub control: Control,
}

/// One line of `hashes.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoggedFrame {
    pub step: u64,
    pub hash: u64,
}

/// A session's log as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    pub request: LoggedRequest,
    pub controls: Vec<LoggedControl>,
    pub frames: Vec<LoggedFrame>,
}

/// Appends to a session's log.
#[derive(Debug)]
pub struct LogWriter {
    controls: File,
    hashes: File,
}

fn append(path: &Path) -> io::Result<File> {
    OpenOptions::new().create(true).append(true).open(path)
}

impl LogWriter {
    /// Create `dir` and the log's files (`session.json` written whole).
    pub fn create(dir: &Path, request: &LoggedRequest) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let json = serde_json::to_vec_pretty(request).map_err(io::Error::other)?;
        write_atomic(&dir.join(REQUEST), &json)?;
        let controls = append(&dir.join(CONTROLS))?;
        let mut hashes = append(&dir.join(HASHES))?;
        if hashes.metadata()?.len() == 0 {
            hashes.write_all(b"step,time,state_hash\n")?;
        }
        Ok(Self { controls, hashes })
    }

    /// A control applied after `step` steps and `frame` frames.
    pub fn control(&mut self, entry: &LoggedControl) -> io::Result<()> {
        let mut line = serde_json::to_vec(entry).map_err(io::Error::other)?;
        line.push(b'\n');
        // One write of the whole line: a kill leaves it whole or absent
        // (or, at worst, cut at the end of the file, which reading skips).
        self.controls.write_all(&line)
    }

    /// A frame published at `step`.
    pub fn frame(&mut self, step: u64, time: f64, hash: u64) -> io::Result<()> {
        let line = format!("{step},{time},{hash:016x}\n");
        self.hashes.write_all(line.as_bytes())
    }
}

/// The lines of `text` that ended with a newline.
fn whole_lines(text: &str) -> impl Iterator<Item = &str> {
    let end = text.rfind('\n').map_or(0, |k| k + 1);
    text[..end].lines()
}

/// Read the log in `dir`, or say what is wrong with it.
pub fn read(dir: &Path) -> Result<Log, String> {
    let at = |name: &str| dir.join(name).display().to_string();
    let text =
        std::fs::read_to_string(dir.join(REQUEST)).map_err(|e| format!("{}: {e}", at(REQUEST)))?;
    let request: LoggedRequest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", at(REQUEST)))?;
    let text = std::fs::read_to_string(dir.join(CONTROLS))
        .map_err(|e| format!("{}: {e}", at(CONTROLS)))?;
    let controls = whole_lines(&text)
        .enumerate()
        .map(|(k, line)| {
            serde_json::from_str(line).map_err(|e| format!("{} line {}: {e}", at(CONTROLS), k + 1))
        })
        .collect::<Result<Vec<LoggedControl>, String>>()?;
    let text =
        std::fs::read_to_string(dir.join(HASHES)).map_err(|e| format!("{}: {e}", at(HASHES)))?;
    let frames = whole_lines(&text)
        .enumerate()
        .skip(1)
        .map(|(k, line)| {
            let bad = || {
                format!(
                    "{} line {}: not step,time,hash: {line:?}",
                    at(HASHES),
                    k + 1
                )
            };
            let mut f = line.split(',');
            let (Some(step), Some(_time), Some(hash), None) =
                (f.next(), f.next(), f.next(), f.next())
            else {
                return Err(bad());
            };
            Ok(LoggedFrame {
                step: step.parse().map_err(|_| bad())?,
                hash: u64::from_str_radix(hash, 16).map_err(|_| bad())?,
            })
        })
        .collect::<Result<Vec<LoggedFrame>, String>>()?;
    Ok(Log {
        request,
        controls,
        frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::WindChange;

    #[test]
    fn a_log_reads_back_and_a_torn_last_line_is_skipped() {
        let dir = tempfile::tempdir().expect("tempdir");
        let request = LoggedRequest {
            spec: ClothSpec::example(),
            mode: Mode::Realtime,
            speed: 1.0,
            fps: 30.0,
            threads: 1,
            unpaced: false,
            replay_of: None,
            fork_of: None,
            fork_from_step: None,
            restore_of: None,
            start_step: None,
        };
        let mut w = LogWriter::create(dir.path(), &request).expect("create");
        w.frame(0, 0.0, 0xdead_beef).expect("frame");
        let wind = LoggedControl {
            step: 7,
            frame: 1,
            control: Control::Wind(WindChange {
                velocity: Some([1.0, 0.0, 0.0]),
                viscosity: None,
                gusts: None,
            }),
        };
        w.control(&wind).expect("control");
        w.frame(33, 0.033, u64::MAX).expect("frame");
        drop(w);
        // A kill in the middle of a line.
        let mut f = append(&dir.path().join(CONTROLS)).expect("open");
        f.write_all(br#"{"step": 9, "frame": 2, "con"#)
            .expect("write");
        let log = read(dir.path()).expect("read");
        assert_eq!(log.request, request);
        assert_eq!(log.controls, vec![wind]);
        assert_eq!(
            log.frames,
            vec![
                LoggedFrame {
                    step: 0,
                    hash: 0xdead_beef
                },
                LoggedFrame {
                    step: 33,
                    hash: u64::MAX
                }
            ]
        );
    }
}
