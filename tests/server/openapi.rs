//! `api/openapi.yaml` against the router: the same (method, path)
//! operations, an error answer in the shared `Error` shape on every
//! operation but health and metrics, and OpenAPI 3.1.

use std::collections::BTreeSet;

use serde_yaml_ng::Value;

const SPEC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml");
const ERROR_SCHEMA: &str = "#/components/schemas/Error";
const METHODS: [&str; 8] = [
    "get", "put", "post", "delete", "options", "head", "patch", "trace",
];
/// Operations that answer no error of their own (health and metrics).
const NO_ERROR_SHAPE: [&str; 5] = ["/", "/healthz", "/readyz", "/metrics", "/api/v1/replica"];

fn document() -> Value {
    let text = std::fs::read_to_string(SPEC).unwrap_or_else(|e| panic!("cannot read {SPEC}: {e}"));
    serde_yaml_ng::from_str(&text).unwrap_or_else(|e| panic!("{SPEC} is not YAML: {e}"))
}

/// A mapping key (a response code may be written as a number) as text.
fn key(k: &Value) -> String {
    match k {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        other => panic!("unexpected mapping key {other:?}"),
    }
}

/// Follow a local `$ref` (`#/a/b/c`) from the document root.
fn resolve<'a>(doc: &'a Value, v: &'a Value) -> &'a Value {
    let mut v = v;
    for _ in 0..16 {
        let Some(r) = v.get("$ref").and_then(Value::as_str) else {
            return v;
        };
        let pointer = r
            .strip_prefix("#/")
            .unwrap_or_else(|| panic!("only local references are expected, got {r}"));
        v = pointer.split('/').fold(doc, |at, part| {
            at.get(part)
                .unwrap_or_else(|| panic!("{r} points at nothing"))
        });
    }
    panic!("a $ref chain longer than 16 links")
}

/// (method, path) of every operation in the document.
fn operations(doc: &Value) -> Vec<(String, String, &Value)> {
    let paths = doc
        .get("paths")
        .and_then(Value::as_mapping)
        .expect("the document has `paths`");
    let mut out = Vec::new();
    for (path, item) in paths {
        let path = key(path);
        let item = item
            .as_mapping()
            .unwrap_or_else(|| panic!("{path} is not a mapping"));
        for (method, op) in item {
            let method = key(method);
            if METHODS.contains(&method.as_str()) {
                out.push((method, path.clone(), op));
            }
        }
    }
    out
}

#[test]
fn the_document_is_openapi_3_1() {
    let doc = document();
    let version = doc
        .get("openapi")
        .and_then(Value::as_str)
        .expect("`openapi` is a string");
    assert!(
        version.starts_with("3.1."),
        "`openapi` must be 3.1.x, got {version:?}"
    );
    let error = doc
        .get("components")
        .and_then(|c| c.get("schemas"))
        .and_then(|s| s.get("Error"))
        .expect("components.schemas.Error exists");
    let inner = error
        .get("properties")
        .and_then(|p| p.get("error"))
        .and_then(|e| e.get("properties"))
        .expect("Error has properties.error.properties");
    for field in ["code", "message", "field"] {
        assert!(
            inner.get(field).is_some(),
            "Error.error lacks the property {field:?}"
        );
    }
}

#[test]
fn the_document_has_exactly_the_routers_operations() {
    let doc = document();
    let documented: BTreeSet<(String, String)> = operations(&doc)
        .into_iter()
        .map(|(m, p, _)| (m, p))
        .collect();
    let routed: BTreeSet<(String, String)> = telar::server::route_table()
        .into_iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    let show = |set: Vec<&(String, String)>| {
        set.iter()
            .map(|(m, p)| format!("  {} {p}", m.to_uppercase()))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let undocumented: Vec<_> = routed.difference(&documented).collect();
    let unrouted: Vec<_> = documented.difference(&routed).collect();
    assert!(
        undocumented.is_empty() && unrouted.is_empty(),
        "api/openapi.yaml and route_table() differ\nin the router, not in api/openapi.yaml:\n{}\nin api/openapi.yaml, not in the router:\n{}",
        show(undocumented),
        show(unrouted)
    );
}

#[test]
fn every_operation_but_health_documents_an_error_answer() {
    let doc = document();
    let mut missing = Vec::new();
    for (method, path, op) in operations(&doc) {
        if NO_ERROR_SHAPE.contains(&path.as_str()) {
            continue;
        }
        let responses = op
            .get("responses")
            .and_then(Value::as_mapping)
            .unwrap_or_else(|| panic!("{method} {path} has no responses"));
        let has_error = responses.iter().any(|(code, response)| {
            if !key(code).starts_with('4') {
                return false;
            }
            let response = resolve(&doc, response);
            response
                .get("content")
                .and_then(Value::as_mapping)
                .is_some_and(|content| {
                    content.values().any(|media| {
                        media
                            .get("schema")
                            .and_then(|s| s.get("$ref"))
                            .and_then(Value::as_str)
                            == Some(ERROR_SCHEMA)
                    })
                })
        });
        if !has_error {
            missing.push(format!("  {} {path}", method.to_uppercase()));
        }
    }
    assert!(
        missing.is_empty(),
        "operations without a 4xx response whose schema is {ERROR_SCHEMA}:\n{}",
        missing.join("\n")
    );
}

#[test]
fn every_path_parameter_is_declared() {
    let doc = document();
    let mut problems = Vec::new();
    let paths = doc
        .get("paths")
        .and_then(Value::as_mapping)
        .expect("the document has `paths`");
    for (path, item) in paths {
        let path = key(path);
        let in_path: BTreeSet<String> = path
            .split('/')
            .filter_map(|s| s.strip_prefix('{').and_then(|s| s.strip_suffix('}')))
            .map(str::to_string)
            .collect();
        let declared_at = |v: &Value| -> BTreeSet<String> {
            v.get("parameters")
                .and_then(Value::as_sequence)
                .map(|ps| {
                    ps.iter()
                        .map(|p| resolve(&doc, p))
                        .filter(|p| p.get("in").and_then(Value::as_str) == Some("path"))
                        .filter_map(|p| p.get("name").and_then(Value::as_str))
                        .map(str::to_string)
                        .collect()
                })
                .unwrap_or_default()
        };
        let shared = declared_at(item);
        for (method, op) in item.as_mapping().into_iter().flatten() {
            let method = key(method);
            if !METHODS.contains(&method.as_str()) {
                continue;
            }
            let declared: BTreeSet<String> = shared.union(&declared_at(op)).cloned().collect();
            if declared != in_path {
                problems.push(format!(
                    "  {} {path}: in the path {in_path:?}, declared {declared:?}",
                    method.to_uppercase()
                ));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "path parameters that do not match their path:\n{}",
        problems.join("\n")
    );
}

/// With `--auth tokens` every route under `/api/v1` but the replica's
/// name needs the bearer token: the document says so (the scheme, the
/// default security, `security: []` on the open routes) and gives each
/// such operation its 401, 403 and 429.
#[test]
fn the_security_scheme_and_every_401_403_429_are_declared() {
    let doc = document();
    let scheme = &doc["components"]["securitySchemes"]["bearerAuth"];
    assert_eq!(scheme["type"].as_str(), Some("http"), "{scheme:?}");
    assert_eq!(scheme["scheme"].as_str(), Some("bearer"), "{scheme:?}");
    let global = doc["security"].as_sequence().expect("a default security");
    assert!(
        global.iter().any(|s| s.get("bearerAuth").is_some()),
        "{global:?}"
    );
    let mut missing = Vec::new();
    for (method, path, op) in operations(&doc) {
        let open = !path.starts_with("/api/") || path == "/api/v1/replica";
        let declares_open = op
            .get("security")
            .and_then(Value::as_sequence)
            .is_some_and(|s| s.is_empty());
        if open {
            if !declares_open {
                missing.push(format!("{method} {path}: security: [] (it needs no token)"));
            }
            continue;
        }
        let responses = op
            .get("responses")
            .and_then(Value::as_mapping)
            .expect("responses");
        for code in ["401", "403", "429"] {
            if !responses.iter().any(|(k, _)| key(k) == code) {
                missing.push(format!("{method} {path}: {code}"));
            }
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}
