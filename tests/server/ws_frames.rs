//! One frame, as each subscription gets it, from the real `telar serve`:
//! clients of the default subscription (all fields) get the same bytes, a
//! client of one field gets exactly that field's frame, and the values are
//! the session's own (`GET /frame`).

use crate::common;

use std::time::{Duration, Instant};

use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use telar::io::frame_codec::{self, POSITIONS, STRAIN_ENERGY};
use tokio_tungstenite::tungstenite::Message;

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

struct Killed(std::process::Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

async fn next(ws: &mut Ws, deadline: Instant) -> Message {
    let left = deadline.saturating_duration_since(Instant::now());
    tokio::time::timeout(left, ws.next())
        .await
        .expect("a message in time")
        .expect("stream open")
        .expect("a message")
}

fn json_of(m: &Message) -> Option<Value> {
    match m {
        Message::Text(t) => serde_json::from_str(t.as_str()).ok(),
        _ => None,
    }
}

/// What a client got of the frame at step 0: the binary message's bytes and
/// the `observables` message, each if it came, read until the `applied`
/// of the reset (which the worker sends after publishing the frame) and
/// `settle` more.
async fn frame_at_step_0(ws: &mut Ws) -> (Option<Vec<u8>>, Option<Value>) {
    let deadline = Instant::now() + Duration::from_secs(10);
    let (mut binary, mut observables) = (None, None);
    let mut applied = false;
    let settle = Duration::from_millis(300);
    loop {
        let msg = if applied {
            match tokio::time::timeout(settle, ws.next()).await {
                Ok(Some(Ok(m))) => m,
                _ => return (binary, observables),
            }
        } else {
            next(ws, deadline).await
        };
        match &msg {
            Message::Binary(b) => {
                let d = frame_codec::decode(b).expect("a valid frame");
                if d.step == 0 {
                    assert!(binary.is_none(), "one frame at step 0");
                    binary = Some(b.to_vec());
                }
            }
            m => {
                let Some(v) = json_of(m) else { continue };
                if v["type"] == "observables" && v["step"] == 0 {
                    assert!(observables.is_none(), "one observables message at step 0");
                    observables = Some(v);
                } else if v["type"] == "applied" && v["op"] == "reset" {
                    applied = true;
                }
            }
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_subscription_gets_the_frame_with_its_fields() {
    let data = tempfile::tempdir().expect("tempdir");
    let (child, base) = common::spawn_server(data.path());
    let _server = Killed(child);
    let addr = base.trim_start_matches("http://").to_string();
    let http = reqwest::Client::new();
    let spec = json!({
        "version": 1,
        "grid": { "nx": 5, "ny": 4, "spacing": 0.1, "orientation": "vertical" },
        "springs": { "topology": 8, "stiffness": 2000 },
        "damping": 0.5,
        "pins": { "preset": "top_corners" },
        "integrator": { "method": "beeman", "dt": 1e-3 }
    });
    let s: Value = http
        .post(format!("{base}/api/v1/sessions"))
        .json(&json!({ "spec": spec, "mode": "realtime", "fps": 60 }))
        .send()
        .await
        .expect("create")
        .json()
        .await
        .expect("json");
    let id = s["id"].as_str().expect("id").to_string();
    // Let it move (the frame at step 0 must differ from the one it had),
    // then pause it: from then on only the reset publishes a frame.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let s = common::get_json(&http, format!("{base}/api/v1/sessions/{id}")).await;
        if s["step"].as_u64().unwrap_or(0) > 20 {
            break;
        }
        assert!(Instant::now() < deadline, "the session steps");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let r = http
        .post(format!("{base}/api/v1/sessions/{id}/pause"))
        .send()
        .await
        .expect("pause");
    assert!(r.status().is_success(), "pause: {}", r.status());

    let subscriptions: [Option<&[&str]>; 5] = [
        None,
        None,
        Some(&["positions", "strain_energy", "observables"]),
        Some(&["positions"]),
        Some(&["strain_energy", "observables"]),
    ];
    let mut clients = Vec::new();
    for sub in subscriptions {
        let (mut ws, _) =
            tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/sessions/{id}/stream"))
                .await
                .expect("connect");
        if let Some(fields) = sub {
            let msg = json!({ "type": "subscribe", "fields": fields }).to_string();
            ws.send(Message::Text(msg.into())).await.expect("send");
            let deadline = Instant::now() + Duration::from_secs(10);
            loop {
                let m = next(&mut ws, deadline).await;
                if let Some(v) = json_of(&m)
                    && v["type"] == "subscribed"
                {
                    assert_eq!(v["fields"], json!(fields));
                    break;
                }
            }
        }
        clients.push(ws);
    }
    let r = http
        .post(format!("{base}/api/v1/sessions/{id}/reset"))
        .send()
        .await
        .expect("reset");
    assert!(r.status().is_success(), "reset: {}", r.status());
    let mut got = Vec::new();
    for ws in &mut clients {
        got.push(frame_at_step_0(ws).await);
    }

    // The session's own frame, for the values.
    let f = common::get_json(&http, format!("{base}/api/v1/sessions/{id}/frame")).await;
    assert_eq!(f["step"], 0, "still the reset's frame");
    let time = f["time"].as_f64().expect("time");
    let positions: Vec<f32> = f["positions"]
        .as_array()
        .expect("positions")
        .iter()
        .flat_map(|p| p.as_array().expect("[x, y, z]").clone())
        .map(|x| x.as_f64().expect("number") as f32)
        .collect();
    let strain: Vec<f32> = f["strain_energy"]
        .as_array()
        .expect("strain_energy")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect();
    assert_eq!((positions.len(), strain.len()), (60, 20));
    let want = |fields| frame_codec::encode(0, time, &positions, &strain, fields);

    let all = want(POSITIONS | STRAIN_ENERGY);
    for (k, (binary, _)) in got.iter().take(3).enumerate() {
        assert_eq!(binary.as_deref(), Some(&all[..]), "client {k}: both fields");
    }
    assert_eq!(
        got[3].0.as_deref(),
        Some(&want(POSITIONS)[..]),
        "positions only"
    );
    assert_eq!(
        got[4].0.as_deref(),
        Some(&want(STRAIN_ENERGY)[..]),
        "strain only"
    );

    let obs = got[0].1.clone().expect("observables for the default");
    assert_eq!(obs["type"], "observables");
    assert_eq!(obs["time"], f["observables"]["time"]);
    assert_eq!(obs["kinetic"], f["observables"]["kinetic"]);
    for k in [1, 2, 4] {
        assert_eq!(
            got[k].1.as_ref(),
            Some(&obs),
            "client {k}: the same observables"
        );
    }
    assert_eq!(got[3].1, None, "no observables for positions only");
}
