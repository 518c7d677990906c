//! `GET /metrics` after real requests and a running session: the HTTP
//! duration histogram labelled by route pattern (never by the path a
//! client sent) and by a bounded set of methods, the step duration
//! histogram filled by the worker, the build info, and per-session series
//! that go when their session does.

use std::collections::HashMap;
use std::time::Duration;

use crate::common;

/// Each sample line of the exposition: `name{labels}` to its value.
fn samples(text: &str) -> HashMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').expect("a sample is a name and a value");
            (k.to_string(), v.parse().expect("a number"))
        })
        .collect()
}

async fn scrape(client: &reqwest::Client, base: &str) -> (String, HashMap<String, f64>) {
    let r = client
        .get(format!("{base}/metrics"))
        .send()
        .await
        .expect("metrics");
    assert_eq!(r.status(), 200);
    let kind = r.headers()["content-type"]
        .to_str()
        .expect("ascii")
        .to_string();
    assert!(kind.starts_with("text/plain; version=0.0.4"), "{kind}");
    let text = r.text().await.expect("text");
    let s = samples(&text);
    (text, s)
}

/// The buckets of histogram `name` with these labels (`le` last), as
/// (bound, cumulative count), in the order the exposition gives them.
fn buckets(s: &HashMap<String, f64>, name: &str, labels: &str) -> Vec<(f64, f64)> {
    let prefix = format!("{name}_bucket{{{labels}");
    let mut b: Vec<(f64, f64)> = s
        .iter()
        .filter_map(|(k, v)| {
            let rest = k.strip_prefix(&prefix)?;
            let le = rest.split("le=\"").nth(1)?.split('"').next()?;
            let bound = if le == "+Inf" {
                f64::INFINITY
            } else {
                le.parse().ok()?
            };
            Some((bound, *v))
        })
        .collect();
    b.sort_by(|x, y| x.0.total_cmp(&y.0));
    b
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn requests_and_steps_are_measured_by_route_pattern_and_bounded_labels() {
    let server = common::serve_in_process(Default::default()).await;
    let base = format!("http://{}", server.addr);
    let client = reqwest::Client::new();
    let r = client
        .post(format!("{base}/api/v1/sessions"))
        .json(&common::tiny_session())
        .send()
        .await
        .expect("create");
    assert_eq!(r.status(), 201);
    let id = r.json::<serde_json::Value>().await.expect("json")["id"]
        .as_str()
        .expect("id")
        .to_string();
    let url = format!("{base}/api/v1/sessions/{id}");
    common::poll_json(&client, &url, Duration::from_secs(30), |v| {
        v["step"].as_u64() > Some(200)
    })
    .await;
    for _ in 0..3 {
        let r = client.get(&url).send().await.expect("get");
        assert_eq!(r.status(), 200);
    }
    let r = client
        .get(format!("{base}/api/v1/sessions/no-such-session"))
        .send()
        .await
        .expect("get");
    assert_eq!(r.status(), 404);
    let brew = reqwest::Method::from_bytes(b"BREW").expect("a method");
    let r = client.request(brew, &url).send().await.expect("brew");
    assert!(r.status().is_client_error(), "{}", r.status());

    let (text, s) = scrape(&client, &base).await;

    // One series for every session's GET, whatever its id.
    let get_ok = "http_request_method=\"GET\",http_response_status_code=\"200\",\
                  http_route=\"/api/v1/sessions/{id}\"";
    let n = s[&format!("http_server_request_duration_seconds_count{{{get_ok}}}")];
    assert!(n >= 4.0, "GET /api/v1/sessions/{{id}} counted {n} times");
    let not_found = "http_request_method=\"GET\",http_response_status_code=\"404\",\
                     http_route=\"/api/v1/sessions/{id}\"";
    assert_eq!(
        s[&format!("http_server_request_duration_seconds_count{{{not_found}}}")],
        1.0
    );
    for line in text.lines().filter(|l| l.contains(&id)) {
        assert!(
            line.starts_with("telar_steps_per_second{"),
            "the session's id labels only its own gauge: {line}"
        );
    }
    assert!(
        !text.contains("no-such-session"),
        "a client's path became a label"
    );
    assert!(!text.contains("BREW"), "a client's method became a label");
    assert!(
        text.contains("http_request_method=\"_OTHER\""),
        "an unknown method is counted as _OTHER"
    );
    // A histogram's buckets are cumulative and end at its count; its sum
    // is the total time, below the count times the largest finite bound.
    let b = buckets(&s, "http_server_request_duration_seconds", get_ok);
    assert_eq!(b.len(), 15, "14 bounds and +Inf: {b:?}");
    assert!(b.windows(2).all(|w| w[0].1 <= w[1].1), "{b:?}");
    assert_eq!(b.last().expect("+Inf").1, n);
    let sum = s[&format!("http_server_request_duration_seconds_sum{{{get_ok}}}")];
    assert!(sum > 0.0 && sum < n * 10.0, "sum {sum} of {n} requests");

    // The worker's steps: observed, each between 1 µs and a second.
    let steps = s["telar_step_duration_seconds_count"];
    assert!(steps >= 1.0, "steps observed: {steps}");
    let mean = s["telar_step_duration_seconds_sum"] / steps;
    assert!(mean > 1e-7 && mean < 1.0, "mean step {mean} s");
    let b = buckets(&s, "telar_step_duration_seconds", "");
    assert_eq!(b.len(), 22, "21 bounds and +Inf: {b:?}");
    assert_eq!(b.last().expect("+Inf").1, steps);

    assert_eq!(s["telar_sessions{status=\"running\"}"], 1.0);
    assert_eq!(s["telar_sessions_created_total"], 1.0);
    let info = s
        .iter()
        .find(|(k, _)| k.starts_with("telar_build_info{"))
        .expect("telar_build_info");
    assert_eq!(*info.1, 1.0);
    assert!(
        info.0
            .contains(&format!("version=\"{}\"", env!("CARGO_PKG_VERSION"))),
        "{}",
        info.0
    );

    // A deleted session's gauge goes with it.
    let r = client.delete(&url).send().await.expect("delete");
    assert!(r.status().is_success(), "{}", r.status());
    let (text, s) = scrape(&client, &base).await;
    assert!(!text.contains(&id), "{text}");
    assert_eq!(s["telar_sessions{status=\"running\"}"], 0.0);
}
