//! The run store on both backends, the same checks each: SQLite in a temp
//! folder and a real PostgreSQL server. Counters never repeat across
//! reopening; rows read back as written; filters and the cursor page
//! newest first; a restart marks what was left running as interrupted;
//! migrations run once and a database from a newer telar is refused.

use crate::common::postgres::Postgres;
use serde_json::json;
use telar::store::{Database, RunEnd, RunKind, RunQuery, RunRecord, Store};

fn record(
    id: &str,
    kind: RunKind,
    mode: Option<&str>,
    created_ms: i64,
    replica: &str,
) -> RunRecord {
    RunRecord {
        seq: 0,
        id: id.into(),
        kind,
        mode: mode.map(str::to_string),
        name: if kind == RunKind::Study {
            "sweep".into()
        } else {
            String::new()
        },
        spec: json!({ "version": 1, "id": id }),
        status: "running".into(),
        created: format!("t{created_ms}"),
        created_ms,
        ended: None,
        replica: replica.into(),
        observables: None,
        files: Vec::new(),
        dir: Some(format!("sessions/{id}")),
        error: None,
        owner: String::new(),
    }
}

fn ids(runs: &[RunRecord]) -> Vec<&str> {
    runs.iter().map(|r| r.id.as_str()).collect()
}

/// Everything, on one backend; `open` opens the same catalogue anew.
fn check_backend(open: &dyn Fn() -> Store) {
    let store = open();
    assert_eq!(store.allocate("session").expect("allocate"), 1);
    assert_eq!(store.allocate("session").expect("allocate"), 2);
    assert_eq!(store.allocate("study").expect("allocate"), 1);
    drop(store);
    // Reopened (a restart): the counters go on, the migrations are not
    // run again.
    let store = open();
    assert_eq!(store.allocate("session").expect("allocate"), 3);

    let rows = [
        record("s1", RunKind::Session, Some("batch"), 1_000, ""),
        record("s2", RunKind::Session, Some("realtime"), 2_000, ""),
        record("st1", RunKind::Study, None, 3_000, ""),
        record("b.s1", RunKind::Session, Some("realtime"), 4_000, "b"),
    ];
    for r in &rows {
        store.insert(r).expect("insert");
    }
    assert!(
        store.insert(&rows[0]).is_err(),
        "an id is a key: no second s1"
    );
    let end = RunEnd {
        status: "finished".into(),
        ended: "later".into(),
        observables: Some(json!({ "step": 200, "kinetic": 1.5 })),
        files: vec!["series.csv".into(), "summary.json".into()],
        error: None,
    };
    assert!(store.finish("s1", &end).expect("finish"));
    assert!(!store.finish("s9", &end).expect("finish"), "no such run");

    let s1 = store.get("s1").expect("get").expect("s1 is there");
    assert_eq!(s1.status, "finished");
    assert_eq!(s1.observables, end.observables);
    assert_eq!(s1.files, end.files);
    assert_eq!(s1.spec, json!({ "version": 1, "id": "s1" }));
    assert_eq!(s1.mode.as_deref(), Some("batch"));
    assert_eq!(s1.dir.as_deref(), Some("sessions/s1"));
    assert!(store.get("nope").expect("get").is_none());

    let all = store
        .list(&RunQuery {
            limit: 10,
            ..Default::default()
        })
        .expect("list");
    assert_eq!(ids(&all), ["b.s1", "st1", "s2", "s1"], "newest first");
    let page = |before: Option<i64>| {
        store
            .list(&RunQuery {
                limit: 2,
                before_seq: before,
                ..Default::default()
            })
            .expect("list")
    };
    let first = page(None);
    assert_eq!(ids(&first), ["b.s1", "st1"]);
    let second = page(Some(first[1].seq));
    assert_eq!(ids(&second), ["s2", "s1"]);
    assert!(page(Some(second[1].seq)).is_empty());

    let q = |f: RunQuery| ids(&store.list(&RunQuery { limit: 10, ..f }).expect("list")).join(" ");
    assert_eq!(
        q(RunQuery {
            kind: Some(RunKind::Study),
            ..Default::default()
        }),
        "st1"
    );
    assert_eq!(
        q(RunQuery {
            mode: Some("realtime".into()),
            ..Default::default()
        }),
        "b.s1 s2"
    );
    assert_eq!(
        q(RunQuery {
            status: Some("finished".into()),
            ..Default::default()
        }),
        "s1"
    );
    assert_eq!(
        q(RunQuery {
            since_ms: Some(2_000),
            ..Default::default()
        }),
        "b.s1 st1 s2"
    );
    assert_eq!(
        q(RunQuery {
            replica: Some("b".into()),
            ..Default::default()
        }),
        "b.s1"
    );

    // A server (replica "") starting after a crash: its running rows are
    // interrupted, replica b's are not.
    let mut hit = store.interrupt_running("", "now").expect("interrupt");
    hit.sort();
    assert_eq!(hit, ["s2", "st1"]);
    let s2 = store.get("s2").expect("get").expect("s2");
    assert_eq!(
        (s2.status.as_str(), s2.ended.as_deref()),
        ("interrupted", Some("now"))
    );
    assert_eq!(
        store.get("b.s1").expect("get").expect("b.s1").status,
        "running"
    );
    assert!(
        store
            .interrupt_running("", "again")
            .expect("interrupt")
            .is_empty()
    );

    assert!(store.remove("s2").expect("remove"));
    assert!(!store.remove("s2").expect("remove"));
    assert!(store.get("s2").expect("get").is_none());

    // An interrupted run made running again (a resumed study).
    assert!(store.reopen("st1").expect("reopen"));
    let st1 = store.get("st1").expect("get").expect("st1");
    assert_eq!(
        (st1.status.as_str(), st1.ended, st1.error),
        ("running", None, None)
    );
    assert!(!store.reopen("nosuch").expect("reopen"));

    // Replicas announce where they serve; a stale or withdrawn one is not found.
    store
        .announce("a", "http://10.0.0.1:8080", 1000)
        .expect("announce");
    store
        .announce("a", "http://10.0.0.2:8080", 2000)
        .expect("again");
    store
        .announce("b", "http://10.0.0.3:8080", 500)
        .expect("announce");
    let reopened = open();
    assert_eq!(
        reopened.replica_url("a", 1500).expect("look up").as_deref(),
        Some("http://10.0.0.2:8080"),
        "the newest announcement"
    );
    assert_eq!(
        reopened.replica_url("b", 1500).expect("look up"),
        None,
        "too old"
    );
    assert_eq!(reopened.replica_url("c", 0).expect("look up"), None);
    reopened.withdraw("a").expect("withdraw");
    assert_eq!(
        reopened.replica_url("a", 0).expect("look up"),
        None,
        "withdrawn"
    );
}

#[test]
fn the_sqlite_catalogue_keeps_runs_and_counters_across_reopening() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = dir.path().to_path_buf();
    check_backend(&|| Store::open(&Database::Embedded, &data).expect("open sqlite"));
    assert!(data.join("telar.db").exists());
}

#[test]
fn the_postgres_catalogue_keeps_runs_and_counters_across_reopening() {
    let pg = Postgres::start();
    let url = pg.new_database("catalogue");
    let dir = tempfile::tempdir().expect("tempdir");
    let data = dir.path().to_path_buf();
    check_backend(&|| Store::open(&Database::Postgres(url.clone()), &data).expect("open postgres"));
    // Nothing of the catalogue is in the data directory.
    assert!(!data.join("telar.db").exists());
}

#[test]
fn a_catalogue_from_a_newer_telar_is_refused_and_a_bad_url_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("newer.db");
    let db = Database::Sqlite(path.clone());
    drop(Store::open(&db, dir.path()).expect("open"));
    // A later schema version, as a newer telar would have left.
    bump_schema(&path);
    let e = Store::open(&db, dir.path())
        .expect_err("newer schema")
        .to_string();
    assert!(e.contains("newer"), "{e}");

    let e = Database::parse("mysql://root:hunter2@db/x")
        .expect_err("mysql")
        .to_string();
    assert!(e.contains("postgres://") && !e.contains("hunter2"), "{e}");
    let gone = Store::open(
        &Database::Postgres("postgres://telar@127.0.0.1:1/none".into()),
        dir.path(),
    )
    .expect_err("no server on port 1")
    .to_string();
    assert!(gone.starts_with("postgres:"), "{gone}");
}

/// Record schema version 999 in an SQLite catalogue.
fn bump_schema(path: &std::path::Path) {
    let conn = rusqlite::Connection::open(path).expect("open");
    conn.execute(
        "INSERT INTO schema_migrations (version, applied) VALUES (999, 'future')",
        [],
    )
    .expect("insert");
}
