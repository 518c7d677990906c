//! The binary frame of the WebSocket stream (`api/stream.md`), little-endian:
//!
//! ```text
//! offset size  field
//!  0      4    magic "TLRF"
//!  4      2    version (1)
//!  6      2    fields: bit 0 positions, bit 1 strain energy
//!  8      8    step (u64)
//! 16      8    time, s (f64)
//! 24      4    particle count n (u32)
//! 28   12 n    positions x, y, z per particle (f32), if bit 0
//!  .    4 n    strain energy per particle, J (f32), if bit 1
//! ```

/// First four bytes of every frame.
pub const MAGIC: &[u8; 4] = b"TLRF";
/// Frame format version.
pub const VERSION: u16 = 1;
/// Header length in bytes.
pub const HEADER_LEN: usize = 28;
/// Field bit: positions.
pub const POSITIONS: u16 = 1;
/// Field bit: per-particle strain energy.
pub const STRAIN_ENERGY: u16 = 2;

/// Encode a frame with the chosen fields.
pub fn encode(step: u64, time: f64, positions: &[f32], strain: &[f32], fields: u16) -> Vec<u8> {
    let n = strain.len();
    let mut out = Vec::with_capacity(HEADER_LEN + 16 * n);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&fields.to_le_bytes());
    out.extend_from_slice(&step.to_le_bytes());
    out.extend_from_slice(&time.to_le_bytes());
    out.extend_from_slice(&(n as u32).to_le_bytes());
    if fields & POSITIONS != 0 {
        for v in positions {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    if fields & STRAIN_ENERGY != 0 {
        for v in strain {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// A decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    pub step: u64,
    pub time: f64,
    pub count: usize,
    pub positions: Option<Vec<f32>>,
    pub strain_energy: Option<Vec<f32>>,
}

/// Decode a frame; `Err` names what is wrong. A frame must be exactly as
/// long as its fields make it, with no reserved bit set (`api/stream.md`);
/// the viewer's decoder (`static/frame_codec.js`) takes and refuses the
/// same frames (`tests/cli/frame_fixture.rs`).
pub fn decode(bytes: &[u8]) -> Result<Decoded, String> {
    if bytes.len() < HEADER_LEN {
        return Err(format!(
            "frame of {} bytes is shorter than the header",
            bytes.len()
        ));
    }
    if &bytes[0..4] != MAGIC {
        return Err("bad magic".into());
    }
    let u16_at = |o: usize| u16::from_le_bytes([bytes[o], bytes[o + 1]]);
    let version = u16_at(4);
    if version != VERSION {
        return Err(format!("unknown frame version {version}"));
    }
    let fields = u16_at(6);
    if fields & !(POSITIONS | STRAIN_ENERGY) != 0 {
        return Err(format!("reserved field bits set: {fields:#06x}"));
    }
    let mut b8 = [0u8; 8];
    b8.copy_from_slice(&bytes[8..16]);
    let step = u64::from_le_bytes(b8);
    b8.copy_from_slice(&bytes[16..24]);
    let time = f64::from_le_bytes(b8);
    let count = u32::from_le_bytes([bytes[24], bytes[25], bytes[26], bytes[27]]) as usize;
    let mut at = HEADER_LEN;
    let mut take = |len: usize| -> Result<Vec<f32>, String> {
        let end = at + 4 * len;
        if bytes.len() < end {
            return Err(format!("frame ends at byte {} before {end}", bytes.len()));
        }
        let v = bytes[at..end]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        at = end;
        Ok(v)
    };
    let positions = if fields & POSITIONS != 0 {
        Some(take(3 * count)?)
    } else {
        None
    };
    let strain_energy = if fields & STRAIN_ENERGY != 0 {
        Some(take(count)?)
    } else {
        None
    };
    if bytes.len() != at {
        return Err(format!(
            "frame of {} bytes is longer than its {at} bytes of header and fields",
            bytes.len()
        ));
    }
    Ok(Decoded {
        step,
        time,
        count,
        positions,
        strain_energy,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_with_either_field_set() {
        let pos = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let strain = [0.5f32, 0.25];
        for fields in [POSITIONS, STRAIN_ENERGY, POSITIONS | STRAIN_ENERGY] {
            let bytes = encode(42, 0.125, &pos, &strain, fields);
            let d = decode(&bytes).expect("decodes");
            assert_eq!((d.step, d.time, d.count), (42, 0.125, 2));
            assert_eq!(d.positions.is_some(), fields & POSITIONS != 0);
            assert_eq!(d.strain_energy.is_some(), fields & STRAIN_ENERGY != 0);
            if let Some(p) = d.positions {
                assert_eq!(p, pos);
            }
        }
        assert!(decode(&encode(1, 0.0, &pos, &strain, POSITIONS)[..30]).is_err());
        assert!(decode(b"nope").is_err());
        let mut long = encode(1, 0.0, &pos, &strain, POSITIONS);
        long.push(0);
        assert!(decode(&long).is_err());
        let mut reserved = encode(1, 0.0, &pos, &strain, POSITIONS);
        reserved[6] |= 4;
        assert!(decode(&reserved).is_err());
    }
}
