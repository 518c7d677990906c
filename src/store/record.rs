//! A run as the catalogue keeps it, and the questions asked of it.

use serde::Serialize;
use serde_json::Value;

use super::StoreError;
use super::sql::Cell;

/// What a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunKind {
    Session,
    Study,
}

impl RunKind {
    pub fn name(self) -> &'static str {
        match self {
            RunKind::Session => "session",
            RunKind::Study => "study",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "session" => Some(RunKind::Session),
            "study" => Some(RunKind::Study),
            _ => None,
        }
    }
}

/// One row of the catalogue.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    /// Order of creation in this catalogue (the list's cursor).
    pub seq: i64,
    pub id: String,
    pub kind: RunKind,
    /// `realtime` or `batch` for a session.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// A study's name; a session's is empty.
    pub name: String,
    /// The cloth spec of a session, the study spec (or built-in) of a
    /// study.
    pub spec: Value,
    /// `running` while it runs; then how it ended (a session: `finished`,
    /// `diverged`, `stopped`; a study: `done`, `failed`, `cancelled`; either:
    /// `interrupted` when its server stopped before it ended).
    pub status: String,
    /// RFC 3339, UTC.
    pub created: String,
    #[serde(skip)]
    pub created_ms: i64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ended: Option<String>,
    /// The replica that runs or ran it (empty for a lone server).
    pub replica: String,
    /// The last frame's observables, once ended.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observables: Option<Value>,
    /// Its files, by name, in `dir`.
    pub files: Vec<String>,
    /// Its folder, relative to the data directory, if it writes files.
    #[serde(skip)]
    pub dir: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The id of the token that made it (`--auth tokens`; empty without
    /// auth). Never the token itself.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub owner: String,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEnd {
    pub status: String,
    /// RFC 3339, UTC.
    pub ended: String,
    pub observables: Option<Value>,
    pub files: Vec<String>,
    pub error: Option<String>,
}

/// Which runs to list: filters, newest first, at most `limit`, older than
/// the cursor `before_seq`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunQuery {
    pub status: Option<String>,
    pub kind: Option<RunKind>,
    pub mode: Option<String>,
    /// Runs of this replica only.
    pub replica: Option<String>,
    /// Created at or after (milliseconds since 1970).
    pub since_ms: Option<i64>,
    pub before_seq: Option<i64>,
    /// Runs of this token only.
    pub owner: Option<String>,
    pub limit: usize,
}

/// The columns `from_row` reads, in its order.
pub const COLUMNS: &str = "seq, id, kind, mode, name, spec, status, created, created_ms, \
                           ended, replica, observables, files, dir, error, owner";

impl RunRecord {
    /// A run starting now: `running`, no end, no files yet.
    pub fn started(
        id: &str,
        kind: RunKind,
        mode: Option<&str>,
        name: &str,
        spec: Value,
        replica: &str,
        dir: Option<String>,
    ) -> Self {
        let now = std::time::SystemTime::now();
        Self {
            seq: 0,
            id: id.to_string(),
            kind,
            mode: mode.map(str::to_string),
            name: name.to_string(),
            spec,
            status: "running".into(),
            created: crate::io::timestamp::rfc3339(now),
            created_ms: crate::io::timestamp::unix_ms(now),
            ended: None,
            replica: replica.to_string(),
            observables: None,
            files: Vec::new(),
            dir,
            error: None,
            owner: String::new(),
        }
    }

    /// The same, belonging to token `owner` (empty: no auth).
    pub fn owned_by(mut self, owner: &str) -> Self {
        self.owner = owner.to_string();
        self
    }

    pub(super) fn from_row(row: &[Cell]) -> Result<Self, StoreError> {
        let id = match row.get(1) {
            Some(Cell::Text(s)) => s.clone(),
            other => {
                return Err(StoreError::Corrupt {
                    id: "?".into(),
                    message: format!("id is {other:?}"),
                });
            }
        };
        let bad = |what: &str| StoreError::Corrupt {
            id: id.clone(),
            message: what.to_string(),
        };
        let text = |k: usize, what: &str| match row.get(k) {
            Some(Cell::Text(s)) => Ok(s.clone()),
            _ => Err(bad(what)),
        };
        let opt_text = |k: usize, what: &str| match row.get(k) {
            Some(Cell::Text(s)) => Ok(Some(s.clone())),
            Some(Cell::Null) => Ok(None),
            _ => Err(bad(what)),
        };
        let int = |k: usize, what: &str| match row.get(k) {
            Some(Cell::Int(n)) => Ok(*n),
            _ => Err(bad(what)),
        };
        let json = |s: &str, what: &str| serde_json::from_str::<Value>(s).map_err(|_| bad(what));
        let kind = RunKind::parse(&text(2, "kind")?).ok_or_else(|| bad("kind"))?;
        let observables = opt_text(11, "observables")?
            .map(|s| json(&s, "observables"))
            .transpose()?;
        let files: Vec<String> =
            serde_json::from_str(&text(12, "files")?).map_err(|_| bad("files"))?;
        Ok(RunRecord {
            seq: int(0, "seq")?,
            kind,
            mode: opt_text(3, "mode")?,
            name: text(4, "name")?,
            spec: json(&text(5, "spec")?, "spec")?,
            status: text(6, "status")?,
            created: text(7, "created")?,
            created_ms: int(8, "created_ms")?,
            ended: opt_text(9, "ended")?,
            replica: text(10, "replica")?,
            observables,
            files,
            dir: opt_text(13, "dir")?,
            error: opt_text(14, "error")?,
            owner: text(15, "owner")?,
            id,
        })
    }
}
