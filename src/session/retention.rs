//! Retention: `--keep-runs N` keeps a replica's N newest runs and
//! `--keep-days D` its runs of the last D days; older ended runs are
//! removed with their files, row and folder together. A live run is never
//! removed, whatever its age.

use std::path::Path;
use std::time::{Duration, SystemTime};

use crate::store::{RunQuery, RunRecord, Store, StoreError};

/// How many runs, and how old, a replica keeps; `None`: no bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Retention {
    pub keep_runs: Option<usize>,
    pub keep_days: Option<u64>,
}

impl Retention {
    pub fn is_unbounded(self) -> bool {
        self.keep_runs.is_none() && self.keep_days.is_none()
    }
}

/// The runs of `replica` that `keep` lets go, newest first.
fn expired(
    store: &Store,
    replica: &str,
    keep: Retention,
    now_ms: i64,
) -> Result<Vec<RunRecord>, StoreError> {
    let cutoff = keep.keep_days.map(|d| {
        now_ms - i64::try_from(Duration::from_secs(d * 86_400).as_millis()).unwrap_or(i64::MAX)
    });
    let mut out = Vec::new();
    let mut kept = 0usize;
    let mut before = None;
    loop {
        let page = store.list(&RunQuery {
            replica: Some(replica.to_string()),
            before_seq: before,
            limit: 500,
            ..RunQuery::default()
        })?;
        let Some(last) = page.last() else {
            return Ok(out);
        };
        before = Some(last.seq);
        for run in page {
            kept += 1;
            let too_many = keep.keep_runs.is_some_and(|n| kept > n);
            let too_old = cutoff.is_some_and(|c| run.created_ms < c);
            if (too_many || too_old) && run.status != "running" {
                out.push(run);
            }
        }
    }
}

/// Remove what `keep` lets go: each run's folder, then its row. The ids.
pub fn prune(
    store: &Store,
    data_dir: &Path,
    replica: &str,
    keep: Retention,
) -> Result<Vec<String>, StoreError> {
    if keep.is_unbounded() {
        return Ok(Vec::new());
    }
    let now = crate::io::timestamp::unix_ms(SystemTime::now());
    let mut removed = Vec::new();
    for run in expired(store, replica, keep, now)? {
        if let Some(dir) = &run.dir {
            let path = data_dir.join(dir);
            if let Err(e) = std::fs::remove_dir_all(&path)
                && e.kind() != std::io::ErrorKind::NotFound
            {
                tracing::error!(id = %run.id, "cannot remove an expired run's folder: {e}");
                continue;
            }
        }
        store.remove(&run.id)?;
        tracing::info!(id = %run.id, "removed an expired run");
        removed.push(run.id);
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::{Database, RunEnd, RunKind};

    #[test]
    fn the_oldest_ended_runs_go_and_a_live_one_stays() {
        let dir = tempfile::tempdir().expect("tempdir");
        let store = Store::open(&Database::Embedded, dir.path()).expect("open");
        let day = 86_400_000;
        let now = crate::io::timestamp::unix_ms(SystemTime::now());
        // s1 (10 days old, still running), s2 .. s5 ended, s5 newest.
        for (k, age_days) in [(1, 10), (2, 9), (3, 5), (4, 1), (5, 0)] {
            let id = format!("s{k}");
            let mut r = RunRecord::started(
                &id,
                RunKind::Session,
                None,
                "",
                serde_json::json!({}),
                "",
                Some(format!("sessions/{id}")),
            );
            r.created_ms = now - age_days * day;
            store.insert(&r).expect("insert");
            std::fs::create_dir_all(dir.path().join("sessions").join(&id)).expect("mkdir");
            if k > 1 {
                let end = RunEnd {
                    status: "finished".into(),
                    ended: "t".into(),
                    observables: None,
                    files: Vec::new(),
                    error: None,
                };
                store.finish(&id, &end).expect("finish");
            }
        }
        let other = RunRecord::started(
            "b.s1",
            RunKind::Session,
            None,
            "",
            serde_json::json!({}),
            "b",
            None,
        );
        store.insert(&other).expect("insert");

        let keep = |runs, days| Retention {
            keep_runs: runs,
            keep_days: days,
        };
        assert!(
            prune(&store, dir.path(), "", keep(None, None))
                .expect("prune")
                .is_empty()
        );
        assert_eq!(
            prune(&store, dir.path(), "", keep(None, Some(7))).expect("prune"),
            ["s2"]
        );
        assert_eq!(
            prune(&store, dir.path(), "", keep(Some(2), None)).expect("prune"),
            ["s3"]
        );
        assert!(
            !dir.path().join("sessions/s3").exists(),
            "its folder went with it"
        );
        assert!(
            store.get("s1").expect("get").is_some(),
            "a live run stays, however old"
        );
        assert!(
            store.get("b.s1").expect("get").is_some(),
            "another replica's run stays"
        );
        assert!(dir.path().join("sessions/s4").exists());
    }
}
