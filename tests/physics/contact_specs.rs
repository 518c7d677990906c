//! The contact options of the spec: accepted where right, refused by name
//! where wrong, and accepted inside the server's and the studies' bodies.

use serde_json::{Value, json};
use telar::cloth::Params;
use telar::cloth::SpecError;
use telar::io::json::parse_json;

fn base() -> Value {
    json!({
        "version": 1,
        "grid": { "nx": 6, "ny": 6, "spacing": 0.05, "orientation": "horizontal" },
        "particle_mass": 0.01,
        "springs": { "topology": 8, "stiffness": 500 },
        "integrator": { "method": "beeman", "dt": 0.0005 },
        "run": { "duration": 0.1, "record_interval": 0.01 }
    })
}

fn validate(change: impl FnOnce(&mut Value)) -> Result<Params, SpecError> {
    let mut spec = base();
    change(&mut spec);
    telar::io::json::spec_and_params(&spec.to_string()).map(|(_, p)| p)
}

/// The field and message of the first error, which must name `field` and
/// contain `words`.
fn refused(field: &str, words: &[&str], change: impl FnOnce(&mut Value)) {
    let e = validate(change).expect_err("refused");
    let hit = e.errors.iter().find(|f| f.field == field);
    let Some(hit) = hit else {
        panic!("expected an error at {field}, got: {e}");
    };
    for w in words {
        assert!(
            hit.message.contains(w),
            "{field}: {:?} lacks {w:?}",
            hit.message
        );
    }
}

#[test]
fn every_shape_with_its_fields_is_accepted() {
    let p = validate(|s| {
        s["obstacles"] = json!([
            { "shape": "plane", "point": [0, -1, 0], "normal": [0, 2, 0] },
            { "shape": "sphere", "center": [0, -0.5, 0], "radius": 0.2, "friction": 0.5 },
            { "shape": "box", "min": [0, -2, 0], "max": [1, -1.5, 1], "velocity": [0, 0.1, 0] },
            { "shape": "capsule", "a": [0, -1, 0], "b": [1, -1, 0], "radius": 0.05, "thickness": 0 }
        ]);
        s["self_collision"] = json!({ "thickness": 0.02, "stiffness": 100 });
    })
    .expect("valid");
    assert_eq!(p.contact.obstacles.len(), 4);
    assert!(p.contact.self_collision.is_some());
    // Defaults: thickness 0.01, friction 0.3; the normal is made unit.
    let plane = p.contact.obstacles[0];
    assert_eq!((plane.thickness, plane.friction), (0.01, 0.3));
    match plane.shape {
        telar::cloth::contact::obstacles::Shape::Plane { normal, .. } => {
            assert!((normal.norm() - 1.0).abs() < 1e-15);
        }
        other => panic!("expected a plane, got {other:?}"),
    }
    // No contact options: nothing to resolve.
    assert!(!validate(|_| {}).expect("valid").contact.is_active());
}

#[test]
fn bad_obstacles_are_refused_by_field() {
    let with = |o: Value| {
        move |s: &mut Value| {
            s["obstacles"] =
                json!([{ "shape": "plane", "point": [0, 0, 0], "normal": [0, 1, 0] }, o])
        }
    };
    refused(
        "obstacles[1].radius",
        &["greater than 0", "-1"],
        with(json!({ "shape": "sphere", "center": [0, 0, 0], "radius": -1 })),
    );
    refused(
        "obstacles[1].radius",
        &["required", "sphere"],
        with(json!({ "shape": "sphere", "center": [0, 0, 0] })),
    );
    refused(
        "obstacles[1].normal",
        &["not be zero"],
        with(json!({ "shape": "plane", "point": [0, 0, 0], "normal": [0, 0, 0] })),
    );
    refused(
        "obstacles[1].max[1]",
        &["above min[1]"],
        with(json!({ "shape": "box", "min": [0, 1, 0], "max": [1, 0, 1] })),
    );
    refused(
        "obstacles[1].center",
        &["not a field of a box"],
        with(json!({ "shape": "box", "min": [0, 0, 0], "max": [1, 1, 1], "center": [0, 0, 0] })),
    );
    refused(
        "obstacles[1].b",
        &["required", "capsule"],
        with(json!({ "shape": "capsule", "a": [0, 0, 0], "radius": 0.1 })),
    );
    refused(
        "obstacles[1].friction",
        &["0 or more"],
        with(json!({ "shape": "sphere", "center": [0, 0, 0], "radius": 1, "friction": -0.1 })),
    );
    refused(
        "obstacles[1].thickness",
        &["0 or more"],
        with(json!({ "shape": "sphere", "center": [0, 0, 0], "radius": 1, "thickness": -0.1 })),
    );
    refused(
        "obstacles[1].velocity[2]",
        &["within"],
        with(
            json!({ "shape": "sphere", "center": [0, 0, 0], "radius": 1, "velocity": [0, 0, 1e12] }),
        ),
    );
    // Unknown shapes and fields, and NaN (not JSON), are refused by the parser.
    let e = validate(with(json!({ "shape": "cone", "center": [0, 0, 0] }))).expect_err("refused");
    assert!(e.first().field.starts_with("obstacles[1]"), "{e}");
    let e = validate(with(
        json!({ "shape": "sphere", "centre": [0, 0, 0], "radius": 1 }),
    ))
    .expect_err("refused");
    assert!(e.first().field.contains("centre"), "{e}");
    let text = base().to_string().replace(
        "\"version\":1",
        "\"version\":1,\"obstacles\":[{\"shape\":\"sphere\",\"center\":[0,0,0],\"radius\":NaN}]",
    );
    let e = telar::io::json::spec_and_params(&text).expect_err("NaN refused");
    assert!(e.first().message.contains("NaN"), "{e}");
}

#[test]
fn bad_self_collision_is_refused_by_field() {
    let with = |v: Value| move |s: &mut Value| s["self_collision"] = v;
    refused(
        "self_collision.thickness",
        &["greater than 0"],
        with(json!({ "thickness": 0, "stiffness": 10 })),
    );
    refused(
        "self_collision.thickness",
        &["grid.spacing"],
        with(json!({ "thickness": 0.06, "stiffness": 10 })),
    );
    refused(
        "self_collision.stiffness",
        &["particle_mass / (2 dt^2)"],
        with(json!({ "thickness": 0.02, "stiffness": 1e6 })),
    );
}

#[test]
fn a_spec_with_obstacles_is_accepted_inside_a_session_body_and_a_study() {
    let mut spec = base();
    spec["obstacles"] = json!([{ "shape": "sphere", "center": [0, -0.5, 0], "radius": 0.2 }]);
    let body = json!({ "spec": spec.clone(), "mode": "batch" }).to_string();
    let req: telar::session::CreateRequest = parse_json(&body, "body").expect("session body");
    assert_eq!(req.spec.obstacles.len(), 1);
    let study = json!({ "version": 1, "name": "drop", "base": spec }).to_string();
    let s = telar::study::study_spec::parse(&study).expect("study");
    assert_eq!(s.base.obstacles.len(), 1);
    // Other arrays still may not hold objects.
    let bad = json!({ "spec": { "pins": { "points": [{ "i": 0 }] } } }).to_string();
    let e = parse_json::<telar::session::CreateRequest>(&bad, "body").expect_err("refused");
    assert_eq!(e.first().field, "spec.pins.points");
}
