//! The bytes of a simulation's checkpoint: a flat little-endian record of
//! everything a simulation carries from one step to the next, in sections
//! that each begin with a four-letter tag (so a reader out of step says
//! where), written by [`Writer`] and read back by [`Reader`].
//!
//! What goes in is [`crate::cloth::Simulation::snapshot`]'s business; the
//! file around it (version, checksum) is `io::checkpoint_file`'s. Nothing
//! here touches a file.

/// A checkpoint that cannot be restored, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("checkpoint: {0}")]
pub struct CheckpointError(pub String);

fn fail<T>(message: String) -> Result<T, CheckpointError> {
    Err(CheckpointError(message))
}

/// Appends values to a checkpoint's bytes.
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }

    /// A section's tag: four ASCII letters.
    pub fn tag(&mut self, tag: &[u8; 4]) {
        self.buf.extend_from_slice(tag);
    }

    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u128(&mut self, v: u128) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// The bits of `v`, so that a restored value is the same to the bit.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }

    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }

    pub fn vec3(&mut self, v: nalgebra::Vector3<f64>) {
        for c in v.iter() {
            self.f64(*c);
        }
    }

    /// A length, then the UTF-8 bytes.
    pub fn text(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.buf.extend_from_slice(s.as_bytes());
    }

    /// A length, then the values.
    pub fn f64s(&mut self, values: &[f64]) {
        self.u64(values.len() as u64);
        self.buf.reserve(8 * values.len());
        for v in values {
            self.buf.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }

    /// A length, then the values.
    pub fn vec3s(&mut self, values: &[nalgebra::Vector3<f64>]) {
        self.u64(values.len() as u64);
        for v in values {
            self.vec3(*v);
        }
    }

    /// A length, then the values.
    pub fn u64s(&mut self, values: impl ExactSizeIterator<Item = u64>) {
        self.u64(values.len() as u64);
        for v in values {
            self.u64(v);
        }
    }
}

/// Reads values back in the order they were written.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, at: 0 }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CheckpointError> {
        let end = self.at.checked_add(n);
        match end.and_then(|end| self.buf.get(self.at..end)) {
            Some(b) => {
                self.at += n;
                Ok(b)
            }
            _ => fail(format!(
                "ends at byte {} of {}, in the middle of {what}",
                self.at,
                self.buf.len()
            )),
        }
    }

    /// Expect section `tag` next.
    pub fn tag(&mut self, tag: &[u8; 4]) -> Result<(), CheckpointError> {
        let at = self.at;
        let got = self.take(4, "a section tag")?;
        if got != tag {
            return fail(format!(
                "expected section {:?} at byte {at}, found {:?}",
                String::from_utf8_lossy(tag),
                String::from_utf8_lossy(got)
            ));
        }
        Ok(())
    }

    pub fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }

    pub fn u128(&mut self, what: &str) -> Result<u128, CheckpointError> {
        let b = self.take(16, what)?;
        Ok(u128::from_le_bytes(b.try_into().unwrap_or([0; 16])))
    }

    pub fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64(what)?))
    }

    pub fn bool(&mut self, what: &str) -> Result<bool, CheckpointError> {
        match self.take(1, what)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => fail(format!("{what}: {b} is not a boolean")),
        }
    }

    pub fn vec3(&mut self, what: &str) -> Result<nalgebra::Vector3<f64>, CheckpointError> {
        Ok(nalgebra::Vector3::new(
            self.f64(what)?,
            self.f64(what)?,
            self.f64(what)?,
        ))
    }

    /// A length that must be `expected` (the simulation's own size).
    pub fn len(&mut self, expected: usize, what: &str) -> Result<(), CheckpointError> {
        let n = self.u64(what)?;
        if n != expected as u64 {
            return fail(format!(
                "{what}: {n} values, this simulation has {expected}"
            ));
        }
        Ok(())
    }

    /// A length of at most `max` values.
    pub fn len_at_most(&mut self, max: usize, what: &str) -> Result<usize, CheckpointError> {
        let n = self.u64(what)?;
        if n > max as u64 {
            return fail(format!("{what}: {n} values, more than the {max} possible"));
        }
        Ok(n as usize)
    }

    /// Text of at most 256 bytes.
    pub fn text(&mut self, what: &str) -> Result<String, CheckpointError> {
        let n = self.len_at_most(256, what)?;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| CheckpointError(format!("{what}: not UTF-8")))
    }

    /// Indices below `n`, strictly increasing.
    pub fn indices(&mut self, n: usize, what: &str) -> Result<Vec<usize>, CheckpointError> {
        let len = self.len_at_most(n, what)?;
        let mut out = Vec::with_capacity(len);
        for _ in 0..len {
            let k = self.u64(what)?;
            if k >= n as u64 || out.last().is_some_and(|&last| k <= last as u64) {
                return fail(format!("{what}: {k} is out of order or not below {n}"));
            }
            out.push(k as usize);
        }
        Ok(out)
    }

    /// Values into `out`, whose length the checkpoint must have.
    pub fn f64s_into(&mut self, out: &mut [f64], what: &str) -> Result<(), CheckpointError> {
        self.len(out.len(), what)?;
        let b = self.take(8 * out.len(), what)?;
        for (o, c) in out.iter_mut().zip(b.chunks_exact(8)) {
            *o = f64::from_bits(u64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
        }
        Ok(())
    }

    /// Vectors into `out`, whose length the checkpoint must have.
    pub fn vec3s_into(
        &mut self,
        out: &mut [nalgebra::Vector3<f64>],
        what: &str,
    ) -> Result<(), CheckpointError> {
        self.len(out.len(), what)?;
        for o in out.iter_mut() {
            *o = self.vec3(what)?;
        }
        Ok(())
    }

    /// Whether every byte was read.
    pub fn finish(&self) -> Result<(), CheckpointError> {
        if self.at != self.buf.len() {
            return fail(format!(
                "{} bytes left over after the last section",
                self.buf.len() - self.at
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_to_the_bit_and_a_short_buffer_is_named() {
        let mut w = Writer::new();
        w.tag(b"TEST");
        w.f64(-0.0);
        w.f64(f64::from_bits(0x7ff8_0000_0000_0001));
        w.u128(u128::MAX - 3);
        w.bool(true);
        w.f64s(&[1.5, 2.5]);
        let bytes = w.into_bytes();
        let mut r = Reader::new(&bytes);
        r.tag(b"TEST").expect("tag");
        assert_eq!(r.f64("a").expect("a").to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.f64("b").expect("b").to_bits(), 0x7ff8_0000_0000_0001);
        assert_eq!(r.u128("c").expect("c"), u128::MAX - 3);
        assert!(r.bool("d").expect("d"));
        let mut out = [0.0; 2];
        r.f64s_into(&mut out, "e").expect("e");
        assert_eq!(out, [1.5, 2.5]);
        r.finish().expect("all read");

        let mut short = Reader::new(&bytes[..10]);
        short.tag(b"TEST").expect("tag");
        let e = short.f64("the wind").expect_err("short");
        assert!(e.0.contains("the wind"), "{e}");
        let mut wrong = Reader::new(&bytes);
        let e = wrong.tag(b"XXXX").expect_err("wrong tag");
        assert!(e.0.contains("XXXX") && e.0.contains("TEST"), "{e}");
    }
}
