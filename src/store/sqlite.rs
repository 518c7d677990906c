//! The embedded backend: one SQLite file (by default `telar.db` in the data
//! directory) in WAL mode, every write a transaction synced to disk, so a
//! crash loses no committed row. Other processes on the same file wait
//! (busy timeout) rather than fail.

use std::path::Path;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use rusqlite::types::{Value, ValueRef};
use rusqlite::{Connection, TransactionBehavior};

use super::StoreError;
use super::sql::{Cell, Param, SqlBackend};

const NAME: &str = "sqlite";

#[derive(Debug)]
pub struct Sqlite {
    conn: Mutex<Connection>,
}

fn err(e: impl std::fmt::Display) -> StoreError {
    StoreError::backend(NAME, e)
}

/// `$1` placeholders as SQLite numbers them (`?1`).
fn numbered(sql: &str) -> String {
    sql.replace('$', "?")
}

/// A parameter as SQLite's own value.
fn value(p: &Param) -> Value {
    match p {
        Param::Text(s) | Param::OptText(Some(s)) => Value::Text(s.clone()),
        Param::OptText(None) => Value::Null,
        Param::Int(n) => Value::Integer(*n),
    }
}

impl Sqlite {
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let conn = Connection::open(path).map_err(|e| err(format!("{}: {e}", path.display())))?;
        conn.busy_timeout(Duration::from_secs(10)).map_err(err)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(err)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(err)?;
        conn.pragma_update(None, "foreign_keys", "ON")
            .map_err(err)?;
        Ok(Self {
            conn: Mutex::new(conn),
        })
    }

    fn conn(&self) -> MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn cell(v: ValueRef<'_>) -> Cell {
    match v {
        ValueRef::Null => Cell::Null,
        ValueRef::Integer(n) => Cell::Int(n),
        ValueRef::Real(x) => Cell::Text(x.to_string()),
        ValueRef::Text(t) | ValueRef::Blob(t) => {
            Cell::Text(String::from_utf8_lossy(t).into_owned())
        }
    }
}

impl SqlBackend for Sqlite {
    fn name(&self) -> &'static str {
        NAME
    }

    fn execute(&self, sql: &str, params: &[Param]) -> Result<u64, StoreError> {
        let n = self
            .conn()
            .execute(
                &numbered(sql),
                rusqlite::params_from_iter(params.iter().map(value)),
            )
            .map_err(err)?;
        Ok(n as u64)
    }

    fn query(&self, sql: &str, params: &[Param]) -> Result<Vec<Vec<Cell>>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(&numbered(sql)).map_err(err)?;
        let width = stmt.column_count();
        let mut rows = stmt
            .query(rusqlite::params_from_iter(params.iter().map(value)))
            .map_err(err)?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().map_err(err)? {
            let mut cells = Vec::with_capacity(width);
            for k in 0..width {
                cells.push(cell(row.get_ref(k).map_err(err)?));
            }
            out.push(cells);
        }
        Ok(out)
    }

    fn migrate(&self, steps: &[(i64, &str)]) -> Result<(), StoreError> {
        let mut conn = self.conn();
        let tx = conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(err)?;
        tx.execute_batch(
            "CREATE TABLE IF NOT EXISTS schema_migrations (
                version BIGINT PRIMARY KEY,
                applied TEXT NOT NULL
            )",
        )
        .map_err(err)?;
        let newest: i64 = tx
            .query_row(
                "SELECT COALESCE(MAX(version), 0) FROM schema_migrations",
                [],
                |r| r.get(0),
            )
            .map_err(err)?;
        super::migrations::check_known(newest, steps)?;
        for (version, sql) in steps.iter().filter(|(v, _)| *v > newest) {
            tx.execute_batch(sql)
                .map_err(|e| err(format!("migration {version}: {e}")))?;
            tx.execute(
                "INSERT INTO schema_migrations (version, applied) VALUES (?1, datetime('now'))",
                [version],
            )
            .map_err(err)?;
        }
        tx.commit().map_err(err)
    }
}
