//! A checkpoint file: a simulation's snapshot (`cloth::checkpoint`) with
//! what is needed to trust it and to place it.
//!
//! ```text
//! "telar-ckpt\n"           11 bytes, the file's kind
//! version                  u32, little-endian (VERSION)
//! header length, header    u32, then that many bytes of JSON (CheckpointHeader)
//! body length, body        u64, then the snapshot's bytes
//! CRC-32                   u32, of every byte before it
//! ```
//!
//! A file that is short, of another kind or version, or whose checksum
//! does not match is refused with what is wrong; the header alone can be
//! read without the body (to list checkpoints).

use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};

const MAGIC: &[u8; 11] = b"telar-ckpt\n";
/// The layout above, and the snapshot's sections. A change to either is a
/// new version; older files are refused, never misread.
pub const VERSION: u32 = 1;
/// A header is small; more than this is a damaged file.
const MAX_HEADER: u32 = 64 * 1024;

/// Where a checkpoint stands in its session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointHeader {
    /// Steps taken.
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Frames the session had published.
    pub frames: u64,
    /// Controls it had applied (lines of its control log).
    pub controls: u64,
    /// Taken just after a frame was published (periodic checkpoints), not
    /// in the middle of one (at a stop).
    pub at_frame: bool,
    /// A hash of the spec it is of, to refuse it for another.
    pub spec_hash: String,
    /// When it was written (RFC 3339).
    pub written: String,
}

/// A checkpoint file's bytes.
pub fn encode(header: &CheckpointHeader, body: &[u8]) -> Vec<u8> {
    let json = serde_json::to_vec(header).unwrap_or_default();
    let mut out = Vec::with_capacity(MAGIC.len() + 20 + json.len() + body.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fn header_of(bytes: &[u8]) -> Result<(CheckpointHeader, usize), String> {
    let short = || format!("ends after {} bytes, before its header's end", bytes.len());
    if bytes.len() < MAGIC.len() + 8 {
        return Err(short());
    }
    if &bytes[..MAGIC.len()] != MAGIC {
        return Err("is not a telar checkpoint".into());
    }
    let word =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let version = word(MAGIC.len());
    if version != VERSION {
        return Err(format!(
            "is a checkpoint of version {version}; this telar reads version {VERSION}"
        ));
    }
    let len = word(MAGIC.len() + 4);
    if len > MAX_HEADER {
        return Err(format!(
            "has a header of {len} bytes, more than {MAX_HEADER}"
        ));
    }
    let start = MAGIC.len() + 8;
    let end = start + len as usize;
    let json = bytes.get(start..end).ok_or_else(short)?;
    let header = serde_json::from_slice(json).map_err(|e| format!("has a bad header: {e}"))?;
    Ok((header, end))
}

/// The header and the snapshot of a whole checkpoint file's bytes.
pub fn decode(bytes: &[u8]) -> Result<(CheckpointHeader, &[u8]), String> {
    let (header, at) = header_of(bytes)?;
    let rest = &bytes[at..];
    if rest.len() < 12 {
        return Err(format!("ends after {} bytes, before its body", bytes.len()));
    }
    let len = u64::from_le_bytes(rest[..8].try_into().unwrap_or([0; 8]));
    if len != (rest.len() - 12) as u64 {
        return Err(format!(
            "has {} bytes of body where its length says {len}: it was cut short or added to",
            rest.len() - 12
        ));
    }
    let (covered, crc) = bytes.split_at(bytes.len() - 4);
    let want = u32::from_le_bytes(crc.try_into().unwrap_or([0; 4]));
    let got = crc32fast::hash(covered);
    if want != got {
        return Err(format!(
            "fails its checksum (CRC-32 {got:08x}, recorded {want:08x}): it is damaged"
        ));
    }
    Ok((header, &rest[8..rest.len() - 4]))
}

/// Read only the header of the checkpoint file at `path`.
pub fn read_header(path: &Path) -> Result<CheckpointHeader, String> {
    let mut f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut head = vec![0; MAGIC.len() + 8];
    f.read_exact(&mut head).map_err(|e| e.to_string())?;
    let len = u32::from_le_bytes(head[MAGIC.len() + 4..].try_into().unwrap_or([0; 4]));
    if len <= MAX_HEADER {
        let mut json = vec![0; len as usize];
        f.read_exact(&mut json).map_err(|e| e.to_string())?;
        head.extend_from_slice(&json);
    }
    header_of(&head).map(|(h, _)| h)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> CheckpointHeader {
        CheckpointHeader {
            step: 120,
            time: 0.12,
            frames: 4,
            controls: 2,
            at_frame: true,
            spec_hash: "00ff".into(),
            written: "2026-12-21T05:00:00Z".into(),
        }
    }

    #[test]
    fn a_file_reads_back_and_any_damage_is_named() {
        let body: Vec<u8> = (0..=255).collect();
        let bytes = encode(&header(), &body);
        let (h, b) = decode(&bytes).expect("whole");
        assert_eq!((h, b), (header(), &body[..]));

        let mut flipped = bytes.clone();
        flipped[bytes.len() - 40] ^= 1;
        assert!(decode(&flipped).expect_err("one bit").contains("checksum"));
        assert!(
            decode(&bytes[..bytes.len() - 1])
                .expect_err("short")
                .contains("cut short")
        );
        assert!(
            decode(&bytes[..20])
                .expect_err("very short")
                .contains("header")
        );
        let mut other = bytes.clone();
        other[MAGIC.len()] = 9;
        assert!(decode(&other).expect_err("version").contains("version 9"));
        assert!(decode(b"hello world, not a checkpoint").is_err());

        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("c.ckpt");
        std::fs::write(&path, &bytes).expect("write");
        assert_eq!(read_header(&path).expect("header"), header());
    }
}
