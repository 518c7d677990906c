//! The run store: a catalogue of every session and study a server has
//! started, one row each, that outlives the process. Ids come from its
//! counters, so they are never reused across restarts or replicas that
//! share it; the rows say where each run's files are (under the data
//! directory), how it ended and with what observables.
//!
//! One interface, two backends that speak the same SQL
//! ([`sql`](self::sql)): SQLite in the data directory by default
//! (`sqlite.rs`, WAL, nothing to set up) and PostgreSQL for a catalogue
//! that several replicas share (`postgres.rs`, `--database postgres://`).
//! Schema migrations are numbered and run at open (`migrations.rs`).
//!
//! Calls block (a few milliseconds at most): async code calls them off its
//! runtime's workers.

mod migrations;
mod postgres;
mod record;
mod sql;
mod sqlite;
pub mod tokens;

use std::path::{Path, PathBuf};

pub use record::{RunEnd, RunKind, RunQuery, RunRecord};
use sql::{Cell, Param, SqlBackend};
pub use tokens::{Principal, Quotas, TokenRecord};

/// What went wrong with the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// `--database` names no backend this build knows.
    #[error("database {0:?}: give sqlite:PATH, or postgres://... (postgresql:// too)")]
    BadUrl(String),
    /// The backend refused or failed.
    #[error("{backend}: {message}")]
    Backend {
        backend: &'static str,
        message: String,
    },
    /// A row the store wrote cannot be read back.
    #[error("run {id}: stored row does not read back: {message}")]
    Corrupt { id: String, message: String },
}

impl StoreError {
    fn backend(backend: &'static str, e: impl std::fmt::Display) -> Self {
        StoreError::Backend {
            backend,
            message: e.to_string(),
        }
    }
}

/// Where the catalogue lives.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Database {
    /// `telar.db` in the data directory.
    #[default]
    Embedded,
    /// An SQLite file elsewhere.
    Sqlite(PathBuf),
    /// A PostgreSQL server (`postgres://user@host:port/db`, or key=value).
    Postgres(String),
}

impl Database {
    /// From `--database`: `sqlite:PATH`, `postgres://...` or
    /// `postgresql://...`; empty means embedded.
    pub fn parse(url: &str) -> Result<Self, StoreError> {
        let url = url.trim();
        if url.is_empty() {
            Ok(Database::Embedded)
        } else if let Some(path) = url.strip_prefix("sqlite:") {
            Ok(Database::Sqlite(PathBuf::from(
                path.trim_start_matches("//"),
            )))
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Database::Postgres(url.to_string()))
        } else {
            Err(StoreError::BadUrl(redact(url)))
        }
    }

    /// For logs: the backend and, for PostgreSQL, the URL without its
    /// password.
    pub fn describe(&self, data_dir: &Path) -> String {
        match self {
            Database::Embedded => format!("sqlite {}", data_dir.join(EMBEDDED).display()),
            Database::Sqlite(p) => format!("sqlite {}", p.display()),
            Database::Postgres(url) => format!("postgres {}", redact(url)),
        }
    }
}

/// The embedded catalogue's file name in the data directory.
pub const EMBEDDED: &str = "telar.db";

/// `scheme://user:secret@host/db` with the secret replaced.
fn redact(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    match rest.split_once('@') {
        Some((userinfo, host)) => {
            let user = userinfo.split(':').next().unwrap_or("");
            if userinfo.contains(':') {
                format!("{scheme}://{user}:***@{host}")
            } else {
                format!("{scheme}://{user}@{host}")
            }
        }
        None => url.to_string(),
    }
}

/// The catalogue.
#[derive(Debug)]
pub struct Store {
    backend: Box<dyn SqlBackend>,
}

impl Store {
    /// Open (and migrate) the catalogue; `data_dir` is created if need be.
    pub fn open(database: &Database, data_dir: &Path) -> Result<Self, StoreError> {
        let backend: Box<dyn SqlBackend> = match database {
            Database::Embedded => {
                std::fs::create_dir_all(data_dir).map_err(|e| {
                    StoreError::backend("sqlite", format!("{}: {e}", data_dir.display()))
                })?;
                Box::new(sqlite::Sqlite::open(&data_dir.join(EMBEDDED))?)
            }
            Database::Sqlite(path) => Box::new(sqlite::Sqlite::open(path)?),
            Database::Postgres(url) => Box::new(postgres::Postgres::open(url)?),
        };
        backend.migrate(migrations::STEPS)?;
        Ok(Self { backend })
    }

    /// The next number of counter `name` (1, 2, ...), never handed out
    /// before by this catalogue.
    pub fn allocate(&self, name: &str) -> Result<u64, StoreError> {
        let rows = self.backend.query(
            "INSERT INTO counters (name, value) VALUES ($1, 1) \
             ON CONFLICT (name) DO UPDATE SET value = counters.value + 1 \
             RETURNING value",
            &[Param::Text(name.to_string())],
        )?;
        match rows.first().and_then(|r| r.first()) {
            Some(Cell::Int(n)) if *n > 0 => Ok(*n as u64),
            other => Err(StoreError::backend(
                self.backend.name(),
                format!("counter {name} returned {other:?}"),
            )),
        }
    }

    /// A new run id, `{prefix}{n}` with `n` from counter `counter`, past any
    /// whose folder under `parent` exists (one written before the
    /// catalogue was, or by a catalogue since lost), so that nothing a new
    /// run writes touches an older one's.
    pub fn fresh_id(
        &self,
        counter: &str,
        prefix: &str,
        parent: &Path,
    ) -> Result<String, StoreError> {
        loop {
            let id = format!("{prefix}{}", self.allocate(counter)?);
            if !parent.join(&id).exists() {
                return Ok(id);
            }
            tracing::warn!(%id, "skipping an id whose folder exists");
        }
    }

    /// Add a run (its `seq` is allocated here).
    pub fn insert(&self, run: &RunRecord) -> Result<(), StoreError> {
        let seq = self.allocate("runs")? as i64;
        self.backend.execute(
            "INSERT INTO runs (seq, id, kind, mode, name, spec, status, created, created_ms, \
             ended, replica, observables, files, dir, error, owner) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16)",
            &[
                Param::Int(seq),
                Param::Text(run.id.clone()),
                Param::Text(run.kind.name().to_string()),
                Param::OptText(run.mode.clone()),
                Param::Text(run.name.clone()),
                Param::Text(run.spec.to_string()),
                Param::Text(run.status.clone()),
                Param::Text(run.created.clone()),
                Param::Int(run.created_ms),
                Param::OptText(run.ended.clone()),
                Param::Text(run.replica.clone()),
                Param::OptText(run.observables.as_ref().map(ToString::to_string)),
                Param::Text(serde_json::to_string(&run.files).unwrap_or_else(|_| "[]".into())),
                Param::OptText(run.dir.clone()),
                Param::OptText(run.error.clone()),
                Param::Text(run.owner.clone()),
            ],
        )?;
        Ok(())
    }

    /// Record how run `id` ended; false if there is no such run.
    pub fn finish(&self, id: &str, end: &RunEnd) -> Result<bool, StoreError> {
        let n = self.backend.execute(
            "UPDATE runs SET status = $2, ended = $3, observables = $4, files = $5, error = $6 \
             WHERE id = $1",
            &[
                Param::Text(id.to_string()),
                Param::Text(end.status.clone()),
                Param::Text(end.ended.clone()),
                Param::OptText(end.observables.as_ref().map(ToString::to_string)),
                Param::Text(serde_json::to_string(&end.files).unwrap_or_else(|_| "[]".into())),
                Param::OptText(end.error.clone()),
            ],
        )?;
        Ok(n > 0)
    }

    /// The run `id`.
    pub fn get(&self, id: &str) -> Result<Option<RunRecord>, StoreError> {
        let rows = self.backend.query(
            &format!("SELECT {} FROM runs WHERE id = $1", record::COLUMNS),
            &[Param::Text(id.to_string())],
        )?;
        rows.first().map(|r| RunRecord::from_row(r)).transpose()
    }

    /// Runs newest first, filtered, at most `q.limit`, after the cursor.
    pub fn list(&self, q: &RunQuery) -> Result<Vec<RunRecord>, StoreError> {
        let mut clauses = Vec::new();
        let mut params = Vec::new();
        let mut add = |clause: &str, p: Param| {
            params.push(p);
            clauses.push(clause.replace('?', &format!("${}", params.len())));
        };
        if let Some(s) = &q.status {
            add("status = ?", Param::Text(s.clone()));
        }
        if let Some(k) = q.kind {
            add("kind = ?", Param::Text(k.name().to_string()));
        }
        if let Some(m) = &q.mode {
            add("mode = ?", Param::Text(m.clone()));
        }
        if let Some(r) = &q.replica {
            add("replica = ?", Param::Text(r.clone()));
        }
        if let Some(o) = &q.owner {
            add("owner = ?", Param::Text(o.clone()));
        }
        if let Some(ms) = q.since_ms {
            add("created_ms >= ?", Param::Int(ms));
        }
        if let Some(seq) = q.before_seq {
            add("seq < ?", Param::Int(seq));
        }
        let filter = if clauses.is_empty() {
            String::new()
        } else {
            format!(" WHERE {}", clauses.join(" AND "))
        };
        let sql = format!(
            "SELECT {} FROM runs{filter} ORDER BY seq DESC LIMIT {}",
            record::COLUMNS,
            q.limit
        );
        self.backend
            .query(&sql, &params)?
            .iter()
            .map(|r| RunRecord::from_row(r))
            .collect()
    }

    /// Mark replica `replica`'s runs still listed as running as
    /// interrupted (a server that starts after a crash); their ids.
    pub fn interrupt_running(&self, replica: &str, ended: &str) -> Result<Vec<String>, StoreError> {
        let rows = self.backend.query(
            "UPDATE runs SET status = 'interrupted', ended = $2, \
             error = 'the server stopped before the run ended' \
             WHERE replica = $1 AND status = 'running' RETURNING id",
            &[
                Param::Text(replica.to_string()),
                Param::Text(ended.to_string()),
            ],
        )?;
        Ok(rows
            .iter()
            .filter_map(|r| match r.first() {
                Some(Cell::Text(id)) => Some(id.clone()),
                _ => None,
            })
            .collect())
    }

    /// Say that replica `name` serves at `url` now (at start, then once a
    /// minute), so that any replica sharing the catalogue can send a
    /// request for one of its runs there.
    pub fn announce(&self, name: &str, url: &str, now_ms: i64) -> Result<(), StoreError> {
        self.backend.execute(
            "INSERT INTO replicas (name, url, seen_ms) VALUES ($1, $2, $3) \
             ON CONFLICT (name) DO UPDATE SET url = $2, seen_ms = $3",
            &[
                Param::Text(name.to_string()),
                Param::Text(url.to_string()),
                Param::Int(now_ms),
            ],
        )?;
        Ok(())
    }

    /// Replica `name` stops serving (a graceful shutdown).
    pub fn withdraw(&self, name: &str) -> Result<(), StoreError> {
        self.backend.execute(
            "DELETE FROM replicas WHERE name = $1",
            &[Param::Text(name.to_string())],
        )?;
        Ok(())
    }

    /// The URL replica `name` announced, if it did so at `since_ms` or later.
    pub fn replica_url(&self, name: &str, since_ms: i64) -> Result<Option<String>, StoreError> {
        let rows = self.backend.query(
            "SELECT url FROM replicas WHERE name = $1 AND seen_ms >= $2",
            &[Param::Text(name.to_string()), Param::Int(since_ms)],
        )?;
        Ok(rows.first().and_then(|r| match r.first() {
            Some(Cell::Text(url)) => Some(url.clone()),
            _ => None,
        }))
    }

    /// Mark an interrupted run `id` running again (a study resumed after
    /// a crash); false if there is no such run.
    pub fn reopen(&self, id: &str) -> Result<bool, StoreError> {
        let n = self.backend.execute(
            "UPDATE runs SET status = 'running', ended = NULL, error = NULL WHERE id = $1",
            &[Param::Text(id.to_string())],
        )?;
        Ok(n > 0)
    }

    /// Remove run `id`'s row (its caller removes its files); false if
    /// there is none.
    pub fn remove(&self, id: &str) -> Result<bool, StoreError> {
        let n = self.backend.execute(
            "DELETE FROM runs WHERE id = $1",
            &[Param::Text(id.to_string())],
        )?;
        Ok(n > 0)
    }

    /// Which backend: `sqlite` or `postgres`.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_choose_the_backend_and_hide_the_password() {
        assert_eq!(Database::parse("").expect("valid"), Database::Embedded);
        assert_eq!(
            Database::parse("sqlite:/tmp/x.db").expect("valid"),
            Database::Sqlite("/tmp/x.db".into())
        );
        assert!(matches!(
            Database::parse("postgresql://u:pw@h/db").expect("valid"),
            Database::Postgres(_)
        ));
        let e = Database::parse("mysql://u:hunter2@h/db")
            .expect_err("unknown scheme")
            .to_string();
        assert!(
            e.contains("mysql://u:***@h/db") && !e.contains("hunter2"),
            "{e}"
        );
        let d = Database::Postgres("postgres://u:hunter2@h:5432/db".into());
        let shown = d.describe(Path::new("data"));
        assert_eq!(shown, "postgres postgres://u:***@h:5432/db");
    }
}
