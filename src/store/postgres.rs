//! The shared backend: a PostgreSQL server that every replica's catalogue
//! is. The synchronous client runs on a thread of its own (it drives a
//! runtime of its own, which may not run inside another), and callers hand
//! it statements over a channel. A dropped connection is opened again on
//! the next statement. Migrations hold an advisory lock, so replicas that
//! start together apply each step once.

use std::sync::Mutex;
use std::sync::mpsc::{Sender, channel};

use postgres::types::{ToSql, Type};
use postgres::{Client, NoTls};

use super::StoreError;
use super::sql::{Cell, Param, SqlBackend};

const NAME: &str = "postgres";
/// The advisory lock migrations hold (any constant shared by all replicas).
const MIGRATION_LOCK: i64 = 0x0074_656c_6172;

type Job = Box<dyn FnOnce(Result<&mut Client, &str>) + Send>;
/// The parameters of a statement, as the client takes them.
type Refs<'a> = [&'a (dyn ToSql + Sync)];
/// A statement run by the client.
type Run<T> = fn(&mut Client, &str, &Refs<'_>) -> Result<T, postgres::Error>;

#[derive(Debug)]
pub struct Postgres {
    jobs: Mutex<Sender<Job>>,
}

fn err(e: impl std::fmt::Display) -> StoreError {
    StoreError::backend(NAME, e)
}

/// The client's error with its server-side detail, when there is one.
fn pg_err(e: postgres::Error) -> StoreError {
    match e.as_db_error() {
        Some(db) => err(format!("{}: {}", db.code().code(), db.message())),
        None => err(e),
    }
}

fn boxed(params: &[Param]) -> Vec<Box<dyn ToSql + Sync + Send>> {
    params
        .iter()
        .map(|p| -> Box<dyn ToSql + Sync + Send> {
            match p {
                Param::Text(s) => Box::new(s.clone()),
                Param::OptText(s) => Box::new(s.clone()),
                Param::Int(n) => Box::new(*n),
            }
        })
        .collect()
}

fn cells(row: &postgres::Row) -> Result<Vec<Cell>, StoreError> {
    (0..row.len())
        .map(|k| {
            let t = row.columns()[k].type_();
            Ok(if *t == Type::INT8 {
                row.try_get::<_, Option<i64>>(k)
                    .map_err(pg_err)?
                    .map_or(Cell::Null, Cell::Int)
            } else if *t == Type::INT4 {
                row.try_get::<_, Option<i32>>(k)
                    .map_err(pg_err)?
                    .map_or(Cell::Null, |n| Cell::Int(i64::from(n)))
            } else {
                row.try_get::<_, Option<String>>(k)
                    .map_err(pg_err)?
                    .map_or(Cell::Null, Cell::Text)
            })
        })
        .collect()
}

impl Postgres {
    /// Connect once now, so that a wrong URL or a server that is not
    /// there fails at start.
    pub fn open(url: &str) -> Result<Self, StoreError> {
        let (tx, rx) = channel::<Job>();
        let url = url.to_string();
        std::thread::Builder::new()
            .name("telar-postgres".into())
            .spawn(move || {
                let mut client: Option<Client> = None;
                let mut failure = String::new();
                for job in rx {
                    if client.as_ref().is_none_or(Client::is_closed) {
                        // The client's error names the host, never the password.
                        client = Client::connect(&url, NoTls)
                            .map_err(|e| {
                                failure = format!("cannot connect to {}: {e}", super::redact(&url))
                            })
                            .ok();
                    }
                    match client.as_mut() {
                        Some(c) => job(Ok(c)),
                        None => job(Err(&failure)),
                    }
                }
            })
            .map_err(err)?;
        let pg = Self {
            jobs: Mutex::new(tx),
        };
        // The first connection's own error, not "not connected".
        pg.call(|c| c.simple_query("SELECT 1").map(|_| ()))?;
        Ok(pg)
    }

    /// Run `f` on the client's thread and wait for it.
    fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce(&mut Client) -> Result<T, postgres::Error> + Send + 'static,
    ) -> Result<T, StoreError> {
        let (tx, rx) = channel();
        let job: Job = Box::new(move |client| {
            let out = match client {
                Ok(c) => f(c).map_err(pg_err),
                Err(why) => Err(err(why)),
            };
            let _ = tx.send(out);
        });
        self.jobs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .send(job)
            .map_err(|_| err("the client thread has ended"))?;
        rx.recv().map_err(|_| err("the client thread has ended"))?
    }

    /// Run `f` with the statement and its parameters on the client's thread.
    fn statement<T: Send + 'static>(
        &self,
        sql: &str,
        params: &[Param],
        f: Run<T>,
    ) -> Result<T, StoreError> {
        let (sql, params) = (sql.to_string(), boxed(params));
        self.call(move |c| {
            let refs: Vec<&(dyn ToSql + Sync)> = params
                .iter()
                .map(|p| p.as_ref() as &(dyn ToSql + Sync))
                .collect();
            f(c, &sql, &refs)
        })
    }
}

impl SqlBackend for Postgres {
    fn name(&self) -> &'static str {
        NAME
    }

    fn execute(&self, sql: &str, params: &[Param]) -> Result<u64, StoreError> {
        self.statement(sql, params, |c, sql, refs| c.execute(sql, refs))
    }

    fn query(&self, sql: &str, params: &[Param]) -> Result<Vec<Vec<Cell>>, StoreError> {
        self.statement(sql, params, |c, sql, refs| c.query(sql, refs))?
            .iter()
            .map(cells)
            .collect()
    }

    fn migrate(&self, steps: &[(i64, &str)]) -> Result<(), StoreError> {
        let owned: Vec<(i64, String)> = steps.iter().map(|(v, s)| (*v, s.to_string())).collect();
        let outcome = self.call(move |c| {
            let mut tx = c.transaction()?;
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])?;
            tx.batch_execute(
                "CREATE TABLE IF NOT EXISTS schema_migrations (
                    version BIGINT PRIMARY KEY,
                    applied TEXT NOT NULL
                )",
            )?;
            let newest: i64 = tx
                .query_one(
                    "SELECT COALESCE(MAX(version), 0) FROM schema_migrations",
                    &[],
                )?
                .get(0);
            let known = owned.last().map_or(0, |(v, _)| *v);
            if newest > known {
                tx.rollback()?;
                return Ok(Err(newest));
            }
            for (version, sql) in owned.iter().filter(|(v, _)| *v > newest) {
                tx.batch_execute(sql)?;
                tx.execute(
                    "INSERT INTO schema_migrations (version, applied) VALUES ($1, now()::text)",
                    &[version],
                )?;
            }
            tx.commit()?;
            Ok(Ok(()))
        })?;
        match outcome {
            Ok(()) => Ok(()),
            Err(newest) => super::migrations::check_known(newest, steps),
        }
    }
}
