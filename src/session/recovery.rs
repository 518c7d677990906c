//! What a server finds when it starts after one that was killed (SIGKILL,
//! out of memory, a lost node): the catalogue rows it left `running` are
//! marked `interrupted`, and each such session's folder is cut back to its
//! last whole records, so that every file it lists is whole and readable.
//! Files written whole by renaming (`summary.json`, `session.json`) are
//! either there, whole, or absent.

use std::fs::OpenOptions;
use std::io;
use std::path::Path;

use super::{checkpoints, run_log};
use crate::batch::run::files_in;
use crate::store::{RunEnd, RunKind, Store, StoreError};

/// Files of lines: cut after the last newline.
const LINE_FILES: [&str; 3] = ["series.csv", run_log::CONTROLS, run_log::HASHES];

/// Mark `replica`'s runs left running as interrupted and repair their
/// session folders; the ids.
pub fn recover(store: &Store, data_dir: &Path, replica: &str) -> Result<Vec<String>, StoreError> {
    let ended = crate::io::timestamp::now();
    let ids = store.interrupt_running(replica, &ended)?;
    for id in &ids {
        let Some(run) = store.get(id)? else {
            continue;
        };
        if run.kind != RunKind::Session {
            continue;
        }
        let dir = data_dir.join("sessions").join(id);
        if let Err(e) = repair(&dir) {
            tracing::error!(%id, "cannot repair the folder of an interrupted session: {e}");
        }
        let last = checkpoints::list(&dir).pop();
        let stopped = run.error.clone().unwrap_or_default();
        let why = match last {
            Some(c) => format!(
                "{stopped}; its last checkpoint is at step {} (t = {} s), which \
                 POST /api/v1/sessions/{id}/restore goes on from",
                c.header.step, c.header.time
            ),
            None => format!("{stopped}, before its first checkpoint"),
        };
        store.finish(
            id,
            &RunEnd {
                status: "interrupted".into(),
                ended: ended.clone(),
                observables: None,
                files: files_in(&dir),
                error: Some(why),
            },
        )?;
    }
    Ok(ids)
}

/// Cut each file of a session folder back to its last whole record.
pub fn repair(dir: &Path) -> io::Result<()> {
    for name in LINE_FILES {
        let path = dir.join(name);
        if let Ok(bytes) = std::fs::read(&path) {
            let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
            cut(&path, whole, bytes.len())?;
        }
    }
    let path = dir.join("trajectory.xyz");
    if let Ok(bytes) = std::fs::read(&path) {
        cut(&path, whole_frames(&bytes), bytes.len())?;
    }
    // A checkpoint being written when the process died: its temporary file.
    if let Ok(entries) = std::fs::read_dir(dir.join(checkpoints::DIR)) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().contains(".tmp-") {
                std::fs::remove_file(e.path())?;
            }
        }
    }
    Ok(())
}

fn cut(path: &Path, keep: usize, len: usize) -> io::Result<()> {
    if keep < len {
        tracing::warn!(path = %path.display(), cut = len - keep, "cutting a torn record");
        let f = OpenOptions::new().write(true).open(path)?;
        f.set_len(keep as u64)?;
        f.sync_all()?;
    }
    Ok(())
}

/// The length of the whole extended-XYZ frames at the start of `bytes`:
/// each a count line, a comment line and that many particle lines.
pub fn whole_frames(bytes: &[u8]) -> usize {
    let mut at = 0;
    let mut whole = 0;
    let line_end = |from: usize| {
        bytes[from..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|k| from + k + 1)
    };
    while at < bytes.len() {
        let Some(after_count) = line_end(at) else {
            break;
        };
        let Some(n) = std::str::from_utf8(&bytes[at..after_count])
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
        else {
            break;
        };
        let mut end = after_count;
        let mut ok = true;
        for _ in 0..n + 1 {
            match line_end(end) {
                Some(e) => end = e,
                None => {
                    ok = false;
                    break;
                }
            }
        }
        if !ok {
            break;
        }
        whole = end;
        at = end;
    }
    whole
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torn_records_are_cut_back_to_the_last_whole_one() {
        let dir = tempfile::tempdir().expect("tempdir");
        let frame = "2\nProperties=...\nX 0 0 0\nX 1 0 0\n";
        let xyz = format!("{frame}{frame}2\nLatt");
        std::fs::write(dir.path().join("trajectory.xyz"), &xyz).expect("write");
        std::fs::write(dir.path().join("series.csv"), "step,time\n0,0\n1,0.0").expect("write");
        std::fs::write(dir.path().join(run_log::HASHES), "step,time,state_hash\n").expect("write");
        repair(dir.path()).expect("repair");
        let read = |n: &str| std::fs::read_to_string(dir.path().join(n)).expect("read");
        assert_eq!(read("trajectory.xyz"), format!("{frame}{frame}"));
        assert_eq!(read("series.csv"), "step,time\n0,0\n");
        assert_eq!(
            read(run_log::HASHES),
            "step,time,state_hash\n",
            "whole files stay"
        );
        assert_eq!(whole_frames(b"3\nc\nH\nH\n"), 0, "a frame short of a line");
        assert_eq!(whole_frames(b""), 0);
    }
}
