//! Extended XYZ trajectories that OVITO and ASE read.
//!
//! Each frame: the particle count, a comment line declaring the columns and
//! the time, then one line per particle:
//!
//! ```text
//! 225
//! Properties=species:S:1:pos:R:3:velo:R:3:strain_energy:R:1:pinned:I:1 Time=0.01 Step=1000 pbc="F F F"
//! X 0 -0.1 0 0 0 0 0.0012 1
//! ```
//!
//! Species is `X` (ASE's dummy element). The per-particle elastic energy is
//! `strain_energy`, never `energy`, which ASE reserves for the total. A
//! frame is formatted in memory and written with one call, so a file holds
//! whole frames only, even when a run stops on an error.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{self, Write};
use std::path::Path;

use crate::cloth::state::State;

/// The column declaration of every frame.
pub const PROPERTIES: &str = "Properties=species:S:1:pos:R:3:velo:R:3:strain_energy:R:1:pinned:I:1";

/// Appends frames to a trajectory file.
#[derive(Debug)]
pub struct XyzWriter {
    file: File,
    buf: String,
    frames: u64,
}

impl XyzWriter {
    /// Create (truncate) the file.
    pub fn create(path: &Path) -> io::Result<Self> {
        Ok(Self {
            file: File::create(path)?,
            buf: String::new(),
            frames: 0,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Append one frame.
    pub fn write_frame(
        &mut self,
        step: u64,
        time: f64,
        state: &State,
        strain_energy: &[f64],
        pinned: &[bool],
    ) -> io::Result<()> {
        self.buf.clear();
        format_frame(&mut self.buf, step, time, state, strain_energy, pinned);
        self.file.write_all(self.buf.as_bytes())?;
        self.frames += 1;
        Ok(())
    }

    /// Flush to disk.
    pub fn finish(self) -> io::Result<()> {
        self.file.sync_all()
    }
}

/// Format one frame into `out`.
pub fn format_frame(
    out: &mut String,
    step: u64,
    time: f64,
    state: &State,
    strain_energy: &[f64],
    pinned: &[bool],
) {
    let n = state.x.len();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "{n}");
    let _ = writeln!(out, "{PROPERTIES} Time={time} Step={step} pbc=\"F F F\"");
    for p in 0..n {
        let (x, v) = (state.x.get(p), state.v.get(p));
        out.push('X');
        for value in [x.x, x.y, x.z, v.x, v.y, v.z, strain_energy[p]] {
            out.push(' ');
            super::push_f64(out, value);
        }
        out.push_str(if pinned[p] { " 1\n" } else { " 0\n" });
    }
}
