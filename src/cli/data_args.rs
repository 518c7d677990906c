//! Where runs are: the data directory and the catalogue, as `serve` and
//! `replay` both take them.

use std::path::PathBuf;

use clap::Args;

use crate::store::{Database, StoreError};

#[derive(Debug, Args)]
pub struct DataArgs {
    /// The runs' folders (`DIR/sessions/<id>/`, `DIR/studies/<id>/`) and,
    /// by default, the catalogue (`DIR/telar.db`).
    #[arg(long, global = true, env = "TELAR_DATA_DIR", default_value = "data")]
    pub data_dir: PathBuf,
    /// The run catalogue: empty for SQLite in the data directory,
    /// `sqlite:PATH`, or `postgres://USER:PASSWORD@HOST:PORT/DB` for one
    /// that replicas share. Its value is never printed.
    #[arg(
        long,
        global = true,
        env = "TELAR_DATABASE_URL",
        default_value = "",
        hide_env_values = true,
        hide_default_value = true
    )]
    pub database: String,
}

impl DataArgs {
    pub fn database(&self) -> Result<Database, StoreError> {
        Database::parse(&self.database)
    }
}
