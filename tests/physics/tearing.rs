//! Tearing: a cloth pulled apart by its two opposite edges tears; broken
//! springs leave the forces, the triangles follow, the stream says so.

use crate::common;

use std::time::{Duration, Instant};

use common::{blank, serve_in_process, sim};
use futures_util::{SinkExt, StreamExt};
use nalgebra::Vector3;
use serde_json::{Value, json};
use telar::cloth::spec::{ClothSpec, Orientation, PinPreset, TearingSpec};
use telar::cloth::state::Field3;
use telar::session::Limits;
use tokio_tungstenite::tungstenite::Message;

const N: u32 = 8;
/// How far the right edge is pulled, m.
const PULL: f64 = 1.0;

/// An 8 x 8 flat cloth without gravity, its left edge pinned, breaking at
/// 30% strain; its right edge is then dragged away.
fn tearable() -> ClothSpec {
    tearable_of(N)
}

/// [`tearable`] with `n` x `n` particles.
fn tearable_of(n: u32) -> ClothSpec {
    let mut s = blank(n, n, Orientation::Horizontal);
    s.springs.stiffness = 1000.0;
    s.damping = 1.0;
    s.pins.preset = PinPreset::LeftEdge;
    s.integrator.dt = 1e-3;
    s.run.duration = 10.0;
    s.tearing = Some(TearingSpec {
        strain: 0.3,
        structural: None,
        shear: None,
        bend: None,
    });
    s
}

#[test]
fn pulling_two_edges_apart_tears_the_cloth() {
    let mut sim = sim(&tearable(), 1);
    let (springs, triangles) = (sim.mesh().springs.len(), sim.triangles().len());
    let n = N as usize;
    for j in 0..n {
        let p = j * n + n - 1;
        let target = sim.state().x.get(p) + Vector3::new(PULL, 0.0, 0.0);
        sim.drag(p, target);
    }
    let mut generations = 0;
    for _ in 0..50 {
        let before = sim.topology_generation();
        sim.advance(10).expect("tearing does not diverge");
        generations += (sim.topology_generation() != before) as u32;
        let o = sim.observe();
        assert!(o.values().iter().all(|v| v.is_finite()), "{o:?}");
        assert!(sim.state().x.flat().iter().all(|c| c.is_finite()));
    }
    let broken = sim.broken_springs();
    let o = sim.observe();
    eprintln!(
        "broken {broken} of {springs} springs, {} of {triangles} triangles left, {generations} tears",
        sim.triangles().len()
    );
    assert!(broken > 0 && broken < springs);
    assert_eq!(o.broken_springs as usize, broken);
    assert!(sim.triangles().len() < triangles);
    // The cloth came apart: the right edge reached its targets, far past
    // what the intact cloth could stretch to (30% of its width).
    let right = sim.state().x.get(n - 1).x;
    assert!(right > 1.3 * 0.1 * (n - 1) as f64 + 0.2, "{right}");
    assert!(
        o.max_strain <= 0.3 + 0.3,
        "intact springs stay near the threshold: {o:?}"
    );
}

/// Accelerations from the intact springs of the mesh's list, summed by hand.
fn reference(sim: &telar::cloth::Simulation) -> Field3 {
    let (mesh, f, x) = (sim.mesh(), sim.forces(), &sim.state().x);
    let sp = &mesh.springs;
    let mut a = Field3::zeros(mesh.nx, mesh.ny);
    for s in (0..sp.len()).filter(|&s| f.is_alive(s)) {
        let (p, q) = (sp.a[s] as usize, sp.b[s] as usize);
        let d = x.get(q) - x.get(p);
        let l = d.norm();
        let force = d * (sp.k[s] * (l - sp.rest[s]) / l);
        a.set(p, a.get(p) + force);
        a.set(q, a.get(q) - force);
    }
    for p in 0..mesh.particles() {
        a.set(p, a.get(p) * f.inv_mass()[p]);
    }
    a
}

/// On a grid that splits across threads (70 x 70 = 4900 particles).
#[test]
fn broken_springs_pull_no_more_on_one_or_two_threads() {
    const BIG: u32 = 70;
    let mut s = tearable_of(BIG);
    s.damping = 0.0;
    for threads in [1, 2] {
        let mut sim = sim(&s, threads);
        assert_eq!(sim.threads(), threads, "the grid splits");
        let n = BIG as usize;
        for j in 0..n {
            let p = j * n + n - 1;
            sim.drag(p, sim.state().x.get(p) + Vector3::new(PULL, 0.0, 0.0));
        }
        sim.advance(150).expect("runs");
        assert!(sim.broken_springs() > 0);
        let mut forces = sim.forces().clone();
        forces.handles.clear();
        let mut a = Field3::zeros(sim.mesh().nx, sim.mesh().ny);
        forces.accelerations(&sim.state().x, &sim.state().v, &mut a);
        let want = reference(&sim);
        for p in 0..sim.mesh().particles() {
            let err = (a.get(p) - want.get(p)).norm();
            assert!(
                err < 1e-9 * (1.0 + want.get(p).norm()),
                "particle {p}: {err:e}"
            );
        }
    }
}

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// The next text message of type `kind`, skipping others.
async fn next_of(ws: &mut Ws, kind: &str, limit: Duration) -> Value {
    let deadline = Instant::now() + limit;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let msg = tokio::time::timeout(left, ws.next())
            .await
            .unwrap_or_else(|_| panic!("a {kind} message in time"))
            .expect("stream open")
            .expect("a message");
        if let Message::Text(t) = msg
            && let Ok(v) = serde_json::from_str::<Value>(t.as_str())
            && v["type"] == kind
        {
            return v;
        }
    }
}

async fn hello(addr: std::net::SocketAddr, id: &str) -> (Ws, Value) {
    let url = format!("ws://{addr}/api/v1/sessions/{id}/stream");
    let (mut ws, _) = tokio_tungstenite::connect_async(url)
        .await
        .expect("connect");
    let hello = next_of(&mut ws, "hello", Duration::from_secs(5)).await;
    (ws, hello)
}

async fn control(ws: &mut Ws, control: Value) {
    ws.send(Message::Text(
        json!({ "type": "control", "control": control })
            .to_string()
            .into(),
    ))
    .await
    .expect("send");
    next_of(ws, "ack", Duration::from_secs(5)).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_tear_reaches_the_stream_and_frames_keep_coming_until_a_reset_mends_it() {
    let server = serve_in_process(Limits::default()).await;
    let spec = serde_json::to_value(tearable()).expect("spec json");
    let r = reqwest::Client::new()
        .post(format!("http://{}/api/v1/sessions", server.addr))
        .json(&json!({ "spec": spec, "mode": "realtime", "speed": 1.0, "fps": 30 }))
        .send()
        .await
        .expect("post");
    assert_eq!(r.status(), 201);
    let s: Value = r.json().await.expect("json");
    let id = s["id"].as_str().expect("id").to_string();
    let (mut ws, first) = hello(server.addr, &id).await;
    let whole = 2 * (N as usize - 1) * (N as usize - 1) * 3;
    assert_eq!(first["triangles"].as_array().map(Vec::len), Some(whole));
    assert_eq!(first["broken_springs"], 0);
    let n = N as usize;
    for j in 0..n {
        let target = [0.1 * (n - 1) as f64 + PULL, 0.0, 0.1 * j as f64];
        control(
            &mut ws,
            json!({ "op": "drag", "i": n - 1, "j": j, "target": target }),
        )
        .await;
    }
    let torn = next_of(&mut ws, "topology", Duration::from_secs(20)).await;
    let left = torn["triangles"].as_array().expect("triangles").len();
    assert!(left < whole && left % 3 == 0, "{left}");
    assert!(torn["broken_springs"].as_u64() > Some(0), "{torn}");
    // Frames keep coming after the tear, with finite observables.
    let torn_at = torn["step"].as_u64().expect("step");
    let mut after = 0;
    while after < 3 {
        let o = next_of(&mut ws, "observables", Duration::from_secs(10)).await;
        if o["step"].as_u64() > Some(torn_at) {
            after += 1;
            assert!(o["broken_springs"].as_u64() > Some(0), "{o}");
            for (k, v) in o.as_object().expect("object") {
                if let Some(x) = v.as_f64() {
                    assert!(x.is_finite(), "{k} = {x}");
                }
            }
        }
    }
    // A client that joins now gets the torn mesh in its hello.
    let (_late, joined) = hello(server.addr, &id).await;
    let now = joined["triangles"].as_array().expect("triangles").len();
    assert!(now < whole, "{now}");
    assert!(joined["broken_springs"].as_u64() > Some(0));
    // A reset mends it.
    control(&mut ws, json!({ "op": "reset" })).await;
    loop {
        let t = next_of(&mut ws, "topology", Duration::from_secs(10)).await;
        if t["broken_springs"] == 0 {
            assert_eq!(t["triangles"].as_array().map(Vec::len), Some(whole));
            break;
        }
    }
}

/// `examples/tear.json` (a curtain hung by its top edge that breaks at 40%
/// strain) hangs whole under its own weight, released from rest with its
/// overshoot, and tears when a bottom corner is pulled down, as
/// `docs/spec.md` says: drag a corner to tear it.
#[test]
fn the_tear_example_hangs_whole_and_tears_only_when_pulled() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/tear.json"))
        .expect("examples/tear.json");
    let (spec, params) = telar::io::json::spec_and_params(&text).expect("a valid example");
    let dt = spec.integrator.dt;
    let mut sim = telar::cloth::Simulation::new(params, 1);
    let mut worst = 0.0f64;
    for _ in 0..40 {
        sim.advance((0.1 / dt).round() as u64).expect("hangs");
        worst = worst.max(sim.observe().max_strain);
    }
    eprintln!("largest strain while hanging: {worst:.3}");
    assert_eq!(sim.broken_springs(), 0, "4 s of hanging break nothing");
    assert!(
        worst < 0.4,
        "largest strain {worst} stays under the tearing strain"
    );
    // Pull a bottom corner (the lowest particle, leftmost) 1 m down.
    let x = &sim.state().x;
    let corner = (0..sim.mesh().particles())
        .min_by(|&a, &b| {
            let (pa, pb) = (x.get(a), x.get(b));
            (pa.y, pa.x).partial_cmp(&(pb.y, pb.x)).expect("finite")
        })
        .expect("particles");
    let target = sim.state().x.get(corner) + Vector3::new(0.0, -1.0, 0.0);
    sim.drag(corner, target);
    sim.advance((2.0 / dt).round() as u64)
        .expect("tears without diverging");
    assert!(sim.broken_springs() > 0, "the pull tears it");
}
