//! The catalogue's schema, one numbered step at a time. A step, once
//! released, never changes: a new column or index is a new step. Both
//! backends run the same SQL (TEXT and BIGINT mean the same to both).

/// `(version, statements)`, in order.
pub const STEPS: &[(i64, &str)] = &[
    (
        1,
        "CREATE TABLE counters (
        name TEXT PRIMARY KEY,
        value BIGINT NOT NULL
    );
    CREATE TABLE runs (
        seq BIGINT NOT NULL UNIQUE,
        id TEXT PRIMARY KEY,
        kind TEXT NOT NULL,
        mode TEXT,
        name TEXT NOT NULL,
        spec TEXT NOT NULL,
        status TEXT NOT NULL,
        created TEXT NOT NULL,
        created_ms BIGINT NOT NULL,
        ended TEXT,
        replica TEXT NOT NULL,
        observables TEXT,
        files TEXT NOT NULL,
        dir TEXT,
        error TEXT
    );
    CREATE INDEX runs_status ON runs (status, seq);
    CREATE INDEX runs_replica ON runs (replica, status);",
    ),
    (
        2,
        "CREATE TABLE replicas (
        name TEXT PRIMARY KEY,
        url TEXT NOT NULL,
        seen_ms BIGINT NOT NULL
    );",
    ),
    (
        3,
        "CREATE TABLE tokens (
        id TEXT PRIMARY KEY,
        name TEXT NOT NULL,
        hash TEXT NOT NULL,
        admin BIGINT NOT NULL,
        quotas TEXT NOT NULL,
        created TEXT NOT NULL,
        revoked TEXT
    );
    ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
    CREATE INDEX runs_owner ON runs (owner, seq);",
    ),
];

/// Refuse a database that a newer telar has migrated past what this one
/// knows.
pub fn check_known(newest: i64, steps: &[(i64, &str)]) -> Result<(), super::StoreError> {
    let known = steps.last().map_or(0, |(v, _)| *v);
    if newest > known {
        return Err(super::StoreError::Backend {
            backend: "migrations",
            message: format!(
                "the database is at schema version {newest}, newer than this telar's \
                 {known}; run a newer telar"
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_rise_by_one_from_one() {
        for (k, (v, _)) in STEPS.iter().enumerate() {
            assert_eq!(*v, k as i64 + 1);
        }
    }
}
