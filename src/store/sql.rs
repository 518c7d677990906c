//! What the two backends share: statements written once, with `$1`-style
//! placeholders, parameters and cells of three kinds, and the trait each
//! backend implements.

use super::StoreError;

/// A statement's parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum Param {
    Text(String),
    OptText(Option<String>),
    Int(i64),
}

/// A cell of a result row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    Null,
    Text(String),
    Int(i64),
}

/// A SQL database the store can use.
pub trait SqlBackend: Send + Sync + std::fmt::Debug {
    /// `sqlite` or `postgres`.
    fn name(&self) -> &'static str;
    /// Run a statement; the rows it changed.
    fn execute(&self, sql: &str, params: &[Param]) -> Result<u64, StoreError>;
    /// Run a statement that returns rows (`SELECT`, or `RETURNING`).
    fn query(&self, sql: &str, params: &[Param]) -> Result<Vec<Vec<Cell>>, StoreError>;
    /// Apply the numbered steps not applied yet, each in a transaction,
    /// with other servers opening the same database kept out meanwhile.
    fn migrate(&self, steps: &[(i64, &str)]) -> Result<(), StoreError>;
}
