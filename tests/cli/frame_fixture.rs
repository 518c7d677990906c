//! The binary frames that the viewer's decoder (`static/frame_codec.js`) is
//! tested against (`tests/e2e/frame_codec.test.mjs`), written here with
//! `io::frame_codec`: `tests/e2e/fixtures/frames.json` holds each frame's
//! bytes (hex) and the values it was made from, and frames the decoder must
//! refuse. The file is committed, so that the node test needs no cargo;
//! this test fails when it is not what the codec writes now. To rewrite it:
//!
//! ```text
//! TELAR_UPDATE_FIXTURES=1 cargo test --test cli frame_fixture::
//! ```

use serde_json::{Value, json};
use telar::io::frame_codec::{self, HEADER_LEN, POSITIONS, STRAIN_ENERGY};

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/e2e/fixtures/frames.json"
);

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Values that f32 holds exactly, and some it rounds (0.1, 1/3), negative,
/// tiny and huge ones.
fn values(n: usize, seed: f32) -> Vec<f32> {
    let special = [
        0.0,
        -0.0,
        0.1,
        -1.25,
        1.0 / 3.0,
        1e-30,
        -3.4e38,
        f32::MIN_POSITIVE,
        f32::EPSILON,
        1.5e7,
    ];
    (0..n)
        .map(|k| special[k % special.len()] + seed * k as f32)
        .collect()
}

struct Case {
    name: &'static str,
    step: u64,
    time: f64,
    n: usize,
    fields: u16,
}

const CASES: &[Case] = &[
    Case {
        name: "both fields",
        step: 12,
        time: 0.012,
        n: 5,
        fields: POSITIONS | STRAIN_ENERGY,
    },
    Case {
        name: "positions only, a step above 2^32",
        step: (1 << 40) + 3,
        time: 1234.5678,
        n: 4,
        fields: POSITIONS,
    },
    Case {
        name: "strain energy only",
        step: 7,
        time: 1e-5,
        n: 3,
        fields: STRAIN_ENERGY,
    },
    Case {
        name: "no particles",
        step: 0,
        time: 0.0,
        n: 0,
        fields: POSITIONS | STRAIN_ENERGY,
    },
    Case {
        name: "the largest step a Number holds exactly",
        step: (1 << 53) - 1,
        time: -0.5,
        n: 1,
        fields: POSITIONS | STRAIN_ENERGY,
    },
];

fn fixture() -> Value {
    let mut frames = Vec::new();
    let mut both = Vec::new();
    for c in CASES {
        let positions = values(3 * c.n, 0.5);
        let strain = values(c.n, 0.125);
        let bytes = frame_codec::encode(c.step, c.time, &positions, &strain, c.fields);
        // The codec itself reads back what it wrote.
        let d = frame_codec::decode(&bytes).expect("decodes");
        assert_eq!((d.step, d.time, d.count), (c.step, c.time, c.n));
        if c.fields == POSITIONS | STRAIN_ENERGY && c.n > 0 {
            both = bytes.clone();
        }
        frames.push(json!({
            "name": c.name,
            "hex": hex(&bytes),
            "fields": c.fields,
            "step": c.step,
            "time": c.time,
            "count": c.n,
            "positions": d.positions,
            "strain_energy": d.strain_energy,
        }));
    }
    // Frames to refuse, each one change away from a good one.
    let mut invalid = Vec::new();
    let mut bad = |name: &str, bytes: Vec<u8>| {
        let error = frame_codec::decode(&bytes).expect_err(name);
        invalid.push(json!({ "name": name, "hex": hex(&bytes), "rust_error": error }));
    };
    bad("shorter than the header", both[..HEADER_LEN - 1].to_vec());
    bad("the last byte missing", both[..both.len() - 1].to_vec());
    bad("a byte too many", [&both[..], &[0]].concat());
    let mut magic = both.clone();
    magic[0] = b'X';
    bad("wrong magic", magic);
    let mut version = both.clone();
    version[4] = 2;
    bad("version 2", version);
    let mut reserved = both.clone();
    reserved[6] |= 4;
    bad("a reserved field bit", reserved);
    let mut more = both.clone();
    more[24] += 1;
    bad("a count one above its arrays", more);
    json!({
        "about": "Written by tests/cli/frame_fixture.rs with io::frame_codec; rewrite with TELAR_UPDATE_FIXTURES=1 cargo test --test cli frame_fixture::",
        "header_bytes": HEADER_LEN,
        "frames": frames,
        "invalid": invalid,
    })
}

#[test]
fn the_viewer_decoder_fixture_is_what_the_codec_writes() {
    let want = serde_json::to_string_pretty(&fixture()).expect("json") + "\n";
    if std::env::var_os("TELAR_UPDATE_FIXTURES").is_some() {
        std::fs::write(FIXTURE, &want).expect("write the fixture");
        return;
    }
    let have = std::fs::read_to_string(FIXTURE).unwrap_or_default();
    assert!(
        have == want,
        "{FIXTURE} is not what io::frame_codec writes now; rewrite it with \
         TELAR_UPDATE_FIXTURES=1 cargo test --test cli frame_fixture:: (and rerun \
         tests/e2e/frame_codec.test.mjs)"
    );
}
